"""Input-output data: the one container every estimator, plant and study speaks.

An :class:`IOData` holds one experiment: ``N`` samples of ``nu`` input channels
``u`` and ``ny`` output channels ``y`` taken every ``dt`` seconds. For the
dual-table system of the seed paper, ``u`` are the two tables' reference
accelerations and ``y`` their measured accelerations (both m/s²).

Several experiments are passed to ``fit`` as a sequence of IOData; regressor
rows are then built inside each experiment and never straddle two of them
(:func:`as_experiments`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:  # pragma: no cover
    from sysid.trend import Trend

__all__ = ["MAX_MAGNITUDE", "IOData", "as_experiments"]

#: The magnitude from which a signal value is refused: its square (1e300) is within a factor
#: 1.8e8 of the largest double (1.8e308), so a sum of squares over a record, which every estimate
#: and score takes, would overflow to inf. No measured signal in any unit comes near it.
MAX_MAGNITUDE = 1e150


def _as_channels(name: str, value: ArrayLike) -> np.ndarray:
    """Validate one signal argument and return it as a read-only float64 N x n array."""
    if type(value).__module__.startswith("scipy.sparse"):
        raise TypeError(f"{name}: sparse data not supported; pass a dense array (.toarray())")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{name} must be a numeric array (N x n); could not convert: {exc}"
        ) from None
    if np.iscomplexobj(raw):
        raise ValueError(
            f"{name} is complex: Complex data not supported; signals must be real (pass the "
            "real part explicitly if meant)"
        )
    try:
        arr = np.array(raw, dtype=np.float64, copy=True)
    except (TypeError, ValueError) as exc:
        raise TypeError(
            f"{name} must be a numeric array (N x n); could not convert: {exc}"
        ) from None
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ValueError(
            f"{name} must be 1-D (one channel) or 2-D (N samples x channels); got shape {arr.shape}"
        )
    if arr.shape[0] == 0:
        raise ValueError(f"{name} has no samples (shape {arr.shape})")
    if arr.shape[1] == 0:
        raise ValueError(
            f"{name} has no channels: 0 feature(s) (shape={arr.shape}) while a minimum of 1 "
            "is required."
        )
    if not (np.abs(arr) < MAX_MAGNITUDE).all():  # one pass: NaN, inf and too large are False
        _refuse_values(name, arr)
    arr.setflags(write=False)
    return arr


def _refuse_values(name: str, arr: np.ndarray) -> None:
    """The error of a signal holding NaN, inf or a value of magnitude :data:`MAX_MAGNITUDE` or
    more: the first such sample and channel."""
    bad = ~np.isfinite(arr)
    if bad.any():
        k, ch = (int(i) for i in np.argwhere(bad)[0])
        what = "NaN" if np.isnan(arr[k, ch]) else "inf"
        raise ValueError(
            f"{name} contains {what} at sample {k}, channel {ch} "
            f"({int(bad.sum())} non-finite values in all); IOData requires finite values"
        )
    huge = np.abs(arr) >= MAX_MAGNITUDE
    if huge.any():
        k, ch = (int(i) for i in np.argwhere(huge)[0])
        raise ValueError(
            f"{name} holds {arr[k, ch]:.3g} at sample {k}, channel {ch} ({int(huge.sum())} "
            f"values of magnitude {MAX_MAGNITUDE:g} or more): values this large overflow the sums "
            "of squares every estimate takes; rescale the data or give its units"
        )


def _names(arg: str, names: Sequence[str] | None, n: int, prefix: str) -> tuple[str, ...]:
    if names is None:
        return tuple(f"{prefix}{i + 1}" for i in range(n))
    if isinstance(names, str):
        names = [names]
    names = tuple(names)
    if len(names) != n:
        raise ValueError(f"{arg} has {len(names)} names but the data have {n} channels")
    for nm in names:
        if not isinstance(nm, str) or not nm:
            raise TypeError(f"{arg} must be non-empty strings; got {nm!r}")
        if "," in nm or "\n" in nm:
            raise ValueError(f"{arg} entry {nm!r} contains a comma or newline")
    return names


class _JSONEncoder(json.JSONEncoder):
    """JSON with numpy scalars and arrays turned into plain Python values."""

    def default(self, o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        return super().default(o)


def to_json(obj: Any) -> str:
    """Serialise metadata to JSON (numpy values allowed), keys in stable order."""
    return json.dumps(obj, cls=_JSONEncoder, sort_keys=True)


class IOData:
    """One experiment of sampled input-output data.

    Parameters
    ----------
    u : array_like, shape (N, nu) or (N,)
        Input signals, one column per channel (for the dual table: the reference
        accelerations of table 1 and table 2, m/s²). 1-D means one channel.
    y : array_like, shape (N, ny) or (N,)
        Output signals (for the dual table: measured table accelerations, m/s²).
    dt : float
        Sample interval in seconds, > 0.
    input_names, output_names : sequence of str, optional
        Channel names; default ``u1..u{nu}`` and ``y1..y{ny}``. All names must be
        distinct (they become CSV columns).
    units : mapping of str to str, optional
        Unit of each named channel, for example ``{"u1": "m/s^2"}``. Missing
        channels have unit ``""``.
    meta : mapping, optional
        Free metadata (JSON-serialisable): wave name, plant parameters, seed, ...
    t0 : float, optional
        Time of the first sample in seconds (default 0). Slices keep their time.

    Notes
    -----
    Arrays are copied and made read-only, so an IOData can be shared (cached
    datasets, parallel studies) without anyone changing it underneath.
    Construction validates everything and names what is wrong: non-finite
    values, and values of magnitude :data:`MAX_MAGNITUDE` or more (their sums of
    squares overflow), with their first sample index; unequal lengths, ``dt <= 0``,
    shapes.

    Examples
    --------
    >>> import numpy as np
    >>> d = IOData(u=np.zeros((100, 2)), y=np.zeros((100, 2)), dt=0.01)
    >>> d.n_samples, d.n_inputs, d.n_outputs
    (100, 2, 2)
    >>> train, test = d.split(0.5)
    >>> len(train), float(test.t0)
    (50, 0.5)
    """

    __slots__ = ("_meta", "dt", "input_names", "output_names", "t0", "u", "units", "y")

    def __init__(
        self,
        u: ArrayLike,
        y: ArrayLike,
        dt: float,
        *,
        input_names: Sequence[str] | None = None,
        output_names: Sequence[str] | None = None,
        units: Mapping[str, str] | None = None,
        meta: Mapping[str, Any] | None = None,
        t0: float = 0.0,
    ) -> None:
        u_arr = _as_channels("u", u)
        y_arr = _as_channels("y", y)
        if u_arr.shape[0] != y_arr.shape[0]:
            raise ValueError(
                f"u has {u_arr.shape[0]} samples but y has {y_arr.shape[0]}; "
                "inputs and outputs must have equal lengths"
            )
        if isinstance(dt, bool) or not isinstance(dt, (int, float, np.integer, np.floating)):
            raise TypeError(f"dt must be a number of seconds; got {type(dt).__name__} {dt!r}")
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0:
            raise ValueError(f"dt must be a positive, finite sample interval in seconds; got {dt}")
        t0 = float(t0)
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite; got {t0}")
        in_names = _names("input_names", input_names, u_arr.shape[1], "u")
        out_names = _names("output_names", output_names, y_arr.shape[1], "y")
        all_names = in_names + out_names
        if len(set(all_names)) != len(all_names):
            dup = sorted({n for n in all_names if all_names.count(n) > 1})
            raise ValueError(f"channel names must be distinct; repeated: {dup}")
        unit_map = dict(units or {})
        unknown = sorted(set(unit_map) - set(all_names))
        if unknown:
            raise ValueError(
                f"units has keys {unknown} that are not channels; channels: {list(all_names)}"
            )
        for key, val in unit_map.items():
            if not isinstance(val, str):
                raise TypeError(f"units[{key!r}] must be a string; got {val!r}")
        meta_dict = dict(meta or {})
        try:
            to_json(meta_dict)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"meta must be JSON-serialisable: {exc}") from None
        self.u = u_arr
        self.y = y_arr
        self.dt = dt
        self.t0 = t0
        self.input_names = in_names
        self.output_names = out_names
        self.units = {n: unit_map.get(n, "") for n in all_names}
        self._meta = meta_dict

    # ------------------------------------------------------------------ basics
    @property
    def meta(self) -> dict[str, Any]:
        """A copy of the metadata dictionary (changing it does not change the data)."""
        return json.loads(to_json(self._meta))

    @property
    def n_samples(self) -> int:
        """Number of samples N."""
        return self.u.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of input channels nu."""
        return self.u.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of output channels ny."""
        return self.y.shape[1]

    @property
    def time(self) -> np.ndarray:
        """Time of each sample in seconds: ``t0 + dt * arange(N)``."""
        return self.t0 + self.dt * np.arange(self.n_samples)

    @property
    def duration(self) -> float:
        """Length of the record, N·dt seconds."""
        return self.n_samples * self.dt

    def __len__(self) -> int:
        return self.n_samples

    def __repr__(self) -> str:
        return (
            f"IOData(N={self.n_samples}, dt={self.dt:g} s, t0={self.t0:g} s, "
            f"inputs={list(self.input_names)}, outputs={list(self.output_names)})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, IOData):
            return NotImplemented
        return (
            self.dt == other.dt
            and self.t0 == other.t0
            and self.input_names == other.input_names
            and self.output_names == other.output_names
            and self.units == other.units
            and to_json(self._meta) == to_json(other._meta)
            and np.array_equal(self.u, other.u)
            and np.array_equal(self.y, other.y)
        )

    __hash__ = None  # type: ignore[assignment]

    def replace(self, **changes: Any) -> IOData:
        """A copy with some fields changed (``u``, ``y``, ``dt``, names, units, meta, t0).

        Parameters
        ----------
        **changes
            New values of the constructor's fields, by name: ``u``, ``y``, ``dt``,
            ``input_names``, ``output_names``, ``units``, ``meta``, ``t0``. When names
            change, units of channels no longer named are dropped.

        Returns
        -------
        IOData
            A new, validated IOData; this one is unchanged.

        Raises
        ------
        TypeError
            A name that is not a field.
        """
        fields: dict[str, Any] = {
            "u": self.u,
            "y": self.y,
            "dt": self.dt,
            "input_names": self.input_names,
            "output_names": self.output_names,
            "units": self.units,
            "meta": self._meta,
            "t0": self.t0,
        }
        unknown = sorted(set(changes) - set(fields))
        if unknown:
            raise TypeError(f"replace() got unknown fields {unknown}; valid: {sorted(fields)}")
        fields.update(changes)
        if "input_names" in changes or "output_names" in changes:
            names = set(fields["input_names"]) | set(fields["output_names"])
            fields["units"] = {k: v for k, v in fields["units"].items() if k in names}
        return IOData(**fields)

    # ------------------------------------------------------------- selection
    def __getitem__(self, index: slice) -> IOData:
        """Samples ``index`` (a slice with step 1) as a new IOData with its own t0."""
        if not isinstance(index, slice):
            raise TypeError(
                "IOData is sliced by samples with a slice, e.g. data[100:500]; "
                f"got {type(index).__name__}"
            )
        start, stop, step = index.indices(self.n_samples)
        if step != 1:
            raise ValueError(
                "IOData slices must have step 1: taking every k-th sample aliases; "
                "resample the signals with an anti-aliasing filter instead"
            )
        if stop <= start:
            raise ValueError(f"slice {index} of {self.n_samples} samples is empty")
        return self.replace(
            u=self.u[start:stop], y=self.y[start:stop], t0=self.t0 + start * self.dt
        )

    def time_slice(self, start: float | None = None, stop: float | None = None) -> IOData:
        """Samples with ``start <= t < stop`` (seconds, on the data's own time axis).

        Parameters
        ----------
        start : float, optional
            First time kept, s (default: the first sample).
        stop : float, optional
            Time from which samples are left out, s (default: past the last sample).

        Returns
        -------
        IOData
            The samples in ``[start, stop)``, with ``t0`` their first sample's time.

        Raises
        ------
        ValueError
            The interval holds no sample.
        """
        t = self.time
        i0 = 0 if start is None else int(np.searchsorted(t, start - 1e-9 * self.dt, side="left"))
        i1 = (
            self.n_samples
            if stop is None
            else int(np.searchsorted(t, stop - 1e-9 * self.dt, side="left"))
        )
        if i1 <= i0:
            raise ValueError(
                f"time slice [{start}, {stop}) s holds no samples; data cover "
                f"[{self.t0:g}, {self.t0 + self.duration:g}) s"
            )
        return self[i0:i1]

    def split(self, at: float | int) -> tuple[IOData, IOData]:
        """Split into (first, second) parts, e.g. train and test.

        Parameters
        ----------
        at : float or int
            A float in (0, 1) is the fraction of samples in the first part
            (rounded to the nearest sample); an int is the first sample of the
            second part.

        Returns
        -------
        first : IOData
            The samples before the split.
        second : IOData
            The samples from it on, with its own ``t0``.

        Raises
        ------
        ValueError
            A fraction outside (0, 1), or a split that leaves a part empty.
        TypeError
            ``at`` neither a fraction nor a sample index.
        """
        if isinstance(at, bool):
            raise TypeError(
                "split(at): at must be a fraction in (0, 1) or a sample index, not bool"
            )
        if isinstance(at, (int, np.integer)):
            index = int(at)
        elif isinstance(at, (float, np.floating)):
            if not 0.0 < at < 1.0:
                raise ValueError(f"split(at): a fraction must lie in (0, 1); got {at}")
            index = round(at * self.n_samples)
        else:
            raise TypeError(
                f"split(at): expected a fraction or a sample index; got {type(at).__name__}"
            )
        if not 0 < index < self.n_samples:
            raise ValueError(
                f"split(at={at}) gives index {index}; both parts must be non-empty "
                f"(N = {self.n_samples})"
            )
        return self[:index], self[index:]

    def select(
        self, inputs: Sequence[str] | None = None, outputs: Sequence[str] | None = None
    ) -> IOData:
        """Keep the named input and output channels (all of a kind when None).

        Parameters
        ----------
        inputs : sequence of str or str, optional
            Input channels to keep, in the order given (default: all).
        outputs : sequence of str or str, optional
            Output channels to keep, in the order given (default: all).

        Returns
        -------
        IOData
            The selected channels, with their names and units.

        Raises
        ------
        ValueError
            A name that is not a channel of its kind.
        """

        def pick(kind: str, names: tuple[str, ...], wanted: Sequence[str] | None) -> list[int]:
            if wanted is None:
                return list(range(len(names)))
            if isinstance(wanted, str):
                wanted = [wanted]
            missing = [w for w in wanted if w not in names]
            if missing:
                raise ValueError(f"unknown {kind} channels {missing}; available: {list(names)}")
            return [names.index(w) for w in wanted]

        iu = pick("input", self.input_names, inputs)
        iy = pick("output", self.output_names, outputs)
        return self.replace(
            u=self.u[:, iu],
            y=self.y[:, iy],
            input_names=[self.input_names[i] for i in iu],
            output_names=[self.output_names[i] for i in iy],
        )

    def detrend(
        self, kind: str = "constant", *, return_trend: bool = False, trend: Trend | None = None
    ) -> Any:
        """Remove the mean (``"constant"``) or a least-squares line (``"linear"``) per channel.

        Identification works on deviations from the operating point, as with
        MATLAB's ``detrend``. ``return_trend=True`` returns ``(data, trend)``:
        the :class:`~sysid.trend.Trend` removed, to remove from validation data
        (``other.detrend(trend=trend)`` — the estimation data's offsets, not the
        other data's own) and to put back on predictions (``trend.retrend``).

        Parameters
        ----------
        kind : {"constant", "linear"}, default "constant"
            Remove each channel's mean, or its least-squares straight line.
        return_trend : bool, default False
            Return the removed :class:`~sysid.trend.Trend` as well.
        trend : Trend, optional
            A trend taken from other data, removed instead of this data's own (``kind``
            is then not used).

        Returns
        -------
        IOData or tuple of (IOData, Trend)
            The detrended data (its ``meta["detrend"]`` records the kind), and with
            ``return_trend`` the trend removed.

        Raises
        ------
        ValueError
            ``kind`` neither ``"constant"`` nor ``"linear"``.
        TypeError
            ``trend`` not a Trend.
        """
        from sysid.trend import Trend

        if trend is not None:
            if not isinstance(trend, Trend):
                raise TypeError(f"detrend(trend=...) takes a Trend; got {type(trend).__name__}")
            out = trend.remove(self)
            return (out, trend) if return_trend else out
        if kind not in ("constant", "linear"):
            raise ValueError(f"detrend(kind={kind!r}): kind must be 'constant' or 'linear'")
        meta = self.meta
        meta["detrend"] = kind
        out = self.replace(u=_detrend(self.u, kind), y=_detrend(self.y, kind), meta=meta)
        return (out, Trend.of(self, kind)) if return_trend else out

    # ------------------------------------------------------------------- files
    def save(self, path: str | Path, format: str | None = None) -> Path:
        """Write to ``.npz``, ``.csv`` or ``.mat`` (chosen by suffix or ``format``).

        The file is written to a temporary name and renamed, so a failed write
        never leaves a half-written file. All three formats round-trip bit-exactly.

        Parameters
        ----------
        path : str or Path
            File to write.
        format : {"npz", "csv", "mat"}, optional
            File format; default: the suffix of ``path``.

        Returns
        -------
        Path
            The path written.
        """
        from sysid import fileio

        return fileio.save(self, path, format=format)

    @classmethod
    def load(cls, path: str | Path, format: str | None = None, **options: Any) -> IOData:
        """Read a file written by :meth:`save`, or a foreign CSV/MAT file (:mod:`sysid.fileio`).

        Parameters
        ----------
        path : str or Path
            File to read.
        format : {"npz", "csv", "mat", "parquet"}, optional
            File format; default: the suffix of ``path``.
        **options
            For foreign files (:func:`sysid.fileio.load`): ``inputs`` and ``outputs``
            (column or channel names) and ``dt`` (sample interval, s).

        Returns
        -------
        IOData
            The data read.

        Raises
        ------
        FileNotFoundError
            No such file.
        TypeError
            An option other than ``inputs``, ``outputs`` and ``dt``.
        """
        from sysid import fileio

        return fileio.load(path, format=format, **options)


def as_experiments(data: IOData | Sequence[IOData], arg: str = "data") -> list[IOData]:
    """Normalise one IOData or a sequence of them to a non-empty list of experiments.

    All experiments must agree on the number of inputs and outputs and on dt;
    the error names the first one that does not.

    Parameters
    ----------
    data : IOData or sequence of IOData
        One experiment or several.
    arg : str, default "data"
        The argument's name, used in error messages.

    Returns
    -------
    list of IOData
        The experiments, at least one.

    Raises
    ------
    TypeError
        ``data`` neither an IOData nor a sequence of them.
    ValueError
        An empty sequence, or experiments that disagree on channels or dt.
    """
    if isinstance(data, IOData):
        return [data]
    if isinstance(data, (str, bytes, np.ndarray)) or not isinstance(data, Sequence):
        raise TypeError(
            f"{arg} must be an IOData or a sequence of IOData; got {type(data).__name__}"
        )
    exps = list(data)
    if not exps:
        raise ValueError(f"{arg} is an empty sequence; give at least one experiment")
    for i, e in enumerate(exps):
        if not isinstance(e, IOData):
            raise TypeError(f"{arg}[{i}] must be an IOData; got {type(e).__name__}")
    first = exps[0]
    for i, e in enumerate(exps[1:], start=1):
        if (e.n_inputs, e.n_outputs) != (first.n_inputs, first.n_outputs):
            raise ValueError(
                f"{arg}[{i}] has {e.n_inputs} inputs and {e.n_outputs} outputs but {arg}[0] has "
                f"{first.n_inputs} and {first.n_outputs}"
            )
        if e.dt != first.dt:
            raise ValueError(f"{arg}[{i}] has dt = {e.dt} s but {arg}[0] has dt = {first.dt} s")
    return exps


def _detrend(x: np.ndarray, kind: str) -> np.ndarray:
    """``scipy.signal.detrend`` along time (imported here: scipy.signal is slow to import)."""
    import scipy.signal

    out: np.ndarray = scipy.signal.detrend(x, axis=0, type=kind)
    return out
