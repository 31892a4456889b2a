"""The trainer on tiny runs: outputs, determinism, resume after a kill, checkpoints, transfer,
and the evaluator's score."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml

from plaid.algos.ppo import PPOConfig
from plaid.cli import main
from plaid.config import load_yaml, parse_yaml, to_dict
from plaid.envs.config import EnvConfig
from plaid.envs.vector import BipedVectorEnv
from plaid.networks import NetConfig
from plaid.task.reward import TERMS
from plaid.train import runner
from plaid.train.checkpoint import (FORMAT, VERSION, CheckpointError, load_checkpoint, resolve,
                                    save_checkpoint)
from plaid.train.evaluate import Evaluator
from plaid.train.config import evaluation_seed
from plaid.train.loading import load_networks
from plaid.train.runner import TrainConfig, Trainer

STEPS_PER_UPDATE = 4 * 16
TINY = TrainConfig(
    task="flat", num_envs=4, total_steps=STEPS_PER_UPDATE * 6,
    ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64), net=NetConfig(hidden=(32, 32)),
    eval_every=STEPS_PER_UPDATE * 3, eval_episodes=2, eval_seconds=0.5, checkpoint_every=STEPS_PER_UPDATE * 2,
    torch_threads=1, physics_threads=1,
)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def train(config: TrainConfig, out: Path) -> dict:
    return Trainer(config, out).run(progress=False)


def weights(run: Path, which: str = "latest") -> dict[str, torch.Tensor]:
    data = load_checkpoint(run / "checkpoints" / f"{which}.pt")
    out = {f"policy.{k}": v for k, v in data["algo"]["policy"].items()}
    out.update({f"value.{k}": v for k, v in data["algo"]["value"].items()})
    return out


def assert_same_weights(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), f"{k} differs"


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / "tiny"
    summary = train(TINY, out)
    return out, summary


# --- a tiny run's outputs ------------------------------------------------------------------------


def test_tiny_run_writes_config_logs_and_checkpoints(tiny_run):
    out, summary = tiny_run
    assert sorted(p.name for p in out.iterdir()) == [
        "checkpoints", "config.yaml", "eval.csv", "progress.csv", "tb"]
    # config.yaml is the run's config
    assert load_yaml(out / "config.yaml", TrainConfig) == TINY

    rows = read_csv(out / "progress.csv")
    assert [int(r["updates"]) for r in rows] == [1, 2, 3, 4, 5, 6]
    assert [int(r["steps"]) for r in rows] == [STEPS_PER_UPDATE * k for k in range(1, 7)]
    for col in ("reward", *TERMS, "steps_per_s", "policy_loss", "value_loss", "approx_kl",
                "clip_fraction", "entropy", "falls", "episodes"):
        assert col in rows[0], col
        assert all(np.isfinite(float(r[col])) for r in rows), col
    assert all(float(r["steps_per_s"]) > 0 for r in rows)
    assert all(0 <= float(r["reward"]) <= 1 for r in rows)

    evals = read_csv(out / "eval.csv")
    assert [int(r["steps"]) for r in evals] == [STEPS_PER_UPDATE * 3, STEPS_PER_UPDATE * 6]
    for r in evals:
        assert 0 <= float(r["score"]) <= 1 and 0 <= float(r["fall_rate"]) <= 1
        assert int(r["episodes"]) == 2
        assert all(f"term_{k}" in r for k in TERMS)

    events = list((out / "tb").glob("events.out.tfevents.*"))
    assert events and all(e.stat().st_size > 0 for e in events)

    assert sorted(p.name for p in (out / "checkpoints").iterdir()) == ["best.pt", "latest.pt"]
    latest = load_checkpoint(out / "checkpoints" / "latest.pt",
                             require=("policy_spec", "value_spec", "algo", "env", "rng", "trainer"))
    assert latest["which"] == "latest"
    assert latest["trainer"]["updates"] == 6 and latest["trainer"]["steps"] == TINY.total_steps
    assert latest["trainer"]["config"] == to_dict(TINY)
    best = load_checkpoint(out / "checkpoints" / "best.pt")
    assert best["which"] == "best"
    assert best["trainer"]["best_score"] == pytest.approx(
        max(float(r["score"]) for r in evals), abs=1e-5)

    assert summary["steps"] == TINY.total_steps and summary["updates"] == 6
    assert summary["score"] == pytest.approx(float(evals[-1]["score"]), abs=1e-5)
    assert 0 <= summary["score"] <= 1 and 0 <= summary["fall_rate"] <= 1
    assert summary["best_score"] >= summary["score"]
    assert summary["run"] == str(out)


def test_tensorboard_events_hold_the_training_and_eval_scalars(tiny_run):
    ea = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    acc = ea.EventAccumulator(str(tiny_run[0] / "tb"))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"train/reward", "train/policy_loss", "train/approx_kl", "eval/score"} <= tags
    assert [e.step for e in acc.Scalars("train/reward")] == [
        STEPS_PER_UPDATE * k for k in range(1, 7)]
    assert [e.step for e in acc.Scalars("eval/score")] == [STEPS_PER_UPDATE * 3,
                                                           STEPS_PER_UPDATE * 6]


# --- determinism ---------------------------------------------------------------------------------


def test_same_seed_same_weights_other_seed_other_weights(tiny_run, tmp_path):
    base = dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE * 2, eval_every=0)
    train(base, tmp_path / "a")
    train(base, tmp_path / "b")
    train(dataclasses.replace(base, seed=1), tmp_path / "c")
    a, b, c = (weights(tmp_path / n) for n in "abc")
    assert_same_weights(a, b)
    assert any(not torch.equal(a[k], c[k]) for k in a)
    pa, pb = read_csv(tmp_path / "a" / "progress.csv"), read_csv(tmp_path / "b" / "progress.csv")
    assert [r["policy_loss"] for r in pa] == [r["policy_loss"] for r in pb]


# --- resume --------------------------------------------------------------------------------------


class _Killed(Exception):
    pass


def test_resume_after_an_interruption_matches_the_uninterrupted_run(tmp_path, monkeypatch):
    """In-process: the run dies right after logging update 5 (its last checkpoint is update 4)."""
    train(TINY, tmp_path / "a")
    _interrupted_run(tmp_path / "b", monkeypatch)
    assert load_checkpoint(tmp_path / "b/checkpoints/latest.pt")["trainer"]["updates"] == 4
    assert [int(r["updates"]) for r in read_csv(tmp_path / "b/progress.csv")] == [1, 2, 3, 4, 5]
    stale = tmp_path / "b/checkpoints/.latest.k1ll3d.tmp.pt"  # what a SIGKILL mid-write leaves
    stale.write_bytes(b"half a checkpoint")

    summary = Trainer(TINY, tmp_path / "b", resume=True).run(progress=False)
    assert not stale.exists()
    assert summary["steps"] == TINY.total_steps and summary["updates"] == 6
    assert_same_weights(weights(tmp_path / "a"), weights(tmp_path / "b"))
    pa, pb = read_csv(tmp_path / "a/progress.csv"), read_csv(tmp_path / "b/progress.csv")
    assert [int(r["updates"]) for r in pb] == [1, 2, 3, 4, 5, 6]
    for col in ("policy_loss", "value_loss", "reward", "approx_kl", "episodes"):
        assert [r[col] for r in pa] == [r[col] for r in pb], col
    ea, eb = read_csv(tmp_path / "a/eval.csv"), read_csv(tmp_path / "b/eval.csv")
    assert [(r["steps"], r["score"]) for r in ea] == [(r["steps"], r["score"]) for r in eb]


def _interrupted_run(out: Path, monkeypatch, config: TrainConfig = TINY, after: int = 5) -> None:
    """``config`` trained into ``out`` until it dies right after logging update ``after``."""
    real_log = runner.RunLogger.log

    def log_then_die(self, row, stream="train"):
        real_log(self, row, stream)
        if stream == "train" and row["updates"] == after:
            raise _Killed

    monkeypatch.setattr(runner.RunLogger, "log", log_then_die)
    with pytest.raises(_Killed):
        train(config, out)
    monkeypatch.undo()


def test_tensorboard_keeps_the_checkpoint_step_after_resume(tmp_path, monkeypatch):
    ea = pytest.importorskip("tensorboard.backend.event_processing.event_accumulator")
    cfg = dataclasses.replace(TINY, eval_every=STEPS_PER_UPDATE * 2)  # evals at 2, 4, 6
    _interrupted_run(tmp_path / "b", monkeypatch, cfg)  # last checkpoint: update 4 (256 steps)
    # TensorBoard reads event files in name order, and a name starts with the writer's second:
    # a resume in the same process within the same second can sort before the run it resumes
    # (a real resume is a new process, seconds later)
    time.sleep(1.1)
    Trainer(cfg, tmp_path / "b", resume=True).run(progress=False)
    # the CSV logs are complete ...
    assert [int(r["steps"]) for r in read_csv(tmp_path / "b/eval.csv")] == [128, 256, 384]
    acc = ea.EventAccumulator(str(tmp_path / "b/tb"))
    acc.Reload()
    # ... and so must TensorBoard's be: one point per update and per evaluation
    assert [e.step for e in acc.Scalars("train/reward")] == [
        STEPS_PER_UPDATE * k for k in range(1, 7)]
    assert [e.step for e in acc.Scalars("eval/score")] == [128, 256, 384]


def test_resuming_a_finished_run_adds_no_evaluation(tiny_run, tmp_path):
    run = tmp_path / "copy"
    shutil.copytree(tiny_run[0], run)
    before = read_csv(run / "eval.csv")
    summary = Trainer(TINY, run, resume=True).run(progress=False)
    assert summary["steps"] == TINY.total_steps
    assert read_csv(run / "eval.csv") == before


CLI_UPDATES = 20
CLI_ARGS = [
    "--steps", str(STEPS_PER_UPDATE * CLI_UPDATES),
    "--set", "num_envs=4", "--set", "ppo.num_steps=16", "--set", "ppo.epochs=1",
    "--set", "ppo.minibatch_size=64", "--set", "net.hidden=[32,32]",
    "--set", f"eval_every={STEPS_PER_UPDATE * 10}", "--set", "eval_episodes=2",
    "--set", "eval_seconds=0.5", "--set", f"checkpoint_every={STEPS_PER_UPDATE * 5}",
    "--set", "torch_threads=1", "--set", "physics_threads=1", "--no-progress",
]


def _checkpoint_updates(path: Path) -> int | None:
    try:
        return int(load_checkpoint(path)["trainer"]["updates"])
    except CheckpointError:
        return None


def _logged_updates(path: Path) -> list[int]:
    if not path.is_file():
        return []
    lines = path.read_text().splitlines()
    return [int(r["updates"]) for r in csv.DictReader(lines)
            if (r.get("updates") or "").isdigit()]


@pytest.mark.slow
def test_resume_after_sigkill_matches_the_uninterrupted_run(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["train", "--out", str(a), *CLI_ARGS]) == 0

    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "plaid.cli", "train", "--out", str(b),
                             *CLI_ARGS], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    latest, progress = b / "checkpoints" / "latest.pt", b / "progress.csv"
    deadline = time.monotonic() + 120
    try:
        while True:
            if proc.poll() is not None:
                out, err = proc.communicate()
                pytest.fail(f"the run ended (rc {proc.returncode}) before it could be killed:\n"
                            f"{out.decode()}\n{err.decode()}")
            assert time.monotonic() < deadline, "no checkpoint with later progress in time"
            done = _checkpoint_updates(latest) if latest.is_file() else None
            logged = _logged_updates(progress)
            if done is not None and logged and max(logged) > done:
                proc.send_signal(signal.SIGKILL)
                break
            time.sleep(0.005)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
    assert proc.returncode == -signal.SIGKILL
    done, logged = _checkpoint_updates(latest), _logged_updates(progress)
    assert done is not None and done < CLI_UPDATES
    assert max(logged) > done, "the kill must leave progress rows after the last checkpoint"

    capsys.readouterr()
    assert main(["train", "--out", str(b), "--resume", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["steps"] == STEPS_PER_UPDATE * CLI_UPDATES

    assert_same_weights(weights(a), weights(b))
    rows_a, rows_b = read_csv(a / "progress.csv"), read_csv(b / "progress.csv")
    updates_b = [int(r["updates"]) for r in rows_b]
    assert len(updates_b) == len(set(updates_b)), "duplicated updates in progress.csv"
    assert updates_b == list(range(1, CLI_UPDATES + 1))
    assert [r["policy_loss"] for r in rows_a] == [r["policy_loss"] for r in rows_b]
    steps_b = [int(r["steps"]) for r in read_csv(b / "eval.csv")]
    assert len(steps_b) == len(set(steps_b))


# --- checkpoint errors ---------------------------------------------------------------------------


def test_missing_checkpoint_names_the_path(tmp_path):
    path = tmp_path / "nope" / "latest.pt"
    with pytest.raises(CheckpointError, match="no checkpoint") as exc:
        load_checkpoint(path)
    assert str(path) in str(exc.value)


def test_truncated_checkpoint_is_rejected(tiny_run, tmp_path):
    data = (tiny_run[0] / "checkpoints" / "latest.pt").read_bytes()
    path = tmp_path / "half.pt"
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(CheckpointError) as exc:
        load_checkpoint(path)
    assert str(path) in str(exc.value)


class _Payload:
    """A pickle whose loading runs code: it creates ``marker``."""

    def __init__(self, marker: Path):
        self.marker = str(marker)

    def __reduce__(self):
        return (exec, (f"open({self.marker!r}, 'w').close()",))


def test_malicious_pickle_is_rejected_without_running_its_code(tmp_path):
    marker = tmp_path / "pwned"
    path = tmp_path / "evil.pt"
    torch.save({"format": FORMAT, "version": VERSION, "algo": _Payload(marker)}, path)
    with pytest.raises(CheckpointError) as exc:
        load_checkpoint(path)
    assert str(path) in str(exc.value)
    assert not marker.exists()

    # the payload is live: an unsafe load would have run it
    control = tmp_path / "control"
    torch.save({"x": _Payload(control)}, tmp_path / "control.pt")
    torch.load(tmp_path / "control.pt", weights_only=False)
    assert control.exists()


def test_plain_torch_file_that_is_not_a_checkpoint(tmp_path):
    torch.save({"weights": torch.zeros(3)}, tmp_path / "other.pt")
    with pytest.raises(CheckpointError, match="not a plaid checkpoint"):
        load_checkpoint(tmp_path / "other.pt")
    save_checkpoint(tmp_path / "v.pt", {"a": 1})
    data = load_checkpoint(tmp_path / "v.pt")
    assert data["a"] == 1 and data["format"] == FORMAT
    with pytest.raises(CheckpointError, match="lacks b, c"):
        load_checkpoint(tmp_path / "v.pt", require=("a", "b", "c"))
    torch.save({"format": FORMAT, "version": VERSION + 1}, tmp_path / "future.pt")
    with pytest.raises(CheckpointError, match="version"):
        load_checkpoint(tmp_path / "future.pt")


def test_save_checkpoint_leaves_no_temporary_files(tmp_path):
    save_checkpoint(tmp_path / "ck" / "x.pt", {"t": torch.ones(2)})
    save_checkpoint(tmp_path / "ck" / "x.pt", {"t": torch.zeros(2)})
    assert [p.name for p in (tmp_path / "ck").iterdir()] == ["x.pt"]
    assert torch.equal(load_checkpoint(tmp_path / "ck" / "x.pt")["t"], torch.zeros(2))


def test_resume_with_a_changed_config_names_the_fields(tiny_run, tmp_path):
    run = tmp_path / "copy"
    shutil.copytree(tiny_run[0], run)
    before = (run / "progress.csv").read_text()
    changed = dataclasses.replace(TINY, seed=5, ppo=dataclasses.replace(TINY.ppo, lr=1e-3))
    with pytest.raises(CheckpointError) as exc:
        Trainer(changed, run, resume=True)
    msg = str(exc.value)
    assert "seed" in msg and "ppo" in msg and "different config" in msg
    assert "task" not in msg and "num_envs" not in msg
    assert (run / "progress.csv").read_text() == before  # nothing touched

    with pytest.raises(CheckpointError, match="latest.pt"):
        Trainer(TINY, tmp_path / "empty", resume=True)


def test_resume_with_a_changed_config_on_the_command_line(tiny_run, tmp_path, capsys):
    run = tmp_path / "copy"
    shutil.copytree(tiny_run[0], run)
    assert main(["train", "--out", str(run), "--resume", "--set", "eval_episodes=3",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "eval_episodes" in err and "different config" in err
    assert "--set eval_episodes would make it" in err
    # the run's own task and another budget: only the flag that changes it is named
    task = TINY.task
    assert main(["train", "--out", str(run), "--resume", "--task", task, "--minutes", "7",
                 "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "and --minutes would make it a different config (minutes differ)" in err
    assert "--task" not in err


def test_a_run_written_before_eval_terrains_resumes_with_fixed_terrains(tiny_run, tmp_path):
    # a run of the code before the field: no eval_terrains in its config.yaml or checkpoint,
    # no evaluation count in its trainer state; every evaluation was on eval_seed's terrains
    run = tmp_path / "old"
    shutil.copytree(tiny_run[0], run)
    saved = parse_yaml((run / "config.yaml").read_text())
    del saved["eval_terrains"]
    (run / "config.yaml").write_text(yaml.safe_dump(saved, sort_keys=False))  # as runs were
    path = run / "checkpoints" / "latest.pt"
    data = load_checkpoint(path)
    del data["trainer"]["config"]["eval_terrains"], data["trainer"]["evaluations"]
    save_checkpoint(path, data)
    old = dataclasses.replace(TINY, eval_terrains="fixed")
    trainer = Trainer(old, run, resume=True)
    assert trainer.state.evaluations == 0 and trainer.config.eval_terrains == "fixed"
    with pytest.raises(CheckpointError, match="eval_terrains"):  # not what it was written with
        Trainer(TINY, run, resume=True)
    assert main(["train", "--out", str(run), "--resume", "--no-progress"]) == 0
    assert parse_yaml((run / "config.yaml").read_text()) == saved  # its config untouched


def test_resolve_prefers_best_then_latest(tiny_run, tmp_path):
    run = tmp_path / "copy"
    shutil.copytree(tiny_run[0], run)
    ck = run / "checkpoints"
    assert resolve(run) == ck / "best.pt"
    assert resolve(run, "latest") == ck / "latest.pt"
    assert resolve(ck / "latest.pt") == ck / "latest.pt"  # a file is itself
    (ck / "best.pt").unlink()
    assert resolve(run) == ck / "latest.pt"
    (ck / "latest.pt").unlink()
    with pytest.raises(CheckpointError) as exc:
        resolve(run)
    assert str(run) in str(exc.value)


# --- transfer ------------------------------------------------------------------------------------


def test_init_min_std_raises_only_the_dimensions_below_it(tiny_run, tmp_path):
    run = tiny_run[0]
    blind_policy, _, _ = load_networks(run)
    init_std = blind_policy.log_std.detach().exp()  # about e^-1 = 0.37 after a few updates
    floor = float(init_std.median())
    cfg = dataclasses.replace(TINY, init=str(run), total_steps=STEPS_PER_UPDATE, eval_every=0,
                              init_min_std=floor)
    got = Trainer(cfg, tmp_path / "floored").algo.policy.log_std.detach().exp()
    torch.testing.assert_close(got, torch.clamp(init_std, min=floor))
    assert (got >= floor - 1e-6).all() and (got > init_std).any()
    kept = Trainer(dataclasses.replace(cfg, init_min_std=0.0), tmp_path / "kept")
    assert torch.equal(kept.algo.policy.log_std.detach().exp(), init_std)
    with pytest.raises(ValueError, match="init_min_std"):
        dataclasses.replace(cfg, init_min_std=-0.1)


def test_a_run_from_a_number_like_path_reads_its_config_back(tiny_run, tmp_path, monkeypatch):
    # `1e5` is a string to YAML 1.1 (PyYAML writes it bare) and a number to YAML 1.2, which
    # plaid reads: config.yaml is written to read back as the same config
    shutil.copytree(tiny_run[0], tmp_path / "1e5")
    monkeypatch.chdir(tmp_path)
    cfg = dataclasses.replace(TINY, init="1e5", total_steps=STEPS_PER_UPDATE, eval_every=0)
    Trainer(cfg, tmp_path / "from_1e5")
    assert load_yaml(tmp_path / "from_1e5" / "config.yaml", TrainConfig) == cfg


def test_transfer_blind_to_sighted_keeps_the_function(tiny_run, tmp_path):
    run = tiny_run[0]
    cfg = dataclasses.replace(TINY, init=str(run), task="incline",
                              net=NetConfig(kind="sighted", hidden=(32, 32)),
                              total_steps=STEPS_PER_UPDATE, eval_every=0)
    trainer = Trainer(cfg, tmp_path / "sighted")
    policy, value = trainer.algo.policy, trainer.algo.value
    assert policy.kind == "sighted" and value.kind == "sighted"
    assert policy.spec()["kind"] == "sighted" and policy.obs_dim == 104

    blind_policy, blind_value, _ = load_networks(run)
    assert blind_policy.kind == "blind"
    obs = torch.from_numpy(trainer.obs)
    terrain = obs[:, 54:]
    assert float(terrain.max() - terrain.min()) > 0.05  # incline heights reach the net
    g = torch.Generator().manual_seed(0)
    random_obs = obs + torch.randn(obs.shape, generator=g)
    with torch.no_grad():
        for x in (obs, random_obs):
            assert torch.equal(policy(x), blind_policy(x))
            assert torch.equal(value(x), blind_value(x))
            assert torch.equal(policy.std, blind_policy.std)

    summary = trainer.run(progress=False)
    assert summary["task"] == "incline"
    spec = load_checkpoint(tmp_path / "sighted/checkpoints/latest.pt")["policy_spec"]
    assert spec["kind"] == "sighted"
    with pytest.raises(CheckpointError, match="blind"):
        load_networks(tmp_path / "sighted", "blind")


# --- the evaluator -------------------------------------------------------------------------------

EVAL_ENV = EnvConfig(episode_seconds=15.0, action_mode="residual")


def zeros(obs: np.ndarray) -> np.ndarray:
    """Residual 0: the reference pose."""
    return np.zeros((obs.shape[0], 11))


def collapse(obs: np.ndarray) -> np.ndarray:
    """Every joint 0.5 rad off the reference: the biped falls within about a second."""
    return np.ones((obs.shape[0], 11))


def _episode_by_hand(policy, seconds: float, seed: int) -> tuple[float, bool, int]:
    env = BipedVectorEnv(1, dataclasses.replace(EVAL_ENV, episode_seconds=seconds),
                         num_threads=1, seed=seed)
    obs, _ = env.reset(seed=seed)
    total, steps = 0.0, 0
    while True:
        obs, reward, terminated, truncated, _ = env.step(policy(obs))
        total += float(reward[0])
        steps += 1
        if terminated[0] or truncated[0]:
            return total, bool(terminated[0]), steps


def test_evaluator_scores_are_fractions(tiny_run):
    from plaid.train.runner import load_policy

    act, _ = load_policy(str(tiny_run[0]))
    for policy in (act, zeros, collapse):
        result = Evaluator(EVAL_ENV, "flat", 3, 1.0, seed=11, num_threads=1)(policy)
        assert len(result["scores"]) == 3
        assert all(0.0 <= s <= 1.0 for s in result["scores"])
        assert 0.0 <= result["score"] <= 1.0 and 0.0 <= result["fall_rate"] <= 1.0
        assert result["score"] == pytest.approx(np.mean(result["scores"]), abs=1e-4)


def test_a_policy_that_falls_at_once_scores_near_zero():
    result = Evaluator(EVAL_ENV, "flat", 2, 10.0, seed=3, num_threads=1)(collapse)
    assert result["fall_rate"] == 1.0
    assert result["score"] < 0.05
    assert result["seconds"] < 2.0  # the episodes ended at the fall, not at the time limit


def test_score_is_the_sum_of_rewards_over_the_full_length_by_hand():
    # a full 0.5 s episode (15 steps at 30 Hz) and one that falls within 3 s (90 steps)
    for policy, seconds in ((zeros, 0.5), (collapse, 3.0)):
        total, fell, steps = _episode_by_hand(policy, seconds, seed=7)
        result = Evaluator(EVAL_ENV, "flat", 1, seconds, seed=7, num_threads=1)(policy)
        assert result["score"] == pytest.approx(total / (seconds * 30), rel=1e-9)
        assert result["fall_rate"] == float(fell)
        assert result["seconds"] == pytest.approx(steps / 30)
    assert fell and steps < 90  # the second episode did end in a fall


def test_evaluator_same_seed_same_result():
    a = Evaluator(EVAL_ENV, "steps", 2, 1.0, seed=5, num_threads=1)
    b = Evaluator(EVAL_ENV, "steps", 2, 1.0, seed=5, num_threads=1)
    ra, rb, ra2 = a(zeros), b(zeros), a(zeros)
    assert ra == rb == ra2
    rc = Evaluator(EVAL_ENV, "steps", 2, 1.0, seed=6, num_threads=1)(zeros)
    assert rc["scores"] != ra["scores"]
    # a seed for one call gives that seed's terrains, and the next call is back on its own
    assert a.evaluate(zeros, seed=6)["steps"] == rc and a(zeros) == ra


def test_evaluator_records_trajectories():
    result = Evaluator(EVAL_ENV, "flat", 2, 0.5, seed=5, num_threads=1)(zeros, record=True)
    assert result["trajectory"].shape == (2, 16, 14)
    assert len(result["profiles"]) == 2


class _Scripted:
    """An evaluator that returns the next of a list of (success, score) results."""

    def __init__(self, results):
        self.results = list(results)
        self.seeds = []

    def evaluate(self, policy, seed=None):
        self.seeds.append(seed)
        success, score = self.results.pop(0)
        return {"flat": {"task": "flat", "episodes": 2, "success": success, "score": score,
                         "fall_rate": 0.0, "distance": 1.0, "speed": 1.0, "seconds": 0.5,
                         "terms": {k: 0.5 for k in TERMS}}}


def test_best_is_chosen_by_success_with_the_score_breaking_ties(tmp_path):
    config = dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE * 5, eval_every=STEPS_PER_UPDATE,
                                 checkpoint_every=STEPS_PER_UPDATE * 100)
    trainer = Trainer(config, tmp_path / "run")
    # a high score earned without success, then success with a low score, then a tie on
    # success with a higher score, then a tie with a lower score, then less success
    trainer.evaluator = _Scripted([(0.0, 0.82), (0.5, 0.30), (0.5, 0.40), (0.5, 0.35),
                                   (0.4, 0.90)])
    trainer.run(progress=False)
    best = load_checkpoint(tmp_path / "run" / "checkpoints" / "best.pt")["trainer"]
    assert (best["best_success"], best["best_score"]) == (0.5, 0.40)
    assert best["steps"] == 3 * STEPS_PER_UPDATE
    evals = read_csv(tmp_path / "run" / "eval.csv")
    assert [float(r["success"]) for r in evals] == [0.0, 0.5, 0.5, 0.5, 0.4]


def test_a_run_stops_when_its_skill_is_learned_and_says_so(tmp_path):
    config = dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE * 6, eval_every=STEPS_PER_UPDATE,
                                 checkpoint_every=STEPS_PER_UPDATE * 100, stop_success=0.9,
                                 stop_patience=2)
    trainer = Trainer(config, tmp_path / "run")
    # reached, missed, reached, reached: the rule fires at the fourth evaluation
    trainer.evaluator = _Scripted([(1.0, 0.5), (0.5, 0.5), (0.9, 0.5), (1.0, 0.6), (0.0, 0.0)])
    summary = trainer.run(progress=False)
    assert summary["stopped"] == "learned" and summary["steps"] == 4 * STEPS_PER_UPDATE
    assert len(read_csv(tmp_path / "run" / "eval.csv")) == 4
    # resumed, a learned run trains no further
    again = Trainer(config, tmp_path / "run", resume=True)
    assert again.learned and again.run(progress=False)["steps"] == 4 * STEPS_PER_UPDATE
    # without the rule the budget ends the run
    plain = dataclasses.replace(config, stop_success=0.0)
    trainer = Trainer(plain, tmp_path / "plain")
    trainer.evaluator = _Scripted([(1.0, 0.5)] * 6)
    assert trainer.run(progress=False)["stopped"] == "budget"


def test_the_pooled_rule_stops_on_the_success_of_the_last_evaluations_together(tmp_path):
    config = dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE * 8, eval_every=STEPS_PER_UPDATE,
                                 checkpoint_every=STEPS_PER_UPDATE, stop_success=0.9,
                                 stop_patience=2, stop_rule="pooled")
    # means of the last two: -, 0.7, 0.7, 0.85, 0.9 (1.0 and 0.8: 9 of 10 episodes): it fires
    # at the fifth, where the streak rule (0.8 < 0.9) would train on
    script = [(0.6, 0.5), (0.8, 0.5), (0.6, 0.5), (1.0, 0.5), (0.8, 0.5), (1.0, 0.5)]
    trainer = Trainer(config, tmp_path / "run")
    trainer.evaluator = _Scripted(script)
    summary = trainer.run(progress=False)
    assert summary["stopped"] == "learned" and summary["steps"] == 5 * STEPS_PER_UPDATE
    assert trainer.state.recent_success == [1.0, 0.8]
    # resumed after the fourth evaluation, the window comes back with it: the fifth fires
    trainer = Trainer(config, tmp_path / "cut")
    trainer.evaluator = _Scripted(script)
    trainer.run(progress=False, stop_when=lambda result: result["steps"] >= 4 * STEPS_PER_UPDATE)
    resumed = Trainer(config, tmp_path / "cut", resume=True)
    assert resumed.state.recent_success == [0.6, 1.0] and not resumed.learned
    resumed.evaluator = _Scripted(script[4:])
    assert resumed.run(progress=False)["steps"] == 5 * STEPS_PER_UPDATE
    # the first evaluation alone never stops a run, however good
    one = Trainer(config, tmp_path / "one")
    one.evaluator = _Scripted([(1.0, 0.5)] * 8)
    assert one.run(progress=False)["steps"] == 2 * STEPS_PER_UPDATE
    with pytest.raises(ValueError,
                       match="stop_rule must be one of streak, pooled, confirm, got 'mean'"):
        dataclasses.replace(config, stop_rule="mean")


def test_the_confirm_rule_evaluates_a_policy_at_the_bar_again_and_pools_its_episodes(tmp_path):
    config = dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE * 8, eval_every=STEPS_PER_UPDATE,
                                 checkpoint_every=STEPS_PER_UPDATE * 100, stop_success=0.9,
                                 stop_patience=3, stop_rule="confirm")
    # update 1: 0.8, below the bar, no repeat; update 2: 1.0, repeated twice at 0.8 and 0.8,
    # (1.0 + 0.8 + 0.8) / 3 = 0.867 < 0.9; update 3: 1.0, repeated at 1.0 and 0.8, 0.933:
    # learned. The repeats' scores (0.9) are higher, but a repeat never chooses best
    script = [(0.8, 0.5), (1.0, 0.5), (0.8, 0.9), (0.8, 0.9), (1.0, 0.6), (1.0, 0.9),
              (0.8, 0.9)]
    trainer = Trainer(config, tmp_path / "run")
    trainer.evaluator = _Scripted(script)
    summary = trainer.run(progress=False)
    assert summary["stopped"] == "learned" and summary["steps"] == 3 * STEPS_PER_UPDATE
    assert trainer.state.recent_success == [1.0, 1.0, 0.8]
    assert (summary["success"], summary["score"]) == (1.0, 0.6)  # the evaluation, not a repeat
    assert len(set(trainer.evaluator.seeds)) == 7  # every repeat on terrains of its own
    evals = read_csv(tmp_path / "run" / "eval.csv")
    assert [int(float(r["repeat"])) for r in evals] == [0, 0, 1, 1, 0, 1, 1]
    best = load_checkpoint(tmp_path / "run" / "checkpoints" / "best.pt")["trainer"]
    assert (best["best_success"], best["best_score"]) == (1.0, 0.6)
    assert best["steps"] == 3 * STEPS_PER_UPDATE
    # a policy below the bar after one that failed its repeats leaves nothing to pool
    low = Trainer(config, tmp_path / "low")
    low.evaluator = _Scripted([(1.0, 0.5), (0.6, 0.5), (0.6, 0.5)] + [(0.8, 0.5)] * 7)
    assert low.run(progress=False)["stopped"] == "budget" and low.state.recent_success == [0.8]
    with pytest.raises(ValueError, match="needs eval_terrains 'fresh', got 'fixed'"):
        dataclasses.replace(config, eval_terrains="fixed")


def test_each_training_evaluation_has_its_own_terrains_and_resume_goes_on_counting(tmp_path):
    config = dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE * 3, eval_every=STEPS_PER_UPDATE,
                                 checkpoint_every=STEPS_PER_UPDATE, eval_seed=77)
    assert config.eval_terrains == "fresh"  # the default
    trainer = Trainer(config, tmp_path / "run")
    trainer.evaluator = _Scripted([(0.5, 0.5)] * 3)
    trainer.run(progress=False)
    fresh = [evaluation_seed(77, k) for k in range(3)]
    assert trainer.evaluator.seeds == fresh and fresh[0] == 77 and len(set(fresh)) == 3
    assert [int(r["seed"]) for r in read_csv(tmp_path / "run" / "eval.csv")] == fresh
    # resumed from its checkpoint, the run's next evaluation is the fourth, on the fourth's seed
    resumed = Trainer(config, tmp_path / "run", resume=True)
    assert resumed.state.evaluations == 3
    resumed.evaluator = _Scripted([(0.5, 0.5)])
    assert resumed._evaluate()["seed"] == evaluation_seed(77, 3)
    # fixed: every evaluation on eval_seed's terrains
    fixed = dataclasses.replace(config, eval_terrains="fixed")
    trainer = Trainer(fixed, tmp_path / "fixed")
    trainer.evaluator = _Scripted([(0.5, 0.5)] * 3)
    trainer.run(progress=False)
    assert trainer.evaluator.seeds == [77, 77, 77]


def test_evaluation_seeds_are_distinct_and_never_a_small_seed():
    seeds = [evaluation_seed(1000, k) for k in range(100)]
    assert seeds[0] == 1000 and len(set(seeds)) == 100
    assert all(s >= 2**16 for s in seeds[1:])  # never a scoring seed such as 2000 or 3000
    assert seeds == [evaluation_seed(1000, k) for k in range(100)]  # the same every time
    assert evaluation_seed(1001, 1) != seeds[1]


def test_eval_terrains_must_be_fresh_or_fixed():
    with pytest.raises(ValueError, match="eval_terrains must be one of fresh, fixed, got 'new'"):
        dataclasses.replace(TINY, eval_terrains="new")


def test_a_checkpoint_is_also_written_by_the_clock(tmp_path):
    # checkpoint_every beyond the budget: only the clock (every update, at 1e-9 s) writes one
    config = dataclasses.replace(TINY, eval_every=0, checkpoint_every=10**9,
                                 checkpoint_seconds=1e-9)
    trainer = Trainer(config, tmp_path / "run")
    saves = []
    save = trainer._save
    trainer._save = lambda which: saves.append((which, trainer.state.updates)) or save(which)
    trainer.run(progress=False)
    latest = [u for which, u in saves if which == "latest"]
    assert latest[:-1] == list(range(1, 7)) and latest[-1] == 6  # each update, then the end
    assert runner.RUNTIME_FIELDS.count("checkpoint_seconds") == 1  # it changes no result


def test_eval_episodes_zero_evaluates_nothing_and_keeps_the_final_weights_as_best(tmp_path):
    config = dataclasses.replace(TINY, eval_episodes=0)  # eval_every is still set: ignored
    trainer = Trainer(config, tmp_path / "run")
    assert trainer.evaluator is None
    summary = trainer.run(progress=False)
    assert summary["steps"] == TINY.total_steps and summary["eval_minutes"] == 0.0
    assert summary["success"] is None and summary["stopped"] == "budget"
    assert not (tmp_path / "run" / "eval.csv").exists() or \
        not read_csv(tmp_path / "run" / "eval.csv")
    assert_same_weights(weights(tmp_path / "run", "best"), weights(tmp_path / "run", "latest"))
    with pytest.raises(ValueError, match="eval_episodes must be an integer >= 0"):
        dataclasses.replace(TINY, eval_episodes=-1)
    with pytest.raises(ValueError, match="stop_success needs training evaluations"):
        dataclasses.replace(TINY, eval_episodes=0, stop_success=0.9)


@pytest.mark.parametrize("native, want", [(True, "bfloat16"), (False, "float32")])
def test_an_auto_update_dtype_is_resolved_and_written_as_the_dtype_used(native, want, tmp_path,
                                                                         monkeypatch):
    """A trainer resolves "auto" once, when it starts: its config, its run's config.yaml and
    its learner all hold the dtype this CPU gets, so the run says what it computed."""
    from plaid.algos import base

    monkeypatch.setattr(base, "native_bfloat16", lambda: native)
    config = dataclasses.replace(TINY, ppo=dataclasses.replace(
        TINY.ppo, update_dtype="auto"))
    trainer = Trainer(config, tmp_path / "run")
    assert trainer.config.ppo.update_dtype == want == trainer.algo.config.update_dtype
    assert trainer.config.distill.update_dtype == "float32"  # not auto: as it was
    written = parse_yaml((tmp_path / "run" / "config.yaml").read_text())
    assert written["ppo"]["update_dtype"] == want


def test_a_run_without_evaluations_has_no_best_yet(tmp_path):
    # None, not the state's -inf, which strict JSON cannot hold
    summary = train(dataclasses.replace(TINY, total_steps=STEPS_PER_UPDATE, eval_every=0,
                                        eval_episodes=0), tmp_path / "run")
    assert summary["best_success"] is None and summary["best_score"] is None
    json.dumps(summary, allow_nan=False)


def test_a_run_with_foothold_shaping_logs_its_hanging_soles(tmp_path, tiny_run):
    from plaid.task.shaping import TrainingShaping

    shaped = dataclasses.replace(TINY, task="gaps", total_steps=STEPS_PER_UPDATE * 2,
                                 eval_every=0, env=dataclasses.replace(
                                     TINY.env, training=TrainingShaping(foothold=0.25)))
    train(shaped, tmp_path / "shaped")
    rows = read_csv(tmp_path / "shaped" / "progress.csv")
    assert all(0 <= float(r["hanging_soles"]) <= 4 for r in rows)
    assert "hanging_soles" not in read_csv(tiny_run[0] / "progress.csv")[0]  # not charged


def test_an_interrupted_stage_crosses_process_boundaries():
    # a grid's worker sends it back to the grid: it must unpickle as itself
    import pickle

    err = runner.Interrupted("SIGINT", 1234, Path("runs/x"))
    back = pickle.loads(pickle.dumps(err))
    assert type(back) is runner.Interrupted and str(back) == str(err)
    assert (back.signal_name, back.steps, back.out_dir) == ("SIGINT", 1234, Path("runs/x"))
