"""The blocks of the dual-table closed loop, as python-control state-space systems.

Each function returns a continuous-time :class:`control.StateSpace` with named
input and output signals; :func:`plants.dual_table.build_closed_loop` joins
them by name with :func:`control.interconnect`. Table ``i`` (1 or 2) names its
signals with the suffix ``i``:

=========  ==================================================  =========
signal     meaning                                             unit
=========  ==================================================  =========
``ref``    reference acceleration (the wave)                   m/s²
``xr``…    generator outputs: x_r, v_r, a_r, j_r               m, m/s, …
``xm``     measured displacement (LVDT)                        m
``acc``    measured acceleration (accelerometer)               m/s²
``vm``     synthesized velocity                                m/s
``jm``     measured jerk                                       m/s³
``cmd``    controller output (servo-amplifier command)         V
``spool``  valve opening E of seed Eq. 4                       V
``p``      load pressure p_L                                   Pa
``F``      actuator force A_p p_L                              N
``x v a``  table displacement, velocity, acceleration          m, m/s, m/s²
``xs vs``  specimen displacement, velocity                     m, m/s
``as``     specimen acceleration                               m/s²
=========  ==================================================  =========
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Union

import control
import numpy as np

from plants.frame import chain_matrices, storey_signals
from plants.parameters import ControllerGains, SecondOrder, SpecimenParameters, TableParameters

if TYPE_CHECKING:
    from plants.frame import FrameSpecimen

#: A specimen: the seed's one mass or a frame of storeys (the same protocol).
Specimen = Union["SpecimenParameters", "FrameSpecimen"]

__all__ = [
    "actuator",
    "controller",
    "generator",
    "hydraulics",
    "jerk_meter",
    "mechanics",
    "second_order",
    "sensors",
    "velocity_synthesizer",
]


def second_order(lag: SecondOrder, inp: str, out: str, name: str) -> control.StateSpace:
    """Unit-gain ``ω²/(s² + 2ζωs + ω²)`` from ``inp`` to ``out`` (valve, sensors)."""
    w, z = lag.omega, lag.zeta
    A = [[0.0, 1.0], [-(w**2), -2 * z * w]]
    B = [[0.0], [w**2]]
    C = [[1.0, 0.0]]
    return control.ss(
        A, B, C, [[0.0]], inputs=[inp], outputs=[out], name=name, states=[f"{name}.y", f"{name}.dy"]
    )


def generator(g: ControllerGains, i: int) -> control.StateSpace:
    """Reference generator ``G4``: r → (x_r, v_r, a_r, j_r), drift-free (see ControllerGains)."""
    a, b, td = g.alpha, g.beta, g.T_D
    # states: x_r, v_r, w (jerk filter)
    A = [[0.0, 1.0, 0.0], [-b, -a, 0.0], [-b / td, -a / td, -1.0 / td]]
    B = [[0.0], [1.0], [1.0 / td]]
    C = [
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-b, -a, 0.0],
        [-b / td, -a / td, -1.0 / td],
    ]
    D = [[0.0], [0.0], [1.0], [1.0 / td]]
    return control.ss(
        A,
        B,
        C,
        D,
        inputs=[f"ref{i}"],
        outputs=[f"xr{i}", f"vr{i}", f"ar{i}", f"jr{i}"],
        name=f"generator{i}",
        states=[f"generator{i}.xr", f"generator{i}.vr", f"generator{i}.w"],
    )


def sensors(t: TableParameters, i: int) -> list[control.StateSpace]:
    """Table ``i``'s LVDT (``x`` → ``xm``) and accelerometer (``a`` → ``acc``) (both loops)."""
    return [
        second_order(t.displacement_sensor, f"x{i}", f"xm{i}", f"lvdt{i}"),
        second_order(t.acceleration_sensor, f"a{i}", f"acc{i}", f"accelerometer{i}"),
    ]


def actuator(t: TableParameters, i: int) -> list[control.StateSpace]:
    """Table ``i``'s servo valve (``cmd`` → ``spool``) and hydraulics (seed Eqs. 4-6)."""
    return [second_order(t.valve, f"cmd{i}", f"spool{i}", f"valve{i}"), hydraulics(t, i)]


def velocity_synthesizer(g: ControllerGains, i: int) -> control.StateSpace:
    """``v_m = (ω_v s x_m + a_m) / (s + ω_v)``: LVDT at low, accelerometer at high frequency."""
    w = g.velocity_crossover
    return control.ss(
        [[-w]],
        [[-(w**2), 1.0]],
        [[1.0]],
        [[w, 0.0]],
        inputs=[f"xm{i}", f"acc{i}"],
        outputs=[f"vm{i}"],
        name=f"velsynth{i}",
        states=[f"velsynth{i}.q"],
    )


