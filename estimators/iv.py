"""Instrumental-variable ARX identification, in the IV4 manner of Ljung.

Least squares on the CAR/ARX equation ``y(k) = φ(k)ᵀθ + ξ(k)`` (seed Eq. 16)
is biased as soon as ξ is not white: φ(k) holds past outputs, which are
correlated with a coloured ξ. An instrumental-variable estimate replaces
φ in the normal equations by instruments ζ that are correlated with φ but
not with the noise,

.. math::

    \\hat\\theta = \\Big[\\sum_k \\zeta(k)\\,\\varphi(k)^T\\Big]^{-1}
                 \\sum_k \\zeta(k)\\, y(k),

and is consistent for any noise uncorrelated with the inputs (open loop).
The *IV4* procedure (Ljung, *System Identification*, 2nd ed., Sec. 15.3;
MATLAB ``iv4``) makes the instruments nearly optimal in four steps:

1. θ₁ by least squares (ARX);
2. instruments from the noise-free simulation ``x = A₁⁻¹B₁ u``: ζ is φ with
   ``y`` replaced by ``x``; θ₂ by IV;
3. an autoregression ``L(q) w = e`` of the equation error
   ``w = A₂ y - B₂ u`` (order ``na + nb`` per output) models the noise colour;
4. instruments from θ₂'s simulation; ζ, φ and y all filtered by L; θ₃ by IV.

The model is an ARX model (:class:`~estimators.polynomial.PolynomialModel`):
prediction, export and the frequency response are those of ARX.
"""

from __future__ import annotations

import dataclasses
import itertools
import warnings
from typing import Any

import numpy as np
import scipy.signal
import scipy.stats

from estimators.polynomial import PolynomialModel
from estimators.regressor import ARXStructure, check_rows, structure_size
from sysid import lti
from sysid.data import IOData
from sysid.exceptions import RankDeficientWarning
from sysid.tags import EstimatorTags

__all__ = ["IV", "iv4"]

#: Largest order of the noise prefilter L of step 3.
MAX_PREFILTER_ORDER = 30


@dataclasses.dataclass(frozen=True)
class IVSolution:
    """What :func:`iv4` returns: θ, the covariance of each output's θ, residuals, notes."""

    theta: np.ndarray
    covariances: list[np.ndarray]
    residuals: np.ndarray
    notes: tuple[str, ...]


def _stable_for_instruments(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, str]:
    """A with its poles pulled inside radius 0.99 when unstable (instruments only)."""
    F, *_ = lti.state_space_matrices(A, B)
    radius = float(np.max(np.abs(np.linalg.eigvals(F)))) if F.size else 0.0
    if radius < 0.999:
        return A, ""
    rho = 0.99 / radius  # A(q/ρ): every pole z becomes ρ z
    scaled = A * (rho ** np.arange(A.shape[0]))[:, None, None]
    return scaled, f"instrument model unstable (|z| = {radius:.4g}): poles scaled by {rho:.4g}"


def _instruments(
    struct: ARXStructure, theta: np.ndarray, experiments: list[IOData]
) -> tuple[np.ndarray, str]:
    """ζ: the regressor with every output replaced by the model's noise-free simulation."""
    A, B = struct.polynomials(theta)
    A, note = _stable_for_instruments(A, B)
    sims = [e.replace(y=lti.simulate(A, B, e.u)) for e in experiments]
    zeta, _, _ = struct.stacked_regressor(sims)
    return zeta, note


