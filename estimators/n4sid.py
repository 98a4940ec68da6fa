"""Subspace identification of a MIMO state-space model (N4SID, MOESP and CVA weightings).

From block Hankel matrices of the data — ``i = horizon`` block rows of past
inputs and outputs ``W_p = [U_p; Y_p]``, future inputs ``U_f`` and outputs
``Y_f`` — the oblique projection of the future outputs onto the past along
the future inputs (Van Overschee & De Moor, *Subspace Identification for
Linear Systems*, 1996, Theorem 2)

.. math::

    O_i = Y_f /_{U_f} W_p = \\Gamma_i \\hat X_i

is the extended observability matrix Γᵢ times the states of a bank of Kalman
filters. With the weights of the unifying theorem (their Sec. 4.3.4) the
SVD of ``W_1 O_i W_2`` reveals the order: N4SID ``W_1 = W_2 = I``; MOESP
``W_1 = I, W_2 = Π_{U_f^⊥}``; CVA ``W_1 = (Y_f Π_{U_f^⊥} Y_fᵀ)^{-1/2},
W_2 = Π_{U_f^⊥}`` (its singular values are canonical correlations). All
three are computed from one LQ factorisation of the stacked Hankel data.

Then, in that basis:

1. ``C`` is the first block row of Γᵢ and ``A`` solves the shift invariance
   ``Γᵢ[first i-1 blocks] A = Γᵢ[last i-1 blocks]`` by least squares; when
   that A has a pole outside the unit circle (noise pushes a lightly damped
   table's poles outward), by the least squares regularised just enough to
   bring every pole inside (Van Gestel et al. 2001, :func:`regularised_shift`;
   ``enforce_stability``, the default);
2. ``B``, ``D`` and one initial state per experiment by linear least squares
   on the output equation ``y(t) = C Aᵗ x₀ + Σ C A^{t-1-τ} B u(τ) + D u(t)``
   (the regressors are convolutions, computed by a recursion) — the
   simulation error of the deterministic part, consistent under output noise;
3. ``K`` of the noise model from what the simulation leaves: a long vector
   autoregression of the residuals is a noise model ``H(q)``, and K makes
   ``C (zI - A)⁻¹ K + I`` match its impulse response by least squares (two
   stages, as Hannan and Rissanen do for ARMA models); a K whose predictor
   is unstable is replaced by the stabilising Kalman gain of the same noise
   spectrum.

**Not efficient.** The subspace estimate is consistent, not of minimum
variance, and its one-step predictor is not the maximum-likelihood one: on an
innovations model with process noise and an ill-conditioned innovations
covariance (eigenvalues 1.2 and 1700, N = 8000) its prediction-error
determinant is 10-40 times the optimum (3-7 in ``det^½``), and with poles
at |z| = 0.9956 and little process noise the autoregression's order
(``horizon``) cannot follow the predictor's slow memory (one-step error 6-7
times the optimum). :class:`~estimators.ssest.SSEST`, which refines this
model by the prediction-error criterion, reaches the optimum (``det^½``
within 1 % in the same cases; tested): use it when the noise model matters.

Example
-------
>>> from estimators import N4SID
>>> model = N4SID(horizon=20).fit([exp1, exp2])           # doctest: +SKIP
>>> model.order_, model.singular_values_[:25]             # doctest: +SKIP
>>> print(model.summary())                                # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import scipy.linalg
from threadpoolctl import threadpool_limits

from estimators import ss_pem
from estimators.statespace import InnovationsFitMixin, state_space_tags
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import OrderSelectionWarning, RankDeficientWarning, UnstableModelWarning
from sysid.models.innovations import impulse_matrices, least_squares
from sysid.tags import EstimatorTags

__all__ = ["N4SID", "ORDER_SELECTIONS", "WEIGHTINGS", "gap_order", "singular_value_plot"]

#: The weightings of the unifying theorem (module docstring).
WEIGHTINGS = ("moesp", "cva", "n4sid")
#: Condition number of the Hankel data's Gram matrix up to which its Cholesky factor is used.
GRAM_CONDITION = 1e12
#: A Hankel row whose part outside the span of the rows before it is below this share of its
#: norm is a combination of them (two tables driven by delayed copies of one reference): it
#: adds no direction to the LQ factorisation. Round-off leaves such rows at 1e-15-1e-13 of
#: their norm; rows of independent data sit above 1e-11.
DEPENDENT_ROW = 1e-12
#: Rules for the order when none is given (:class:`N4SID`).
ORDER_SELECTIONS = ("validation", "gap")
#: Share of each experiment the candidate models are fitted on; the rest validates them.
ESTIMATION_FRACTION = 0.7
#: Orders whose held-out loss is within this many dB of the lowest tie; the smallest wins.
ORDER_TOLERANCE_DB = 0.1
#: Held-out losses below this (dB) are all "exact" and tie.
EXACT_DB = -100.0
#: CVA's weight is the inverse root of the future outputs' covariance plus this share of its
#: largest eigenvalue (a Tikhonov term: noise-free data make the covariance singular).
CVA_REGULARISATION = 1e-8
#: The order search's coarse step: every second order, then the neighbours of the chosen one,
#: of the best (:func:`searched_orders`) ...
SEARCH_STEP = 2
#: ... and of every order below the chosen one within the tolerance plus this (dB) of the best.
SEARCH_MARGIN_DB = 0.3
#: Largest pole magnitude of a stabilised A (:func:`regularised_shift`): a pole pushed in
#: only as far as it must go, still lightly damped (a time constant of 1000 samples).
STABLE_RADIUS = 0.999
#: The stabilised A's largest pole is within this (in log |z|) inside :data:`STABLE_RADIUS`.
SHIFT_TOLERANCE = 1e-3
#: ... or its regularisation c is known to this ratio (the largest pole can jump as c grows).
SHIFT_BRACKET = 1.05


def gap_order(singular_values: np.ndarray, max_order: int) -> int:
    """The order at the largest gap of the singular values: ``argmax_n σ_n / σ_{n+1}``.

    Candidates are 1 to ``max_order``; singular values at round-off (below
    1e-14 of the largest) count as that floor, so that the ratios among
    numerical zeros are never the largest gap.
    """
    s = np.asarray(singular_values, dtype=float)
    if s.size < 2 or s[0] <= 0:
        return 1
    floor = s[0] * 1e-14
    s = np.maximum(s, floor)
    top = min(max_order, s.size - 1)
    ratios = s[:top] / s[1 : top + 1]
    return int(np.argmax(ratios)) + 1


def _parsimonious(losses: np.ndarray, orders: list[int]) -> int:
    """The smallest order within :data:`ORDER_TOLERANCE_DB` of the lowest loss (exact ones tie).

    A loss that is not finite (an unstable candidate, never simulated, or a
    diverged one) counts as +inf: it is chosen only when nothing else is.
    """
    finite = np.where(np.isfinite(losses), losses, np.inf)
    best = max(float(np.min(finite)), EXACT_DB)
    if not math.isfinite(best):
        return orders[0]
    for n, loss in zip(orders, finite, strict=True):
        if loss <= best + ORDER_TOLERANCE_DB:
            return n
    return orders[int(np.argmin(finite))]


@dataclasses.dataclass(frozen=True)
class _Candidate:
    """A weighting and an order (None: the gap rule) with its held-out loss and stability."""

    weighting: str
    order: int | None
    loss: float = math.inf
    stable: bool = True

    def describe(self) -> str:
        order = "the gap order" if self.order is None else f"order {self.order}"
        held = f", {self.loss:.1f} dB held out" if math.isfinite(self.loss) else ""
        return f"{self.weighting} at {order}{held}"


def searched_orders(
    loss: Callable[[int], float],
    top: int,
    step: int = SEARCH_STEP,
    margin_db: float = SEARCH_MARGIN_DB,
) -> dict[int, float]:
    """The held-out loss of the orders 1..top a coarse-to-fine search visits: ``{order: loss}``.

    Every ``step``-th order (and ``top``) first; then, until nothing is left
    to add, every order within ``step - 1`` of those that matter: the order
    the rule of :func:`_parsimonious` picks among those visited, the one with
    the lowest loss, and every visited order below the pick whose loss is
    within the rule's tolerance plus ``margin_db`` of the lowest — where an
    order skipped could dip within the tolerance and become the pick. The
    orders skipped lie between visited ones that are none of these, where the
    held-out loss of a subspace model changes slowly. ``step = 1`` visits
    every order. ``loss`` is called once per visited order, in increasing
    order within each pass.
    """
    visited: dict[int, float] = {}
    todo = sorted({*range(1, top + 1, max(1, step)), top})
    while todo:
        for n in todo:
            visited[n] = loss(n)
        orders = sorted(visited)
        raw = np.array([visited[n] for n in orders])
        losses = np.where(np.isfinite(raw), raw, np.inf)
        pick = _parsimonious(losses, orders)
        lowest = max(float(np.min(losses)), EXACT_DB)
        near = lowest + ORDER_TOLERANCE_DB + margin_db
        centres = {pick, orders[int(np.argmin(losses))]}
        centres |= {n for n, v in zip(orders, losses, strict=True) if n < pick and v <= near}
        todo = sorted(
            {k for c in centres for k in range(c - step + 1, c + step)
             if 1 <= k <= top and k not in visited}
        )  # fmt: skip
    return visited


class _HeldOut:
    """``loss(n)`` of one weighting's candidates (+inf when unstable), for :func:`searched_orders`.

    Keeps the orders found unstable, and each order's regularisation c, with
    which the next order up starts its search (:func:`regularised_shift`).
    """

    def __init__(self, evaluate: Callable[[int, float | None], tuple[float, float]]) -> None:
        self._evaluate = evaluate
        self.regularisation: dict[int, float] = {}
        self.unstable: set[int] = set()

    def __call__(self, n: int) -> float:
        below = [k for k in self.regularisation if k < n]
        loss, c = self._evaluate(n, self.regularisation[max(below)] if below else None)
        if c > 0:
            self.regularisation[n] = c
        if math.isnan(loss):
            self.unstable.add(n)
            return math.inf
        return loss


@dataclasses.dataclass(frozen=True)
class _Realisation:
    """A model realised from the singular directions (B is None when C Aᵗ overflows)."""

    A: np.ndarray
    C: np.ndarray
    B: np.ndarray | None
    D: np.ndarray | None
    residuals: list[np.ndarray] | None
    x0s: list[np.ndarray] | None
    impulses: list[np.ndarray]
    stabilized: bool

    @property
    def stable(self) -> bool:
        return self.B is not None and _radius(self.A) < 1.0


def _ranked(candidates: list[_Candidate]) -> list[_Candidate]:
    """The candidates best first: the chosen one, then the rest by loss, unstable ones last.

    The chosen one is, for each weighting, its smallest order within
    :data:`ORDER_TOLERANCE_DB` of its lowest loss (:func:`_parsimonious`), and
    of those the first weighting no other beats by more than the tolerance
    (losses below :data:`EXACT_DB` tie). An unstable candidate is below every
    stable one whatever its loss.
    """
    best: _Candidate | None = None
    for w in dict.fromkeys(c.weighting for c in candidates):
        own = [c for c in candidates if c.weighting == w]
        losses = np.array([c.loss for c in own])
        n_w = _parsimonious(losses, [c.order for c in own])  # type: ignore[misc]
        pick = next(c for c in own if c.order == n_w)
        if best is None or _better(pick.loss, best.loss):
            best = pick
    assert best is not None
    rest = sorted(
        (c for c in candidates if c is not best),
        key=lambda c: (not c.stable, max(c.loss, EXACT_DB), c.order or 0),
    )
    return [best, *rest]


def _lq_of_rows(H: np.ndarray, checked: int) -> np.ndarray:
    """L of ``H = L Q`` (Q with orthonormal rows), a zero column for each dependent input row.

    A row of H that is a combination of the rows before it (its residual below
    :data:`DEPENDENT_ROW` of its norm: the Hankel rows of two inputs that are
    delayed copies) has a residual of pure round-off; a QR factorisation
    normalises it into a direction that differs from one BLAS kernel to the
    next and assigns every later row's share along it to that row's block —
    the future outputs' part orthogonal to the past would move into the past.
    Those rows among the first ``checked`` (the input rows, exact copies by
    the experiment's design) are left out of the factorisation: the kept rows'
    orthonormal basis Q spans the same space, every row (dependent ones too)
    is expressed in it, ``L = H Qᵀ``, and a dependent row's own column is
    zero. Output rows are kept: noise-free outputs of a finite-order plant
    make them dependent only to the accuracy of the plant's order, and their
    small residuals still carry it.
    """
    R = np.asarray(np.linalg.qr(H.T, mode="r"))[: H.shape[0]]
    norms = np.linalg.norm(H, axis=1)
    dependent = np.abs(np.diag(R)) <= DEPENDENT_ROW * norms
    dependent[checked:] = False
    if not dependent.any():
        return R.T
    kept = np.flatnonzero(~dependent)
    L = np.zeros((H.shape[0], H.shape[0]))
    if kept.size:
        Q = np.linalg.qr(H[kept].T, mode="reduced")[0]
        L[:, kept] = H @ Q
        L[np.triu_indices(H.shape[0], 1)] = 0.0  # round-off above the diagonal
    return L


def _radius(A: np.ndarray) -> float:
    """The largest eigenvalue magnitude of A (inf when A is not finite)."""
    if A.size == 0:
        return 0.0
    if not np.all(np.isfinite(A)):
        return math.inf
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def regularised_shift(
    upper: np.ndarray,
    lower: np.ndarray,
    radius: float = STABLE_RADIUS,
    guess: float | None = None,
) -> tuple[np.ndarray, float]:
    """The stable shift estimate ``A(c) = (Γ₁ᵀΓ₁ + c I)⁻¹ Γ₁ᵀ Γ₂`` with a small stabilising c.

    The shift invariance ``Γ₁ A = Γ₂`` (``upper`` = Γᵢ without its last block
    row, ``lower`` without its first) solved with a Tikhonov term ``c |A|²``
    (Van Gestel, Suykens, Van Dooren and De Moor, "Identification of stable
    models in subspace identification by using regularization", IEEE TAC
    46(9), 2001): as c grows A shrinks towards zero, so a small c whose A has
    no pole beyond ``radius`` changes A little more than stability needs — a
    pole that noise pushed just outside the unit circle comes back just
    inside, and the well-determined poles barely move (unlike Maciejowski's
    zero-padded shift, which moves them all). A pole pulled in sits just
    inside ``radius``: lightly damped, and where it lies outside the excited
    band the fitted model says so (:class:`~sysid.exceptions.OutOfBandPoleWarning`).

    Van Gestel et al. compute the smallest such c (for radius 1) from a
    generalised eigenvalue problem; here c is found by regula falsi (the
    Illinois variant) on log c in the SVD basis of Γ₁, each trial an n × n
    eigenvalue problem, from a bracket that starts at ``guess`` (a
    neighbouring order's c) when given. The largest pole's magnitude need not
    fall monotonically as c grows, so the c returned stabilises and is, on its
    bracket, within :data:`SHIFT_BRACKET` of the smallest that does (or has its
    pole within :data:`SHIFT_TOLERANCE` of ``radius``) — not necessarily the
    smallest of all. Returns ``(A, c)``; ``c = 0`` when the plain estimate is
    already within ``radius``.
    """
    U, sv, Vt = np.linalg.svd(upper, full_matrices=False)
    projected = U.T @ lower  # A(c) = V diag(s / (s² + c)) Uᵀ Γ₂

    def shift(c: float) -> np.ndarray:
        return np.asarray((Vt.T * (sv / (sv**2 + c))) @ projected)

    A = shift(0.0)
    if _radius(A) <= radius:
        return A, 0.0
    # f(x) = log(radius of A(eˣ)) - log(radius) falls through zero as x = log c grows (not
    # smoothly: the largest pole changes as the poles move in). Bracket it, from ``guess`` (the
    # neighbouring order's c) when given, then the Illinois variant of regula falsi on x, which
    # keeps c on the stable side and stops when the pole is within the tolerance or c is known
    # to SHIFT_BRACKET of its value.
    target = math.log(radius)

    tried: dict[float, np.ndarray] = {}

    def excess(x: float) -> float:
        tried[x] = shift(math.exp(x))
        return math.log(max(_radius(tried[x]), 1e-300)) - target

    if guess is not None and guess > 0:
        start = math.log(guess)
    else:
        start = math.log(float(sv[0] ** 2) if sv.size and sv[0] > 0 else 1.0)
    lo, f_lo, hi, f_hi = _bracket_sign_change(excess, start)
    if f_lo <= 0:  # stable at every c tried: the smallest one tried
        return tried[lo], math.exp(lo)
    hi = _illinois(excess, lo, f_lo, hi, f_hi)
    return tried[hi], math.exp(hi)


#: The step (in log c) of :func:`_bracket_sign_change`: c grows or shrinks fourfold.
BRACKET_STEP = math.log(4.0)


def _bracket_sign_change(
    excess: Callable[[float], float], start: float
) -> tuple[float, float, float, float]:
    """``(lo, f_lo, hi, f_hi)`` with ``f(lo) > 0 >= f(hi)``, stepping from ``x = start``.

    ``f = excess`` falls as ``x = log c`` grows. From an ``f(start) > 0`` the
    bracket steps up by :data:`BRACKET_STEP` until f falls to zero or below;
    from an ``f(start) <= 0`` it steps down until f rises above zero. A
    returned ``f_lo <= 0`` means that no c tried was unstable.
    """
    step = BRACKET_STEP
    hi = start
    f_hi = excess(hi)
    if f_hi > 0:
        lo, f_lo = hi, f_hi
        while f_hi > 0:
            lo, f_lo, hi = hi, f_hi, hi + step
            f_hi = excess(hi)
        return lo, f_lo, hi, f_hi
    lo = hi - step
    f_lo = excess(lo)
    while f_lo <= 0 and lo > hi - 40 * step:
        hi, f_hi, lo = lo, f_lo, lo - step
        f_lo = excess(lo)
    return lo, f_lo, hi, f_hi


def _illinois(
    excess: Callable[[float], float], lo: float, f_lo: float, hi: float, f_hi: float
) -> float:
    """The Illinois variant of regula falsi on the bracket ``f(lo) > 0 >= f(hi)``; the last hi.

    ``hi`` stays on the stable side (``f <= 0``). It stops when f(hi) is
    within :data:`SHIFT_TOLERANCE` of zero or the bracket is narrower than
    :data:`SHIFT_BRACKET` (as a ratio of c), after 60 steps at most; each
    trial point is kept 5 % of the bracket away from its ends.
    """
    side = 0
    for _ in range(60):
        if f_hi >= -SHIFT_TOLERANCE or hi - lo < math.log(SHIFT_BRACKET):
            break
        x = hi - f_hi * (hi - lo) / (f_hi - f_lo)
        x = min(max(x, lo + 0.05 * (hi - lo)), hi - 0.05 * (hi - lo))
        f_x = excess(x)
        if f_x > 0:
            lo, f_lo = x, f_x
            if side == -1:
                f_hi *= 0.5  # Illinois: the end kept twice is halved, so both ends move
            side = -1
        else:
            hi, f_hi = x, f_x
            if side == 1:
                f_lo *= 0.5
            side = 1
    return hi


def _residual_autoregression(
    residuals: list[np.ndarray], p: int, ny: int
) -> tuple[np.ndarray, np.ndarray]:
    """The long vector autoregression of the residuals, pooled over the experiments.

    ``r(t) = Σ_{k=1..p} a_k r(t-k) + ê(t)`` by least squares: returns the
    ``(p·ny, ny)`` coefficients and the covariance of the innovations ê.
    """
    regressors, targets = [], []
    for r in residuals:
        lags = np.zeros((r.shape[0], p * ny))
        for k in range(1, p + 1):
            lags[k:, (k - 1) * ny : k * ny] = r[:-k]
        regressors.append(lags[p:])
        targets.append(r[p:])
    coef = least_squares(np.vstack(regressors), np.vstack(targets))[0]
    e_all = np.vstack(targets) - np.vstack(regressors) @ coef
    return coef, e_all.T @ e_all / len(e_all)


def _stabilising_gain(
    A: np.ndarray, C: np.ndarray, K: np.ndarray, cov: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The stabilising Kalman gain of the noise spectrum of ``(A, C, K, cov)``, and its ``Σ_e``.

    The discrete Riccati equation of process noise ``K Σ Kᵀ``, measurement
    noise Σ and cross covariance ``K Σ``. Raises LinAlgError or ValueError
    when it has no stabilising solution.
    """
    ny = C.shape[0]
    # P scales with the noise: solved for unit noise level, which keeps the
    # pencil's reordering well conditioned when the residuals are tiny
    level = max(float(np.trace(cov)) / ny, 1e-300)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        P = level * scipy.linalg.solve_discrete_are(
            A.T, C.T, K @ cov @ K.T / level, cov / level, s=K @ cov / level
        )
    innov = C @ P @ C.T + cov
    gain = (A @ P @ C.T + K @ cov) @ np.linalg.inv(innov)
    return gain, (innov + innov.T) / 2


def _better(loss: float, than: float) -> bool:
    """Lower by more than the tolerance (and not both exact): the first of ties is kept."""
    return max(loss, EXACT_DB) < max(than, EXACT_DB) - ORDER_TOLERANCE_DB


@numba.njit(cache=True)
def _hankel_gram(w, rows, cols):  # pragma: no cover - compiled
    """``H Hᵀ`` of the block Hankel matrix of ``w`` (N, ch) without forming H.

    Row ``a·ch + c`` of H is ``w[a : a + cols, c]``. The first block row of
    the Gram matrix is ``rows·ch²`` correlations; every other entry follows
    from the one above-left by adding the sample that enters and removing the
    one that leaves the window.
    """
    ch = w.shape[1]
    size = rows * ch
    G = np.empty((size, size))
    acc = np.empty((ch, ch))
    for b in range(rows):
        acc[:] = 0.0
        for t in range(cols):  # ch² independent sums, each in the order of t
            for c in range(ch):
                x = w[t, c]
                for d in range(ch):
                    acc[c, d] += x * w[t + b, d]
        for c in range(ch):
            for d in range(ch):
                G[c, b * ch + d] = acc[c, d]
    for a in range(1, rows):
        for b in range(a, rows):
            for c in range(ch):
                for d in range(ch):
                    G[a * ch + c, b * ch + d] = (
                        G[(a - 1) * ch + c, (b - 1) * ch + d]
                        + w[a + cols - 1, c] * w[b + cols - 1, d]
                        - w[a - 1, c] * w[b - 1, d]
                    )
    for a in range(rows):
        for b in range(a):
            for c in range(ch):
                for d in range(ch):
                    G[a * ch + c, b * ch + d] = G[b * ch + d, a * ch + c]
    return G


@numba.njit(cache=True)
def _input_regressors(A, C, sig, out):  # pragma: no cover - compiled
    """``out[t, p, i·m + j] = Σ_k (C Aᵏ)[p, i] s_j(t-1-k)`` by ``R_j(t+1) = R_j(t) A + C s_j(t)``.

    ``s_j`` is a scalar signal, so the power of A moves to the right of the
    sum: ny·n² operations per sample and input, no convolution. ``out``
    (N, ny, n·m), a view into the regressor matrix, is written in place.
    """
    N, m = sig.shape
    ny, n = C.shape
    for p in range(ny):
        for c in range(n * m):
            out[0, p, c] = 0.0
    row = np.empty(n)
    for t in range(N - 1):
        for j in range(m):
            s = sig[t, j]
            for p in range(ny):
                for i in range(n):
                    row[i] = C[p, i] * s
                for k in range(n):
                    v = out[t, p, k * m + j]
                    for i in range(n):  # a row of A: contiguous
                        row[i] += v * A[k, i]
                for i in range(n):
                    out[t + 1, p, i * m + j] = row[i]


@numba.njit(cache=True)
def _autoregression_impulse(coef, length):  # pragma: no cover - compiled
    """Impulse response ``h_t`` (length, ny, ny) of ``(I - Σ_k a_k q⁻ᵏ)⁻¹``.

    ``coef`` is the (p·ny, ny) least-squares solution of ``r(t)ᵀ ≈ Σ_k
    r(t-k)ᵀ coef_k`` (``coef_k`` its k-th block of ny rows), so ``a_k =
    coef_kᵀ``; ``h_0 = I`` and ``h_t = Σ_{k ≤ min(p, t)} a_k h_{t-k}``.
    """
    ny = coef.shape[1]
    p = coef.shape[0] // ny
    h = np.zeros((length, ny, ny))
    for i in range(ny):
        h[0, i, i] = 1.0
    for t in range(1, length):
        for k in range(1, min(p, t) + 1):
            for c in range(ny):
                for i in range(ny):
                    a = coef[(k - 1) * ny + c, i]  # (a_k)[i, c]
                    for j in range(ny):
                        h[t, i, j] += a * h[t - k, c, j]
    return h


#: Largest |C Aᵗ| the least squares for B, D and K can square without overflow.
GROWTH_LIMIT = 1e100


def _bounded(impulse: np.ndarray) -> bool:
    """The impulse response is finite and small enough to be squared (:data:`GROWTH_LIMIT`)."""
    with np.errstate(invalid="ignore"):
        return bool(
            np.all(np.isfinite(impulse)) and np.max(np.abs(impulse), initial=0.0) < GROWTH_LIMIT
        )


def _ridge(X: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``argmin |Xθ - y|² + 1e-12 |Sθ|²`` with S the column norms: one Cholesky solve.

    The normal equations are scaled by S after they are formed (``X`` is not copied).
    """
    gram = X.T @ X
    scale = np.sqrt(np.diag(gram).copy())
    scale = np.where(scale > 0, scale, 1.0)
    gram /= np.outer(scale, scale)
    gram[np.diag_indices_from(gram)] += 1e-12
    rhs = (X.T @ y) / scale
    theta = scipy.linalg.cho_solve(scipy.linalg.cho_factor(gram), rhs, check_finite=False)
    return np.asarray(theta / scale)


def _regressors(
    A: np.ndarray,
    C: np.ndarray,
    signals: list[np.ndarray],
    impulses: list[np.ndarray],
    feedthrough: bool,
) -> list[np.ndarray]:
    """Per experiment, the (N, ny, unknowns) regressors of the initial states, G and D.

    The unknowns are one initial state per experiment, then ``G`` (n · m,
    row-major) and, with ``feedthrough``, ``D`` (ny · m). The regressors of
    experiment k's initial state are the impulse response ``C Aᵗ``
    (``impulses[k]``; zero in the other experiments' blocks); those of G,
    ``R_j(t) = Σ_k C Aᵏ s_j(t-1-k)``, follow from the recursion
    ``R_j(t+1) = R_j(t) A + C s_j(t)`` (:func:`_input_regressors`).
    """
    n, ny = A.shape[0], C.shape[0]
    A64 = np.ascontiguousarray(A, dtype=np.float64)
    C64 = np.ascontiguousarray(C, dtype=np.float64)

    def fill(k: int, sig: np.ndarray, phi: np.ndarray, n_x0: int) -> None:
        phi[:, :, k * n : (k + 1) * n] = impulses[k]
        _input_regressors(A64, C64, sig, phi[:, :, n_x0 : n_x0 + n * sig.shape[1]])

    return _regressor_frames(signals, n, ny, feedthrough, fill)


def _regressor_frames(
    signals: list[np.ndarray],
    n: int,
    ny: int,
    feedthrough: bool,
    fill: Callable[[int, np.ndarray, np.ndarray, int], None],
) -> list[np.ndarray]:
    """Per experiment, the (N, ny, unknowns) regressor: D's columns set, the states' by ``fill``.

    ``fill(k, signal, phi, n_x0)`` writes experiment k's initial-state and G
    columns (``n_x0``: where G's start) into ``phi``.
    """
    m = signals[0].shape[1]
    nd = ny * m if feedthrough else 0
    n_x0 = n * len(signals)
    out = []
    for k, sig in enumerate(signals):
        sig = np.ascontiguousarray(sig, dtype=np.float64)
        phi = np.zeros((sig.shape[0], ny, n_x0 + n * m + nd))
        with np.errstate(all="ignore"):
            fill(k, sig, phi, n_x0)
        if feedthrough:
            for p in range(ny):
                phi[:, p, n_x0 + n * m + p * m : n_x0 + n * m + (p + 1) * m] = sig
        out.append(phi)
    return out


#: Largest condition number of A's eigenvector matrix for which :func:`_modal_regressors` is used.
MODAL_CONDITION = 1e6


@numba.njit(cache=True)
def _modal_columns(lam, CT, column, imag_column, sig, x0_at, g_at, out):  # pragma: no cover
    """The modal regressors of :func:`_modal_regressors`, written into ``out`` (N, ny, cols).

    Mode k (one of each complex pair) has the free response ``λ_kᵗ`` and the
    forced one ``z_kj(t+1) = λ_k z_kj(t) + s_j(t)``; output p sees them through
    ``(C T)[p, k]``. The real part goes to column ``column[k]`` of its block
    (the initial state's at ``x0_at``, G's at ``g_at`` with m columns per
    mode), the imaginary part of a complex mode to ``imag_column[k]``.
    """
    N, m = sig.shape
    modes = lam.shape[0]
    ny = CT.shape[0]
    power = np.ones(modes, dtype=np.complex128)
    z = np.zeros((modes, m), dtype=np.complex128)
    for t in range(N):
        for k in range(modes):
            re, im = column[k], imag_column[k]
            for p in range(ny):
                v = CT[p, k] * power[k]
                out[t, p, x0_at + re] = v.real
                if im >= 0:
                    out[t, p, x0_at + im] = v.imag
                for j in range(m):
                    w = CT[p, k] * z[k, j]
                    out[t, p, g_at + re * m + j] = w.real
                    if im >= 0:
                        out[t, p, g_at + im * m + j] = w.imag
            power[k] *= lam[k]
            for j in range(m):
                z[k, j] = lam[k] * z[k, j] + sig[t, j]


def _modal_regressors(
    A: np.ndarray,
    C: np.ndarray,
    signals: list[np.ndarray],
    feedthrough: bool,
    eig: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[np.ndarray] | None:
    """The regressors of :func:`_regressors` in A's modal basis: the same span, O(N·n) to build.

    With ``A = T Λ T⁻¹`` the state of mode k is a first-order filter of the
    input, ``z_k(t+1) = λ_k z_k(t) + s(t)``, and the initial state's response
    is ``λ_kᵗ``: each enters the output through the column ``(C T)_k``. A real
    mode gives one real column per unknown, a complex pair (taken once) the
    real and imaginary parts of one: n columns for the initial state and n·m
    for G, spanning what the state-space regressors span (T is invertible),
    so the least-squares fit and its simulation are the same — at n·m·ny
    operations per sample instead of ny·n²·m, and better conditioned. None
    when T is ill conditioned (:data:`MODAL_CONDITION`: nearly repeated
    poles), where the modal columns would be nearly dependent. ``eig``: A's
    eigenvalues and eigenvectors, when already computed.
    """
    lam, T = np.linalg.eig(A) if eig is None else eig
    if not np.all(np.isfinite(T)) or np.linalg.cond(T) > MODAL_CONDITION:
        return None
    keep = lam.imag >= 0.0
    lam, CT = lam[keep], np.ascontiguousarray((C.astype(complex) @ T)[:, keep])
    pair = lam.imag > 0.0
    column = np.arange(lam.size)
    imag_column = np.full(lam.size, -1)
    imag_column[pair] = lam.size + np.arange(int(pair.sum()))

    def fill(k: int, sig: np.ndarray, phi: np.ndarray, n_x0: int) -> None:
        _modal_columns(lam, CT, column, imag_column, sig, k * A.shape[0], n_x0, phi)

    return _regressor_frames(signals, A.shape[0], C.shape[0], feedthrough, fill)


def _hankel(x: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """Block Hankel matrix (rows · channels, cols) of ``x`` (N, channels)."""
    m = x.shape[1]
    view = np.lib.stride_tricks.sliding_window_view(x, rows, axis=0)[:cols]  # (cols, m, rows)
    return np.ascontiguousarray(view.transpose(2, 1, 0).reshape(rows * m, cols))


class N4SID(Estimator, InnovationsFitMixin):
    """MIMO subspace identification: a state-space model ``(A, B, C, D, K)`` (module docstring).

    Parameters
    ----------
    order : int, optional
        Number of states. None: chosen by ``order_selection`` between 1 and
        ``max_order``; the singular values are kept in ``singular_values_``
        and the validation losses in ``validation_losses_`` so the choice can
        be checked (:func:`singular_value_plot`, :meth:`summary`).
    horizon : int
        Block rows ``i`` of the past and of the future Hankel matrices. The
        order can be at most ``(horizon - 1) · ny``; more rows cost time and
        need more data (each experiment needs more than ``2 · horizon`` samples).
    weighting : {"cva", "moesp", "n4sid", "auto"}
        The weights ``W_1, W_2`` of the SVD (module docstring). ``"cva"``
        (default): canonical variate analysis, the weighting of least
        asymptotic variance for open-loop data among the three (Bauer and
        Ljung, "Some facts about the choice of the weighting matrices in
        Larimore type of subspace algorithms", Automatica 38, 2002). ``"auto"``:
        the weighting whose model simulates the held-out samples best (the
        same validation as ``order_selection="validation"``, three times the
        cost), kept in ``weighting_`` with each weighting's loss in
        ``validation_losses_``.
    order_selection : {"validation", "gap"}
        How the order is chosen when ``order`` is None. ``"validation"``
        (default): candidate orders are fitted on the first
        :data:`ESTIMATION_FRACTION` of each experiment and simulated over the
        rest; the smallest order within :data:`ORDER_TOLERANCE_DB` of the
        lowest held-out simulation error wins (losses below
        :data:`EXACT_DB` count as equal: exact models), and the model is
        refitted at that order on all the data. Every candidate is realised
        from one LQ factorisation and one SVD of the estimation part, and the
        orders are searched coarse to fine (:func:`searched_orders`: every
        second order, then the neighbours of the chosen, of the best and of
        the smaller orders close to it), so
        the search costs about three fits at the order it chooses. It holds under noise, where
        the singular values have no clear gap. ``"gap"``: the largest gap of
        the singular values (:func:`gap_order`), right on noise-free data.
    max_order : int, optional
        Largest order considered when ``order`` is None (default
        ``(horizon - 1) · ny``).
    feedthrough : bool
        Estimate a direct term D (False: D = 0, as for a sampled strictly
        proper plant and an ARX model with ``nk = 1``; MATLAB's default).
    enforce_stability : bool
        When the shift estimate of A has a pole beyond |z| = :data:`STABLE_RADIUS`
        (noise pushes the lightly damped poles of a table outward), use the
        regularised estimate with the smallest regularisation that brings
        every pole inside (:func:`regularised_shift`): the default, so that no
        automatic choice hands back a model whose simulation diverges; the
        candidates of the validation are stabilised the same way and compete.
        ``stabilized_`` and :meth:`summary` say when it acted. False: an
        unstable A is kept; the validation then ranks every unstable candidate
        below every stable one, a best candidate that is unstable refitted on
        all the data gives way to the next stable one (with an
        :class:`~sysid.exceptions.UnstableModelWarning` naming both), and a
        given order whose A is unstable is reported (``spectral_radius_``,
        :class:`~sysid.exceptions.UnstableModelWarning`).
    noise_model : bool
        Estimate the Kalman gain K (False: K = 0, an output-error model whose
        one-step prediction is its simulation).
    covariance : bool
        Keep the parameter covariance (one prediction-error Jacobian at the
        estimate, MATLAB's ``EstimateCovariance``), which gives
        :meth:`frequency_response_std`. It is the covariance a
        prediction-error estimate near this one would have, not the subspace
        estimate's own scatter, which can be smaller or larger (on the
        three-storey frame's modes both were measured;
        :func:`sysid.modal.bootstrap_modes` gives the estimate's own). Off by
        default: it costs more than the subspace fit itself.

    Attributes
    ----------
    A_, B_, C_, D_, K_ : ndarray
        The innovations form (:mod:`estimators.statespace`).
    noise_covariance_ : ndarray (ny, ny)
        Covariance of the innovations e(t).
    order_ : int
        The number of states fitted.
    singular_values_ : ndarray
        Singular values of ``W_1 O_i W_2`` (normalised by the number of
        Hankel columns), whose gap reveals the order.
    stabilized_ : bool
        True when ``enforce_stability`` replaced an unstable A.
    kalman_note_ : str
        How K was obtained (or why it is zero).
    weighting_ : str
        The weighting used (``weighting``, or the one ``"auto"`` chose).
    validation_losses_ : dict
        ``{weighting: ndarray}`` of held-out simulation losses (dB): per order
        1..len when the order was chosen by validation (NaN for an order the
        coarse-to-fine search did not visit, :func:`searched_orders`; +inf for
        an unstable or diverged candidate); the one loss of each weighting at
        its order when only the weighting was (``"auto"`` with a given order or
        the gap rule); empty when neither was.
    order_note_ : str
        How the order and weighting were chosen, in words.
    initial_states_ : list of ndarray (n,)
        The initial state of each training experiment, estimated with B and D.
    parameter_covariance_ : ndarray
        With ``covariance=True``: the prediction-error covariance of the
        innovations form at this estimate (:func:`estimators.ss_pem.covariance`),
        from which :meth:`frequency_response_std` follows.
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
        "check_regressors_no_decision_function",
        "check_estimators_nan_inf",
        "check_n_features_in_after_fitting",
        "check_estimators_dtypes",
        "check_fit2d_1feature",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"order": 1, "horizon": 2}

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    def __init__(
        self,
        order: int | None = None,
        horizon: int = 20,
        weighting: str = "cva",
        max_order: int | None = None,
        feedthrough: bool = False,
        enforce_stability: bool = True,
        noise_model: bool = True,
        order_selection: str = "validation",
        covariance: bool = False,
    ) -> None:
        self.covariance = covariance
        self.order = order
        self.horizon = horizon
        self.weighting = weighting
        self.order_selection = order_selection
        self.max_order = max_order
        self.feedthrough = feedthrough
        self.enforce_stability = enforce_stability
        self.noise_model = noise_model

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, an LTI model, fitted by a subspace method; order, horizon, max_order."""
        return dataclasses.replace(
            state_space_tags(super().__sysid_tags__()),
            error_criterion="subspace",
            order_params=("order", "horizon", "max_order"),
        )

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"order": 4, "horizon": 8}, {"horizon": 8, "weighting": "cva"}]

    def _validate_params(self) -> None:
        def integer(name: str, low: int, value: object) -> None:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")

        if self.order is not None:
            integer("order", 1, self.order)
        integer("horizon", 2, self.horizon)
        if self.max_order is not None:
            integer("max_order", 1, self.max_order)
        if self.weighting not in ("auto", *WEIGHTINGS):
            raise ValueError(
                f"weighting must be one of {['auto', *WEIGHTINGS]}; got {self.weighting!r}"
            )
        if self.order_selection not in ORDER_SELECTIONS:
            raise ValueError(
                f"order_selection must be one of {list(ORDER_SELECTIONS)}; "
                f"got {self.order_selection!r}"
            )
        for name in ("feedthrough", "enforce_stability", "noise_model", "covariance"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be True or False; got {getattr(self, name)!r}")

    # ------------------------------------------------------------------ fit
    def _fit(self, experiments: list[IOData]) -> None:
        i = int(self.horizon)
        first = experiments[0]
        m, ny = first.n_inputs, first.n_outputs
        limit = (i - 1) * ny
        if self.order is not None and self.order > limit:
            raise ValueError(
                f"order = {self.order} needs horizon > order / ny + 1 = {self.order / ny + 1:g}: "
                f"with horizon = {i} and {ny} outputs the order can be at most {limit}"
            )
        short = [k for k, e in enumerate(experiments) if e.n_samples <= 2 * i]
        if short:
            raise ValueError(
                f"N4SID(horizon={i}) needs more than {2 * i} samples per experiment; experiments "
                f"{short} have n_samples = "
                + ", ".join(str(experiments[k].n_samples) for k in short)
            )
        cols = sum(e.n_samples - 2 * i + 1 for e in experiments)
        rows = 2 * i * (m + ny)
        if cols < rows:
            raise ValueError(
                f"N4SID(horizon={i}) on {m} inputs and {ny} outputs builds Hankel matrices of "
                f"{rows} rows; the data give only {cols} columns (need at least {rows}): give "
                "more data or a shorter horizon"
            )
        top = limit if self.max_order is None else min(int(self.max_order), limit)
        self.validation_losses_: dict[str, np.ndarray] = {}
        self._validated_orders: dict[str, list[int]] = {}
        ranked = self._choose(experiments, i, m, ny, top)
        L = self._lq(experiments, i)
        svds: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        refused: list[tuple[_Candidate, float]] = []
        for candidate in ranked:
            w = candidate.weighting
            if w not in svds:
                svds[w] = self._weighted_svd(L, i, m, ny, w)
            s, U1, W1_inv = svds[w]
            n = gap_order(s, top) if candidate.order is None else candidate.order
            fit = self._realise(experiments, s, U1, W1_inv, n, ny)
            if fit.stable or candidate is ranked[-1]:
                break
            refused.append((candidate, _radius(fit.A)))
        self.weighting_ = w
        self.singular_values_ = s
        if refused:
            self._say_refused(refused, candidate)
        if fit.B is None:
            bad = next(k for k, imp in enumerate(fit.impulses) if not _bounded(imp))
            raise ValueError(
                f"N4SID: the identified A (order {n}, largest pole |z| = {_radius(fit.A):.4g}) "
                f"is unstable enough that C Aᵗ overflows (grows past {GROWTH_LIMIT:.0e}) over the "
                f"{experiments[bad].n_samples} samples of experiment {bad}, so B and D "
                "cannot be fitted; use enforce_stability=True, another order or horizon"
            )
        assert fit.D is not None and fit.residuals is not None and fit.x0s is not None
        outputs = [np.asarray(e.y, dtype=np.float64) for e in experiments]
        self.order_ = n
        self.stabilized_ = fit.stabilized
        self.A_, self.B_, self.C_, self.D_ = fit.A, fit.B, fit.C, fit.D
        self.K_, self.noise_covariance_, self.kalman_note_ = self._kalman_gain(
            fit.residuals, outputs, fit.impulses
        )
        self.initial_states_ = fit.x0s
        if self.covariance:
            self._keep_covariance(experiments)
        self._calibrate_window(experiments, fit.x0s)

    def _say_refused(self, refused: list[tuple[_Candidate, float]], used: _Candidate) -> None:
        """Warn that the best candidates are unstable refitted on all the data; say what is used."""
        names = ", ".join(f"{c.describe()} (|z| = {r:.4g})" for c, r in refused)
        self.order_note_ += (
            f"; refitted on all the data {names} {'is' if len(refused) == 1 else 'are'} "
            f"unstable, so {used.describe()} is used"
        )
        warnings.warn(
            f"N4SID: the best held-out candidate{'s' * (len(refused) > 1)} {names} "
            f"{'is' if len(refused) == 1 else 'are'} unstable when refitted on all the data; the "
            f"next stable candidate, {used.describe()}, is used (enforce_stability=True keeps the "
            "best candidate and pulls its poles inside the unit circle)",
            UnstableModelWarning,
            stacklevel=5,
        )

    def _keep_covariance(self, experiments: list[IOData]) -> None:
        """The prediction-error covariance at this estimate (:func:`ss_pem.covariance`)."""
        ny, nu = self.C_.shape[0], self.B_.shape[1]
        layout = ss_pem.Parameters(
            self.order_, nu, ny, bool(self.feedthrough), bool(self.noise_model),
            len(experiments), True,
        )  # fmt: skip
        data = [(np.asarray(e.y, np.float64), np.asarray(e.u, np.float64)) for e in experiments]
        theta = layout.pack(self.A_, self.B_, self.C_, self.D_, self.K_, self.initial_states_)
        variance = float(np.mean(np.var(np.vstack([y for y, _ in data]), axis=0)))
        weight = ss_pem.whitening(self.noise_covariance_, variance)
        with threadpool_limits(1):
            self.parameter_covariance_, _ = ss_pem.covariance(layout, theta, data, weight)
        self._layout = layout

    def _realise(
        self,
        experiments: list[IOData],
        s: np.ndarray,
        U1: np.ndarray,
        W1_inv: np.ndarray,
        n: int,
        ny: int,
    ) -> _Realisation:
        """A, C from the first n singular directions; B, D and initial states by least squares."""
        gamma = (W1_inv @ U1[:, :n]) * np.sqrt(s[:n])
        A, C, c = self._shift(gamma, ny)
        stabilized = c > 0
        inputs = [np.asarray(e.u, dtype=np.float64) for e in experiments]
        outputs = [np.asarray(e.y, dtype=np.float64) for e in experiments]
        impulses = [impulse_matrices(A, C, e.n_samples) for e in experiments]
        if not all(_bounded(imp) for imp in impulses):
            return _Realisation(A, C, None, None, None, None, impulses, stabilized)
        B, D, residuals, x0s = self._output_lsq(A, C, inputs, outputs, self.feedthrough, impulses)
        return _Realisation(A, C, B, D, residuals, x0s, impulses, stabilized)

    def _choose(
        self, experiments: list[IOData], i: int, m: int, ny: int, top: int
    ) -> list[_Candidate]:
        """The candidates to refit on all the data, best first (class doc).

        One candidate (the weighting and the order, None for the gap rule)
        when nothing is validated. Otherwise the validated candidates in the
        order of their held-out simulation losses, parsimony first
        (:func:`_parsimonious`), every candidate with an unstable A after every
        stable one: with ``enforce_stability`` their poles were pulled in
        (:func:`regularised_shift`) and they compete; without it they are
        never simulated (their simulation diverges) and come last.
        """
        given = None if self.order is None else int(self.order)
        validate_order = given is None and self.order_selection == "validation"
        if self.weighting != "auto" and not validate_order:
            self.order_note_ = "given" if given is not None else "largest singular-value gap"
            return [_Candidate(str(self.weighting), given)]
        cut = [int(e.n_samples * ESTIMATION_FRACTION) for e in experiments]
        short = [k for k, (e, c) in enumerate(zip(experiments, cut, strict=True))
                 if c <= 2 * i or e.n_samples - c < 1]  # fmt: skip
        cols = sum(c - 2 * i + 1 for c in cut)
        if short or cols < 2 * i * (m + ny):
            return [self._unvalidated(i, given)]
        candidates = self._validated(experiments, cut, i, m, ny, top, given, validate_order)
        ranked = _ranked(candidates)
        self._note_choice(candidates, ranked[0], given, validate_order)
        if not validate_order:
            ranked = [dataclasses.replace(c, order=given) for c in ranked]
        if self.enforce_stability:
            return ranked[:1]  # stable by construction: the best is refitted, poles pulled in
        return ranked

    def _unvalidated(self, i: int, given: int | None) -> _Candidate:
        """The one candidate when the estimation part is too short to fit candidates on: warned."""
        weighting = "moesp" if self.weighting == "auto" else str(self.weighting)
        warnings.warn(
            f"N4SID(horizon={i}): the first {ESTIMATION_FRACTION:.0%} of the experiments is "
            "too short to fit the candidate models on, so the order and weighting cannot be "
            f"validated; using weighting {weighting!r} and "
            + ("the given order" if given is not None else "the largest singular-value gap"),
            OrderSelectionWarning,
            stacklevel=6,
        )
        self.order_note_ = (
            "given" if given is not None else "largest singular-value gap"
        ) + " (too little data to validate)"
        return _Candidate(weighting, given)

    def _validated(
        self,
        experiments: list[IOData],
        cut: list[int],
        i: int,
        m: int,
        ny: int,
        top: int,
        given: int | None,
        validate_order: bool,
    ) -> list[_Candidate]:
        """Every candidate fitted before ``cut`` with its held-out loss, weighting by weighting.

        The orders are the given one, the gap rule's, or (``validate_order``)
        those :func:`searched_orders` visits; their losses are kept in
        ``validation_losses_``.
        """
        fitting = [e[:c] for e, c in zip(experiments, cut, strict=True)]
        L = self._lq(fitting, i)
        weightings = WEIGHTINGS if self.weighting == "auto" else (str(self.weighting),)
        candidates: list[_Candidate] = []
        for w in weightings:
            s, U1, W1_inv = self._weighted_svd(L, i, m, ny, w)
            held_out = self._held_out(experiments, cut, s, U1, W1_inv, ny)
            if given is not None or not validate_order:
                n_w = given if given is not None else gap_order(s, top)
                visited = {n_w: held_out(n_w)}
                orders = [n_w]
                losses = np.array([visited[n_w]])
            else:
                visited = searched_orders(held_out, top)
                orders = list(range(1, top + 1))
                losses = np.array([visited.get(n, math.nan) for n in orders])
            self.validation_losses_[w] = losses
            self._validated_orders[w] = orders
            for n, loss in sorted(visited.items()):
                candidates.append(_Candidate(w, n, float(loss), n not in held_out.unstable))
        return candidates

    def _note_choice(
        self,
        candidates: list[_Candidate],
        best: _Candidate,
        given: int | None,
        validate_order: bool,
    ) -> None:
        """``order_note_``: the rule of the order, how the weighting was chosen, unstable ones."""
        how = f"{ESTIMATION_FRACTION:.0%} / {1 - ESTIMATION_FRACTION:.0%} held-out simulation"
        n_unstable = sum(not c.stable for c in candidates)
        if given is not None:
            rule = "given"
        elif validate_order:
            rule = f"validation: {how}, {best.loss:.1f} dB"
        else:
            rule = "largest singular-value gap"
        self.order_note_ = rule + (
            f"; weighting {best.weighting} by {how} ({best.loss:.1f} dB)"
            if self.weighting == "auto"
            else ""
        )
        if n_unstable:
            self.order_note_ += (
                f"; {n_unstable} unstable candidate{'s' * (n_unstable > 1)} ranked below the "
                "stable ones"
            )

    def _held_out(
        self,
        experiments: list[IOData],
        cut: list[int],
        s: np.ndarray,
        U1: np.ndarray,
        W1_inv: np.ndarray,
        ny: int,
    ) -> _HeldOut:
        """The held-out loss of each order of one weighting's SVD, as a function of the order."""
        return _HeldOut(lambda n, guess: self._held_out_loss(
            experiments, cut, s, U1, W1_inv, n, ny, guess))  # fmt: skip

    def _held_out_loss(
        self,
        experiments: list[IOData],
        cut: list[int],
        s: np.ndarray,
        U1: np.ndarray,
        W1_inv: np.ndarray,
        n: int,
        ny: int,
        guess: float | None = None,
    ) -> tuple[float, float]:
        """Simulation loss (dB) over the held-out samples of the candidate fitted before ``cut``.

        Also the regularisation c of its A (:meth:`_shift`; ``guess`` starts
        its search). The loss is NaN when the candidate's A is unstable (not
        simulated: its simulation diverges). The simulation is linear in the
        initial state, B and D, so the regressors of the whole record serve
        both sides: the rows before the cut are fitted (ridge-stabilised
        normal equations, :func:`_ridge`), the rows after are the held-out
        simulation. The regressors are built in A's modal basis
        (:func:`_modal_regressors`), where they cost O(N·n), or in the
        state-space basis where that is ill conditioned.
        """
        gamma = (W1_inv @ U1[:, :n]) * np.sqrt(s[:n])
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            A, C, c = self._shift(gamma, ny, guess)
            if not np.all(np.isfinite(A)):
                return math.nan, c
            lam, T = np.linalg.eig(A)
            if np.max(np.abs(lam)) >= 1.0:
                return math.nan, c
            inputs = [np.asarray(e.u, dtype=np.float64) for e in experiments]
            phis = _modal_regressors(A, C, inputs, self.feedthrough, (lam, T))
            if phis is None:
                impulses = [impulse_matrices(A, C, e.n_samples) for e in experiments]
                if not all(_bounded(imp) for imp in impulses):
                    return math.nan, c
                phis = _regressors(A, C, inputs, impulses, self.feedthrough)
            rows = [phi[:k].reshape(k * ny, -1) for phi, k in zip(phis, cut, strict=True)]
            targets = [np.asarray(e.y[:k], dtype=np.float64).reshape(-1)
                       for e, k in zip(experiments, cut, strict=True)]  # fmt: skip
            theta = _ridge(
                rows[0] if len(rows) == 1 else np.vstack(rows),
                targets[0] if len(targets) == 1 else np.concatenate(targets),
            )
            err = power = 0.0
            for phi, e, k in zip(phis, experiments, cut, strict=True):
                y = np.asarray(e.y[k:], dtype=np.float64)
                r = y - (phi[k:] @ theta)
                err += float(np.sum(r**2))
                power += float(np.sum((y - y.mean(axis=0)) ** 2))
        if not math.isfinite(err) or power <= 0:
            return math.inf, c
        return 10 * math.log10(max(err / power, 1e-300)), c

    def _lq(self, experiments: list[IOData], i: int) -> np.ndarray:
        """L of the LQ factorisation of ``H = [U_f; U_p; Y_p; Y_f] / √j``.

        ``L Lᵀ = H Hᵀ``: the Cholesky factor of the Gram (correlation) matrix,
        SLICOT's default, computed from the data without forming H
        (:func:`_hankel_gram`), when its condition number is at most
        :data:`GRAM_CONDITION` (its round-off, cond · eps <= 1e-4 of the
        largest singular value, sits far below any sensor noise); otherwise
        the QR factor of Hᵀ (noise-free data: exact to round-off), in which
        the input rows that depend on the rows before them add no direction
        (:func:`_lq_of_rows`).
        """
        m, ny = experiments[0].n_inputs, experiments[0].n_outputs
        ch = m + ny
        order = np.concatenate(
            [np.add.outer(np.arange(i, 2 * i) * ch, np.arange(m)).ravel(),  # U_f
             np.add.outer(np.arange(i) * ch, np.arange(m)).ravel(),  # U_p
             np.add.outer(np.arange(i) * ch, m + np.arange(ny)).ravel(),  # Y_p
             np.add.outer(np.arange(i, 2 * i) * ch, m + np.arange(ny)).ravel()]  # Y_f
        )  # fmt: skip
        cols = sum(e.n_samples - 2 * i + 1 for e in experiments)
        signals = [
            np.ascontiguousarray(np.hstack([e.u, e.y]), dtype=np.float64) for e in experiments
        ]
        gram = sum(_hankel_gram(w, 2 * i, w.shape[0] - 2 * i + 1) for w in signals)
        gram = np.asarray(gram)[np.ix_(order, order)] / cols
        try:
            U = scipy.linalg.cholesky(gram, lower=False, check_finite=False)
            rcond, info = scipy.linalg.lapack.dpocon(U, np.abs(gram).sum(axis=0).max())
            if info == 0 and rcond > 0 and 1.0 / rcond <= GRAM_CONDITION:
                return U.T
        except np.linalg.LinAlgError:
            pass
        blocks = []
        for e in experiments:
            j = e.n_samples - 2 * i + 1
            U = _hankel(np.asarray(e.u, dtype=np.float64), 2 * i, j)
            Y = _hankel(np.asarray(e.y, dtype=np.float64), 2 * i, j)
            mi, li = e.n_inputs * i, e.n_outputs * i
            blocks.append(np.vstack([U[mi:], U[:mi], Y[:li], Y[li:]]))
        H = np.hstack(blocks)
        H /= math.sqrt(H.shape[1])
        return _lq_of_rows(H, checked=2 * m * i)

    def _weighted_svd(
        self, L: np.ndarray, i: int, m: int, ny: int, weighting: str
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Singular values and left vectors of ``W_1 O_i W_2``, and ``W_1⁻¹``."""
        mi, li = m * i, ny * i
        p = mi + (mi + li)  # end of the past rows
        L21, L22 = L[mi:p, :mi], L[mi:p, mi:p]
        L32, L33 = L[p:, mi:p], L[p:, p:]
        W1_inv = np.eye(li)
        if weighting == "moesp":
            target = L32
        elif weighting == "n4sid":
            target = L32 @ np.linalg.pinv(L22) @ np.hstack([L21, L22])
        else:  # cva: W1 = (Y_f Π⊥ Y_fᵀ + ε I)^(-1/2), ε = CVA_REGULARISATION of its largest
            # eigenvalue: on noise-free data Y_f Π⊥ Y_fᵀ is singular to round-off, and an
            # unregularised inverse root would scale the round-off directions of O_i up to
            # canonical correlations of order one; under any sensor noise ε changes nothing
            cov = L32 @ L32.T + L33 @ L33.T
            w, V = np.linalg.eigh(cov)
            w = np.maximum(w, 0.0) + CVA_REGULARISATION * max(float(w.max()), 1e-300)
            root = np.sqrt(w)
            W1 = (V / root) @ V.T
            W1_inv = (V * root) @ V.T
            target = W1 @ L32
        U1, s, _ = np.linalg.svd(target, full_matrices=False)
        return s, U1, W1_inv

    def _shift(
        self, gamma: np.ndarray, ny: int, guess: float | None = None
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """C and A of Γᵢ, and the regularisation c that pulled an unstable A in (0: none).

        With ``enforce_stability`` an A with a pole beyond :data:`STABLE_RADIUS`
        is replaced by :func:`regularised_shift`'s (``guess`` starts its search).
        """
        C = gamma[:ny].copy()
        if self.enforce_stability:
            A, c = regularised_shift(gamma[:-ny], gamma[ny:], guess=guess)
            return A, C, c
        A = np.linalg.lstsq(gamma[:-ny], gamma[ny:], rcond=None)[0]
        return A, C, 0.0

    def _output_lsq(
        self,
        A: np.ndarray,
        C: np.ndarray,
        signals: list[np.ndarray],
        targets: list[np.ndarray],
        feedthrough: bool,
        impulses: list[np.ndarray],
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]:
        """Least squares for G (and D) in ``r(t) = C Aᵗ x₀ + Σ C A^{t-1-τ} G s(τ) + D s(t)``.

        One initial state per experiment is estimated with them
        (:func:`_regressors`). Returns ``(G, D, residuals, initial states)``.
        """
        n, ny = A.shape[0], C.shape[0]
        m = signals[0].shape[1]
        phis = _regressors(A, C, signals, impulses, feedthrough)
        phi_all = np.vstack([phi.reshape(phi.shape[0] * ny, -1) for phi in phis])
        target_all = np.concatenate([t.reshape(-1) for t in targets])
        theta, rank = least_squares(phi_all, target_all)
        if rank < phi_all.shape[1]:
            warnings.warn(
                f"N4SID: the least-squares problem for B, D and the initial states has rank "
                f"{rank} < {phi_all.shape[1]} unknowns: the data do not excite every state; "
                "the minimum-norm solution is used",
                RankDeficientWarning,
                stacklevel=5,
            )
        resid = (target_all - phi_all @ theta).reshape(-1, ny)
        bounds = np.cumsum([0] + [sig.shape[0] for sig in signals])
        n_x0 = n * len(signals)
        G = theta[n_x0 : n_x0 + n * m].reshape(n, m)
        D = theta[n_x0 + n * m :].reshape(ny, m) if feedthrough else np.zeros((ny, m))
        residuals = [resid[bounds[k] : bounds[k + 1]] for k in range(len(signals))]
        x0s = [theta[k * n : (k + 1) * n] for k in range(len(signals))]
        return G, D, residuals, x0s

    def _kalman_gain(
        self, residuals: list[np.ndarray], outputs: list[np.ndarray], impulses: list[np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray, str]:
        """K of the noise model ``H = C (zI - A)⁻¹ K + I`` from what the simulation leaves.

        The simulation residual ``r = y - ŷ_sim`` is the noise ``H e``. A
        long vector autoregression of r (order ``horizon``, pooled over the
        experiments), ``r(t) = Σ_k a_k r(t-k) + ê(t)``, estimates the noise
        model ``H(q) = (I - Σ a_k q⁻ᵏ)⁻¹`` and the innovations ê. The
        innovations form's impulse response is ``h_t = C A^{t-1} K``
        (t ≥ 1), linear in K: K is the least-squares fit of the
        autoregression's ``h_t`` over the record's length. With white
        innovations that is the regression of ``r - ê`` on the innovations'
        state-space regressors in expectation (the two-stage estimate of
        Hannan and Rissanen; the weight ``Σ_e^½`` that expectation puts on
        the right of each ``h_t`` does not change a least-squares solution
        whose regressor is the same for every column), at the cost of one
        small least-squares problem. An autoregression whose impulse response
        grows gives K = 0 with a warning.
        White output noise gives K ≈ 0 — a predictor no worse than the
        simulation. A K whose predictor ``A - K C`` is unstable is replaced by
        the stabilising Kalman gain of the same noise spectrum (discrete
        Riccati equation).
        """
        A, C = self.A_, self.C_
        n, ny = A.shape[0], C.shape[0]
        zero = np.zeros((n, ny))
        r_all = np.vstack(residuals)
        power = float(np.mean(r_all**2))
        scale = max(float(np.mean(np.vstack(outputs) ** 2)), 1e-300)
        if not self.noise_model:
            return zero, np.cov(r_all.T).reshape(ny, ny), "noise_model=False: K = 0"
        if power <= 1e-14 * scale:
            cov = r_all.T @ r_all / len(r_all)
            return zero, cov, "K = 0: the simulation residuals are zero to round-off"
        coef, cov = _residual_autoregression(residuals, int(self.horizon), ny)
        longest = max(impulses, key=len)
        with np.errstate(all="ignore"):
            h = _autoregression_impulse(np.ascontiguousarray(coef), len(longest))
        half = len(h) // 2
        if not _bounded(h) or np.max(np.abs(h[half:])) > np.max(np.abs(h[1 : half + 1])):
            warnings.warn(
                "N4SID: the long autoregression of the simulation residuals is unstable (its "
                "impulse response grows), so it gives no noise model; K = 0, so one-step "
                "prediction equals simulation",
                UnstableModelWarning,
                stacklevel=5,
            )
            return zero, cov, "K = 0: the residuals' autoregression is unstable"
        K = least_squares(longest[:-1].reshape(-1, n), h[1:].reshape(-1, ny))[0]
        note = "K fitted to the impulse response of a long autoregression of the residuals"
        if np.max(np.abs(np.linalg.eigvals(A - K @ C))) >= 1.0:
            try:
                K, cov = _stabilising_gain(A, C, K, cov)
                note += "; made stabilising by the Riccati equation"
            except (np.linalg.LinAlgError, ValueError) as exc:
                warnings.warn(
                    f"N4SID: the noise model's predictor is unstable and the Riccati equation "
                    f"has no stabilising solution ({exc}); K = 0, so one-step prediction "
                    "equals simulation",
                    UnstableModelWarning,
                    stacklevel=5,
                )
                return zero, cov, f"K = 0: no stabilising Kalman gain ({exc})"
        return K, cov, note

    def _initial_window(self) -> int:
        n, ny = self.A_.shape[0], self.C_.shape[0]
        return max(10, 2 * math.ceil(n / ny))

    # -------------------------------------------------------------- results
    def _validation_lines(self) -> list[str]:
        if not self.validation_losses_:
            return []
        orders = getattr(self, "_validated_orders", {})
        if all(len(o) > 1 for o in orders.values()):
            lines = ["  held-out simulation loss (dB) by order 1, 2, ...:"]
            lines += [f"    {w:>5}: {_loss_row(v)}" for w, v in self.validation_losses_.items()]
            return lines
        return ["  held-out simulation loss (dB) of each weighting:"] + [
            f"    {w:>5} (order {orders[w][0]}): {_loss_row(v)}"
            for w, v in self.validation_losses_.items()
        ]

    def summary(self) -> str:
        """The order, the singular values around it, stability and the noise model.

        Returns
        -------
        str
            The weighting, horizon and order, the singular values relative to the
            largest, the feedthrough and Kalman notes, stability and excitation.
        """
        self._check_fitted()
        s = self.singular_values_
        n = self.order_
        shown = s[: min(s.size, max(2 * n, n + 6))]
        marks = [
            f"{k + 1:>3}  {v / s[0]:.3e}" + ("   <- order" if k + 1 == n else "")
            for k, v in enumerate(shown)
        ]
        lines = [
            "N4SID state-space model (innovations form)",
            f"  weighting: {self.weighting_}, horizon: {self.horizon}, order: {n} "
            f"({self.order_note_})",
            *self._validation_lines(),
            f"  inputs: {list(self.input_names_)}, outputs: {list(self.output_names_)}, "
            f"dt = {self.dt_} s",
            f"  feedthrough D: {'estimated' if self.feedthrough else 'zero'}; {self.kalman_note_}",
            "  singular values (relative to the largest):",
            *("    " + m for m in marks),
            f"  {self._stability_line()}" + (" (stability enforced)" if self.stabilized_ else ""),
            f"  Excitation: {self.excitation_.summary()}.",
        ]
        return "\n".join(lines)


def _loss_row(losses: np.ndarray) -> str:
    """Held-out losses in a row: ``·`` for an order not visited, ``inf`` for an unstable one."""
    return " ".join(
        "     ·" if math.isnan(v) else "   inf" if not math.isfinite(v) else f"{v:6.1f}"
        for v in losses
    )


def singular_value_plot(model: N4SID, ax: Any = None) -> Any:
    """The singular values of a fitted :class:`N4SID` on a log scale, the chosen order marked."""
    from matplotlib.figure import Figure

    model._check_fitted()
    fig = None
    if ax is None:
        fig = Figure(figsize=(6, 3.5), layout="constrained")
        ax = fig.subplots()
    s = model.singular_values_ / model.singular_values_[0]
    k = np.arange(1, s.size + 1)
    ax.semilogy(k, s, "o-", ms=3, lw=0.8)
    ax.axvline(model.order_ + 0.5, color="tab:red", ls="--", lw=1, label=f"order {model.order_}")
    ax.set_xlabel("index")
    ax.set_ylabel("singular value / largest")
    ax.set_title(f"N4SID ({model.weighting_}, horizon {model.horizon}) singular values")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    return fig if fig is not None else ax.figure
