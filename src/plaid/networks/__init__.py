"""Policy and value networks (paper appendix 8.1) and input injection (appendix 8.3)."""

from plaid.networks.injection import inject_terrain
from plaid.networks.models import (
    ACTIVATIONS,
    NET_KINDS,
    BlindNet,
    GaussianPolicy,
    NetConfig,
    SightedNet,
    ValueFunction,
    build_net,
    build_policy,
    build_value,
    from_spec,
    num_parameters,
    obs_dim_of,
)
from plaid.networks.normalizer import RunningNorm

__all__ = [
    "ACTIVATIONS",
    "NET_KINDS",
    "BlindNet",
    "GaussianPolicy",
    "NetConfig",
    "RunningNorm",
    "SightedNet",
    "ValueFunction",
    "build_net",
    "build_policy",
    "build_value",
    "from_spec",
    "inject_terrain",
    "num_parameters",
    "obs_dim_of",
]
