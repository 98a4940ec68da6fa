"""Difference-equation simulation, k-step prediction and state-space conversion."""

from __future__ import annotations

import control
import numpy as np
import pytest
import scipy.signal

from sysid import lti


def siso(a, b):
    A = np.array(np.r_[1.0, a]).reshape(-1, 1, 1)
    B = np.array(b, dtype=float).reshape(-1, 1, 1)
    return A, B


def test_siso_simulation_equals_lfilter():
    a, b = [-1.5, 0.7], [0.0, 0.5, 0.25]
    A, B = siso(a, b)
    u = np.random.default_rng(0).standard_normal((500, 1))
    y = lti.simulate(A, B, u)
    np.testing.assert_allclose(y[:, 0], scipy.signal.lfilter(b, np.r_[1.0, a], u[:, 0]), atol=1e-12)


def test_simulation_with_initial_window_ignores_later_outputs():
    A, B = siso([-0.9], [0.0, 1.0])
    u = np.ones((10, 1))
    y_meas = np.arange(10.0).reshape(-1, 1)
    sim = lti.simulate(A, B, u, y_init=y_meas, k0=1)
    assert sim[0, 0] == 0.0
    assert sim[1, 0] == pytest.approx(0.9 * 0.0 + 1.0)
    sim2 = lti.simulate(A, B, u, y_init=y_meas * 0 + y_meas[0], k0=1)
    np.testing.assert_array_equal(sim, sim2)


def test_noise_enters_as_equation_error():
    A, B = siso([-0.5], [0.0, 1.0])
    u = np.zeros((5, 1))
    e = np.array([[1.0], [0.0], [0.0], [0.0], [0.0]])
    y = lti.simulate(A, B, u, noise=e)
    np.testing.assert_allclose(y[:, 0], [1.0, 0.5, 0.25, 0.125, 0.0625])


def test_state_space_form_matches_python_control_simulation():
    rng = np.random.default_rng(1)
    A = np.zeros((3, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-1.1, 0.2], [0.1, -0.8]]
    A[2] = [[0.3, 0.0], [0.05, 0.2]]
    B = rng.standard_normal((4, 2, 3)) * 0.3  # B_0 != 0: direct feedthrough
    F, G, H, D = lti.state_space_matrices(A, B)
    u = rng.standard_normal((300, 3))
    resp = control.forced_response(control.ss(F, G, H, D, 1.0), T=np.arange(300.0), U=u.T)
    np.testing.assert_allclose(resp.outputs.T, lti.simulate(A, B, u), atol=1e-10)


def test_frequency_response_matches_freqz():
    a, b = [-1.2, 0.5], [0.0, 0.3, 0.1]
    A, B = siso(a, b)
    f = np.array([0.5, 3.0, 10.0])
    _, h = scipy.signal.freqz(b, np.r_[1.0, a], worN=f, fs=100.0)
    np.testing.assert_allclose(lti.frequency_response(A, B, f, 0.01)[:, 0, 0], h, rtol=1e-12)


def test_bad_polynomials():
    with pytest.raises(ValueError, match="A\\[0\\] must be the identity"):
        lti.simulate(2.0 * np.ones((2, 1, 1)), np.ones((1, 1, 1)), np.zeros((4, 1)))
    with pytest.raises(ValueError, match="u must have shape"):
        lti.simulate(*siso([0.5], [1.0]), np.zeros((4, 2)))
    with pytest.raises(ValueError, match="horizon must be None or an integer >= 1"):
        lti.predict(*siso([0.5], [0.0, 1.0]), np.zeros((20, 1)), np.zeros((20, 1)), 0)
