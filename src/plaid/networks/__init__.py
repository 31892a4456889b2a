"""Policy and value networks (paper appendix 8.1) and input injection (appendix 8.3).

The names below are loaded from their modules on first use, so that importing
``plaid.networks.config`` (``NetConfig``, without torch) does not import torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_SOURCES = {
    "ACTIVATIONS": "nets",
    "NET_KINDS": "config",
    "BlindNet": "nets",
    "GaussianPolicy": "models",
    "NetConfig": "config",
    "RunningNorm": "normalizer",
    "SightedNet": "nets",
    "ValueFunction": "models",
    "build_net": "nets",
    "build_policy": "models",
    "build_value": "models",
    "from_spec": "spec",
    "inject_terrain": "injection",
    "num_parameters": "models",
    "obs_dim_of": "models",
}

__all__ = list(_SOURCES)

if TYPE_CHECKING:
    from plaid.networks.config import NET_KINDS, NetConfig
    from plaid.networks.injection import inject_terrain
    from plaid.networks.models import (GaussianPolicy, ValueFunction, build_policy, build_value,
                                       num_parameters, obs_dim_of)
    from plaid.networks.nets import ACTIVATIONS, BlindNet, SightedNet, build_net
    from plaid.networks.normalizer import RunningNorm
    from plaid.networks.spec import from_spec


def __getattr__(name: str) -> Any:
    if name not in _SOURCES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{_SOURCES[name]}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
