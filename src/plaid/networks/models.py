"""The paper's networks (appendix 8.1): blind and sighted MLPs, the Gaussian policy and the critic.

* :class:`BlindNet` reads the 54 character features: ``Linear -> act -> Linear -> act -> Linear``
  (512 x 256 hidden units, ReLU, linear output).
* :class:`SightedNet` adds the terrain: a 1-D convolution over the 50 heights (8 filters of width
  3, no padding), a dense layer of 32 units, and that feature vector ``f`` concatenated to the
  input of each hidden layer: ``h1 = act(L1([char; f]))``, ``h2 = act(L2([h1; f]))``,
  ``out = L3(h2)``.
* :class:`GaussianPolicy` normalises the observation (:class:`RunningNorm`), outputs the mean of
  a Gaussian and has a state-independent, learnable ``log_std``; :class:`ValueFunction` is the
  same with one output.

Every module describes its architecture as a plain, JSON-ready dict (``spec()``) and
:func:`from_spec` rebuilds it, so a checkpoint is ``{"spec": m.spec(), "state": m.state_dict()}``
with no pickled code. Weights start orthogonal (gain sqrt(2) for hidden layers and the terrain
branch, 0.01 for the policy's output, 1 for the critic's), biases 0, drawn from torch's global
RNG: seed it (``torch.manual_seed``) before building for reproducible nets. :func:`from_spec`
draws as a fresh build does but skips the orthogonalisation, since its weights are loaded next.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from plaid.networks.config import ACTIVATION_NAMES, NET_KINDS, NetConfig, hidden_sizes
from plaid.networks.normalizer import RunningNorm
from plaid.task.observations import CHARACTER_SIZE, OBS_SIZE, TERRAIN_SAMPLES

ACTIVATIONS: dict[str, type[nn.Module]] = dict(
    zip(ACTIVATION_NAMES, (nn.ReLU, nn.Tanh, nn.ELU), strict=True))
FUNCTIONS: dict[str, Callable[[Tensor], Tensor]] = dict(
    zip(ACTIVATION_NAMES, (F.relu, torch.tanh, F.elu), strict=True))
"""Each activation as the function its module calls (the same numbers, no module dispatch)."""
HIDDEN_GAIN = math.sqrt(2.0)
POLICY_OUTPUT_GAIN = 0.01
VALUE_OUTPUT_GAIN = 1.0


def _activation(name: str) -> nn.Module:
    try:
        return ACTIVATIONS[name]()
    except KeyError:
        raise ValueError(f"activation must be one of {', '.join(map(repr, ACTIVATIONS))}; "
                         f"got {name!r}") from None


def _init_layer(layer: nn.Module, gain: float, orthogonal: bool = True) -> None:
    """Orthogonal weights of ``gain`` and zero biases. ``orthogonal=False``, for a net whose
    weights are loaded next: the same normal draws as ``orthogonal_``'s, without its QR
    factorisation (orthogonal_'s costly part), so that torch's random stream moves on as after
    a fresh net and a run that loads a net computes what it did before."""
    if orthogonal:
        nn.init.orthogonal_(layer.weight, gain=gain)
    else:
        with torch.no_grad():
            layer.weight.normal_(0.0, 1.0)
    nn.init.zeros_(layer.bias)


def _frozen(layer: nn.Linear) -> tuple[Tensor, Tensor]:
    """A copy of a linear layer's (bias, weight transposed): ``torch.addmm(b, x, wt)`` is
    ``layer(x)`` for a batch ``x`` ``(n, in)``, the product ``F.linear`` itself computes."""
    return layer.bias.detach().clone(), layer.weight.detach().clone().t()


def _as_obs(obs: Tensor | np.ndarray, dim: int, who: str) -> Tensor:
    if not isinstance(obs, Tensor):
        obs = torch.as_tensor(np.asarray(obs), dtype=torch.float32)
    if obs.shape[-1] < dim:
        raise ValueError(f"{who} needs observations with at least {dim} features; got shape "
                         f"{tuple(obs.shape)}")
    return obs


class BlindNet(nn.Module):
    """MLP on the first ``obs_dim`` features of its input (it ignores ``x[..., obs_dim:]``)."""

    kind = "blind"

    def __init__(self, obs_dim: int = CHARACTER_SIZE, out_dim: int = 1,
                 hidden: Sequence[int] = (512, 256), activation: str = "relu",
                 output_gain: float = 1.0, *, orthogonal: bool = True) -> None:
        super().__init__()
        self.obs_dim = int(obs_dim)
        self.out_dim = int(out_dim)
        self.hidden = hidden_sizes(hidden)
        self.activation = activation
        self.act = _activation(activation)
        sizes = (self.obs_dim, *self.hidden)
        self.layers = nn.ModuleList(nn.Linear(a, b) for a, b in zip(sizes[:-1], sizes[1:]))
        self.out = nn.Linear(sizes[-1], self.out_dim)
        for layer in self.layers:
            _init_layer(layer, HIDDEN_GAIN, orthogonal)
        _init_layer(self.out, output_gain, orthogonal)

    @property
    def input_dim(self) -> int:
        """How many leading features of an observation the net reads."""
        return self.obs_dim

    def forward(self, x: Tensor) -> Tensor:
        h = _as_obs(x, self.obs_dim, "BlindNet")[..., :self.obs_dim]
        for layer in self.layers:
            h = self.act(layer(h))
        return self.out(h)

    def frozen(self) -> Callable[[Tensor], Tensor]:
        """:meth:`forward` on a batch ``(n, >= obs_dim)``, without autograd, on a copy of the
        weights as they are now (see :meth:`GaussianPolicy.frozen`)."""
        act, layers, (ob, ow) = FUNCTIONS[self.activation], [_frozen(l) for l in self.layers], \
            _frozen(self.out)
        dim = self.obs_dim

        def forward(x: Tensor) -> Tensor:
            h = x[:, :dim]
            for b, w in layers:
                h = act(torch.addmm(b, h, w))
            return torch.addmm(ob, h, ow)

        return forward

    def spec(self) -> dict:
        return {"kind": self.kind, "obs_dim": self.obs_dim, "out_dim": self.out_dim,
                "hidden": list(self.hidden), "activation": self.activation}


class SightedNet(nn.Module):
    """MLP on ``x[..., :char_dim]`` with terrain features ``f`` of ``x[..., char_dim:char_dim +
    terrain_dim]`` concatenated to the input of every hidden layer (paper appendix 8.1).

    ``f = act(terrain_fc(flatten(act(conv(terrain)))))``: ``conv`` is a ``Conv1d(1,
    conv_filters, conv_width)`` without padding, ``terrain_fc`` a ``Linear`` to ``terrain_dense``
    units. Then ``h = act(layers[i]([h; f]))`` for each hidden layer and ``out(h)``.
    """

    kind = "sighted"

    def __init__(self, char_dim: int = CHARACTER_SIZE, terrain_dim: int = TERRAIN_SAMPLES,
                 out_dim: int = 1, hidden: Sequence[int] = (512, 256), conv_filters: int = 8,
                 conv_width: int = 3, terrain_dense: int = 32, activation: str = "relu",
                 output_gain: float = 1.0, *, orthogonal: bool = True) -> None:
        super().__init__()
        if not 1 <= conv_width <= terrain_dim:
            raise ValueError(f"conv_width must be in [1, terrain_dim={terrain_dim}]; "
                             f"got {conv_width}")
        if conv_filters < 1 or terrain_dense < 1:
            raise ValueError(f"conv_filters and terrain_dense must be >= 1; got {conv_filters}, "
                             f"{terrain_dense}")
        self.char_dim = int(char_dim)
        self.terrain_dim = int(terrain_dim)
        self.out_dim = int(out_dim)
        self.hidden = hidden_sizes(hidden)
        self.conv_filters = int(conv_filters)
        self.conv_width = int(conv_width)
        self.terrain_dense = int(terrain_dense)
        self.activation = activation
        self.act = _activation(activation)
        self.conv = nn.Conv1d(1, self.conv_filters, self.conv_width)
        positions = self.terrain_dim - self.conv_width + 1
        conv_out = self.conv_filters * positions
        # The convolution as one matrix product: heights (n, terrain_dim) @ (terrain_dim,
        # conv_out), the matrix filled from the conv's weights at (position + tap, filter *
        # positions + position) each forward, so that the weights (and checkpoints) stay the
        # Conv1d's. One GEMM is faster than Conv1d on the CPU, most of all in bfloat16 and for
        # small batches, and gives the same sums up to rounding. Not saved with the weights.
        f, p, k = torch.meshgrid(torch.arange(self.conv_filters), torch.arange(positions),
                                 torch.arange(self.conv_width), indexing="ij")
        self.register_buffer("_conv_rows", (p + k).flatten(), persistent=False)
        self.register_buffer("_conv_cols", (f * positions + p).flatten(), persistent=False)
        self.register_buffer("_conv_taps", (f * self.conv_width + k).flatten(),
                             persistent=False)
        self._conv_out, self._conv_positions = conv_out, positions
        self.terrain_fc = nn.Linear(conv_out, self.terrain_dense)
        sizes = (self.char_dim, *self.hidden)
        self.layers = nn.ModuleList(nn.Linear(a + self.terrain_dense, b)
                                    for a, b in zip(sizes[:-1], sizes[1:]))
        self.out = nn.Linear(sizes[-1], self.out_dim)
        for layer in (self.conv, self.terrain_fc, *self.layers):
            _init_layer(layer, HIDDEN_GAIN, orthogonal)
        _init_layer(self.out, output_gain, orthogonal)

    @property
    def input_dim(self) -> int:
        return self.char_dim + self.terrain_dim

    def conv_matrix(self) -> Tensor:
        """The convolution's weights as a ``(terrain_dim, conv_filters * positions)`` matrix:
        ``heights @ conv_matrix() + bias`` is ``conv(heights)`` flattened filter-major."""
        weight = self.conv.weight.reshape(-1)[self._conv_taps]
        matrix = weight.new_zeros(self.terrain_dim, self._conv_out)
        return matrix.index_put((self._conv_rows, self._conv_cols), weight)

    def _conv_affine(self) -> tuple[Tensor, Tensor]:
        """The convolution's bias (one per output) and :meth:`conv_matrix`; without autograd
        (acting, evaluating) kept until the conv's weights change (their version counters key
        it), with autograd built afresh so that gradients reach the weights."""
        w, b = self.conv.weight, self.conv.bias
        positions = self._conv_positions
        if torch.is_grad_enabled():
            return b.repeat_interleave(positions), self.conv_matrix()
        key = (id(w), w._version, id(b), b._version)
        cache = getattr(self, "_conv_cache", None)
        if cache is None or cache[0] != key:
            cache = self._conv_cache = (key, b.repeat_interleave(positions), self.conv_matrix())
        return cache[1], cache[2]

    def terrain_features(self, terrain: Tensor) -> Tensor:
        """``f`` ``(..., terrain_dense)`` from the heights ``(..., terrain_dim)``."""
        lead = terrain.shape[:-1]
        bias, matrix = self._conv_affine()
        c = self.act(torch.addmm(bias, terrain.reshape(-1, self.terrain_dim), matrix))
        return self.act(self.terrain_fc(c)).reshape(*lead, self.terrain_dense)

    def forward(self, x: Tensor) -> Tensor:
        x = _as_obs(x, self.input_dim, "SightedNet")
        f = self.terrain_features(x[..., self.char_dim:self.input_dim])
        h = x[..., :self.char_dim]
        for layer in self.layers:
            h = self.act(layer(torch.cat([h, f], dim=-1)))
        return self.out(h)

    def frozen(self) -> Callable[[Tensor], Tensor]:
        """:meth:`forward` on a batch ``(n, >= input_dim)``, without autograd, on a copy of the
        weights as they are now (see :meth:`GaussianPolicy.frozen`)."""
        act = FUNCTIONS[self.activation]
        with torch.no_grad():
            conv_b, conv_m = (t.clone() for t in self._conv_affine())
        fc_b, fc_w = _frozen(self.terrain_fc)
        layers, (ob, ow) = [_frozen(l) for l in self.layers], _frozen(self.out)
        char, end = self.char_dim, self.input_dim

        def forward(x: Tensor) -> Tensor:
            f = act(torch.addmm(fc_b, act(torch.addmm(conv_b, x[:, char:end], conv_m)), fc_w))
            h = x[:, :char]
            for b, w in layers:
                h = act(torch.addmm(b, torch.cat([h, f], dim=-1), w))
            return torch.addmm(ob, h, ow)

        return forward

    def spec(self) -> dict:
        return {"kind": self.kind, "char_dim": self.char_dim, "terrain_dim": self.terrain_dim,
                "out_dim": self.out_dim, "hidden": list(self.hidden),
                "activation": self.activation, "conv_filters": self.conv_filters,
                "conv_width": self.conv_width, "terrain_dense": self.terrain_dense}


Net = BlindNet | SightedNet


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
        obs = _as_obs(obs, self.obs_dim, type(self).__name__)
        return self.normalizer(obs[..., :self.obs_dim])

    def update_normalizer(self, obs: Tensor | np.ndarray) -> None:
        """Merge a batch of observations ``(n, >= obs_dim)`` into the normaliser's statistics."""
        obs = _as_obs(obs, self.obs_dim, type(self).__name__)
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

    def frozen(self) -> Callable[[np.ndarray], np.ndarray]:
        """The mean action as a plain function of a batch of observations, numpy ``(n, >=
        obs_dim)`` -> float32 ``(n, action_dim)``, on a copy of the weights and normaliser as
        they are now (later updates do not reach it): for evaluation. The same products as
        ``self(obs)``, so the same numbers (tested), without the modules' dispatch, autograd
        and checks, which were half the time of a small batch's call (docs/DECISIONS.md)."""
        with torch.no_grad():
            mean, scale = (t.clone() for t in self.normalizer._affine(torch.float32))
        clip, dim, net = self.normalizer.clip, self.obs_dim, self.net.frozen()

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

    def entropy(self) -> Tensor:
        """Entropy of the (state-independent) action distribution, a scalar."""
        return (0.5 + 0.5 * math.log(2.0 * math.pi) + self.log_std).sum()

    def sample(self, obs: Tensor | np.ndarray) -> Tensor:
        """An action drawn from the policy (torch's global RNG)."""
        mean = self(obs)
        return mean + self.std * torch.randn_like(mean)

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


