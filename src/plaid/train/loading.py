"""Networks and policies from a run directory or a checkpoint: the start of a transfer (an
``init``), a distillation's experts, and a trained policy to act with.

    policy, value, data = load_networks("runs/flat", "sighted")  # blind -> sighted by injection
    act, config = load_policy("runs/flat")  # numpy observations -> mean actions
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from plaid.compat import upgrade_train_config
from plaid.config import differences, to_dict
from plaid.envs.config import EnvConfig
from plaid.networks import from_spec, inject_terrain
from plaid.physics.biped import NUM_JOINTS
from plaid.task.observations import CHARACTER_SIZE, OBS_SIZE, TERRAIN_SAMPLES
from plaid.train.checkpoint import CheckpointError, load_checkpoint, resolve
from plaid.train.config import TrainConfig

MEANING_FIELDS = ("action_mode", "residual_scale", "control_hz", "gait")
"""The env settings that give a policy's observations and actions their meaning: how an action
sets the PD targets (``action_mode``, and ``residual_scale`` where both are residual), the clip
that residual actions and the observed phase follow (``gait``), and the control rate at which
the phase advances (``control_hz``). An init or expert trained with other values reads and acts
in another language; the terrain, the reward, the physics' substeps and the training-only
shaping may differ (a transfer's or a distillation's very point)."""


def meaning_differences(trained: dict, env: EnvConfig) -> list[tuple[str, Any, Any]]:
    """``(field, value trained with, value in env)`` for each field of :data:`MEANING_FIELDS`
    where a checkpoint's training config (``data["trainer"]["config"]``) and ``env``, the env of
    the run that loads it, differ. A field that the saved config lacks has its default."""
    saved = {**to_dict(TrainConfig().env), **(trained.get("env") or {})}
    saved["gait"] = {**to_dict(TrainConfig().env.gait), **(saved["gait"] or {})}
    run = to_dict(env)
    names = [n for n in MEANING_FIELDS if n != "residual_scale"
             or saved["action_mode"] == run["action_mode"] == "residual"]
    return [(f"env.{name}", _at(saved, name), _at(run, name))
            for name in differences({n: saved[n] for n in names}, {n: run[n] for n in names})]


def layout_differences(data: dict) -> list[tuple[str, Any, Any]]:
    """``(field, value in the checkpoint, value here)`` for each dimension of a checkpoint's
    networks (``policy_spec``, ``value_spec``) that is not the one this plaid's observation
    layout (:mod:`plaid.task.observations`) and action size give a net of its kind."""
    out = []
    for which in ("policy_spec", "value_spec"):
        spec = data[which]
        sighted = spec.get("kind") == "sighted"
        want = {"obs_dim": OBS_SIZE if sighted else CHARACTER_SIZE}
        if sighted:
            want.update(char_dim=CHARACTER_SIZE, terrain_dim=TERRAIN_SAMPLES)
        if "action_dim" in spec:
            want["action_dim"] = NUM_JOINTS
        out += [(f"{which}.{k}", spec.get(k), v) for k, v in want.items() if spec.get(k) != v]
    return out


def check_meaning(data: dict, env: EnvConfig, path: str | Path) -> None:
    """Raise :class:`CheckpointError` if the networks of checkpoint ``data`` (read from
    ``path``) read observations or give actions that mean something else in a run on ``env``
    (:func:`meaning_differences`, :func:`layout_differences`), naming every field that differs,
    with its value in the checkpoint and in the run."""
    trained = (data.get("trainer") or {}).get("config")
    found = layout_differences(data)
    if isinstance(trained, dict):
        found += meaning_differences(trained, env)
    if found:
        raise CheckpointError(f"{path} was trained on other observations or actions than this "
                              f"run's: {_listed(found)}. A policy reads and acts by these; its "
                              f"terrain, reward and training-only settings may differ")


def _listed(found: list[tuple[str, Any, Any]]) -> str:
    """``(field, in the checkpoint, in the run)`` triples as one phrase for an error."""
    return "; ".join(f"{name} is {have!r} there and {want!r} in this run"
                     for name, have, want in found)


def _at(config: dict, dotted: str) -> Any:
    for key in dotted.split("."):
        config = config[key]
    return config


def module_of(data: dict, spec: str, path: str | Path, state: str | None = None):
    """The module that checkpoint ``data`` (read from ``path``) describes under ``spec``
    (``policy_spec`` or ``value_spec``), with its weights from ``data["algo"][state]`` where
    ``state`` is given; a spec or weights that plaid does not build raise
    :class:`CheckpointError` naming the file (a spec names plain data only, never code, and
    its sizes are bounded: :mod:`plaid.limits`)."""
    try:
        module = from_spec(data[spec])
        if state is not None:
            module.load_state_dict(data["algo"][state])
    except (ValueError, TypeError, KeyError, RuntimeError) as err:
        raise CheckpointError(f"{path}: its {spec} is not one plaid builds: "
                              f"{str(err).splitlines()[0] if str(err) else type(err).__name__}"
                              ) from None
    return module


ARCHITECTURE = ("hidden", "activation", "conv_filters", "conv_width", "terrain_dense")
"""The :class:`plaid.networks.NetConfig` fields that a policy's spec fixes (the last three only
for a sighted one): a run from an init keeps them."""


def architecture_differences(policy_spec: dict, net) -> list[tuple[str, Any, Any]]:
    """``(net.<field>, in the checkpoint, in net)`` for each :data:`ARCHITECTURE` field where the
    checkpoint's ``policy_spec`` and the :class:`NetConfig` ``net`` differ."""
    found = []
    for name in ARCHITECTURE:
        if name in policy_spec:
            have, want = policy_spec[name], getattr(net, name)
            if (list(have) if name == "hidden" else have) != \
                    (list(want) if name == "hidden" else want):
                found.append((f"net.{name}", have, want))
    return found


