"""SIGINT and SIGTERM during training: a checkpoint at the end of the update in progress, one
line naming the resume command, exit 128 + the signal's number (130, 143), and a resume that
gives the uninterrupted result."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys

import pytest

from plaid.cli import main

from test_trainer import (CLI_ARGS, CLI_UPDATES, STEPS_PER_UPDATE, _checkpoint_updates,
                           _logged_updates, assert_same_weights, weights)

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("signals") / "a"
    assert main(["train", "--out", str(out), *CLI_ARGS]) == 0
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_saves_the_run_and_a_resume_matches_the_uninterrupted_run(
        uninterrupted, tmp_path, capsys, signal_when, sig):
    out = tmp_path / "b"
    env = dict(os.environ, OMP_NUM_THREADS="1")
    proc = subprocess.Popen([sys.executable, "-m", "plaid", "train", "--out", str(out),
                             *CLI_ARGS], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    progress = out / "progress.csv"
    err = signal_when(proc, lambda: len(_logged_updates(progress)) >= 3,
                      lambda: proc.send_signal(sig))
    assert proc.returncode == 128 + sig  # 130 for SIGINT, 143 for SIGTERM, as a shell says
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1, lines
    assert lines[0].startswith("plaid train: stopped by " + signal.Signals(sig).name)
    assert f"resume with plaid train --out {out} --resume" in lines[0]
    # the checkpoint is the end of the last update logged: nothing is lost or repeated
    done = _checkpoint_updates(out / "checkpoints" / "latest.pt")
    assert done == max(_logged_updates(progress)) < CLI_UPDATES

    capsys.readouterr()
    assert main(["train", "--out", str(out), "--resume", "--no-progress"]) == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["steps"] == STEPS_PER_UPDATE * CLI_UPDATES
    assert_same_weights(weights(uninterrupted), weights(out))
    assert _logged_updates(progress) == list(range(1, CLI_UPDATES + 1))


# The default networks and a batch large enough for MKL to split matrix products over threads:
# there a resume with 2 threads differs from the uninterrupted run by about 1e-6 unless MKL
# runs in its conditional-numerical-reproducibility mode (README, docs/DECISIONS.md).
WIDE_ARGS = ["--steps", "8192", "--set", "num_envs=64", "--set", "ppo.num_steps=16",
             "--set", "ppo.epochs=2", "--set", "ppo.minibatch_size=512",
             "--set", "eval_every=4096", "--set", "eval_episodes=2", "--set", "eval_seconds=0.5",
             "--set", "checkpoint_every=2048", "--set", "torch_threads=2", "--no-progress"]


def test_with_two_threads_a_resume_is_exact_under_mkl_cbwr_compatible(tmp_path, signal_when):
    env = dict(os.environ, MKL_CBWR="COMPATIBLE")
    plaid = [sys.executable, "-m", "plaid", "train"]
    a, b = tmp_path / "a", tmp_path / "b"
    subprocess.run(plaid + ["--out", str(a), *WIDE_ARGS], env=env, check=True,
                   capture_output=True)
    proc = subprocess.Popen(plaid + ["--out", str(b), *WIDE_ARGS], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    signal_when(proc, lambda: len(_logged_updates(b / "progress.csv")) >= 2,
                lambda: proc.send_signal(signal.SIGINT))
    assert proc.returncode == 130
    subprocess.run(plaid + ["--out", str(b), "--resume", "--no-progress"], env=env, check=True,
                   capture_output=True)
    assert_same_weights(weights(a), weights(b))
