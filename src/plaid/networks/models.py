"""The paper's policy and critic (appendix 8.1): a net of :mod:`plaid.networks.nets` behind an
observation normaliser.

* :class:`GaussianPolicy` normalises the observation (:class:`RunningNorm`), outputs the mean of
  a Gaussian and has a state-independent, learnable ``log_std``; :class:`ValueFunction` is the
  same with one output.

:func:`build_policy` and :func:`build_value` build them from a :class:`NetConfig`, with fresh
orthogonal weights from torch's global RNG; :func:`plaid.networks.spec.from_spec` rebuilds them
from their ``spec()``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch
from torch import Tensor, nn

from plaid.networks.config import NetConfig
from plaid.networks.nets import (POLICY_OUTPUT_GAIN, VALUE_OUTPUT_GAIN, Net, as_obs,
                                 build_net)
from plaid.networks.normalizer import RunningNorm
from plaid.task.observations import CHARACTER_SIZE, OBS_SIZE


class NormalizedModule(nn.Module):
    """A net behind an observation normaliser: reads ``normalizer(obs[..., :obs_dim])``. The
    common part of :class:`GaussianPolicy` and :class:`ValueFunction`."""

    def __init__(self, net: Net, obs_dim: int) -> None:
        super().__init__()
        if net.input_dim != obs_dim:
            raise ValueError(f"the net reads {net.input_dim} features but obs_dim = {obs_dim}")
        self.obs_dim = int(obs_dim)
        self.normalizer = RunningNorm(self.obs_dim)
        self.net = net

    @property
    def kind(self) -> str:
        return self.net.kind

    def normalize(self, obs: Tensor | np.ndarray) -> Tensor:
        obs = as_obs(obs, self.obs_dim, type(self).__name__)
        return self.normalizer(obs[..., :self.obs_dim])

    def update_normalizer(self, obs: Tensor | np.ndarray) -> None:
        """Merge a batch of observations ``(n, >= obs_dim)`` into the normaliser's statistics."""
        obs = as_obs(obs, self.obs_dim, type(self).__name__)
        self.normalizer.update(obs[..., :self.obs_dim])

    def _spec(self, module: str, **fields) -> dict:
        """The spec of a module named ``module``: the net's (but its output size), ``obs_dim``,
        then ``fields`` and the normaliser's."""
        net = self.net.spec()
        del net["out_dim"]
        return {"module": module, **net, "obs_dim": self.obs_dim, **fields,
                "normalizer": self.normalizer.spec()}


class GaussianPolicy(NormalizedModule):
    """``N(net(normalizer(obs[..., :obs_dim])), exp(log_std)^2)`` with a state-independent std.

    ``log_std`` is an ``nn.Parameter`` ``(action_dim,)``; with ``learn_std=False`` it has
    ``requires_grad=False``, so it gets no gradient and no optimiser moves it. A blind policy
    (``obs_dim`` 54) accepts full 104-feature observations and reads the first 54.
    """

    def __init__(self, net: Net, obs_dim: int, action_dim: int, init_log_std: float = -1.0,
                 learn_std: bool = True) -> None:
        super().__init__(net, obs_dim)
        if net.out_dim != action_dim:
            raise ValueError(f"the net has {net.out_dim} outputs but action_dim = {action_dim}")
        self.action_dim = int(action_dim)
        self.init_log_std = float(init_log_std)
        self.log_std = nn.Parameter(torch.full((self.action_dim,), self.init_log_std),
                                    requires_grad=bool(learn_std))

    @property
    def learn_std(self) -> bool:
        return self.log_std.requires_grad

    def mean_parameters(self) -> list[nn.Parameter]:
        """The parameters of the mean action: every one but ``log_std``."""
        return [p for name, p in self.named_parameters() if name != "log_std"]

    @property
    def std(self) -> Tensor:
        return self.log_std.exp()

    def forward(self, obs: Tensor | np.ndarray) -> Tensor:
        """The mean action ``(..., action_dim)``."""
        return self.net(self.normalize(obs))

    def as_numpy(self) -> Callable[[np.ndarray], np.ndarray]:
        """The mean action as a plain function of a batch of observations, numpy ``(n, >=
        obs_dim)`` -> float32 ``(n, action_dim)``, on a copy of the weights and normaliser as
        they are now (later updates do not reach it): for evaluation. The same products as
        ``self(obs)``, so the same numbers (tested), without the modules' dispatch, autograd
        and checks, which weigh most in the small batches of evaluation."""
        with torch.no_grad():
            mean, scale = (t.clone() for t in self.normalizer._affine(torch.float32))
        clip, dim, net = self.normalizer.clip, self.obs_dim, self.net.as_function()

        @torch.no_grad()
        def act(obs: np.ndarray) -> np.ndarray:
            x = torch.as_tensor(obs, dtype=torch.float32)
            if x.ndim != 2 or x.shape[1] < dim:
                raise ValueError(f"the policy needs observations (n, >= {dim}); got shape "
                                 f"{tuple(x.shape)}")
            return net(((x[:, :dim] - mean) * scale).clamp(-clip, clip)).numpy()

        return act

    def distribution(self, obs: Tensor | np.ndarray) -> torch.distributions.Normal:
        mean = self(obs).float()  # float32 under a bfloat16 autocast too (PPO's update_dtype)
        return torch.distributions.Normal(mean, self.std.expand_as(mean))

    def log_prob(self, obs: Tensor | np.ndarray, actions: Tensor) -> Tensor:
        """``log pi(actions | obs)`` summed over the action dimensions: ``(n,)``."""
        return self.distribution(obs).log_prob(actions).sum(-1)

    def spec(self) -> dict:
        return self._spec("gaussian_policy", action_dim=self.action_dim,
                          init_log_std=self.init_log_std, learn_std=self.learn_std)


class ValueFunction(NormalizedModule):
    """``V(obs) = net(normalizer(obs[..., :obs_dim]))`` with one output: ``(...,)``."""

    def __init__(self, net: Net, obs_dim: int) -> None:
        super().__init__(net, obs_dim)
        if net.out_dim != 1:
            raise ValueError(f"a value net has 1 output, got {net.out_dim}")

    def forward(self, obs: Tensor | np.ndarray) -> Tensor:
        return self.net(self.normalize(obs)).squeeze(-1)

    def spec(self) -> dict:
        return self._spec("value_function")


def obs_dim_of(cfg: NetConfig) -> int:
    """The observation features a module of ``cfg`` reads (and normalises): 54 or 104."""
    return CHARACTER_SIZE if cfg.kind == "blind" else OBS_SIZE


def build_policy(cfg: NetConfig, action_dim: int = 11) -> GaussianPolicy:
    net = build_net(cfg, action_dim, POLICY_OUTPUT_GAIN)
    return GaussianPolicy(net, obs_dim_of(cfg), action_dim, cfg.init_log_std, cfg.learn_std)


def build_value(cfg: NetConfig) -> ValueFunction:
    return ValueFunction(build_net(cfg, 1, VALUE_OUTPUT_GAIN), obs_dim_of(cfg))


def num_parameters(module: nn.Module, trainable_only: bool = False) -> int:
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)
