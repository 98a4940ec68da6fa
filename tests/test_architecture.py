"""The import contract: sysid is the framework and knows no estimator and no plant.

The imports are read with ``ast`` from the source (every ``import``, at module
level or inside a function, every ``importlib.import_module("...")`` and every
``"package.module:attribute"`` string that names code to load), so a lazy
import counts as much as an eager one. The contract:

* no module of ``sysid`` reaches ``estimators`` or ``plants``;
* ``plants`` never reaches ``estimators``; of ``estimators``, only the scenario
  reports (``estimators.scenarios``) use ``plants``;
* there is no cycle between the packages, nor between the subpackages of one
  package (``sysid.study``, ``sysid.report``, ``sysid.waves``, ...).
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sysid", "estimators", "plants")
ENTRY_POINT = re.compile(r"^(sysid|estimators|plants)(\.\w+)*:\w+(\.\w+)*$")


def _modules() -> dict[str, Path]:
    out = {}
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            parts = list(path.relative_to(ROOT).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join(parts)] = path
    return out


MODULES = _modules()


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _walk(tree: ast.AST) -> Iterator[ast.AST]:
    """Every node except those under ``if TYPE_CHECKING:`` (annotations only)."""
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                yield child
                yield from _walk(child)
            continue
        yield node
        yield from _walk(node)


def _resolve(module: str, name: str) -> str:
    """``pkg.name`` when that is a module, else ``pkg``."""
    candidate = f"{module}.{name}"
    return candidate if candidate in MODULES else module


def imports_of(name: str) -> set[str]:
    """The modules (or outside top-level packages) that module ``name`` imports."""
    path = MODULES[name]
    return imports_in(path.read_text(encoding="utf-8"), name, path.name == "__init__.py")


def imports_in(source: str, name: str, is_package: bool = False) -> set[str]:
    """The imports of ``source``, the text of module ``name``."""
    tree = ast.parse(source, name)
    found: set[str] = set()
    for node in _walk(tree):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                module = ".".join(base + ([node.module] if node.module else []))
            else:
                module = node.module or ""
            found.update(_resolve(module, alias.name) for alias in node.names)
        elif isinstance(node, ast.Call):
            func = node.func
            fname = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if fname in ("import_module", "__import__") and node.args:
                arg = node.args[0]
                if isinstance(arg, ast.Constant) and isinstance(arg.value, str):
                    found.add(arg.value)
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if ENTRY_POINT.match(node.value):
                found.add(node.value.split(":")[0])
    return found


def _top(module: str) -> str:
    return module.split(".")[0]


def _graph() -> dict[str, set[str]]:
    """Module → the project modules it imports (an ancestor package's ``__init__`` left out)."""
    graph = {}
    for name in MODULES:
        edges = set()
        for target in imports_of(name):
            while target and target not in MODULES:  # "pkg.mod.attr" → "pkg.mod"
                target = target.rpartition(".")[0]
            if target and target != name and not name.startswith(target + "."):
                edges.add(target)
        graph[name] = edges
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` (as a path), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return [*stack[stack.index(nxt) :], nxt]
            if nxt not in state:
                found = visit(nxt)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state:
            found = visit(node)
            if found:
                return found
    return None


def test_the_reader_sees_every_kind_of_import():
    """The reader is not blind: it finds lazy, relative and by-name imports (a canary)."""
    source = (
        "import estimators.arx\n"
        "from . import sibling\n"
        "def f():\n    from plants import DualTable\n"
        "    importlib.import_module('plants.nonlinear')\n"
        "X = 'estimators.lstm:LSTM'\n"
        "if TYPE_CHECKING:\n    import plants.tuning\n"
    )
    found = imports_in(source, "sysid.canary")
    assert {"estimators.arx", "sysid", "plants", "plants.nonlinear", "estimators.lstm"} <= found
    assert "plants.tuning" not in found  # annotations only


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _top(m) == "sysid"))
def test_sysid_imports_no_estimator_and_no_plant(module):
    reached = sorted(t for t in imports_of(module) if _top(t) in ("estimators", "plants"))
    assert not reached, f"{module} imports {reached}: sysid must find them through entry points"


def test_plants_never_import_estimators():
    bad = {m: sorted(t for t in imports_of(m) if _top(t) == "estimators") for m in MODULES}
    bad = {m: t for m, t in bad.items() if _top(m) == "plants" and t}
    assert not bad, f"plants import estimators: {bad}"


def test_only_the_estimator_scenarios_use_plants():
    bad = {
        m: sorted(t for t in imports_of(m) if _top(t) == "plants")
        for m in MODULES
        if _top(m) == "estimators" and not m.startswith("estimators.scenarios")
    }
    bad = {m: t for m, t in bad.items() if t}
    assert not bad, f"estimators outside estimators.scenarios import plants: {bad}"


def test_no_cycle_between_packages():
    graph: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for module, targets in _graph().items():
        graph[_top(module)].update(_top(t) for t in targets if _top(t) != _top(module))
    assert graph["sysid"] == set(), f"sysid depends on {graph['sysid']}"
    assert "sysid" in graph["estimators"] and "sysid" in graph["plants"]  # they build on it
    assert _cycle(graph) is None


def _subpackage(module: str) -> str:
    """``sysid.report`` for ``sysid.report.page``; ``sysid`` for a module at the top."""
    parts = module.split(".")
    if (
        len(parts) > 1
        and ".".join(parts[:2]) in MODULES
        and MODULES[".".join(parts[:2])].name == "__init__.py"
    ):
        return ".".join(parts[:2])
    return parts[0]


def test_no_cycle_between_subpackages():
    graph: dict[str, set[str]] = {}
    for module, targets in _graph().items():
        node = _subpackage(module)
        edges = graph.setdefault(node, set())
        for target in targets:
            other = _subpackage(target)
            if other != node and _top(other) == _top(node) and "." in node and "." in other:
                edges.add(other)  # between siblings: sysid.report -> sysid.study
    cycle = _cycle(graph)
    assert cycle is None, f"import cycle: {' -> '.join(cycle or [])}"
    assert "sysid.study" in graph["sysid.report"]  # the reader sees these edges


def test_the_toolkit_registers_its_own_through_entry_points():
    """The built-in estimators, plants and reports are entry points of this distribution."""
    from sysid import registry

    assert set(registry.ESTIMATORS.builtin()) == {
        "armax", "arx", "bj", "iv", "kalman", "lstm", "n4sid", "oe", "order-search", "rls",
    }  # fmt: skip
    assert set(registry.PLANTS.builtin()) == {"coupled_pair", "linear", "nonlinear", "realistic"}
    assert set(registry.REPORTS.builtin()) == {"plant", "synthetic", "tracking"}
    text = (ROOT / "pyproject.toml").read_text()
    for value in ("estimators.arx:ARX", "plants.dual_table:DualTable.from_config"):
        assert value in text
