"""How the default controller gains were tuned, and the tools to retune them.

Procedure (rerun with :func:`tune_controller`; gains must be retuned for
another payload):

1. **Feedforward by model inversion** (:func:`feedforward_inversion`). For a
   rigid mass M on the table, seed Eqs. 4-6 give the flow needed for a motion
   ``x``: ``k_q E = c₁ v + c₂ a + c₃ j`` with ``c₁ = A_p + K_ce c_t / A_p``,
   ``c₂ = V c_t / (4 β_e A_p) + K_ce M / A_p`` and ``c₃ = V M / (4 β_e A_p)``
   (``K_ce = K_c + C_c``); the valve lag adds ``2ζ/ω`` and ``1/ω²`` times the
   lower terms. The jerk term is the oil column's compressibility times the
   moving mass: the reason multi-parameter control adds jerk. The bare-table
   mass is used, because above the specimen's mode the specimen no longer
   loads the table.
2. **Feedback by optimisation.** The displacement, velocity, acceleration and
   jerk feedback gains and a scale on the acceleration and jerk feedforward
   are chosen by Nelder-Mead to minimise
   ``max(dev / 1.5 dB, peak / 4 dB)`` plus penalties for a gain margin under
   6 dB or a phase margin under 45°, where ``dev`` is the largest deviation of
   the synchronous acceleration response ``|G11 + G12|`` from 0 dB over
   0.5-15 Hz and ``peak`` its largest value at any frequency. Acceleration
   feedback is what damps the oil column.

:func:`performance` reports the figures of a plant: flatness, peak,
bandwidth, oil-column frequencies and loop margins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import control
import numpy as np
import scipy.optimize

from plants.dual_table import DualTable, UnstableClosedLoopError
from plants.parameters import ControllerGains, SpecimenParameters, TableParameters
from sysid import lti

__all__ = ["Performance", "feedforward_inversion", "performance", "tune_controller"]

FREQS = np.logspace(np.log10(0.05), np.log10(200.0), 400)
BAND = (0.5, 15.0)


def feedforward_inversion(table: TableParameters, payload: float = 0.0) -> dict[str, float]:
    """Velocity, acceleration and jerk feedforward gains that invert a rigidly loaded table.

    Parameters
    ----------
    table : TableParameters
    payload : float
        Rigid mass carried by the table, kg (0: the bare table).

    Returns
    -------
    dict with ``f_v`` (V/(m/s)), ``f_a`` (V/(m/s²)), ``f_j`` (V/(m/s³)).
    """
    m = table.M_t + payload
    kce = table.K_c + table.C_c
    c1 = table.A_p + kce * table.c_t / table.A_p
    c2 = table.V * table.c_t / (4 * table.beta_e * table.A_p) + kce * m / table.A_p
    c3 = table.V * m / (4 * table.beta_e * table.A_p)
    w, z = table.valve.omega, table.valve.zeta
    return {
        "f_v": c1 / table.k_q,
        "f_a": (c2 + 2 * z / w * c1) / table.k_q,
        "f_j": (c3 + 2 * z / w * c2 + c1 / w**2) / table.k_q,
    }


@dataclass(frozen=True)
class Performance:
    """Figures of merit of a dual-table plant (synchronous response G11 + G12)."""

    deviation_db: float
    peak_db: float
    peak_hz: float
    bandwidth_hz: float
    oil_column_hz_bare: float
    oil_column_hz_loaded: float
    specimen_mode_hz: float
    gain_margin_db: float
    phase_margin_deg: float
    min_damping_ratio: float

    def as_dict(self) -> dict[str, float]:
        return dict(self.__dict__)

    def meets_spec(self, deviation_db: float = 1.5, peak_db: float = 4.0) -> bool:
        return self.deviation_db <= deviation_db and self.peak_db <= peak_db


def _sync_db(plant: DualTable, freqs: np.ndarray) -> np.ndarray:
    G = plant.frequency_response(freqs)
    return 20 * np.log10(np.abs(G[:, 0, 0] + G[:, 0, 1]))


def _margins(plant: DualTable, freqs: np.ndarray) -> tuple[float, float]:
    worst_gm, worst_pm = math.inf, math.inf
    for table in (1, 2) if not plant.symmetric else (1,):
        loop = plant.loop_transfer(table)
        L = lti.state_space_response(loop.A, loop.B, loop.C, loop.D, 2j * np.pi * freqs)[:, 0, 0]
        gm, pm = control.stability_margins(control.frd(L, 2 * np.pi * freqs))[:2]
        gm_db = 20 * math.log10(gm) if np.isfinite(gm) and gm > 0 else math.inf
        worst_gm = min(worst_gm, gm_db)
        worst_pm = min(worst_pm, pm if np.isfinite(pm) else math.inf)
    return worst_gm, worst_pm


def performance(plant: DualTable, band: tuple[float, float] = BAND) -> Performance:
    """Flatness, peak, -3 dB bandwidth, oil-column frequencies and margins of ``plant``."""
    db = _sync_db(plant, FREQS)
    inband = (FREQS >= band[0]) & (FREQS <= band[1])
    k = int(np.argmax(db))
    low = FREQS > 1.0
    below = np.flatnonzero(low & (db < -3.0))
    bandwidth = float(FREQS[below[0]]) if below.size else float(FREQS[-1])
    gm, pm = _margins(plant, FREQS)
    poles = plant.poles()
    damping = -poles.real / np.abs(poles)
    t = plant.table1
    return Performance(
        deviation_db=float(np.max(np.abs(db[inband]))),
        peak_db=float(db[k]),
        peak_hz=float(FREQS[k]),
        bandwidth_hz=bandwidth,
        oil_column_hz_bare=t.oil_column_frequency(),
        oil_column_hz_loaded=t.oil_column_frequency(plant.specimen.M_s / 2),
        specimen_mode_hz=plant.specimen.mode_frequency,
        gain_margin_db=gm,
        phase_margin_deg=pm,
        min_damping_ratio=float(damping.min()),
    )


@dataclass(frozen=True)
class TuningResult:
    gains: ControllerGains
    performance: Performance
    iterations: int


def tune_controller(
    table: TableParameters | None = None,
    specimen: SpecimenParameters | None = None,
    *,
    start: ControllerGains | None = None,
    maxiter: int = 800,
    band: tuple[float, float] = BAND,
) -> TuningResult:
    """Tune the feedback gains (and feedforward scales) as described in the module docstring.

    Parameters
    ----------
    table, specimen : optional
        The (symmetric) pair to tune for; defaults as in :class:`DualTable`.
    start : ControllerGains, optional
        Starting point (default: the current defaults with inverted feedforward).
    maxiter : int
        Nelder-Mead iterations (the defaults took about 800).
    """
    table = table or TableParameters()
    specimen = specimen or SpecimenParameters()
    base = start or ControllerGains()
    ff = feedforward_inversion(table)
    freqs = FREQS
    inband = (freqs >= band[0]) & (freqs <= band[1])
    x0 = np.array(
        [base.k_d, base.k_v, base.k_a, base.k_j, base.f_a / ff["f_a"], base.f_j / ff["f_j"]]
    )

    def gains_of(p: np.ndarray) -> ControllerGains:
        kd, kv, ka, kj, sa, sj = (float(v) for v in p)
        return base.replace(
            k_d=kd, k_v=kv, k_a=ka, k_j=kj, f_v=ff["f_v"], f_a=ff["f_a"] * sa, f_j=ff["f_j"] * sj
        )

    def cost(p: np.ndarray) -> float:
        if p[0] < 20 or np.any(p[1:4] < 0) or np.any(p[4:] <= 0):
            return 1e3
        try:
            plant = DualTable(table=table, specimen=specimen, controller=gains_of(p))
        except UnstableClosedLoopError:
            return 1e3
        db = _sync_db(plant, freqs)
        dev, peak = np.max(np.abs(db[inband])), db.max()
        gm, pm = _margins(plant, freqs)
        return max(dev / 1.5, peak / 4.0) + max(0.0, 6.0 - gm) + max(0.0, 45.0 - pm) / 10.0

    res = scipy.optimize.minimize(
        cost, x0, method="Nelder-Mead", options={"maxiter": maxiter, "adaptive": True}
    )
    best = gains_of(res.x if res.fun <= cost(x0) else x0)
    plant = DualTable(table=table, specimen=specimen, controller=best)
    return TuningResult(gains=best, performance=performance(plant, band), iterations=int(res.nit))


def _print_report(result: Any) -> None:  # pragma: no cover - used by ``python -m plants.tuning``
    print(result.gains)
    for k, v in result.performance.as_dict().items():
        print(f"  {k:<22} {v:.4g}")


if __name__ == "__main__":  # pragma: no cover
    _print_report(tune_controller())
