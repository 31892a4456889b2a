"""Frozen config dataclasses from plain dicts and YAML, with errors that name the bad field.

    cfg = from_dict(EnvConfig, {"terrain": "steps", "reward": {"weights": {"pose": 0.5, ...}}})
    cfg = load_yaml("configs/flat.yaml", EnvConfig)
    cfg = apply_overrides(cfg, ["reward.target_speed=1.2", "substeps=12"])

Nested dataclasses come from nested dicts; tuples from lists; unknown keys, wrong types and
non-finite numbers (``.nan``, ``.inf``) raise ``ConfigError`` with the dotted path of the field
and what it accepts.

YAML is read as YAML 1.2 (ruamel.yaml's safe loader), so ``1e-4`` is a number, as it is in
JSON and Python; PyYAML reads YAML 1.1, where it is a string. :func:`dump_yaml` writes what
:func:`parse_yaml` reads back as the same data.
"""

from __future__ import annotations

import dataclasses
import difflib
import io
import math
import types
import typing
from pathlib import Path
from typing import Any, TypeVar

from ruamel.yaml import YAML
from ruamel.yaml.error import MarkedYAMLError, YAMLError

from plaid.compat import ENV_FIELDS_MOVED, MovedFieldError, move_fields, moved_path
from plaid.limits import MAX_SEED

T = TypeVar("T")

LEAF_FIELDS = frozenset({"experts", "task_weights", "terrain_params", "terrains",
                         "reward_weights"})
"""The config fields (at any depth) whose value is one mapping, not a section of fields to look
into: a distillation's ``task -> expert``, a multi-task run's ``task -> share of the envs``, a
terrain's overrides, the training-only terrains and the training reward's weights (optional:
None, or the weights it names over their defaults).
:func:`differences` compares them whole, and a mapping of overrides (an experiment's
``stages``) sets them whole."""


_OLD_LEAVES = frozenset(old.rsplit(".", 1)[-1] for old, new in ENV_FIELDS_MOVED.items()
                        if new.rsplit(".", 1)[-1] in LEAF_FIELDS)
"""The old names of fields of :data:`LEAF_FIELDS` (``train_terrains``, ``train_weights``)."""


def is_leaf(key: str, value: Any) -> bool:
    """Whether the config value ``value`` under ``key`` (a field's name, or a dotted path to
    it) is one value rather than a section of fields to look into: anything but a mapping, and
    the mappings of :data:`LEAF_FIELDS` (under their old names too)."""
    return not isinstance(value, dict) or key.rsplit(".", 1)[-1] in LEAF_FIELDS | _OLD_LEAVES


class ConfigError(ValueError):
    """A config value or key that is not allowed; the message names the field."""


