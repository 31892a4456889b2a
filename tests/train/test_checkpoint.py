"""Checkpoints: a saved one loads; a file that is not a checkpoint is a clear error on one line
(the atomic write under them: tests/test_io.py)."""

import pytest


# --- loading what is not a checkpoint ---------------------------------------------------------

def _real_checkpoint(path):
    import torch

    from plaid.train.checkpoint import save_checkpoint

    return save_checkpoint(path, {"weights": torch.arange(1000.0)})


def test_a_saved_checkpoint_loads(tmp_path):
    from plaid.train.checkpoint import load_checkpoint

    data = load_checkpoint(_real_checkpoint(tmp_path / "ok.pt"), require=("weights",))
    assert data["weights"].shape == (1000,)


def _truncated(path):
    data = _real_checkpoint(path).read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _junk(path):
    path.write_bytes(bytes(range(256)) * 3)


def _objects(path):
    import fractions

    import torch

    torch.save({"format": "plaid-checkpoint", "x": fractions.Fraction(1, 3)}, path)


@pytest.mark.parametrize("make, match", [
    (lambda p: p.write_bytes(b""), "is empty"),
    (_truncated, "not a readable plaid checkpoint"),
    (_junk, "not a readable plaid checkpoint"),
    (_objects, "not a readable plaid checkpoint"),
    (lambda p: __import__("torch").save([1, 2], p), "not a plaid checkpoint"),
])
def test_a_bad_file_is_a_checkpoint_error_on_one_line(tmp_path, make, match):
    from plaid.train.checkpoint import CheckpointError, load_checkpoint

    path = tmp_path / "bad.pt"
    make(path)
    with pytest.raises(CheckpointError, match=match) as exc:
        load_checkpoint(path)
    message = str(exc.value)
    assert str(path) in message and "\n" not in message and "\x1b" not in message


def test_the_reason_is_not_cut_short(tmp_path):
    from plaid.train.checkpoint import CheckpointError, load_checkpoint

    path = tmp_path / "objects.pt"
    _objects(path)
    with pytest.raises(CheckpointError) as exc:
        load_checkpoint(path)
    # torch's whole explanation, down to its last sentence, which names what it refused
    assert len(str(exc.value)) > 300 and "Fraction" in str(exc.value)


def test_a_missing_checkpoint(tmp_path):
    from plaid.train.checkpoint import CheckpointError, load_checkpoint

    with pytest.raises(CheckpointError, match="no checkpoint at"):
        load_checkpoint(tmp_path / "none.pt")
