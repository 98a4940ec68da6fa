"""Estimators, plants and scenario reports by name, found through entry points.

The framework knows no estimator and no plant: it finds them — the toolkit's
own exactly as a third party's — through entry points that installed
packages declare in their ``pyproject.toml``:

``shaketable_sysid.estimators``
    :class:`~sysid.estimator.Estimator` subclasses (:func:`available`,
    :func:`get`, :func:`create`)::

        [project.entry-points."shaketable_sysid.estimators"]
        ridge_arx = "my_package.ridge:RidgeARX"

``shaketable_sysid.plants``
    callables that take a plant's options as keywords and return a
    :class:`~sysid.plant.Plant` (:func:`available_plants`,
    :func:`create_plant`); a study's ``[plants.NAME] kind = "..."`` names one.

``shaketable_sysid.reports``
    callables ``write(out) -> list[Path]`` of the scenario reports that
    ``sysid reproduce`` writes besides the paper study (:data:`REPORTS`).

After ``pip install`` a package's entries are listed and made exactly like
the built-in ones. Within one process, :func:`register` (and
``PLANTS.register``, ``REPORTS.register``) adds one without packaging. Two
installed packages may not register one name; the toolkit's own names
(those of the distribution ``shaketable-sysid``) are the built-in ones.
"""

from __future__ import annotations

import functools
import inspect
import sys
from collections.abc import Callable
from importlib import metadata
from typing import Any, Generic, TypeVar

from sysid.estimator import Estimator
from sysid.plant import Plant

__all__ = [
    "ENTRY_POINT_GROUP",
    "ESTIMATORS",
    "PLANTS",
    "PLANT_ENTRY_POINT_GROUP",
    "REPORTS",
    "REPORT_ENTRY_POINT_GROUP",
    "Registry",
    "available",
    "available_plants",
    "create",
    "create_plant",
    "get",
    "plant_options",
    "register",
    "signature_of",
]

ENTRY_POINT_GROUP = "shaketable_sysid.estimators"
PLANT_ENTRY_POINT_GROUP = "shaketable_sysid.plants"
REPORT_ENTRY_POINT_GROUP = "shaketable_sysid.reports"
#: The distribution whose entry points are the built-in ones.
BUILTIN_DISTRIBUTION = "shaketable-sysid"

T = TypeVar("T")


@functools.lru_cache(maxsize=8)
def _all_entry_points(path: tuple[str, ...]) -> tuple[tuple[str | None, metadata.EntryPoint], ...]:
    """(distribution name, entry point) of every installed distribution on ``path``.

    Read per distribution rather than through ``metadata.entry_points()``,
    which keeps one copy of each distribution name: a stale ``.egg-info`` in
    a source tree on ``sys.path`` would otherwise hide the installed one.
    Cached per ``sys.path``: installing a package onto a new path is seen.
    """
    out: list[tuple[str | None, metadata.EntryPoint]] = []
    for dist in metadata.distributions(path=list(path)):
        name = dist.metadata["Name"]
        for ep in dist.entry_points:
            out.append((None if name is None else str(name), ep))
    return tuple(out)


def _group_entry_points(group: str) -> list[tuple[str | None, metadata.EntryPoint]]:
    """(distribution name, entry point) of ``group`` (see :func:`_all_entry_points`)."""
    return [(d, ep) for d, ep in _all_entry_points(tuple(sys.path)) if ep.group == group]


