"""The data the conformance checks fit on."""

from __future__ import annotations

import numpy as np

from sysid import defaults, lti
from sysid.data import IOData

__all__ = ["conformance_data", "conformance_system"]


def conformance_system() -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the stable MIMO ARX(2, 2, 1) system behind :func:`conformance_data`.

    A full matrix polynomial A (cross-output terms), in the polynomial-matrix
    convention of :mod:`sysid.lti`.
    """
    A = np.zeros((3, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-1.5, 0.1], [-0.05, -1.2]]
    A[2] = [[0.7, -0.02], [0.01, 0.5]]
    B = np.zeros((3, 2, 2))
    B[1] = [[0.4, 0.1], [-0.1, 0.5]]
    B[2] = [[0.2, 0.0], [0.05, 0.25]]
    return A, B


def conformance_data(n: int = 400, seed: int = 0, dt: float = defaults.DT) -> IOData:
    """A small, well-excited, noisy 2-input 2-output dataset from a stable ARX(2,2,1) system."""
    A, B = conformance_system()
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    y = lti.simulate(A, B, u, noise=0.02 * rng.standard_normal((n, 2)))
    return IOData(u=u, y=y, dt=dt, meta={"source": "sysid.testing.conformance_data", "seed": seed})
