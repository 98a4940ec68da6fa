"""The public API's docstrings carry their numpydoc sections (the API reference is built from them).

Every public function, class, method and property is checked with numpydoc's own validator
(``numpydoc.validate.validate``) for four codes: a docstring (GL08), every parameter documented
(PR01), none documented that the signature lacks (PR02) and, for a function or method whose
source returns a value, a Returns section (RT01). A class is validated against its ``__init__``
signature (its docstring documents the constructor's parameters); a property needs a docstring
only. The other codes (summary style, examples, see-also) are not asked for.
"""

from __future__ import annotations

import functools
import importlib
import inspect
from collections.abc import Iterator

import pytest

validate_module = pytest.importorskip("numpydoc.validate")
from numpydoc.docscrape import get_doc_object  # noqa: E402  (after the importorskip)

#: Packages whose every name in ``__all__`` is public API.
PACKAGES = ("sysid", "sysid.models", "estimators", "plants")

#: Modules whose public functions and classes in ``__all__`` are public API.
MODULES = (
    "sysid.data",
    "sysid.metrics",
    "sysid.lti",
    "sysid.diagnostics",
    "sysid.excitation",
    "sysid.frequency",
    "sysid.model_selection",
    "sysid.replication",
    "sysid.registry",
    "sysid.models.base",
    "sysid.models.statespace",
    "sysid.models.polynomial",
    "sysid.models.stability",
    "sysid.models.innovations",
    "sysid.testing.sklearn",
    "sysid.modal",
    "sysid.stabilisation",
    "plants.frame",
    "plants.open_loop",
    "plants.modes",
)

#: The numpydoc codes no public object may have.
CODES = frozenset({"GL08", "PR01", "PR02", "RT01"})

#: Modules left out of the check (none: every public object has its sections).
PENDING: set[str] = set()

#: The project's top-level packages: members inherited from anywhere else (object, dataclass
#: machinery, numpy, scikit-learn's BaseEstimator) are not this project's API.
OWN = ("sysid", "estimators", "plants")


def _own(obj: object) -> bool:
    return (getattr(obj, "__module__", None) or "").split(".")[0] in OWN


def _members(cls: type) -> Iterator[tuple[str, str, object]]:
    """``(qualified name, kind, object)`` of the public methods and properties of ``cls``.

    Kind is ``"function"`` (validated by qualified name), ``"classmethod"`` (validated through
    its function: by name numpydoc would get a bound method and skip the Returns check) or
    ``"property"``. Each name is taken from the first project class in the MRO that defines it.
    """
    seen: set[str] = set()
    for klass in cls.__mro__:
        if not _own(klass):
            continue
        for name, attr in vars(klass).items():
            if name.startswith("_") or name in seen:
                continue
            seen.add(name)
            if klass.__module__ in PENDING:
                continue
            qualified = f"{klass.__module__}.{klass.__qualname__}.{name}"
            if isinstance(attr, (property, functools.cached_property)):
                yield qualified, "property", attr
            elif isinstance(attr, classmethod):
                yield qualified, "classmethod", attr.__func__
            elif isinstance(attr, staticmethod):
                yield qualified, "function", attr.__func__
            elif inspect.isfunction(attr) and _own(attr):
                yield qualified, "function", attr


def public_objects(namespace: str) -> dict[str, tuple[str, object]]:
    """The public API reached from ``namespace``: qualified name -> (kind, object).

    Names are resolved by attribute access (``estimators`` and ``plants`` import theirs on
    first use through a module ``__getattr__``, ``sysid`` its ``NotFittedError``); constants
    (no docstring of their own) are left out, as are objects defined outside the project.
    """
    module = importlib.import_module(namespace)
    found: dict[str, tuple[str, object]] = {}
    for name in module.__all__:
        obj = getattr(module, name)
        if not (inspect.isclass(obj) or inspect.isfunction(obj)) or not _own(obj):
            continue
        if inspect.isclass(obj):
            found.update((q, (kind, member)) for q, kind, member in _members(obj))
        if obj.__module__ not in PENDING:
            found[f"{obj.__module__}.{obj.__qualname__}"] = ("class-or-function", obj)
    return found


@functools.cache
def _errors(qualified: str, kind: str, obj: object) -> tuple[str, ...]:
    """The asked-for codes numpydoc reports for one object, as ``"CODE message"``."""
    if kind == "property":
        return () if (getattr(obj, "__doc__", None) or "").strip() else ("GL08 no docstring",)
    target = get_doc_object(obj) if kind == "classmethod" else qualified
    result = validate_module.validate(target)
    return tuple(f"{code} {message}" for code, message in result["errors"] if code in CODES)


@pytest.mark.parametrize("namespace", PACKAGES + MODULES)
def test_public_api_has_numpydoc_sections(namespace):
    objects = public_objects(namespace)
    assert objects or namespace in PENDING, f"no public object found from {namespace}"
    failures = {
        qualified: errors
        for qualified, (kind, obj) in sorted(objects.items())
        if (errors := _errors(qualified, kind, obj))
    }
    report = "\n".join(f"{q}: {'; '.join(errors)}" for q, errors in failures.items())
    assert not failures, (
        f"{len(failures)} of {len(objects)} public objects reached from {namespace} lack "
        f"numpydoc sections:\n{report}"
    )


def test_the_walk_reaches_methods_classmethods_and_properties():
    """The walk itself: a class's own methods, its classmethods and properties are checked."""
    objects = public_objects("sysid.data")
    kinds = {kind for kind, _ in objects.values()}
    assert {"class-or-function", "function", "classmethod", "property"} <= kinds
    assert "sysid.data.IOData.select" in objects
    # members inherited from outside the project (object, numpy, scikit-learn) are not its API
    everything = {q for namespace in PACKAGES + MODULES for q in public_objects(namespace)}
    assert all(q.split(".")[0] in OWN for q in everything)
    assert not any(q.split(".")[-1] in {"mro", "copy", "get_metadata_routing"} for q in everything)