class Registry(Generic[T]):
    """Named objects of one kind: entry points of ``group`` plus runtime registrations.

    Parameters
    ----------
    group : str
        The entry-point group.
    kind : str
        What the objects are, for messages (``"estimator"``, ``"plant"``).
    check : callable
        ``check(obj)`` returns an error message when ``obj`` is not of the
        kind, else None.
    """

    def __init__(self, group: str, kind: str, check: Callable[[object], str | None]) -> None:
        self.group = group
        self.kind = kind
        self._check = check
        self._runtime: dict[str, T] = {}

    def _found(self) -> dict[str, tuple[str | None, metadata.EntryPoint]]:
        found: dict[str, tuple[str | None, metadata.EntryPoint]] = {}
        for dist, ep in _group_entry_points(self.group):
            name = ep.name.lower()
            if name not in found:
                found[name] = (dist, ep)
                continue
            (first_dist, first), (second_dist, second) = found[name], (dist, ep)
            if first.value == second.value or first_dist == second_dist:
                continue  # the same package seen twice (first on sys.path wins)
            if second_dist == BUILTIN_DISTRIBUTION:
                first, second = second, first
                first_dist, second_dist = second_dist, first_dist
            if first_dist == BUILTIN_DISTRIBUTION:
                raise RuntimeError(
                    f"the plugin {second_dist!r} registers {self.kind} {name!r} (entry point "
                    f"{second.value!r} of group {self.group!r}), the name of a built-in "
                    f"{self.kind}: rename it in the plugin, or uninstall the plugin"
                )
            raise RuntimeError(
                f"two entry points register {self.kind} {name!r}: {first.value!r} "
                f"({first_dist}) and {second.value!r} ({second_dist})"
            )
        return found

    def _entry_points(self) -> dict[str, metadata.EntryPoint]:
        return {name: ep for name, (_, ep) in self._found().items()}

    def builtin(self) -> list[str]:
        """Names registered by the toolkit itself (distribution ``shaketable-sysid``).

        Returns
        -------
        list of str
            The built-in names (lower case), sorted.
        """
        return sorted(n for n, (d, _) in self._found().items() if d == BUILTIN_DISTRIBUTION)

    def available(self) -> list[str]:
        """Every name :meth:`get` knows, sorted.

        Returns
        -------
        list of str
            Entry-point and runtime names (lower case).
        """
        return sorted(set(self._runtime) | set(self._entry_points()))

    def provider(self, name: str) -> str:
        """Where ``name`` comes from: ``module:attribute`` of its entry point, or ``runtime``.

        Parameters
        ----------
        name : str
            The name, case-insensitive.

        Returns
        -------
        str
            ``"runtime"`` or the entry point's value.

        Raises
        ------
        ValueError
            An unknown name.
        """
        key = self._key(name)
        if key in self._runtime:
            return "runtime"
        eps = self._entry_points()
        if key in eps:
            return str(eps[key].value)
        raise ValueError(f"unknown {self.kind} {name!r}; available: {self.available()}")

    def register(self, name: str, obj: T, *, overwrite: bool = False) -> None:
        """Make ``obj`` available under ``name`` in this process.

        Parameters
        ----------
        name : str
            The name, case-insensitive.
        obj : object
            The object, of this registry's kind.
        overwrite : bool, default False
            Replace an earlier runtime registration of ``name``.

        Raises
        ------
        TypeError
            ``obj`` not of the registry's kind.
        ValueError
            ``name`` is built in, or already registered without ``overwrite``.
        """
        message = self._check(obj)
        if message:
            raise TypeError(f"register({name!r}, ...): {message}")
        key = self._key(name)
        if key in self.builtin():
            raise ValueError(f"{name!r} is a built-in {self.kind} and cannot be replaced")
        if key in self._runtime and not overwrite:
            raise ValueError(
                f"{self.kind} {name!r} is already registered; pass overwrite=True to replace it"
            )
        self._runtime[key] = obj

    def unregister(self, name: str) -> None:
        """Remove a runtime registration (entry points stay).

        Parameters
        ----------
        name : str
            The name, case-insensitive.
            Nothing happens when it has no runtime registration.
        """
        self._runtime.pop(self._key(name), None)

    def _key(self, name: object) -> str:
        if not isinstance(name, str):
            raise TypeError(f"{self.kind} name must be a string; got {type(name).__name__}")
        return name.lower()

    def get(self, name: str) -> T:
        """The object registered under ``name`` (case-insensitive).

        Parameters
        ----------
        name : str
            The name, case-insensitive.

        Returns
        -------
        object
            The runtime registration, else the entry point's object (imported now).

        Raises
        ------
        ValueError
            An unknown name.
        ImportError
            The entry point fails to import.
        TypeError
            The entry point's object is not of the registry's kind.
        """
        key = self._key(name)
        if key in self._runtime:
            return self._runtime[key]
        eps = self._entry_points()
        if key not in eps:
            raise ValueError(f"unknown {self.kind} {name!r}; available: {self.available()}")
        try:
            obj = eps[key].load()
        except Exception as exc:
            raise ImportError(
                f"{self.kind} {name!r} (entry point {eps[key].value!r}) failed to import: {exc}"
            ) from exc
        message = self._check(obj)
        if message:
            raise TypeError(f"entry point {eps[key].value!r} for {name!r}: {message}")
        return obj


