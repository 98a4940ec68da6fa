"""A multi-storey specimen across the two tables: a shear frame on two links.

The seed's specimen (:class:`~plants.parameters.SpecimenParameters`) is one
mass on two links, one to each table (seed Eq. 1). Its own next step is a
multi-degree-of-freedom structure; :class:`FrameSpecimen` is that: storeys
``j = 1..n`` of mass ``m_j`` in a chain, the first storey joined to each
table by a link of stiffness ``k_1`` and damping ``c_1`` (as the seed's
specimen is), storey ``j`` joined to storey ``j - 1`` by ``k_j``, ``c_j``. With
``x_t1``, ``x_t2`` the tables' displacements and ``s_j`` the storeys'::

    m_1 s̈_1 = Σ_i [k_1 (x_ti - s_1) + c_1 (ẋ_ti - ṡ_1)] + k_2 (s_2 - s_1) + c_2 (ṡ_2 - ṡ_1)
    m_j s̈_j = k_j (s_{j-1} - s_j) + c_j (ṡ_{j-1} - ṡ_j)
              + k_{j+1} (s_{j+1} - s_j) + c_{j+1} (ṡ_{j+1} - ṡ_j)   (no j+1 term at the top)

With one storey it is the seed's specimen exactly. In matrix form
``M s̈ + C ṡ + K s = K_b x_t + C_b ẋ_t`` with the tables' displacements
``x_t``; the tables push the frame through its base links, and the frame
pulls each table back by the same link forces
(:func:`plants.blocks.mechanics`).

:meth:`FrameSpecimen.three_storey` — the default multi-storey specimen — is a
two-storey frame with a light appendage (a roof tank, a tuned mass) tuned to
the frame's first mode: the first mode splits into **two closely spaced,
lightly damped modes** (3.17 and 3.85 Hz, damping 0.9 % and 1.1 %), with the
frame's second mode at 9.45 Hz (damping 2.7 %), all below 20 Hz with the
tables fixed (:meth:`FrameSpecimen.fixed_base_modes`). On the tables the
modes move a little (the tables are not rigid: the closed loop holds them,
the oil column is a spring): the modes the data contain are the plant's
(:func:`plants.modes.true_modes`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from plants.dual_table import DualTable

__all__ = [
    "FixedBaseMode",
    "FrameSpecimen",
    "chain_matrices",
    "frame_table",
    "storey_signals",
]


def storey_signals(n_storeys: int) -> list[tuple[str, str, str]]:
    """``(displacement, velocity, acceleration)`` signal names of each storey.

    The seed's one-mass specimen keeps ``xs``, ``vs``, ``as``; storey ``j`` of a
    frame is ``xs{j}``, ``vs{j}``, ``as{j}`` (m, m/s, m/s²).

    Parameters
    ----------
    n_storeys : int
        The specimen's storeys.

    Returns
    -------
    list of (str, str, str)
        One trio per storey, storey 1 first.
    """
    if n_storeys == 1:
        return [("xs", "vs", "as")]
    return [(f"xs{j}", f"vs{j}", f"as{j}") for j in range(1, n_storeys + 1)]


def chain_matrices(
    masses: Sequence[float], stiffnesses: Sequence[float], dampings: Sequence[float]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The storey masses and the chain's damping and stiffness matrices, tables held still.

    Parameters
    ----------
    masses, stiffnesses, dampings : sequence of float
        ``m_j`` (kg), ``k_j`` (N/m), ``c_j`` (N·s/m), storey 1 first; ``k_1``,
        ``c_1`` are each of the two base links, so they count twice in the
        first diagonal entry.

    Returns
    -------
    masses : ndarray, shape (n,)
    C, K : ndarray, shape (n, n)
    """
    n = len(masses)
    C = np.zeros((n, n))
    K = np.zeros((n, n))
    C[0, 0], K[0, 0] = 2 * dampings[0], 2 * stiffnesses[0]
    for j in range(1, n):
        for mat, v in ((C, dampings[j]), (K, stiffnesses[j])):
            mat[j - 1, j - 1] += v
            mat[j, j] += v
            mat[j - 1, j] -= v
            mat[j, j - 1] -= v
    return np.asarray(masses, dtype=float), C, K


