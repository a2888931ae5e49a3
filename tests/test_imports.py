"""The package's import graph: no module imports itself back through others, and the math
packages know nothing of Drake (DESIGN.md's rule of the layout)."""

import ast
import functools
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "drake_srs"
PURE = ("drake_srs.kinematics", "drake_srs.perception", "drake_srs.control", "drake_srs.frame_buffer", "drake_srs.oracle",
        "drake_srs.ground_truth", "drake_srs.frame_source", "drake_srs.models", "drake_srs.faults", "drake_srs.scene_checks")
"""Modules (and packages) that must not import pydrake, directly or through the package."""


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path, modules: set) -> set:
    """The package modules path imports at run time (not under `if TYPE_CHECKING:`), and
    'pydrake' if it imports pydrake."""
    tree = ast.parse(path.read_text())
    type_checking = {id(node) for block in ast.walk(tree) if isinstance(block, ast.If)
                     and getattr(block.test, "id", None) == "TYPE_CHECKING" for node in ast.walk(block)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in type_checking:
            continue
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else (
            [node.module] + [f"{node.module}.{a.name}" for a in node.names]
            if isinstance(node, ast.ImportFrom) and node.module else [])
        for name in names:
            if name.split(".")[0] == "pydrake":
                found.add("pydrake")
            elif name in modules:
                found.add(name)
    return found


@functools.cache
def graph() -> dict:
    """module -> the package modules (and 'pydrake') it imports; parsed once for the file's tests,
    which only read it."""
    paths = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    edges = {name: imports_of(path, set(paths)) for name, path in paths.items()}
    # importing a.b.c runs a/__init__ and a/b/__init__ first, unless the importer is inside them
    # (they are then already being imported)
    for name, targets in edges.items():
        for target in list(targets - {"pydrake"}):
            parts = target.split(".")
            targets.update(package for package in (".".join(parts[:k]) for k in range(2, len(parts)))
                           if package in paths and not (name + ".").startswith(package + "."))
        targets.discard(name)
    return edges


def test_no_import_cycle_anywhere_in_the_package():
    edges = graph()
    state, stack = {}, []

    def visit(node):
        state[node] = "open"
        stack.append(node)
        for target in sorted(edges.get(node, ())):
            if target == "pydrake":
                continue
            if state.get(target) == "open":
                pytest.fail("import cycle: " + " -> ".join(stack[stack.index(target):] + [target]))
            if target not in state:
                visit(target)
        stack.pop()
        state[node] = "done"

    for node in sorted(edges):
        if node not in state:
            visit(node)


@pytest.mark.parametrize("pure", PURE)
def test_the_math_modules_do_not_reach_pydrake(pure):
    edges = graph()
    seen, todo = set(), [m for m in edges if m == pure or m.startswith(pure + ".")]
    assert todo, pure
    while todo:
        module = todo.pop()
        if module in seen:
            continue
        seen.add(module)
        assert "pydrake" not in edges[module], f"{module} (reached from {pure}) imports pydrake"
        todo.extend(edges[module] - {"pydrake"})