def _is_estimator_class(obj: object) -> str | None:
    if isinstance(obj, type) and issubclass(obj, Estimator):
        return None
    return "not a sysid.estimator.Estimator subclass"


def _is_callable(obj: object) -> str | None:
    return None if callable(obj) else "not callable"


#: The estimators (:class:`~sysid.estimator.Estimator` subclasses).
ESTIMATORS: Registry[type[Estimator]] = Registry(
    ENTRY_POINT_GROUP, "estimator", _is_estimator_class
)
#: The plants (factories returning a :class:`~sysid.plant.Plant`).
PLANTS: Registry[Callable[..., Plant]] = Registry(PLANT_ENTRY_POINT_GROUP, "plant", _is_callable)
#: The scenario reports of ``sysid reproduce`` (``write(out) -> list[Path]``).
REPORTS: Registry[Callable[..., Any]] = Registry(REPORT_ENTRY_POINT_GROUP, "report", _is_callable)


# --------------------------------------------------------------------- estimators
def available() -> list[str]:
    """Names of every estimator that :func:`create` can make, sorted.

    Returns
    -------
    list of str
        The names, lower case.
    """
    return ESTIMATORS.available()


def register(name: str, cls: type[Estimator], *, overwrite: bool = False) -> None:
    """Make the estimator class ``cls`` available under ``name`` in this process.

    Parameters
    ----------
    name : str
        The name, case-insensitive; not a built-in one.
    cls : type
        An :class:`~sysid.estimator.Estimator` subclass.
    overwrite : bool, default False
        Replace an earlier runtime registration of ``name``.

    Raises
    ------
    TypeError
        ``cls`` not an Estimator subclass.
    ValueError
        ``name`` is built in, or already registered without ``overwrite``.
    """
    ESTIMATORS.register(name, cls, overwrite=overwrite)


def get(name: str) -> type[Estimator]:
    """The estimator class registered under ``name`` (case-insensitive).

    Parameters
    ----------
    name : str
        The estimator's name (``sysid estimators`` lists them).

    Returns
    -------
    type
        The :class:`~sysid.estimator.Estimator` subclass.

    Raises
    ------
    ValueError
        An unknown name.
    """
    return ESTIMATORS.get(name)


def create(name: str, **params: Any) -> Estimator:
    """Make the estimator ``name`` with hyperparameters ``params``.

    Unknown parameter names raise ``TypeError`` listing the valid ones; values
    that can be checked without data are checked here, before any fit.

    Parameters
    ----------
    name : str
        The estimator's name, case-insensitive.
    **params
        Its hyperparameters, by name.

    Returns
    -------
    Estimator
        The estimator, not fitted.

    Raises
    ------
    ValueError
        An unknown name, or a hyperparameter value the estimator refuses.
    TypeError
        A parameter name the estimator does not have.
    """
    cls = get(name)
    valid = cls._get_param_names()
    unknown = sorted(set(params) - set(valid))
    if unknown:
        raise TypeError(
            f"estimator {name!r} has no parameters {unknown}; valid parameters: {valid}"
        )
    est = cls(**params)
    est._validate_params()
    return est


# ------------------------------------------------------------------------- plants
def plant_options(name: str) -> list[str] | None:
    """The keyword options plant ``name``'s factory takes (None: it takes any).

    Parameters
    ----------
    name : str
        The plant's name, case-insensitive.

    Returns
    -------
    list of str or None
        The factory's keyword parameters in signature order; None when it takes
        ``**kwargs``.
    """
    params = inspect.signature(PLANTS.get(name)).parameters.values()
    if any(p.kind is p.VAR_KEYWORD for p in params):
        return None
    return [p.name for p in params if p.kind in (p.KEYWORD_ONLY, p.POSITIONAL_OR_KEYWORD)]


