"""The data-acquisition chain: an analog anti-aliasing filter before each sampled channel.

Every recorded signal passes a 4th-order Bessel low-pass (−3 dB at 0.4/dt by
default: 40 Hz at dt = 0.01 s) and is then sampled at the data's dt. Bessel,
because its nearly constant group delay (about 8 ms at 40 Hz) keeps the
waveform's shape; 0.4/dt, because it leaves the band below 15 Hz flat within
a fraction of a dB while the images of the reference staircase near 1/dt are
strongly attenuated.

Both plants record the same way: :class:`~plants.dual_table.DualTable`
includes the filter's states in its exact zero-order-hold discretisation;
:class:`~plants.nonlinear.NonlinearDualTable` integrates them at its internal
rate and decimates. That is why the two agree at small amplitude, and why a
study comparing linear and nonlinear data compares plants, not recorders.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ANTIALIAS_FRACTION", "antialias_filter", "append_filters"]

#: −3 dB frequency of the anti-aliasing filter, as a fraction of the sample rate.
ANTIALIAS_FRACTION = 0.4


def antialias_filter(
    dt: float, fraction: float = ANTIALIAS_FRACTION, order: int = 4
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """State space ``(A_f, B_f, C_f)`` (unit DC gain, no feedthrough) of the filter for ``dt``."""
    if not 0.0 < fraction < 0.5:
        raise ValueError(
            f"anti-aliasing cutoff fraction must lie in (0, 0.5) of the sample rate; got {fraction}"
        )
    import scipy.signal  # slow to import: only when a filter is made

    wc = 2 * np.pi * fraction / dt
    b, a = scipy.signal.bessel(order, wc, analog=True, norm="mag")
    A, B, C, D = scipy.signal.tf2ss(b, a)
    if np.any(D):  # pragma: no cover - a strictly proper low-pass has none
        raise RuntimeError("anti-aliasing filter has feedthrough")
    return A, B[:, :1], C[:1]


def append_filters(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Augment ``ẋ = Ax + Bu, y = Cx + Du`` with one anti-aliasing filter per output.

    Returns the augmented ``(A, B, C, D)`` whose outputs are the filtered signals.
    """
    Af, Bf, Cf = antialias_filter(dt)
    nf, ny, nx = Af.shape[0], C.shape[0], A.shape[0]
    n = nx + nf * ny
    A2 = np.zeros((n, n))
    A2[:nx, :nx] = A
    B2 = np.zeros((n, B.shape[1]))
    B2[:nx] = B
    C2 = np.zeros((ny, n))
    for j in range(ny):
        s = slice(nx + j * nf, nx + (j + 1) * nf)
        A2[s, s] = Af
        A2[s, :nx] = Bf @ C[j : j + 1]
        B2[s] = Bf @ D[j : j + 1]
        C2[j, s] = Cf[0]
    return A2, B2, C2, np.zeros((ny, B.shape[1]))
