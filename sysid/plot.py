"""The plots a System Identification Toolbox user expects: compare, resid, bode, step, pzmap.

As python-control keeps ``*_response`` (computing) apart from ``*_plot``,
each plot here has a function that computes what it draws and returns
arrays — :func:`compare_response`, :func:`resid_response`,
:func:`step_response`, :func:`impulse_response` — and the plot draws them.
Every plot returns a :class:`matplotlib.figure.Figure` (no pyplot state:
headless, in workers); :func:`save` writes PNG, SVG or PDF by suffix,
atomically. One style (:data:`STYLE`) for every figure; the report's
figures (:mod:`sysid.report.figures`) share the Bode drawing.

* :func:`compare` — measured outputs against models, ``fit %`` (MATLAB's
  ``compare``: 100 (1 − ‖y − ŷ‖/‖y − ȳ‖)) in the legend, simulation by
  default or k-step prediction, an optional zoom window;
* :func:`resid` — the residual autocorrelation and the input-residual
  cross-correlation with their 99 % bands (MATLAB ``resid``): a model that
  explains the data leaves white residuals uncorrelated with past inputs;
* :func:`bode` — every path, magnitude and phase; the parameter-covariance
  band where the model has one (``frequency_response_band``), the
  nonparametric estimate from data (:mod:`sysid.frequency`) overlaid;
* :func:`step`, :func:`impulse` — responses of each output to each input;
* :func:`pzmap` — the poles with the unit circle (discrete time).
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sysid import metrics
from sysid.data import IOData

__all__ = [
    "FORMATS",
    "STYLE",
    "bode",
    "compare",
    "compare_response",
    "impulse",
    "impulse_response",
    "pzmap",
    "resid",
    "resid_response",
    "save",
    "step",
    "step_response",
]

#: The file formats :func:`save` writes (by suffix).
FORMATS = ("png", "svg", "pdf")

#: Matplotlib settings every figure here is drawn with.
STYLE: dict[str, Any] = {
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "font.size": 9,
    "legend.fontsize": 8,
    "lines.linewidth": 1.1,
    "figure.dpi": 100,
}


@contextlib.contextmanager
def _style() -> Iterator[None]:
    import matplotlib as mpl

    with mpl.rc_context(STYLE):  # type: ignore[arg-type]
        yield


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def _name(model: Any, names: Sequence[str] | None, k: int) -> str:
    return names[k] if names is not None else repr(model)


def _models(models: Sequence[Any], names: Sequence[str] | None) -> list[tuple[str, Any]]:
    if not models:
        raise TypeError("give at least one fitted model")
    if names is not None and len(names) != len(models):
        raise ValueError(f"names has {len(names)} entries for {len(models)} models")
    return [(_name(m, names, k), m) for k, m in enumerate(models)]


def save(fig: Any, path: str | Path, *, dpi: int = 150) -> Path:
    """Write ``fig`` to ``path`` as PNG, SVG or PDF (by suffix), atomically."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from sysid._atomic import atomic_open

    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"save: {str(path)!r} must end in one of {['.' + f for f in FORMATS]}")
    FigureCanvasAgg(fig)
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=dpi, metadata={"Creator": "shaketable-sysid"})
    return path


