"""plaid.viz.plots: the CSV reader and the PNG writer of every figure."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.image  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from plaid.outputs import RECORD  # noqa: E402
from plaid.viz.plots import read_csv, save_png  # noqa: E402


def test_save_png_writes_the_figure_in_place_and_closes_it(tmp_path):
    fig, ax = plt.subplots(figsize=(2.0, 1.0))
    ax.plot([0, 1], [0, 1])
    path = save_png(fig, tmp_path / "sub" / "line.png", dpi=50)
    assert path == tmp_path / "sub" / "line.png"
    assert matplotlib.image.imread(path).shape[:2] == (50, 100)  # 1 x 2 in at 50 dpi
    assert sorted(p.name for p in path.parent.iterdir()) == [RECORD, "line.png"]  # no temp file left
    assert not plt.fignum_exists(fig.number)


def test_save_png_keeps_the_old_file_when_drawing_fails(tmp_path):
    path = tmp_path / "old.png"
    path.write_bytes(b"old")
    fig, _ = plt.subplots()
    with pytest.raises(TypeError):
        save_png(fig, path, dpi="not a number")
    assert path.read_bytes() == b"old"
    assert [p.name for p in tmp_path.iterdir()] == ["old.png"]
    assert not plt.fignum_exists(fig.number)


def test_read_csv_gives_floats_and_nan_for_what_is_not_a_number(tmp_path):
    path = tmp_path / "eval.csv"
    path.write_text("steps,score,task\n8192,0.5,flat\n16384,,gaps\n")
    columns = read_csv(path)
    assert columns["steps"] == [8192.0, 16384.0] and columns["score"][0] == 0.5
    assert columns["score"][1] != columns["score"][1]  # NaN
    assert all(v != v for v in columns["task"])
