"""The order a sampled system needs, from its Hankel singular values.

The Hankel singular values σ_1 ≥ σ_2 ≥ ... of a stable discrete system are
the singular values of its block Hankel matrix of Markov parameters
``H[i, j] = h(i + j + 1)`` (``h(k) = C A^(k-1) B``, i, j ≥ 0): they measure how
much each state contributes to the map from past inputs to future outputs,
independently of the realisation. A model of order n can reach the system
within about ``2 (σ_(n+1) + σ_(n+2) + ...)`` in the H∞ norm (balanced
truncation), so the number of values above a floor relative to σ_1 is the
order a model needs to reach that floor: :func:`hankel_order`.

:func:`hankel_singular_values` needs only the system's frequency response on
the unit circle, which every linear plant of the toolkit offers
(:meth:`sysid.plant.Plant.true_frequency_response`): the Markov parameters
are its inverse FFT on ``samples`` uniform frequencies (aliased by the terms
beyond ``samples``, which a stable system has long forgotten), and the
Hankel matrix holds ``blocks`` × ``blocks`` of them.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["hankel_order", "hankel_singular_values"]


def hankel_singular_values(
    response: Callable[[np.ndarray], np.ndarray],
    dt: float,
    *,
    samples: int = 16384,
    blocks: int = 120,
) -> np.ndarray:
    """σ_1 ≥ σ_2 ≥ ... of the sampled system whose frequency response is ``response``.

    ``response(freqs_hz)`` returns G(e^{j2πf·dt}) of shape (F, ny, nu);
    ``samples`` uniform frequencies from 0 to the Nyquist frequency give the
    Markov parameters h(0 .. samples-1); the Hankel matrix is ``blocks·ny`` ×
    ``blocks·nu``. Raises ValueError when the impulse response has not died
    out within the samples (a system too lightly damped for them, or unstable).
    """
    if blocks < 1 or samples < 4 * blocks:
        raise ValueError(f"need blocks >= 1 and samples >= 4 * blocks; got {blocks}, {samples}")
    freqs = np.arange(samples // 2 + 1) / (samples * dt)
    G = np.asarray(response(freqs))
    if G.ndim != 3 or G.shape[0] != len(freqs):
        raise ValueError(f"response must return shape (F, ny, nu); got {G.shape}")
    h = np.fft.irfft(G, n=samples, axis=0)  # h[k] = C A^(k-1) B, aliased beyond `samples`
    scale = np.abs(h).max()
    tail = np.abs(h[samples // 2 :]).max()
    if not np.isfinite(scale) or tail > 1e-9 * scale:
        raise ValueError(
            f"the impulse response has not died out within {samples} samples of {dt:g} s "
            f"(its second half is {tail / scale:.1e} of its peak): the Hankel singular values "
            "need more samples, or the system is not stable"
        )
    rows = [np.hstack([h[i + j + 1] for j in range(blocks)]) for i in range(blocks)]
    return np.asarray(np.linalg.svd(np.vstack(rows), compute_uv=False), dtype=float)


def hankel_order(sv: np.ndarray, floor_db: float) -> int:
    """How many Hankel singular values lie above ``floor_db`` (dB relative to σ_1, negative)."""
    sv = np.asarray(sv, dtype=float)
    if not len(sv) or sv[0] <= 0:
        return 0
    return int(np.sum(20 * np.log10(sv / sv[0]) > floor_db))
