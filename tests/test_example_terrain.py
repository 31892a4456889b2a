"""The example terrain package (examples/plaid-terrain-example), as a user installs it: plaid
finds its `rubble` through the `plaid.terrains` entry point, draws it within the height field,
and `plaid add-skill` teaches it to a finished PLAiD run (docs/tutorial-own-skill.md).

The package is installed into a temporary folder, never into the environment that runs the
tests, and every check runs in a subprocess with that folder on its PYTHONPATH, where
importlib.metadata finds the package's entry point; this process's terrain registry is left as
it was."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

import plaid
from experiment.test_grid import STEPS, TINY

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "examples" / "plaid-terrain-example"

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    """The environment of a process in which the example package is installed: pip-installed
    (from a copy, so that the build leaves nothing in the checkout) into a temporary --target
    folder put first on PYTHONPATH, with this checkout's plaid after it."""
    tmp = tmp_path_factory.mktemp("example-terrain")
    source, target = tmp / "src", tmp / "site"
    shutil.copytree(PACKAGE, source)
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index",
                    "--no-build-isolation", "--disable-pip-version-check", "--target",
                    str(target), str(source)], check=True, capture_output=True, timeout=300)
    assert list(target.glob("plaid_terrain_example-*.dist-info"))
    paths = [str(target), str(Path(plaid.__file__).resolve().parents[1]),
             os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in paths if p),
            "MPLBACKEND": "Agg"}


def python(env: dict, *args: str, cwd: Path | None = None) -> str:
    done = subprocess.run([sys.executable, *args], env=env, cwd=cwd, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return done.stdout


def plaid_cli(env: dict, *args: str) -> str:
    return python(env, "-m", "plaid.cli", *args)


CHECK_TERRAIN = """
import json
import numpy as np
from plaid.physics.terrain import (TerrainGrid, check_fits, config_at_level, generate,
                                   make_config, terrain_names, terrain_spec)

spec = terrain_spec("rubble")
grid = TerrainGrid()
start = int(np.searchsorted(grid.x, grid.flat_start - 1e-9))
draws = []
for seed in range(5):
    heights = generate("rubble", np.random.default_rng(seed), grid).heights
    again = generate("rubble", np.random.default_rng(seed), grid).heights
    draws.append({"points": len(heights), "finite": bool(np.isfinite(heights).all()),
                  "min": float(heights.min()), "max": float(heights.max()),
                  "flat_start": float(np.abs(heights[:start + 1]).max()),
                  "bumpy": float((np.abs(heights) > 1e-3).mean()),
                  "same_again": bool(np.array_equal(heights, again))})
custom = make_config("rubble", {"bump_height": [0.1, 0.2], "dip_probability": 0.0})
check_fits("rubble", custom, grid)
level0 = config_at_level("rubble", spec.config(), 0.0)
flat = generate("rubble", np.random.default_rng(0), grid, level0).heights
try:
    make_config("rubble", {"bump_height": [0.1, 0.9]})
    refused = ""
except ValueError as err:
    refused = str(err)
print(json.dumps({
    "names": list(terrain_names()), "module": spec.generate.__module__,
    "config": spec.config.__name__, "levels": spec.at_level is not None,
    "span": list(spec.span(spec.config(), grid.length - grid.flat_start)),
    "grid": [grid.num_points, grid.z_min, grid.z_max], "draws": draws,
    "custom": [list(custom.bump_height), float(generate("rubble", np.random.default_rng(1),
                                                        grid, custom).heights.min())],
    "level0_flat": bool(np.all(flat == 0.0)), "refused": refused,
}))
"""


def test_plaid_finds_the_example_terrain_and_draws_it_within_the_height_field(installed,
                                                                             tmp_path):
    got = json.loads(python(installed, "-c", CHECK_TERRAIN))
    assert got["names"][:6] == ["flat", "incline", "steps", "slopes", "gaps", "mixed"]
    assert "rubble" in got["names"]
    assert got["module"] == "plaid_terrain_example" and got["config"] == "RubbleConfig"
    assert got["levels"] and got["span"] == [-0.06, 0.06]
    points, z_min, z_max = got["grid"]
    for draw in got["draws"]:
        assert draw["points"] == points and draw["finite"] and draw["same_again"]
        assert z_min <= -0.06 <= draw["min"] <= 0.0 <= draw["max"] <= 0.06 <= z_max
        assert draw["flat_start"] == 0.0  # flat behind and up to the grid's flat start
        assert 0.1 < draw["bumpy"] < 0.9  # bumps, with flat ground between them
    # overrides by field name (lists as tuples), bumps only when dips are off
    assert got["custom"][0] == [0.1, 0.2] and got["custom"][1] == 0.0
    assert got["level0_flat"]  # the curriculum's level 0 is flat ground
    assert "rubble.bump_height" in got["refused"]
    # the CLI lists it and takes it as a task: the reference walk on rubble
    assert "rubble" in plaid_cli(installed, "list", "terrains").split()
    plaid_cli(installed, "render", "--task", "rubble", "--seconds", "0.5", "--width", "160",
              "--out", str(tmp_path))
    assert (tmp_path / "reference_rubble.gif").is_file()
    assert (tmp_path / "reference_rubble_strip.png").is_file()


def test_add_skill_teaches_the_example_terrain_to_a_finished_plaid_run(installed, tmp_path):
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(dict(TINY, tasks=["flat"])))
    main_job = tmp_path / "plaid"
    plaid_cli(installed, "experiment", str(config), "--out", str(main_job), "--methods", "plaid",
              "--no-progress", "--no-report")
    # the tutorial's way of keeping the finished run as it is: add the skill to a copy
    copy = tmp_path / "plaid-rubble"
    shutil.copytree(main_job, copy)
    out = plaid_cli(installed, "add-skill", str(copy), "--task", "rubble", "--no-progress",
                    "--set", f"total_steps={STEPS * 2}",
                    "--set", "env.training.curriculum.enabled=true")
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["task"] == "rubble" and summary["left_out"] == []
    seed = summary["seeds"]["0"]
    measures = {"success", "distance", "fall_rate", "score"}
    assert set(seed["after"]) == {"flat", "rubble", "mixed"}
    assert set(seed["before"]) == {"flat", "mixed"} and set(seed["success_change"]) == {"flat"}
    for scored in [*seed["after"].values(), *seed["before"].values(), seed["expert"]]:
        assert set(scored) == measures
        assert 0 <= scored["success"] <= 1 and 0 <= scored["fall_rate"] <= 1
    manifest = json.loads((copy / "grid.json").read_text())
    assert manifest["tasks"] == ["flat", "rubble"]
    stages = {s["name"]: copy / s["dir"] for s in manifest["chains"]["plaid"]["0"]}
    assert list(stages) == ["rl_flat", "tl_rubble", "distill_rubble"]
    trained = yaml.safe_load((stages["tl_rubble"] / "config.yaml").read_text())
    assert trained["task"] == "rubble" and trained["total_steps"] == STEPS * 2
    assert trained["env"]["training"]["curriculum"]["enabled"] is True
    # the finished run it was copied from is untouched: still PLAiD over flat alone
    assert json.loads((main_job / "grid.json").read_text())["tasks"] == ["flat"]
    assert summary["report"] == str(copy / "report" / "report.md")
    assert "rubble" in Path(summary["report"]).read_text()
    assert plaid_cli(installed, "report", str(copy)).strip() == summary["report"]
