"""The paper's bare networks (appendix 8.1): the blind and the sighted MLP.

* :class:`BlindNet` reads the 54 character features: ``Linear -> act -> Linear -> act -> Linear``
  (512 x 256 hidden units, ReLU, linear output).
* :class:`SightedNet` adds the terrain: a 1-D convolution over the 50 heights (8 filters of width
  3, no padding), a dense layer of 32 units, and that feature vector ``f`` concatenated to the
  input of each hidden layer: ``h1 = act(L1([char; f]))``, ``h2 = act(L2([h1; f]))``,
  ``out = L3(h2)``.

Weights start orthogonal (gain sqrt(2) for hidden layers and the terrain branch, 0.01 for the
policy's output, 1 for the critic's), biases 0, drawn from torch's global RNG: seed it
(``torch.manual_seed``) before building for reproducible nets. :mod:`plaid.networks.models`
puts them behind an observation normaliser as the policy and the critic.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from plaid.networks.config import ACTIVATION_NAMES, NetConfig, hidden_sizes
from plaid.task.observations import CHARACTER_SIZE, TERRAIN_SAMPLES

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


def _linear_copy(layer: nn.Linear) -> tuple[Tensor, Tensor]:
    """A copy of a linear layer's (bias, weight transposed): ``torch.addmm(b, x, wt)`` is
    ``layer(x)`` for a batch ``x`` ``(n, in)``, the product ``F.linear`` itself computes."""
    return layer.bias.detach().clone(), layer.weight.detach().clone().t()


def as_obs(obs: Tensor | np.ndarray, dim: int, who: str) -> Tensor:
    """``obs`` as a tensor (float32 from numpy), checked to have at least ``dim`` features
    (``who`` names the module in the error)."""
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
        h = as_obs(x, self.obs_dim, "BlindNet")[..., :self.obs_dim]
        for layer in self.layers:
            h = self.act(layer(h))
        return self.out(h)

    def as_function(self) -> Callable[[Tensor], Tensor]:
        """:meth:`forward` as a plain function of a batch ``(n, >= obs_dim)``, without autograd,
        on a copy of the weights as they are now (see
        :meth:`plaid.networks.models.GaussianPolicy.as_numpy`)."""
        act, layers, (ob, ow) = FUNCTIONS[self.activation], \
            [_linear_copy(l) for l in self.layers], _linear_copy(self.out)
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
        x = as_obs(x, self.input_dim, "SightedNet")
        f = self.terrain_features(x[..., self.char_dim:self.input_dim])
        h = x[..., :self.char_dim]
        for layer in self.layers:
            h = self.act(layer(torch.cat([h, f], dim=-1)))
        return self.out(h)

    def as_function(self) -> Callable[[Tensor], Tensor]:
        """:meth:`forward` as a plain function of a batch ``(n, >= input_dim)``, without
        autograd, on a copy of the weights as they are now (see
        :meth:`plaid.networks.models.GaussianPolicy.as_numpy`)."""
        act = FUNCTIONS[self.activation]
        with torch.no_grad():
            conv_b, conv_m = (t.clone() for t in self._conv_affine())
        fc_b, fc_w = _linear_copy(self.terrain_fc)
        layers, (ob, ow) = [_linear_copy(l) for l in self.layers], _linear_copy(self.out)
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


def build_net(cfg: NetConfig, out_dim: int, output_gain: float = 1.0) -> Net:
    """The bare net of ``cfg``: blind on the 54 character features, sighted on all 104."""
    if cfg.kind == "blind":
        return BlindNet(CHARACTER_SIZE, out_dim, cfg.hidden, cfg.activation, output_gain)
    return SightedNet(CHARACTER_SIZE, TERRAIN_SAMPLES, out_dim, cfg.hidden, cfg.conv_filters,
                      cfg.conv_width, cfg.terrain_dense, cfg.activation, output_gain)