def build_net(cfg: NetConfig, out_dim: int, output_gain: float = 1.0) -> Net:
    """The bare net of ``cfg``: blind on the 54 character features, sighted on all 104."""
    if cfg.kind == "blind":
        return BlindNet(CHARACTER_SIZE, out_dim, cfg.hidden, cfg.activation, output_gain)
    return SightedNet(CHARACTER_SIZE, TERRAIN_SAMPLES, out_dim, cfg.hidden, cfg.conv_filters,
                      cfg.conv_width, cfg.terrain_dense, cfg.activation, output_gain)


def obs_dim_of(cfg: NetConfig) -> int:
    """The observation features a module of ``cfg`` reads (and normalises): 54 or 104."""
    return CHARACTER_SIZE if cfg.kind == "blind" else OBS_SIZE


def build_policy(cfg: NetConfig, action_dim: int = 11) -> GaussianPolicy:
    net = build_net(cfg, action_dim, POLICY_OUTPUT_GAIN)
    return GaussianPolicy(net, obs_dim_of(cfg), action_dim, cfg.init_log_std, cfg.learn_std)


def build_value(cfg: NetConfig) -> ValueFunction:
    return ValueFunction(build_net(cfg, 1, VALUE_OUTPUT_GAIN), obs_dim_of(cfg))


