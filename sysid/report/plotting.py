"""Figures for reports (matplotlib, Agg, PNG), written atomically.

The functions build :class:`matplotlib.figure.Figure` objects directly (no
pyplot state), so they work headless and in worker processes.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from sysid._atomic import atomic_open

if TYPE_CHECKING:  # pragma: no cover
    from sysid.waves import GroundMotion, ResponseSpectrum

__all__ = [
    "bode_magnitude",
    "data_key",
    "save_cached",
    "save_figure",
    "spectrum_figure",
    "time_overlay",
]


def save_figure(fig: Figure, path: str | Path, dpi: int = 110, key: str | None = None) -> Path:
    """Save ``fig`` as PNG at ``path`` atomically (``key`` is stored in the PNG's text)."""
    FigureCanvasAgg(fig)
    meta: dict[str, str | None] = {"Software": None}
    if key is not None:
        meta["sysid-key"] = key
    with atomic_open(path, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi, metadata=meta)
    return Path(path)


@functools.cache
def _drawing_code() -> bytes:
    """A digest of the code that draws the figures: a change to it redraws every figure."""
    here = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for source in (here / "plotting.py", here / "figures.py", here.parent / "plot.py"):
        h.update(source.read_bytes() if source.is_file() else b"")
    return h.digest()


def data_key(*parts: object) -> str:
    """A digest of the arrays and values a figure is drawn from (and the version and the code)."""
    from sysid import __version__

    h = hashlib.sha256(__version__.encode())
    h.update(_drawing_code())
    for part in parts:
        if isinstance(part, np.ndarray):
            h.update(str(part.dtype).encode() + str(part.shape).encode())
            h.update(np.ascontiguousarray(part).tobytes())
        elif isinstance(part, Mapping):
            for k in sorted(part):
                h.update(str(k).encode())
                h.update(data_key(part[k]).encode())
        elif isinstance(part, (tuple, list)):
            h.update(f"{type(part).__name__}{len(part)}".encode())
            h.update(data_key(*part).encode())
        else:
            h.update(repr(part).encode())
    return h.hexdigest()[:24]


def save_cached(build: Callable[[], Figure], path: str | Path, key: str) -> Path:
    """Draw and save ``build()`` unless ``path`` already holds a PNG drawn from the same data.

    Reports rerun from a results store redraw nothing that has not changed;
    drawing is most of a report's time.
    """
    path = Path(path)
    if path.is_file():
        try:
            from PIL import Image

            with Image.open(path) as img:
                if img.text.get("sysid-key") == key:
                    return path
        except Exception:  # an unreadable file is simply redrawn
            pass
    return save_figure(build(), path, key=key)


def time_overlay(
    t: np.ndarray,
    y: np.ndarray,
    yhat: np.ndarray,
    names: Sequence[str],
    *,
    title: str,
    unit: str = "",
    labels: tuple[str, str] = ("Actual", "Predicted"),
) -> Figure:
    """Measured and predicted outputs with their difference, one row per channel."""
    ny = y.shape[1]
    fig = Figure(figsize=(9, 2.6 * ny), layout="constrained")
    axes = fig.subplots(ny, 1, sharex=True, squeeze=False)[:, 0]
    for i, ax in enumerate(axes):
        ax.plot(t, y[:, i], color="0.15", lw=1.0, label=labels[0])
        ax.plot(t, yhat[:, i], color="tab:red", lw=0.9, ls="--", label=labels[1])
        ax.plot(t, y[:, i] - yhat[:, i], color="tab:blue", lw=0.7, label="Error")
        ax.set_ylabel(f"{names[i]}" + (f" [{unit}]" if unit else ""))
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", ncol=3, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig


def bode_magnitude(
    freqs_hz: np.ndarray,
    responses: Mapping[str, np.ndarray],
    input_names: Sequence[str],
    output_names: Sequence[str],
    *,
    title: str,
) -> Figure:
    """Magnitude (dB) of every entry G_ij of several (F, ny, nu) frequency responses."""
    ny, nu = len(output_names), len(input_names)
    fig = Figure(figsize=(4.2 * nu, 3.0 * ny), layout="constrained")
    axes = fig.subplots(ny, nu, sharex=True, squeeze=False)
    styles = ["-", "--", ":", "-."]
    for i in range(ny):
        for j in range(nu):
            ax = axes[i, j]
            for k, (label, resp) in enumerate(responses.items()):
                mag = 20 * np.log10(np.maximum(np.abs(resp[:, i, j]), 1e-300))
                ax.semilogx(freqs_hz, mag, ls=styles[k % len(styles)], lw=1.1, label=label)
            ax.set_title(f"{input_names[j]} → {output_names[i]}", fontsize=9)
            ax.grid(alpha=0.3, which="both")
            if j == 0:
                ax.set_ylabel("magnitude [dB]")
            if i == ny - 1:
                ax.set_xlabel("frequency [Hz]")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle(title)
    return fig


def spectrum_figure(motion: GroundMotion, spectrum: ResponseSpectrum) -> Figure:
    """Acceleration history and 5 %-damped pseudo-acceleration spectrum of a ground motion."""
    fig = Figure(figsize=(9, 6), layout="constrained")
    ax1, ax2 = fig.subplots(2, 1)
    ax1.plot(motion.time, motion.acc / 9.80665, lw=0.7, color="0.2")
    ax1.set_xlabel("time [s]")
    ax1.set_ylabel("acceleration [g]")
    ax1.grid(alpha=0.3)
    ax2.semilogx(spectrum.periods, spectrum.psa_g, color="tab:red")
    ax2.set_xlabel("period [s]")
    ax2.set_ylabel(f"PSA [g], damping {spectrum.damping:.0%}")
    ax2.grid(alpha=0.3, which="both")
    fig.suptitle(f"{motion.name}: PGA {motion.pga_g:.3f} g, dt {motion.dt:g} s")
    return fig
