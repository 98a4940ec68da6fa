"""One naming scheme for every wave a dataset can be made from: :func:`resolve`.

A *wave* is what drives the two tables. It may be given as

* a **paper wave** — ``elcentro``, ``chichi``, ``kobe``, ``artificial``
  (:data:`~sysid.waves.PAPER_WAVES`): two horizontal components of one record
  (or two artificial waves);
* a **shipped record** — ``kobe-nis090``, ``elcentro-180``, ...
  (:func:`~sysid.waves.available`): its partner component, where the catalogue
  has one, is the second component;
* a **file** — a path to a record (:func:`~sysid.waves.read`: AT2, NGA/COSMOS
  text, CSV, tables), with ``second=`` a second component's file;
* a :class:`~sysid.waves.GroundMotion`, or a pair of them;
* an **array** of accelerations (m/s² unless ``units=``) with ``dt=``.

``sysid simulate --wave``, ``sysid waves show``, a study's ``waves`` and
:func:`sysid.experiments.wave_datasets` all take the same names. A name is
looked up in that order: paper wave, shipped record, then a file path. The
name a wave gets in datasets and reports (:attr:`WaveSource.name`) must be
a safe file-name stem (letters, digits, ``.``, ``_``, ``-``): it becomes part
of file names.
"""

from __future__ import annotations

import hashlib
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sysid.waves.paper import PAPER_WAVES
from sysid.waves.records import RECORDS, GroundMotion, _key, from_array, load, read

__all__ = ["WaveSource", "check_name", "resolve"]

_SAFE = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")  # whole names only: fullmatch


def check_name(name: object, what: str = "wave name") -> str:
    """``name`` if it is a safe file-name stem, else ``ValueError`` saying why."""
    if not isinstance(name, str) or not _SAFE.fullmatch(name) or ".." in name:
        raise ValueError(
            f"{what} {name!r} is not allowed: use 1-64 letters, digits, '.', '_' or '-', "
            "starting with a letter or digit (it becomes part of file names)"
        )
    return name


@dataclass(frozen=True, eq=False)
class WaveSource:
    """The record(s) behind one wave: what :func:`resolve` returns.

    Attributes
    ----------
    name : str
        The wave's name in datasets and reports (a safe file-name stem).
    label : str
        Human-readable description.
    first, second : GroundMotion or None
        The two horizontal components (``second`` None: the record has one;
        both None: the artificial wave, made from the dataset settings).
    stands_in_for : str or None
        The seed's wave this one stands in for (paper waves only).
    """

    name: str
    label: str
    first: GroundMotion | None
    second: GroundMotion | None = None
    stands_in_for: str | None = None

    @property
    def artificial(self) -> bool:
        """True for the GB 50011 artificial wave (generated from the dataset's seed)."""
        return self.first is None

    def digest(self) -> str:
        """A digest of the records' samples and dt (cache keys change when a file does)."""
        h = hashlib.sha256(self.name.encode())
        for g in (self.first, self.second):
            if g is not None:
                h.update(np.float64(g.dt).tobytes())
                h.update(np.ascontiguousarray(g.acc).tobytes())
        return h.hexdigest()[:16]

    def key(self) -> dict[str, Any]:
        """What identifies this wave in a cache key: the name, and the data for non-paper waves."""
        if self.name in PAPER_WAVES:
            return {"wave": self.name}
        return {"wave": self.name, "data": self.digest()}


def _partner(key: str) -> str | None:
    for spec in PAPER_WAVES.values():
        if spec.records is not None and key in spec.records:
            a, b = spec.records
            return b if key == a else a
    return None


def _from_path(path: Path, name: str | None, units: str | None, dt: float | None) -> GroundMotion:
    options: dict[str, Any] = {}
    if units is not None:
        options["units"] = units
    if dt is not None:
        options["dt"] = dt
    return read(path, name=name, **options)


