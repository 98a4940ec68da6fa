"""Accuracy metrics, per output channel, vectorised.

Each function takes the measured signal ``y`` and the model's ``yhat`` as arrays
of shape ``(N,)`` (returns a float) or ``(N, ny)`` (returns one value per
channel, shape ``(ny,)``).

Which RMSE in dB?
    The seed paper reports "RMSE ... -52.9 dB" without a definition. Two forms
    are in use, and every table of this toolkit states which one it prints:

    * relative (``ref="signal"``, the default): ``20 log10(rms(e) / rms(y))``,
      independent of units and amplitude; -40 dB means the error is 1 % of the
      signal (rms).
    * absolute (``ref=1.0``, or any reference value): ``20 log10(rms(e) / ref)``.
      With ``ref=1`` and y in m/s² this is the form the seed most likely used.

A constant signal (zero variance) makes correlation, fit % and the relative
RMSE undefined: they return NaN with a :class:`~sysid.exceptions.ConstantSignalWarning`.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import ArrayLike

from sysid.exceptions import ConstantSignalWarning

__all__ = [
    "EXACT_DB",
    "METRICS",
    "correlation",
    "fit_percent",
    "rmse",
    "rmse_db",
    "spectral_correlation",
]


#: Errors at or below this (dB relative: an error a millionth of the signal) are numerical, not
#: identification: "exact", and tied with each other. The same fit on another BLAS kernel moved
#: such errors by tens of dB (-197 and -205 dB for one model), and two models 0.01 dB apart at
#: -136 dB are a round-off ranking. The reports' scale, the distortion floor and the bypass
#: network's "nothing to learn" all read it.
EXACT_DB = -120.0


def _pair(y: ArrayLike, yhat: ArrayLike) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate a (measured, predicted) pair; return 2-D arrays and whether input was 1-D."""
    y = np.asarray(y, dtype=np.float64)
    yhat = np.asarray(yhat, dtype=np.float64)
    if y.shape != yhat.shape:
        raise ValueError(
            f"y has shape {y.shape} but yhat has shape {yhat.shape}; they must be equal"
        )
    if y.ndim not in (1, 2):
        raise ValueError(f"y and yhat must be 1-D (N,) or 2-D (N, ny); got shape {y.shape}")
    if y.shape[0] < 2:
        raise ValueError(f"metrics need at least 2 samples; got {y.shape[0]}")
    for name, arr in (("y", y), ("yhat", yhat)):
        bad = ~np.isfinite(arr)
        if bad.any():
            idx = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(f"{name} has a non-finite value at index {idx}")
    one_d = y.ndim == 1
    if one_d:
        y, yhat = y[:, None], yhat[:, None]
    return y, yhat, one_d


def _out(values: np.ndarray, one_d: bool) -> np.ndarray | float:
    return float(values[0]) if one_d else values


def _nan_where_constant(values: np.ndarray, constant: np.ndarray, what: str) -> np.ndarray:
    if constant.any():
        chans = np.flatnonzero(constant).tolist()
        warnings.warn(
            f"{what} is undefined for a constant signal (channels {chans}); returning NaN",
            ConstantSignalWarning,
            stacklevel=3,
        )
        values = np.where(constant, np.nan, values)
    return values


def _rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(x * x, axis=0))


def rmse(y: ArrayLike, yhat: ArrayLike) -> np.ndarray | float:
    """Root-mean-square error ``sqrt(mean((y - yhat)^2))``, in the units of y.

    Parameters
    ----------
    y, yhat : array_like, shape (N,) or (N, ny)
        Measured and predicted outputs, at least 2 samples, finite, of equal shape.

    Returns
    -------
    float or ndarray, shape (ny,)
        RMSE per output channel, in the units of y (m/s² for table accelerations); a
        float for 1-D input.

    Raises
    ------
    ValueError
        Shapes that differ or are not 1-D/2-D, fewer than 2 samples, non-finite values.
    """
    y, yhat, one_d = _pair(y, yhat)
    return _out(_rms(y - yhat), one_d)


