"""Readers of accelerogram files: PEER AT2, NGA/COSMOS-style text, CSV/TSV and plain tables.

Every reader returns the acceleration in m/s², the sample interval in s and
what the file said about itself; :func:`sysid.waves.read` makes the
:class:`~sysid.waves.GroundMotion`.

Layouts
    * **PEER AT2** (``.AT2``): four header lines, line 4 ``NPTS=  5372, DT=   .0100 SEC,``
      (NGA-West2) or ``4096    0.0100    NPTS, DT`` (older); values flow
      across the lines.
    * **Text with header lines** (any other suffix): any number of header lines
      before the first numeric line — free text, ``#`` comments, ``key = value``
      or ``key: value`` lines — then either a table (one acceleration column,
      time and acceleration, or several labelled columns with ``column=``
      choosing one), or values flowing across lines like an AT2 when the header
      gives ``NPTS``/``DT`` (NGA text, and COSMOS-style ``8000 points at .005 sec``
      lines: the data start after the last such line and end at a line like
      ``End-of-data``). Columns are separated by commas, tabs or white space
      (:data:`sysid.tables.RECORD_DIALECT`); :mod:`sysid.tables`, the table parser of the
      data reader too, turns the lines into numbers.

Units
    From ``units=``, else from the header and the acceleration column's label
    (:mod:`sysid.waves.units`: g, m/s², cm/s², gal, mm/s²); a file that does
    not say is refused rather than guessed, and so is a PGA above
    :data:`~sysid.waves.units.MAX_PGA_G` (10 g: no table produces it, and
    such a record is almost always read in the wrong units).

Warnings (:class:`~sysid.exceptions.RecordWarning`), never silent changes
    More values than the declared ``NPTS`` (the extra are ignored, as PEER's own
    tools do); ``dt=`` that overrides a time column or a header's ``DT``; a header
    ``DT`` that disagrees with the time column (the time column is used);
    ``units=`` that overrides the header's; a PGA above 3 g, and a sample
    interval outside 0.1 ms-0.1 s (:func:`check_sample_interval`, which the
    data reader :mod:`sysid.fileio` shares: a time column in milliseconds read
    as seconds).
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from sysid.exceptions import DataFormatError, RecordWarning
from sysid.tables import RECORD_DIALECT, Rows, numbers, read_lines, read_rows
from sysid.waves.units import TIME_UNITS, UNITS, canonical, find_units

__all__ = [
    "PLAUSIBLE_DT_S",
    "PLAUSIBLE_PGA_G",
    "check_plausible",
    "check_sample_interval",
    "read_at2",
    "read_text",
]

_NGA = re.compile(r"NPTS\s*[=:]\s*(\d+)\s*,?\s*DT\s*[=:]\s*([0-9.Ee+-]+)", re.I)
_OLD = re.compile(r"^\s*(\d+)\s+([0-9.Ee+-]+)\s+NPTS\s*,\s*DT", re.I)
_NPTS = re.compile(r"\bNPTS\s*[=:]?\s*(\d+)", re.I)
_DT = re.compile(
    r"\b(?:DT|dt|delta[ _-]?t|sample interval|time step)\s*[=:]\s*([0-9.]+(?:[Ee][+-]?\d+)?)"
)
_POINTS = re.compile(
    r"(\d+)\s+(?:[a-z.]+\s+){0,3}(?:points|pts)\b.*?(?:\bat\b|\bdt\s*=?)\s*([0-9]*\.?[0-9]+)\s*(?:sec|s)\b",
    re.I,
)
_END = re.compile(r"end[- ]of[- ]data|\bpoints\b|\bpts\b", re.I)
_TIME_LABEL = re.compile(r"^\s*(t|time)\b|^time", re.I)


def _dt_close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-6 * max(abs(a), abs(b))


def _time_unit(path: Path, label: str) -> float:
    """Seconds per unit of a time column labelled ``label`` (``time_ms``, ``t (ms)``: 1e-3; a
    label without a unit: seconds); a unit that is not one of time is refused."""
    m = _TIME_UNIT.match(label)
    stated = "" if m is None else (m.group("paren") or m.group("suffix") or "")
    words = re.findall(r"[a-zµ]+", stated.lower())
    unknown = [w for w in words if w not in TIME_UNITS]
    if unknown:
        raise DataFormatError(
            f"{path}: the time column {label!r} states {' '.join(unknown)!r}, not a unit of "
            "time the readers know (s, ms, us, min, h); label it in s or ms (time_ms), or drop "
            "the time column and pass dt= (--record-dt)"
        )
    found = sorted({TIME_UNITS[w] for w in words})
    if len(found) > 1:
        raise DataFormatError(f"{path}: the time column {label!r} states several units")
    return found[0] if found else 1.0


#: A time column's label and the unit it states: ``time (s)``, ``t [ms]``, ``time_ms``.
_TIME_UNIT = re.compile(
    r"^\s*(?:t|time)\s*(?:[\(\[]\s*(?P<paren>[^\)\]]*?)\s*[\)\]]|[_ ,]\s*(?P<suffix>\S+))\s*$",
    re.I,
)


#: A ground motion's PGA above this (g) is implausible: the units are likely wrong (a warning;
#: above :data:`~sysid.waves.units.MAX_PGA_G` the record is refused).
PLAUSIBLE_PGA_G = 3.0
#: Sample intervals (s) outside this range are implausible for a ground-motion record.
PLAUSIBLE_DT_S = (1e-4, 0.1)
#: What to do about an implausible sample interval of a record file.
_RECORD_DT_ADVICE = (
    "State it with dt= (--record-dt on the command line, dt = in a [records] table) or label "
    "the time column's unit (time_ms)"
)


def check_sample_interval(path: Path, dt: float, advice: str, *, stacklevel: int = 2) -> None:
    """Warn, naming the file, when its sample interval ``dt`` (s) is outside
    :data:`PLAUSIBLE_DT_S`: a time column in milliseconds read as seconds gives 10 s for a
    100 Hz record. ``advice`` says how to state the unit; the record readers and the data
    reader (:mod:`sysid.fileio`) share this check, and its words."""
    low, high = PLAUSIBLE_DT_S
    if not low <= dt <= high:
        warnings.warn(
            f"{path}: its sample interval is {dt:g} s, outside {low:g}-{high:g} s: is the time "
            f"unit right? {advice}",
            RecordWarning,
            stacklevel=stacklevel + 1,
        )


def check_plausible(
    path: Path, acc: np.ndarray, dt: float, unit: str, *, units_given: bool = False
) -> None:
    """Refuse a PGA no shaking table can produce; warn, naming the file, when its PGA or
    sample interval is implausible for a record."""
    from sysid.waves.units import G, pga_limit

    pga = float(np.max(np.abs(acc))) / G if acc.size else 0.0
    how = (
        "check the units= given" if units_given
        else "state them with units= (--units on the command line, units = in a [records] "
        "table)"
    )  # fmt: skip
    refused = pga_limit(pga)
    if refused is not None:
        raise DataFormatError(
            f"{path}: its PGA is {pga:.3g} g in the units read ({unit!r}), {refused}: the units "
            f"are almost certainly wrong; {how}"
        )
    if pga > PLAUSIBLE_PGA_G:
        warnings.warn(
            f"{path}: its PGA is {pga:.3g} g in the units read ({unit!r}), above "
            f"{PLAUSIBLE_PGA_G:g} g: are the units right? {how[0].upper()}{how[1:]}",
            RecordWarning,
            stacklevel=3,
        )
    check_sample_interval(path, dt, _RECORD_DT_ADVICE, stacklevel=3)


def _resolve_units(path: Path, units: str | None, stated: str | None) -> str:
    if units is not None:
        try:
            unit = canonical(units)
        except ValueError as exc:
            raise DataFormatError(f"{path}: units={units!r}: {exc}") from None
        if stated is not None and stated != unit:
            warnings.warn(
                f"{path}: units={unit!r} overrides the {stated!r} the file states",
                RecordWarning,
                stacklevel=4,
            )
        return unit
    if stated is None:
        raise DataFormatError(
            f"{path}: cannot tell the acceleration units from the header; pass units= one of "
            f"{list(UNITS)}"
        )
    return stated


def _declared_npts(path: Path, values: list[float], npts: int, where: str) -> np.ndarray:
    if len(values) < npts:
        raise DataFormatError(
            f"{path}: the header ({where}) declares NPTS = {npts} but the file holds only "
            f"{len(values)} values"
        )
    if len(values) > npts:
        warnings.warn(
            f"{path}: the header ({where}) declares NPTS = {npts} but the file holds "
            f"{len(values)} values; the last {len(values) - npts} are ignored",
            RecordWarning,
            stacklevel=4,
        )
    return np.array(values[:npts], dtype=np.float64)


def read_at2(path: Path) -> tuple[np.ndarray, float, dict[str, Any]]:
    """A PEER AT2 file: (acceleration m/s², dt s, metadata)."""
    text = path.read_text(encoding="utf-8", errors="replace")
    lines = text.splitlines()
    if len(lines) < 5:
        raise DataFormatError(
            f"{path}: an AT2 file has 4 header lines and data; found {len(lines)} lines"
        )
    header = lines[3]
    m = _NGA.search(header) or _OLD.search(header)
    if not m and any(not c.isprintable() and c != "\t" for c in "".join(lines[:4])):
        raise DataFormatError(
            f"{path}: its header holds control characters or bytes that are not text: not an "
            "AT2 record"
        )
    if not m:
        raise DataFormatError(
            f"{path}, line 4: cannot read NPTS and DT from {header.strip()!r} "
            "(expected 'NPTS=  5372, DT=   .0100 SEC' or '4096  0.0100  NPTS, DT')"
        )
    npts, dt = int(m.group(1)), float(m.group(2))
    if npts < 2 or not dt > 0:
        raise DataFormatError(f"{path}, line 4: NPTS = {npts} and DT = {dt} are not a valid record")
    try:
        unit = find_units(lines[:3])
    except ValueError as exc:
        raise DataFormatError(f"{path}, lines 1-3: {exc}") from None
    if unit is None:
        raise DataFormatError(f"{path}, line 3: cannot tell the units from {lines[2].strip()!r}")
    values: list[float] = []
    for lineno, line in enumerate(lines[4:], start=5):
        for tok in line.split():
            try:
                values.append(float(tok))
            except ValueError:
                raise DataFormatError(f"{path}, line {lineno}: {tok!r} is not a number") from None
    acc = _declared_npts(path, values, npts, "line 4")
    if not np.all(np.isfinite(acc)):
        raise DataFormatError(f"{path}: non-finite values in the data")
    meta = {
        "source_file": path.name,
        "format": "PEER AT2",
        "title": lines[1].strip(),
        "units": unit,
        "npts_declared": npts,
    }
    si = acc * UNITS[unit]
    check_plausible(path, si, dt, unit)
    return si, dt, meta


def read_text(
    path: Path,
    *,
    units: str | None = None,
    dt: float | None = None,
    column: str | int | None = None,
) -> tuple[np.ndarray, float, dict[str, Any]]:
    """A text record with header lines (module docstring): (acceleration m/s², dt s, metadata)."""
    lines = read_lines(path)
    start = _data_start(lines)
    if start is None:
        raise DataFormatError(f"{path}: no numeric data lines")
    header = [ln.strip() for ln in lines[:start] if ln.strip()]
    rows = read_rows(path, lines, start, RECORD_DIALECT, stop=_END.search)
    width = len(rows.values[0])
    texts = [h.lstrip("#").strip() for h in header]
    npts, header_dt = _header_facts(texts)
    labels = _column_labels(texts, rows.values, width)
    time_like = _time_like(rows.values, width, labels)
    declared = npts is not None or header_dt is not None
    time: np.ndarray | None = None
    label_texts: list[str] = []
    if len({len(r) for r in rows.values}) > 1 or (
        labels is None and declared and width >= 2 and not time_like
    ):
        values = _flowing_values(path, rows, width)
        acc = _declared_npts(path, values, npts, "NPTS") if npts is not None else np.array(values)
        layout = "flowing values"
    else:
        acc, time, label_texts = _table_columns(path, rows, width, labels, time_like, column)
        if npts is not None:
            acc = _declared_npts(path, acc.tolist(), npts, "NPTS")
            time = time[: acc.size] if time is not None else None
        layout = "table"
    step, dt_source = _sample_interval(path, time, dt, header_dt, rows.lines)
    unit = _resolve_units(path, units, _stated_units(path, texts, label_texts, units))
    meta: dict[str, Any] = {
        "source_file": path.name,
        "format": f"text ({layout})",
        "units": unit,
        "header": texts,
        "dt_from": dt_source,
    }
    if npts is not None:
        meta["npts_declared"] = npts
    si = acc * UNITS[unit]
    check_plausible(path, si, float(step), unit, units_given=units is not None)
    return si, float(step), meta


def _data_start(lines: list[str]) -> int | None:
    """The index of a text record's first data line (None: it has none).

    The data start at the first numeric line after the last line that declares
    the points (COSMOS ``8000 points at .005 sec``, ``NPTS=``), else at the
    first numeric line; ``#`` lines are never data.
    """
    descriptor = max(
        (i for i, ln in enumerate(lines) if _POINTS.search(ln) or _NPTS.search(ln)), default=-1
    )
    return next(
        (
            i
            for i in range(descriptor + 1, len(lines))
            if not lines[i].lstrip().startswith("#")
            and numbers(RECORD_DIALECT.split(lines[i])) is not None
        ),
        None,
    )


def _header_facts(texts: list[str]) -> tuple[int | None, float | None]:
    """The number of points and the sample interval (s) the header lines declare (None: not
    declared): a COSMOS points line first, then ``NPTS=`` and ``DT=``, then an old AT2-style
    ``4096  0.0100  NPTS, DT`` line."""
    joined = "\n".join(texts)
    m_points = next((m for m in map(_POINTS.search, texts) if m), None)
    m_npts = _NPTS.search(joined)
    npts = int(m_points.group(1)) if m_points else (int(m_npts.group(1)) if m_npts else None)
    m_dt = _DT.search(joined)
    header_dt = float(m_points.group(2)) if m_points else (float(m_dt.group(1)) if m_dt else None)
    m_old = next((m for m in map(_OLD.search, texts) if m), None)
    if m_old and npts is None and header_dt is None:
        npts, header_dt = int(m_old.group(1)), float(m_old.group(2))
    return npts, header_dt


def _column_labels(texts: list[str], rows: list[list[float]], width: int) -> list[str] | None:
    """The labels of a table's columns: the header line just before the data, when it has one
    label per column and is not a ``key: value`` or ``key = value`` line (None: no labels, and
    none for rows of several widths)."""
    last = RECORD_DIALECT.split(texts[-1]) if texts else []
    labels = (
        last
        if len(last) == width and numbers(last) is None and not re.search(r"[=:]", texts[-1])
        else None
    )
    if labels is not None and len({len(r) for r in rows}) > 1:
        labels = None
    return labels


def _time_like(rows: list[list[float]], width: int, labels: list[str] | None) -> bool:
    """Whether the first column of an unlabelled two-column table is a clock: it increases in
    equal steps."""
    if not (width == 2 and labels is None and len(rows) > 1):
        return False
    t = np.array([r[0] for r in rows])
    steps = np.diff(t)
    return bool(steps[0] > 0 and np.all(np.abs(steps - steps[0]) <= 1e-6 * steps[0] + 1e-9))


def _flowing_values(path: Path, rows: Rows, width: int) -> list[float]:
    """The values of a record that flow across lines (NGA text, COSMOS), in file order: every
    line holds ``width`` values but the last, which may hold fewer."""
    k = next((i for i, r in enumerate(rows.values) if len(r) != width), None)
    if k is not None:
        if k != len(rows.values) - 1 or len(rows.values[k]) > width:
            raise DataFormatError(
                f"{path}, line {rows.lines[k]}: {len(rows.values[k])} values where {width} were "
                "expected (only the last line of flowing values may be shorter)"
            )
    return [v for r in rows.values for v in r]


def _table_columns(
    path: Path,
    rows: Rows,
    width: int,
    labels: list[str] | None,
    time_like: bool,
    column: str | int | None,
) -> tuple[np.ndarray, np.ndarray | None, list[str]]:
    """A table's acceleration column, its time column in seconds (None: it has none) and the
    acceleration column's label (``[]``: unlabelled)."""
    table = np.array(rows.values, dtype=np.float64)
    time_col = None
    if labels is not None:
        time_col = next((i for i, lab in enumerate(labels) if _TIME_LABEL.search(lab)), None)
    elif time_like:
        time_col = 0
    acc_col = _acceleration_column(path, column, labels, width, time_col, rows.lines[0])
    acc = table[:, acc_col]
    label_texts = [labels[acc_col]] if labels is not None else []
    time = None
    if time_col is not None:
        time = table[:, time_col] * _time_unit(path, labels[time_col] if labels else "")
    return acc, time, label_texts


