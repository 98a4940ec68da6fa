"""The modes of an identified linear model: natural frequencies, damping ratios, mode shapes.

What a structural lab reads from a table test with a specimen on it. A fitted
model's realisation ``x(t+1) = A x(t) + ...``, ``y = C x + ...``
(:meth:`sysid.models.LinearModel.to_state_space`) has eigenvalues z (the
discrete poles) and right eigenvectors v. Each complex pair is one mode: its
continuous-time equivalent ``s = ln(z) / dt`` gives the natural frequency
``|s| / 2π`` (Hz) and the damping ratio ``-Re(s) / |s|``; its shape at the
measured outputs is ``C v``, scaled so that its largest entry is 1 (real and
positive). Real poles (a first-order lag, an integrator, the delays'
poles at the origin) and poles on the negative real axis have no oscillation
and are not modes. The modal assurance criterion
``MAC(a, b) = |aᴴb|² / ((aᴴa)(bᴴb))`` compares two shapes (1: the same
shape, 0: orthogonal).

Which of a model's modes are the structure's, and which the fit's own, is a
rule of its own (the excited band, a damping limit and the stabilisation
diagram over orders: :mod:`sysid.stabilisation`); :func:`modes` gives them
all, by frequency, and :func:`structural_modes` those within a band, stable
and below a damping limit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sysid.models.base import LinearModel

__all__ = [
    "Mode",
    "ModeRecovery",
    "bootstrap_modes",
    "checked_band",
    "mac",
    "mac_matrix",
    "match_modes",
    "mode_recovery",
    "modes",
    "structural_modes",
]


@dataclass(frozen=True)
class Mode:
    """One mode of a model (module docstring).

    Parameters
    ----------
    frequency_hz : float
        Natural frequency ``|ln z| / (2π dt)``, Hz.
    damping : float
        Damping ratio ``-Re(ln z) / |ln z|`` (0 undamped, 1 critical).
    pole : complex
        The discrete pole z (the one of the pair with Im z > 0).
    shape : ndarray of complex, shape (ny,)
        The mode shape at the outputs, largest entry 1.
    frequency_std, damping_std : float
        Standard deviations of the frequency (Hz) and the damping ratio: from
        the model's parameter covariance (:func:`modes`) or a bootstrap
        (:func:`bootstrap_modes`); NaN where neither is known.
    std_dof : float
        Degrees of freedom of those standard deviations: infinite for the
        covariance's (a normal interval), ``B - 1`` for a bootstrap of B refits
        (a t interval).
    """

    frequency_hz: float
    damping: float
    pole: complex
    shape: np.ndarray
    frequency_std: float = math.nan
    damping_std: float = math.nan
    std_dof: float = math.inf

    def describe(self) -> str:
        """The mode in words.

        Returns
        -------
        str
            ``3.96 Hz, damping ratio 0.051`` (with the half widths of the 95 %
            intervals, :meth:`frequency_interval`, where known).
        """
        if math.isnan(self.frequency_std):
            return f"{self.frequency_hz:.4g} Hz, damping ratio {self.damping:.3g}"
        z = _quantile(0.95, self.std_dof)
        return (f"{self.frequency_hz:.4g} ± {z * self.frequency_std:.2g} Hz, damping ratio "
                f"{self.damping:.3g} ± {z * self.damping_std:.2g} (95 %)")  # fmt: skip

    def frequency_interval(self, level: float = 0.95) -> tuple[float, float]:
        """The interval of the natural frequency at ``level``, Hz.

        ``f ± q σ``: q the normal quantile for a covariance's σ (:func:`modes`),
        the t quantile with ``std_dof`` degrees of freedom for a bootstrap's
        (:func:`bootstrap_modes`); NaN where neither is known.

        Parameters
        ----------
        level : float, default 0.95
            Coverage, in (0, 1).

        Returns
        -------
        (float, float)
            Low and high end, Hz.
        """
        z = _quantile(level, self.std_dof)
        return (self.frequency_hz - z * self.frequency_std,
                self.frequency_hz + z * self.frequency_std)  # fmt: skip

    def damping_interval(self, level: float = 0.95) -> tuple[float, float]:
        """The normal interval of the damping ratio at ``level`` (as :meth:`frequency_interval`).

        Parameters
        ----------
        level : float, default 0.95
            Coverage, in (0, 1).

        Returns
        -------
        (float, float)
            Low and high end.
        """
        z = _quantile(level, self.std_dof)
        return self.damping - z * self.damping_std, self.damping + z * self.damping_std


def _quantile(level: float, dof: float = math.inf) -> float:
    """The two-sided quantile of a normal (``dof`` infinite) or t distribution at ``level``."""
    if not 0 < level < 1:
        raise ValueError(f"level must be a coverage in (0, 1); got {level!r}")
    from scipy.stats import norm, t

    p = 0.5 + level / 2
    return float(norm.ppf(p) if math.isinf(dof) else t.ppf(p, dof))


def _normalised(shape: np.ndarray) -> np.ndarray:
    """``shape`` scaled so that its entry of largest magnitude is 1 (real, positive)."""
    k = int(np.argmax(np.abs(shape)))
    if shape[k] == 0:
        return shape.astype(complex)
    return np.asarray(shape / shape[k], dtype=complex)


def modes(model: LinearModel) -> tuple[Mode, ...]:
    """Every oscillatory mode of ``model``'s realisation, by frequency (module docstring).

    Where the model carries the parameter covariance of its state-space
    matrices (a :class:`~sysid.models.StateSpaceModel` fitted by SSEST, or by
    ``N4SID(covariance=True)``), each mode has the standard deviations of its
    frequency and damping by the delta method: the eigenvalue's sensitivity
    ``∂z/∂A_ij = w̄_i v_j / (wᴴv)`` (w, v its left and right eigenvectors),
    carried through ``s = ln z / dt`` to ``f = |s| / 2π`` and
    ``ζ = -Re s / |s|``, and the covariance of A's entries. First-order, and
    the prediction-error estimate's (SSEST's): valid when the model's
    structure contains the system. An N4SID estimate is not that estimate,
    and its covariance is the one a prediction-error estimate near it would
    have, not its own: it can be narrower or wider than N4SID's spread over
    records (on the three-storey frame both were seen, by a factor of up to
    ten) — N4SID's own spread is :func:`bootstrap_modes`'s.

    Parameters
    ----------
    model : LinearModel
        A fitted model (``estimator.model_``), or any :mod:`sysid.models` model.

    Returns
    -------
    tuple of Mode
        One per complex pole pair, ascending in frequency.
    """
    ss = model.to_state_space()
    if ss.n_states == 0:
        return ()
    z, V = np.linalg.eig(ss.A)
    cov = _covariance_of_A(model, ss.A.shape[0])
    W = np.linalg.inv(V).conj().T if cov is not None else None  # left eigenvectors
    found = []
    for k in np.flatnonzero((z.imag > 0) & (np.abs(z) > 0)):
        s = np.log(complex(z[k])) / ss.dt
        wn = abs(s)
        f_std = d_std = math.nan
        if cov is not None and W is not None:
            f_std, d_std = _modal_std(complex(z[k]), V[:, k], W[:, k], cov, ss.dt)
        found.append(Mode(
            frequency_hz=float(wn / (2 * np.pi)), damping=float(-s.real / wn),
            pole=complex(z[k]), shape=_normalised(ss.C @ V[:, k]),
            frequency_std=f_std, damping_std=d_std,
        ))  # fmt: skip
    return tuple(sorted(found, key=lambda m: m.frequency_hz))


def _covariance_of_A(model: LinearModel, n: int) -> np.ndarray | None:
    """The covariance of vec(A) (row by row) a state-space model carries, or None."""
    cov = getattr(model, "parameter_covariance", None)
    if not isinstance(cov, np.ndarray) or cov.ndim != 2 or cov.shape[0] < n * n:
        return None
    block = np.asarray(cov[: n * n, : n * n], dtype=float)
    return block if np.all(np.isfinite(block)) else None


def _modal_std(
    z: complex, v: np.ndarray, w: np.ndarray, cov: np.ndarray, dt: float
) -> tuple[float, float]:
    """First-order standard deviations of (f, ζ) of the pole z (:func:`modes`)."""
    g = np.outer(w.conj(), v).ravel() / np.vdot(w, v)  # ∂z/∂A_ij, row by row
    gs = g / (z * dt)  # ∂s/∂A_ij, s = ln z / dt
    s = np.log(z) / dt
    sr, si, mag = s.real, s.imag, abs(s)
    jf = (sr * gs.real + si * gs.imag) / (2 * np.pi * mag)
    jz = (-(si**2) * gs.real + sr * si * gs.imag) / mag**3
    var_f = float(jf @ cov @ jf)
    var_z = float(jz @ cov @ jz)
    return math.sqrt(max(var_f, 0.0)), math.sqrt(max(var_z, 0.0))


def structural_modes(
    model: LinearModel, band_hz: tuple[float, float], max_damping: float = 0.2
) -> tuple[Mode, ...]:
    """The modes of ``model`` a lab reads as the structure's: in a band, lightly damped.

    Parameters
    ----------
    model : LinearModel
        The fitted model.
    band_hz : (float, float)
        The band (Hz) the test excited: a mode outside it is not determined by the data.
    max_damping : float
        Modes damped more than this are left out (the fit's own, or the table's);
        so are the unstable ones (damping <= 0: no structure's mode grows).

    Returns
    -------
    tuple of Mode
        By frequency.
    """
    lo, hi = checked_band(band_hz, "structural_modes")
    return tuple(m for m in modes(model)
                 if lo <= m.frequency_hz <= hi and 0 < m.damping <= max_damping)  # fmt: skip


def checked_band(band_hz: tuple[float, float], where: str) -> tuple[float, float]:
    """``band_hz`` as ``(low, high)`` floats, refused unless ``0 <= low < high``.

    Parameters
    ----------
    band_hz : (float, float)
        A frequency band, Hz.
    where : str
        The function the message names.

    Returns
    -------
    (float, float)

    Raises
    ------
    ValueError
        A band that is not ``(low, high)`` with ``0 <= low < high``.
    """
    lo, hi = (float(f) for f in band_hz)
    if not 0 <= lo < hi:
        raise ValueError(f"{where}: band_hz must be (low, high) with 0 <= low < high; "
                         f"got {band_hz}")  # fmt: skip
    return lo, hi


def mac(a: ArrayLike, b: ArrayLike) -> float:
    """The modal assurance criterion ``|aᴴb|² / ((aᴴa)(bᴴb))`` of two shapes.

    Parameters
    ----------
    a, b : array_like of complex, shape (ny,)
        Two mode shapes at the same outputs.

    Returns
    -------
    float
        In [0, 1]: 1 for shapes equal up to a complex scale, 0 for orthogonal ones.
    """
    a = np.asarray(a, dtype=complex).ravel()
    b = np.asarray(b, dtype=complex).ravel()
    if a.shape != b.shape:
        raise ValueError(f"mac: the shapes have {a.size} and {b.size} entries")
    den = float(np.real(np.vdot(a, a)) * np.real(np.vdot(b, b)))
    if den == 0:
        raise ValueError("mac: a shape of zeros has no direction")
    return float(abs(np.vdot(a, b)) ** 2 / den)


def mac_matrix(shapes: Sequence[ArrayLike], reference: Sequence[ArrayLike]) -> np.ndarray:
    """The MAC of every shape against every reference shape, (len(shapes), len(reference)).

    Parameters
    ----------
    shapes, reference : sequence of array_like
        Mode shapes at the same outputs.

    Returns
    -------
    ndarray
    """
    return np.array([[mac(a, b) for b in reference] for a in shapes])


def match_modes(
    identified: Sequence[Mode], reference: Sequence[Mode], *, max_frequency_error: float = 0.1
) -> tuple[Mode | None, ...]:
    """The identified mode that is each reference mode's, or None (a missed mode).

    Pairs are assigned once each, minimising the sum of ``|Δf| / f`` and
    ``1 - MAC`` (where the shapes have the same outputs) over the pairs
    (:func:`scipy.optimize.linear_sum_assignment`); a pair further apart in
    frequency than ``max_frequency_error`` (relative) is no pair.

    Parameters
    ----------
    identified : sequence of Mode
        The modes of a fitted model (:func:`structural_modes`).
    reference : sequence of Mode
        The true modes (``plant.true_modes``) or another model's.
    max_frequency_error : float, default 0.1
        The largest relative frequency difference of a pair.

    Returns
    -------
    tuple of (Mode or None)
        One per reference mode, in its order.
    """
    from scipy.optimize import linear_sum_assignment

    if not identified or not reference:
        return (None,) * len(reference)
    cost = np.empty((len(reference), len(identified)))
    for r, ref in enumerate(reference):
        for c, m in enumerate(identified):
            df = abs(m.frequency_hz - ref.frequency_hz) / ref.frequency_hz
            shape = 1 - mac(m.shape, ref.shape) if m.shape.shape == ref.shape.shape else 0.0
            cost[r, c] = df + shape if df <= max_frequency_error else 1e6
    rows, cols = linear_sum_assignment(cost)
    out: list[Mode | None] = [None] * len(reference)
    for r, c in zip(rows, cols, strict=True):
        if cost[r, c] < 1e6:
            out[r] = identified[c]
    return tuple(out)


@dataclass(frozen=True)
class ModeRecovery:
    """How one true mode was recovered over independent draws (each a fit to a new record).

    Parameters
    ----------
    reference : Mode
        The true mode.
    found : int
        Draws in which the mode was identified (:func:`match_modes`).
    draws : int
        Draws in all.
    frequency_hz, damping : ndarray
        The identified frequency and damping of each draw that found it.
    frequency_std : ndarray
        Each draw's own standard deviation of the frequency (NaN without one).
    std_dof : ndarray
        Its degrees of freedom (:attr:`Mode.std_dof`).
    macs : ndarray
        Each found draw's MAC against the true shape.
    """

    reference: Mode
    found: int
    draws: int
    frequency_hz: np.ndarray
    damping: np.ndarray
    frequency_std: np.ndarray
    macs: np.ndarray
    std_dof: np.ndarray

    def interval(self, values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
        """The t interval of a quantity over the draws (its spread, not its mean's).

        ``mean ± t_{level, n-1} · sd · sqrt(1 + 1/n)``: where a new draw's value
        falls (a prediction interval), the uncertainty of one test.

        Parameters
        ----------
        values : ndarray
            ``frequency_hz`` or ``damping``.
        level : float, default 0.95
            Coverage.

        Returns
        -------
        (float, float)
            NaN with fewer than two draws.
        """
        n = len(values)
        if n < 2:
            return math.nan, math.nan
        from scipy.stats import t

        half = float(t.ppf(0.5 + level / 2, n - 1) * np.std(values, ddof=1) * math.sqrt(1 + 1 / n))
        centre = float(np.mean(values))
        return centre - half, centre + half

    @property
    def covered(self) -> int:
        """Draws whose own 95 % frequency interval holds the truth (a missed mode or a draw
        without an interval holds nothing)."""
        known = np.isfinite(self.frequency_std)
        if not known.any():
            return 0
        dof = self.std_dof[known]
        half = np.array([_quantile(0.95, d) for d in dof]) * self.frequency_std[known]
        err = np.abs(self.frequency_hz[known] - self.reference.frequency_hz)
        return int(np.sum(err <= half))

    @property
    def coverage(self) -> float:
        """Share of all the draws whose own 95 % frequency interval holds the truth.

        A draw that missed the mode, or gave it no interval, counts as not
        covered; NaN when no draw gave an interval (nothing to count).
        """
        if not np.isfinite(self.frequency_std).any() or self.draws == 0:
            return math.nan
        return self.covered / self.draws

    @property
    def frequency_error(self) -> np.ndarray:
        """Relative frequency error of each found draw, ``f / f_true - 1``."""
        return self.frequency_hz / self.reference.frequency_hz - 1

    @property
    def damping_error(self) -> np.ndarray:
        """Relative damping error of each found draw, ``ζ / ζ_true - 1``."""
        return self.damping / self.reference.damping - 1


def mode_recovery(
    draws: Sequence[Sequence[Mode]], reference: Sequence[Mode], *,
    max_frequency_error: float = 0.1,
) -> tuple[ModeRecovery, ...]:  # fmt: skip
    """Each true mode's recovery over draws: :func:`match_modes` per draw, gathered.

    Parameters
    ----------
    draws : sequence of sequence of Mode
        Each draw's identified modes.
    reference : sequence of Mode
        The true modes.
    max_frequency_error : float, default 0.1
        As for :func:`match_modes`.

    Returns
    -------
    tuple of ModeRecovery
        One per reference mode.
    """
    matched = [match_modes(d, reference, max_frequency_error=max_frequency_error) for d in draws]
    out = []
    for r, ref in enumerate(reference):
        hits = [hit for m in matched if (hit := m[r]) is not None]
        out.append(ModeRecovery(
            reference=ref, found=len(hits), draws=len(draws),
            frequency_hz=np.array([m.frequency_hz for m in hits]),
            damping=np.array([m.damping for m in hits]),
            frequency_std=np.array([m.frequency_std for m in hits]),
            macs=np.array([mac(m.shape, ref.shape) for m in hits]),
            std_dof=np.array([m.std_dof for m in hits]),
        ))  # fmt: skip
    return tuple(out)


def _innovations_response(model: Any, u: np.ndarray, e: np.ndarray) -> np.ndarray:
    """``y`` of the innovations form ``x⁺ = Ax + Bu + Ke``, ``y = Cx + Du + e`` from x0."""
    from scipy.signal import dlsim

    n, ny = model.A.shape[0], model.C.shape[0]
    x0 = np.zeros(n) if model.x0 is None else np.asarray(model.x0, dtype=float)
    B = np.hstack([model.B, model.K])
    D = np.hstack([model.D, np.eye(ny)])
    _, y, _ = dlsim((model.A, B, model.C, D, model.dt), np.hstack([u, e]), x0=x0)
    return np.asarray(y)


def bootstrap_modes(
    estimator: Any,
    data: Any,
    band_hz: tuple[float, float],
    *,
    max_damping: float = 0.2,
    n_boot: int = 10,
    seed: int = 0,
) -> tuple[Mode, ...]:
    """A fitted estimator's modes with standard deviations from a parametric bootstrap.

    The fitted innovations model (``estimator.model_``, a
    :class:`~sysid.models.StateSpaceModel`) is simulated on the record's own
    inputs with new innovations drawn from its noise covariance, ``n_boot``
    times; a copy of the estimator is fitted to each replicate, its modes
    paired with the fit's (:func:`match_modes`), and the spread of the pairs
    is each mode's standard deviation (``std_dof = n_boot - 1``: a t
    interval). It is the estimator's own spread at this estimate — what the
    delta method of :func:`modes` gives only for the prediction-error
    estimate — and needs no formula for the estimator's variance. A mode
    paired in fewer than half the replicates gets NaN.

    Parameters
    ----------
    estimator : Estimator
        A fitted estimator whose ``model_`` is a state-space model (N4SID, SSEST).
    data : IOData
        The record it was fitted to (its inputs are used).
    band_hz : (float, float)
        The excited band (:func:`structural_modes`).
    max_damping : float, default 0.2
        As for :func:`structural_modes`.
    n_boot : int, default 10
        Refits, at least 2.
    seed : int, default 0
        Seeds the innovations.

    Returns
    -------
    tuple of Mode
        The fit's structural modes, with the bootstrap's standard deviations.

    Raises
    ------
    ValueError
        ``n_boot`` below 2, a model without states, or an unstable one.
    """
    import dataclasses

    if isinstance(n_boot, bool) or not isinstance(n_boot, int) or n_boot < 2:
        raise ValueError(f"bootstrap_modes: n_boot must be an integer >= 2; got {n_boot!r}")
    model = estimator.model_.to_state_space()
    if model.n_states == 0:
        raise ValueError("bootstrap_modes: the model has no states, so no modes")
    radius = float(np.max(np.abs(np.linalg.eigvals(model.A))))
    if radius >= 1:
        raise ValueError(
            f"bootstrap_modes: the fitted model is unstable (spectral radius {radius:.4g}): its "
            "replicates cannot be simulated; fit a stable model (N4SID's enforce_stability=True)"
        )
    found = structural_modes(model, band_hz, max_damping)
    pairs = _replicate_pairs(estimator, model, data, found, band_hz, max_damping, n_boot, seed)
    out = []
    for k, m in enumerate(found):
        hits = [hit for p in pairs if (hit := p[k]) is not None]
        if len(hits) * 2 < n_boot:
            out.append(dataclasses.replace(m, frequency_std=math.nan, damping_std=math.nan))
            continue
        out.append(dataclasses.replace(
            m, frequency_std=float(np.std([h.frequency_hz for h in hits], ddof=1)),
            damping_std=float(np.std([h.damping for h in hits], ddof=1)),
            std_dof=float(len(hits) - 1),
        ))  # fmt: skip
    return tuple(out)


def _replicate_pairs(
    estimator: Any, model: Any, data: Any, found: tuple[Mode, ...],
    band_hz: tuple[float, float], max_damping: float, n_boot: int, seed: int,
) -> list[tuple[Mode | None, ...]]:  # fmt: skip
    """Each bootstrap replicate's refitted modes, paired with ``found``."""
    import copy
    import warnings

    u = np.asarray(data.u, dtype=float)
    ny = model.C.shape[0]
    w, V = np.linalg.eigh(np.asarray(model.noise_covariance, dtype=float))
    root = V * np.sqrt(np.clip(w, 0.0, None))  # Λ = root rootᵀ (positive semidefinite)
    rng = np.random.default_rng((seed, 0xB007))  # a stream of its own, not the record's
    pairs: list[tuple[Mode | None, ...]] = []
    for _ in range(n_boot):
        e = rng.standard_normal((u.shape[0], ny)) @ root.T
        replica = data.replace(y=_innovations_response(model, u, e))
        refit = copy.deepcopy(estimator)
        if refit.get_params().get("covariance"):  # a replicate's own covariance is not used
            refit.set_params(covariance=False)
        with warnings.catch_warnings():  # a replicate's warnings are the original fit's
            warnings.simplefilter("ignore")
            refit.fit(replica)
        pairs.append(match_modes(structural_modes(refit.model_, band_hz, max_damping), found))
    return pairs
