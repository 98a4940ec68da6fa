"""Modes from a model: a known two-storey shear frame's frequencies, damping and shapes.

The frame (masses m, storey stiffnesses k, Rayleigh damping) is discretised exactly
(zero-order hold: z = exp(s dt)); its modes follow from the undamped eigenproblem
K φ = ω² M φ and the damping of each mode, which :func:`sysid.modal.modes` must recover
from the model's realisation to round-off — and, from N4SID on its noise-free simulated
response, to the accuracy of the identification.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.linalg

from sysid import IOData
from sysid.modal import mac, mac_matrix, modes, structural_modes
from sysid.models import StateSpaceModel

DT = 0.01
M = np.diag([2.0, 1.0])
K = np.array([[3000.0, -1000.0], [-1000.0, 1000.0]])


def _frame(
    alpha: float = 0.1, beta: float = 1e-4
) -> tuple[StateSpaceModel, np.ndarray, np.ndarray]:
    """The frame's discrete model (displacements measured, a force at each storey) and its
    true natural frequencies (Hz) and mode shapes."""
    C_damp = alpha * M + beta * K
    n = 2
    Ac = np.block(
        [[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C_damp)]]
    )
    Bc = np.vstack([np.zeros((n, n)), np.linalg.inv(M)])
    big = scipy.linalg.expm(np.block([[Ac, Bc], [np.zeros((n, 2 * n + n))]]) * DT)
    A, B = big[: 2 * n, : 2 * n], big[: 2 * n, 2 * n :]
    C = np.hstack([np.eye(n), np.zeros((n, n))])
    w2, phi = scipy.linalg.eigh(K, M)
    return (
        StateSpaceModel(A=A, B=B, C=C, D=np.zeros((n, n)), K=np.zeros((2 * n, n)), dt=DT),
        np.sqrt(w2) / (2 * np.pi),
        phi,
    )


def test_the_modes_of_a_known_frame_are_its_eigenproblems():
    alpha, beta = 0.1, 1e-4
    model, freqs, phi = _frame(alpha, beta)
    found = modes(model)
    assert len(found) == 2
    for mode, f, shape in zip(found, freqs, phi.T, strict=True):
        w = 2 * np.pi * f
        zeta = alpha / (2 * w) + beta * w / 2  # Rayleigh damping; |s| = ω, the undamped one
        np.testing.assert_allclose(mode.frequency_hz, f, rtol=1e-9)
        np.testing.assert_allclose(mode.damping, zeta, rtol=1e-7)
        assert mac(mode.shape, shape) == pytest.approx(1.0, abs=1e-10)
        assert (
            np.max(np.abs(mode.shape)) == pytest.approx(1.0) and abs(mode.shape.imag).max() < 1e-9
        )
    macs = mac_matrix([m.shape for m in found], list(phi.T))
    # Rayleigh damping keeps the modes real: the MACs are those of the undamped shapes
    np.testing.assert_allclose(macs, mac_matrix(list(phi.T), list(phi.T)), atol=1e-9)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_subspace_and_prediction_error_fits_of_the_frames_response_recover_its_modes(seed):
    from estimators import N4SID, SSEST

    model, freqs, _ = _frame()
    u = np.random.default_rng(seed).standard_normal((3000, 2))
    data = IOData(u=u, y=model.simulate(u, initial="zero"), dt=DT)
    for est in (N4SID(order=4, horizon=10, enforce_stability=False), SSEST(order=4)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fit = est.fit(data)
        found = structural_modes(fit.model_, (0.5, 20.0))
        assert [round(m.frequency_hz, 3) for m in found] == [round(f, 3) for f in freqs], est
        for mode, true in zip(found, modes(model), strict=True):
            assert mode.damping == pytest.approx(true.damping, rel=1e-3), est
            assert mac(mode.shape, true.shape) > 0.9999, est


def test_mac_and_the_band_refuse_what_has_no_meaning():
    assert mac([1, 2], [2, 4]) == pytest.approx(1.0)
    assert mac([1, 0], [0, 1]) == 0.0
    with pytest.raises(ValueError, match="zeros"):
        mac([0, 0], [1, 0])
    with pytest.raises(ValueError, match="entries"):
        mac([1, 0], [1, 0, 0])
    model, _, _ = _frame()
    with pytest.raises(ValueError, match="band_hz"):
        structural_modes(model, (5.0, 1.0))
    assert structural_modes(model, (0.0, 1.0)) == ()