# ---------------------------------------------------------------- compare
def compare_response(
    data: IOData, *models: Any, horizon: int | None = None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``{name: (ŷ, fit % per output)}`` of each model on ``data`` (after its initial window).

    ``horizon=None`` is free-run simulation, ``1`` one-step prediction.
    """
    out = {}
    for name, model in _models(models, None):
        yhat = model.predict(data, horizon=horizon)
        k0 = model.n_initial_
        fit = np.atleast_1d(metrics.fit_percent(data.y[k0:], yhat[k0:]))
        out[name] = (yhat, fit)
    return out


def compare(
    data: IOData,
    *models: Any,
    names: Sequence[str] | None = None,
    horizon: int | None = None,
    window: tuple[float, float] | None = None,
) -> Any:
    """Measured outputs of ``data`` against each model's; ``fit %`` in the legend.

    Parameters
    ----------
    data : IOData
        Data the models were *not* fitted on, for an honest comparison.
    *models :
        Fitted estimators.
    names : sequence of str, optional
        Legend names (default: the models' reprs).
    horizon : int, optional
        None: free-run simulation (the default, as MATLAB's ``compare``); k: k-step prediction.
    window : (float, float), optional
        Zoom: only this time span (s) is drawn; the fit is over the whole record.
    """
    labelled = _models(models, names)
    response = compare_response(data, *(m for _, m in labelled), horizon=horizon)
    t = data.time
    keep = np.ones(t.size, bool) if window is None else (t >= window[0]) & (t <= window[1])
    if window is not None and not keep.any():
        raise ValueError(f"compare: window {window} s holds no samples of the data")
    mode = "simulation" if horizon is None else f"{horizon}-step prediction"
    with _style():
        fig = _figure(9, 2.4 * data.n_outputs)
        axes = fig.subplots(data.n_outputs, 1, sharex=True, squeeze=False)[:, 0]
        for i, ax in enumerate(axes):
            ax.plot(t[keep], data.y[keep, i], color="k", lw=1.3, label="measured")
            for k, ((name, _), (yhat, fit)) in enumerate(
                zip(labelled, response.values(), strict=True)
            ):
                ax.plot(t[keep], yhat[keep, i], lw=0.9, ls="--", color=f"C{k % 10}",
                        label=f"{name}: fit {fit[i]:.1f} %")  # fmt: skip
            ax.set_ylabel(data.output_names[i] + _unit(data, data.output_names[i]))
            ax.legend(loc="upper right")
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"Measured and model outputs ({mode}; fit over the whole record)")
    return fig


def _unit(data: IOData, name: str) -> str:
    unit = data.units.get(name)
    return f" [{unit}]" if unit else ""


# ------------------------------------------------------------------ resid
def resid_response(model: Any, data: IOData, max_lag: int = 25) -> dict[str, np.ndarray]:
    """One-step residuals' autocorrelation and input cross-correlation, with the 99 % band.

    Returns ``lags`` (0..max_lag), ``auto`` (lags, ny) — the normalised
    autocorrelation of each output's residual — ``cross_lags`` (−max_lag..max_lag),
    ``cross`` (lags, ny, nu) — the correlation of residual i at t with input j
    at t − lag — and ``bound``: 2.58/√N, the 99 % band of white, uncorrelated
    residuals.
    """
    if isinstance(max_lag, bool) or not isinstance(max_lag, int) or max_lag < 1:
        raise ValueError(f"max_lag must be an integer >= 1; got {max_lag!r}")
    k0 = model.n_initial_
    e = (data.y - model.predict(data, horizon=1))[k0:]
    u = data.u[k0:]
    n = e.shape[0]
    if n <= 2 * max_lag:
        raise ValueError(f"resid: {n} residuals are too few for max_lag = {max_lag}")
    e = e - e.mean(axis=0)
    u = u - u.mean(axis=0)
    se = np.sqrt(np.sum(e**2, axis=0))
    su = np.sqrt(np.sum(u**2, axis=0))
    se[se == 0] = np.inf
    su[su == 0] = np.inf
    lags = np.arange(max_lag + 1)
    auto = np.array([np.sum(e[lag:] * e[: n - lag], axis=0) for lag in lags]) / se**2
    cross_lags = np.arange(-max_lag, max_lag + 1)
    cross = np.empty((cross_lags.size, e.shape[1], u.shape[1]))
    for k, lag in enumerate(cross_lags):
        if lag >= 0:
            prod = e[lag:, :, None] * u[: n - lag, None, :]
        else:
            prod = e[: n + lag, :, None] * u[-lag:, None, :]
        cross[k] = prod.sum(axis=0) / (se[:, None] * su[None, :])
    return {"lags": lags, "auto": auto, "cross_lags": cross_lags, "cross": cross,
            "bound": np.array(2.58 / np.sqrt(n))}  # fmt: skip


def resid(model: Any, data: IOData, max_lag: int = 25) -> Any:
    """Residual tests of ``model`` on ``data`` (MATLAB ``resid``): see :func:`resid_response`."""
    r = resid_response(model, data, max_lag)
    ny, nu = r["auto"].shape[1], r["cross"].shape[2]
    bound = float(r["bound"])
    with _style():
        fig = _figure(3.2 * (nu + 1), 2.2 * ny)
        axes = fig.subplots(ny, nu + 1, squeeze=False)
        for i in range(ny):
            ax = axes[i, 0]
            ax.stem(r["lags"], r["auto"][:, i], basefmt=" ")
            ax.axhspan(-bound, bound, color="tab:blue", alpha=0.12, label="99 % band")
            ax.set_title(f"autocorrelation of e({data.output_names[i]})")
            for j in range(nu):
                ax = axes[i, j + 1]
                ax.stem(r["cross_lags"], r["cross"][:, i, j], basefmt=" ")
                ax.axhspan(-bound, bound, color="tab:blue", alpha=0.12)
                ax.set_title(f"e({data.output_names[i]}) vs {data.input_names[j]}(t − lag)")
        for ax in axes[-1]:
            ax.set_xlabel("lag [samples]")
        axes[0, 0].legend(loc="upper right")
        fig.suptitle(f"One-step residuals of {model!r}: white and uncorrelated inside the bands")
    return fig


# ------------------------------------------------------------------- bode
def bode(
    *models: Any,
    names: Sequence[str] | None = None,
    freqs_hz: np.ndarray | None = None,
    data: IOData | None = None,
    true: np.ndarray | None = None,
    band: tuple[float, float] | None = None,
    level: float = 0.95,
) -> Any:
    """Every path G_ij of ``models``, magnitude and phase.

    Parameters
    ----------
    *models :
        Fitted LTI estimators (``frequency_response(freqs_hz)``).
    freqs_hz : array, optional
        Default: 200 points from 0.01 to the Nyquist frequency of the first model.
    data : IOData, optional
        Overlay the nonparametric (H1) estimate from these data with its band.
    true : array (F, ny, nu), optional
        A known response on ``freqs_hz`` (drawn black).
    band : (float, float), optional
        Shade this band (Hz).
    level : float
        Level of the parameter-covariance band of models that have one
        (``frequency_response_band``, e.g. ARX: drawn shaded in the model's colour).
    """
    labelled = _models(models, names)
    first = labelled[0][1]
    nyq = 0.5 / first.dt_
    freqs = (
        np.logspace(-2, np.log10(0.999 * nyq), 200)
        if freqs_hz is None
        else np.atleast_1d(np.asarray(freqs_hz, float))
    )
    responses = {name: np.asarray(m.frequency_response(freqs)) for name, m in labelled}
    ny, nu = next(iter(responses.values())).shape[1:]
    measured = None
    if data is not None:
        from sysid.frequency import frequency_response_estimate

        est = frequency_response_estimate(data)
        measured = (est.freqs, est.G, est.radius)
    with _style():
        fig = _figure(5 * nu, 3.0 * ny * 2)
        axes = fig.subplots(2 * ny, nu, sharex=True, squeeze=False)
        for i in range(ny):
            for j in range(nu):
                mag, ph = axes[2 * i, j], axes[2 * i + 1, j]
                if true is not None:
                    mag.semilogx(freqs, _db(true[:, i, j]), color="k", lw=2, label="true")
                    ph.semilogx(freqs, np.degrees(np.angle(true[:, i, j])), color="k", lw=2)
                if measured is not None:
                    fm, Gm, rm = measured
                    ok = (fm > 0) & np.isfinite(Gm[:, i, j])
                    mag.fill_between(fm[ok], _db(np.maximum(np.abs(Gm[ok, i, j]) - rm[ok, i, j],
                                     1e-12)), _db(np.abs(Gm[ok, i, j]) + rm[ok, i, j]),
                                     color="0.85", lw=0)  # fmt: skip
                    mag.semilogx(fm[ok], _db(Gm[ok, i, j]), ".", ms=2.5, color="0.3",
                                 label="measured (H1) with its band")  # fmt: skip
                    ph.semilogx(fm[ok], np.degrees(np.angle(Gm[ok, i, j])), ".", ms=2,
                                color="0.3")  # fmt: skip
                for k, (name, model) in enumerate(labelled):
                    G = responses[name]
                    color = f"C{k % 10}"
                    mag.semilogx(freqs, _db(G[:, i, j]), color=color, label=name)
                    ph.semilogx(freqs, np.degrees(np.angle(G[:, i, j])), color=color)
                    band_of = getattr(model, "frequency_response_band", None)
                    if callable(band_of):
                        lo, hi = band_of(freqs, level=level)
                        mag.fill_between(
                            freqs, _db(lo[:, i, j]), _db(hi[:, i, j]), color=color, alpha=0.2,
                            lw=0, label=f"{name}: {level:.0%} band (parameter covariance)",
                        )  # fmt: skip
                if band is not None:
                    for ax in (mag, ph):
                        ax.axvspan(*band, color="tab:green", alpha=0.05)
                ph.set_ylim(-185, 185)
                ph.set_yticks([-180, -90, 0, 90, 180])
                mag.set_title(
                    f"G{i + 1}{j + 1}: {first.input_names_[j]} → {first.output_names_[i]}"
                )
                if j == 0:
                    mag.set_ylabel("magnitude [dB]")
                    ph.set_ylabel("phase [deg]")
        for j in range(nu):
            axes[-1, j].set_xlabel("frequency [Hz]")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=min(4, len(labels)))
        fig.suptitle("Frequency response, every path")
    return fig


def _db(G: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.maximum(np.abs(G), 1e-12))


# ------------------------------------------------------------ step, impulse
def _input_response(model: Any, kind: str, duration: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(t, Y) with Y[:, i, j] the response of output i to a unit step/impulse on input j."""
    model._check_fitted()
    dt = model.dt_
    n = round((duration if duration is not None else 200 * dt) / dt) + model.n_initial_ + 1
    if n > 10_000_000:
        raise ValueError(f"{kind}: {n} samples is too long; choose a shorter duration")
    k0 = model.n_initial_
    Y = np.empty((n - k0, model.n_outputs_, model.n_inputs_))
    for j in range(model.n_inputs_):
        u = np.zeros((n, model.n_inputs_))
        if kind == "step":
            u[k0:, j] = 1.0
        else:
            u[k0, j] = 1.0 / dt  # unit area: the sampled Dirac
        data = IOData(
            u=u,
            y=np.zeros((n, model.n_outputs_)),
            dt=dt,
            input_names=model.input_names_,
            output_names=model.output_names_,
        )
        Y[:, :, j] = model.predict(data, horizon=None)[k0:]
    return np.arange(n - k0) * dt, Y


def step_response(model: Any, duration: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(t, Y)``: the response from rest of each output i to a unit step on input j, Y[:, i, j]."""
    return _input_response(model, "step", duration)


def impulse_response(model: Any, duration: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(t, Y)``: the response to a unit-area impulse (1/dt for one sample) on each input."""
    return _input_response(model, "impulse", duration)


def _input_plot(kind: str, models: Sequence[Any], names: Sequence[str] | None,
                duration: float | None) -> Any:  # fmt: skip
    labelled = _models(models, names)
    first = labelled[0][1]
    curves = {name: _input_response(m, kind, duration) for name, m in labelled}
    ny, nu = first.n_outputs_, first.n_inputs_
    with _style():
        fig = _figure(4.2 * nu, 2.4 * ny)
        axes = fig.subplots(ny, nu, sharex=True, squeeze=False)
        for i in range(ny):
            for j in range(nu):
                for k, (name, (t, Y)) in enumerate(curves.items()):
                    axes[i, j].plot(t, Y[:, i, j], color=f"C{k % 10}", label=name)
                axes[i, j].set_title(f"{first.input_names_[j]} → {first.output_names_[i]}")
        for ax in axes[-1]:
            ax.set_xlabel("time [s]")
        axes[0, 0].legend(loc="best")
        what = "unit step" if kind == "step" else "unit-area impulse"
        fig.suptitle(f"Response from rest to a {what} on each input (simulation)")
    return fig


def step(*models: Any, names: Sequence[str] | None = None, duration: float | None = None) -> Any:
    """Step responses of every path (:func:`step_response`)."""
    return _input_plot("step", models, names, duration)


def impulse(*models: Any, names: Sequence[str] | None = None, duration: float | None = None) -> Any:
    """Impulse responses of every path (:func:`impulse_response`)."""
    return _input_plot("impulse", models, names, duration)


# ------------------------------------------------------------------ pzmap
def pzmap(*models: Any, names: Sequence[str] | None = None) -> Any:
    """The poles of each discrete-time model in the z-plane, with the unit circle.

    A pole outside the circle is an unstable mode; its count is in the legend.
    """
    labelled = _models(models, names)
    with _style():
        fig = _figure(5.2, 5.0)
        ax = fig.subplots()
        theta = np.linspace(0, 2 * np.pi, 400)
        ax.plot(np.cos(theta), np.sin(theta), color="0.5", lw=0.8)
        for k, (name, model) in enumerate(labelled):
            poles = np.asarray(model.poles_)
            outside = int(np.sum(np.abs(poles) > 1))
            ax.plot(poles.real, poles.imag, "x", color=f"C{k % 10}", ms=7,
                    label=f"{name}: {poles.size} poles, {outside} outside")  # fmt: skip
        ax.set_aspect("equal")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.legend(loc="upper left")
        fig.suptitle("Poles (×) in the z-plane; the unit circle is the stability limit")
    return fig
