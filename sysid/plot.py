"""The plots a System Identification Toolbox user expects: compare, resid, bode, step, pzmap.

As python-control keeps ``*_response`` (computing) apart from ``*_plot``,
each plot here has a function that computes what it draws and returns
arrays — :func:`compare_response`, :func:`resid_response`,
:func:`step_response`, :func:`impulse_response` — and the plot draws them.
Every plot returns a :class:`matplotlib.figure.Figure` (no pyplot state:
headless, in workers); :func:`save` writes PNG, SVG or PDF by suffix,
atomically — the one save helper of the toolkit, the reports' too. One style
(:data:`STYLE`) for every figure here, and one Bode drawing,
:func:`bode_plot`, which :func:`bode` and the study reports use.

* :func:`compare` — measured outputs against models, ``fit %`` (MATLAB's
  ``compare``: 100 (1 − ‖y − ŷ‖/‖y − ȳ‖)) in the legend, simulation by
  default or k-step prediction, an optional zoom window;
* :func:`resid` — the residual autocorrelation and the input-residual
  cross-correlation with their 99 % bands (MATLAB ``resid``): a model that
  explains the data leaves white residuals uncorrelated with past inputs;
* :func:`bode` — every path, magnitude and phase; the parameter-covariance
  band where the model has one (``frequency_response_band``), the
  nonparametric estimate from data (:mod:`sysid.frequency`) overlaid
  (:func:`bode_plot` draws computed responses);
* :func:`step`, :func:`impulse` — responses of each output to each input;
* :func:`pzmap` — the poles with the unit circle (discrete time);
* :func:`response_spectrum_plot` — a record and its response spectrum.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from sysid import metrics
from sysid.data import IOData

__all__ = [
    "FORMATS",
    "STYLE",
    "bode",
    "bode_plot",
    "compare",
    "compare_response",
    "figure_format",
    "impulse",
    "impulse_response",
    "pzmap",
    "resid",
    "resid_response",
    "response_spectrum_plot",
    "save",
    "stabilisation_plot",
    "step",
    "step_response",
    "transmission_zeros",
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


class _ModelView:
    """A fitted model (:class:`~sysid.models.LinearModel`) seen as the plots see an estimator."""

    def __init__(self, model: Any) -> None:
        self.model_ = model
        self.dt_ = model.dt
        self.n_initial_ = model.n_initial
        self.n_inputs_, self.n_outputs_ = model.n_inputs, model.n_outputs
        self.input_names_, self.output_names_ = model.input_names, model.output_names

    def __repr__(self) -> str:
        structure = getattr(self.model_, "structure", None)
        states = self.model_.to_state_space().n_states
        return f"{type(self.model_).__name__}({structure or f'{states} states'})"

    def _check_fitted(self) -> None:
        """A model is always fitted."""

    def predict(self, data: IOData, horizon: int | None = None) -> np.ndarray:
        return np.asarray(self.model_.predict(data, horizon))

    def frequency_response(self, freqs_hz: np.ndarray) -> np.ndarray:
        return np.asarray(self.model_.frequency_response(freqs_hz))

    @property
    def poles_(self) -> np.ndarray:
        return np.asarray(self.model_.poles())


def _view(model: Any) -> Any:
    """An estimator as it is; a fitted model (``sysid.models``) through :class:`_ModelView`."""
    from sysid.models.base import LinearModel

    return _ModelView(model) if isinstance(model, LinearModel) else model


def _models(models: Sequence[Any], names: Sequence[str] | None) -> list[tuple[str, Any]]:
    """``(name, model)`` of each fitted estimator or model (``sysid.models``) to draw."""
    if not models:
        raise TypeError("give at least one fitted model")
    if names is not None and len(names) != len(models):
        raise ValueError(f"names has {len(names)} entries for {len(models)} models")
    views = [_view(m) for m in models]
    return [(_name(m, names, k), m) for k, m in enumerate(views)]


def figure_format(path: str | Path) -> str:
    """The format a figure is written in at ``path`` (its suffix); another suffix is a one-line
    error, before anything is drawn."""
    fmt = Path(path).suffix.lower().lstrip(".")
    if fmt not in FORMATS:
        raise ValueError(f"{str(path)!r}: a figure file must end in one of "
                         f"{['.' + f for f in FORMATS]}")  # fmt: skip
    return fmt


def save(fig: Any, path: str | Path, *, dpi: int = 150, key: str | None = None) -> Path:
    """Write ``fig`` to ``path`` as PNG, SVG or PDF (by suffix), atomically.

    ``key`` (PNG only) is kept in the file's text chunk ``sysid-key``: a report
    reads it to know a figure drawn from the same data is already there.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from sysid._atomic import atomic_open

    path = Path(path)
    fmt = figure_format(path)
    FigureCanvasAgg(fig)
    meta: dict[str, str | None] = (
        {"Software": None, **({"sysid-key": key} if key is not None else {})}
        if fmt == "png"
        else {"Creator": "shaketable-sysid"}
    )
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format=fmt, dpi=dpi, metadata=meta)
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
    model = _view(model)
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