def _acceleration_column(
    path: Path,
    column: str | int | None,
    labels: list[str] | None,
    width: int,
    time_col: int | None,
    first_line: int,
) -> int:
    """The index of the acceleration column: ``column=`` (a label or an index), else the one
    column that is not the time; several candidates are refused, naming the data's first line."""
    if column is not None:
        if isinstance(column, str):
            if labels is None or column not in labels:
                raise DataFormatError(
                    f"{path}: column={column!r} is not a column label; labels: {labels}"
                )
            return labels.index(column)
        if isinstance(column, int) and not isinstance(column, bool) and 0 <= column < width:
            return column
        raise DataFormatError(
            f"{path}: column={column!r} must be a label or an index below {width}"
        )
    candidates = [i for i in range(width) if i != time_col]
    if len(candidates) == 1:
        return candidates[0]
    raise DataFormatError(
        f"{path}, line {first_line}: {width} columns ({labels or 'unlabelled'}); "
        "pass column= (a label or an index) to say which is the acceleration"
    )


def _column_step(path: Path, time: np.ndarray, row_lines: list[int]) -> float:
    """The sample interval (s) of a time column, which must increase in equal steps."""
    if time.size < 2:
        raise DataFormatError(f"{path}: one sample only; pass dt=")
    steps = np.diff(time)
    step = float(steps[0])
    if not step > 0:
        raise DataFormatError(f"{path}, line {row_lines[1]}: time does not increase")
    irregular = np.flatnonzero(np.abs(steps - step) > 1e-6 * step + 1e-9)
    if irregular.size:
        k = int(irregular[0]) + 1
        raise DataFormatError(
            f"{path}, line {row_lines[k]}: irregular time step {steps[k - 1]:g} s"
        )
    return float((time[-1] - time[0]) / (time.size - 1))


