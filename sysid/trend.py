"""Offsets and trends of measured data, removed for identification and put back on predictions.

Linear models identify deviations from an operating point. Real records sit
at one — a tank's level at 5 V, a transducer's bias — and a model fitted on
the raw data must spend its parameters (or its poles: an integrator) on the
offset. MATLAB's route is ``detrend`` → ``getTrend`` → ``retrend``; this is
the same:

* ``train, trend = data.detrend(return_trend=True)`` — the data without their
  means (or lines) and the :class:`Trend` that was removed;
* ``test.detrend(trend=trend)`` — the *same* trend removed from other data
  (the estimation data's offsets, not the test data's own, which would hide
  an offset error);
* ``trend.retrend(yhat, test)`` — the output trend put back on a prediction,
  in the units of the raw data.

A linear trend is ``offset + slope · (t − t0)``, with ``t0`` the start of the
data it was estimated on, and is extrapolated to other data by their times.

:func:`level_warnings` is what every fit says about its data's levels
(:meth:`sysid.estimator.Estimator.fit`): a channel whose mean is large
against its variation (:class:`~sysid.exceptions.OffsetWarning`), and an
output that sits at a constant bound for several samples
(:class:`~sysid.exceptions.SaturationWarning`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np

from sysid.exceptions import OffsetWarning, SaturationWarning

if TYPE_CHECKING:  # pragma: no cover
    from sysid.data import IOData

__all__ = ["OFFSET_RATIO", "SATURATION_SAMPLES", "Trend", "level_warnings"]

#: A channel whose |mean| exceeds this many standard deviations has an offset worth removing.
OFFSET_RATIO = 1.0
#: An output at its largest (or smallest) value for this many consecutive samples is saturated.
SATURATION_SAMPLES = 5


@dataclass(frozen=True)
class Trend:
    """The offsets (and slopes) removed from every channel of one experiment.

    Attributes
    ----------
    kind : "constant" or "linear"
    input_names, output_names : tuple of str
    input_offset, output_offset : ndarray (nu,), (ny,)
        The channels' values of the trend at ``t0``.
    input_slope, output_slope : ndarray (nu,), (ny,)
        Units per second (zero for a constant trend).
    t0 : float
        Start time of the data the trend was estimated on, s.
    """

    kind: Literal["constant", "linear"]
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    input_offset: np.ndarray
    output_offset: np.ndarray
    input_slope: np.ndarray
    output_slope: np.ndarray
    t0: float

    @classmethod
    def of(cls, data: IOData, kind: str = "constant") -> Trend:
        """The trend of ``data``: each channel's mean (``constant``) or least-squares line."""
        if kind not in ("constant", "linear"):
            raise ValueError(f"detrend(kind={kind!r}): kind must be 'constant' or 'linear'")
        t = data.time - data.t0
        fits = []
        for x in (np.asarray(data.u), np.asarray(data.y)):
            if kind == "constant" or x.shape[0] < 2:
                fits.append((x.mean(axis=0), np.zeros(x.shape[1])))
            else:
                design = np.column_stack([np.ones_like(t), t])
                coef = np.linalg.lstsq(design, x, rcond=None)[0]
                fits.append((coef[0], coef[1]))
        (u_off, u_slope), (y_off, y_slope) = fits
        return cls("constant" if kind == "constant" else "linear",
                   tuple(data.input_names), tuple(data.output_names), u_off, y_off, u_slope,
                   y_slope, float(data.t0))  # fmt: skip

    def _check(self, data: IOData, where: str) -> None:
        if (tuple(data.input_names), tuple(data.output_names)) != (
            self.input_names,
            self.output_names,
        ):
            raise ValueError(
                f"{where}: the data's channels {list(data.input_names)} → "
                f"{list(data.output_names)} are not the trend's {list(self.input_names)} → "
                f"{list(self.output_names)}"
            )

    def _values(self, data: IOData, offset: np.ndarray, slope: np.ndarray) -> np.ndarray:
        t = (data.time - self.t0)[:, None]
        return np.asarray(offset[None, :] + slope[None, :] * t)

    def remove(self, data: IOData) -> IOData:
        """``data`` with this trend removed from every channel (:meth:`IOData.detrend`)."""
        self._check(data, "detrend(trend=...)")
        meta = {**data.meta, "detrend": f"{self.kind} (given)"}
        return data.replace(
            u=np.asarray(data.u) - self._values(data, self.input_offset, self.input_slope),
            y=np.asarray(data.y) - self._values(data, self.output_offset, self.output_slope),
            meta=meta,
        )

    def retrend(self, prediction: np.ndarray | IOData, data: IOData | None = None) -> np.ndarray:
        """The output trend put back on a prediction (N, ny) of ``data`` (for its times).

        ``prediction`` may be an IOData whose outputs are the prediction (its own
        times are used); its inputs are left out of it — the result is (N, ny).
        """
        from sysid.data import IOData

        if isinstance(prediction, IOData):
            data, values = prediction, np.asarray(prediction.y)
        else:
            if data is None:
                raise TypeError("retrend(prediction, data): give the data the prediction is of")
            values = np.asarray(prediction, dtype=float)
        self._check(data, "retrend")
        if values.shape != (data.n_samples, len(self.output_names)):
            raise ValueError(
                f"retrend: the prediction has shape {values.shape}; the data call for "
                f"{(data.n_samples, len(self.output_names))}"
            )
        return values + self._values(data, self.output_offset, self.output_slope)