def _described(model: Any) -> str:
    """The model with its orders: ``ARX(na=4, nb=4, nk=1)``, or its name and chosen orders."""
    name = type(model).__name__
    orders = getattr(model, "orders_", None)
    if isinstance(orders, dict) and orders:
        shown = ", ".join(f"{k}={np.asarray(v).tolist()}" for k, v in orders.items())
        return f"{name}({shown})"
    return repr(model)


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
        fig.suptitle(
            f"One-step residuals of {_described(model)}: a residual is consistent with white "
            "noise uncorrelated with the inputs, at 99 %, where its bars stay inside the band"
        )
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
    """Every path G_ij of ``models``, magnitude and phase (drawn by :func:`bode_plot`).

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
    bands = {}
    for name, model in labelled:
        band_of = getattr(model, "frequency_response_band", None)
        if callable(band_of):
            bands[name] = band_of(freqs, level=level)
    measured = None
    if data is not None:
        from sysid.frequency import frequency_response_estimate

        est = frequency_response_estimate(data)
        measured = (est.freqs, est.G, est.radius)
    return bode_plot(
        freqs, responses, true=true, measured=measured, bands=bands, level=level,
        input_names=first.input_names_, output_names=first.output_names_, band=band,
        linestyle="-",
    )  # fmt: skip


def _bode_path(
    mag: Any, ph: Any, freqs: np.ndarray, G: np.ndarray, *, color: str, label: str,
    linestyle: str, limits: tuple[float, float] | None,
) -> bool:  # fmt: skip
    """One model's curve on one path; True when it leaves the magnitude ``limits``."""
    g_db = _db(G)
    off = False
    if limits is not None:
        shown = g_db[np.isfinite(g_db)]
        off = bool(shown.size and (shown.max() > limits[1] or shown.min() < limits[0]))
        g_db = np.clip(g_db, *limits)
    mag.semilogx(freqs, g_db, lw=1, ls=linestyle, color=color, label=label)
    ph.semilogx(freqs, _phase_deg(G), lw=0.8, ls=linestyle, color=color)
    return off


def _bode_measured(mag: Any, ph: Any, measured: tuple[np.ndarray, ...], i: int, j: int) -> None:
    """The nonparametric estimate on one path: dots with their confidence band."""
    fm, Gm, rm = measured
    ok = (fm > 0) & np.isfinite(Gm[:, i, j])
    if not ok.any():
        mag.plot([], [], ".", color="0.3",
                 label="measured: not estimable (inputs singular or silent)")  # fmt: skip
        return
    size = np.abs(Gm[ok, i, j])
    mag.fill_between(fm[ok], _db(np.maximum(size - rm[ok, i, j], 1e-12)),
                     _db(size + rm[ok, i, j]), color="0.82", lw=0)  # fmt: skip
    mag.semilogx(fm[ok], _db(size), ".", ms=3, color="0.3",
                 label="measured (H1) with its 95 % band")  # fmt: skip
    ph.semilogx(fm[ok], _phase_deg(Gm[ok, i, j]), ".", ms=2, color="0.3")


