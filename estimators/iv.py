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

Nothing in these steps keeps θ₃ stable: on a reduced-order model (the
dual table at na = nb = 4) or data of a nonlinear plant (cascaded tanks) the
IV equations can be solved by poles outside the unit circle, whose
simulation diverges. :class:`IV` does not hand such a θ₃ back where a stable
model fits the data (``enforce_stability``, the default). Its candidates are
the poles of each step (θ₁, θ₂, θ₃; those on or outside the unit circle
pulled in, ``A(q/ρ)``, as for the instruments), each with its numerator B
re-estimated by least squares on the **simulation** error: with A fixed the
simulated output is linear in B (the numerator step of Steiglitz and
McBride's iteration, 1965). The stable candidate that simulates the training
data best is used, provided it does better than the zero output, and an
:class:`~sysid.exceptions.UnstableModelWarning` names it: an unstable
estimate ranks below every stable candidate. ``candidates_`` lists them all;
``enforce_stability=False`` keeps θ₃ (an unstable plant).

The model is an ARX model (:class:`~estimators.polynomial.ARXStructureMixin`):
prediction, export and the frequency response are those of ARX.
"""

from __future__ import annotations

import dataclasses
import itertools
import warnings
from typing import TYPE_CHECKING, Any

import numpy as np
import scipy.signal
import scipy.stats

from estimators.polynomial import ARXStructureMixin, polynomial_tags
from estimators.regressor import ARXStructure, check_rows, structure_size
from sysid import lti
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import RankDeficientWarning, UnstableModelWarning
from sysid.model_selection import relative_error_db
from sysid.models.stability import MARGINAL_TOLERANCE
from sysid.tags import EstimatorTags

if TYPE_CHECKING:  # pandas is slow to import: only where used
    import pandas as pd

__all__ = ["IV", "iv4"]

#: Largest order of the noise prefilter L of step 3.
MAX_PREFILTER_ORDER = 30
#: Radius into which the poles of an unstable model are pulled (instruments, stable candidates).
STABLE_RADIUS = 0.99


@dataclasses.dataclass(frozen=True)
class IVSolution:
    """What :func:`iv4` returns: θ, the covariance of each output's θ, residuals, notes."""

    theta: np.ndarray
    covariances: list[np.ndarray]
    residuals: np.ndarray
    notes: tuple[str, ...]
    #: θ₁ (least squares) and θ₂ (first IV) of steps 1 and 2; θ₃ is ``theta``.
    steps: tuple[np.ndarray, ...] = ()


def _spectral_radius(A: np.ndarray, B: np.ndarray) -> float:
    """The largest pole magnitude |z| of ``A(q) y = B(q) u``."""
    poles = lti.poles(A, B)
    return float(np.max(np.abs(poles))) if poles.size else 0.0


def _pulled_inside(A: np.ndarray, radius: float) -> tuple[np.ndarray, float]:
    """``A(q/ρ)`` with ρ = STABLE_RADIUS / radius: every pole z becomes ρ z; also ρ."""
    rho = STABLE_RADIUS / radius
    return A * (rho ** np.arange(A.shape[0]))[:, None, None], rho


def _stable_for_instruments(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, str]:
    """A with its poles pulled inside radius 0.99 when unstable (instruments only)."""
    radius = _spectral_radius(A, B)
    if radius < 0.999:
        return A, ""
    scaled, rho = _pulled_inside(A, radius)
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
    return IVSolution(theta, covariances, Y - phi @ theta, tuple(notes), (theta1, theta2))


@dataclasses.dataclass(frozen=True)
class _Candidate:
    """A model the fit may return: its name, θ, largest |z| and training simulation error (dB)."""

    name: str
    theta: np.ndarray
    radius: float
    simulation_db: float

    @property
    def stable(self) -> bool:
        """Every pole inside the unit circle (not marginal: :data:`MARGINAL_TOLERANCE`)."""
        return self.radius < 1.0 - MARGINAL_TOLERANCE


def _simulation_db(struct: ARXStructure, theta: np.ndarray, experiments: list[IOData]) -> float:
    """The simulation error (dB) after the initial window, as the model predicts it.

    The criterion of :func:`sysid.model_selection.simulation_loss_db`, for θ.
    """
    A, B = struct.polynomials(theta)
    k0 = struct.k0
    return relative_error_db((e.y[k0:], lti.simulate(A, B, e.u, e.y, k0)[k0:]) for e in experiments)


def _numerator_refit(
    struct: ARXStructure, theta: np.ndarray, experiments: list[IOData]
) -> tuple[np.ndarray, float]:
    """θ with its A kept and B by least squares on the simulation error; that error (dB).

    With A fixed the simulation from the measured initial window (as
    :meth:`IV.predict` simulates) is affine in B: the free response of the
    window plus Σ b·x, x the response to one coefficient of B. B is fitted to
    the outputs by least squares on those responses, over every output and
    experiment (the numerator step of Steiglitz and McBride's iteration).
    """
    A, B = struct.polynomials(theta)
    k0 = struct.k0
    entries = [
        (c, i, ch, lag)
        for c, (kind, ch, lag) in enumerate(struct.columns)
        if kind == "u"
        for i in range(struct.ny)
        if struct.free[c, i]
    ]
    refit = np.array(theta, dtype=float)
    if not entries:
        return refit, _simulation_db(struct, refit, experiments)
    features, targets = [], []
    for e in experiments:
        rest = np.zeros_like(e.y)
        free = lti.simulate(A, np.zeros_like(B), e.u, e.y, k0)
        cols = []
        for _, i, ch, lag in entries:
            unit = np.zeros_like(B)
            unit[lag, i, ch] = 1.0
            cols.append(lti.simulate(A, unit, e.u, rest, k0)[k0:].ravel())
        features.append(np.column_stack(cols))
        targets.append((e.y - free)[k0:].ravel())
    b = np.linalg.lstsq(np.vstack(features), np.concatenate(targets), rcond=None)[0]
    for (c, i, _, _), value in zip(entries, b, strict=True):
        refit[c, i] = value
    return refit, _simulation_db(struct, refit, experiments)


def _candidates(
    struct: ARXStructure, sol: IVSolution, estimate: _Candidate, experiments: list[IOData]
) -> list[_Candidate]:
    """The IV4 estimate, then each step's poles (pulled inside if not stable) with B refitted."""
    out = [
        dataclasses.replace(
            estimate, simulation_db=_simulation_db(struct, estimate.theta, experiments)
        )
    ]
    labels = ("step 1 (least squares)", "step 2 (first IV)", "IV4")
    for label, theta in zip(labels, (*sol.steps, estimate.theta), strict=True):
        A, B = struct.polynomials(theta)
        radius = _spectral_radius(A, B)
        name = f"{label} poles, B refitted on the simulation error"
        if radius >= 1.0 - MARGINAL_TOLERANCE:
            A, rho = _pulled_inside(A, radius)
            theta = struct.theta_from_polynomials(A, B)
            name = (
                f"{label} poles pulled inside (|z| = {radius:.4g} scaled by {rho:.4g}), "
                "B refitted on the simulation error"
            )
            radius *= rho  # every pole z became ρ z
        refit, db = _numerator_refit(struct, theta, experiments)
        out.append(_Candidate(name, refit, radius, db))
    return out


def _candidate_table(candidates: list[_Candidate], chosen: int) -> pd.DataFrame:
    """:attr:`IV.candidates_`: one row per candidate."""
    import pandas as pd

    return pd.DataFrame(
        {
            "candidate": [c.name for c in candidates],
            "spectral_radius": [c.radius for c in candidates],
            "simulation_db": [c.simulation_db for c in candidates],
            "chosen": [k == chosen for k in range(len(candidates))],
        }
    )


def _choose(candidates: list[_Candidate]) -> int:
    """The IV4 estimate when stable; else the stable candidate fitting best (below 0 dB).

    Unstable candidates rank below every stable one that fits the training
    data (simulates them better than the zero output); where none does, the
    IV4 estimate stays.
    """
    if candidates[0].stable:
        return 0
    fits = [k for k, c in enumerate(candidates) if c.stable and c.simulation_db < 0.0]
    return min(fits, key=lambda k: candidates[k].simulation_db) if fits else 0


class IV(Estimator, ARXStructureMixin):
    """MIMO ARX model estimated by instrumental variables (IV4; module docstring).

    Parameters
    ----------
    na, nb, nk : int or array_like
        Orders as for :class:`~estimators.ARX` (seed Eq. 14's p, q + 1, d).
    structure : {"full", "diagonal"}
        Full matrix polynomial A or MATLAB's per-output form.
    enforce_stability : bool
        Where the IV4 estimate is unstable, return the stable candidate whose
        simulation fits the training data best, with an
        :class:`~sysid.exceptions.UnstableModelWarning` that names it (module
        docstring); ``False`` returns the IV4 estimate whatever its poles.

    Attributes
    ----------
    theta_, A_, B_, free_, regressor_names_, structure_ :
        As for :class:`~estimators.ARX`.
    std_errors_ : ndarray (n_columns, ny)
        Asymptotic standard errors of θ (NaN outside the structure, and
        everywhere when a stable candidate replaced the IV4 estimate: the IV
        covariance is not that candidate's).
    noise_covariance_ : ndarray (ny, ny)
        Covariance of the equation errors.
    candidates_ : DataFrame
        The models compared: ``candidate``, ``spectral_radius``,
        ``simulation_db`` (simulation error on the training data, dB, as
        :func:`sysid.model_selection.simulation_loss_db` computes it) and
        ``chosen``. Only the IV4 estimate (``simulation_db`` NaN: not
        compared) when it is stable or ``enforce_stability`` is off.
    notes_ : tuple of str
        What the estimate had to work around (an unstable instrument model,
        an unstable IV4 estimate replaced).
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"na": 1, "nb": 1, "nk": 0}

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    def __init__(
        self,
        na: Any = 4,
        nb: Any = 4,
        nk: Any = 1,
        structure: str = "full",
        enforce_stability: bool = True,
    ) -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.structure = structure
        self.enforce_stability = enforce_stability

    def __sysid_tags__(self) -> EstimatorTags:
        """An ARX model estimated by instrumental variables."""
        return dataclasses.replace(
            polynomial_tags(super().__sysid_tags__()), error_criterion="instrumental variables"
        )

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"na": 2, "nb": 2, "nk": 1}, {"na": 2, "nb": 2, "structure": "diagonal"}]

    def _validate_params(self) -> None:
        self._check_structure_params()
        if not isinstance(self.enforce_stability, bool):
            raise TypeError(
                f"enforce_stability must be True or False; got {self.enforce_stability!r}"
            )

    def _fit(self, experiments: list[IOData]) -> None:
        first = experiments[0]
        size = structure_size(
            self.na, self.nb, self.nk, first.n_outputs, first.n_inputs, self.structure
        )
        check_rows(size, experiments)
        struct = self._make_structure(first)
        sol = iv4(struct, experiments, where=type(self).__name__)
        radius = _spectral_radius(*struct.polynomials(sol.theta))
        candidates = [_Candidate("IV4 estimate", sol.theta, radius, np.nan)]
        if self.enforce_stability and not candidates[0].stable:
            candidates = _candidates(struct, sol, candidates[0], experiments)
        chosen = _choose(candidates)
        self.candidates_ = _candidate_table(candidates, chosen)
        notes = sol.notes
        se = np.full(sol.theta.shape, np.nan)
        if chosen == 0:
            for i, cov in enumerate(sol.covariances):
                se[np.flatnonzero(struct.free[:, i]), i] = np.sqrt(np.maximum(np.diag(cov), 0.0))
        else:
            notes += (self._replaced(candidates, chosen),)
        theta = candidates[chosen].theta
        self._set_theta(struct, theta)
        self.std_errors_ = se
        phi, Y, _ = struct.stacked_regressor(experiments)
        residuals = Y - phi @ theta
        self.noise_covariance_ = residuals.T @ residuals / residuals.shape[0]
        self.notes_ = notes

    def _replaced(self, candidates: list[_Candidate], chosen: int) -> str:
        """The warning (and note) that a stable candidate replaced the unstable IV4 estimate."""
        estimate, used = candidates[0], candidates[chosen]
        if estimate.radius >= 1.0:
            what = (
                f"unstable (largest pole |z| = {estimate.radius:.4g}), so its simulation diverges"
            )
        else:
            what = (
                f"marginally stable (largest pole |z| = {estimate.radius:.10g}), so its "
                "simulation does not decay"
            )
        text = (
            f"the IV4 estimate is {what}; used instead the stable candidate that simulates the "
            f"training data best: {used.name} (|z| = {used.radius:.4g}, simulation error "
            f"{used.simulation_db:.1f} dB against the IV4 estimate's "
            f"{estimate.simulation_db:.1f} dB); candidates_ lists every candidate"
        )
        if estimate.simulation_db < used.simulation_db:
            text += (
                "; the IV4 estimate simulates the training data better: where the plant itself "
                "is unstable, enforce_stability=False keeps it"
            )
        else:
            text += "; enforce_stability=False keeps the IV4 estimate"
        warnings.warn(f"{type(self).__name__}: {text}", UnstableModelWarning, stacklevel=4)
        return text

    def summary(self, level: float = 0.95) -> str:
        """Estimates with standard errors and ``level`` confidence intervals, per output.

        Parameters
        ----------
        level : float, default 0.95
            Probability of the (normal) confidence intervals.

        Returns
        -------
        str
            The orders, each output's estimates, notes, stability and excitation.
        """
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
