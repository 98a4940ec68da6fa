"""A known 2-input 2-output CAR system: ground truth for testing identification.

:func:`coupled_pair` builds a discrete-time system with the shape of the
dual-table problem — two lightly damped channels whose outputs feed into each
other through cross terms of A(q⁻¹), as the specimen couples the tables in
seed Eq. 2 — but whose true parameters are known exactly. Its data satisfy
the CAR model of seed Eq. 14 with white equation error, so least squares is
consistent on them and recovers θ exactly when the noise is zero.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from sysid import defaults, lti
from sysid.data import IOData
from sysid.plant import Plant

__all__ = ["KnownARXSystem", "coupled_pair"]


@dataclass(frozen=True, eq=False)
class KnownARXSystem(Plant):
    """``A(q⁻¹) y(k) = B(q⁻¹) u(k) + ξ(k)`` with known polynomial matrices.

    A plant (:mod:`sysid.plant`) like the dual table: linear, defined at its
    own sample interval, its true frequency response known exactly.

    Parameters
    ----------
    A, B : ndarray
        Polynomial matrices in the :mod:`sysid.lti` convention (``A[0] = I``).
    dt : float
        Sample interval, s.
    input_names, output_names : tuple of str
        The channels' names (default ``u1, u2`` and ``y1, y2``).
    description : str
        One line on the system, in the data's metadata.
    units : dict of str to str, optional
        Unit of each named channel, passed to the simulated IOData.

    Raises
    ------
    ValueError
        Polynomials of the wrong shapes, or an unstable system.
    """

    A: np.ndarray
    B: np.ndarray
    dt: float
    input_names: tuple[str, ...] = ("u1", "u2")
    output_names: tuple[str, ...] = ("y1", "y2")
    description: str = ""
    units: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        lti.check_polynomials(self.A, self.B)
        poles = self.poles()
        if np.any(np.abs(poles) >= 1.0):
            raise ValueError(
                f"the system is unstable: poles {poles[np.abs(poles) >= 1]} lie outside |z| < 1"
            )

    @property
    def na(self) -> int:
        """Order of the A polynomial."""
        return self.A.shape[0] - 1

    @property
    def nk(self) -> int:
        """Smallest input delay: index of the first nonzero B coefficient."""
        nz = [k for k in range(self.B.shape[0]) if np.any(self.B[k])]
        return nz[0] if nz else 0

    @property
    def nb(self) -> int:
        """Number of B coefficients from ``nk`` on."""
        return self.B.shape[0] - self.nk

    def poles(self) -> np.ndarray:
        """Discrete-time poles (eigenvalues of the companion form).

        Returns
        -------
        ndarray of complex
            The poles (|z| < 1: stable).
        """
        F, *_ = lti.state_space_matrices(self.A, self.B)
        return np.linalg.eigvals(F)

    def simulate(
        self,
        u: ArrayLike,
        dt: float | None = None,
        *,
        noise_std: float | Sequence[float] = 0.0,
        seed: int | None = None,
        meta: dict[str, Any] | None = None,
    ) -> IOData:
        """Response to inputs ``u`` (N x nu), from rest, with white equation error.

        Parameters
        ----------
        u : array_like (N, nu)
        dt : float, optional
            The sample interval: must be the system's own ``dt`` (a
            discrete-time system is defined at one); default that.
        noise_std : float or sequence
            Standard deviation of ξ(k) per output (0 gives noise-free data).
        seed : int, optional
            Seed of the noise generator (needed when ``noise_std > 0``).
        meta : dict, optional
            Extra metadata for the IOData.

        Returns
        -------
        IOData
            ``u`` and the simulated ``y``, with the description, noise and seed in the
            metadata.

        Raises
        ------
        ValueError
            Another ``dt``, a negative ``noise_std``, or noise without a seed.
        """
        self._check_dt(dt)
        u = np.asarray(u, dtype=np.float64)
        std = np.broadcast_to(np.asarray(noise_std, dtype=float), (self.A.shape[1],))
        if np.any(std < 0):
            raise ValueError(f"noise_std must be >= 0; got {noise_std}")
        noise = None
        if np.any(std > 0):
            if seed is None:
                raise ValueError("noisy simulation needs a seed, for reproducibility")
            noise = np.random.default_rng(seed).standard_normal((u.shape[0], std.size)) * std
        y = lti.simulate(self.A, self.B, u, noise=noise)
        info = {"system": self.description, "noise_std": std.tolist(), "seed": seed, **(meta or {})}
        return IOData(
            u=u,
            y=y,
            dt=self.dt,
            input_names=self.input_names,
            output_names=self.output_names,
            units=self.units,
            meta=info,
        )

    # ----------------------------------------------------------- plant protocol
    def _check_dt(self, dt: float | None) -> None:
        if dt is not None and dt != self.dt:
            raise ValueError(
                f"this discrete-time system is defined at dt = {self.dt} s; got dt = {dt} s"
            )

    @property
    def is_linear(self) -> bool:
        """A known ARX system is linear time-invariant."""
        return True

    def true_frequency_response(self, freqs_hz: ArrayLike, dt: float) -> np.ndarray:
        """``G(e^{jωdt}) = A⁻¹B`` (F, ny, nu) at ``freqs_hz``; ``dt`` must be the system's.

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.
        dt : float
            Sample interval, s: the system's own.

        Returns
        -------
        ndarray of complex, shape (F, ny, nu)
            The exact frequency response.

        Raises
        ------
        ValueError
            Another ``dt``.
        """
        self._check_dt(dt)
        return lti.frequency_response(self.A, self.B, np.asarray(freqs_hz, dtype=float), self.dt)

    def describe(self) -> dict[str, Any]:
        """The system as plain data: its polynomials, dt and description.

        Returns
        -------
        dict
            ``plant``, ``description``, ``dt`` (s) and ``A``, ``B`` as nested lists.
        """
        return {
            "plant": "known ARX system",
            "description": self.description,
            "dt": self.dt,
            "A": np.asarray(self.A).tolist(),
            "B": np.asarray(self.B).tolist(),
        }


def coupled_pair(dt: float = defaults.DT) -> KnownARXSystem:
    """Two coupled, lightly damped channels: a known ARX(2, 2, 1) system.

    Channel 1 has a mode at 4 Hz, channel 2 at 7 Hz (damping ratio 0.15 each,
    at dt = 0.01 s); the off-diagonal entries of A_1 couple them and each input
    also reaches the other output through B. Poles, gains and parameters are
    fixed, so the true θ is known exactly.

    Parameters
    ----------
    dt : float, default 0.01
        Sample interval, s; the modes stay at 4 and 7 Hz, the coupling
        coefficients are fixed.

    Returns
    -------
    KnownARXSystem
        The system, A and B of shape (3, 2, 2).
    """
    r = np.exp(-0.15 * 2 * np.pi * np.array([4.0, 7.0]) * dt)
    w = 2 * np.pi * np.array([4.0, 7.0]) * dt * np.sqrt(1 - 0.15**2)
    A = np.zeros((3, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-2 * r[0] * np.cos(w[0]), 0.08], [-0.05, -2 * r[1] * np.cos(w[1])]]
    A[2] = [[r[0] ** 2, -0.03], [0.02, r[1] ** 2]]
    B = np.zeros((3, 2, 2))
    B[1] = [[0.05, 0.012], [-0.01, 0.09]]
    B[2] = [[0.03, -0.006], [0.015, 0.05]]
    return KnownARXSystem(
        A=A,
        B=B,
        dt=dt,
        description="coupled_pair: known 2x2 ARX(2,2,1), modes 4 Hz and 7 Hz, zeta 0.15",
    )
