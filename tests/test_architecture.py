"""The import contract: sysid is the framework and knows no estimator and no plant.

The imports are read with ``ast`` from the source (every ``import``, at module
level or inside a function, every ``importlib.import_module("...")`` and every
``"package.module:attribute"`` string that names code to load), so a lazy
import counts as much as an eager one. The contract:

* no module of ``sysid`` reaches ``estimators``, ``plants`` or ``scenarios``;
* ``plants`` never reaches ``estimators``, ``estimators`` never reaches
  ``plants``; only ``scenarios`` — an application — uses both, and nothing
  imports it;
* there is no cycle between the packages, nor between the subpackages of one
  package (``sysid.study``, ``sysid.report``, ``sysid.waves``, ...);
* the study and report packages stay small (modules, functions), their run
  type is typed through and through, and ``sysid`` holds none of the seed
  paper's numbers and names no wave or table in its report text.
"""

from __future__ import annotations

import ast
import functools
import re
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("sysid", "estimators", "plants", "scenarios")
ENTRY_POINT = re.compile(r"^(sysid|estimators|plants|scenarios)(\.\w+)*:\w+(\.\w+)*$")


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


@functools.cache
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
    reached = sorted(t for t in imports_of(module) if _top(t) in PACKAGES[1:])
    assert not reached, f"{module} imports {reached}: sysid must find them through entry points"


@pytest.mark.parametrize(("package", "never"), [("plants", "estimators"), ("estimators", "plants")])
def test_plants_and_estimators_never_import_each_other(package, never):
    bad = {m: sorted(t for t in imports_of(m) if _top(t) == never) for m in MODULES}
    bad = {m: t for m, t in bad.items() if _top(m) == package and t}
    assert not bad, f"{package} import {never}: {bad}"


def test_nothing_imports_the_scenarios():
    bad = {m: sorted(t for t in imports_of(m) if _top(t) == "scenarios") for m in MODULES}
    bad = {m: t for m, t in bad.items() if _top(m) != "scenarios" and t}
    assert not bad, f"the scenarios are an application; imported by {bad}"


def test_no_cycle_between_packages():
    graph: dict[str, set[str]] = {p: set() for p in PACKAGES}
    for module, targets in _graph().items():
        graph[_top(module)].update(_top(t) for t in targets if _top(t) != _top(module))
    assert graph["sysid"] == set(), f"sysid depends on {graph['sysid']}"
    assert "sysid" in graph["estimators"] and "sysid" in graph["plants"]  # they build on it
    assert {"estimators", "plants"} <= graph["scenarios"]
    assert _cycle(graph) is None


def _subpackage(module: str) -> str:
    """``sysid.report`` for ``sysid.report.text``; ``sysid`` for a module at the top."""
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
        "armax", "arx", "bj", "iv", "kalman", "lstm", "lstm-bypass", "n4sid", "oe", "order-search",
        "rls", "ssest",
    }  # fmt: skip
    assert set(registry.PLANTS.builtin()) == {
        "coupled_pair", "linear", "nonlinear", "realistic",
        "frame", "frame-realistic", "frame-nonlinear", "open-loop",
    }  # fmt: skip
    assert set(registry.REPORTS.builtin()) == {"paper", "plant", "synthetic", "tracking", "modal"}
    text = (ROOT / "pyproject.toml").read_text()
    for value in ("estimators.arx:ARX", "plants.dual_table:DualTable.from_config"):
        assert value in text


# ------------------------------------------------------------ size and typing
SMALL = ("sysid/study", "sysid/report")
MAX_MODULE_LINES = 450
MAX_FUNCTION_LINES = 80


def _small_modules() -> list[Path]:
    return sorted(p for folder in SMALL for p in (ROOT / folder).glob("*.py"))


@pytest.mark.parametrize("path", _small_modules(), ids=lambda p: str(p.relative_to(ROOT)))
def test_study_and_report_modules_and_functions_are_small(path):
    source = path.read_text(encoding="utf-8")
    lines = source.count("\n")
    assert lines <= MAX_MODULE_LINES, f"{path.name} has {lines} lines (at most {MAX_MODULE_LINES})"
    long = [
        f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
        for node in ast.walk(ast.parse(source))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]
    assert not long, f"{path.name}: functions over {MAX_FUNCTION_LINES} lines: {long}"


def _long_functions(path: Path) -> list[str]:
    return [
        f"{node.name} ({node.end_lineno - node.lineno + 1} lines)"
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))
        and node.end_lineno - node.lineno + 1 > MAX_FUNCTION_LINES
    ]


@pytest.mark.parametrize("package", ["sysid", "estimators"])
def test_no_function_is_longer_than_a_reader_can_hold(package):
    long = {
        str(path.relative_to(ROOT)): found
        for path in sorted((ROOT / package).rglob("*.py"))
        if (found := _long_functions(path))
    }
    assert not long, f"functions over {MAX_FUNCTION_LINES} lines: {long}"


def test_no_estimator_is_more_than_two_levels_below_the_estimator_base():
    """Prediction lives in the models (sysid.models): inheritance only shares fitting."""
    from sysid import registry
    from sysid.estimator import Estimator

    deep = {}
    for name in registry.available():
        cls = registry.get(name)
        levels = cls.__mro__.index(Estimator)
        if levels > 2:
            deep[name] = [c.__name__ for c in cls.__mro__[:levels]]
    assert not deep, f"estimators more than two levels below Estimator: {deep}"