_NET_KEYS = {
    "blind": {"kind", "obs_dim", "out_dim", "hidden", "activation"},
    "sighted": {"kind", "char_dim", "terrain_dim", "out_dim", "hidden", "activation",
                "conv_filters", "conv_width", "terrain_dense"},
}
_MODULE_KEYS = {
    "gaussian_policy": {"module", "obs_dim", "action_dim", "init_log_std", "learn_std",
                        "normalizer"},
    "value_function": {"module", "obs_dim", "normalizer"},
}


def _net_from_spec(spec: dict) -> Net:
    """The net of ``spec``, its weights to be loaded next (``orthogonal=False``)."""
    kind = spec.get("kind")
    if kind not in _NET_KEYS:
        raise ValueError(f"spec 'kind' must be one of {', '.join(map(repr, NET_KINDS))}; "
                         f"got {kind!r}")
    _check_keys(spec, _NET_KEYS[kind], f"a {kind} net")
    args = {k: v for k, v in spec.items() if k != "kind"}
    return BlindNet(**args, orthogonal=False) if kind == "blind" \
        else SightedNet(**args, orthogonal=False)


def _check_keys(spec: dict, allowed: set[str], what: str) -> None:
    unknown = set(spec) - allowed
    missing = allowed - set(spec)
    if unknown or missing:
        raise ValueError(f"bad spec for {what}: unknown keys {sorted(unknown)}, "
                         f"missing keys {sorted(missing)}")


