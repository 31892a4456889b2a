"""``plaid train``'s work: its config from the defaults, a file, the flags and ``--set``, the
checks of a ``--resume`` and of the policies it starts from, and the run itself.

The command's flags are :func:`plaid.cli.build_parser`'s; this module turns them into a
:class:`plaid.train.config.TrainConfig` (:func:`train_config`) and trains it (:func:`train`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from plaid.cli_common import fail
from plaid.io import RUN_FILES, move_aside


def train(args: argparse.Namespace) -> int:
    """``plaid train``: check everything it starts from, move an old run aside (``--force``),
    train, and print the summary as a JSON line."""
    from plaid.config import ConfigError
    from plaid.train.checkpoint import CheckpointError
    from plaid.train.runner import Trainer, load_networks

    if args.resume and args.force:
        return fail("train", "--resume and --force exclude each other: --resume continues the "
                             "run in --out, --force moves it aside and starts afresh")
    held = [name for name in RUN_FILES if (args.out / name).exists()]
    if held and not (args.resume or args.force):
        return fail("train", f"--out {args.out} already holds a run ({', '.join(held)}); "
                             f"continue it with --resume, or start afresh with --force (which "
                             f"moves the old run aside)")
    try:
        config = train_config(args)
        # its budget and the policies it starts from, checked before anything is moved
        if not args.resume:
            config.check_budget()
        if config.init and not args.resume:
            load_networks(config.init, config.net.kind, config.env, config.net)
        for source in dict.fromkeys(config.experts.values()):
            load_networks(source, None, config.env)
    except (ConfigError, CheckpointError, ValueError) as err:
        return fail("train", str(err))
    if held and args.force:
        try:
            aside = move_aside(args.out)
        except OSError as err:
            return fail("train", f"--force: cannot move {args.out} aside ({err})")
        print(f"moved the old run in {args.out} to {aside}", flush=True)
    try:
        trainer = Trainer(config, args.out, resume=args.resume)
    except (CheckpointError, ValueError) as err:
        return fail("train", str(err))
    budget = f" or {config.minutes} minutes" if config.minutes else ""
    print(f"training {config.algo} on {', '.join(config.all_tasks)} for "
          f"{config.total_steps:,} steps{budget}; run directory {args.out}", flush=True)
    summary = trainer.run(progress=not args.no_progress)
    print(json.dumps(summary), flush=True)
    return 0


def train_config(args: argparse.Namespace):
    """The TrainConfig of ``plaid train``: the defaults (or the run's own config.yaml with
    --resume), then --config, then the flags, then --set. With --resume, settings that change
    what the run computes are an error: a run continues with its own config."""
    from plaid.config import ConfigError, apply_overrides, differences, load_yaml, to_dict
    from plaid.compat import TRAIN_WRITTEN_BEFORE
    from plaid.train.config import RUNTIME_FIELDS, TrainConfig

    def load(path: Path, what: str, missing: dict | None = None) -> TrainConfig:
        try:
            return load_yaml(path, TrainConfig, missing)
        except ConfigError as err:
            raise ConfigError(f"{what} {path}: {err}") from None

    flags = {"task": args.task, "algo": args.algo, "seed": args.seed,
             "total_steps": args.steps, "minutes": args.minutes, "init": args.init}
    flags = {k: v for k, v in flags.items() if v is not None}
    if any(o.partition("=")[0].strip() == "env.terrain" for o in args.overrides):
        raise ConfigError("--set env.terrain: a run's terrain is its task; use --task")
    if not args.resume:
        base = load(args.config, "--config") if args.config is not None else TrainConfig()
        config = apply_overrides(base, args.overrides, flags)
        return with_init_architecture(config, args) if config.init else config
    saved_path = args.out / "config.yaml"
    if not saved_path.is_file():
        raise ConfigError(f"--resume: {args.out} has no config.yaml (not a run)")
    saved = load(saved_path, "--resume:", TRAIN_WRITTEN_BEFORE)  # the run's own, as it was written
    base = load(args.config, "--config") if args.config is not None else saved
    config = apply_overrides(base, args.overrides, flags)
    changed = [k for k in differences(to_dict(saved), to_dict(config))
               if k.split(".")[0] not in RUNTIME_FIELDS]
    if changed:
        given = changing_options(args, flags, changed)
        raise ConfigError(f"--resume continues {args.out} with its own config, and "
                          f"{', '.join(given)} would make it a different config "
                          f"({', '.join(changed)} differ); drop them (only "
                          f"{' and '.join(RUNTIME_FIELDS)} may change), or train a new run "
                          f"into another --out")
    return config


def with_init_architecture(config, args: argparse.Namespace):
    """``config`` with the architecture of its init's policy (hidden sizes, activation, a
    sighted init's terrain layers) where neither ``--config`` nor ``--set`` names the field, so
    that the run's config.yaml says what it trains; a named field that differs is refused when
    the init is loaded (:func:`plaid.train.loading.load_networks`)."""
    import dataclasses

    from plaid.config import read_yaml
    from plaid.networks import from_spec
    from plaid.train.checkpoint import load_checkpoint, resolve
    from plaid.train.loading import architecture_differences

    named = {o.partition("=")[0].strip() for o in args.overrides}
    if args.config is not None:
        section = read_yaml(args.config).get("net")
        named |= {f"net.{k}" for k in section} if isinstance(section, dict) else set()
    spec = load_checkpoint(resolve(config.init), require=("policy_spec",))["policy_spec"]
    try:
        from_spec(spec)  # a spec plaid builds, within its bounds: else refused, naming the
    except ValueError:   # file, when the init is loaded
        return config
    found = {name.split(".", 1)[1]: have for name, have, _ in
             architecture_differences(spec, config.net) if name not in named}
    if "hidden" in found:
        found["hidden"] = tuple(found["hidden"])
    return dataclasses.replace(config, net=dataclasses.replace(config.net, **found)) \
        if found else config


def changing_options(args: argparse.Namespace, flags: dict, changed: list[str]) -> list[str]:
    """The options of a ``--resume`` command that change its run's config (``changed``, the
    dotted fields that differ): the flags and ``--set`` fields among them, and ``--config``
    for the rest; every option given when none of them names a field."""
    flag = {k: f"--{'steps' if k == 'total_steps' else k}" for k in flags}
    sets = [o.partition("=")[0].strip() for o in args.overrides]
    named = [flag[k] for k in flags if k in changed]
    named += [f"--set {k}" for k in sets if k in changed]
    rest = set(changed) - set(flags) - set(sets)
    if args.config is not None and (rest or not named):
        named.insert(0, f"--config {args.config}")
    return named or [*flag.values(), *(["--set"] if sets else [])]
