"""Estimators by name: the built-in ones and those of third-party packages.

A package adds its own estimator by declaring an entry point in the group
``shaketable_sysid.estimators`` of its ``pyproject.toml``::

    [project.entry-points."shaketable_sysid.estimators"]
    ridge_arx = "my_package.ridge:RidgeARX"

After ``pip install`` it is listed by :func:`available` and made by
:func:`create`, exactly like the built-in estimators. Within one process,
:func:`register` adds an estimator class without packaging.
"""

from __future__ import annotations

import importlib
from importlib import metadata
from typing import Any

from sysid.estimator import Estimator

__all__ = ["ENTRY_POINT_GROUP", "available", "create", "get", "register"]

ENTRY_POINT_GROUP = "shaketable_sysid.estimators"

#: The toolkit's own estimators, as ``module:attribute`` (imported on first use).
_BUILTIN: dict[str, str] = {
    "arx": "estimators.arx:ARX",
    "rls": "estimators.rls:RLS",
    "kalman": "estimators.kalman:KalmanTracker",
    "lstm": "estimators.lstm:LSTM",
}

_RUNTIME: dict[str, type[Estimator]] = {}


def _entry_points() -> dict[str, metadata.EntryPoint]:
    found: dict[str, metadata.EntryPoint] = {}
    for ep in metadata.entry_points(group=ENTRY_POINT_GROUP):
        name = ep.name.lower()
        if name in _BUILTIN:
            raise RuntimeError(
                f"entry point {ep.value!r} of group {ENTRY_POINT_GROUP!r} registers {name!r}, "
                "the name of a built-in estimator; rename it"
            )
        if name in found and found[name].value != ep.value:
            raise RuntimeError(
                f"two entry points register estimator {name!r}: {found[name].value!r} "
                f"and {ep.value!r}"
            )
        found[name] = ep
    return found


def available() -> list[str]:
    """Names of every estimator that :func:`create` can make, sorted."""
    return sorted(set(_BUILTIN) | set(_RUNTIME) | set(_entry_points()))


def register(name: str, cls: type[Estimator], *, overwrite: bool = False) -> None:
    """Make ``cls`` available under ``name`` in this process."""
    if not isinstance(cls, type) or not issubclass(cls, Estimator):
        raise TypeError(
            f"register({name!r}, ...): cls must be a subclass of sysid.estimator.Estimator"
        )
    key = name.lower()
    if key in _BUILTIN:
        raise ValueError(f"{name!r} is a built-in estimator and cannot be replaced")
    if key in _RUNTIME and not overwrite:
        raise ValueError(
            f"estimator {name!r} is already registered; pass overwrite=True to replace it"
        )
    _RUNTIME[key] = cls


def get(name: str) -> type[Estimator]:
    """The estimator class registered under ``name`` (case-insensitive)."""
    if not isinstance(name, str):
        raise TypeError(f"estimator name must be a string; got {type(name).__name__}")
    key = name.lower()
    if key in _RUNTIME:
        return _RUNTIME[key]
    if key in _BUILTIN:
        module, _, attr = _BUILTIN[key].partition(":")
        return getattr(importlib.import_module(module), attr)
    eps = _entry_points()
    if key in eps:
        try:
            cls = eps[key].load()
        except Exception as exc:
            raise ImportError(
                f"estimator {name!r} (entry point {eps[key].value!r}) failed to import: {exc}"
            ) from exc
        if not isinstance(cls, type) or not issubclass(cls, Estimator):
            raise TypeError(
                f"entry point {eps[key].value!r} for {name!r} is not a "
                "sysid.estimator.Estimator subclass"
            )
        return cls
    raise ValueError(f"unknown estimator {name!r}; available: {available()}")


def create(name: str, **params: Any) -> Estimator:
    """Make the estimator ``name`` with hyperparameters ``params``.

    Unknown parameter names raise ``TypeError`` listing the valid ones; values
    that can be checked without data are checked here, before any fit.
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