def _offset(x: np.ndarray) -> tuple[float, float]:
    mean = float(np.mean(x))
    return mean, float(np.std(x))


def _longest_run(mask: np.ndarray) -> int:
    """The length of the longest run of consecutive True values."""
    if not mask.any():
        return 0
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return int(np.max(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1)))


def _saturated(y: np.ndarray) -> list[tuple[str, float, int]]:
    """(which bound, its value, consecutive samples there) where ``y`` stays at its max or min.

    Only a run of :data:`SATURATION_SAMPLES` consecutive samples counts: a
    quantised sensor visits its extreme values now and then without sitting there.
    """
    out: list[tuple[str, float, int]] = []
    span = float(np.max(y) - np.min(y))
    if span == 0:
        return out
    for which, value in (("largest", float(np.max(y))), ("smallest", float(np.min(y)))):
        run = _longest_run(np.abs(y - value) <= 1e-12 * max(abs(value), span))
        if run >= SATURATION_SAMPLES:
            out.append((which, value, run))
    return out


def level_warnings(experiments: Sequence[IOData], who: str) -> None:
    """Warn of offsets and saturated outputs in the training data of ``who`` (module docstring)."""
    first = experiments[0]
    for role, names in (("input", first.input_names), ("output", first.output_names)):
        for j, name in enumerate(names):
            x = np.concatenate(
                [np.asarray(e.u if role == "input" else e.y)[:, j] for e in experiments]
            )
            mean, std = _offset(x)
            if abs(mean) > OFFSET_RATIO * std and abs(mean) > 0:
                warnings.warn(
                    f"{who}: {role} {name!r} has a mean of {mean:.4g} against a standard "
                    f"deviation of {std:.4g}: an operating point the linear model must explain; "
                    "detrend or estimate an offset (data.detrend(return_trend=True), then "
                    "trend.retrend on the predictions)",
                    OffsetWarning,
                    stacklevel=4,
                )
    for j, name in enumerate(first.output_names):
        y = np.concatenate([np.asarray(e.y)[:, j] for e in experiments])
        for which, value, count in _saturated(y):
            warnings.warn(
                f"{who}: output {name!r} sits at its {which} value {value:.6g} for {count} "
                "consecutive samples: a sensor or actuator at its bound (saturation) is not linear "
                "behaviour; leave those samples out or model the limit",
                SaturationWarning,
                stacklevel=4,
            )
