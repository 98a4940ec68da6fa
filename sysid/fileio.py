"""Reading and writing :class:`~sysid.data.IOData` files: ``.npz``, ``.csv`` and ``.mat``.

All three formats round-trip bit-exactly (floats are written as the shortest
decimal that reads back to the same double). Writes are atomic.

``.npz``
    Arrays ``u``, ``y``, ``dt``, ``t0``, ``input_names``, ``output_names`` and
    JSON strings ``units`` and ``meta``; read with ``allow_pickle=False``.
``.csv``
    ``#`` comment lines carrying ``dt``, ``t0``, channel roles, units and meta,
    then a header ``time,<inputs>,<outputs>`` and one row per sample. A foreign
    CSV without those comments is read by naming its columns:
    ``IOData.load("run.csv", inputs=["ref1"], outputs=["acc1"], dt=0.01)``
    (``dt`` may be left out when a ``time`` column is uniformly spaced; its
    label may state its unit, ``time_ms``, else it is in seconds, and a sample
    interval read from it outside 0.1 ms-0.1 s warns, as the record readers'
    do: a column in milliseconds read as seconds).
``.mat``
    The variables a MATLAB ``iddata`` user recognises: ``y``, ``u``, ``Ts``,
    ``Tstart``, ``InputName``, ``OutputName``, ``InputUnit``, ``OutputUnit``,
    ``TimeUnit`` and ``Notes`` (the meta as JSON). In MATLAB::

        d = load('run.mat');
        z = iddata(d.y, d.u, d.Ts, 'InputName', d.InputName, 'OutputName', d.OutputName);
"""

from __future__ import annotations

import json
import math
import re
import warnings
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from sysid._atomic import atomic_open
from sysid.data import IOData, to_json
from sysid.exceptions import DataFormatError, RecordWarning
from sysid.tables import read_numeric_table  # the table parser the record readers share

__all__ = ["load", "read_numeric_table", "save", "saved_format"]

_FORMATS = ("npz", "csv", "mat", "parquet")
#: Formats :func:`save` writes (Parquet is read only).
_WRITTEN = ("npz", "csv", "mat")
_CSV_MAGIC = "shaketable-sysid IOData"
_NPZ_VERSION = "shaketable-sysid IOData 1"


def _format_of(path: Path, format: str | None, formats: Sequence[str] = _FORMATS) -> str:
    """The format of ``path`` (its suffix, or ``format``), one of ``_FORMATS``; the error of
    an unknown one lists ``formats`` (those read, or those written)."""
    fmt = (format or path.suffix.lstrip(".")).lower()
    if fmt not in _FORMATS:
        raise ValueError(
            f"cannot tell the file format of {str(path)!r}: use a suffix or format= among "
            f"{list(formats)}"
        )
    return fmt


def saved_format(path: str | Path, format: str | None = None) -> str:
    """The format :func:`save` writes ``path`` in (its suffix, or ``format``); a format it
    cannot write is a one-line error, before any data are made."""
    fmt = _format_of(Path(path), format, _WRITTEN)
    if fmt not in _WRITTEN:
        raise ValueError(
            f"{path}: IOData files are written as {list(_WRITTEN)}; {fmt} is read only"
        )
    return fmt


def save(data: IOData, path: str | Path, format: str | None = None) -> Path:
    """Write ``data`` to ``path`` atomically; the format follows the suffix or ``format``."""
    path = Path(path)
    fmt = saved_format(path, format)
    if fmt == "npz":
        with atomic_open(path, "wb") as fh:
            np.savez(
                fh,
                format_version=np.array(_NPZ_VERSION),
                u=data.u,
                y=data.y,
                dt=np.array(data.dt),
                t0=np.array(data.t0),
                input_names=np.array(data.input_names, dtype=str),
                output_names=np.array(data.output_names, dtype=str),
                units=np.array(to_json(data.units)),
                meta=np.array(to_json(data.meta)),
            )
    elif fmt == "csv":
        _save_csv(data, path)
    else:
        mdict = {
            "y": data.y,
            "u": data.u,
            "Ts": data.dt,
            "Tstart": data.t0,
            "TimeUnit": "seconds",
            "InputName": np.array(data.input_names, dtype=object).reshape(-1, 1),
            "OutputName": np.array(data.output_names, dtype=object).reshape(-1, 1),
            "InputUnit": np.array([data.units[n] for n in data.input_names], dtype=object).reshape(
                -1, 1
            ),
            "OutputUnit": np.array(
                [data.units[n] for n in data.output_names], dtype=object
            ).reshape(-1, 1),
            "Notes": to_json(data.meta),
        }
        with atomic_open(path, "wb") as fh:
            scipy.io.savemat(fh, mdict, do_compression=False, oned_as="column")
    return path


