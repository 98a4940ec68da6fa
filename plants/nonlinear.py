"""The nonlinear dual-table plant (beyond the seed, whose model is linear).

Same blocks and parameters as :class:`~plants.dual_table.DualTable`, with the
nonlinearities of a real servo-hydraulic table:

* **orifice law** with supply pressure:
  ``Q_L = k_q E sqrt(1 - sign(E) p_L / P_s) - K_c p_L`` (reduces to seed Eq. 4
  when ``|p_L| << P_s``);
* **saturation** of the servo-amplifier command (``command_limit``) and of the
  spool opening (``spool_limit``, which with k_q sets the rated flow);
* **friction**: Coulomb ``F_c tanh(v / v_s)`` plus viscous
  ``(c_t - F_c / v_s) v``, so the small-velocity slope is the linear model's
  ``c_t``;
* **stroke and velocity limits**: leaving ``± stroke`` or exceeding
  ``velocity_limit`` raises :class:`~plants.limits.StrokeLimitError` naming
  the time and the table, unless ``clip=True`` asks to stop the table at its
  end stops / clamp its speed. Run within its limits
  (:meth:`~plants.dual_table.PlantSimulation.with_limits`), a saturated valve
  (the command past ``command_limit`` or the spool at its stop) raises
  :class:`~plants.limits.ValveLimitError` as well, checked at every step.

The equations are integrated with a fixed-step fourth-order Runge-Kutta
scheme at ``rate`` Hz (4 kHz by default, at least 1 kHz: the digital
controller's rate), with the references held over each data sample. Each
recorded signal passes the recorder's anti-aliasing filter (integrated with
the plant, :mod:`plants.recorder`) and is decimated to the data's dt. At small
amplitude every nonlinearity vanishes and the plant equals the linear one.

The specimen is the linear plant's: the seed's one mass on two links, or a
multi-storey frame (:class:`~plants.frame.FrameSpecimen`), whose storey 1
hangs on the two base links and whose interstorey springs and dashpots are
linear (the nonlinearities are the tables'). A damage schedule multiplies
every stiffness of the specimen. :meth:`NonlinearDualTable.frame_from_config`
(plant kind ``frame-nonlinear``) is the plant with the default three-storey
frame.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numpy.typing import ArrayLike

from plants import limits, recorder
from plants.dual_table import (
    DualTable,
    PlantSimulation,
    Specimen,
    StiffnessSchedule,
    _check_dt,
    _check_reference,
    _segments,
    config_parts,
)
from plants.frame import FrameSpecimen
from plants.parameters import ControllerGains, TableParameters

if TYPE_CHECKING:
    from sysid.modal import Mode

__all__ = ["NonlinearDualTable"]

#: The kernel's states of the two tables (14 each), ahead of the storeys'; its signals are
#: the tables' 18 of :data:`~plants.dual_table.SIGNALS` (acc1 to spool2), then each storey's 3.
TABLE_STATES = 28


def _table_vector(t: TableParameters, g: ControllerGains) -> np.ndarray:
    return np.array([
        t.M_t, t.A_p, t.k_q, t.K_c, t.C_c, t.V, t.beta_e,
        t.c_t - t.coulomb_friction / t.friction_velocity, t.coulomb_friction, t.friction_velocity,
        t.P_s, t.valve.omega, t.valve.zeta, t.displacement_sensor.omega, t.displacement_sensor.zeta,
        t.acceleration_sensor.omega, t.acceleration_sensor.zeta, t.command_limit, t.spool_limit,
        t.stroke, t.velocity_limit,
        g.T_D, g.alpha, g.beta, g.velocity_crossover, g.k_d, g.k_v, g.k_a, g.k_j,
        g.f_d, g.f_v, g.f_a, g.f_j,
    ])  # fmt: skip


@numba.njit(cache=True)
def _clip(v, lim):  # pragma: no cover - compiled
    return min(max(v, -lim), lim)


@numba.njit(cache=True)
def _table_rhs(s, i, ri, p, k1, c1, xs, vs, d, sig):  # pragma: no cover - compiled
    """Table ``i``'s derivatives and signals; returns its base link's force on the table."""
    o = i * 14
    x, v, pl, E, dE = s[o], s[o + 1], s[o + 2], s[o + 3], s[o + 4]
    yd, dyd, ya, dya, q, wm = s[o + 5], s[o + 6], s[o + 7], s[o + 8], s[o + 9], s[o + 10]
    xr, vr, wr = s[o + 11], s[o + 12], s[o + 13]
    td, al, be, wv = p[21], p[22], p[23], p[24]
    # reference generator
    ar = ri - al * vr - be * xr
    jr = (ar - wr) / td
    # measurements
    xm, am = yd, ya
    vm = q + wv * xm
    jm = (am - wm) / td
    cmd = (
        (p[29] + p[25]) * xr
        + (p[30] + p[26]) * vr
        + (p[31] + p[27]) * ar
        + (p[32] + p[28]) * jr
        - p[25] * xm
        - p[26] * vm
        - p[27] * am
        - p[28] * jm
    )
    cmd_s = _clip(cmd, p[17])
    # valve and hydraulics (orifice law)
    es = _clip(E, p[18])
    arg = 1.0 - (pl / p[10] if es >= 0.0 else -pl / p[10])
    flow = p[2] * es * math.sqrt(max(arg, 0.0)) - p[3] * pl
    dpl = 4.0 * p[6] / p[5] * (flow - p[1] * v - p[4] * pl)
    force = p[1] * pl
    friction = p[7] * v + p[8] * math.tanh(v / p[9])
    link = c1 * (v - vs) + k1 * (x - xs)
    acc = (force - friction - link) / p[0]
    wvl, zv = p[11], p[12]
    wd, zd = p[13], p[14]
    wa, za = p[15], p[16]
    d[o] = v
    d[o + 1] = acc
    d[o + 2] = dpl
    d[o + 3] = dE
    d[o + 4] = wvl * wvl * (cmd_s - E) - 2.0 * zv * wvl * dE
    d[o + 5] = dyd
    d[o + 6] = wd * wd * (x - yd) - 2.0 * zd * wd * dyd
    d[o + 7] = dya
    d[o + 8] = wa * wa * (acc - ya) - 2.0 * za * wa * dya
    d[o + 9] = -wv * q + am - wv * wv * xm
    d[o + 10] = (am - wm) / td
    d[o + 11] = vr
    d[o + 12] = ar
    d[o + 13] = (ar - wr) / td
    # signals, in the order of SIGNALS
    sig[0 + i] = am  # acc1, acc2
    sig[2 + i] = acc  # a1, a2
    sig[4 + i] = x  # x1, x2
    sig[6 + i] = v  # v1, v2
    sig[8 + i] = xm  # xm1, xm2
    sig[10 + i] = pl  # p1, p2
    sig[12 + i] = force  # F1, F2
    sig[14 + i] = cmd  # cmd1, cmd2
    sig[16 + i] = E  # spool1, spool2
    return link


@numba.njit(cache=True)
def _storeys_rhs(s, spec, kfac, link_sum, d, sig):  # pragma: no cover - compiled
    """The storeys' derivatives and signals: storey 1 on the base links' force ``link_sum``.

    ``spec`` rows: masses, stiffnesses, dampings (storey 1 first); the chain's
    springs and dashpots are linear, every stiffness times ``kfac``.
    """
    n = spec.shape[1]
    below = link_sum  # the force on storey j from below (the base links, storey j - 1)
    for j in range(n):
        o = TABLE_STATES + 2 * j
        x, v = s[o], s[o + 1]
        if j + 1 < n:  # the force on storey j from storey j + 1
            above = spec[2, j + 1] * (s[o + 3] - v) + spec[1, j + 1] * kfac * (s[o + 2] - x)
            a = (below + above) / spec[0, j]
            below = -above
        else:
            a = below / spec[0, j]
        d[o] = v
        d[o + 1] = a
        sig[18 + 3 * j] = x  # xs, vs, as (one storey) or xs{j}, vs{j}, as{j}
        sig[19 + 3 * j] = v
        sig[20 + 3 * j] = a


@numba.njit(cache=True)
def _rhs(s, r, P, spec, kfac, Af, Bf, Cf, rec, d, sig):  # pragma: no cover - compiled
    """Derivative ``d`` of state ``s`` and all signals ``sig`` (order of the plant's signals)."""
    k1, c1 = spec[1, 0] * kfac, spec[2, 0]
    xs, vs = s[TABLE_STATES], s[TABLE_STATES + 1]
    link_sum = 0.0
    for i in range(2):
        link_sum += _table_rhs(s, i, r[i], P[i], k1, c1, xs, vs, d, sig)
    _storeys_rhs(s, spec, kfac, link_sum, d, sig)
    # recorder filters on the recorded signals
    nf = Af.shape[0]
    off = TABLE_STATES + 2 * spec.shape[1]
    for j in range(rec.shape[0]):
        base = off + j * nf
        val = sig[rec[j]]
        for a in range(nf):
            acc_f = Bf[a] * val
            for b in range(nf):
                acc_f += Af[a, b] * s[base + b]
            d[base + a] = acc_f


@numba.njit(cache=True)
def _integrate(  # pragma: no cover - compiled
    u, kfac, P, spec, Af, Bf, Cf, rec, substeps, h, clip, filtered, valve
):
    n = u.shape[0]
    nrec = rec.shape[0]
    nf = Af.shape[0]
    off = TABLE_STATES + 2 * spec.shape[1]  # the recorder filters' states
    ns = off + nrec * nf
    s = np.zeros(ns)
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    tmp = np.empty(ns)
    sig = np.empty(18 + 3 * spec.shape[1])
    out = np.empty((n, nrec))
    r = np.empty(2)
    for kk in range(n):
        r[0] = u[kk, 0]
        r[1] = u[kk, 1]
        # record at the sample instant
        if filtered:
            for j in range(nrec):
                acc = 0.0
                for a in range(nf):
                    acc += Cf[a] * s[off + j * nf + a]
                out[kk, j] = acc
        else:
            _rhs(s, r, P, spec, kfac[kk], Af, Bf, Cf, rec, k1, sig)
            for j in range(nrec):
                out[kk, j] = sig[rec[j]]
        for _ in range(substeps):
            _rhs(s, r, P, spec, kfac[kk], Af, Bf, Cf, rec, k1, sig)
            if valve:  # within the limits: a command past the amplifier's is refused
                for i in range(2):
                    if abs(sig[14 + i]) > P[i, 17]:
                        return out, kk, i, 3
            for a in range(ns):
                tmp[a] = s[a] + 0.5 * h * k1[a]
            _rhs(tmp, r, P, spec, kfac[kk], Af, Bf, Cf, rec, k2, sig)
            for a in range(ns):
                tmp[a] = s[a] + 0.5 * h * k2[a]
            _rhs(tmp, r, P, spec, kfac[kk], Af, Bf, Cf, rec, k3, sig)
            for a in range(ns):
                tmp[a] = s[a] + h * k3[a]
            _rhs(tmp, r, P, spec, kfac[kk], Af, Bf, Cf, rec, k4, sig)
            for a in range(ns):
                s[a] += h / 6.0 * (k1[a] + 2.0 * k2[a] + 2.0 * k3[a] + k4[a])
            for i in range(2):
                o = i * 14
                lim_e = P[i, 18]
                if valve and abs(s[o + 3]) > lim_e:  # within the limits: no spool at its stop
                    return out, kk, i, 4
                if s[o + 3] > lim_e and s[o + 4] > 0.0:  # spool at its stop
                    s[o + 3] = lim_e
                    s[o + 4] = 0.0
                elif s[o + 3] < -lim_e and s[o + 4] < 0.0:
                    s[o + 3] = -lim_e
                    s[o + 4] = 0.0
                stroke, vlim = P[i, 19], P[i, 20]
                if abs(s[o]) > stroke:
                    if not clip:
                        return out, kk, i, 1
                    s[o] = stroke if s[o] > 0 else -stroke
                    if s[o] * s[o + 1] > 0.0:
                        s[o + 1] = 0.0
                if abs(s[o + 1]) > vlim:
                    if not clip:
                        return out, kk, i, 2
                    s[o + 1] = vlim if s[o + 1] > 0 else -vlim
    return out, -1, -1, 0


class NonlinearDualTable(PlantSimulation):
    """Nonlinear dual-table plant; parameters as :class:`~plants.dual_table.DualTable`.

    The specimen is the seed's one mass on two links or a multi-storey frame
    (:class:`~plants.frame.FrameSpecimen`, linear storeys on the nonlinear
    tables); the output signals are the linear plant's (:attr:`signals`).

    Parameters
    ----------
    table, table2, specimen, controller, controller2 :
        As for :class:`~plants.dual_table.DualTable` (validated the same way,
        and its linearisation must be stable); ``specimen`` a
        :class:`~plants.parameters.SpecimenParameters` or a
        :class:`~plants.frame.FrameSpecimen`.
    rate : float
        Internal integration rate, Hz (>= 1000). Must also resolve the fastest
        mode for the Runge-Kutta scheme (the error says how high it must be).
    clip : bool
        False (default): leaving the stroke or exceeding the velocity limit
        raises :class:`~plants.limits.StrokeLimitError`. True: end stops and speed clamp.
    """

    def __init__(
        self,
        table: TableParameters | None = None,
        table2: TableParameters | None = None,
        specimen: Specimen | None = None,
        controller: ControllerGains | None = None,
        controller2: ControllerGains | None = None,
        *,
        rate: float = 4000.0,
        clip: bool = False,
    ) -> None:
        self.linear = DualTable(table, table2, specimen, controller, controller2)
        if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate >= 1000.0:
            raise ValueError(f"rate must be at least 1000 Hz (the controller's rate); got {rate!r}")
        fastest = float(np.max(np.abs(self.linear.poles())))
        if fastest / rate > 2.5:
            raise ValueError(
                f"rate = {rate:g} Hz is too low for the fixed-step Runge-Kutta scheme: the fastest "
                f"mode has |λ| = {fastest:.4g} rad/s; use rate >= {math.ceil(fastest / 2.5):d} Hz"
            )
        self.rate = float(rate)
        if not isinstance(clip, (bool, np.bool_)) and clip not in (0, 1):
            raise ValueError(f"clip must be true or false; got {clip!r}")  # not "false", a str
        self.clip = bool(clip)
        lin = self.linear
        self._P = np.vstack(
            [_table_vector(lin.table1, lin.gains1), _table_vector(lin.table2, lin.gains2)]
        )
        sp = lin.specimen
        # rows: masses, stiffnesses, dampings, storey 1 first (one column: the seed's specimen)
        self._spec = np.array([sp.masses, sp.stiffnesses, sp.dampings], dtype=np.float64)
        #: The output signals and their units: the linear plant's (the kernel's order).
        self.signals = lin.signals
        self.output_names = lin.output_names
        self._signal_index = {name: i for i, name in enumerate(self.signals)}

    @classmethod
    def from_config(
        cls,
        *,
        table: dict[str, Any] | None = None,
        table2: dict[str, Any] | None = None,
        specimen: dict[str, Any] | None = None,
        controller: dict[str, Any] | None = None,
        controller2: dict[str, Any] | None = None,
        rate: float = 4000.0,
        clip: bool = False,
    ) -> NonlinearDualTable:
        """The plant from plain data, as :meth:`plants.DualTable.from_config`.

        ``rate`` and ``clip`` as for the constructor.

        Parameters
        ----------
        table, table2, specimen, controller, controller2 : dict, optional
            Changes to the default parameters, per part (``table2`` defaults to
            ``table``, ``controller2`` to ``controller``).
        rate : float, default 4000.0
            Internal integration rate, Hz.
        clip : bool, default False
            End stops and speed clamp instead of a stroke error.

        Returns
        -------
        NonlinearDualTable
            The plant with the changed parameters.
        """
        parts = config_parts(table, table2, specimen, controller, controller2)
        linear = DualTable(**parts)
        return cls(
            linear.table1, linear.table2, linear.specimen, linear.gains1, linear.gains2,
            rate=rate, clip=clip,
        )  # fmt: skip

    @classmethod
    def frame_from_config(
        cls,
        *,
        table: dict[str, Any] | None = None,
        table2: dict[str, Any] | None = None,
        specimen: dict[str, Any] | None = None,
        controller: dict[str, Any] | None = None,
        controller2: dict[str, Any] | None = None,
        rate: float = 4000.0,
        clip: bool = False,
    ) -> NonlinearDualTable:
        """The plant with the three-storey frame from plain data (``kind = "frame-nonlinear"``).

        As :meth:`from_config`, with :meth:`~plants.frame.FrameSpecimen.three_storey`
        as the specimen; unknown fields raise ``TypeError``, bad values
        ``ValueError``, both naming the part and the field.

        Parameters
        ----------
        table, table2, controller, controller2 : dict, optional
            Changes to the default parts, as for :meth:`from_config`.
        specimen : dict, optional
            Changes to the frame's fields (``masses``, ``stiffnesses``,
            ``dampings``: one entry per storey, storey 1 first).
        rate : float, default 4000.0
            Internal integration rate, Hz.
        clip : bool, default False
            End stops and speed clamp instead of a stroke error.

        Returns
        -------
        NonlinearDualTable
            The nonlinear plant with the (changed) frame.
        """
        parts = config_parts(table, table2, specimen, controller, controller2,
                             base_specimen=FrameSpecimen.three_storey())  # fmt: skip
        return cls(**parts, rate=rate, clip=clip)

    def __repr__(self) -> str:
        return (
            f"NonlinearDualTable(rate={self.rate:g} Hz, clip={self.clip}, linear={self.linear!r})"
        )

    def linearization(self) -> DualTable:
        """The linear dual table with the same parameters (what it equals at small amplitude).

        Returns
        -------
        DualTable
            The linear plant this one was built on.
        """
        return self.linear

    def true_modes(
        self, dt: float, outputs: Sequence[str], band_hz: tuple[float, float] = (0.0, 20.0)
    ) -> tuple[Mode, ...]:
        """The specimen's modes in the sampled data: those of the linearisation.

        At small amplitude every nonlinearity vanishes and the plant equals its
        linearisation (:meth:`linearization`), whose modes these are
        (:meth:`plants.dual_table.DualTable.true_modes`); at large amplitude the
        data's apparent modes move with the nonlinearities.

        Parameters
        ----------
        dt : float
            Sample interval, s.
        outputs : sequence of str
            The signals the shapes are given at (:attr:`signals`).
        band_hz : (float, float), default (0, 20)
            The band, Hz.

        Returns
        -------
        tuple of Mode
            By frequency.
        """
        return self.linear.true_modes(dt, outputs, band_hz)

    def with_limits(self) -> NonlinearDualTable:
        """This plant within its limits: a saturated valve raises
        :class:`~plants.limits.ValveLimitError`, and the end stops raise instead of clipping.

        Returns
        -------
        NonlinearDualTable
            A shallow copy with ``limits`` set and ``clip`` off; this plant is unchanged.
        """
        rig = copy.copy(self)
        rig.limits, rig.clip = True, False  # the integration checks every limit at every step
        return rig

    def response(
        self,
        u: ArrayLike,
        dt: float,
        outputs: Sequence[str] = ("acc1", "acc2"),
        *,
        stiffness: StiffnessSchedule | None = None,
        antialias: bool = True,
    ) -> np.ndarray:
        """Sampled response (N, len(outputs)) to references ``u`` (N, 2), from rest.

        Parameters
        ----------
        u : array_like, shape (N, 2)
            Reference accelerations of tables 1 and 2, m/s², held over each dt.
        dt : float
            Sample interval, s.
        outputs : sequence of str, default ("acc1", "acc2")
            The signals sampled (:attr:`signals`).
        stiffness : sequence of (float, float), optional
            Damage schedule ``[(t, factor), ...]``: from t (s) on, every stiffness of
            the specimen (its links, a frame's storeys) is ``factor`` times its own.
        antialias : bool, default True
            Sample through the recorder's anti-aliasing filter.

        Returns
        -------
        ndarray, shape (N, len(outputs))
            The sampled signals, in the units of :attr:`signals`.

        Raises
        ------
        ValueError
            ``u`` not (N, 2) or not finite, a bad ``dt``, signal or schedule.
        StrokeLimitError
            A table leaves its stroke or passes its velocity limit (without ``clip``).
        ValveLimitError
            Within its limits, a saturated command or valve.
        """
        u = np.ascontiguousarray(_check_reference(u))
        dt = _check_dt(dt)
        unknown = [o for o in outputs if o not in self._signal_index]
        if unknown:
            raise ValueError(f"unknown signals {unknown}; available: {list(self.signals)}")
        rec = np.array([self._signal_index[o] for o in outputs], dtype=np.int64)
        substeps = max(1, math.ceil(self.rate * dt - 1e-9))
        h = dt / substeps
        kfac = np.ones(u.shape[0])
        for start, stop, factor in _segments(stiffness, u.shape[0], dt):
            kfac[start:stop] = factor
        Af, Bf, Cf = recorder.antialias_filter(dt)
        out, k_bad, table, what = _integrate(
            u,
            kfac,
            self._P,
            self._spec,
            Af,
            Bf[:, 0].copy(),
            Cf[0].copy(),
            rec,
            substeps,
            h,
            self.clip,
            antialias,
            self.limits,
        )
        if what:
            t = self.linear.table1 if table == 0 else self.linear.table2
            kind = ("x", "v", "cmd", "spool")[what - 1]
            advice = (
                limits.ADVICE if what >= 3
                else self._fitting_scale(u, dt, stiffness)
                + "; or pass clip=True to stop the table at its limits"
            )  # fmt: skip
            raise limits.limit_error(kind, table, t, k_bad, dt, advice)
        return out

    def _fitting_scale(self, u: np.ndarray, dt: float, stiffness: StiffnessSchedule | None) -> str:
        """Advice for a stroke or velocity error: the largest scale of ``u`` that fits.

        Estimated from the linearised table, whose displacement and velocity
        are proportional to the references' scale (the nonlinear table's
        differ a little: the advice keeps 5 % in hand).
        """
        try:
            xv = self.linear.response(u, dt, ("x1", "x2", "v1", "v2"), stiffness=stiffness)
        except Exception:  # advice only: never hide the stroke error behind another
            return "scale the wave down"
        limits = np.array(
            [self.linear.table1.stroke, self.linear.table2.stroke,
             self.linear.table1.velocity_limit, self.linear.table2.velocity_limit]
        )  # fmt: skip
        peaks = np.max(np.abs(xv), axis=0)
        factor = 0.95 * float(np.min(limits / np.maximum(peaks, 1e-300)))
        pga_g = float(np.max(np.abs(u))) / 9.80665
        return (
            f"the references (PGA {pga_g:.3g} g) fit the stroke and velocity limits when scaled "
            f"by at most about {factor:.3g}, to a PGA of {factor * pga_g:.3g} g "
            f"(pga={factor * pga_g:.3g} in the dataset settings)"
        )

    def describe(self) -> dict[str, Any]:
        """Plant parameters as plain data (for metadata and reports).

        Returns
        -------
        dict
            The linear plant's, with ``plant`` ``"nonlinear"``, ``rate_hz`` and ``clip``.
        """
        return {
            **self.linear.describe(),
            "plant": "nonlinear",
            "rate_hz": self.rate,
            "clip": self.clip,
        }
