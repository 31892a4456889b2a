"""Bad input, command by command: each case is refused before any work with exit code 2 and one
line that names the input, never a traceback or a run out of memory; and no command writes over
a file that it did not make, nor ever into a run's own files.

The cases come from a hostile but fair probe of the CLI (2026-12-24) and more of the same kinds.
Placeholders in the arguments name files of the ``world`` fixture: ``{run}`` a tiny trained run,
``{huge}`` and ``{evil}`` checkpoints whose policy spec asks for 10**9 units or names a Python
function, ``{exp_<name>}`` crafted experiment directories, ``{new}`` a path that does not exist.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from plaid.algos.ppo import PPOConfig
from plaid.cli import main
from plaid.networks import NetConfig
from plaid.train.checkpoint import CheckpointError
from plaid.train.runner import TrainConfig, Trainer

pytestmark = pytest.mark.usefixtures("one_torch_thread")

TINY = TrainConfig(task="steps", num_envs=4, total_steps=4 * 16 * 2,
                   ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64),
                   net=NetConfig(hidden=(32, 32)), eval_every=0, eval_episodes=0,
                   torch_threads=1, physics_threads=1)

RESULT = {"stage": "rl_flat", "role": "rl", "tasks": ["flat"], "new_task": "flat", "seed": 0,
          "summary": {"steps": 2000, "minutes": 2.0, "score": 0.9},
          "scores": {"flat": {"success": 1.0, "fall_rate": 0.0, "distance": 100.0,
                              "score": 0.9, "episodes": 3, "successes": [True] * 3}},
          "total_minutes": 2.0}
STAGE = {"name": "rl_flat", "role": "rl", "tasks": ["flat"], "new_task": "flat",
         "dir": "stages/rl_flat-s0-0123456789"}
GRIDS = {  # name -> (a change to grid.json, the result.json's text)
    "ok": ({}, json.dumps(RESULT)),
    "up": ({"dir": "../../x"}, json.dumps(RESULT)),
    "abs": ({"dir": "/etc"}, json.dumps(RESULT)),
    "moon": ({"tasks": ["moon"]}, json.dumps(RESULT)),
    "list": ({}, "[1]"),
    "scores_str": ({}, '{"scores": "x"}'),
    "scores_null": ({}, '{"scores": {"flat": null}}'),
    "success5": ({}, '{"scores": {"flat": {"success": 5}}}'),
    "falls_neg": ({}, '{"scores": {"flat": {"fall_rate": -1}}}'),
    "far": ({}, '{"scores": {"flat": {"distance": "far"}}}'),
    "minutes": ({}, '{"total_minutes": 1e300}'),
    "nan": ({}, '{"scores": {"flat": {"score": NaN}}}'),
    "inf": ({}, '{"scores": {"flat": {"distance": Infinity}}}'),
    "task_moon": ({}, '{"scores": {"moon": {"score": 0.5}}}'),
    "junk": ({}, None),
}


def _experiment(root: Path, name: str) -> Path:
    change, result = GRIDS[name]
    out = root / f"exp_{name}"
    stage = {**STAGE, **{k: v for k, v in change.items() if k in STAGE}}
    grid = {"tasks": change.get("tasks", ["flat"]), "eval_tasks": ["flat"],
            "methods": ["plaid"], "seeds": [0], "chains": {"plaid": {"0": [stage]}}}
    run = out / STAGE["dir"]
    run.mkdir(parents=True)
    (out / "grid.json").write_text(json.dumps(grid))
    (run / "result.json").write_bytes(b"\x00\xff\xfe" if result is None else result.encode())
    return out


@pytest.fixture(scope="module")
def world(tmp_path_factory) -> dict[str, str]:
    root = tmp_path_factory.mktemp("bad-input")
    run = root / "run"
    Trainer(TINY, run).run(progress=False)
    data = torch.load(run / "checkpoints" / "latest.pt", weights_only=True)
    for name, change in (("huge", {"hidden": [10**9]}), ("evil", {"module": "os.system"})):
        torch.save({**data, "policy_spec": {**data["policy_spec"], **change}}, root / f"{name}.pt")
    best_only = root / "best-only"
    shutil.copytree(run, best_only)
    (best_only / "checkpoints" / "latest.pt").unlink()
    for name in ("junk_run", "empty_run"):
        (root / name).mkdir()
    (root / "junk_run" / "progress.csv").write_bytes(b"\x00\xff\xfe\x01")
    (root / "empty_run" / "progress.csv").write_text("")
    (root / "empty.yaml").write_text("")
    (root / "mine.png").write_text("a user's file, not plaid's")
    (root / "a_dir.png").mkdir()
    for folder in ("render_dir", "demo_dir", "report_dir"):
        (root / folder).mkdir()
    (root / "render_dir" / "reference_flat.gif").write_text("a user's file")
    (root / "demo_dir" / "terrains.png").write_text("a user's file")
    (root / "report_dir" / "report.md").write_text("a user's notes")
    places = {"root": str(root), "run": str(run), "new": str(root / "new"),
              **{name: str(root / name) for name in ("huge.pt", "evil.pt", "best-only",
                                                     "junk_run", "empty_run", "empty.yaml",
                                                     "mine.png", "a_dir.png", "render_dir",
                                                     "demo_dir", "report_dir")}}
    places.update({f"exp_{name}": str(_experiment(root, name)) for name in GRIDS})
    return {k.replace(".", "_").replace("-", "_"): v for k, v in places.items()}


CASES = {  # command -> [(arguments, a fragment of the error line)]
    "train": [
        (["--out", ""], "--out"),
        (["--out", "{new}", "--set", "num_envs=100000000"], "at most 4,096"),
        (["--out", "{new}", "--steps", "4096"], "first update"),
        (["--out", "{new}", "--steps", "99999999999999999999999"], "at most"),
        (["--out", "{new}", "--steps", "nan"], "--steps"),
        (["--out", "{new}", "--minutes", "1e30"], "--minutes"),
        (["--out", "{new}", "--seed", "99999999999999999999"], "seed"),
        (["--out", "{new}", "--seed", "-1"], "seed"),
        (["--out", "{new}", "--set", "net.hidden=[100000]"], "at most 8,192"),
        (["--out", "{new}", "--set", f"net.hidden={[64] * 20}"], "number of layers"),
        (["--out", "{new}", "--set", "eval_seconds=1e30"], "eval_seconds"),
        (["--out", "{new}", "--set", "eval_episodes=100000000"], "eval_episodes"),
        (["--out", "{new}", "--init", "{run}", "--set", "net.hidden=[64,64]"],
         "another architecture"),
        (["--out", "{new}", "--init", "{run}", "--set", "net.activation=tanh"], "net.activation"),
        (["--out", "{new}", "--init", "{huge_pt}"], "at most 8,192"),
        (["--out", "{new}", "--init", "{evil_pt}"], "os.system"),
        (["--out", "{run}"], "already holds a run"),
    ],
    "eval": [
        (["{huge_pt}"], "at most 8,192"),
        (["{evil_pt}"], "os.system"),
        (["{run}", "--seed", "-1"], "seed"),
        (["{run}", "--seconds", "1e30"], "at most"),
        (["{run}", "--episodes", "100000"], "at most"),
        (["{run}", "--task", "incline", "--terrain", "ramp_length=[nan,5]"], "ramp_length"),
        (["{run}", "--task", "incline", "--terrain", "ramp_length=[.nan,5]"], "finite"),
        (["{run}", "--task", "incline", "--terrain", "ramp_length=7"], "ramp_length"),
        (["{best_only}", "--which", "latest"], "latest.pt"),
        (["{mine_png}"], "mine.png"),
    ],
    "render": [
        (["--seed", "-1"], "seed"),
        (["--width", "100000"], "at most 3,840"),
        (["--seconds", "1e9"], "at most"),
        (["--seconds", "1000", "--width", "1920"], "GiB"),
        (["{run}", "--seconds", "3000", "--out", "{new}"], "GiB"),
        (["--out", "{render_dir}"], "did not write"),
        (["--out", "{run}/checkpoints"], "belongs to the run"),
    ],
    "plot": [
        (["{run}", "--out", "{run}/progress.csv"], ".png"),
        (["{run}", "--out", "{run}/checkpoints/best.pt", "--force"], ".png"),
        (["{run}", "--out", "{run}/checkpoints/x.png", "--force"], "belongs to the run"),
        (["{run}", "--out", "{mine_png}"], "did not write"),
        (["{run}", "--out", "{a_dir_png}"], "directory"),
        (["{run}", "--out", "{root}/x.xyz"], ".png"),
        (["{empty_run}", "--out", "{root}/empty.png"], "nothing to plot"),
        (["{junk_run}", "--out", "{root}/junk.png"], "junk_run/progress.csv"),
        (["{root}", "--out", "{root}/none.png"], "not run directories"),
    ],
    "report": [
        *((["{exp_%s}" % name, "--dest", "{new}"], fragment) for name, fragment in (
            ("up", "outside the experiment"), ("abs", "outside the experiment"),
            ("moon", "moon"), ("list", "JSON object"), ("scores_str", "'scores'"),
            ("scores_null", "scores.flat"), ("success5", "success"),
            ("falls_neg", "fall_rate"), ("far", "distance"), ("minutes", "total_minutes"),
            ("nan", "finite"), ("inf", "finite"), ("task_moon", "moon"),
            ("junk", "result.json"))),
        (["{exp_ok}", "--dest", "{report_dir}"], "did not write"),
        (["{exp_ok}", "--dest", "{run}/tb"], "belongs to the run"),
        (["{mine_png}"], "grid.json"),
    ],
    "publish": [
        (["{exp_up}", "--dest", "{new}"], "outside the experiment"),
        (["{exp_nan}", "--dest", "{new}"], "finite"),
    ],
    "experiment": [
        (["quick", "--seeds", "0-100000000", "--out", "{new}"], "at most 1,000"),
        (["quick", "--seeds", "0,99999999999", "--out", "{new}"], "seed"),
        (["{empty_yaml}", "--out", "{new}"], "sets no field"),
        (["quick", "--out", "{run}"], "training run"),
        (["quick", "--out", ""], "--out"),
    ],
    "run": [
        (["--preset", "quick", "--out", "{run}"], "training run"),
        (["--seed", "-1"], "seed"),
    ],
    "demo": [
        (["--seed", "-1"], "seed"),
        (["--train-steps", "-1"], "--train-steps"),
        (["--out", "{demo_dir}", "--train-steps", "0"], "did not write"),
    ],
    "export": [
        (["{run}", "--out", "{run}/checkpoints/best.pt", "--force"], "belongs to the run"),
        (["{run}", "--out", "{mine_png}"], "did not write"),
        (["{evil_pt}", "--out", "{root}/evil.onnx"], "os.system"),
        (["{huge_pt}", "--out", "{root}/huge.onnx"], "at most 8,192"),
    ],
    "add-skill": [
        (["{exp_up}", "--task", "steps"], "not an experiment directory"),
        (["{run}", "--task", "steps"], "not an experiment directory"),
    ],
}


def _code(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exit:  # argparse's errors
        return exit.code


@pytest.mark.parametrize("command,args,fragment", [
    (command, args, fragment) for command, cases in CASES.items() for args, fragment in cases],
    ids=lambda v: " ".join(v) if isinstance(v, list) else str(v)[:20])
def test_bad_input_is_one_clean_error_line(world, command, args, fragment, capsys):
    before = sorted(p.name for p in Path(world["run"]).rglob("*"))
    argv = [command, *(a.format(**world) for a in args)]
    assert _code(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    assert err.startswith(f"plaid {command}: error:") and fragment in err, err
    assert sorted(p.name for p in Path(world["run"]).rglob("*")) == before  # nothing written
    assert not Path(world["new"]).exists()


def test_plot_writes_over_its_own_png_and_never_over_a_foreign_file(world, tmp_path, capsys):
    png = tmp_path / "curves.png"
    assert main(["plot", world["run"], "--out", str(png)]) == 0
    first = png.read_bytes()
    assert main(["plot", world["run"], "--out", str(png), "--x", "steps"]) == 0  # its own
    assert png.read_bytes() != first
    png.write_bytes(b"edited by hand")  # now it is not plaid's any more
    assert main(["plot", world["run"], "--out", str(png)]) == 2
    assert png.read_bytes() == b"edited by hand"
    assert main(["plot", world["run"], "--out", str(png), "--force"]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_python_api_refuses_bad_input(world):
    import gymnasium as gym

    import plaid

    with pytest.raises(CheckpointError, match="worst"):
        plaid.Policy.load(world["run"], which="worst")
    policy = plaid.Policy.load(world["run"])
    for obs in (np.full(104, np.nan), np.array([None] * 104, dtype=object),
                np.array(["a"] * 104), np.zeros(54)):
        with pytest.raises(ValueError, match="observations"):
            policy.predict(obs)
    with pytest.raises(TypeError, match="dict"):
        gym.make("plaid/Biped-flat-v0").reset(options=5)
    env = gym.make("plaid/Biped-flat-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="finite"):
        env.step(np.full(11, np.nan))
    action = np.zeros(11)
    action[[0, 3, 7]] = (100.0, -1e30, 1.5)
    info = env.step(action)[-1]
    assert info["actions_clipped"] == 3  # clipped to [-1, 1], and counted
    assert env.step(np.ones(11))[-1]["actions_clipped"] == 0
    env.close()
    with pytest.raises(TypeError, match="EnvConfig"):
        gym.make("plaid/Biped-flat-v0", config="x")