def load(path: str | Path, format: str | None = None, **options: Any) -> IOData:
    """Read an IOData file, or a user's measured data.

    ``options`` — ``inputs`` and ``outputs`` (column or channel names) and
    ``dt`` — serve foreign files: a CSV or a Parquet table with named
    columns (a ``time`` column gives dt), or a MATLAB ``.mat`` file holding
    an ``iddata``'s ``u``, ``y``, ``Ts`` (channels chosen by ``InputName`` /
    ``OutputName``) or one variable per channel. MATLAB row vectors (1xN) and
    arrays stored channels-by-samples are read as samples-by-channels.
    """
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"{path}: is a folder, not a data file")
    fmt = _format_of(path, format)
    if not path.is_file():
        raise FileNotFoundError(f"no such data file: {str(path)!r}")
    unknown = sorted(set(options) - {"inputs", "outputs", "dt"})
    if unknown:
        raise TypeError(f"load() got unknown options {unknown}; valid: ['dt', 'inputs', 'outputs']")
    dt = options.get("dt")
    if dt is not None and (
        isinstance(dt, bool)
        or not isinstance(dt, (int, float, np.integer, np.floating))
        or not math.isfinite(dt)
        or dt <= 0
    ):
        raise ValueError(
            f"{path}: dt = {dt!r}: the sample interval must be a positive number of seconds"
        )
    if fmt == "csv":
        return _load_csv(path, **options)
    if fmt == "parquet":
        return _load_parquet(path, **options)
    if fmt == "npz":
        if options:
            raise TypeError(f"load() options {sorted(options)} do not apply to .npz files")
        return _load_npz(path)
    return _load_mat(path, **options)


def _samples_by_channels(a: np.ndarray, key: str, path: Path, channels: int | None) -> np.ndarray:
    """A 2-D (samples, channels) array of a .mat variable (row vectors and transposes turned)."""
    a = np.asarray(a)
    if a.dtype.kind == "c":
        raise DataFormatError(f"{path}: {key} is complex; measured data must be real")
    try:
        a = a.astype(np.float64)
    except (TypeError, ValueError):
        raise DataFormatError(f"{path}: {key} is not numeric ({a.dtype})") from None
    if a.ndim == 1:
        a = a[:, None]
    if a.ndim != 2:
        raise DataFormatError(f"{path}: {key} has shape {a.shape}; expected samples x channels")
    rows, cols = a.shape
    if (channels is not None and rows == channels and cols != channels) or (
        channels is None and rows < cols
    ):
        if rows > 1:
            warnings.warn(
                f"{path}: {key} is stored {rows}x{cols}, channels in rows; read as {cols} samples "
                f"of {rows} channels",
                RecordWarning,
                stacklevel=4,
            )
        a = a.T
    return a


def _load_parquet(
    path: Path,
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    dt: float | None = None,
) -> IOData:
    import pandas as pd

    from sysid._optional import require

    require("pyarrow", "reading Parquet")
    try:
        df = pd.read_parquet(path)
    except Exception as exc:  # pyarrow raises several kinds for a bad file
        raise DataFormatError(f"{path}: not a readable Parquet file ({exc})") from None
    columns = [str(c) for c in df.columns]
    if len(set(columns)) != len(columns):
        raise DataFormatError(f"{path}: repeated column names {columns}")
    stamps = [
        c for c in df.columns
        if pd.api.types.is_datetime64_any_dtype(df[c]) or pd.api.types.is_timedelta64_dtype(df[c])
    ]  # fmt: skip
    if len(stamps) > 1:
        raise DataFormatError(f"{path}: several date-time columns {stamps}; keep one")
    if stamps:  # a date-time (or elapsed-time) column is the time: seconds from its first sample
        c = stamps[0]
        df[c] = (df[c] - df[c].iloc[0]).dt.total_seconds()
        df = df.rename(columns={c: "time"})
        columns = [str(x) for x in df.columns]
        if columns.count("time") > 1:
            raise DataFormatError(f"{path}: a date-time column {c!r} and a 'time' column")
    table = df.to_numpy(dtype=np.float64)
    return _from_columns(path, columns, table, inputs, outputs, dt, 1, stamped=bool(stamps))