def resolve(
    wave: Any,
    *,
    second: Any = None,
    name: str | None = None,
    units: str | None = None,
    dt: float | None = None,
) -> WaveSource:
    """The :class:`WaveSource` a wave name, file, record or array stands for (module docstring).

    Parameters
    ----------
    wave : str, path, GroundMotion, (GroundMotion, GroundMotion), array or WaveSource
    second : path or GroundMotion, optional
        The second horizontal component of a file or GroundMotion (``components`` mode).
    name : str, optional
        The wave's name (default: the paper wave, record or file stem).
    units : str, optional
        Units of a text file without a units header, or of an array.
    dt : float, optional
        Sample interval of an array (required) or of a file without one.
    """
    if isinstance(wave, WaveSource):
        if second is not None or units is not None or dt is not None:
            raise TypeError("resolve(WaveSource): second=, units= and dt= do not apply")
        return wave
    if (
        isinstance(wave, (tuple, list))
        and len(wave) == 2
        and second is None
        and all(isinstance(w, (GroundMotion, str, Path)) for w in wave)
    ):
        wave, second = wave
    if isinstance(wave, np.ndarray) or (
        isinstance(wave, (list, tuple)) and not isinstance(wave, str)
    ):
        if dt is None:
            raise TypeError("resolve(array): pass dt= (the sample interval, s)")
        first = from_array(wave, dt, units=units or "m/s^2", name=name or "record")
        # units= and dt= are the array's: a second component's file states its own
        return _source(first, _component(second, None, None, first.name, dt), name)
    if isinstance(wave, GroundMotion):
        return _source(wave, _component(second, units, dt, wave.name, dt), name)
    if isinstance(wave, str) and (wave in PAPER_WAVES or _key(wave) in RECORDS):
        if second is not None or units is not None or dt is not None:
            raise TypeError(
                f"{wave!r} is a built-in wave: second=, units= and dt= apply to record files, "
                "GroundMotions and arrays"
            )
        return _built_in(wave, name)
    if isinstance(wave, (str, Path)):
        return _from_file(wave, second, name, units, dt)
    raise TypeError(
        "a wave is a paper wave or record name, a file path, a GroundMotion (or a pair) or an "
        f"array with dt=; got {type(wave).__name__}"
    )


def _built_in(wave: str, name: str | None) -> WaveSource:
    """A paper wave (its two records, or none for the artificial wave) or a shipped record
    with its partner component, where the catalogue has one."""
    if wave in PAPER_WAVES:
        spec = PAPER_WAVES[wave]
        if spec.records is None:
            return WaveSource(name=name or wave, label=spec.label, first=None)
        a, b = (load(r) for r in spec.records)
        return WaveSource(
            name=check_name(name or wave),
            label=spec.label,
            first=a,
            second=b,
            stands_in_for=spec.stands_in_for,
        )
    key = _key(wave)
    partner = _partner(key)
    return _source(load(key), load(partner) if partner else None, name)


def _from_file(
    wave: str | Path, second: Any, name: str | None, units: str | None, dt: float | None
) -> WaveSource:
    """A record file (and ``second=``, its second component); a name that is neither a file nor
    a built-in wave is refused, as a missing file when it looks like a path."""
    path = Path(wave)
    looks_like_a_file = isinstance(wave, Path) or "/" in str(wave) or bool(path.suffix)
    if not path.is_file() and looks_like_a_file:
        raise FileNotFoundError(f"no such record file: {str(path)!r}")
    if not path.is_file():
        raise ValueError(
            f"unknown wave {str(wave)!r}: not a paper wave {list(PAPER_WAVES)}, not a "
            f"shipped record {list(RECORDS)}, and no such file"
        )
    first = _from_path(path, None, units, dt)
    return _source(first, _component(second, units, dt, first.name, dt), name)


def _component(
    second: Any, units: str | None, dt: float | None, base: str, array_dt: float | None
) -> GroundMotion | None:
    if second is None or isinstance(second, GroundMotion):
        return second
    if isinstance(second, (str, Path)):
        return _from_path(Path(second), None, units, dt)
    if isinstance(second, (np.ndarray, list, tuple)):
        if array_dt is None:
            raise TypeError("resolve(second=array): pass dt=")
        return from_array(second, array_dt, units=units or "m/s^2", name=f"{base}-2")
    raise TypeError(f"second= must be a path, a GroundMotion or an array; got {type(second)}")


def _source(first: GroundMotion, second: GroundMotion | None, name: str | None) -> WaveSource:
    wave_name = check_name(name or first.name)
    label = first.meta.get("event") or first.meta.get("source_file") or first.name
    parts = [str(label)] + ([f"+ {second.name}"] if second is not None else [])
    return WaveSource(name=wave_name, label=" ".join(parts), first=first, second=second)
