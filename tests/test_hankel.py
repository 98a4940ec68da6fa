"""The order a plant needs: Hankel singular values from a frequency response."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from plants import DualTable
from sysid import lti
from sysid.hankel import hankel_order, hankel_singular_values


def _system(order: int, seed: int = 1) -> tuple[np.ndarray, ...]:
    rng = np.random.default_rng(seed)
    poles = 0.9 * np.exp(1j * rng.uniform(0.1, 2.5, order // 2))
    blocks = [np.array([[p.real, -p.imag], [p.imag, p.real]]) for p in poles]
    T = rng.normal(size=(order, order))
    A = T @ np.block([[b if i == j else np.zeros((2, 2)) for j, b in enumerate(blocks)]
                      for i in range(len(blocks))]) @ np.linalg.inv(T)  # fmt: skip
    return A, rng.normal(size=(order, 2)), rng.normal(size=(2, order)), rng.normal(size=(2, 2))


def test_the_hankel_singular_values_agree_with_the_gramians():
    """sqrt(eig(Wc Wo)) of a known 6-state system, from its frequency response alone."""
    A, B, C, D = _system(6)
    dt = 0.01

    def response(f: np.ndarray) -> np.ndarray:
        return lti.state_space_response(A, B, C, D, np.exp(2j * np.pi * f * dt))

    sv = hankel_singular_values(response, dt, samples=4096, blocks=200)  # 0.9^200: forgotten
    Wc = solve_discrete_lyapunov(A, B @ B.T)
    Wo = solve_discrete_lyapunov(A.T, C.T @ C)
    gramians = np.sort(np.sqrt(np.abs(np.linalg.eigvals(Wc @ Wo))))[::-1]
    assert sv[:6] == pytest.approx(gramians, rel=1e-8)
    assert hankel_order(sv, -150.0) == 6  # the seventh is round-off
    assert hankel_order(sv, 0.0) == 0 and hankel_order(np.array([]), -60.0) == 0


def test_a_response_that_has_not_died_out_is_refused():
    A, B, C, D = _system(4)
    slow = A / np.max(np.abs(np.linalg.eigvals(A))) * 0.9999

    def response(f: np.ndarray) -> np.ndarray:
        return lti.state_space_response(slow, B, C, D, np.exp(2j * np.pi * f * 0.01))

    with pytest.raises(ValueError, match="has not died out within 1024 samples"):
        hankel_singular_values(response, 0.01, samples=1024, blocks=40)


def test_the_dual_table_needs_sixteen_states_for_minus_sixty_db():
    """The sampled dual table (its 2x2 recorded response) at the study's dt."""
    table = DualTable()
    sv = hankel_singular_values(lambda f: table.true_frequency_response(f, 0.01), 0.01)
    assert hankel_order(sv, -60.0) == 16 and 16 < hankel_order(sv, -120.0) <= 20