def load_networks(source: str | Path, kind: str | None = None, env: EnvConfig | None = None,
                  net=None):
    """Policy and value function of a run or checkpoint, made sighted if ``kind`` asks. With
    ``env``, the env of the run that loads them, a checkpoint trained on observations or actions
    of another meaning raises :class:`CheckpointError` (:func:`check_meaning`); with ``net``,
    the run's :class:`NetConfig`, so does one of another architecture
    (:func:`architecture_differences`), which the run would keep while its config said
    otherwise."""
    path = resolve(source)
    data = load_checkpoint(path, require=("policy_spec", "value_spec", "algo"))
    if env is not None:
        check_meaning(data, env, path)
    policy = module_of(data, "policy_spec", path, "policy")  # a spec plaid builds, first
    value = module_of(data, "value_spec", path, "value")
    if net is not None:
        found = architecture_differences(data["policy_spec"], net)
        if found:
            raise CheckpointError(f"{path} has another architecture than this run's config "
                                  f"says ({_listed(found)}); a run from an init keeps the "
                                  f"init's networks: drop those settings or give the init's "
                                  f"values")
    have = data["policy_spec"]["kind"]
    if kind is not None and kind != have:
        if (have, kind) != ("blind", "sighted"):
            raise CheckpointError(f"cannot turn a {have} policy into a {kind} one; input "
                                  f"injection goes from blind to sighted")
        policy, value = inject_terrain(policy), inject_terrain(value)
    return policy, value, data


def load_policy_module(source: str | Path, which: str = "best"):
    """The policy module (in eval mode) of a run or checkpoint, and the config it was trained
    with (fields added since it was written as :func:`plaid.compat.upgrade_train_config` reads
    them, as a resume does)."""
    from plaid.config import from_dict

    from plaid.config import ConfigError

    path = resolve(source, which)
    data = load_checkpoint(path, require=("policy_spec", "algo", "trainer"))
    policy = module_of(data, "policy_spec", path, "policy")
    try:
        config = from_dict(TrainConfig, upgrade_train_config(data["trainer"]["config"]))
    except (ConfigError, KeyError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: its training config is not one plaid reads: {err}"
                              ) from None
    return policy.eval(), config


def load_policy(source: str | Path, which: str = "best"):
    """The deterministic policy (numpy observations -> mean actions) of a run or checkpoint,
    and the config it was trained with."""
    policy, config = load_policy_module(source, which)
    return policy.as_numpy(), config