def jerk_meter(g: ControllerGains, i: int) -> control.StateSpace:
    """``j_m = s a_m / (T_D s + 1)``."""
    td = g.T_D
    return control.ss(
        [[-1.0 / td]],
        [[1.0 / td]],
        [[-1.0 / td]],
        [[1.0 / td]],
        inputs=[f"acc{i}"],
        outputs=[f"jm{i}"],
        name=f"jerk{i}",
        states=[f"jerk{i}.w"],
    )


def controller(g: ControllerGains, i: int) -> control.StateSpace:
    """Static multi-parameter control law (feedforward plus feedback on the errors)."""
    D = [
        [g.f_d + g.k_d, g.f_v + g.k_v, g.f_a + g.k_a, g.f_j + g.k_j, -g.k_d, -g.k_v, -g.k_a, -g.k_j]
    ]
    return control.ss(
        [],
        [],
        [],
        D,
        inputs=[f"xr{i}", f"vr{i}", f"ar{i}", f"jr{i}", f"xm{i}", f"vm{i}", f"acc{i}", f"jm{i}"],
        outputs=[f"cmd{i}"],
        name=f"controller{i}",
    )


def hydraulics(t: TableParameters, i: int) -> control.StateSpace:
    """Seed Eqs. 4-6: ``V/(4β) ṗ = k_q E - (K_c + C_c) p - A_p v``; ``F = A_p p``."""
    cap = t.V / (4 * t.beta_e)
    A = [[-(t.K_c + t.C_c) / cap]]
    B = [[t.k_q / cap, -t.A_p / cap]]
    C = [[1.0], [t.A_p]]
    return control.ss(
        A,
        B,
        C,
        np.zeros((2, 2)),
        inputs=[f"spool{i}", f"v{i}"],
        outputs=[f"p{i}", f"F{i}"],
        name=f"hydraulics{i}",
        states=[f"hydraulics{i}.p"],
    )


def mechanics(t1: TableParameters, t2: TableParameters, s: Specimen) -> control.StateSpace:
    """Seed Eq. 1 with table damping: two tables and the specimen on its two base links.

    ``M_t ẍ_i = F_i - c_t ẋ_i - c_1 (ẋ_i - ẋ_1') - k_1 (x_i - x_1')`` for each
    table, and the specimen's storeys ``M ẍ' + C ẋ' + K x' = Σ_i [k_1 (x_i - ·)
    + c_1 (ẋ_i - ·)]`` on storey 1 (:mod:`plants.frame`; one storey: the seed's
    ``M_s ẍ_s = -Σ_i [c (ẋ_s - ẋ_i) + k (x_s - x_i)]``).
    """
    n = s.n_storeys
    k1, c1 = s.stiffnesses[0], s.dampings[0]
    Mf, Cf, Kf = chain_matrices(s.masses, s.stiffnesses, s.dampings)
    # states: x1, v1, x2, v2, then each storey's displacement and velocity
    nx = 4 + 2 * n
    A = np.zeros((nx, nx))
    A[0, 1] = A[2, 3] = 1.0
    for i, (row, t) in enumerate(((1, t1), (3, t2))):
        A[row, 2 * i] = -k1 / t.M_t
        A[row, 2 * i + 1] = -(t.c_t + c1) / t.M_t
        A[row, 4] = k1 / t.M_t
        A[row, 5] = c1 / t.M_t
    for j in range(n):
        A[4 + 2 * j, 5 + 2 * j] = 1.0
        row = 5 + 2 * j
        A[row, 4::2] = -Kf[j] / Mf[j]
        A[row, 5::2] = -Cf[j] / Mf[j]
    A[5, [0, 2]] = k1 / Mf[0]  # the base links pull storey 1 towards both tables
    A[5, [1, 3]] = c1 / Mf[0]
    B = np.zeros((nx, 2))
    B[1, 0] = 1 / t1.M_t
    B[3, 1] = 1 / t2.M_t
    names = storey_signals(n)
    states = ["x1", "v1", "x2", "v2", *[name for x, v, _ in names for name in (x, v)]]
    outs = ["x1", "v1", "a1", "x2", "v2", "a2", *[name for trio in names for name in trio]]
    C = np.zeros((len(outs), nx))
    D = np.zeros((len(outs), 2))
    for r, name in enumerate(outs):
        if name in states:
            C[r, states.index(name)] = 1.0
    for acc, vel in (("a1", "v1"), ("a2", "v2"), *[(a, v) for _, v, a in names]):
        row = states.index(vel)
        C[outs.index(acc)], D[outs.index(acc)] = A[row], B[row]
    return control.ss(A, B, C, D, inputs=["F1", "F2"], outputs=outs, name="mechanics",
                      states=states)  # fmt: skip
