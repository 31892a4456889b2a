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