_TIME = re.compile(
    r"^\s*(?:t|time)\s*(?:[\(\[]\s*(?P<paren>[^\)\]]*?)\s*[\)\]]|_(?P<suffix>[a-zµ]+))?\s*$",
    re.I,
)
# a unit at a label's end: "acc (m/s^2)", "ref [mm]"; not an index such as "u(1)"
_LABEL_UNIT = re.compile(r"\s[\(\[]\s*([^\)\]]*[^\d\s\)\]][^\)\]]*?)\s*[\)\]]\s*$")


def _time_column(
    path: Path, columns: Sequence[str], channels: Sequence[str] = ()
) -> tuple[int, float, str] | None:
    """The time column of a lab table, its seconds per unit and the unit its label states
    (``""``: none), or None.

    ``time``, ``t``, ``time_s``, ``Time (s)``, ``t [ms]``, ``time_ms``: the
    unit is read from the label (seconds when it states none). A column the
    caller names among the ``channels`` (inputs, outputs) is no clock, nor is
    a label whose suffix is no unit of time (``T (degC)``, ``t_ref``); two time
    columns are an error.
    """
    from sysid.waves.units import TIME_UNITS  # the record readers' table of time units

    seconds = {"": 1.0, **TIME_UNITS}  # a label without a unit is in seconds
    found = []
    for k, name in enumerate(columns):
        m = _TIME.match(name)
        if m is None or name in channels:
            continue
        unit = (m.group("paren") or m.group("suffix") or "").strip().lower()
        if unit in seconds:
            found.append((k, seconds[unit], unit))
    if len(found) > 1:
        names = [columns[k] for k, _, _ in found]
        raise DataFormatError(f"{path}: several time columns {names}; keep one")
    return found[0] if found else None


def _label_units(names: Sequence[str]) -> dict[str, str]:
    """The units the labels state at their end: ``acc1 (m/s^2)`` gives ``"m/s^2"`` for it."""
    out = {}
    for name in names:
        m = _LABEL_UNIT.search(name)
        if m:
            out[name] = m.group(1)
    return out


def _check_roles(
    path: Path, columns: list[str], inputs: Sequence[str] | None, outputs: Sequence[str] | None
) -> tuple[Sequence[str], Sequence[str]]:
    """The chosen input and output columns, each one a column of the file."""
    if inputs is None or outputs is None:
        raise DataFormatError(
            f"{path}: which columns are inputs and which outputs? Pass inputs=[...] and "
            f"outputs=[...]; columns: {columns}"
        )
    for role, names in (("inputs", inputs), ("outputs", outputs)):
        missing = [n for n in names if n not in columns]
        if missing:
            raise DataFormatError(f"{path}: {role} {missing} are not columns of {columns}")
    return inputs, outputs


def _time_step(path: Path, t: np.ndarray, dt: float | None, first: int, unit: str) -> float:
    """The sample interval of a time column, checked uniform (and equal to ``dt`` if given)."""
    if t.size < 2:
        raise DataFormatError(f"{path}: one sample only; pass dt=")
    steps = np.diff(t)
    step = dt if dt is not None else float(steps[0])
    if dt is None and not step > 0:
        raise DataFormatError(f"{path}, {unit} {first + 1}: the time column does not increase")
    irregular = np.flatnonzero(np.abs(steps - step) > 1e-6 * abs(step) + 1e-12)
    if irregular.size:
        k = int(irregular[0]) + 1
        raise DataFormatError(
            f"{path}, {unit} {first + k}: time step {steps[k - 1]:g} s differs from "
            f"dt = {step:g} s; IOData needs uniform sampling"
        )
    return dt if dt is not None else float((t[-1] - t[0]) / (t.size - 1))


