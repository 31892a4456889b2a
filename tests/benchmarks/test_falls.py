"""benchmarks/falls.py: the ground around a fall, classified on constructed terrains by hand,
and the falls of a constructed recorded evaluation."""

import math

import numpy as np
import pytest

from plaid.physics.terrain import TerrainGrid, TerrainProfile

GRID = TerrainGrid(behind=2.0, length=20.0)
XS = GRID.x


@pytest.fixture(scope="module")
def falls(benchmark_script):
    return benchmark_script("falls")


def ramp(start: float, end: float, degrees: float) -> np.ndarray:
    """Level, then ``degrees`` from ``start`` to ``end``, then level again."""
    rise = math.tan(math.radians(degrees))
    return rise * (np.clip(XS, start, end) - start)


@pytest.mark.parametrize("heights, x, kind", [
    (np.zeros_like(XS), 5.0, "flat"),
    (ramp(2.0, 12.0, 22.0), 6.0, "incline"),
    (ramp(2.0, 12.0, -22.0), 6.0, "incline"),  # downhill too
    (ramp(2.0, 12.0, 10.0), 6.0, "slopes"),
    (np.where(XS > 6.5, 0.2, 0.0), 6.0, "step"),  # a 20 cm step 0.5 m ahead
    (np.where((XS > 5.5) & (XS < 5.8), -0.85, 0.0), 6.0, "gap"),  # a gap 0.5 m behind
    (np.where((XS > 5.5) & (XS < 5.8), -0.85, 0.0), 8.0, "flat"),  # 2.2 m behind: out of view
])
def test_classify_by_hand(falls, heights, x, kind):
    assert falls.classify(XS, heights, x) == kind


def test_slope_run_measures_into_and_to_the_end_by_hand(falls):
    heights = ramp(2.0, 12.0, 22.0)
    into, to_end = falls.slope_run(XS, heights, 6.0)
    assert into == pytest.approx(4.0, abs=GRID.dx) and to_end == pytest.approx(6.0, abs=GRID.dx)


def test_where_falls_are_of_a_constructed_evaluation(falls):
    """Three 30 Hz episodes: one walks to the end, one falls at 6 m on an incline after 2 s,
    sliding back over its last second, one falls at 1 m on flat ground after 1 s."""
    steps = 90
    path = np.zeros((3, steps + 1))
    path[0] = np.linspace(0.0, 3.0, steps + 1)
    path[1, :61] = np.concatenate([np.linspace(0.0, 7.0, 31), np.linspace(7.0, 6.0, 30)])
    path[1, 61:] = path[1, 60]
    path[2, :31] = np.linspace(0.0, 1.0, 31)
    path[2, 31:] = path[2, 30]
    trajectory = np.zeros((3, steps + 1, 14))
    trajectory[:, :, 0] = path
    profiles = [TerrainProfile(GRID, ramp(2.0, 12.0, 22.0), "incline"),
                TerrainProfile(GRID, ramp(2.0, 12.0, 22.0), "incline"),
                TerrainProfile.flat(GRID)]
    result = {"falls": [False, True, True], "trajectory": trajectory, "profiles": profiles}
    out = falls.where_falls_are(result, control_hz=30.0)
    assert out["falls"] == 2 and out["by_ground"] == {"incline": 1, "flat": 1}
    slid, flat = out["each"]
    assert slid["episode"] == 1 and slid["x"] == pytest.approx(6.0)
    assert slid["seconds"] == pytest.approx(2.0)
    assert slid["speed_last_second"] == pytest.approx(-1.0, abs=0.05)  # 7 m -> 6 m in 1 s
    assert slid["into_m"] == pytest.approx(4.0, abs=0.05)
    assert slid["to_end_m"] == pytest.approx(6.0, abs=0.05)
    assert flat["ground"] == "flat" and "into_m" not in flat
    assert flat["seconds"] == pytest.approx(1.0)


def test_footholds_of_a_constructed_evaluation_by_hand(falls):
    """In the model's own pose the heels stand 3 cm behind the root and the toes 17 cm ahead of
    it, both at the ground's level. A gap lies from 5.5 to 5.8 m."""
    from plaid.physics.biped import build_model

    gap = np.where((XS > 5.5) & (XS < 5.8), -0.85, 0.0)
    trajectory = np.zeros((3, 6, 14))
    # toes at 5.17, 5.57, 5.67, 5.77 and 6.17 m, heels at 4.97, ..., 5.57 (over it), 5.97
    trajectory[0, :, 0] = [5.0, 5.4, 5.5, 5.6, 6.0, 6.0]
    trajectory[2, :, 0] = [5.4, 5.5, 5.5, 5.5, 5.5, 5.5]  # over the gap, but 10 cm up
    trajectory[2, :, 1] = 0.1
    profiles = [TerrainProfile(GRID, gap, "gaps"), TerrainProfile.flat(GRID),
                TerrainProfile(GRID, gap, "gaps")]
    out = falls.footholds({"trajectory": trajectory, "profiles": profiles},
                          build_model(GRID, substeps=4))
    # three hanging steps in episode 0; 5 + 1 + 2 steps walked; only episode 0 passed the gap
    assert out == {"hanging_steps": 3, "gaps_passed": 1, "hanging_steps_per_gap": 3.0,
                   "hanging_share": 0.375}