@dataclasses.dataclass(frozen=True)
class _BodeStyle:
    palette: Mapping[str, str]
    linestyle: str
    clip: bool
    band: tuple[float, float] | None
    level: float


def _bode_panel(
    mag: Any, ph: Any, freqs: np.ndarray, i: int, j: int, responses: Mapping[str, np.ndarray],
    true: np.ndarray | None, measured: tuple[np.ndarray, np.ndarray, np.ndarray] | None,
    bands: Mapping[str, tuple[np.ndarray, np.ndarray]], style: _BodeStyle,
) -> None:  # fmt: skip
    """Path G_ij: the true response, the measured estimate, every model and its band."""
    limits = None
    if true is not None:
        t_db = _db(true[:, i, j])
        if style.clip:
            b = style.band or (freqs.min(), freqs.max())
            inband = (freqs >= b[0]) & (freqs <= b[1])
            limits = (float(t_db[inband].min()) - 20.0, float(t_db[inband].max()) + 15.0)
        mag.semilogx(freqs, t_db, color="k", lw=2, label="true plant")
        ph.semilogx(freqs, _phase_deg(true[:, i, j]), color="k", lw=2)
    if measured is not None:
        _bode_measured(mag, ph, measured, i, j)
    off = [
        name for name, G in responses.items()
        if _bode_path(mag, ph, freqs, G[:, i, j], color=style.palette[name], label=name,
                      linestyle=style.linestyle, limits=limits)
    ]  # fmt: skip
    for name, (lo, hi) in bands.items():
        label = f"{name}: {style.level:.0%} band (parameter covariance)"
        mag.fill_between(freqs, _db(lo[:, i, j]), _db(hi[:, i, j]), lw=0, alpha=0.2,
                         color=style.palette.get(name, "0.5"), label=label)  # fmt: skip
    if limits is not None:
        mag.set_ylim(*limits)
    if off:
        mag.text(0.01, 0.02, "off-axis (clipped): " + ", ".join(off), fontsize=7,
                 transform=mag.transAxes, color="tab:red")  # fmt: skip
    if style.band is not None:
        for ax in (mag, ph):
            ax.axvspan(*style.band, color="tab:green", alpha=0.05)
    _phase_axis(ph)


def _phase_axis(ax: Any) -> None:
    """The phase axis scaled to the unwrapped phases drawn, ticks at multiples of 45 or 90°."""
    from matplotlib.ticker import MaxNLocator

    ax.relim()
    ax.autoscale_view(scalex=False)
    ax.yaxis.set_major_locator(MaxNLocator(nbins=6, steps=[1, 1.8, 3.6, 4.5, 9, 10]))


