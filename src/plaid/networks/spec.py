"""Modules as plain data: :func:`from_spec` rebuilds a net, policy or critic from its ``spec()``.

Every module describes its architecture as a plain, JSON-ready dict (``spec()``) and
:func:`from_spec` rebuilds it, so a checkpoint is ``{"spec": m.spec(), "state": m.state_dict()}``
with no pickled code. :func:`from_spec` draws as a fresh build does but skips the
orthogonalisation, since its weights are loaded next.
"""

from __future__ import annotations

from torch import nn

from plaid.limits import MAX_HIDDEN_UNITS, check_at_most, check_net_size, check_sighted_size
from plaid.networks.config import NET_KINDS
from plaid.networks.models import GaussianPolicy, ValueFunction
from plaid.networks.nets import BlindNet, Net, SightedNet
from plaid.networks.normalizer import RunningNorm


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
    _check_sizes(spec, kind)
    args = {k: v for k, v in spec.items() if k != "kind"}
    return BlindNet(**args, orthogonal=False) if kind == "blind" \
        else SightedNet(**args, orthogonal=False)


def _check_sizes(spec: dict, kind: str) -> None:
    """Before any allocation: every size of ``spec`` a positive integer within plaid's bounds
    (:mod:`plaid.limits`), so that a checkpoint cannot ask for any amount of memory."""
    dims = [k for k in ("obs_dim", "char_dim", "terrain_dim", "out_dim", "conv_filters",
                        "conv_width", "terrain_dense") if k in spec]
    hidden = spec.get("hidden")
    if not isinstance(hidden, (list, tuple)):
        raise ValueError(f"spec 'hidden' of a {kind} net must be a list of layer sizes, "
                         f"got {hidden!r}")
    for key, value in [*((k, spec[k]) for k in dims), *(("hidden", h) for h in hidden)]:
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise ValueError(f"spec {key!r} of a {kind} net must hold positive integers, "
                             f"got {value!r}")
        check_at_most(f"spec {key!r}", value, MAX_HIDDEN_UNITS)
    if kind == "blind":
        check_net_size("spec 'hidden'", hidden, spec["obs_dim"], spec["out_dim"])
        return
    check_sighted_size("spec", spec["char_dim"], spec["terrain_dim"], hidden,
                       spec["conv_filters"], spec["conv_width"], spec["terrain_dense"],
                       spec["out_dim"])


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
    _check_sizes({**{k: spec[k] for k in net_keys}, "out_dim": 1, "obs_dim": spec["obs_dim"]},
                 kind)
    if kind == "sighted" and spec["obs_dim"] != spec["char_dim"] + spec["terrain_dim"]:
        raise ValueError(f"spec 'obs_dim' {spec['obs_dim']!r} of a sighted {module} must be "
                         f"char_dim + terrain_dim = {spec['char_dim'] + spec['terrain_dim']}")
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
