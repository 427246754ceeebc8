"""The layout: an install holds the brief's four packages and one namespace; no two packages, and no two modules,
import each other (imports inside functions count)."""

import ast
from pathlib import Path

from setuptools import find_packages

ROOT = Path(__file__).resolve().parent.parent
TOP = {"dicontrol", "joint_agent", "plant", "orchestrator", "coupler"}


def _package_of(module: str) -> str:
    """The package a module counts under: a sub-package of the namespace, or a top-level package."""
    parts = module.split(".")
    return ".".join(parts[:2]) if parts[0] == "dicontrol" and len(parts) > 1 else parts[0]


def _imports() -> dict[str, dict[str, str]]:
    """package -> {package it imports: where, first seen}."""
    edges: dict[str, dict[str, str]] = {}
    for path in sorted(p for top in TOP for p in (ROOT / top).rglob("*.py")):
        rel = path.relative_to(ROOT)
        source = _package_of(".".join(rel.with_suffix("").parts))
        for node in ast.walk(ast.parse(path.read_text())):
            names = (
                [node.module]
                if isinstance(node, ast.ImportFrom) and node.module and node.level == 0
                else [a.name for a in node.names]
                if isinstance(node, ast.Import)
                else []
            )
            for name in names:
                target = _package_of(name)
                if target.split(".")[0] in TOP and target != source:
                    edges.setdefault(source, {}).setdefault(target, f"{rel}:{node.lineno}")
    return edges


def test_an_install_holds_the_four_packages_of_the_brief_and_one_namespace():
    """setuptools finds, as pyproject.toml asks, exactly these top-level packages (nothing that may shadow another)."""
    import tomllib

    include = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"]["find"]["include"]
    found = find_packages(str(ROOT), include=include)
    assert {p.split(".")[0] for p in found} == TOP
    assert "dicontrol.bus" in found and "dicontrol.common" in found and (ROOT / "dicontrol" / "py.typed").is_file()


def test_no_two_packages_import_each_other():
    """Package-level imports form no cycle (a -> b -> ... -> a), each edge named with the line that makes it."""
    edges = _imports()
    assert "dicontrol.bus" not in edges.get("dicontrol.common", {})  # the bus is above the common pieces
    cycles = []

    def walk(node: str, path: list[str]) -> None:
        for nxt in edges.get(node, {}):
            if nxt == path[0]:
                cycles.append(" -> ".join(f"{a} ({edges[a][b]})" for a, b in zip(path, [*path[1:], nxt], strict=True)))
            elif nxt not in path and nxt > path[0]:  # each cycle once, from its smallest member
                walk(nxt, [*path, nxt])

    for start in sorted(edges):
        walk(start, [start])
    assert not cycles, cycles


def _modules() -> dict[str, Path]:
    """Every module of the install by its dotted name (a package by its own name, for its ``__init__.py``)."""
    modules = {}
    for path in sorted(p for top in TOP for p in (ROOT / top).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


def _module_imports() -> dict[str, dict[str, str]]:
    """module -> {module it imports: where, first seen}, from every import statement, those in functions too."""
    modules = _modules()

    def module_of(name: str) -> str | None:
        while name and name not in modules:  # ``from a.b import c``: module a.b.c if there is one, else a.b
            name = name.rpartition(".")[0]
        return name or None

    edges: dict[str, dict[str, str]] = {}
    for source, path in modules.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                names = [f"{node.module}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for name in names:
                target = module_of(name)
                if target is not None and target != source:
                    edges.setdefault(source, {}).setdefault(target, f"{path.relative_to(ROOT)}:{node.lineno}")
    return edges


def _cycles(edges: dict[str, dict[str, str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found = []
    for root in sorted(edges):
        if root in index:
            continue
        work = [(root, iter(sorted(edges.get(root, {}))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(edges.get(child, {})))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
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
    return found


def test_the_cycle_finder_finds_a_cycle_through_three_modules():
    """_cycles reports a -> b -> c -> a as one component and leaves an acyclic tail out."""
    edges = {"a": {"b": ""}, "b": {"c": ""}, "c": {"a": "", "d": ""}, "d": {}}
    assert _cycles(edges) == [["a", "b", "c"]]
    assert _cycles({"a": {"b": ""}, "b": {}}) == []


def test_no_two_modules_import_each_other():
    """Module-level imports, those inside functions included, form no cycle; each edge of one is named with its line."""
    edges = _module_imports()
    assert "dicontrol.model.robots" in edges.get("dicontrol.config.system_config", {})  # the walk sees real edges
    report = []
    for component in _cycles(edges):
        members = set(component)
        report.append(
            "; ".join(
                f"{a} -> {b} ({where})"
                for a in component
                for b, where in sorted(edges.get(a, {}).items())
                if b in members
            )
        )
    assert not report, report


def _test_functions(tree: ast.Module) -> list[ast.FunctionDef | ast.AsyncFunctionDef]:
    """The test functions pytest collects from a module: test_* at module level and in its classes."""
    found = []
    scopes = [tree.body]
    while scopes:
        for node in scopes.pop():
            if isinstance(node, ast.ClassDef):
                scopes.append(node.body)
            elif isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef) and node.name.startswith("test"):
                found.append(node)
    return found


def test_every_test_says_what_it_proves():
    """Every test function in tests/**/test_*.py has a docstring that is not empty, saying what the test proves."""
    tests = ROOT / "tests"
    seen, bare = 0, []
    for path in sorted(tests.rglob("test_*.py")):
        for node in _test_functions(ast.parse(path.read_text(), str(path))):
            seen += 1
            if not (ast.get_docstring(node) or "").strip():
                bare.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name}")
    assert seen > 100  # the walk sees the tests
    assert not bare, "tests without a docstring saying what they prove:\n" + "\n".join(bare)