def available_plants() -> list[str]:
    """Names of every plant that :func:`create_plant` can make, sorted.

    Returns
    -------
    list of str
        The names, lower case.
    """
    return PLANTS.available()


def create_plant(name: str, **options: Any) -> Plant:
    """Make the plant ``name`` with ``options`` (its parameters, as plain data).

    The plant's factory checks the options: an unknown one raises
    ``TypeError`` listing the valid ones, a bad value ``ValueError``.

    Parameters
    ----------
    name : str
        The plant's name, case-insensitive.
    **options
        The factory's keyword options.

    Returns
    -------
    Plant
        The plant the factory made.

    Raises
    ------
    TypeError
        An unknown option, or a factory that makes no :class:`~sysid.plant.Plant`.
    ValueError
        An unknown name, or an option value the factory refuses.
    """
    factory = PLANTS.get(name)
    valid = plant_options(name)
    if valid is not None:
        unknown = sorted(set(options) - set(valid))
        if unknown:
            raise TypeError(f"plant {name!r} has no options {unknown}; valid options: {valid}")
    plant = factory(**options)
    if not isinstance(plant, Plant):
        raise TypeError(
            f"plant {name!r} ({PLANTS.provider(name)}) made a {type(plant).__name__}, "
            "not a sysid.plant.Plant"
        )
    return plant


def _static_signature(value: str) -> list[tuple[str, str | None]] | None:
    """``__init__``'s (name, default source) of the class ``module:Class``, read without importing.

    None when the source cannot say (no ``__init__`` of its own, ``*args``):
    the caller then imports the class.
    """
    import ast
    import importlib.util

    module, _, qual = value.partition(":")
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.origin or not spec.origin.endswith(".py"):
        return None
    try:
        with open(spec.origin, encoding="utf-8") as fh:
            tree = ast.parse(fh.read())
    except (OSError, SyntaxError, UnicodeDecodeError):
        return None
    cls = next(
        (n for n in tree.body if isinstance(n, ast.ClassDef) and n.name == qual.split(".")[-1]),
        None,
    )
    init = (
        next((n for n in cls.body if isinstance(n, ast.FunctionDef) and n.name == "__init__"), None)
        if cls is not None
        else None
    )
    if init is None or init.args.vararg or init.args.kwarg:
        return None
    args = init.args
    positional = [*args.posonlyargs, *args.args][1:]  # without self
    defaults: list[ast.expr | None] = [None] * (len(positional) - len(args.defaults))
    defaults += list(args.defaults)
    out = [
        (a.arg, None if d is None else ast.unparse(d))
        for a, d in zip(positional, defaults, strict=True)
    ]
    out += [
        (a.arg, None if d is None else ast.unparse(d))
        for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)
    ]
    return sorted(out)


def signature_of(name: str) -> tuple[str, list[tuple[str, str | None]]]:
    """``("module.Class", [(parameter, default source or None), ...])`` of an estimator.

    Read from the source of entry-point estimators without importing them (so
    ``sysid estimators`` answers at once); runtime registrations and classes
    the source cannot describe are imported.

    Parameters
    ----------
    name : str
        The estimator's name, case-insensitive.

    Returns
    -------
    qualified : str
        The class's ``module.Class``.
    parameters : list of tuple of (str, str or None)
        Each hyperparameter with the source of its default (None: no default);
        sorted by name.
    """
    key = ESTIMATORS._key(name)
    ep = ESTIMATORS._entry_points().get(key)
    if key not in ESTIMATORS._runtime and ep is not None:
        static = _static_signature(ep.value)
        if static is not None:
            return ep.value.replace(":", "."), static
    cls = get(name)
    params = inspect.signature(cls.__init__).parameters
    return f"{cls.__module__}.{cls.__name__}", [
        (p, None if params[p].default is inspect.Parameter.empty else repr(params[p].default))
        for p in cls._get_param_names()
    ]