def _clock_dt(
    path: Path,
    table: np.ndarray,
    clock: tuple[int, float, str],
    columns: Sequence[str],
    dt: float | None,
    first: int,
    where: str,
    *,
    stated: bool = False,
) -> tuple[float, float]:
    """The sample interval and first time of the time column ``clock``, in seconds.

    A sample interval read from the column (no ``dt`` given) is checked as the record
    readers check theirs (:func:`sysid.waves.readers.check_sample_interval`): a column in
    milliseconds whose label states no unit reads as 10 s for a 100 Hz record, and warns.
    ``stated``: the column's unit is known (a date-time column).
    """
    from sysid.waves.readers import check_sample_interval

    k, scale, label_unit = clock
    t = table[:, k] * scale
    step = _time_step(path, t, dt, first, where)
    if dt is None:
        advice = (
            f"Check the unit its label {columns[k]!r} states"
            if label_unit or stated
            else "Label the time column's unit (time_ms)"
        )
        check_sample_interval(path, step, advice, stacklevel=5)
    return step, float(t[0])


def _from_columns(
    path: Path,
    columns: list[str],
    table: np.ndarray,
    inputs: Sequence[str] | None,
    outputs: Sequence[str] | None,
    dt: float | None,
    first_line: int,
    *,
    stamped: bool = False,
) -> IOData:
    """IOData from named columns: the chosen inputs and outputs; dt from ``dt`` or ``time``.

    ``stamped``: the time column was a date-time column (its unit is known).
    """
    inputs, outputs = _check_roles(path, columns, inputs, outputs)
    if table.shape[0] == 0:
        raise DataFormatError(f"{path}: the table has no rows (no samples)")
    t0 = 0.0
    clock = _time_column(path, columns, [*inputs, *outputs])
    if clock is not None:
        dt, t0 = _clock_dt(path, table, clock, columns, dt, first_line, "row", stated=stamped)
    elif dt is None:
        raise DataFormatError(f"{path}: no dt given and no 'time' column to take it from; pass dt=")
    return _made(
        path,
        u=table[:, [columns.index(n) for n in inputs]],
        y=table[:, [columns.index(n) for n in outputs]],
        dt=dt, t0=t0, input_names=list(inputs), output_names=list(outputs),
        units=_label_units([*inputs, *outputs]),
    )  # fmt: skip


def _made(path: Path, **fields: Any) -> IOData:
    """The IOData of a file's contents: what IOData refuses in them names the file."""
    try:
        return IOData(**fields)
    except (ValueError, TypeError) as exc:
        raise DataFormatError(f"{path}: {exc}") from None


# --------------------------------------------------------------------------- npz
def _scalar(z: Any, key: str, path: Path) -> float:
    value = np.asarray(z[key])
    if value.size != 1 or value.dtype.kind not in "fiu":
        raise DataFormatError(
            f"{path}: {key} must be one number; got an array of shape {value.shape}"
        )
    return float(value.ravel()[0])


def _json_object(text: str, key: str, path: Path) -> dict[str, Any]:
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{path}: {key} is not valid JSON ({exc})") from None
    if not isinstance(value, dict):
        raise DataFormatError(f"{path}: {key} must be a JSON object; got {type(value).__name__}")
    return value


#: The first bytes of a zip archive (an ``.npz``; an empty one starts with its end record)
#: and of a single ``.npy`` array.
_ZIP_MAGIC = (b"PK\x03\x04", b"PK\x05\x06")
_NPY_MAGIC = b"\x93NUMPY"


def _load_npz(path: Path) -> IOData:
    with path.open("rb") as fh:
        magic = fh.read(6)
    if magic.startswith(_NPY_MAGIC):
        raise DataFormatError(f"{path}: holds a single .npy array, not an IOData .npz archive")
    if not magic.startswith(_ZIP_MAGIC):
        # numpy would read anything else as a pickle, and call it one: it is no archive
        raise DataFormatError(
            f"{path}: not an .npz archive (not a zip file: damaged, or another format)"
        )
    try:
        z = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        raise DataFormatError(
            f"{path}: not a readable .npz file ({exc or type(exc).__name__})"
        ) from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise DataFormatError(f"{path}: holds a single .npy array, not an IOData .npz archive")
    try:
        with z:
            files = set(z.files)
            needed = {"u", "y", "dt", "t0", "input_names", "output_names", "units", "meta"}
            missing = sorted(needed - files)
            if missing:
                raise DataFormatError(f"{path}: not an IOData .npz file; missing arrays {missing}")
            return IOData(
                u=z["u"],
                y=z["y"],
                dt=_scalar(z, "dt", path),
                t0=_scalar(z, "t0", path),
                input_names=[str(s) for s in np.atleast_1d(z["input_names"])],
                output_names=[str(s) for s in np.atleast_1d(z["output_names"])],
                units=_json_object(str(z["units"]), "units", path),
                meta=_json_object(str(z["meta"]), "meta", path),
            )
    except DataFormatError:
        raise
    except (zipfile.BadZipFile, EOFError, KeyError, TypeError) as exc:
        raise DataFormatError(
            f"{path}: not a readable .npz file ({exc or type(exc).__name__})"
        ) from None
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise DataFormatError(
                f"{path}: holds pickled objects, which are never loaded"
            ) from None
        raise DataFormatError(f"{path}: {exc}") from None
    except OSError as exc:
        raise DataFormatError(f"{path}: not a readable .npz file ({exc})") from None