def _iv_solve(
    zeta: np.ndarray, phi: np.ndarray, y: np.ndarray, where: str
) -> tuple[np.ndarray, np.ndarray]:
    """``θ = (ζᵀΦ)⁻¹ ζᵀy`` (minimum norm, with a warning, when singular); also ``(ζᵀΦ)⁺``."""
    gram = zeta.T @ phi
    nz = np.linalg.norm(zeta, axis=0)
    nphi = np.linalg.norm(phi, axis=0)
    nz, nphi = np.where(nz > 0, nz, 1.0), np.where(nphi > 0, nphi, 1.0)
    scaled = gram / np.outer(nz, nphi)  # ζᵀΦ = D_ζ S D_φ
    u, s, vt = np.linalg.svd(scaled)
    tol = s[0] * max(scaled.shape) * 1e3 * np.finfo(float).eps if s.size else 0.0
    rank = int(np.sum(s > tol))
    if rank < gram.shape[0]:
        warnings.warn(
            f"{where}: the instrument matrix ζᵀΦ has rank {rank} < {gram.shape[0]} parameters "
            "(inputs that do not excite every parameter, or orders above the system's); the "
            "minimum-norm solution is used",
            RankDeficientWarning,
            stacklevel=5,
        )
    inv = ((vt[:rank].T / s[:rank]) @ u[:, :rank].T) / np.outer(nphi, nz)
    return inv @ (zeta.T @ y), inv