def from_spec(spec: dict) -> nn.Module:
    """Rebuild a module from its ``spec()`` (fresh weights: load its ``state_dict`` next).

    A spec with ``"module"`` is a :class:`GaussianPolicy` or :class:`ValueFunction`; one without
    is a bare :class:`BlindNet` / :class:`SightedNet`.
    """
    if not isinstance(spec, dict):
        raise ValueError(f"a spec is a dict, got {type(spec).__name__}")
    module = spec.get("module")
    if module is None:
        return _net_from_spec(spec)
    if module not in _MODULE_KEYS:
        raise ValueError(f"spec 'module' must be one of {', '.join(map(repr, _MODULE_KEYS))}; "
                         f"got {module!r}")
    kind = spec.get("kind")
    if kind not in _NET_KEYS:
        raise ValueError(f"spec 'kind' must be one of {', '.join(map(repr, NET_KINDS))}; "
                         f"got {kind!r}")
    net_keys = _NET_KEYS[kind] - {"out_dim"}
    _check_keys(spec, _MODULE_KEYS[module] | net_keys, f"a {kind} {module}")
    out_dim = spec["action_dim"] if module == "gaussian_policy" else 1
    net = _net_from_spec({**{k: spec[k] for k in net_keys}, "out_dim": out_dim})
    if module == "gaussian_policy":
        m: GaussianPolicy | ValueFunction = GaussianPolicy(
            net, spec["obs_dim"], spec["action_dim"], spec["init_log_std"], spec["learn_std"])
    else:
        m = ValueFunction(net, spec["obs_dim"])
    norm = dict(spec["normalizer"])
    if norm.get("dim") != m.obs_dim:
        raise ValueError(f"spec normalizer dim {norm.get('dim')!r} != obs_dim {m.obs_dim}")
    m.normalizer = RunningNorm(**norm)
    return m


def num_parameters(module: nn.Module, trainable_only: bool = False) -> int:
    return sum(p.numel() for p in module.parameters() if p.requires_grad or not trainable_only)
