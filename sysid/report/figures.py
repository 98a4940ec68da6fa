"""Report figures drawn from a results store's artifacts (matplotlib, Agg, PNG).

* time-domain overlays of actual and predicted outputs with the error (the
  seed's Figs. 7-15), one per wave;
* FFT amplitude spectra of actual and predicted outputs, one per wave;
* Bode magnitude of the identified G11 and G12 against the true plant;
* parameter trajectories of the recursive estimators;
* LSTM loss curves.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from sysid.report.tables import wave_label

__all__ = ["bode_figure", "loss_figure", "overlay_figure", "spectrum_figure", "trajectory_figure"]

COLORS = {"lstm": "tab:red", "arx": "tab:blue", "rls": "tab:green", "kalman": "tab:purple",
          "identity": "tab:gray"}  # fmt: skip


def _color(name: str, k: int) -> str:
    return COLORS.get(name, f"C{k}")


def overlay_figure(
    t: np.ndarray,
    y: np.ndarray,
    preds: Mapping[str, np.ndarray],
    wave: str,
    names: Sequence[str],
    k0: int = 10,
) -> Figure:
    """Actual vs predicted (free-run simulation) per table, with each prediction's error."""
    ny = y.shape[1]
    fig = Figure(figsize=(10, 2.8 * ny), layout="constrained")
    axes = fig.subplots(ny, 1, sharex=True, squeeze=False)[:, 0]
    s = slice(k0, None)
    for i, ax in enumerate(axes):
        ax.plot(t[s], y[s, i], color="0.1", lw=1.1, label="Actual Result")
        for k, (name, yhat) in enumerate(preds.items()):
            ax.plot(
                t[s], yhat[s, i], color=_color(name, k), lw=0.8, ls="--", label=f"Forecast: {name}"
            )
            ax.plot(
                t[s],
                y[s, i] - yhat[s, i],
                color=_color(name, k),
                lw=0.6,
                alpha=0.6,
                label=f"Error: {name}",
            )
        ax.set_ylabel(f"{names[i]} [m/s²]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7, ncol=3, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(f"{wave_label(wave)}: test half, free-run simulation")
    return fig


def spectrum_figure(
    dt: float,
    y: np.ndarray,
    preds: Mapping[str, np.ndarray],
    wave: str,
    names: Sequence[str],
    k0: int = 10,
) -> Figure:
    """FFT amplitude spectra of the actual and the predicted outputs."""
    ny = y.shape[1]
    fig = Figure(figsize=(10, 2.6 * ny), layout="constrained")
    axes = fig.subplots(ny, 1, sharex=True, squeeze=False)[:, 0]
    f = np.fft.rfftfreq(y.shape[0] - k0, dt)
    for i, ax in enumerate(axes):
        ax.semilogy(f, np.abs(np.fft.rfft(y[k0:, i])), color="0.1", lw=1.0, label="Actual Result")
        for k, (name, yhat) in enumerate(preds.items()):
            if np.all(np.isfinite(yhat[k0:, i])):
                ax.semilogy(
                    f,
                    np.abs(np.fft.rfft(yhat[k0:, i])),
                    color=_color(name, k),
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


def bode_figure(freqs: np.ndarray, true: np.ndarray, models: Mapping[str, np.ndarray]) -> Figure:
    """|G11| and |G12| of identified models against the true sampled plant."""
    fig = Figure(figsize=(10, 4), layout="constrained")
    axes = fig.subplots(1, 2, sharex=True)
    for j, (ax, title) in enumerate(
        zip(axes, ("G11: ref1 → acc1", "G12: ref2 → acc1"), strict=True)
    ):
        ax.semilogx(
            freqs, 20 * np.log10(np.abs(true[:, 0, j])), color="k", lw=2, label="true plant"
        )
        for k, (name, G) in enumerate(models.items()):
            ax.semilogx(
                freqs,
                20 * np.log10(np.maximum(np.abs(G[:, 0, j]), 1e-12)),
                lw=1,
                ls="--",
                color=_color(name, k),
                label=name,
            )
        ax.axvspan(0.1, 15.0, color="tab:green", alpha=0.05)
        ax.set_title(title)
        ax.set_xlabel("frequency [Hz]")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("magnitude [dB]")
    axes[0].set_ylim(-15, 10)
    axes[1].set_ylim(-80, 0)
    axes[0].legend(fontsize=8)
    fig.suptitle(
        "Identified models (seed protocol, linear plant) vs the sampled plant; "
        "shaded: the band the waves occupy"
    )
    return fig


def trajectory_figure(
    histories: Mapping[str, tuple[np.ndarray, np.ndarray, Sequence[str]]],
    entries: Sequence[str] = ("-acc1(k-1)", "-acc1(k-2)", "ref1(k-1)"),
) -> Figure:
    """θ(k) of the recursive estimators for a few regressor entries (output acc1)."""
    fig = Figure(figsize=(10, 2.5 * len(entries)), layout="constrained")
    axes = fig.subplots(len(entries), 1, sharex=True, squeeze=False)[:, 0]
    for ax, entry in zip(axes, entries, strict=True):
        for k, (name, (t, theta, names)) in enumerate(histories.items()):
            names = list(names)
            if entry in names:
                ax.plot(
                    t, theta[:, names.index(entry), 0], lw=0.9, color=_color(name, k), label=name
                )
        ax.set_ylabel(f"θ: {entry}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s] (training half of El Centro)")
    fig.suptitle("Parameter trajectories of the recursive estimators (output acc1)")
    return fig


def loss_figure(curves: Mapping[str, np.ndarray]) -> Figure:
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for label, loss in curves.items():
        ax.semilogy(np.arange(loss.size), loss, lw=1, label=label)
    ax.set_xlabel("epoch")
    ax.set_ylabel("training MSE (standardised, seed Eq. 17)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("LSTM loss curves")
    return fig
