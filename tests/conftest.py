"""Fixtures shared by the test suite."""

import pytest
import torch


@pytest.fixture(scope="module")
def one_torch_thread():
    """PyTorch on one thread for a module: multi-threaded kernels (orthogonal init, small
    minibatches) crawl when the machine's two cores are shared with the simulation."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def unwritable_dir(tmp_path):
    """A directory this process cannot create files in: a read-only one, or for root (whom
    permissions do not stop) /proc, where no one can create a file."""
    import os
    import tempfile
    from pathlib import Path

    path = tmp_path / "read-only"
    path.mkdir()
    path.chmod(0o500)
    try:
        fd, tmp = tempfile.mkstemp(dir=path)
    except OSError:
        yield path
    else:
        os.close(fd)
        os.unlink(tmp)
        yield Path("/proc")
    path.chmod(0o700)


@pytest.fixture
def signal_when():
    """``signal_when(proc, ready, send, wait=60, ready_within=120)``: poll ``ready()`` while
    ``proc`` runs (``ready_within`` seconds at most), then call ``send()`` and return
    ``proc``'s stderr once it exits (within ``wait`` seconds); ``proc`` is killed if the test
    fails on the way."""
    import subprocess
    import time

    def run(proc: subprocess.Popen, ready, send, wait: float = 60,
            ready_within: float = 120) -> str:
        deadline = time.monotonic() + ready_within
        try:
            while not ready():
                assert proc.poll() is None, "the process ended before it could be stopped"
                assert time.monotonic() < deadline, "not ready in time"
                time.sleep(0.005)
            send()
            _, err = proc.communicate(timeout=wait)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
        return err.decode() if isinstance(err, bytes) else err

    return run
