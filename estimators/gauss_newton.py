"""Damped Gauss-Newton (Levenberg-Marquardt) minimisation of ``V(θ) = ½ Σ e(θ)²``.

The one optimiser of the prediction-error estimators: the polynomial models
(:mod:`estimators.pem`) and the innovations state-space form
(:mod:`estimators.ss_pem`) each describe their criterion as a
:class:`Problem` — residuals, their Jacobian, how a step moves θ and which θ
are admissible — and :func:`minimise` does the rest.

**An iteration.** At the current θ the column-scaled Jacobian is factorised
by a :class:`StepSolver` (:class:`NormalEquations` or :class:`QRSVD`), which
gives the gain of a full Gauss-Newton step (the decrease of V it predicts)
and the step for any damping μ (Levenberg-Marquardt). The full
Gauss-Newton step is tried first and kept when it earns at least a quarter
of its promise; otherwise damped steps, with Nielsen's (1999) control of μ
(:class:`Damping`): after an accepted damped step whose actual/predicted
decrease is ρ, ``μ ← μ · max(1/3, 1 - (2ρ - 1)³)``; after a refused one
``μ ← μ ν`` and ν doubles. A damped step is kept when it lowers V. A trial
θ that the problem does not admit (:meth:`Problem.admissible`, say an
unstable predictor) is refused unevaluated, like one that does not descend.

**Stopping rules** (:class:`Stop`), tested at each iterate in this order:

* the residuals are at round-off (``V ≤ floor``);
* the Gauss-Newton gain is at most ``tol · V``;
* optionally, two accepted steps in a row lowered ``2V`` by less than
  ``insignificant`` (a statistically insignificant change);
* ``max_iter`` accepted steps;

and after an accepted step, optionally, the step was below round-off, or
both its actual and its predicted decrease were at most ``tol`` (relative).
A search that no damped step can continue stops as well.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Generic, Protocol, TypeVar

import numpy as np

__all__ = [
    "QRSVD",
    "Damping",
    "NormalEquations",
    "Options",
    "Outcome",
    "Problem",
    "StepSolver",
    "Stop",
    "minimise",
]

#: What an evaluation of the residuals keeps for the Jacobian at the same θ.
E = TypeVar("E")
#: What a linearisation keeps for the steps from its θ.
L = TypeVar("L")

#: Smallest promise a damped step's ratio ρ is taken against.
_TINY = 1e-300


class Problem(Protocol[E, L]):
    """A least-squares criterion ``½ Σ e(θ)²`` as :func:`minimise` sees it."""

    def evaluate(self, theta: np.ndarray) -> tuple[np.ndarray, E]:
        """The residuals at a trial θ, and what the Jacobian there needs."""
        ...

    def linearise(
        self, theta: np.ndarray, evaluation: E | None
    ) -> tuple[np.ndarray, np.ndarray, L]:
        """Residuals, Jacobian (columns: the step's coordinates) and what a step needs.

        ``evaluation`` is :meth:`evaluate`'s at this θ, or None at the start.
        """
        ...

    def move(self, theta: np.ndarray, step: np.ndarray, at: L) -> np.ndarray:
        """The trial θ of a step in the Jacobian's coordinates (a projection may follow)."""
        ...

    def admissible(self, theta: np.ndarray) -> bool:
        """Whether a trial θ may be evaluated (else it is refused like a failed step)."""
        ...


class StepSolver(Protocol):
    """The Gauss-Newton model of V at one iterate: its gain and its (damped) steps."""

    @property
    def gain(self) -> float:
        """The decrease of V a full Gauss-Newton step predicts."""
        ...

    @property
    def curvature(self) -> float:
        """The largest eigenvalue of the scaled normal matrix: μ's scale."""
        ...

    def gauss_newton(self) -> tuple[np.ndarray, float]:
        """The full Gauss-Newton step and the decrease it predicts."""
        ...

    def damped(self, mu: float) -> tuple[np.ndarray, float]:
        """The Levenberg-Marquardt step of damping μ and the decrease it predicts."""
        ...


def _column_scale(jacobian: np.ndarray) -> np.ndarray:
    """Each column's norm (1 for a zero column): the Jacobian's column scaling."""
    scale = np.linalg.norm(jacobian, axis=0)
    return np.where(scale > 0, scale, 1.0)


class NormalEquations:
    """Steps from the eigendecomposition of the scaled normal equations ``JsᵀJs = W diag(s²) Wᵀ``.

    The Gauss-Newton step is taken in the directions whose eigenvalue exceeds
    ``null_space`` times the largest; the damped steps in every direction.

    Parameters
    ----------
    jacobian : ndarray (rows, p)
        ∂e/∂θ at the iterate.
    residuals : ndarray (rows,)
        e at the iterate.
    null_space : float
        Relative eigenvalue below which a direction is left out of the
        Gauss-Newton step.
    """

    def __init__(self, jacobian: np.ndarray, residuals: np.ndarray, null_space: float) -> None:
        self.scale = _column_scale(jacobian)
        Js = jacobian / self.scale
        s2, W = np.linalg.eigh(Js.T @ Js)
        self.s2 = np.maximum(s2, 0.0)
        self.W = W
        self.w = W.T @ (Js.T @ residuals)
        self.keep = self.s2 > self.s2.max() * null_space
        self._gain = 0.5 * float(np.sum(self.w[self.keep] ** 2 / self.s2[self.keep]))

    @property
    def gain(self) -> float:
        """The decrease of V a full Gauss-Newton step predicts."""
        return self._gain

    @property
    def curvature(self) -> float:
        """The largest eigenvalue of the scaled normal matrix."""
        return float(self.s2.max())

    def gauss_newton(self) -> tuple[np.ndarray, float]:
        """The full Gauss-Newton step (in the kept directions) and its gain."""
        keep = self.keep
        return -(self.W[:, keep] @ (self.w[keep] / self.s2[keep])) / self.scale, self._gain

    def damped(self, mu: float) -> tuple[np.ndarray, float]:
        """The Levenberg-Marquardt step of damping μ and the decrease it predicts."""
        s2, w = self.s2, self.w
        step = -(self.W @ (w / (s2 + mu))) / self.scale
        return step, float(np.sum(w**2 * (s2 + 2 * mu) / (2 * (s2 + mu) ** 2)))


class QRSVD:
    """Steps from the SVD ``U diag(s) Vt`` of R in the QR factorisation of ``[Js | e]``.

    R's last column holds ``Qᵀe``, so ``b = Uᵀ Qᵀ e`` needs no Q. Every step
    is taken in the directions whose singular value exceeds ``null_space``
    times the largest (the row space of the Jacobian: over-parameterised
    directions are never moved along).

    Parameters
    ----------
    jacobian : ndarray (rows, p)
        ∂e/∂θ at the iterate (rows > p).
    residuals : ndarray (rows,)
        e at the iterate.
    null_space : float
        Relative singular value below which a direction is left out.

    Attributes
    ----------
    s, Vt, scale : ndarray
        The singular values and right singular vectors of the scaled
        Jacobian, and its column scaling (for the covariance at the iterate).
    """

    def __init__(self, jacobian: np.ndarray, residuals: np.ndarray, null_space: float) -> None:
        self.scale = _column_scale(jacobian)
        p = jacobian.shape[1]
        R = np.asarray(np.linalg.qr(np.column_stack([jacobian / self.scale, residuals]), mode="r"))
        U, self.s, self.Vt = np.linalg.svd(R[:p, :p])
        s = self.s
        self.keep = s > s[0] * null_space if s.size and s[0] > 0 else np.zeros(s.size, bool)
        self.b = U[:, self.keep].T @ R[:p, -1]
        self.sk = s[self.keep]

    @property
    def gain(self) -> float:
        """The decrease of V a full Gauss-Newton step predicts."""
        return 0.5 * float(self.b @ self.b)

    @property
    def curvature(self) -> float:
        """The square of the largest singular value."""
        return float(self.sk[0] ** 2) if self.sk.size else 0.0

    def gauss_newton(self) -> tuple[np.ndarray, float]:
        """The full Gauss-Newton step and the decrease it predicts (the damped one at μ = 0)."""
        return self.damped(0.0)

    def damped(self, mu: float) -> tuple[np.ndarray, float]:
        """The Levenberg-Marquardt step of damping μ and the decrease it predicts."""
        sk, b = self.sk, self.b
        step = -(self.Vt[self.keep].T @ (sk / (sk**2 + mu) * b)) / self.scale
        return step, 0.5 * float(np.sum(b**2 * (1.0 - (mu / (sk**2 + mu)) ** 2)))


@dataclass(frozen=True)
class Damping:
    """Nielsen's control of the Levenberg-Marquardt damping μ (module docstring).

    Attributes
    ----------
    tau : float
        ``μ₀ = tau ·`` :attr:`StepSolver.curvature`.
    regrow : bool
        False: μ₀ is set when the first step is tried, and an iteration's
        first damped trial uses μ as the last accepted step left it. True: μ₀
        is set at the first damped trial, and every iteration's damped trials
        start from μ grown once (``μ ν``, ν doubled; μ₀ counts as that growth).
    max_trials : int or None
        Damped trials per iteration, at most.
    max_ratio : float or None
        No damped trial once μ exceeds this many times the curvature.
    """

    tau: float = 1e-3
    regrow: bool = False
    max_trials: int | None = None
    max_ratio: float | None = None


class _Damper:
    """The damping μ and its growth factor ν through a search (:class:`Damping`)."""

    def __init__(self, rule: Damping) -> None:
        self.rule = rule
        self.mu = 0.0  # unset until it is first needed
        self.nu = 2.0

    def begin(self, curvature: float) -> None:
        """Before an iteration's first trial."""
        if not self.rule.regrow and self.mu <= 0:
            self.mu = self.rule.tau * curvature

    def enter(self, curvature: float) -> None:
        """Before an iteration's first damped trial."""
        if self.rule.regrow:
            self.mu = self.mu * self.nu if self.mu > 0 else self.rule.tau * curvature
            self.nu *= 2.0

    def rejected(self) -> None:
        """After a damped trial that was refused."""
        self.mu *= self.nu
        self.nu *= 2.0

    def accepted(self, rho: float) -> None:
        """After an accepted damped trial of actual/predicted decrease ρ (Nielsen's update)."""
        self.mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
        self.nu = 2.0

    def exhausted(self, trials: int, curvature: float) -> bool:
        """No damped trial is left to this iteration."""
        rule = self.rule
        if rule.max_trials is not None and trials >= rule.max_trials:
            return True
        return rule.max_ratio is not None and not self.mu <= rule.max_ratio * max(curvature, _TINY)


def _qr_svd(jacobian: np.ndarray, residuals: np.ndarray) -> StepSolver:
    return QRSVD(jacobian, residuals, 1e-6)


@dataclass(frozen=True)
class Options:
    """How :func:`minimise` steps and when it stops (module docstring).

    Attributes
    ----------
    tol : float
        Stop when the Gauss-Newton gain is at most ``tol · V``.
    max_iter : int
        Accepted steps, at most.
    floor : float
        V at or below which the residuals are round-off (a converged stop).
    solver : callable ``(jacobian, residuals) -> StepSolver``
        The factorisation of each iterate's Jacobian.
    damping : Damping
        The control of μ.
    insignificant : float or None
        Stop (not converged) after two accepted steps in a row that lowered
        ``2V`` by less than this.
    step_tol : float or None
        Stop (converged) after a step ``‖Δθ‖ ≤ step_tol (step_tol + ‖θ‖)``.
    decrease_test : bool
        Stop (converged) after a step whose actual and predicted decrease of V
        are both at most ``tol`` of V.
    test_last_iterate : bool
        At the iteration limit the last iterate's tests run first (it may be
        reported converged); False: the limit ends the search at once.
    no_descent_slack : float or None
        A search that no damped step continues counts as converged when no
        trial was refused as inadmissible and (unless None) the Gauss-Newton
        gain is at most ``no_descent_slack · tol · V``.
    """

    tol: float = 1e-8
    max_iter: int = 100
    floor: float = 0.0
    solver: Callable[[np.ndarray, np.ndarray], StepSolver] = _qr_svd
    damping: Damping = field(default_factory=Damping)
    insignificant: float | None = None
    step_tol: float | None = None
    decrease_test: bool = False
    test_last_iterate: bool = True
    no_descent_slack: float | None = None


class Stop(enum.Enum):
    """Why :func:`minimise` stopped."""

    NOT_FINITE = "the initial residuals are not finite"
    NO_PARAMETERS = "there are no parameters"
    ROUND_OFF = "the residuals are at round-off"
    GAIN = "a Gauss-Newton step would gain at most tol"
    INSIGNIFICANT = "two steps in a row made insignificant progress"
    MAX_ITER = "max_iter steps were taken"
    NO_DESCENT = "no damped step lowers the criterion"
    SMALL_STEP = "the step is below round-off"
    SMALL_DECREASE = "the last step's actual and predicted decrease were at most tol"


#: The stops that are convergence (NO_DESCENT depends: :attr:`Options.no_descent_slack`).
CONVERGED = frozenset({Stop.NO_PARAMETERS, Stop.ROUND_OFF, Stop.GAIN, Stop.SMALL_STEP,
                       Stop.SMALL_DECREASE})  # fmt: skip


@dataclass(frozen=True)
class Outcome(Generic[L]):
    """The result of :func:`minimise`.

    Attributes
    ----------
    theta : ndarray
        The estimate.
    residuals, jacobian : ndarray
        e and ∂e/∂θ at the estimate (:meth:`Problem.linearise`).
    at : object
        What :meth:`Problem.linearise` kept at the estimate.
    solver : StepSolver or None
        The estimate's factorisation, where the search built one there.
    criterion, initial_criterion : float
        V at the estimate and at the start.
    previous_criterion : float
        V before the last accepted step (V itself when none was).
    gain : float
        The Gauss-Newton gain at the last factorisation (nan when none).
    predicted : float
        The decrease the last accepted step predicted (nan when none).
    n_iter : int
        Accepted steps.
    stop : Stop
        Why the search stopped.
    converged : bool
        The stop is convergence.
    refused : int
        Inadmissible trials of the last iteration.
    """

    theta: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    at: L
    solver: StepSolver | None
    criterion: float
    initial_criterion: float
    previous_criterion: float
    gain: float
    predicted: float
    n_iter: int
    stop: Stop
    converged: bool
    refused: int = 0


@dataclass
class _Iterate(Generic[L]):
    """The search's current state."""

    theta: np.ndarray
    residuals: np.ndarray
    jacobian: np.ndarray
    at: L
    criterion: float
    initial: float
    previous: float
    solver: StepSolver | None = None
    gain: float = math.nan
    predicted: float = math.nan
    n_iter: int = 0

    def outcome(self, stop: Stop, converged: bool, refused: int = 0) -> Outcome[L]:
        return Outcome(self.theta, self.residuals, self.jacobian, self.at, self.solver,
                       self.criterion, self.initial, self.previous, self.gain, self.predicted,
                       self.n_iter, stop, converged, refused)  # fmt: skip


@dataclass(frozen=True)
class _Trial(Generic[E]):
    theta: np.ndarray
    evaluation: E
    criterion: float
    predicted: float


def _attempt(
    problem: Problem[E, L], theta: np.ndarray, step: np.ndarray, at: L, predicted: float
) -> _Trial[E] | None:
    """The trial θ of a step, evaluated; None when the problem does not admit it."""
    trial = problem.move(theta, step, at)
    if not problem.admissible(trial):
        return None
    e, evaluation = problem.evaluate(trial)
    return _Trial(trial, evaluation, 0.5 * float(e @ e), predicted)


def _search(
    problem: Problem[E, L], point: _Iterate[L], solver: StepSolver, damper: _Damper
) -> tuple[_Trial[E] | None, int]:
    """The first acceptable step from the iterate (module docstring), and the trials refused."""
    V, refused = point.criterion, 0
    damper.begin(solver.curvature)
    step, predicted = solver.gauss_newton()
    trial = _attempt(problem, point.theta, step, point.at, predicted)
    if trial is None:
        refused += 1
    elif np.isfinite(trial.criterion) and trial.criterion < V:
        if V - trial.criterion >= 0.25 * predicted:
            return trial, refused
    damper.enter(solver.curvature)
    trials = 0
    while not damper.exhausted(trials, solver.curvature):
        step, predicted = solver.damped(damper.mu)
        trials += 1
        trial = _attempt(problem, point.theta, step, point.at, predicted)
        if trial is None:
            refused += 1
        elif np.isfinite(trial.criterion) and trial.criterion < V:
            damper.accepted((V - trial.criterion) / max(predicted, _TINY))
            return trial, refused
        damper.rejected()
    return None, refused


def _tested(point: _Iterate[L], options: Options, small: int) -> tuple[Stop | None, int]:
    """The stop the iterate's tests call for (None: go on), and the run of insignificant steps."""
    V = point.criterion
    if V <= options.floor:
        return Stop.ROUND_OFF, small
    if point.gain <= options.tol * V:
        return Stop.GAIN, small
    if options.insignificant is not None:
        slow = point.n_iter and 2 * (point.previous - V) < options.insignificant
        small = small + 1 if slow else 0
        if small == 2:
            return Stop.INSIGNIFICANT, small
    if point.n_iter >= options.max_iter:
        return Stop.MAX_ITER, small
    return None, small


def _after_step(point: _Iterate[L], options: Options, small_step: bool) -> Stop | None:
    """The stop an accepted step calls for (None: go on)."""
    if small_step:
        return Stop.SMALL_STEP
    if options.decrease_test:
        before = point.previous
        if (before - point.criterion) / before <= options.tol and (
            point.predicted / before <= options.tol
        ):
            return Stop.SMALL_DECREASE
    return None


def minimise(problem: Problem[E, L], theta0: np.ndarray, options: Options) -> Outcome[L]:
    """Minimise ``½ Σ e(θ)²`` by damped Gauss-Newton from θ₀ (module docstring).

    Parameters
    ----------
    problem : Problem
        The residuals, their Jacobian, the steps and the admissible θ.
    theta0 : ndarray
        The start (as the problem wants it: stabilised, reduced, …).
    options : Options
        The steps' control and the stopping rules.

    Returns
    -------
    Outcome
        The estimate, its residuals and Jacobian, the accepted steps and why
        the search stopped.
    """
    theta = np.asarray(theta0, dtype=float)
    e, J, at = problem.linearise(theta, None)
    V = 0.5 * float(e @ e)
    point = _Iterate(theta, e, J, at, V, V, V)
    if not np.isfinite(V):
        return point.outcome(Stop.NOT_FINITE, False)
    if theta.size == 0:
        return point.outcome(Stop.NO_PARAMETERS, True)
    damper, small = _Damper(options.damping), 0
    while True:
        if not options.test_last_iterate and point.n_iter >= options.max_iter:
            return point.outcome(Stop.MAX_ITER, False)
        point.solver = solver = options.solver(point.jacobian, point.residuals)
        point.gain = solver.gain
        stop, small = _tested(point, options, small)
        if stop is not None:
            return point.outcome(stop, stop in CONVERGED)
        trial, refused = _search(problem, point, solver, damper)
        if trial is None:
            slack = options.no_descent_slack
            converged = refused == 0 and (
                slack is None or point.gain <= slack * options.tol * point.criterion
            )
            return point.outcome(Stop.NO_DESCENT, converged, refused)
        small_step = options.step_tol is not None and np.linalg.norm(
            trial.theta - point.theta
        ) <= options.step_tol * (options.step_tol + np.linalg.norm(point.theta))
        point.theta, point.previous, point.criterion = trial.theta, point.criterion, trial.criterion
        point.predicted, point.n_iter = trial.predicted, point.n_iter + 1
        point.residuals, point.jacobian, point.at = problem.linearise(point.theta, trial.evaluation)
        point.solver = None
        stop = _after_step(point, options, bool(small_step))
        if stop is not None:
            return point.outcome(stop, True)
