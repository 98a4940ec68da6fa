"""Excitation diagnostics: can these inputs identify a model with this memory?

A model whose output depends on the last ``memory`` samples of ``nu`` inputs
can be identified only if the input block-Hankel matrix

.. math::

    \\mathcal{U} = \\begin{bmatrix} u(k)^T & u(k-1)^T & \\cdots & u(k-m+1)^T \\end{bmatrix}_{k}

(one row per sample, ``m·nu`` columns) has full column rank: the inputs are
then *persistently exciting* of order ``m`` (Ljung, *System Identification*,
Section 13.2). Two inputs that are copies of each other — ``u_2(k) = g
u_1(k - d)`` — are the commonest way to lose it, and they lose more than rank:
every model fitted on such data learns only the combination ``G_11 + g G_12
q^{-d}`` of the two transfer paths, never the paths themselves, and holds only
for inputs with the same relation, whatever its memory.

:func:`excitation` computes, for one or several experiments:

* the **persistency-of-excitation order** (the largest ``m`` up to
  ``memory`` for which the Hankel matrix has full numerical rank),
* the **singular values** and **condition number** of the Hankel matrix at
  depth ``memory`` (columns scaled to unit norm),
* the inputs that are (nearly) a **delayed, scaled copy** of another input,
  with the delay (samples) and gain, and the inputs that are **silent**
  (all zero).

It costs a QR factorisation of an ``N x (memory·nu)`` matrix and one FFT
cross-correlation per pair of inputs: cheap enough to run in every ``fit``,
which does (:meth:`sysid.estimator.Estimator.fit` keeps the report as
``excitation_`` and raises an :class:`~sysid.exceptions.IdentifiabilityWarning`).

:func:`excited` says *where in frequency* the inputs excited the plant:
every input's Welch power density at least :data:`EXCITED_POWER` (-30 dB)
of its peak. Outside that band a model says nothing the data determined — a
drive-signal iteration does not invert it there (:mod:`sysid.replication`),
and an LTI model with a lightly damped pole there is warned about
(:class:`~sysid.exceptions.OutOfBandPoleWarning`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from sysid.data import IOData, as_experiments

__all__ = [
    "COPY_TOLERANCE",
    "EXCITED_POWER",
    "ExcitationReport",
    "ExcitedBand",
    "InputCopy",
    "excitation",
    "excited",
    "excited_band",
]

#: Relative rms residual below which one input counts as a copy of another.
COPY_TOLERANCE = 0.05
#: Relative singular value below which the Hankel matrix counts as rank-deficient.
RANK_TOLERANCE = 1e-9
#: Largest delay (samples) searched for copies.
MAX_DELAY = 200
#: At most this many samples of each experiment enter the rank test and the delay search
#: (the copy's gain and residual use every sample): a long record costs no more than this.
MAX_SAMPLES = 8192
#: A frequency is excited where every input's power density is at least this share of its peak
#: (-30 dB, :func:`excited`): elsewhere a model trained on the data extrapolates.
EXCITED_POWER = 1e-3
#: Samples per segment of the Welch estimate :func:`excited` reads (fewer in shorter data).
WELCH_SEGMENT = 1024


@dataclass(frozen=True)
class InputCopy:
    """Input ``target`` is input ``source`` delayed by ``delay`` samples and scaled by ``gain``.

    ``residual`` is the rms of ``target - gain · source(k - delay)`` relative
    to the rms of ``target`` (0 for an exact copy).

    Parameters
    ----------
    target : str
        The input that is the copy.
    source : str
        The input it copies.
    delay : int
        Delay, samples: positive when ``target`` lags ``source``, negative when it leads.
    gain : float
        Least-squares gain g of ``target(k) ≈ g · source(k - delay)``.
    residual : float
        Relative rms residual of that relation (0 for an exact copy).
    """

    target: str
    source: str
    delay: int
    gain: float
    residual: float

    def describe(self) -> str:
        """The relation in words: ``ref2 is ref1 delayed by 5 samples (gain 1.00)``.

        Returns
        -------
        str
            The sentence, with the residual in dB unless the copy is exact.
        """
        if self.delay == 0:
            relation = f"{self.target} is the same signal as {self.source}"
        else:
            word = "delayed" if self.delay > 0 else "advanced"
            n = abs(self.delay)
            relation = f"{self.target} is {self.source} {word} by {n} sample{'s' * (n != 1)}"
        nearly = "" if self.residual < 1e-6 else f", residual {20 * np.log10(self.residual):.0f} dB"
        return f"{relation} (gain {self.gain:.2f}{nearly})"


@dataclass(frozen=True)
class ExcitationReport:
    """What the inputs of some experiments can identify (:func:`excitation`).

    Parameters
    ----------
    inputs : tuple of str
        The input channels.
    memory : int
        The model's input memory the report was made for (samples).
    pe_order : int
        Persistency-of-excitation order of the inputs, at most ``memory``.
    singular_values : ndarray
        Of the column-scaled input Hankel matrix at depth ``memory``, descending.
    condition : float
        Their ratio, largest to smallest (inf when rank-deficient).
    copies : tuple of InputCopy
        Inputs that are (nearly) delayed, scaled copies of another.
    silent : tuple of str
        Inputs that are zero throughout.
    """

    inputs: tuple[str, ...]
    memory: int
    pe_order: int
    singular_values: np.ndarray = field(repr=False)
    condition: float
    copies: tuple[InputCopy, ...] = ()
    silent: tuple[str, ...] = ()

    @property
    def identifiable(self) -> bool:
        """True when no input is silent or a copy and the inputs excite the whole memory."""
        return not self.copies and not self.silent and self.pe_order >= self.memory

    def problems(self) -> list[str]:
        """Each finding in words, with what it means for the model.

        Returns
        -------
        list of str
            One sentence per copy and per silent input, or one on a too-low
            persistency-of-excitation order; empty when the inputs can identify the model.
        """
        out = []
        for c in self.copies:
            out.append(
                f"{c.describe()}: the paths from {c.source} and from {c.target} cannot be "
                f"told apart; the model holds only for inputs with that relation"
            )
        for name in self.silent:
            out.append(f"{name} is zero throughout: nothing about its paths can be identified")
        if not self.copies and not self.silent and self.pe_order < self.memory:
            out.append(
                f"the inputs are persistently exciting of order {self.pe_order} only, below the "
                f"model's input memory of {self.memory} samples (input Hankel condition number "
                f"{self.condition:.3g}): some of its input coefficients are not determined"
            )
        return out

    def summary(self) -> str:
        """One line: identifiable, or what is not.

        Returns
        -------
        str
            The line (the :meth:`problems` joined by ``"; "`` when not identifiable).
        """
        if self.identifiable:
            return (
                f"inputs persistently exciting of order >= {self.memory} (input Hankel condition "
                f"number {self.condition:.3g}); no input is a copy of another"
            )
        return "; ".join(self.problems())


def _hankel(u: np.ndarray, depth: int) -> np.ndarray:
    """Rows ``[u(k), u(k-1), ..., u(k-depth+1)]`` for k = depth-1 .. N-1, lag-major."""
    n = u.shape[0]
    return np.hstack([u[depth - 1 - lag : n - lag] for lag in range(depth)])


#: Smallest relative diagonal of the Cholesky factor for which it stands in for QR's R.
CHOLESKY_DIAGONAL = 1e-5


def _triangular_factor(X: np.ndarray) -> np.ndarray:
    """R of ``X = QR`` (up to the signs of its rows), without Q.

    The Cholesky factor of ``XᵀX`` when its diagonal is far above
    :data:`RANK_TOLERANCE` (smallest entry above :data:`CHOLESKY_DIAGONAL` of
    the largest: its round-off, about 1e-8 of the largest, cannot reach the
    rank test), which costs a fraction of a QR of the tall X; the R of a
    Householder QR otherwise.
    """
    if not X.size:
        return np.zeros((0, 0))
    try:
        r = np.linalg.cholesky(X.T @ X).T
        diag = np.abs(np.diag(r))
        if np.all(np.isfinite(r)) and diag.min() > CHOLESKY_DIAGONAL * diag.max():
            return np.asarray(r)
    except np.linalg.LinAlgError:
        pass
    return np.asarray(np.linalg.qr(X, mode="r"))


def _best_copy(
    a: list[np.ndarray], b: list[np.ndarray], max_delay: int
) -> tuple[int, float, float]:
    """(delay d, gain g, residual) of ``b(k) ≈ g a(k - d)`` over the experiments.

    The delay maximises the cross-correlation; the gain is the least-squares
    one at that delay; the residual is relative to ``b`` over the samples
    where ``a(k - d)`` lies inside the experiment.
    """
    lags = np.arange(-max_delay, max_delay + 1)
    corr = np.zeros(lags.size)
    for x_all, y_all in zip(a, b, strict=True):
        x, y = x_all[:MAX_SAMPLES], y_all[:MAX_SAMPLES]
        size = 1 << int(np.ceil(np.log2(2 * x.size)))
        c = np.fft.irfft(np.fft.rfft(y, size) * np.conj(np.fft.rfft(x, size)), size)
        corr += np.concatenate([c[size - max_delay :], c[: max_delay + 1]])  # lags -max..max
    d = int(lags[np.argmax(np.abs(corr))])
    pairs = [
        (x[: x.size - d], y[d:]) if d >= 0 else (x[-d:], y[: y.size + d])
        for x, y in zip(a, b, strict=True)
    ]
    den = sum(float(xs @ xs) for xs, _ in pairs)
    yy = sum(float(ys @ ys) for _, ys in pairs)
    if den <= 0 or yy <= 0:
        return d, 0.0, np.inf
    gain = sum(float(xs @ ys) for xs, ys in pairs) / den
    res = sum(float(np.sum((ys - gain * xs) ** 2)) for xs, ys in pairs)
    return d, gain, float(np.sqrt(res / yy))


def excitation(
    data: IOData | Sequence[IOData], memory: int = 1, *, max_delay: int = MAX_DELAY
) -> ExcitationReport:
    """Diagnose whether the inputs of ``data`` can identify a model with input ``memory``.

    Parameters
    ----------
    data : IOData or sequence of IOData
        One or several experiments (rows never straddle two).
    memory : int
        How many samples of each input the model's output depends on (for
        an ARX model ``nk + nb``; at least 1).
    max_delay : int
        Largest delay, in samples, searched for copies of one input in another.

    Returns
    -------
    ExcitationReport
        The persistency-of-excitation order, singular values and condition number,
        copies and silent inputs.

    Raises
    ------
    ValueError
        ``memory`` not a positive integer.
    """
    experiments = as_experiments(data)
    if isinstance(memory, bool) or not isinstance(memory, (int, np.integer)) or memory < 1:
        raise ValueError(f"memory must be a positive number of samples; got {memory!r}")
    first = experiments[0]
    names, nu = first.input_names, first.n_inputs
    memory = int(memory)
    depth = min(memory, max(1, min(e.n_samples for e in experiments) // 2))
    silent = tuple(
        names[i] for i in range(nu) if not any(np.any(e.u[:, i] != 0) for e in experiments)
    )
    H = np.vstack(
        [_hankel(np.asarray(e.u[:MAX_SAMPLES]), depth) for e in experiments if e.n_samples >= depth]
    )
    norms = np.linalg.norm(H, axis=0)
    scaled = H / np.where(norms > 0, norms, 1.0)
    # one triangular factor R: it has the singular values of the Hankel matrix, and the size
    # of its diagonal says which leading columns are independent (persistency of excitation)
    r = _triangular_factor(scaled)
    sv = np.linalg.svd(r, compute_uv=False) if r.size else np.zeros(0)
    condition = float(sv[0] / sv[-1]) if sv.size and sv[-1] > 0 else np.inf
    diag = np.abs(np.diag(r)) if r.size else np.zeros(0)
    bad = np.flatnonzero(diag <= RANK_TOLERANCE * max(1.0, float(diag.max(initial=0.0))))
    pe_order = depth if bad.size == 0 else int(bad[0]) // nu
    if depth < memory and pe_order == depth:
        pe_order = depth  # the data are too short to say more
    copies = []
    delay = min(max_delay, max(0, min(e.n_samples for e in experiments) // 4))
    for i in range(nu):
        for j in range(i + 1, nu):
            if names[i] in silent or names[j] in silent:
                continue
            a = [np.asarray(e.u[:, i], dtype=float) for e in experiments]
            b = [np.asarray(e.u[:, j], dtype=float) for e in experiments]
            d, gain, res = _best_copy(a, b, delay)
            if res < COPY_TOLERANCE:
                copies.append(InputCopy(names[j], names[i], d, gain, res))
    return ExcitationReport(
        inputs=tuple(names),
        memory=memory,
        pe_order=pe_order,
        singular_values=sv,
        condition=condition,
        copies=tuple(copies),
        silent=silent,
    )


@dataclass(frozen=True)
class ExcitedBand:
    """Where the inputs of some data excited the plant, on the Welch bins (:func:`excited_band`).

    Parameters
    ----------
    freqs : ndarray (F,)
        The Welch frequencies, Hz.
    excited : ndarray of bool (F,)
        Whether every input's power density there is at least
        :data:`EXCITED_POWER` of its peak.
    """

    freqs: np.ndarray
    excited: np.ndarray

    def at(self, freqs_hz: np.ndarray) -> np.ndarray:
        """Whether each of ``freqs_hz`` is excited: the nearest Welch bin's verdict.

        Parameters
        ----------
        freqs_hz : array_like
            Frequencies, Hz.

        Returns
        -------
        ndarray of bool
            One verdict per frequency, the shape of ``freqs_hz``.
        """
        step = self.freqs[1] - self.freqs[0]
        nearest = np.clip(np.round(np.asarray(freqs_hz) / step).astype(int), 0, len(self.freqs) - 1)
        return np.asarray(self.excited[nearest], dtype=bool)

    def bands(self) -> list[tuple[float, float]]:
        """The excited bands, ``(low, high)`` of their Welch bins (Hz).

        Returns
        -------
        list of tuple of (float, float)
            Each run of excited bins as its first and last bin's frequency, Hz, ascending.
        """
        ok = self.excited.astype(np.int8)
        edges = np.flatnonzero(np.diff(np.concatenate([[0], ok, [0]])))
        f = self.freqs
        return [
            (float(f[a]), float(f[b - 1])) for a, b in zip(edges[::2], edges[1::2], strict=True)
        ]


def excited_band(data: IOData | Sequence[IOData]) -> ExcitedBand:
    """Where the inputs of ``data`` excited the plant: every input's Welch power density (averaged
    over the experiments) at least :data:`EXCITED_POWER` of its peak.

    Outside, what a model trained on ``data`` says of the plant is an
    extrapolation (a band-limited noise has nothing above its band). Segments
    of :data:`WELCH_SEGMENT` samples (0.1 Hz apart at dt = 0.01 s), fewer in
    shorter data; data too short to say mark every frequency excited.

    Parameters
    ----------
    data : IOData or sequence of IOData
        One or several experiments (equal dt); their power densities are averaged.

    Returns
    -------
    ExcitedBand
        The Welch frequencies (Hz) and whether each is excited.
    """
    from scipy.signal import welch

    experiments = as_experiments(data)
    dt = experiments[0].dt
    n = min(e.n_samples for e in experiments)
    if n < 2:
        return ExcitedBand(np.array([0.0, 0.5 / dt]), np.ones(2, dtype=bool))
    nperseg = min(WELCH_SEGMENT, n)
    spectra = [welch(np.asarray(e.u, dtype=float), fs=1.0 / dt, nperseg=nperseg, axis=0)
               for e in experiments]  # fmt: skip
    power = np.mean([p for _, p in spectra], axis=0)
    ok = np.all(power >= EXCITED_POWER * power.max(axis=0, keepdims=True), axis=1)
    return ExcitedBand(spectra[0][0], np.asarray(ok, dtype=bool))


def excited(data: IOData | Sequence[IOData], freqs_hz: np.ndarray) -> np.ndarray:
    """Where (F,) the inputs of ``data`` excited the plant at ``freqs_hz`` (:func:`excited_band`).

    Each frequency takes the nearest Welch bin's verdict.

    Parameters
    ----------
    data : IOData or sequence of IOData
        One or several experiments (equal dt); their power densities are averaged.
    freqs_hz : array_like, shape (F,)
        Frequencies, Hz.

    Returns
    -------
    ndarray of bool, shape (F,)
        Whether each frequency is excited.
    """
    return excited_band(data).at(freqs_hz)