def rmse_db(y: ArrayLike, yhat: ArrayLike, ref: str | float = "signal") -> np.ndarray | float:
    """RMSE in decibels (seed Eq. 17), per output channel.

    A perfect prediction gives ``-inf``.

    Parameters
    ----------
    y, yhat : array_like, shape (N,) or (N, ny)
        Measured and predicted outputs.
    ref : "signal" or float
        ``"signal"`` (default): relative form ``20 log10(rms(y - yhat) / rms(y))``.
        A positive number r: absolute form ``20 log10(rms(y - yhat) / r)``; ``r = 1``
        gives ``20 log10(rms(e))`` in dB re 1 unit of y.

    Returns
    -------
    float or ndarray, shape (ny,)
        dB; a float for 1-D input.
    """
    y, yhat, one_d = _pair(y, yhat)
    err = _rms(y - yhat)
    if isinstance(ref, str):
        if ref != "signal":
            raise ValueError(f"rmse_db(ref={ref!r}): ref must be 'signal' or a positive number")
        denom = _rms(y)
        zero = denom == 0.0
        with np.errstate(divide="ignore", invalid="ignore"):
            values = 20.0 * np.log10(err / np.where(zero, 1.0, denom))
        values = _nan_where_constant(values, zero, "relative RMSE (dB) of an all-zero signal")
    else:
        r = float(ref)
        if not np.isfinite(r) or r <= 0:
            raise ValueError(f"rmse_db(ref={ref!r}): a numeric ref must be positive and finite")
        with np.errstate(divide="ignore"):
            values = 20.0 * np.log10(err / r)
    return _out(values, one_d)


def _corr_columns(a: np.ndarray, b: np.ndarray, what: str) -> np.ndarray:
    da = a - a.mean(axis=0)
    db = b - b.mean(axis=0)
    saa = np.sum(da * da, axis=0)
    sbb = np.sum(db * db, axis=0)
    constant = (saa == 0.0) | (sbb == 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.sum(da * db, axis=0) / (np.sqrt(saa) * np.sqrt(sbb))  # no overflow
    return _nan_where_constant(values, constant, what)


def correlation(y: ArrayLike, yhat: ArrayLike) -> np.ndarray | float:
    """Pearson correlation of measured and predicted waveforms, seed Eq. 18.

    Parameters
    ----------
    y, yhat : array_like, shape (N,) or (N, ny)
        Measured and predicted outputs, at least 2 samples, finite, of equal shape.

    Returns
    -------
    float or ndarray, shape (ny,)
        Correlation coefficient in [-1, 1] per output channel (NaN, with a
        :class:`~sysid.exceptions.ConstantSignalWarning`, where a signal is constant); a
        float for 1-D input.
    """
    y, yhat, one_d = _pair(y, yhat)
    return _out(_corr_columns(y, yhat, "correlation"), one_d)


def fit_percent(y: ArrayLike, yhat: ArrayLike) -> np.ndarray | float:
    """Normalised fit ``100 (1 - ||y - yhat|| / ||y - mean(y)||)``, as MATLAB ``compare``.

    100 is a perfect fit; 0 is no better than the mean; it can be negative.

    Parameters
    ----------
    y, yhat : array_like, shape (N,) or (N, ny)
        Measured and predicted outputs, at least 2 samples, finite, of equal shape.

    Returns
    -------
    float or ndarray, shape (ny,)
        Fit in percent per output channel (NaN, with a
        :class:`~sysid.exceptions.ConstantSignalWarning`, where ``y`` is constant); a float
        for 1-D input.
    """
    y, yhat, one_d = _pair(y, yhat)
    dev = np.linalg.norm(y - y.mean(axis=0), axis=0)
    constant = dev == 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        values = 100.0 * (1.0 - np.linalg.norm(y - yhat, axis=0) / np.where(constant, 1.0, dev))
    return _out(_nan_where_constant(values, constant, "fit percent"), one_d)


def spectral_correlation(y: ArrayLike, yhat: ArrayLike) -> np.ndarray | float:
    """Seed Eq. 18 applied to FFT amplitude spectra: the frequency-domain similarity.

    The one-sided amplitude spectra ``|rfft|`` of both signals are correlated
    over the bins 1 .. N/2; the DC bin (the mean) is left out, so an offset
    does not count as spectral likeness.

    Parameters
    ----------
    y, yhat : array_like, shape (N,) or (N, ny)
        Measured and predicted outputs, at least 2 samples, finite, of equal shape.

    Returns
    -------
    float or ndarray, shape (ny,)
        Correlation of the amplitude spectra in [-1, 1] per output channel; a float for
        1-D input.

    Raises
    ------
    ValueError
        Fewer than 4 samples (fewer than 2 non-DC bins).
    """
    y, yhat, one_d = _pair(y, yhat)
    ay = np.abs(np.fft.rfft(y, axis=0))[1:]
    ah = np.abs(np.fft.rfft(yhat, axis=0))[1:]
    if ay.shape[0] < 2:
        raise ValueError("spectral_correlation needs at least 4 samples")
    return _out(_corr_columns(ay, ah, "spectral correlation"), one_d)


#: The metrics every score table reports, by column name.
METRICS = {
    "rmse": rmse,
    "rmse_db": rmse_db,
    "rmse_db_abs": lambda y, yhat: rmse_db(y, yhat, ref=1.0),
    "correlation": correlation,
    "spectral_correlation": spectral_correlation,
    "fit_percent": fit_percent,
}