# --------------------------------------------------------------------------- mat
def _cellstr(value: np.ndarray, key: str, path: Path) -> list[str]:
    flat = np.asarray(value, dtype=object).ravel()
    out = []
    for item in flat:
        arr = np.asarray(item)
        if arr.dtype.kind != "U":
            raise DataFormatError(f"{path}: {key} must be a cell array of strings")
        out.append(str(arr.ravel()[0]) if arr.size else "")
    return out


def _ts(m: dict[str, Any], path: Path, dt: float | None) -> float:
    if "Ts" not in m:
        if dt is None:
            raise DataFormatError(f"{path}: no Ts variable; pass dt=")
        return float(dt)
    ts = np.asarray(m["Ts"])
    if ts.size != 1 or ts.dtype.kind not in "fiu":
        raise DataFormatError(f"{path}: Ts must be one number (the sample interval, s); got {ts!r}")
    value = float(ts.ravel()[0])
    if dt is not None and dt != value:
        raise DataFormatError(f"{path}: dt={dt} disagrees with the file's Ts = {value}")
    return value


def _load_mat(
    path: Path,
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    dt: float | None = None,
) -> IOData:
    try:
        m = scipy.io.loadmat(path, squeeze_me=False, chars_as_strings=True)
    except Exception as exc:  # scipy raises several kinds for non-MAT files
        raise DataFormatError(f"{path}: not a readable MATLAB .mat file ({exc})") from None
    if "u" not in m or "y" not in m:
        # one variable per channel, named by inputs= and outputs=
        names = [k for k in m if not k.startswith("__")]
        if inputs is None or outputs is None:
            raise DataFormatError(
                f"{path}: MAT file lacks the iddata variables u and y; name the channel "
                f"variables with inputs=[...] and outputs=[...]; variables: {names}"
            )
        missing = [n for n in [*inputs, *outputs] if n not in m]
        if missing:
            raise DataFormatError(f"{path}: variables {missing} are not in the file ({names})")
        cols = {n: _samples_by_channels(m[n], n, path, 1) for n in [*inputs, *outputs]}
        wide = [n for n, c in cols.items() if c.shape[1] != 1]
        if wide:
            raise DataFormatError(f"{path}: variables {wide} hold several channels; give vectors")
        return _made(
            path,
            u=np.hstack([cols[n] for n in inputs]), y=np.hstack([cols[n] for n in outputs]),
            dt=_ts(m, path, dt), input_names=list(inputs), output_names=list(outputs),
        )  # fmt: skip
    in_names = _cellstr(m["InputName"], "InputName", path) if "InputName" in m else None
    out_names = _cellstr(m["OutputName"], "OutputName", path) if "OutputName" in m else None
    units: dict[str, str] = {}
    for channel_names, key in ((in_names, "InputUnit"), (out_names, "OutputUnit")):
        if channel_names is not None and key in m:
            units.update(dict(zip(channel_names, _cellstr(m[key], key, path), strict=False)))
    u = _samples_by_channels(m["u"], "u", path, len(in_names) if in_names else None)
    y = _samples_by_channels(m["y"], "y", path, len(out_names) if out_names else None)
    for role, chosen, known in (("inputs", inputs, in_names), ("outputs", outputs, out_names)):
        if chosen is not None:
            have: list[str] = known or [
                f"{role[0]}{i + 1}" for i in range((u if role == "inputs" else y).shape[1])
            ]
            missing = [n for n in chosen if n not in have]
            if missing:
                raise DataFormatError(f"{path}: {role} {missing} are not among {have}")
            idx = [have.index(n) for n in chosen]
            if role == "inputs":
                u, in_names = u[:, idx], [str(n) for n in chosen]
            else:
                y, out_names = y[:, idx], [str(n) for n in chosen]
    meta = (
        _json_object(str(np.asarray(m["Notes"]).ravel()[0]), "Notes", path) if "Notes" in m else {}
    )
    t0 = _scalar(m, "Tstart", path) if "Tstart" in m else 0.0
    return _made(
        path,
        u=u,
        y=y,
        dt=_ts(m, path, dt),
        t0=t0,
        input_names=in_names,
        output_names=out_names,
        units=units,
        meta=meta,
    )