def _sample_interval(
    path: Path,
    time: np.ndarray | None,
    dt: float | None,
    header_dt: float | None,
    row_lines: list[int],
) -> tuple[float, str]:
    """A text record's sample interval (s) and where it came from (``dt=``, the time column or
    the header); ``dt=`` overrides the others and the time column the header's DT, with a
    warning where they disagree (naming the frame read_text's own warnings name: the caller of
    its caller)."""
    if time is not None:
        column_dt = _column_step(path, time, row_lines)
        if dt is not None:
            if not _dt_close(dt, column_dt):
                warnings.warn(
                    f"{path}: dt={dt:g} s overrides the time column's step of {column_dt:g} s",
                    RecordWarning,
                    stacklevel=4,
                )
            return dt, "dt="
        if header_dt is not None and not _dt_close(header_dt, column_dt):
            warnings.warn(
                f"{path}: the header's DT = {header_dt:g} s disagrees with the time column's "
                f"step of {column_dt:g} s; the time column is used",
                RecordWarning,
                stacklevel=4,
            )
        return column_dt, "time column"
    if dt is not None:
        if header_dt is not None and not _dt_close(dt, header_dt):
            warnings.warn(
                f"{path}: dt={dt:g} s overrides the header's DT = {header_dt:g} s",
                RecordWarning,
                stacklevel=4,
            )
        return dt, "dt="
    if header_dt is not None:
        return header_dt, "header"
    raise DataFormatError(
        f"{path}: no time column and no DT in the header; pass dt= (the sample interval, s)"
    )


def _stated_units(
    path: Path, texts: list[str], label_texts: list[str], units: str | None
) -> str | None:
    """The acceleration units the header and the column's label state (None: they state none,
    or several while ``units=`` chooses among them)."""
    try:
        return find_units(texts, label_texts)
    except ValueError as exc:
        if units is None:
            raise DataFormatError(f"{path}: {exc}") from None
        return None  # units= chooses among them
