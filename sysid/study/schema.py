"""The schema of a study's TOML tables is a dataclass: :func:`read_table` reads one.

The keys a table may hold are the fields of the dataclass it is read into,
and each value is checked against the field's annotation and converted to
it: an ``int`` field takes a whole number, a ``float`` field any finite
number, a ``tuple[T, ...]`` field a list of T (returned as a tuple), a
``T | None`` field also the string ``"none"`` (TOML has no null), a
:class:`~sysid.study.codec.Params` field a table. Field metadata say more:

* ``{"toml": False}`` — not a key of the table (set by the caller);
* ``{"rest": True}`` — a :class:`~sysid.study.codec.Params` field that takes
  every key the table has beyond the other fields (a plant's options, an
  estimator's hyperparameters);
* ``{"flatten": True}`` — a dataclass-typed field whose own fields are keys of
  this table (``exclude`` in the metadata: those that are not);
* ``{"words": "..."}`` — what a valid value is, in the words an error message
  uses (``"[low, high] in Hz"``) instead of those of the annotation.

A wrong key or value is a :class:`ConfigError` naming the file, the table, the
key and what is valid — before anything runs. The values are read by the
study's one codec (:func:`sysid.study.codec.decode`, ``toml=True``); this
module adds the tables' keys and the configuration's messages.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any, TypeVar

from sysid.study.codec import CodecError, Params, decode

__all__ = ["ConfigError", "read_table", "table_keys", "where"]

T = TypeVar("T")


class ConfigError(ValueError):
    """A study configuration is invalid; the message names the file, key and valid options."""


def where(source: str | None, key: str) -> str:
    """``file: [key]`` (``[key]`` without a file): how an error names a table."""
    return f"{source}: [{key}]" if source else f"[{key}]"


def _fields(cls: type) -> list[dataclasses.Field[Any]]:
    return [f for f in dataclasses.fields(cls) if f.metadata.get("toml", True)]


def table_keys(cls: type) -> list[str]:
    """The keys a table read into ``cls`` may hold, sorted."""
    keys = []
    for f in _fields(cls):
        if f.metadata.get("rest"):
            continue
        if f.metadata.get("flatten"):
            sub = typing.get_type_hints(cls)[f.name]
            keys += [k for k in table_keys(sub) if k not in f.metadata.get("exclude", ())]
        else:
            keys.append(f.name)
    return sorted(keys)


def read_table(
    cls: type[T],
    table: Mapping[str, Any],
    at: str,
    *,
    fixed: Mapping[str, Any] | None = None,
    hint: str = "",
) -> T:
    """``table`` read into the dataclass ``cls`` (module docstring); ``fixed`` sets other fields.

    ``at`` names the table in messages (:func:`where`); ``hint`` is added to
    the message about unknown keys.
    """
    if not isinstance(table, Mapping):
        raise ConfigError(f"{at} must be a table")
    hints = typing.get_type_hints(cls)
    valid = table_keys(cls)
    rest = next((f.name for f in _fields(cls) if f.metadata.get("rest")), None)
    unknown = sorted(set(table) - set(valid))
    if unknown and rest is None:
        raise ConfigError(f"{at} unknown keys {unknown}; valid: {valid}{hint}")
    values: dict[str, Any] = dict(fixed or {})
    for f in _fields(cls):
        if f.metadata.get("rest"):
            try:
                values[f.name] = Params({k: table[k] for k in unknown})
            except CodecError as exc:
                raise ConfigError(f"{at} {exc}") from None
        elif f.metadata.get("flatten"):
            sub = hints[f.name]
            own = {k: v for k, v in table.items() if k in set(table_keys(sub))}
            values[f.name] = read_table(sub, own, at)
        elif f.name in table:
            words = f.metadata.get("words")
            values[f.name] = convert(table[f.name], hints[f.name], f"{at} {f.name}", words)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise ConfigError(f"{at} needs {f.name} = ...")
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{at} {exc}") from None


def _describe(tp: Any) -> str:
    """Words for what a value of type ``tp`` is."""
    if tp is int:
        return "an integer"
    if tp is float:
        return "a finite number"
    if tp is str:
        return "a string"
    if tp is bool:
        return "true or false"
    if tp is Params:
        return "a table"
    if tp is type(None):
        return "'none'"
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_plural(args[0])}"
        return f"a list of {len(args)} ({', '.join(_describe(a) for a in args)})"
    if origin is typing.Literal:
        return f"one of {list(args)}"
    if args:
        return " or ".join(_describe(a) for a in args)
    return str(tp)


def _plural(tp: Any) -> str:
    words = {int: "integers", float: "finite numbers", str: "strings", bool: "booleans"}
    if tp in words:
        return words[tp]
    return f"values that are each {_describe(tp)}"


def _items(tp: Any) -> Any:
    """The item type of a ``tuple[T, ...]`` annotation (or of ``tuple[T, ...] | None``), or None."""
    for t in (tp, *typing.get_args(tp)):
        args = typing.get_args(t)
        if typing.get_origin(t) is tuple and len(args) == 2 and args[1] is Ellipsis:
            return args[0]
    return None


def _fits(value: Any, tp: Any) -> bool:
    """Whether the TOML ``value`` reads as the annotation ``tp``."""
    try:
        decode(tp, value, toml=True)
    except CodecError:
        return False
    return True


def convert(value: Any, tp: Any, what: str, words: str | None = None) -> Any:
    """``value`` read as the annotation ``tp`` (:func:`~sysid.study.codec.decode`), or refused.

    ``words`` says what a valid value is, for the message (default: from ``tp``).
    """
    try:
        return decode(tp, value, what, toml=True)
    except CodecError:
        pass
    if words is not None:
        raise ConfigError(f"{what} must be {words}; got {value!r}")
    item = _items(tp)
    if item is not None and isinstance(value, list):
        bad = next(v for v in value if not _fits(v, item))
        raise ConfigError(f"{what} entries must each be {_describe(item)}; got {bad!r}")
    example = f" (e.g. {what.split()[-1]} = [{value!r}])" if _wants_list(tp) else ""
    raise ConfigError(f"{what} must be {_describe(tp)}{example}; got {value!r}")


def _wants_list(tp: Any) -> bool:
    return typing.get_origin(tp) is tuple or any(
        typing.get_origin(a) is tuple for a in typing.get_args(tp)
    )
