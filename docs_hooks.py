"""MkDocs hooks of plaid's documentation site (``mkdocs.yml``: ``hooks``).

The configuration reference, ``configuration.md``, is generated at build time from the config
dataclasses themselves: every field of an experiment config and of a training config, with its
default (the value the enclosing config gives it: ``train.env.episode_seconds`` is 15, not
``EnvConfig``'s 100) and its docstring, so that the page cannot disagree with the code.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import textwrap
import types
import typing

from mkdocs.structure.files import File

PAGE = "configuration.md"

INTRO = """# Configuration reference

Every field that a YAML config file, `plaid train --set a.b=value` or an experiment's `stages`
overrides can set, with its default. Generated from the config dataclasses' docstrings when the
site is built. An experiment file is the first table's fields; its `train` section is a training
config, whose sections follow. Names that older plaids used (`env.stall_seconds`,
`env.reward.speed_gate`, ...) are still read, under their new names in `env.training`
(CHANGELOG.md).
"""


def _attribute_docs(cls: type) -> dict[str, str]:
    """Field name -> the string literal that follows it in the class body."""
    try:
        tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    except (OSError, TypeError):
        return {}
    body = tree.body[0].body if tree.body and isinstance(tree.body[0], ast.ClassDef) else []
    docs = {}
    for node, after in zip(body, body[1:]):
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name) \
                and isinstance(after, ast.Expr) and isinstance(after.value, ast.Constant) \
                and isinstance(after.value.value, str):
            docs[node.target.id] = inspect.cleandoc(after.value.value)
    return docs


def _inline(text: str) -> str:
    """A docstring as one table cell: reST roles and double backticks as Markdown code."""
    text = " ".join(text.split())
    for role in (":func:", ":class:", ":meth:", ":mod:", ":data:", ":attr:"):
        text = text.replace(role, "")
    return text.replace("``", "`").replace("|", "\\|")


def _type_name(hint: object) -> str:
    """``int``, ``RewardWeights | None``, ``tuple``: a field's type as a reader names it."""
    args = typing.get_args(hint)
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return " \\| ".join(_type_name(a) for a in args)
    if hint is type(None):
        return "None"
    origin = typing.get_origin(hint) or hint
    return getattr(origin, "__name__", str(origin))


def _default(value: object) -> str:
    if isinstance(value, str):
        return f'`"{value}"`'
    if isinstance(value, tuple):
        value = list(value)
    return f"`{value!r}`" if not isinstance(value, (dict, list)) or value else f"`{value}`"


def _section(title: str, path: str, instance: object, out: list[str]) -> None:
    """``out`` += one table for the dataclass ``instance`` at ``path``, then one per section
    inside it."""
    cls = type(instance)
    docs = _attribute_docs(cls)
    hints = typing.get_type_hints(cls)
    nested = []
    rows = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        value = getattr(instance, f.name)
        name = f"{path}.{f.name}" if path else f.name
        if dataclasses.is_dataclass(value):
            nested.append((name, value))
            default = f"section [`{name}`](#{name.replace('.', '')})"
        else:
            default = _default(value)
        rows.append(f"| `{f.name}` | {_type_name(hints[f.name])} | {default} | "
                    f"{_inline(docs.get(f.name, ''))} |")
    anchor = path.replace(".", "") or title.lower().replace(" ", "-")
    out += [f"## {title} {{#{anchor}}}", ""]
    doc = inspect.getdoc(cls)
    if doc and not doc.startswith(f"{cls.__name__}("):
        out += [_inline(doc.split("\n\n")[0]), ""]
    out += ["| field | type | default | what it does |", "|---|---|---|---|", *rows, ""]
    for name, value in nested:
        _section(f"`{name}`", name, value, out)


def reference() -> str:
    """The configuration reference page (see the module's docstring)."""
    from plaid.experiment.config import ExperimentConfig

    config = ExperimentConfig()
    out = [INTRO]
    _section("Experiment", "", config, out)
    return "\n".join(out) + "\n"


def on_files(files, config):
    files.append(File.generated(config, PAGE, content=reference()))
    return files
