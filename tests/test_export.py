"""plaid export: the ONNX file, run by onnxruntime, and the TorchScript file, run by
torch.jit.load, give plaid's actions within 1e-5, for a sighted and a blind policy; and the
command writes only a new file."""

from __future__ import annotations

import json

import numpy as np
import onnx
import onnxruntime
import pytest
import torch

import plaid
from plaid.algos.ppo import PPOConfig
from plaid.cli import main
from plaid.export import export_policy
from plaid.networks import NetConfig
from plaid.outputs import RECORD
from plaid.train.runner import TrainConfig, Trainer

pytestmark = pytest.mark.usefixtures("one_torch_thread")


def _config(kind: str) -> TrainConfig:
    return TrainConfig(task="steps", num_envs=4, total_steps=4 * 16 * 2,
                       ppo=PPOConfig(num_steps=16, epochs=1, minibatch_size=64),
                       net=NetConfig(kind=kind, hidden=(32, 32)), eval_every=0,
                       eval_episodes=0, torch_threads=1, physics_threads=1)


@pytest.fixture(scope="module", params=["sighted", "blind"])
def run(request, tmp_path_factory):
    out = tmp_path_factory.mktemp("runs") / request.param
    Trainer(_config(request.param), out).run(progress=False)
    return out


def _observations(run) -> np.ndarray:
    """Observations of the policy's own env, and far-off ones that the normaliser clips."""
    env = plaid.Policy.load(run, "latest").make_vector_env(3, seed=0)
    obs, _ = env.reset(seed=0)
    wild = np.random.default_rng(0).normal(scale=50.0, size=(4, obs.shape[1]))
    return np.concatenate([obs, wild]).astype(np.float32)


def test_the_onnx_file_acts_as_plaid_does(run, tmp_path):
    path = export_policy(run, tmp_path / "policy.onnx", which="latest")
    obs = _observations(run)
    want = plaid.Policy.load(run, "latest").predict(obs)
    session = onnxruntime.InferenceSession(str(path))
    assert [i.name for i in session.get_inputs()] == ["obs"]
    (got,) = session.run(["action"], {"obs": obs})
    assert got.shape == (len(obs), 11) and got.dtype == np.float32
    np.testing.assert_allclose(got, want, atol=1e-5, rtol=0)
    np.testing.assert_allclose(session.run(None, {"obs": obs[:1]})[0], want[:1], atol=1e-5)
    meta = {p.key: p.value for p in onnx.load(str(path)).metadata_props}
    assert meta["action_mode"] == "residual" and meta["tasks"] == "steps"
    assert meta["control_hz"] == "30.0" and meta["net_kind"] == run.name


def test_the_torchscript_file_acts_as_plaid_does(run, tmp_path):
    path = export_policy(run, tmp_path / "policy.pt", format="torchscript", which="latest")
    obs = _observations(run)
    extra = {"plaid.json": ""}
    module = torch.jit.load(str(path), _extra_files=extra)
    with torch.no_grad():
        got = module(torch.from_numpy(obs)).numpy()
    np.testing.assert_allclose(got, plaid.Policy.load(run, "latest").predict(obs), atol=1e-5,
                               rtol=0)
    assert json.loads(extra["plaid.json"])["action_mode"] == "residual"


def test_the_command_writes_a_new_file_or_its_own_only(run, tmp_path, capsys):
    out = tmp_path / "policy.onnx"
    assert main(["export", str(run), "--which", "latest", "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert main(["export", str(run), "--which", "latest", "--out", str(out)]) == 0  # its own
    out.write_bytes(b"a user's file")
    assert main(["export", str(run), "--which", "latest", "--out", str(out)]) == 2
    assert "did not write" in capsys.readouterr().err and out.read_bytes() == b"a user's file"
    assert main(["export", str(run), "--which", "latest", "--out", str(out), "--force"]) == 0
    assert main(["export", str(run), "--which", "latest", "--out", str(tmp_path)]) == 2
    assert "is a directory" in capsys.readouterr().err
    assert main(["export", str(tmp_path / "nothing"), "--out", str(tmp_path / "x.onnx")]) == 2
    assert not (tmp_path / "x.onnx").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == [RECORD]
