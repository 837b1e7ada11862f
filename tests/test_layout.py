"""The package's layout: stages that import only downwards, no circle, modules and functions short.

The stages, in the order the data goes through them: ``model -> paths -> laws -> simulation
-> studies / optimum -> bench -> output -> cli``. The modules at the package's top level and in
``redundancy/common`` are the base every stage may use; they import no stage. Every import
counts, at a module's top, inside a function or under ``TYPE_CHECKING``.

The known exceptions are named below; each test also asserts that every one of them still
breaks its rule, so the lists can only shrink.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from functools import cache
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "redundancy"

#: The stage of each room (a subpackage of ``redundancy``); a room imports only from its own
#: stage or a lower one, and from the base.
STAGES = {
    "model": 0,
    "paths": 1,
    "laws": 2,
    "simulation": 3,
    "studies": 4,
    "optimum": 4,
    "bench": 5,
    "output": 6,
    "cli": 7,
}

#: Rooms that every stage may use: they import no stage.
BASE_ROOMS = {"common"}

#: Modules that may import anything: the package's own front (its public names) and its
#: ``python -m`` entry.
FRONTS = {"redundancy", "redundancy.__main__"}

MAX_MODULE_LINES = 500
MAX_FUNCTION_LINES = 80

#: Imports from a lower stage to a higher one, each with why it is still there.
KNOWN_UPWARD_IMPORTS: set[tuple[str, str]] = set()

#: Modules over MAX_MODULE_LINES lines.
KNOWN_LONG_MODULES: set[str] = set()

#: Functions over MAX_FUNCTION_LINES lines, as ``module:qualified name``.
KNOWN_LONG_FUNCTIONS: set[str] = set()


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


@cache
def modules() -> dict[str, tuple[Path, ast.Module]]:
    """Every module of the package: its name -> (file, syntax tree)."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        found[module_name(path)] = (path, ast.parse(path.read_text(encoding="utf-8")))
    return found


def imported(name: str) -> set[str]:
    """The modules of the package that module ``name`` imports, anywhere in it."""
    path, tree = modules()[name]
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    targets = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[: len(parts) - node.level + 1])
                source = f"{base}.{node.module}" if node.module else base
            else:
                source = node.module or ""
            targets.add(source)
            # ``from . import kernels`` imports a module, not a name of the package
            targets.update(f"{source}.{alias.name}" for alias in node.names)
    return {target for target in targets if target in modules()}


def room(name: str) -> str | None:
    """The room of module ``name``: its subpackage of ``redundancy``, or None at the top."""
    parts = name.split(".")
    return parts[1] if len(parts) > 2 or (len(parts) == 2 and parts[1] in STAGES) else None


def is_base(name: str) -> bool:
    return room(name) is None or room(name) in BASE_ROOMS


def upward_imports() -> set[tuple[str, str]]:
    """(importer, imported) pairs that go from a stage up to a higher one, or from the base
    into a stage."""
    found = set()
    for name in modules():
        if name in FRONTS:
            continue
        for target in imported(name):
            if is_base(target):
                continue
            if is_base(name) or STAGES[room(target)] > STAGES[room(name)]:
                found.add((name, target))
    return found


def test_no_stage_imports_a_higher_one():
    upward = upward_imports()
    assert upward - KNOWN_UPWARD_IMPORTS == set()
    assert KNOWN_UPWARD_IMPORTS - upward == set(), "fixed: take it off KNOWN_UPWARD_IMPORTS"


def test_the_stages_and_the_base_are_what_the_layout_names():
    rooms = {room(name) for name in modules()} - {None}
    assert rooms == set(STAGES) | BASE_ROOMS


def packages_graph() -> dict[str, set[str]]:
    """Package -> the packages its modules import (the known upward imports left out)."""
    graph: dict[str, set[str]] = defaultdict(set)
    for name in modules():
        if name in FRONTS:
            continue
        path, _ = modules()[name]
        own = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for target in imported(name):
            if (name, target) in KNOWN_UPWARD_IMPORTS:
                continue
            target_path, _ = modules()[target]
            other = target if target_path.name == "__init__.py" else target.rpartition(".")[0]
            if other != own:
                graph[own].add(other)
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []

    def visit(node: str) -> None:
        index[node] = low[node] = len(index)
        stack.append(node)
        on_stack.add(node)
        for other in graph.get(node, ()):
            if other not in index:
                visit(other)
                low[node] = min(low[node], low[other])
            elif other in on_stack:
                low[node] = min(low[node], index[other])
        if low[node] == index[node]:
            component = []
            while True:
                member = stack.pop()
                on_stack.discard(member)
                component.append(member)
                if member == node:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for node in sorted(graph):
        if node not in index:
            visit(node)
    return found


def test_no_import_circle_between_packages():
    # (the package's front, redundancy/__init__.py, imports every room: left out)
    graph = packages_graph()
    graph.pop("redundancy", None)
    for targets in graph.values():
        targets.discard("redundancy")
    assert circles(graph) == []


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]


def long_modules() -> set[str]:
    return {
        name
        for name, (path, _) in modules().items()
        if len(path.read_text(encoding="utf-8").splitlines()) > MAX_MODULE_LINES
    }


def test_no_module_is_over_500_lines():
    long = long_modules()
    assert long - KNOWN_LONG_MODULES == set()
    assert KNOWN_LONG_MODULES - long == set(), "shortened: take it off KNOWN_LONG_MODULES"


def functions(node: ast.AST, prefix: str = ""):
    """Every function under ``node``, methods and nested ones too: (qualified name, lines)."""
    for child in ast.iter_child_nodes(node):
        if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            qualified = f"{prefix}{child.name}"
            if not isinstance(child, ast.ClassDef):
                start = min([child.lineno, *(d.lineno for d in child.decorator_list)])
                yield qualified, child.end_lineno - start + 1
            yield from functions(child, qualified + ".")


def long_functions() -> set[str]:
    return {
        f"{name}:{qualified}"
        for name, (_, tree) in modules().items()
        for qualified, lines in functions(tree)
        if lines > MAX_FUNCTION_LINES
    }


def test_no_function_is_over_80_lines():
    long = long_functions()
    assert long - KNOWN_LONG_FUNCTIONS == set()
    assert KNOWN_LONG_FUNCTIONS - long == set(), "shortened: take it off KNOWN_LONG_FUNCTIONS"
