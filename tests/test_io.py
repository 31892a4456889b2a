"""Atomic writes: the whole new file or the old one, with a file's usual permissions, and no
temporary file left behind."""

import os
import stat

import pytest

from plaid.io import (atomic_path, atomic_write, atomic_write_bytes, atomic_write_text,
                      remove_stale_temps)


def _usual_mode() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def test_atomic_write_replaces_the_file_and_leaves_no_temporary(tmp_path):
    path = tmp_path / "sub" / "result.json"
    atomic_write_text(path, "old")
    atomic_write_text(path, "new")
    assert path.read_text() == "new"
    assert os.listdir(path.parent) == ["result.json"]
    assert stat.S_IMODE(path.stat().st_mode) == _usual_mode()


def test_a_failed_write_keeps_the_old_file(tmp_path):
    path = tmp_path / "report.md"
    atomic_write_text(path, "old")

    def fail(f):
        f.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full") as info:
        atomic_write(path, fail)
    assert path.read_text() == "old" and os.listdir(tmp_path) == ["report.md"]
    # the note names the file and the disk's free space, the error's type and message kept
    (note,) = info.value.__notes__
    assert note.startswith(f"while writing {path} (the old file is kept): ")
    assert note.endswith(" MiB free on its disk")


def test_bytes_are_written_as_given(tmp_path):
    data = bytes(range(256))
    assert atomic_write_bytes(tmp_path / "blob.bin", data) == tmp_path / "blob.bin"
    assert (tmp_path / "blob.bin").read_bytes() == data


def test_a_path_writer_writes_a_temporary_file_with_the_suffix_then_it_is_moved(tmp_path):
    path = tmp_path / "figure.png"
    with atomic_path(path) as tmp:
        assert tmp.parent == tmp_path and tmp.name.endswith(".tmp.png") and tmp != path
        tmp.write_bytes(b"\x89PNG fake")
        assert not path.exists()  # nothing in place until the block ends
    assert path.read_bytes() == b"\x89PNG fake"
    assert os.listdir(tmp_path) == ["figure.png"]
    assert stat.S_IMODE(path.stat().st_mode) == _usual_mode()


def test_a_failed_path_writer_keeps_the_old_file_and_removes_its_temporary(tmp_path):
    path = tmp_path / "walk.gif"
    path.write_bytes(b"old")
    with pytest.raises(KeyboardInterrupt):
        with atomic_path(path) as tmp:
            tmp.write_bytes(b"half a gif")
            raise KeyboardInterrupt  # Ctrl-C in the middle of a write
    assert path.read_bytes() == b"old" and os.listdir(tmp_path) == ["walk.gif"]


def test_a_killed_writers_temporaries_are_removed_and_nothing_else(tmp_path):
    import signal
    import subprocess
    import sys

    # a writer killed mid-write leaves its temporary (SIGKILL runs no cleanup)
    code = ("import os, time; from plaid.io import atomic_path\n"
            f"with atomic_path({str(tmp_path / 'latest.pt')!r}) as tmp:\n"
            "    tmp.write_bytes(b'half'); print(tmp, flush=True); time.sleep(60)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    left = tmp_path / proc.stdout.readline().strip().split("/")[-1]
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    keep = [tmp_path / n for n in ("latest.pt", "best.pt", ".best.x.tmp.pt", "x.tmp.pt")]
    for path in keep:
        path.write_bytes(b"keep")
    assert left.is_file() and left.name.startswith(".latest.") and left.name.endswith(".tmp.pt")
    assert remove_stale_temps(tmp_path, "latest.pt") == [left]
    assert not left.exists() and all(p.is_file() for p in keep)
    assert remove_stale_temps(tmp_path / "nowhere", "latest.pt") == []