def bode_plot(
    freqs: np.ndarray,
    responses: Mapping[str, np.ndarray],
    *,
    true: np.ndarray | None = None,
    measured: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    bands: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    level: float = 0.95,
    input_names: Sequence[str] | None = None,
    output_names: Sequence[str] | None = None,
    band: tuple[float, float] | None = None,
    clip: bool = False,
    colors: Mapping[str, str] | None = None,
    linestyle: str = "--",
    title: str = "Frequency response, every path",
) -> Any:
    """The toolkit's Bode drawing: every path G_ij of computed responses, magnitude and phase.

    One column per input, two rows (magnitude, phase) per output.
    ``responses`` maps a name to an (F, ny, nu) response on ``freqs`` (Hz);
    ``true`` is drawn black, ``measured`` — ``(freqs, G, radius)`` of a
    nonparametric estimate — as dots with their confidence band (where it is
    NaN, inputs that cannot separate the paths, the legend says so);
    ``bands`` — ``(lower, upper)`` magnitudes per name, at ``level`` — shaded in
    the model's colour; ``band`` (Hz) is shaded green. With ``clip`` the
    magnitude axes span the true path's range in ``band`` plus 20 dB below and
    15 dB above, and a curve that leaves them is clipped at the edge and named
    in the panel (*off-axis*), never silently cut.
    """
    first = next(iter(responses.values())) if responses else true
    if first is None:
        raise TypeError("bode_plot: give at least one response (or true=)")
    ny, nu = first.shape[1:]
    inputs = list(input_names) if input_names is not None else [f"u{j + 1}" for j in range(nu)]
    outputs = list(output_names) if output_names is not None else [f"y{i + 1}" for i in range(ny)]
    palette = {n: (colors or {}).get(n, f"C{k % 10}") for k, n in enumerate(responses)}
    style = _BodeStyle(palette, linestyle, clip, band, level)
    with _style():
        fig = _figure(5 * nu, 3.0 * ny * 2)
        axes = fig.subplots(2 * ny, nu, sharex=True, squeeze=False)
        for i in range(ny):
            for j in range(nu):
                mag, ph = axes[2 * i, j], axes[2 * i + 1, j]
                _bode_panel(mag, ph, freqs, i, j, responses, true, measured, bands or {}, style)
                mag.set_title(f"G{i + 1}{j + 1}: {inputs[j]} → {outputs[i]}")
                if j == 0:
                    mag.set_ylabel("magnitude [dB]")
                    ph.set_ylabel("phase [deg]")
        for j in range(nu):
            axes[-1, j].set_xlabel("frequency [Hz]")
        handles, labels = axes[0, 0].get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=min(6, max(1, len(labels))))
        fig.suptitle(title)
    return fig


def _phase_deg(G: np.ndarray) -> np.ndarray:
    """The phase in degrees, unwrapped along frequency (as MATLAB's bode draws it): a lag that
    grows past -180 degrees goes on down instead of jumping back to +180."""
    G = np.asarray(G)
    finite = np.isfinite(G)
    out = np.full(G.shape, np.nan)
    if finite.any():
        out[finite] = np.degrees(np.unwrap(np.angle(G[finite])))
    return out


def _db(G: np.ndarray) -> np.ndarray:
    return 20 * np.log10(np.maximum(np.abs(G), 1e-12))


# ------------------------------------------------------------ step, impulse
def _input_response(model: Any, kind: str, duration: float | None) -> tuple[np.ndarray, np.ndarray]:
    """(t, Y) with Y[:, i, j] the response of output i to a unit step/impulse on input j."""
    model = _view(model)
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
def transmission_zeros(model: Any) -> np.ndarray | None:
    """The transmission zeros of a fitted square LTI model (None: not square, or no realisation).

    Of its model's realisation (:func:`sysid.models.base.transmission_zeros`): a
    :class:`~sysid.models.LinearModel`, an estimator's ``model_``, or an object
    with the state-space matrices ``A_``, ``B_``, ``C_``, ``D_``.
    """
    from sysid.models.base import LinearModel
    from sysid.models.base import transmission_zeros as zeros_of

    linear = model if isinstance(model, LinearModel) else getattr(model, "model_", None)
    if isinstance(linear, LinearModel):
        ss = linear.to_state_space()
        return zeros_of(ss.A, ss.B, ss.C, ss.D)
    if all(hasattr(model, k) for k in ("A_", "B_", "C_", "D_")):
        A, B, C, D = (np.asarray(getattr(model, k), dtype=float) for k in ("A_", "B_", "C_", "D_"))
        if A.ndim == 2:
            return zeros_of(A, B, C, D)
    return None