# --------------------------------------------------------------------------- csv
def _save_csv(data: IOData, path: Path) -> None:
    header = ["time", *data.input_names, *data.output_names]
    values = np.hstack([data.time[:, None], data.u, data.y]).tolist()
    with atomic_open(path, "w", newline="") as fh:
        fh.write(f"# {_CSV_MAGIC}, format 1\n")
        fh.write(f"# dt = {data.dt!r}\n")
        fh.write(f"# t0 = {data.t0!r}\n")
        fh.write(f"# inputs = {','.join(data.input_names)}\n")
        fh.write(f"# outputs = {','.join(data.output_names)}\n")
        fh.write(f"# units = {to_json(data.units)}\n")
        fh.write(f"# meta = {to_json(data.meta)}\n")
        fh.write(f"# samples = {data.n_samples}\n")
        fh.write(",".join(header) + "\n")
        fh.writelines(",".join(map(repr, row)) + "\n" for row in values)


def _tag_number(tags: dict[str, str], key: str, path: Path) -> float:
    try:
        value = float(tags[key])
    except ValueError:
        raise DataFormatError(f"{path}: the '# {key}' tag {tags[key]!r} is not a number") from None
    if not math.isfinite(value):
        raise DataFormatError(f"{path}: the '# {key}' tag {tags[key]!r} is not finite")
    return value


def _load_csv(
    path: Path,
    *,
    inputs: Sequence[str] | None = None,
    outputs: Sequence[str] | None = None,
    dt: float | None = None,
) -> IOData:
    comments, columns, table, first_line = read_numeric_table(path)
    if columns is None:
        raise DataFormatError(f"{path}: a CSV of IOData needs a header row naming its columns")
    tags: dict[str, str] = {}
    for c in comments:
        if "=" in c:
            key, _, val = c.partition("=")
            tags[key.strip()] = val.strip()
    own = bool(comments) and comments[0].startswith(_CSV_MAGIC)
    repeated = sorted({c for c in columns if columns.count(c) > 1})
    if repeated:
        raise DataFormatError(f"{path}: repeated column names {repeated} in the header")
    if "samples" in tags:
        declared = _tag_number(tags, "samples", path)
        if declared != table.shape[0]:
            raise DataFormatError(
                f"{path}: {table.shape[0]} rows where the header says {declared:g} "
                "(the file is cut short or has extra rows)"
            )
    if inputs is None and "inputs" in tags:
        inputs = tags["inputs"].split(",")
    if outputs is None and "outputs" in tags:
        outputs = tags["outputs"].split(",")
    inputs, outputs = _check_roles(path, columns, inputs, outputs)
    t0 = _tag_number(tags, "t0", path) if "t0" in tags else 0.0
    if dt is None and "dt" in tags:
        dt = _tag_number(tags, "dt", path)
        if dt <= 0:
            raise DataFormatError(
                f"{path}: the '# dt' tag {tags['dt']!r} is no sample interval: dt must be a "
                "positive number of seconds"
            )
    clock = _time_column(path, columns, [*inputs, *outputs])
    if clock is not None:  # a time column is always checked against dt, however dt is given
        dt, first_time = _clock_dt(path, table, clock, columns, dt, first_line, "line")
        if "t0" not in tags:
            t0 = first_time
    elif dt is None:
        raise DataFormatError(f"{path}: no dt given and no 'time' column to take it from; pass dt=")
    units = (
        _json_object(tags["units"], "the '# units' tag", path)
        if own and "units" in tags
        else _label_units([*inputs, *outputs])
    )
    meta = _json_object(tags["meta"], "the '# meta' tag", path) if own and "meta" in tags else {}
    return _made(
        path,
        u=table[:, [columns.index(n) for n in inputs]],
        y=table[:, [columns.index(n) for n in outputs]],
        dt=dt,
        t0=t0,
        input_names=list(inputs),
        output_names=list(outputs),
        units=units,
        meta=meta,
    )
