"""Report figures of a study (matplotlib, Agg): drawing only, from computed arrays.

As python-control keeps ``*_response`` apart from ``*_plot``, these functions
draw what :mod:`sysid.report.figure_plan` read from a results store and
return a :class:`~matplotlib.figure.Figure`; nothing here reads a store or
knows an estimator:

* :func:`overlay_plot` — actual and predicted outputs with the error, one per wave;
* :func:`spectrum_plot` — FFT amplitude spectra of actual and predicted outputs;
* :func:`trajectory_plot` — parameter trajectories of recursive estimators;
* :func:`loss_plot` — training loss curves.

The Bode figures are :func:`sysid.plot.bode_plot`, the toolkit's one Bode
drawing. Colours come from :func:`color_of`: an estimator keeps its colour in
every figure of a report (its place in the study), references are grey.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = [
    "PALETTE",
    "color_of",
    "loss_plot",
    "overlay_plot",
    "ranking_plot",
    "spectrum_plot",
    "trajectory_plot",
]


#: The estimators' colours: ten that hold a contrast of at least 3:1 against white (the WCAG
#: level for graphics; matplotlib's olive, cyan, orange and pink do not), in a fixed order.
PALETTE = (
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b",
    "#b8570b", "#6b6b00", "#00798c", "#c2185b", "#3b3b98",
)  # fmt: skip


def color_of(index: int | None) -> str:
    """The colour of the estimator at ``index`` in its study (None: a reference, grey)."""
    return "tab:gray" if index is None else PALETTE[index % len(PALETTE)]


def _colors(names: Sequence[str], colors: Mapping[str, str] | None) -> list[str]:
    return [(colors or {}).get(n, color_of(k)) for k, n in enumerate(names)]


def overlay_plot(
    t: np.ndarray,
    y: np.ndarray,
    preds: Mapping[str, np.ndarray],
    wave: str,
    names: Sequence[str],
    k0: int = 10,
    colors: Mapping[str, str] | None = None,
    zoom_s: float = 3.0,
    units: Sequence[str] | None = None,
    condition: str = "",
) -> Figure:
    """Actual vs predicted (free-run simulation) per output, with each prediction's error.

    Left: the whole test part of the wave (``wave``: its label). Right:
    ``zoom_s`` seconds around the largest measured value, where the traces can
    be told apart. The legend gives each prediction's fit (100 (1 − ‖y −
    ŷ‖/‖y − ȳ‖), %, over the whole part); ``units`` label the outputs;
    ``condition`` (the training set-up, in words) goes under the title.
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
        unit = units[i] if units is not None and i < len(units) else ""
        axes[i, 0].set_ylabel(f"{names[i]} [{unit}]" if unit else names[i])
        axes[i, 1].set_title(f"zoom: {zoom_s:g} s around the peak", fontsize=8)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time [s]")
    fig.suptitle(
        f"{wave}: test part, free-run simulation against the measured outputs"
        + (f"\n{condition}" if condition else "")
    )
    return fig


def spectrum_plot(
    dt: float,
    y: np.ndarray,
    preds: Mapping[str, np.ndarray],
    wave: str,
    names: Sequence[str],
    k0: int = 10,
    colors: Mapping[str, str] | None = None,
    condition: str = "",
) -> Figure:
    """FFT amplitude spectra of the actual and the predicted outputs (``wave``: its label).

    ``condition`` (the training set-up, in words) goes under the title.
    """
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
    fig.suptitle(
        f"{wave}: amplitude spectra of the test part, measured and free-run simulated"
        + (f"\n{condition}" if condition else "")
    )
    return fig


def trajectory_plot(
    histories: Mapping[str, tuple[np.ndarray, np.ndarray, Sequence[str]]],
    entries: Sequence[str],
    *,
    xlabel: str = "time [s]",
    output: str = "y1",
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
    ax.set_ylabel("training loss (as the estimator records it)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("Training loss curves")
    return fig


def iteration_plot(
    curves: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]],
    colors: Mapping[str, str],
    title: str,
) -> Figure:
    """Median error (dB) against iteration: a panel per protocol, a line per model."""
    fig = Figure(figsize=(4.2 * max(1, len(curves)), 3.6), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(curves)), sharey=True, squeeze=False)[0])
    for ax, (protocol, lines) in zip(axes, curves.items(), strict=False):
        references = 0
        for model, (k, v) in lines.items():
            color = colors.get(model, "tab:gray")
            style = "-"
            if color == "tab:gray":  # a reference: grey, a line style of its own
                style, references = ("--", ":", "-.")[references % 3], references + 1
            ax.plot(k, np.clip(v, -80.0, 20.0), style, marker="o", ms=3, lw=1.0, color=color,
                    label=model)  # fmt: skip
        ax.set_title(f"{protocol} protocol", fontsize=9)
        ax.set_xlabel("iteration")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("error vs target, clean [dB rel]")
    axes[-1].legend(fontsize=6, loc="upper right")
    fig.suptitle(title)
    return fig


def ranking_plot(
    panels: Mapping[str, Mapping[str, Mapping[str, tuple[float, float, float]]]],
    colors: Mapping[str, str],
    title: str,
) -> Figure:
    """Medians with their intervals (dB rel): a panel per plant, a row per model, a marker per
    protocol; off-scale medians drawn at the right edge as ``>``, exact ones at the left."""
    low_edge, high_edge = -60.0, 20.0
    fig = Figure(figsize=(4.0 * max(1, len(panels)), 4.4), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1, max(1, len(panels)), sharey=True, squeeze=False)[0])
    markers = ("o", "s", "^", "D")
    for ax, (plant, protocols) in zip(axes, panels.items(), strict=False):
        models = list(dict.fromkeys(m for rows in protocols.values() for m in rows))
        for k, (protocol, rows) in enumerate(protocols.items()):
            for i, model in enumerate(models):
                if model not in rows:
                    continue
                value, low, high = (np.clip(x, low_edge, high_edge) for x in rows[model])
                y = i + 0.2 * (k - (len(protocols) - 1) / 2)
                off = rows[model][0] > high_edge
                ax.errorbar(
                    value, y, xerr=[[value - low], [high - value]], fmt=">" if off else
                    markers[k % len(markers)], ms=4, lw=1, color=colors.get(model, "tab:gray"),
                    label=protocol if i == 0 else None,
                )  # fmt: skip
        ax.set_yticks(range(len(models)), [m.upper() for m in models], fontsize=7)
        ax.set_xlim(low_edge - 2, high_edge + 2)
        ax.set_xlabel("simulation RMSE, dB rel (clean outputs)")
        ax.set_title(f"{plant} plant", fontsize=9)
        ax.grid(alpha=0.3)
        ax.invert_yaxis()
    axes[0].legend(fontsize=7, title="protocol", title_fontsize=7)
    fig.suptitle(title, fontsize=10)
    return fig