def pzmap(*models: Any, names: Sequence[str] | None = None) -> Any:
    """The poles (×) and transmission zeros (○) of each discrete-time model in the z-plane.

    A pole outside the unit circle is an unstable mode, a zero outside it a
    non-minimum-phase one; both counts are in the legend
    (:func:`transmission_zeros`; a non-square model's zeros are not drawn).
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
            zeros = transmission_zeros(model)
            label = f"{name}: {poles.size} poles, {outside} outside"
            if zeros is not None:
                label += f"; {zeros.size} zeros, {int(np.sum(np.abs(zeros) > 1))} outside"
                ax.plot(zeros.real, zeros.imag, "o", mfc="none", color=f"C{k % 10}", ms=7)
            ax.plot(poles.real, poles.imag, "x", color=f"C{k % 10}", ms=7, label=label)
        ax.set_aspect("equal")
        ax.set_xlabel("Re z")
        ax.set_ylabel("Im z")
        ax.legend(loc="upper left")
        fig.suptitle(
            "Poles (×) and zeros (○) in the z-plane; the unit circle is the stability limit"
        )
    return fig


# ------------------------------------------------------ stabilisation diagram
def stabilisation_plot(diagram: Any, reference: Sequence[Any] = ()) -> Any:
    """A stabilisation diagram (:func:`sysid.stabilisation.stabilisation_diagram`), order vs f.

    Stable poles (frequency, damping and shape kept from the last order) are
    filled circles, frequency-stable ones open circles, new ones dots; the
    modes the stated rule keeps (:meth:`~sysid.stabilisation.StabilisationDiagram.physical_modes`)
    are dashed lines, ``reference`` modes (the true ones) dotted.

    Parameters
    ----------
    diagram : StabilisationDiagram
        The computed diagram.
    reference : sequence of Mode, optional
        Modes to mark (a plant's ``true_modes``).

    Returns
    -------
    matplotlib.figure.Figure
    """
    marks = {"stable": ("o", "C0", "stable (f, ζ, MAC)"), "frequency": ("o", "none", "stable in f"),
             "new": (".", "0.5", "new")}  # fmt: skip
    with _style():
        fig = _figure(7.5, 4.5)
        ax = fig.subplots()
        for status, (marker, face, label) in marks.items():
            pts = [(m.frequency_hz, n) for n, row, st in
                   zip(diagram.orders, diagram.modes, diagram.status, strict=True)
                   for m, s in zip(row, st, strict=True) if s == status]  # fmt: skip
            if pts:
                f, n = zip(*pts, strict=True)
                ax.plot(f, n, marker, mfc=face, mec="C0" if face != "0.5" else "0.5",
                        ls="none", label=label)  # fmt: skip
        for k, m in enumerate(diagram.physical_modes()):
            ax.axvline(m.frequency_hz, color="C1", ls="--", lw=0.9,
                       label="kept by the rule" if k == 0 else None)  # fmt: skip
        for k, m in enumerate(reference):
            ax.axvline(m.frequency_hz, color="k", ls=":", lw=0.9,
                       label="true modes" if k == 0 else None)  # fmt: skip
        lo, hi = diagram.band_hz
        ax.set_xlim(lo - 0.02 * (hi - lo), hi + 0.02 * (hi - lo))
        ax.set_xlabel("natural frequency (Hz)")
        ax.set_ylabel("model order")
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
        fig.suptitle("Stabilisation diagram: the modes that stay as the order grows")
    return fig


# --------------------------------------------------------- response spectrum
def response_spectrum_plot(motion: Any, spectrum: Any) -> Any:
    """A ground motion's acceleration history and its pseudo-acceleration response spectrum.

    ``motion`` is a :class:`~sysid.waves.GroundMotion`, ``spectrum`` its
    :class:`~sysid.waves.ResponseSpectrum` (:meth:`GroundMotion.response_spectrum`).
    """
    with _style():
        fig = _figure(9, 6)
        ax1, ax2 = fig.subplots(2, 1)
        ax1.plot(motion.time, motion.acc / 9.80665, lw=0.7, color="0.2")
        ax1.set_xlabel("time [s]")
        ax1.set_ylabel("acceleration [g]")
        ax2.semilogx(spectrum.periods, spectrum.psa_g, color="tab:red")
        ax2.set_xlabel("period [s]")
        ax2.set_ylabel(f"PSA [g], damping {spectrum.damping:.0%}")
        fig.suptitle(f"{motion.name}: PGA {motion.pga_g:.3f} g, dt {motion.dt:g} s")
    return fig
