"""A fresh policy that starts at the clip: its mean fitted to the clip's PD targets.

With absolute actions (the paper's), an action maps [-1, 1] onto each joint's range, so an
untrained network, whose outputs are near 0, targets the middle of every range: a crouch the
biped falls from at once, and RL has to find the walk from there. Residual actions start at the
clip by construction. :func:`fit_to_clip` gives an absolute-action policy the same start before
any RL: it gathers env steps acting with the clip's targets (``reference_actions``) plus
Gaussian noise of ``noise`` (so that the states spread around the clip's, and falls are
gathered too), then regresses the policy's mean onto the clip's targets at those states, with
Adam over ``epochs`` passes of shuffled minibatches. The policy's and value's observation
normalisers take in the gathered observations first. ``log_std`` is not touched.

The env is left wherever the gathering left it; the trainer resets it afterwards.
"""

from __future__ import annotations

import numpy as np
import torch

NOISE = 0.1
"""Std of the noise on the clip's actions while gathering (action units)."""
LR = 1e-3
MINIBATCH = 256


def gather(env, steps: int, seed: int, noise: float = NOISE) -> tuple[np.ndarray, np.ndarray]:
    """Observations and the clip's actions at them, ``ceil(steps / num_envs)`` steps of every
    env, acting with the clip's actions plus ``noise``."""
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    xs, ys = [], []
    for _ in range(-(-steps // env.num_envs)):
        target = env.reference_actions()
        xs.append(np.array(obs, dtype=np.float32))
        ys.append(target.astype(np.float32))
        actions = np.clip(target + noise * rng.standard_normal(target.shape), -1.0, 1.0)
        obs, *_ = env.step(actions)
    return np.concatenate(xs), np.concatenate(ys)


def fit_to_clip(policy, value, env, steps: int, epochs: int, seed: int,
                lr: float = LR, minibatch: int = MINIBATCH) -> dict[str, float]:
    """Fit ``policy``'s mean to the clip's actions on ``steps`` gathered env steps; returns the
    mean squared error per action dimension before and after, and the samples used."""
    x, y = (torch.from_numpy(a) for a in gather(env, steps, seed))
    policy.update_normalizer(x)
    value.update_normalizer(x)
    optimizer = torch.optim.Adam(policy.mean_parameters(), lr=lr)
    generator = torch.Generator().manual_seed(seed)

    def error() -> float:
        with torch.no_grad():
            return float(((policy(x) - y) ** 2).mean())

    before = error()
    for _ in range(epochs):
        order = torch.randperm(len(x), generator=generator)
        for start in range(0, len(x), minibatch):
            rows = order[start:start + minibatch]
            loss = ((policy(x[rows]) - y[rows]) ** 2).mean()
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
    return {"clip_fit_before": before, "clip_fit_after": error(), "clip_fit_samples": len(x)}
