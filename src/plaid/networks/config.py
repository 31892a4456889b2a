"""The architecture settings of the policy and value networks (``NetConfig``), without torch, so
that a training config can be read and checked without importing the networks.

Re-exported by :mod:`plaid.networks` and :mod:`plaid.networks.models`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from plaid.limits import MAX_CONV_FILTERS, check_at_most, check_net_size, check_sighted_size
from plaid.task.observations import CHARACTER_SIZE, OBS_SIZE, TERRAIN_SAMPLES

NET_KINDS = ("blind", "sighted")
ACTIVATION_NAMES = ("relu", "tanh", "elu")
"""The activations a net may use (``plaid.networks.nets.ACTIVATIONS`` maps them to modules)."""


def hidden_sizes(hidden: Sequence[int]) -> tuple[int, ...]:
    """``hidden`` as a tuple of ints; ``ValueError`` unless it is a non-empty sequence of
    positive integers."""
    sizes = tuple(hidden)
    if not sizes or any(isinstance(h, bool) or not isinstance(h, (int, np.integer)) or h < 1
                        for h in sizes):
        raise ValueError(f"hidden must be a non-empty list of positive integers; got {hidden!r}")
    return tuple(int(h) for h in sizes)


@dataclass(frozen=True)
class NetConfig:
    """Architecture of a policy or critic; the defaults are the paper's (appendix 8.1)."""

    kind: str = "blind"
    """``"blind"`` (character features only) or ``"sighted"`` (plus the terrain heights)."""
    hidden: tuple[int, ...] = (512, 256)
    """Hidden layer sizes."""
    activation: str = "relu"
    """``"relu"``, ``"tanh"`` or ``"elu"`` (all layers but the linear output)."""
    conv_filters: int = 8
    """Sighted: filters of the 1-D convolution over the terrain heights."""
    conv_width: int = 3
    """Sighted: width of the convolution (no padding)."""
    terrain_dense: int = 32
    """Sighted: units of the dense layer after the convolution."""
    init_log_std: float = -1.0
    """Policy: initial log standard deviation of every action dimension."""
    learn_std: bool = True
    """Policy: whether ``log_std`` is trained."""

    def __post_init__(self) -> None:
        if self.kind not in NET_KINDS:
            raise ValueError(f"NetConfig.kind must be one of {', '.join(map(repr, NET_KINDS))}; "
                             f"got {self.kind!r}")
        if isinstance(self.hidden, (list, tuple)):
            object.__setattr__(self, "hidden", tuple(self.hidden))
        try:
            hidden_sizes(self.hidden if isinstance(self.hidden, tuple) else ())
        except ValueError:
            raise ValueError(f"NetConfig.hidden must be a non-empty list of positive integers; "
                             f"got {self.hidden!r}") from None
        check_net_size("NetConfig.hidden", self.hidden, OBS_SIZE, 1)  # outputs: a few
        if self.activation not in ACTIVATION_NAMES:
            raise ValueError(f"NetConfig.activation must be one of "
                             f"{', '.join(map(repr, ACTIVATION_NAMES))}; got {self.activation!r}")
        for name in ("conv_filters", "conv_width", "terrain_dense"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ValueError(f"NetConfig.{name} must be a positive integer; got {v!r}")
            check_at_most(f"NetConfig.{name}", v, MAX_CONV_FILTERS)
        if self.conv_width > TERRAIN_SAMPLES:
            raise ValueError(f"NetConfig.conv_width must be <= {TERRAIN_SAMPLES} (the terrain "
                             f"samples); got {self.conv_width}")
        check_sighted_size("NetConfig", CHARACTER_SIZE, TERRAIN_SAMPLES, self.hidden,
                           self.conv_filters, self.conv_width, self.terrain_dense, 1)
        if (isinstance(self.init_log_std, bool) or not isinstance(self.init_log_std, (int, float))
                or not math.isfinite(self.init_log_std)):
            raise ValueError(f"NetConfig.init_log_std must be a finite number; "
                             f"got {self.init_log_std!r}")
        if not isinstance(self.learn_std, bool):
            raise ValueError(f"NetConfig.learn_std must be true or false; got {self.learn_std!r}")
