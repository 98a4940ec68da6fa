"""The damped Gauss-Newton optimiser: its minimum, both step solvers, every stopping rule, the
admissibility test and the two damping schedules, on small problems with known answers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pytest

from estimators import gauss_newton as gn
from estimators.gauss_newton import Damping, Options, Stop


class Curve:
    """``e(θ) = θ₀ exp(-θ₁ t) - y``: an exponential decay fitted to samples."""

    def __init__(
        self, y: np.ndarray, admissible: Callable[[np.ndarray], bool] | None = None
    ) -> None:
        self.t = np.linspace(0.0, 4.0, y.size)
        self.y = y
        self.allowed = admissible

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        return theta[0] * np.exp(-theta[1] * self.t) - self.y

    def evaluate(self, theta: np.ndarray) -> tuple[np.ndarray, None]:
        return self.residuals(theta), None

    def linearise(self, theta: np.ndarray, evaluation: None) -> tuple[np.ndarray, np.ndarray, None]:
        g = np.exp(-theta[1] * self.t)
        return self.residuals(theta), np.column_stack([g, -theta[0] * self.t * g]), None

    def move(self, theta: np.ndarray, step: np.ndarray, at: None) -> np.ndarray:
        return theta + step

    def admissible(self, theta: np.ndarray) -> bool:
        return True if self.allowed is None else self.allowed(theta)


class Line(Curve):
    """``e(θ) = θ - target``: linear, so one Gauss-Newton step reaches the minimum."""

    def __init__(
        self, target: np.ndarray, admissible: Callable[[np.ndarray], bool] | None = None
    ) -> None:
        super().__init__(np.asarray(target, dtype=float), admissible)

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        return theta - self.y

    def linearise(self, theta: np.ndarray, evaluation: None) -> tuple[np.ndarray, np.ndarray, None]:
        return self.residuals(theta), np.eye(theta.size), None


def _noisy_curve(seed: int = 0) -> tuple[Curve, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 4.0, 80)
    return Curve(2.0 * np.exp(-0.7 * t) + 0.05 * rng.standard_normal(t.size)), np.array([2.0, 0.7])


def _normal(J: np.ndarray, e: np.ndarray) -> gn.StepSolver:
    return gn.NormalEquations(J, e, 1e-13)


def _qr(J: np.ndarray, e: np.ndarray) -> gn.StepSolver:
    return gn.QRSVD(J, e, 1e-6)


@pytest.mark.parametrize("solver", [_normal, _qr])
def test_both_solvers_reach_the_least_squares_minimum(solver):
    curve, truth = _noisy_curve()
    out = gn.minimise(curve, np.array([1.0, 2.0]), Options(tol=1e-14, solver=solver))
    assert out.converged and out.stop in (Stop.GAIN, Stop.NO_DESCENT), out.stop
    e, J, _ = curve.linearise(out.theta, None)
    np.testing.assert_allclose(J.T @ e, 0.0, atol=1e-6)  # the normal equations hold
    np.testing.assert_allclose(out.theta, truth, atol=0.1)
    assert out.criterion == 0.5 * float(out.residuals @ out.residuals)
    assert out.criterion < out.initial_criterion and out.n_iter > 0


def test_the_two_solvers_agree():
    curve, _ = _noisy_curve(1)
    a = gn.minimise(curve, np.array([1.0, 2.0]), Options(tol=1e-14, solver=_normal))
    b = gn.minimise(curve, np.array([1.0, 2.0]), Options(tol=1e-14, solver=_qr))
    np.testing.assert_allclose(a.theta, b.theta, rtol=1e-8)


def test_the_gauss_newton_gain_is_the_decrease_of_a_linear_problem():
    line = Line(np.array([1.0, -2.0, 3.0]))
    for solver in (_normal, _qr):
        e, J, _ = line.linearise(np.zeros(3), None)
        s = solver(J, e)
        step, predicted = s.gauss_newton()
        np.testing.assert_allclose(step, [1.0, -2.0, 3.0])
        assert predicted == pytest.approx(s.gain) and s.gain == pytest.approx(7.0)
        damped, less = s.damped(s.curvature)
        assert np.linalg.norm(damped) < np.linalg.norm(step) and 0 < less < predicted


def test_the_last_iterate_is_tested_at_the_limit_or_not():
    line = Line(np.array([1.0, 2.0]))
    tested = gn.minimise(line, np.zeros(2), Options(max_iter=1))
    assert tested.stop in (Stop.ROUND_OFF, Stop.GAIN) and tested.converged and tested.n_iter == 1
    assert tested.solver is not None
    untested = gn.minimise(line, np.zeros(2), Options(max_iter=1, test_last_iterate=False))
    assert untested.stop is Stop.MAX_ITER and not untested.converged and untested.n_iter == 1
    assert untested.solver is None  # no factorisation at the last iterate
    np.testing.assert_array_equal(tested.theta, untested.theta)
    none = gn.minimise(line, np.zeros(2), Options(max_iter=0, test_last_iterate=False))
    assert none.stop is Stop.MAX_ITER and none.n_iter == 0


def test_round_off_not_finite_and_no_parameters_stop_at_once():
    exact = gn.minimise(Line(np.array([1.0, 2.0])), np.array([1.0, 2.0]), Options(floor=1e-30))
    assert exact.stop is Stop.ROUND_OFF and exact.converged and exact.n_iter == 0
    bad = gn.minimise(Line(np.array([np.nan])), np.zeros(1), Options())
    assert bad.stop is Stop.NOT_FINITE and not bad.converged
    empty = gn.minimise(Line(np.zeros(0)), np.zeros(0), Options())
    assert empty.stop is Stop.NO_PARAMETERS and empty.converged


def test_an_inadmissible_region_is_never_entered():
    line = Line(np.array([10.0]), admissible=lambda th: bool(th[0] <= 1.0))
    out = gn.minimise(line, np.zeros(1), Options(damping=Damping(max_trials=40)))
    assert out.theta[0] <= 1.0 and out.n_iter > 0
    assert out.stop is Stop.NO_DESCENT and out.refused > 0 and not out.converged


class _Uphill(Line):
    """A Jacobian of the wrong sign: every step it suggests climbs."""

    def linearise(self, theta: np.ndarray, evaluation: None) -> tuple[np.ndarray, np.ndarray, None]:
        return self.residuals(theta), -np.eye(theta.size), None


def test_no_descent_counts_as_converged_only_within_the_slack():
    refusing = Line(np.array([10.0]), admissible=lambda th: False)
    options = Options(tol=1e-8, damping=Damping(max_trials=3))
    assert not gn.minimise(refusing, np.zeros(1), options).converged  # refused: never converged
    uphill = _Uphill(np.array([10.0]))
    for slack, converged in ((None, True), (1e3, False), (1e9, True)):
        out = gn.minimise(uphill, np.zeros(1), replace(options, no_descent_slack=slack))
        assert out.stop is Stop.NO_DESCENT and out.refused == 0 and out.n_iter == 0
        assert out.converged is converged, slack  # the gain is V itself: 1e8 · tol · V


def test_small_steps_and_small_decreases_stop_when_asked():
    near = Line(np.array([200.0]), admissible=lambda th: bool(th[0] <= 100.0001))
    out = gn.minimise(
        near, np.array([100.0]), Options(step_tol=1e-3, damping=Damping(max_trials=60))
    )
    assert out.stop is Stop.SMALL_STEP and out.converged and out.n_iter == 1
    slow = Line(np.array([10.0]), admissible=lambda th: bool(th[0] <= 0.01))
    out = gn.minimise(slow, np.zeros(1), Options(tol=0.01, decrease_test=True))
    assert out.stop is Stop.SMALL_DECREASE and out.converged and out.n_iter == 1
    actual = (out.previous_criterion - out.criterion) / out.previous_criterion
    assert actual <= 0.01 and out.predicted / out.previous_criterion <= 0.01


def test_insignificant_progress_stops_after_two_steps():
    slow = Line(np.array([10.0]), admissible=lambda th: bool(th[0] <= 0.01))
    out = gn.minimise(slow, np.zeros(1), Options(tol=0.0, insignificant=1e6, max_iter=50))
    assert out.stop is Stop.INSIGNIFICANT and not out.converged and out.n_iter == 2


class _Recorder:
    """A solver that records the damping of every damped step asked of it."""

    def __init__(self, seen: list[float], J: np.ndarray, e: np.ndarray) -> None:
        self.inner, self.seen = gn.QRSVD(J, e, 1e-6), seen

    @property
    def gain(self) -> float:
        return self.inner.gain

    @property
    def curvature(self) -> float:
        return self.inner.curvature

    def gauss_newton(self) -> tuple[np.ndarray, float]:
        return self.inner.gauss_newton()

    def damped(self, mu: float) -> tuple[np.ndarray, float]:
        self.seen.append(mu)
        return self.inner.damped(mu)


@pytest.mark.parametrize(("regrow", "factors"), [(False, [1, 2, 8, 64]), (True, [1, 4, 32, 512])])
def test_the_damping_schedules(regrow, factors):
    seen: list[float] = []
    line = Line(np.array([3.0, 4.0]), admissible=lambda th: False)
    options = Options(
        solver=lambda J, e: _Recorder(seen, J, e),
        damping=Damping(tau=1e-3, regrow=regrow, max_trials=4),
    )
    out = gn.minimise(line, np.zeros(2), options)
    assert out.stop is Stop.NO_DESCENT and out.refused == 5  # the Gauss-Newton step and 4 damped
    np.testing.assert_allclose(seen, 1e-3 * np.array(factors))  # curvature 1: J = I


def test_the_damping_stops_growing_at_its_ratio():
    seen: list[float] = []
    line = Line(np.array([3.0]), admissible=lambda th: False)
    options = Options(
        solver=lambda J, e: _Recorder(seen, J, e), damping=Damping(tau=1.0, max_ratio=100.0)
    )
    gn.minimise(line, np.zeros(1), options)
    assert seen == [1.0, 2.0, 8.0, 64.0]  # the next, 1024, is over 100 times the curvature
