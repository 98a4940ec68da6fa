"""The seed's closed form of the dual-table transfer matrix, Eqs. 10-12.

For two identical tables, seed Eq. 10 gives the table accelerations in terms
of the blocks

* ``G1 = V s / (4 β A_p²) + (K_c + C_c) / A_p²`` (Eq. 7),
* ``G_p = M_s s² + 2cs + 2k``, ``G_p1 = cs + k`` (Eq. 11),
* ``G_f = G1 (M_t s² + (c + c_t) s + k) + s + (k_q / A_p) G_q G5``, ``G_fa = G_f / s²``,
* ``G4`` (reference generator with the reference side of the control law),
  ``G5`` (feedback side, sensors included) and the servo valve ``G_q``,

as ``G11 = G22 = (k_q/A_p) G_q G4 (G_p G_fa s² - G1 G_p1²) / (G_p G_fa² s² - 2 G1 G_p1² G_fa)``
and ``G12 = G21 = (k_q/A_p) G_q G4 G1 G_p1² / (same denominator)`` (Eq. 12).

Two details differ from the printed equations, and both are stated where the
model is used: the table damping ``c_t`` (absent from seed Eq. 1) adds to the
link damping in ``G_f``; and the valve ``G_q`` multiplies ``G5`` inside
``G_f``, because the feedback command passes the valve as the reference
command does (the printed ``G_f`` writes ``G5`` alone, which is the same if
``G5`` is read as including the valve).

:func:`eq12_response` evaluates these expressions numerically; the block
model :class:`~plants.dual_table.DualTable` must agree with them (a test).
"""

from __future__ import annotations

import numpy as np

from plants.parameters import ControllerGains, SecondOrder, SpecimenParameters, TableParameters

__all__ = ["eq12_response", "g4", "g5"]


def _lag(block: SecondOrder, s: np.ndarray) -> np.ndarray:
    return block.omega**2 / (s**2 + 2 * block.zeta * block.omega * s + block.omega**2)


def g4(g: ControllerGains, s: np.ndarray) -> np.ndarray:
    """Reference side: from the reference acceleration to the controller output (V per m/s²)."""
    x_r = 1.0 / (s**2 + g.alpha * s + g.beta)
    return x_r * (
        (g.f_d + g.k_d)
        + (g.f_v + g.k_v) * s
        + (g.f_a + g.k_a) * s**2
        + (g.f_j + g.k_j) * s**3 / (g.T_D * s + 1)
    )


def g5(t: TableParameters, g: ControllerGains, s: np.ndarray) -> np.ndarray:
    """Feedback side: table displacement to controller output (V/m), sensors included."""
    sd = _lag(t.displacement_sensor, s)
    sa = _lag(t.acceleration_sensor, s) * s**2
    w = g.velocity_crossover
    vm = (w * s * sd + sa) / (s + w)
    return g.k_d * sd + g.k_v * vm + g.k_a * sa + g.k_j * s * sa / (g.T_D * s + 1)


def eq12_response(
    table: TableParameters,
    specimen: SpecimenParameters,
    gains: ControllerGains,
    freqs_hz: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``(G11, G12)`` of seed Eq. 12 at ``freqs_hz`` (complex arrays), symmetric tables."""
    s = 2j * np.pi * np.asarray(freqs_hz, dtype=float)
    t, sp = table, specimen
    G1 = t.V * s / (4 * t.beta_e * t.A_p**2) + (t.K_c + t.C_c) / t.A_p**2
    Gp = sp.M_s * s**2 + 2 * sp.c * s + 2 * sp.k
    Gp1 = sp.c * s + sp.k
    Gq = _lag(t.valve, s)
    Gf = G1 * (t.M_t * s**2 + (sp.c + t.c_t) * s + sp.k) + s + t.k_q / t.A_p * Gq * g5(t, gains, s)
    Gfa = Gf / s**2
    den = Gp * Gfa**2 * s**2 - 2 * G1 * Gp1**2 * Gfa
    pre = t.k_q / t.A_p * Gq * g4(gains, s)
    G11 = pre * (Gp * Gfa * s**2 - G1 * Gp1**2) / den
    G12 = pre * G1 * Gp1**2 / den
    return G11, G12
