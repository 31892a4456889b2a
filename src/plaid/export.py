"""A trained policy as a file that runs without plaid: ONNX or TorchScript.

    export_policy("runs/flat", "flat.onnx")                    # or format="torchscript", .pt
    session = onnxruntime.InferenceSession("flat.onnx")
    action = session.run(None, {"obs": obs[None].astype(np.float32)})[0][0]

The file maps a batch of the env's observations, ``obs`` float32 ``(n, 104)``, to the policy's
mean actions, ``action`` float32 ``(n, 11)``: the observation normaliser (its running mean and
scale, and the clip) and the network, with the weights as the checkpoint holds them. A blind
policy reads the first 54 numbers of each observation, as in plaid. The actions mean what they
mean in the env the policy was trained in (``action_mode``: absolute PD targets in [-1, 1] of
each joint's range, or offsets from the reference walk), which the file's metadata names with
the control rate and the tasks; an env clips them to [-1, 1]. PyTorch deprecates TorchScript
(``torch.jit``) in favour of ``torch.export``; ONNX is the format to prefer.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import torch

from plaid.outputs import check_outputs, output_path
from plaid.task.observations import OBS_SIZE
from plaid.train.loading import load_policy_module

FORMATS = ("onnx", "torchscript")
ONNX_OPSET = 17
"""The ONNX opset the file is written in (onnxruntime 1.14 and later run it)."""


class MeanAction(torch.nn.Module):
    """A policy's mean action from raw observations, as plain tensor operations on a copy of
    its numbers: ``net(clip((obs[:, :d] - mean) * scale))``, the network as its
    ``as_function()`` (the products that ``plaid.Policy.predict`` computes)."""

    def __init__(self, policy) -> None:
        super().__init__()
        with torch.no_grad():
            mean, scale = (t.clone() for t in policy.normalizer._affine(torch.float32))
            self.net = policy.net.as_function()
        self.register_buffer("mean", mean)
        self.register_buffer("scale", scale)
        self.clip = float(policy.normalizer.clip)
        self.dim = int(policy.obs_dim)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        x = (obs[:, :self.dim] - self.mean) * self.scale
        return self.net(x.clamp(-self.clip, self.clip))


def metadata(config, source: str | Path) -> dict[str, str]:
    """What the file says of the policy: where it came from and the env its actions are for."""
    env = config.env_config
    return {"plaid_source": str(source), "tasks": ",".join(config.all_tasks),
            "action_mode": env.action_mode, "residual_scale": str(env.residual_scale),
            "control_hz": str(env.control_hz), "obs_size": str(OBS_SIZE),
            "net_kind": config.net.kind}


def export_policy(source: str | Path, out: str | Path, format: str = "onnx",
                  which: str = "best", force: bool = False) -> Path:
    """Write the policy of ``source`` (a run directory, its ``checkpoints/<which>.pt``, or a
    checkpoint file) to ``out`` as ``format`` (onnx or torchscript), atomically; an existing
    ``out`` is replaced only where plaid wrote it, or with ``force``, and never a run's own
    file (:func:`plaid.outputs.check_outputs`). Returns ``out``."""
    if format not in FORMATS:
        raise ValueError(f"--format must be one of {', '.join(FORMATS)}, got {format!r}")
    out = Path(out)
    check_outputs([out], force)
    policy, config = load_policy_module(source, which)
    module = MeanAction(policy).eval()
    example = torch.zeros(2, OBS_SIZE)
    out.parent.mkdir(parents=True, exist_ok=True)
    with output_path(out) as temporary, torch.no_grad():
        if format == "onnx":
            _write_onnx(module, example, Path(temporary), metadata(config, source))
        else:  # torch.jit, which PyTorch deprecates in favour of torch.export
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", DeprecationWarning)
                traced = torch.jit.trace(module, example)
                torch.jit.save(traced, str(temporary), _extra_files={
                    "plaid.json": json.dumps(metadata(config, source))})
    return out


def _write_onnx(module: MeanAction, example: torch.Tensor, path: Path,
                meta: dict[str, str]) -> None:
    import onnx

    with warnings.catch_warnings():  # torch's TorchScript-based exporter, which needs no more
        warnings.simplefilter("ignore", DeprecationWarning)  # than onnx (not onnxscript)
        torch.onnx.export(module, (example,), str(path), dynamo=False, opset_version=ONNX_OPSET,
                          input_names=["obs"], output_names=["action"],
                          dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}})
    model = onnx.load(str(path))
    for key, value in meta.items():
        entry = model.metadata_props.add()
        entry.key, entry.value = key, value
    onnx.checker.check_model(model)
    onnx.save(model, str(path))
