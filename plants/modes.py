"""The true modes of a plant: what an identified model's modes are compared with.

The data of a table test come from the whole system — the specimen on its
tables, the tables in their loops (or open), the sensors and the recorder —
so the modes an identified model can recover are that system's poles, not the
frame's fixed-base modes (:meth:`plants.frame.FrameSpecimen.fixed_base_modes`):
the tables are not rigid, and they shift the modes a little. Among the
plant's poles, the **specimen's modes** are told apart by a stated rule: an
oscillatory pole below ``band_hz[1]`` whose eigenvector carries most of its
kinetic energy in the specimen,

    share = Σ_j m_j |v_j|² / (Σ_j m_j |v_j|² + Σ_i M_t,i |v_i|²) > 1/2,

(``v_j`` the storeys' velocities, ``v_i`` the tables' in the eigenvector);
the oil column, the valves, the sensors and the controller's poles move the
tables or no mass at all and fall below it. The shape of each mode at the
measured outputs is that of the *sampled* system the data come from
(:meth:`~plants.dual_table.DualTable.discretize`: zero-order hold, the
recorder's filter), so it compares with an identified model's directly.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from sysid.modal import Mode, checked_band, modes

if TYPE_CHECKING:
    from plants.dual_table import DualTable

__all__ = ["SPECIMEN_SHARE", "specimen_share", "true_modes"]

#: The rule's threshold: a mode is the specimen's when it holds more than this share of
#: its kinetic energy.
SPECIMEN_SHARE = 0.5


def specimen_share(plant: DualTable) -> tuple[np.ndarray, np.ndarray]:
    """Every pole of the plant (rad/s) and the specimen's share of its kinetic energy.

    Parameters
    ----------
    plant : DualTable
        Any linear plant of this package (closed or open loop).

    Returns
    -------
    poles : ndarray of complex, shape (n,)
        The eigenvalues of the continuous-time system, rad/s.
    share : ndarray, shape (n,)
        ``Σ m_j |v_j|² / (Σ m_j |v_j|² + Σ M_t |v_i|²)`` of each eigenvector (NaN
        where it moves no mass).
    """
    labels = list(plant.system.state_labels)
    from plants.frame import storey_signals

    storeys = [
        labels.index(f"mechanics_{v}") for _, v, _ in storey_signals(plant.specimen.n_storeys)
    ]
    tables = [labels.index("mechanics_v1"), labels.index("mechanics_v2")]
    lam, V = np.linalg.eig(plant.system.A)
    storey_mass = np.asarray(plant.specimen.masses)[:, None]
    table_mass = np.array([plant.table1.M_t, plant.table2.M_t])[:, None]
    e_spec = np.sum(storey_mass * np.abs(V[storeys]) ** 2, axis=0)
    e_table = np.sum(table_mass * np.abs(V[tables]) ** 2, axis=0)
    total = e_spec + e_table
    with np.errstate(invalid="ignore", divide="ignore"):
        share = np.where(total > 0, e_spec / total, np.nan)
    return lam, share


def true_modes(
    plant: DualTable,
    dt: float,
    outputs: Sequence[str] = ("acc1", "acc2"),
    *,
    band_hz: tuple[float, float] = (0.0, 20.0),
    antialias: bool = True,
) -> tuple[Mode, ...]:
    """The specimen's modes in the plant's sampled response (module docstring).

    Parameters
    ----------
    plant : DualTable
        A linear plant (a nonlinear one's :meth:`linearization`).
    dt : float
        The data's sample interval, s.
    outputs : sequence of str
        The measured signals the shapes are given at.
    band_hz : (float, float)
        The band of the modes asked for, Hz.
    antialias : bool
        Whether the data pass the recorder's filter (as :meth:`simulate`'s do).

    Returns
    -------
    tuple of Mode
        By frequency; each with its natural frequency and damping ratio (of
        the continuous system: the sampled pole is ``exp(s dt)``) and its shape
        at ``outputs``.
    """
    from sysid.models import StateSpaceModel

    lo, hi = checked_band(band_hz, "true_modes")
    nyquist = 0.5 / dt
    if hi >= nyquist:
        raise ValueError(
            f"true_modes: the band's top, {hi:g} Hz, is at or above the Nyquist frequency of "
            f"dt = {dt:g} s ({nyquist:g} Hz): the sampled data cannot tell those modes; take a "
            "smaller dt or a lower band"
        )
    lam, share = specimen_share(plant)
    in_band = (lam.imag > 0) & (np.abs(lam) >= 2 * np.pi * lo) & (np.abs(lam) <= 2 * np.pi * hi)
    chosen = [complex(s) for s in lam[in_band & (share > SPECIMEN_SHARE)]]
    Ad, Bd, C, D = plant.discretize(dt, outputs, antialias=antialias)
    sampled = modes(
        StateSpaceModel(A=Ad, B=Bd, C=C, D=D, K=np.zeros((Ad.shape[0], C.shape[0])), dt=dt)
    )
    out = []
    for s in chosen:
        z = np.exp(s * dt)
        k = int(np.argmin([abs(m.pole - z) for m in sampled]))
        out.append(sampled[k])
    return tuple(sorted(out, key=lambda m: m.frequency_hz))
