"""The one codec of studies: typed values to JSON and back, and TOML values into types.

A run, its record in the results store and everything inside them are frozen
dataclasses; :func:`dumps` writes one as JSON (keys sorted, so the text — and
a hash of it — is stable) and :func:`loads` reads it back into the type it
was written from, checking every field against its annotation. Tuples are
JSON lists, :class:`Params` JSON objects, ``None`` null; a float that is not
finite is refused on both ways (JSON has no NaN), so no value a store cannot
read back is ever written.

:func:`decode` is the one reader of data into annotated types: of JSON (a
stored run) and, with ``toml=True``, of the values of a study's TOML tables
(:mod:`sysid.study.schema`), where ``None`` is written ``"none"`` (TOML has
no null).

:class:`Params` is the immutable mapping of free-form options a user gives
(a plant's parameters, an estimator's hyperparameters): JSON values under
string keys, hashable, compared by value.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import math
import types
import typing
from collections.abc import Iterator, Mapping
from typing import Any, TypeVar, Union

__all__ = ["CodecError", "Params", "decode", "dumps", "encode", "loads"]

T = TypeVar("T")


class CodecError(ValueError):
    """A value cannot be written as JSON, or JSON does not match the type it is read as."""


def _plain(value: Any, where: str) -> Any:
    """A deep copy of a JSON value (tuples become lists); anything else is refused."""
    if value is None or isinstance(value, (bool, int, str)):
        return value
    if isinstance(value, float):
        if not math.isfinite(value):
            raise CodecError(f"{where}: {value!r} is not a finite number")
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise CodecError(f"{where}: key {k!r} is not a string")
            out[k] = _plain(v, f"{where}.{k}")
        return out
    if hasattr(value, "item") and callable(value.item):  # a numpy scalar
        return _plain(value.item(), where)
    raise CodecError(f"{where}: {type(value).__name__} {value!r} is not a JSON value")


class Params(Mapping[str, Any]):
    """An immutable mapping of option names to JSON values (module docstring).

    ``dict(params)`` or :meth:`to_dict` gives a plain, independent copy to pass
    on as keyword arguments.
    """

    __slots__ = ("_data", "_text")

    def __init__(self, values: Mapping[str, Any] | None = None, **more: Any) -> None:
        data = _plain({**dict(values or {}), **more}, "params")
        self._data: dict[str, Any] = data
        self._text = json.dumps(data, sort_keys=True, allow_nan=False)

    def __getitem__(self, key: str) -> Any:
        return _plain(self._data[key], key)

    def __iter__(self) -> Iterator[str]:
        return iter(self._data)

    def __len__(self) -> int:
        return len(self._data)

    def __hash__(self) -> int:
        return hash(self._text)

    def __eq__(self, other: object) -> bool:
        if isinstance(other, Params):
            return self._text == other._text
        if isinstance(other, Mapping):
            return self._data == dict(other)
        return NotImplemented

    def __repr__(self) -> str:
        return f"Params({self._data!r})"

    def __reduce__(self) -> tuple[Any, ...]:
        return (Params, (self._data,))

    def to_dict(self) -> dict[str, Any]:
        """A plain, independent copy (nested lists and tables copied too)."""
        out: dict[str, Any] = _plain(self._data, "params")
        return out


# ------------------------------------------------------------------ encoding
def _wants_float(tp: Any) -> bool:
    """A field of type ``float`` or ``float | None`` (an int there is written as a float)."""
    args = typing.get_args(tp) if _is_union(tp) else (tp,)
    return float in args and int not in args


def encode(value: Any, where: str = "value") -> Any:
    """``value`` as JSON data: dataclasses as objects of their fields, tuples as lists.

    An int in a ``float`` field is written as a float, so that a value and the
    value read back (:func:`decode`) have the same text and hash.
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        hints = _hints(type(value))
        out = {}
        for f in dataclasses.fields(value):
            v = getattr(value, f.name)
            if isinstance(v, int) and not isinstance(v, bool) and _wants_float(hints[f.name]):
                v = float(v)
            out[f.name] = encode(v, f"{where}.{f.name}")
        return out
    if isinstance(value, Params):
        return value.to_dict()
    if isinstance(value, (list, tuple)):
        return [encode(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, Mapping):
        return {str(k): encode(v, f"{where}.{k}") for k, v in value.items()}
    return _plain(value, where)


def dumps(value: Any) -> str:
    """The JSON text of ``value`` (:func:`encode`), keys sorted: the same value, the same text."""
    return json.dumps(encode(value), sort_keys=True, allow_nan=False)


# ------------------------------------------------------------------ decoding
@functools.cache
def _hints(cls: Any) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_union(tp: Any) -> bool:
    return typing.get_origin(tp) in (Union, types.UnionType)


def _is_none(data: Any, toml: bool) -> bool:
    """Whether ``data`` stands for None: JSON null, or TOML's ``"none"`` (any case)."""
    if toml:
        return isinstance(data, str) and data.lower() == "none"
    return data is None


def decode(tp: Any, data: Any, where: str = "value", *, toml: bool = False) -> Any:
    """JSON ``data`` read as the type ``tp`` (a dataclass, a tuple, a union, a scalar).

    ``toml``: ``data`` is a value of a TOML table, None written ``"none"``.
    """
    if tp is Any:
        return data
    if _is_union(tp):
        return _decode_union(tp, data, where, toml)
    origin = typing.get_origin(tp)
    if origin is typing.Literal:
        if data not in typing.get_args(tp):
            raise CodecError(f"{where}: {data!r} is not one of {list(typing.get_args(tp))}")
        return data
    if origin is tuple:
        return _decode_tuple(tp, data, where, toml)
    if tp is Params:
        if not isinstance(data, dict):
            raise CodecError(f"{where}: expected an object of options; got {data!r}")
        return Params(data)
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        return _decode_dataclass(tp, data, where, toml)
    return _decode_scalar(tp, data, where, toml)


def _decode_union(tp: Any, data: Any, where: str, toml: bool) -> Any:
    args = typing.get_args(tp)
    if type(None) in args and _is_none(data, toml):
        return None
    if type(data) in args and type(data) in (bool, int, float, str):
        return _decode_scalar(type(data), data, where, toml)  # an int stays an int in float | int
    classes = [a for a in args if isinstance(a, type) and dataclasses.is_dataclass(a)]
    if classes and isinstance(data, dict):  # the dataclass whose fields are the keys
        for cls in classes:
            if {f.name for f in dataclasses.fields(cls)} == set(data):
                return _decode_dataclass(cls, data, where, toml)
    for arg in args:
        if arg is type(None):
            continue
        try:
            return decode(arg, data, where, toml=toml)
        except CodecError:
            continue
    raise CodecError(f"{where}: {data!r} is none of {[getattr(a, '__name__', a) for a in args]}")


def _decode_tuple(tp: Any, data: Any, where: str, toml: bool) -> tuple[Any, ...]:
    if not isinstance(data, list):
        raise CodecError(f"{where}: expected a list; got {data!r}")
    args = typing.get_args(tp)
    if len(args) == 2 and args[1] is Ellipsis:
        args = (args[0],) * len(data)
    elif len(args) != len(data):
        raise CodecError(f"{where}: expected {len(args)} items; got {len(data)}")
    return tuple(
        decode(a, v, f"{where}[{i}]", toml=toml)
        for i, (a, v) in enumerate(zip(args, data, strict=True))
    )


def _decode_dataclass(cls: type[T], data: Any, where: str, toml: bool) -> T:
    if not isinstance(data, dict):
        raise CodecError(f"{where}: expected an object for {cls.__name__}; got {data!r}")
    names = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - names)
    if unknown:
        raise CodecError(f"{where}: {cls.__name__} has no fields {unknown}")
    hints = _hints(typing.cast(Any, cls))
    values = {k: decode(hints[k], v, f"{where}.{k}", toml=toml) for k, v in data.items()}
    try:
        return cls(**values)
    except TypeError as exc:
        raise CodecError(f"{where}: {exc}") from None


def _decode_scalar(tp: Any, data: Any, where: str, toml: bool) -> Any:
    if tp is type(None):
        if _is_none(data, toml):
            return None
    elif tp is float:
        if isinstance(data, (int, float)) and not isinstance(data, bool) and math.isfinite(data):
            return float(data)
    elif tp is bool:
        if isinstance(data, bool):
            return data
    elif tp is int:
        if isinstance(data, int) and not isinstance(data, bool):
            return data
    elif tp is str:
        if isinstance(data, str):
            return data
    else:
        raise CodecError(f"{where}: the codec cannot read values of type {tp!r}")
    raise CodecError(f"{where}: expected {getattr(tp, '__name__', tp)}; got {data!r}")


def loads(tp: type[T], text: str) -> T:
    """The value of type ``tp`` written as ``text`` by :func:`dumps`."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise CodecError(f"not JSON ({exc})") from None
    out: T = decode(tp, data, tp.__name__)
    return out
