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

import control
import numpy as np

from plants.parameters import ControllerGains, SecondOrder, SpecimenParameters, TableParameters

__all__ = [
    "controller",
    "generator",
    "hydraulics",
    "jerk_meter",
    "mechanics",
    "second_order",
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


def mechanics(
    t1: TableParameters, t2: TableParameters, s: SpecimenParameters
) -> control.StateSpace:
    """Seed Eq. 1 with table damping: two tables and the specimen on its two links.

    ``M_t ẍ_i = F_i - c_t ẋ_i - c (ẋ_i - ẋ_s) - k (x_i - x_s)``,
    ``M_s ẍ_s = -Σ_i [c (ẋ_s - ẋ_i) + k (x_s - x_i)]``.
    """
    k, c = s.k, s.c
    m1, m2, ms = t1.M_t, t2.M_t, s.M_s
    # states: x1, v1, x2, v2, xs, vs
    A = np.zeros((6, 6))
    A[0, 1] = A[2, 3] = A[4, 5] = 1.0
    A[1] = [-k / m1, -(t1.c_t + c) / m1, 0, 0, k / m1, c / m1]
    A[3] = [0, 0, -k / m2, -(t2.c_t + c) / m2, k / m2, c / m2]
    A[5] = [k / ms, c / ms, k / ms, c / ms, -2 * k / ms, -2 * c / ms]
    B = np.zeros((6, 2))
    B[1, 0] = 1 / m1
    B[3, 1] = 1 / m2
    rows = {"x1": 0, "v1": 1, "x2": 2, "v2": 3, "xs": 4, "vs": 5}
    outs = ["x1", "v1", "a1", "x2", "v2", "a2", "xs", "vs", "as"]
    C = np.zeros((len(outs), 6))
    D = np.zeros((len(outs), 2))
    for r, name in enumerate(outs):
        if name in rows:
            C[r, rows[name]] = 1.0
    C[outs.index("a1")], D[outs.index("a1")] = A[1], B[1]
    C[outs.index("a2")], D[outs.index("a2")] = A[3], B[3]
    C[outs.index("as")] = A[5]
    return control.ss(
        A,
        B,
        C,
        D,
        inputs=["F1", "F2"],
        outputs=outs,
        name="mechanics",
        states=["x1", "v1", "x2", "v2", "xs", "vs"],
    )
