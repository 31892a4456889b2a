"""The import graph of the plaid package has no cycle, counting the imports inside functions."""

import ast
from pathlib import Path

import plaid

SOURCE = Path(plaid.__file__).parent


def _module(path: Path) -> str:
    parts = ("plaid",) + path.relative_to(SOURCE).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _graph() -> dict[str, set[str]]:
    """module -> the plaid modules it imports anywhere in its file."""
    files = {_module(p): p for p in SOURCE.rglob("*.py")}
    graph = {}
    for module, path in files.items():
        imported = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                imported |= {a.name for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported |= {node.module} | {f"{node.module}.{a.name}" for a in node.names}
        graph[module] = {m for m in imported if m in files and m != module}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of the graph (its modules, the first repeated at the end), or None."""
    state: dict[str, str] = {}
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = "open"
        path.append(node)
        for child in sorted(graph[node]):
            if state.get(child) == "open":
                return path[path.index(child):] + [child]
            if child not in state and (found := visit(child)):
                return found
        state[node] = "done"
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_one():
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert _cycle({"a": {"b"}, "b": set()}) is None


def test_the_import_graph_has_no_cycle():
    graph = _graph()
    assert graph["plaid.cli"] >= {"plaid.cli_experiment", "plaid.cli_files"}
    assert "plaid.viz.policy" in graph["plaid.cli_files"]
    assert _cycle(graph) is None, " -> ".join(_cycle(graph))


FLOORS = {"config": 0, "io": 0, "compat": 0, "runtime": 0, "provenance": 0, "limits": 0,
          "outputs": 0, "physics": 1, "motion": 2, "task": 3, "envs": 4, "networks": 5, "algos": 6, "train": 7, "viz": 8,
          "experiment": 9, "configs": 9, "policy": 10, "cli": 10, "cli_common": 10,
          "cli_train": 10, "cli_files": 10, "cli_experiment": 10, "export": 10, "__main__": 10}
"""The package's floors, low to high: a module imports only from its own floor and below."""


def _floor(module: str) -> int:
    parts = module.split(".")
    return 10 if len(parts) == 1 else FLOORS[parts[1]]


def test_every_module_has_a_floor():
    assert {m.split(".")[1] for m in _graph() if "." in m} <= set(FLOORS)


def test_no_module_imports_from_a_floor_above_its_own():
    upward = sorted(f"{m} -> {d}" for m, deps in _graph().items() for d in deps
                    if _floor(d) > _floor(m))
    assert upward == []


def test_no_source_file_is_over_400_lines():
    long = {str(p.relative_to(SOURCE)): n for p in SOURCE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > 400}
    assert long == {}
