"""Report figures of a study (matplotlib, Agg, PNG): plotting only, from computed arrays.

As python-control keeps ``*_response`` apart from ``*_plot``, these functions
draw what :func:`sysid.report.page.compute_report` computed from a results
store and return a :class:`~matplotlib.figure.Figure`; nothing here reads a
store or knows an estimator:

* :func:`overlay_plot` — actual and predicted outputs with the error (the
  seed's Figs. 7-15), one per wave;
* :func:`spectrum_plot` — FFT amplitude spectra of actual and predicted outputs;
* :func:`bode_plot` — magnitude of the identified G11 and G12 against the true plant;
* :func:`trajectory_plot` — parameter trajectories of recursive estimators;
* :func:`loss_plot` — training loss curves.

Colours come from :func:`color_of`: an estimator keeps its colour in every
figure of a report (its place in the study), references are grey.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from sysid.waves.paper import wave_label

__all__ = [
    "bode_plot",
    "color_of",
    "loss_plot",
    "overlay_plot",
    "spectrum_plot",
    "trajectory_plot",
]


def color_of(index: int | None) -> str:
    """The colour of the estimator at ``index`` in its study (None: a reference, grey)."""
    return "tab:gray" if index is None else f"C{index % 10}"


def _colors(names: Sequence[str], colors: Mapping[str, str] | None) -> list[str]:
    return [(colors or {}).get(n, f"C{k % 10}") for k, n in enumerate(names)]


def overlay_plot(
    t: np.ndarray,
    y: np.ndarray,
    preds: Mapping[str, np.ndarray],
    wave: str,
    names: Sequence[str],
    k0: int = 10,
    colors: Mapping[str, str] | None = None,
    zoom_s: float = 3.0,
) -> Figure:
    """Actual vs predicted (free-run simulation) per output, with each prediction's error.

    Left: the whole test half. Right: ``zoom_s`` seconds around the largest
    measured value, where the traces can be told apart. The legend gives each
    prediction's fit (100 (1 − ‖y − ŷ‖/‖y − ȳ‖), %, over the whole half).
    """
    from sysid import metrics

    ny = y.shape[1]
    fig = Figure(figsize=(12, 2.8 * ny), layout="constrained")
    axes = fig.subplots(ny, 2, squeeze=False, width_ratios=[2.2, 1])
    s = slice(k0, None)
    palette = _colors(list(preds), colors)
    for i in range(ny):
        peak = k0 + int(np.argmax(np.abs(y[s, i])))
        half = zoom_s / 2
        near = (t >= t[peak] - half) & (t <= t[peak] + half)
        near[:k0] = False
        for ax, keep in ((axes[i, 0], slice(k0, None)), (axes[i, 1], near)):
            ax.plot(t[keep], y[keep, i], color="0.1", lw=1.1, label="Actual Result")
            for color, (name, yhat) in zip(palette, preds.items(), strict=True):
                fit = float(np.atleast_1d(metrics.fit_percent(y[s, i], yhat[s, i]))[0])
                ax.plot(t[keep], yhat[keep, i], color=color, lw=0.8, ls="--",
                        label=f"Forecast: {name} (fit {fit:.1f} %)")  # fmt: skip
                ax.plot(t[keep], y[keep, i] - yhat[keep, i], color=color, lw=0.6, alpha=0.6,
                        label=f"Error: {name}")  # fmt: skip
            ax.grid(alpha=0.3)
        axes[i, 0].axvspan(t[near][0], t[near][-1], color="tab:orange", alpha=0.1)
        axes[i, 0].set_ylabel(f"{names[i]} [m/s²]")
        axes[i, 1].set_title(f"zoom: {zoom_s:g} s around the peak", fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(f"{wave_label(wave)}: test half, free-run simulation")
    return fig


def spectrum_plot(
    dt: float,
    y: np.ndarray,
    preds: Mapping[str, np.ndarray],
    wave: str,
    names: Sequence[str],
    k0: int = 10,
    colors: Mapping[str, str] | None = None,
) -> Figure:
    """FFT amplitude spectra of the actual and the predicted outputs."""
    ny = y.shape[1]
    fig = Figure(figsize=(10, 2.6 * ny), layout="constrained")
    axes = fig.subplots(ny, 1, sharex=True, squeeze=False)[:, 0]
    f = np.fft.rfftfreq(y.shape[0] - k0, dt)
    palette = _colors(list(preds), colors)
    for i, ax in enumerate(axes):
        ax.semilogy(f, np.abs(np.fft.rfft(y[k0:, i])), color="0.1", lw=1.0, label="Actual Result")
        for color, (name, yhat) in zip(palette, preds.items(), strict=True):
            if np.all(np.isfinite(yhat[k0:, i])):
                ax.semilogy(
                    f,
                    np.abs(np.fft.rfft(yhat[k0:, i])),
                    color=color,
                    lw=0.8,
                    ls="--",
                    label=f"Forecast: {name}",
                )
        ax.set_xlim(0, min(25.0, f[-1]))
        ax.set_ylabel(f"|FFT| {names[i]}")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=7)
    axes[-1].set_xlabel("frequency [Hz]")
    fig.suptitle(f"{wave_label(wave)}: amplitude spectra, test half")
    return fig


def bode_plot(
    freqs: np.ndarray,
    true: np.ndarray,
    models: Mapping[str, np.ndarray],
    input_names: Sequence[str] = ("ref1", "ref2"),
    output_names: Sequence[str] = ("acc1", "acc2"),
    *,
    band: tuple[float, float] = (0.1, 15.0),
    title: str = "Identified models vs the sampled plant",
    colors: Mapping[str, str] | None = None,
    measured: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
) -> Figure:
    """Every path Gij, magnitude and phase, of identified models against the true plant.

    One column per input, two rows (magnitude, phase) per output. The
    magnitude axes span the true path's range in the band plus 20 dB below
    and 15 dB above; a model curve that leaves them is clipped at the edge
    and named in the panel's note (*off-axis*), never silently cut.
    ``measured`` — ``(freqs, G, radius)`` of the nonparametric estimate from
    the training data (:mod:`sysid.frequency`) — is drawn as dots with its
    confidence band; where it is NaN (inputs that cannot separate the paths)
    the legend says so.
    """
    ny, nu = true.shape[1], true.shape[2]
    fig = Figure(figsize=(5 * nu, 3.2 * ny * 2), layout="constrained")
    axes = fig.subplots(2 * ny, nu, sharex=True, squeeze=False)
    palette = _colors(list(models), colors)
    inband = (freqs >= band[0]) & (freqs <= band[1])
    for i in range(ny):
        for j in range(nu):
            mag_ax, ph_ax = axes[2 * i, j], axes[2 * i + 1, j]
            t_db = 20 * np.log10(np.maximum(np.abs(true[:, i, j]), 1e-12))
            lo, hi = float(t_db[inband].min()) - 20.0, float(t_db[inband].max()) + 15.0
            mag_ax.semilogx(freqs, t_db, color="k", lw=2, label="true plant")
            ph_ax.semilogx(freqs, np.degrees(np.angle(true[:, i, j])), color="k", lw=2)
            if measured is not None:
                fm, Gm, rm = measured
                keep = (fm > 0) & np.isfinite(Gm[:, i, j])
                if keep.any():
                    mag = np.abs(Gm[keep, i, j])
                    low = np.maximum(mag - rm[keep, i, j], 1e-12)
                    mag_ax.fill_between(
                        fm[keep],
                        20 * np.log10(low),
                        20 * np.log10(mag + rm[keep, i, j]),
                        color="0.8",
                        lw=0,
                    )
                    mag_ax.semilogx(
                        fm[keep],
                        20 * np.log10(mag),
                        ".",
                        ms=3,
                        color="0.3",
                        label="measured (H1, training data, 95 % band)",
                    )
                    ph_ax.semilogx(fm[keep], np.degrees(np.angle(Gm[keep, i, j])), ".", ms=2,
                                   color="0.3")  # fmt: skip
                else:
                    mag_ax.plot(
                        [],
                        [],
                        ".",
                        color="0.3",
                        label="measured: not estimable (inputs singular or silent)",
                    )
            off = []
            for color, (name, G) in zip(palette, models.items(), strict=True):
                g_db = 20 * np.log10(np.maximum(np.abs(G[:, i, j]), 1e-12))
                shown = g_db[inband & np.isfinite(g_db)]
                if shown.size and (shown.max() > hi or shown.min() < lo):
                    off.append(name)
                mag_ax.semilogx(
                    freqs, np.clip(g_db, lo, hi), lw=1, ls="--", color=color, label=name
                )
                ph_ax.semilogx(freqs, np.degrees(np.angle(G[:, i, j])), lw=0.8, ls="--",
                               color=color)  # fmt: skip
            mag_ax.set_ylim(lo, hi)
            ph_ax.set_ylim(-185, 185)
            ph_ax.set_yticks([-180, -90, 0, 90, 180])
            for ax in (mag_ax, ph_ax):
                ax.axvspan(band[0], band[1], color="tab:green", alpha=0.05)
                ax.grid(alpha=0.3, which="both")
            mag_ax.set_title(f"G{i + 1}{j + 1}: {input_names[j]} → {output_names[i]}", fontsize=9)
            if off:
                mag_ax.text(0.01, 0.02, "off-axis (clipped): " + ", ".join(off), fontsize=7,
                            transform=mag_ax.transAxes, color="tab:red")  # fmt: skip
            if j == 0:
                mag_ax.set_ylabel("magnitude [dB]")
                ph_ax.set_ylabel("phase [deg]")
    for j in range(nu):
        axes[-1, j].set_xlabel("frequency [Hz]")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=min(6, len(labels)), fontsize=8)
    fig.suptitle(f"{title}; shaded: the band the waves occupy", fontsize=10)
    return fig


def trajectory_plot(
    histories: Mapping[str, tuple[np.ndarray, np.ndarray, Sequence[str]]],
    entries: Sequence[str],
    *,
    xlabel: str = "time [s]",
    output: str = "acc1",
    colors: Mapping[str, str] | None = None,
) -> Figure:
    """θ(k) of recursive estimators for a few regressor entries of the first output."""
    fig = Figure(figsize=(10, 2.5 * len(entries)), layout="constrained")
    axes = fig.subplots(len(entries), 1, sharex=True, squeeze=False)[:, 0]
    palette = _colors(list(histories), colors)
    for ax, entry in zip(axes, entries, strict=True):
        for color, (name, (t, theta, names)) in zip(palette, histories.items(), strict=True):
            names = list(names)
            if entry in names:
                ax.plot(t, theta[:, names.index(entry), 0], lw=0.9, color=color, label=name)
        ax.set_ylabel(f"θ: {entry}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel(xlabel)
    fig.suptitle(f"Parameter trajectories of the recursive estimators (output {output})")
    return fig


def loss_plot(curves: Mapping[str, np.ndarray]) -> Figure:
    """Training loss per epoch of every estimator that records one."""
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for label, loss in curves.items():
        ax.semilogy(np.arange(loss.size), loss, lw=1, label=label)
    ax.set_xlabel("epoch")
    ax.set_ylabel("training MSE (standardised, seed Eq. 17)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("Training loss curves")
    return fig


# the names these functions had before they followed python-control's *_plot naming
overlay_figure = overlay_plot
spectrum_figure = spectrum_plot
bode_figure = bode_plot
trajectory_figure = trajectory_plot
loss_figure = loss_plot