@dataclass(frozen=True)
class FixedBaseMode:
    """A mode of the specimen with both tables held still.

    Parameters
    ----------
    frequency_hz : float
        Natural frequency ``|s| / 2π``, Hz.
    damping : float
        Damping ratio ``-Re s / |s|``.
    shape : ndarray of complex, shape (n_storeys,)
        The storeys' displacement shape, largest entry 1.
    """

    frequency_hz: float
    damping: float
    shape: np.ndarray


def _floats(value: Any, name: str) -> tuple[float, ...]:
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be a sequence of numbers, one per storey; got {value!r}")
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a sequence of numbers, one per storey; "
                        f"got {value!r}") from None  # fmt: skip
    return out


@dataclass(frozen=True)
class FrameSpecimen:
    """A shear frame of ``n`` storeys spanning the two tables (module docstring).

    Parameters
    ----------
    masses : sequence of float
        Storey masses ``m_1..m_n``, kg (storey 1 on the tables).
    stiffnesses : sequence of float
        ``k_1`` (each of the two base links, N/m), then ``k_2..k_n`` (storey
        ``j`` to storey ``j - 1``).
    dampings : sequence of float
        ``c_1..c_n`` likewise, N·s/m.
    """

    masses: tuple[float, ...] = (1200.0, 1000.0, 60.0)
    stiffnesses: tuple[float, ...] = (6.4e5, 1.6e6, 2.87e4)
    dampings: tuple[float, ...] = (6.4e5 * 9.1e-4, 1.6e6 * 9.1e-4, 2.87e4 * 9.1e-4)

    def __post_init__(self) -> None:
        for name in ("masses", "stiffnesses", "dampings"):
            object.__setattr__(self, name, _floats(getattr(self, name), name))
        self.validate()

    @classmethod
    def three_storey(cls) -> FrameSpecimen:
        """The default specimen: a two-storey frame with a tuned appendage (module docstring).

        Returns
        -------
        FrameSpecimen
            Masses 1200, 1000, 60 kg; stiffnesses 0.64, 1.6, 0.0287 MN/m;
            stiffness-proportional damping ``c_j = 9.1e-4 s · k_j``.
        """
        return cls()

    @classmethod
    def uniform(
        cls, n_storeys: int, mass: float, frequency_hz: float, damping_ratio: float
    ) -> FrameSpecimen:
        """A uniform frame whose first fixed-base mode has this frequency and damping.

        Stiffness-proportional damping (``c_j = β k_j``), so the higher modes are
        damped more, in proportion to their frequency.

        Parameters
        ----------
        n_storeys : int
            Number of storeys, at least 1.
        mass : float
            Each storey's mass, kg.
        frequency_hz : float
            The first mode's natural frequency, Hz.
        damping_ratio : float
            The first mode's damping ratio.

        Returns
        -------
        FrameSpecimen
        """
        if isinstance(n_storeys, bool) or not isinstance(n_storeys, int) or n_storeys < 1:
            raise ValueError(f"n_storeys must be a positive integer; got {n_storeys!r}")
        for name, value in (("mass", mass), ("frequency_hz", frequency_hz)):
            if not math.isfinite(value) or value <= 0:
                raise ValueError(f"FrameSpecimen.uniform: {name} must be positive; got {value!r}")
        if not math.isfinite(damping_ratio) or not 0 <= damping_ratio < 1:
            raise ValueError(
                f"FrameSpecimen.uniform: damping_ratio must be in [0, 1); got {damping_ratio!r}"
            )
        unit = cls((mass,) * n_storeys, (1.0,) * n_storeys, (0.0,) * n_storeys)
        w1 = unit.fixed_base_modes()[0].frequency_hz * 2 * math.pi
        k = (2 * math.pi * frequency_hz / w1) ** 2
        beta = 2 * damping_ratio / (2 * math.pi * frequency_hz)
        return cls((mass,) * n_storeys, (k,) * n_storeys, (beta * k,) * n_storeys)

    # ------------------------------------------------------------ the protocol
    @property
    def n_storeys(self) -> int:
        """Number of storeys (1: the seed's specimen)."""
        return len(self.masses)

    @property
    def M_s(self) -> float:
        """The specimen's whole mass, kg (what loads the two tables)."""
        return float(sum(self.masses))

    def scaled(self, factor: float) -> FrameSpecimen:
        """The frame with every stiffness times ``factor`` (damage: cracking lowers them all).

        Parameters
        ----------
        factor : float
            Stiffness factor, positive.

        Returns
        -------
        FrameSpecimen
        """
        return dataclasses.replace(self, stiffnesses=tuple(k * factor for k in self.stiffnesses))

    def replace(self, **changes: Any) -> FrameSpecimen:
        """A copy with some fields changed (checked by ``validate`` when a plant is built).

        Parameters
        ----------
        **changes
            New values of fields, by name.

        Returns
        -------
        FrameSpecimen
            A new parameter set; this one is unchanged.
        """
        return dataclasses.replace(self, **changes)

    def validate(self, where: str = "FrameSpecimen") -> None:
        """Raise ``ValueError`` naming a non-physical field.

        Parameters
        ----------
        where : str, default "FrameSpecimen"
            The name the message gives the parameter set.

        Raises
        ------
        ValueError
            Fields of different lengths, no storey, a mass or stiffness not
            positive, a damping negative or any value not finite.
        """
        n = len(self.masses)
        if n == 0 or len(self.stiffnesses) != n or len(self.dampings) != n:
            raise ValueError(
                f"{where}: masses, stiffnesses and dampings need one entry per storey (at "
                f"least one); got {n}, {len(self.stiffnesses)}, {len(self.dampings)}"
            )
        for name, low, strict in (("masses", 0.0, True), ("stiffnesses", 0.0, True),
                                  ("dampings", 0.0, False)):  # fmt: skip
            for j, v in enumerate(getattr(self, name)):
                if not math.isfinite(v) or v < low or (strict and v == low):
                    need = "positive" if strict else "non-negative"
                    raise ValueError(f"{where}: {name}[{j}] must be {need} and finite; got {v}")

    # ----------------------------------------------------------------- physics
    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(M, C, K)`` of the frame with the tables held still (:func:`chain_matrices`).

        Returns
        -------
        M, C, K : ndarray, shape (n, n)
            Mass (kg, diagonal), damping (N·s/m) and stiffness (N/m) matrices.
        """
        masses, C, K = chain_matrices(self.masses, self.stiffnesses, self.dampings)
        return np.diag(masses), C, K

    def fixed_base_modes(self) -> tuple[FixedBaseMode, ...]:
        """The frame's modes with both tables held still, by frequency.

        The eigenvalues of ``[[0, I], [-M⁻¹K, -M⁻¹C]]`` (non-proportional damping
        allowed); the shape is the displacement part of the eigenvector.

        Returns
        -------
        tuple of FixedBaseMode
            One per storey when every mode is underdamped.
        """
        M, C, K = self.matrices()
        n = self.n_storeys
        A = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])  # fmt: skip
        lam, V = np.linalg.eig(A)
        out = []
        for k in np.flatnonzero(lam.imag > 0):
            s = complex(lam[k])
            shape = V[:n, k]
            shape = shape / shape[int(np.argmax(np.abs(shape)))]
            out.append(FixedBaseMode(abs(s) / (2 * math.pi), -s.real / abs(s), shape))
        return tuple(sorted(out, key=lambda m: m.frequency_hz))

    @property
    def mode_frequency(self) -> float:
        """The first fixed-base mode's natural frequency, Hz (NaN: every mode overdamped)."""
        found = self.fixed_base_modes()
        return found[0].frequency_hz if found else math.nan

    @property
    def damping_ratio(self) -> float:
        """The first fixed-base mode's damping ratio (NaN: every mode overdamped)."""
        found = self.fixed_base_modes()
        return found[0].damping if found else math.nan


def frame_table(
    *,
    table: dict[str, Any] | None = None,
    table2: dict[str, Any] | None = None,
    specimen: dict[str, Any] | None = None,
    controller: dict[str, Any] | None = None,
    controller2: dict[str, Any] | None = None,
) -> DualTable:
    """The idealised dual table with the three-storey frame (``kind = "frame"``).

    Parameters
    ----------
    table, table2, controller, controller2 : dict, optional
        Changes to the default parts, as for :meth:`plants.DualTable.from_config`.
    specimen : dict, optional
        Changes to :meth:`FrameSpecimen.three_storey`'s fields (``masses``,
        ``stiffnesses``, ``dampings``: one entry per storey).

    Returns
    -------
    DualTable
    """
    from plants.dual_table import DualTable, config_parts

    return DualTable(**config_parts(table, table2, specimen, controller, controller2,
                                    base_specimen=FrameSpecimen.three_storey()))  # fmt: skip