def test_one_prediction_error_optimiser():
    """The polynomial and the state-space prediction-error fits share one Gauss-Newton loop."""
    import estimators.gauss_newton as gn
    import estimators.pem as pem
    import estimators.ss_pem as ss_pem

    for module in (pem, ss_pem):
        tree = ast.parse(Path(module.__file__).read_text(encoding="utf-8"))
        calls = {
            (node.func.value.id, node.func.attr)
            for node in ast.walk(tree)
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
            and isinstance(node.func.value, ast.Name)
        }  # fmt: skip
        assert ("gauss_newton", "minimise") in calls, module.__name__
        loops = [n for n in ast.walk(tree) if isinstance(n, ast.While)]
        assert not loops, f"{module.__name__} iterates on its own ({len(loops)} while loops)"
    assert callable(gn.minimise)


def _loose(tp: object, seen: set[object]) -> list[str]:
    """The untyped parts of an annotation: Any, and dicts or mappings of anything."""
    import dataclasses
    import typing
    from collections.abc import Mapping

    if tp is typing.Any:
        return ["Any"]
    origin = typing.get_origin(tp)
    if origin in (dict, Mapping) or tp in (dict, Mapping):
        return [repr(tp)]
    out = []
    for arg in typing.get_args(tp):
        out += _loose(arg, seen)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp) and tp not in seen:
        seen.add(tp)
        for name, hint in typing.get_type_hints(tp).items():
            out += [f"{tp.__name__}.{name}: {x}" for x in _loose(hint, seen)]
    return out


def test_the_run_and_its_record_are_typed_through_and_through():
    from sysid.study import RunRecord, RunSpec

    for cls in (RunSpec, RunRecord):
        assert _loose(cls, set()) == [], f"{cls.__name__} has untyped fields"


#: Numbers of the seed's Supplementary Table 2: they belong to plants.paper, not to the framework.
SEED_NUMBERS = ("-60.4", "-60.9", "-42.3", "-56.2", "-51.74", "-51.20", "-49.62", "-49.43")
#: Names of the paper's waves and of the dual table's channels and paths.
PAPER_NAMES = re.compile(
    r"El Centro|elcentro|chichi|Chi-Chi|kobe|Kobe|Taft|Wenchuan|table [12]\b|tables'|"
    r"\bacc[12]\b|\bref[12]\b|G12|G21|dual[- ]table",
    re.IGNORECASE,
)


def _strings(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    docstrings = {
        id(node.body[0].value)
        for node in ast.walk(tree)
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef))
        and node.body
        and isinstance(node.body[0], ast.Expr)
        and isinstance(node.body[0].value, ast.Constant)
    }
    return [
        (node.lineno, node.value)
        for node in ast.walk(tree)
        if isinstance(node, ast.Constant) and isinstance(node.value, str)
        and id(node) not in docstrings
    ]  # fmt: skip


def test_sysid_holds_no_seed_numbers():
    found = [
        f"{p.relative_to(ROOT)}: {n}"
        for p in sorted((ROOT / "sysid").rglob("*.py"))
        for n in SEED_NUMBERS
        if n in p.read_text(encoding="utf-8")
    ]
    assert not found, found


def test_the_report_text_names_no_wave_and_no_table():
    """Every string the report and study code write (not docstrings) is of inputs and outputs."""
    found = [
        f"{p.relative_to(ROOT)}:{line}: {text!r}"
        for p in _small_modules()
        for line, text in _strings(p)
        if PAPER_NAMES.search(text)
    ]
    assert not found, found


def test_the_name_reader_sees_paper_names_in_strings(tmp_path):
    """The text test is not blind: a string naming a table is found, a docstring is not."""
    source = tmp_path / "canary.py"
    source.write_text('"""El Centro in a docstring."""\nX = "table 2 delayed"\nY = f"G12 {1}"\n')
    found = [text for _, text in _strings(source) if PAPER_NAMES.search(text)]
    assert found == ["table 2 delayed", "G12 "]


ISSUE_NUMBER = re.compile(r"\bissues?\s*#?\s*\d+|\bgh-\d+|#\d{2,}\b", re.IGNORECASE)
TEXT_SUFFIXES = {".py", ".md", ".toml", ".txt", ".cfg", ".yml"}


def test_no_issue_numbers_in_code_tests_or_docs():
    """Code, tests and docs speak of the project's subjects, not of its tracker."""
    folders = [*PACKAGES, "tests", "docs", "bench", "examples"]
    files = [p for f in folders for p in (ROOT / f).rglob("*") if p.suffix in TEXT_SUFFIXES]
    files += [ROOT / n for n in ("README.md", "CONTRIBUTING.md", "CHANGELOG.md", "pyproject.toml")]
    found = [
        f"{p.relative_to(ROOT)}:{i}: {line.strip()}"
        for p in files
        if "site-packages" not in p.parts and p.is_file()
        for i, line in enumerate(p.read_text(encoding="utf-8").splitlines(), start=1)
        if ISSUE_NUMBER.search(line)
    ]
    assert not found, found