def _ar_fit(w: np.ndarray, order: int) -> np.ndarray:
    """Coefficients ``[1, l_1, ..., l_n]`` of the least-squares autoregression ``L(q) w = e``."""
    n = w.size
    order = min(order, max(0, n // 10))
    if order == 0:
        return np.ones(1)
    lags = np.column_stack([w[order - k : n - k] for k in range(1, order + 1)])
    coef = np.linalg.lstsq(lags, w[order:], rcond=None)[0]
    poly = np.concatenate([[1.0], -coef])
    roots = np.roots(poly)
    if (
        roots.size and np.max(np.abs(roots)) >= 1.0
    ):  # a prefilter must be stable (and minimum phase)
        roots = np.where(np.abs(roots) >= 1.0, 0.99 / np.conj(roots), roots)
        poly = np.real(np.poly(roots))
    return poly


def _filter_rows(x: np.ndarray, poly: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """FIR filter ``L(q) x`` along the rows inside each experiment (zero initial conditions)."""
    out = np.empty_like(x)
    for a, b in itertools.pairwise(offsets):
        out[a:b] = scipy.signal.lfilter(poly, [1.0], x[a:b], axis=0)
    return out


def iv4(struct: ARXStructure, experiments: list[IOData], where: str = "IV") -> IVSolution:
    """θ of ``struct`` from ``experiments`` by the four IV4 steps (module docstring).

    Returns θ (n_columns, ny) with zeros outside the structure, the
    asymptotic covariance of each output's free parameters (in
    ``struct.free`` order), the unfiltered equation errors and notes.
    """
    phi, Y, offsets = struct.stacked_regressor(experiments)
    notes: list[str] = []
    # step 1: least squares
    theta1 = np.zeros((struct.n_columns, struct.ny))
    for i in range(struct.ny):
        cols = np.flatnonzero(struct.free[:, i])
        theta1[cols, i] = np.linalg.lstsq(phi[:, cols], Y[:, i], rcond=None)[0]
    # step 2: instruments from the least-squares model
    zeta, note = _instruments(struct, theta1, experiments)
    notes += [note] if note else []
    theta2 = np.zeros_like(theta1)
    for i in range(struct.ny):
        cols = np.flatnonzero(struct.free[:, i])
        theta2[cols, i] = _iv_solve(zeta[:, cols], phi[:, cols], Y[:, i], where)[0]
    # steps 3 and 4: noise prefilter, instruments from the IV model
    zeta, note = _instruments(struct, theta2, experiments)
    notes += [note] if note else []
    w = Y - phi @ theta2
    theta = np.zeros_like(theta1)
    covariances = []
    for i in range(struct.ny):
        cols = np.flatnonzero(struct.free[:, i])
        order = min(MAX_PREFILTER_ORDER, cols.size)
        L = _ar_fit(w[:, i], order)
        zf = _filter_rows(zeta[:, cols], L, offsets)
        pf = _filter_rows(phi[:, cols], L, offsets)
        yf = _filter_rows(Y[:, [i]], L, offsets)[:, 0]
        est, inv = _iv_solve(zf, pf, yf, where)
        theta[cols, i] = est
        e = yf - pf @ est
        sigma2 = float(e @ e) / max(1, e.size - cols.size)
        covariances.append(sigma2 * inv @ (zf.T @ zf) @ inv.T)
    return IVSolution(theta, covariances, Y - phi @ theta, tuple(notes))


class IV(PolynomialModel):
    """MIMO ARX model estimated by instrumental variables (IV4; module docstring).

    Parameters
    ----------
    na, nb, nk : int or array_like
        Orders as for :class:`~estimators.ARX` (seed Eq. 14's p, q + 1, d).
    structure : {"full", "diagonal"}
        Full matrix polynomial A or MATLAB's per-output form.

    Attributes
    ----------
    theta_, A_, B_, free_, regressor_names_, structure_ :
        As for :class:`~estimators.ARX`.
    std_errors_ : ndarray (n_columns, ny)
        Asymptotic standard errors of θ (NaN outside the structure).
    noise_covariance_ : ndarray (ny, ny)
        Covariance of the equation errors.
    notes_ : tuple of str
        What the estimate had to work around (an unstable instrument model).
    """

    def __init__(self, na: Any = 4, nb: Any = 4, nk: Any = 1, structure: str = "full") -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.structure = structure

    def __sysid_tags__(self) -> EstimatorTags:
        """An ARX model estimated by instrumental variables."""
        return dataclasses.replace(
            super().__sysid_tags__(), error_criterion="instrumental variables"
        )

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"na": 2, "nb": 2, "nk": 1}, {"na": 2, "nb": 2, "structure": "diagonal"}]

    def _validate_params(self) -> None:
        self._check_structure_params()

    def _fit(self, experiments: list[IOData]) -> None:
        first = experiments[0]
        size = structure_size(
            self.na, self.nb, self.nk, first.n_outputs, first.n_inputs, self.structure
        )
        check_rows(size, experiments)
        struct = self._make_structure(first)
        sol = iv4(struct, experiments, where=type(self).__name__)
        self._set_theta(struct, sol.theta)
        se = np.full(sol.theta.shape, np.nan)
        for i, cov in enumerate(sol.covariances):
            se[np.flatnonzero(struct.free[:, i]), i] = np.sqrt(np.maximum(np.diag(cov), 0.0))
        self.std_errors_ = se
        self.noise_covariance_ = sol.residuals.T @ sol.residuals / sol.residuals.shape[0]
        self.notes_ = sol.notes

    def summary(self, level: float = 0.95) -> str:
        """Estimates with standard errors and ``level`` confidence intervals, per output."""
        self._check_fitted()
        z = scipy.stats.norm.ppf(0.5 + level / 2)
        lines = [
            "IV4 instrumental-variable ARX model",
            f"  orders na = {np.asarray(self.na).tolist()}, nb = {np.asarray(self.nb).tolist()}, "
            f"nk = {np.asarray(self.nk).tolist()} ({self.structure}); dt = {self.dt_} s",
        ]
        for i, out in enumerate(self.output_names_):
            lines.append(f"  output {out}:")
            lines.append(
                f"    {'regressor':<14}{'estimate':>12}{'std err':>12}   {level:.0%} interval"
            )
            for c in np.flatnonzero(self.free_[:, i]):
                est, se = self.theta_[c, i], self.std_errors_[c, i]
                lines.append(
                    f"    {self.regressor_names_[c]:<14}{est:>12.5g}{se:>12.3g}   "
                    f"[{est - z * se:.5g}, {est + z * se:.5g}]"
                )
        lines += [f"  note: {n}" for n in self.notes_]
        lines.append(f"  {self._stability_line()}")
        lines.append(f"  Excitation: {self.excitation_.summary()}.")
        return "\n".join(lines)