def _did_you_mean(key: str, names: list[str]) -> str:
    close = difflib.get_close_matches(key, names, n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _yaml() -> YAML:
    yaml = YAML(typ="safe", pure=True)  # YAML 1.2; a new instance each time: they keep state
    yaml.default_flow_style = False
    yaml.sort_base_mapping_type_on_output = False  # keep the fields in their dataclass order
    return yaml


def _yaml_problem(err: YAMLError) -> str:
    """One line from a ruamel.yaml error (its own message spans several, with excerpts)."""
    if isinstance(err, MarkedYAMLError) and err.problem:
        where = err.problem_mark or err.context_mark
        at = f" at line {where.line + 1}, column {where.column + 1}" if where else ""
        context = f" ({err.context})" if err.context else ""
        return " ".join(f"{err.problem}{context}{at}".split())
    return " ".join(str(err).split()) or type(err).__name__


def parse_yaml(text: str, source: str = "") -> Any:
    """The data of a YAML 1.2 document; malformed YAML raises ``ConfigError`` saying where it
    broke, after ``source:`` (what the text is: an override, a file) when given."""
    try:
        return _yaml().load(text)
    except YAMLError as err:
        prefix = f"{source}: " if source else ""
        raise ConfigError(f"{prefix}not valid YAML: {_yaml_problem(err)}") from None


def read_yaml(path: str | Path) -> Any:
    """The data of a YAML 1.2 file (``{}`` for an empty one). An unreadable file or malformed
    YAML raises ``ConfigError``; the message does not repeat the path, its callers name it."""
    try:
        text = Path(path).read_text()
    except OSError as err:
        raise ConfigError(f"cannot read it ({err.strerror or err})") from None
    except UnicodeDecodeError:
        raise ConfigError("not a text file") from None
    data = parse_yaml(text)
    return {} if data is None else data


def dump_yaml(data: Any) -> str:
    """YAML text of plain data that :func:`parse_yaml` reads back as the same data (strings
    that YAML 1.2 would read as numbers, such as ``1e5``, are quoted)."""
    out = io.StringIO()
    _yaml().dump(data, out)
    return out.getvalue()


def _finite(value: Any, path: str) -> Any:
    """``value`` if no number inside it is NaN or infinite."""
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{path}: expected a finite number, got {value}")
    if isinstance(value, dict):
        for k, v in value.items():
            _finite(v, f"{path}.{k}")
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            _finite(v, f"{path}[{i}]")
    return value


def _field_default(cls: type, name: str) -> Any:
    """The default value of the dataclass field ``name`` of ``cls`` (None when it has none)."""
    for f in dataclasses.fields(cls):
        if f.name == name:
            if f.default is not dataclasses.MISSING:
                return f.default
            if f.default_factory is not dataclasses.MISSING:
                return f.default_factory()
    return None


def _convert(value: Any, hint: Any, path: str) -> Any:
    origin = typing.get_origin(hint)
    if hint is Any:
        return _finite(value, path)
    if dataclasses.is_dataclass(hint):
        if isinstance(value, hint):
            return value
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping of {hint.__name__} fields, "
                              f"got {type(value).__name__}")
        return from_dict(hint, value, path)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(hint)
        if value is None and type(None) in args:
            return None
        errors = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return _convert(value, arg, path)
            except ConfigError as err:
                errors.append(str(err))
        raise ConfigError(errors[0] if errors else f"{path}: bad value {value!r}")
    if origin is tuple:
        args = typing.get_args(hint)
        if not isinstance(value, (list, tuple)):
            raise ConfigError(f"{path}: expected a list, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_convert(v, args[0], f"{path}[{i}]") for i, v in enumerate(value))
        if len(args) != len(value):
            raise ConfigError(f"{path}: expected {len(args)} values, got {len(value)}")
        return tuple(_convert(v, a, f"{path}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
    if origin is dict or hint is dict:
        if not isinstance(value, dict):
            raise ConfigError(f"{path}: expected a mapping, got {value!r}")
        return _finite(dict(value), path)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigError(f"{path}: expected a number, got {value!r}")
        return _finite(float(value), path)
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{path}: expected an integer, got {value!r}")
        return value
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: expected true or false, got {value!r}")
        return value
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{path}: expected a string, got {value!r}")
        return value
    return _finite(value, path)


def from_dict(cls: type[T], data: dict, path: str = "", base: T | None = None) -> T:
    """An instance of the dataclass ``cls`` from ``data``; missing keys keep their defaults.

    The defaults are ``base``'s values when it is given, and otherwise the fields' own: so a
    mapping for a nested config starts from the *field's* default, not its class's (``env:
    {substeps: 12}`` in a training config keeps ``TrainConfig.env``'s 15 s episodes). A class's
    ``moved_fields`` (old dotted name -> new, ``plaid.compat``) are read under their new names."""
    if not isinstance(data, dict):
        raise ConfigError(f"{path or cls.__name__}: expected a mapping, got {type(data).__name__}")
    moved = getattr(cls, "moved_fields", None)
    if moved:
        try:
            data = move_fields(data, moved, path)
        except MovedFieldError as err:
            raise ConfigError(str(err)) from None
    prepare = getattr(cls, "prepare_dict", None)  # a class may derive fields before checks
    if prepare is not None:
        data = prepare(dict(data))
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    values = {}
    for key, value in data.items():
        where = f"{path}.{key}" if path else key
        if key not in names:
            raise ConfigError(f"unknown field {where!r}{_did_you_mean(key, names)}; "
                              f"the fields of {cls.__name__} are {', '.join(names)}")
        default = getattr(base, key) if base is not None else _field_default(cls, key)
        if isinstance(value, dict) and dataclasses.is_dataclass(hints[key]) \
                and isinstance(default, hints[key]):
            values[key] = from_dict(hints[key], value, where, base=default)
        else:
            values[key] = _convert(value, hints[key], where)
    try:
        return dataclasses.replace(base, **values) if base is not None else cls(**values)
    except ConfigError:
        raise
    except (ValueError, TypeError) as err:
        raise ConfigError(f"{path or cls.__name__}: {err}") from err


def to_dict(config: Any) -> dict:
    """The plain-dict (YAML-ready) form of a config dataclass."""

    def plain(v: Any) -> Any:
        if dataclasses.is_dataclass(v):
            return {f.name: plain(getattr(v, f.name)) for f in dataclasses.fields(v)}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return v

    return plain(config)


def load_yaml(path: str | Path, cls: type[T], missing: dict | None = None) -> T:
    """Read a YAML 1.2 file into the dataclass ``cls``; an unreadable file, malformed YAML and
    bad fields raise ``ConfigError`` (naming the field, not the file). ``missing``: values for
    top-level fields the file does not name (instead of the fields' defaults)."""
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise ConfigError(f"expected a mapping of {cls.__name__} fields, "
                          f"got {type(data).__name__}")
    return from_dict(cls, {**(missing or {}), **data}, "")


def differences(a: dict, b: dict, prefix: str = "") -> list[str]:
    """Dotted names of the fields where two config dicts (:func:`to_dict`) differ; a field of
    :data:`LEAF_FIELDS` is named whole (``env.terrain_params``)."""
    out = []
    for key in sorted(set(a) | set(b), key=str):
        x, y = a.get(key), b.get(key)
        if not (is_leaf(key, x) or is_leaf(key, y)):
            out += differences(x, y, f"{prefix}{key}.")
        elif x != y:
            out.append(f"{prefix}{key}")
    return out


def check_seed(seed, where: str) -> None:
    """A seed is an integer in [0, :data:`plaid.limits.MAX_SEED`] (what every random source
    takes)."""
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise ValueError(f"{where}: a seed must be an integer in [0, {MAX_SEED}], got {seed!r}")


def _new_path(cls: type, parts: list[str]) -> list[str]:
    """The dotted path ``parts`` into the dataclass ``cls`` with every field that moved (a
    section's ``moved_fields``) under its new name."""
    out: list[str] = []
    while parts and dataclasses.is_dataclass(cls):
        parts = moved_path(parts, getattr(cls, "moved_fields", None) or {})
        hint = typing.get_type_hints(cls).get(parts[0])
        out.append(parts.pop(0))
        cls = next((a for a in typing.get_args(hint) if dataclasses.is_dataclass(a)), hint)
    return out + parts


def apply_overrides(config: T, overrides: list[str], fields: dict | None = None) -> T:
    """``config`` with top-level ``fields`` replaced and ``a.b.c=value`` overrides applied
    (values parsed as YAML 1.2), validated once, after all of them. A field that moved
    (``plaid.compat``) may be named the old way."""
    data = to_dict(config)
    data.update(to_dict(fields or {}))
    for item in overrides:
        if "=" not in item:
            raise ConfigError(f"override {item!r} must look like field.path=value")
        key, raw = item.split("=", 1)
        node = data
        parts = _new_path(type(config), key.strip().split("."))
        for i, part in enumerate(parts[:-1]):
            if not isinstance(node.get(part), dict):
                raise ConfigError(f"override {key!r}: {'.'.join(parts[:i + 1])!r} is not a "
                                  f"section of the config")
            node = node[part]
        node[parts[-1]] = parse_yaml(raw, f"override {key.strip()}={raw}")
    return from_dict(type(config), data)
