"""The linear closed-loop model of the dual-table system (seed Eqs. 1-13).

:class:`DualTable` joins the blocks of :mod:`plants.blocks` — reference
generators, sensors, velocity synthesizers, controllers, servo valves,
hydraulics (Eqs. 4-7) and the mechanics of two tables and the flexible
specimen (Eq. 1) — into one python-control state-space system with named
signals. Its inputs are the two tables' reference accelerations ``ref1``,
``ref2`` (m/s²); its outputs include the measured table accelerations
``acc1``, ``acc2`` (m/s²), the true accelerations ``a1``, ``a2``,
displacements, load pressures and the specimen response (see
:data:`SIGNALS`).

Data are produced by :meth:`DualTable.simulate`, the exact zero-order-hold
discretisation at the data's ``dt``: the references are held constant over
each sample interval, as a digital controller's output is, and the outputs
are the exact samples of the continuous response.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Sequence
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from plants import recorder
from plants.frame import FrameSpecimen, storey_signals
from plants.limits import LIMIT_SIGNALS, check_linear_limits
from plants.parameters import (
    ControllerGains,
    SpecimenParameters,
    TableParameters,
    with_overrides,
)
from sysid import lti
from sysid.data import IOData
from sysid.plant import Plant

if TYPE_CHECKING:  # python-control imports matplotlib.pyplot: only where a system is built
    import control

    from sysid.modal import Mode

#: A specimen: the seed's one mass on two links, or a frame of storeys (:mod:`plants.frame`).
Specimen = SpecimenParameters | FrameSpecimen

__all__ = ["SIGNALS", "DualTable", "StiffnessSchedule", "UnstableClosedLoopError"]

#: Output signals of :attr:`DualTable.system` with their units.
SIGNALS: dict[str, str] = {
    "acc1": "m/s^2", "acc2": "m/s^2",          # measured accelerations (accelerometers)
    "a1": "m/s^2", "a2": "m/s^2",              # true table accelerations (seed Eq. 13)
    "x1": "m", "x2": "m",                      # table displacements
    "v1": "m/s", "v2": "m/s",                  # table velocities
    "xm1": "m", "xm2": "m",                    # measured displacements (LVDT)
    "p1": "Pa", "p2": "Pa",                    # load pressures
    "F1": "N", "F2": "N",                      # actuator forces
    "cmd1": "V", "cmd2": "V",                  # controller outputs
    "spool1": "V", "spool2": "V",              # valve openings E
    "xs": "m", "vs": "m/s", "as": "m/s^2",     # specimen response
}  # fmt: skip

INPUTS = ("ref1", "ref2")

#: The units of a frame storey's signals ``xs{j}``, ``vs{j}``, ``as{j}``.
STOREY_UNITS = ("m", "m/s", "m/s^2")


def signals_for(specimen: Specimen) -> dict[str, str]:
    """The output signals of a plant with this specimen, with their units.

    :data:`SIGNALS` for the seed's one-mass specimen; a frame's storeys
    (:mod:`plants.frame`) replace ``xs``, ``vs``, ``as`` by one trio per storey
    (the storey accelerations as an ideal accelerometer gives them: its own
    dynamics lie far above the frame's modes).
    """
    out = {k: v for k, v in SIGNALS.items() if k not in ("xs", "vs", "as")}
    for trio in storey_signals(specimen.n_storeys):
        out.update(zip(trio, STOREY_UNITS, strict=True))
    return out


#: A damage scenario: ``[(t_0, factor_0), (t_1, factor_1), ...]`` — from time
#: ``t_i`` (s) on, the link stiffness is ``factor_i · k``.
StiffnessSchedule = Sequence[tuple[float, float]]


class UnstableClosedLoopError(ValueError):
    """The closed loop with these parameters and gains has unstable poles."""


def build_closed_loop(
    table1: TableParameters,
    table2: TableParameters,
    specimen: Specimen,
    gains1: ControllerGains,
    gains2: ControllerGains,
    *,
    open_at: int | None = None,
) -> control.StateSpace:
    """Interconnect the blocks by signal name.

    With ``open_at=i`` the loop of table i is cut at its servo-valve command:
    the result maps an injected command ``cmd{i}`` to the controller output
    ``u{i}`` (references zero), so that ``-G`` is the loop transfer function.
    """
    import control

    from plants import blocks  # python-control's: built on use, not on import

    systems = [blocks.mechanics(table1, table2, specimen)]
    for i, t, g in ((1, table1, gains1), (2, table2, gains2)):
        ctrl = blocks.controller(g, i)
        if open_at == i:
            ctrl = control.ss(
                ctrl.A,
                ctrl.B,
                ctrl.C,
                ctrl.D,
                inputs=ctrl.input_labels,
                outputs=[f"u{i}"],
                name=f"controller{i}",
            )
        systems += [
            blocks.generator(g, i),
            *blocks.sensors(t, i),
            blocks.velocity_synthesizer(g, i),
            blocks.jerk_meter(g, i),
            ctrl,
            *blocks.actuator(t, i),
        ]
    if open_at is not None:
        return control.interconnect(
            systems, inplist=[f"cmd{open_at}", *INPUTS], outlist=[f"u{open_at}"], check_unused=False
        )[0, 0]
    outs = list(signals_for(specimen))
    return control.interconnect(
        systems,
        inplist=list(INPUTS),
        outlist=outs,
        inputs=list(INPUTS),
        outputs=outs,
        check_unused=False,
        name="dual_table",
    )


@numba.njit(cache=True)
def _ss_loop(Ad, Bd, C, D, u, x0):  # pragma: no cover - compiled
    n = u.shape[0]
    nx = Ad.shape[0]
    y = np.empty((n, C.shape[0]))
    x = x0.copy()
    xn = np.empty(nx)
    for k in range(n):
        for r in range(C.shape[0]):
            acc = 0.0
            for j in range(nx):
                acc += C[r, j] * x[j]
            for j in range(u.shape[1]):
                acc += D[r, j] * u[k, j]
            y[k, r] = acc
        for r in range(nx):
            acc = 0.0
            for j in range(nx):
                acc += Ad[r, j] * x[j]
            for j in range(u.shape[1]):
                acc += Bd[r, j] * u[k, j]
            xn[r] = acc
        x[:] = xn
    return y, x


def zoh(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation ``(e^{A dt}, ∫ e^{Aτ} dτ B)``."""
    nx, nu = B.shape
    M = np.zeros((nx + nu, nx + nu))
    M[:nx, :nx] = A * dt
    M[:nx, nx:] = B * dt
    E = scipy.linalg.expm(M)
    return E[:nx, :nx], E[:nx, nx:]


def _check_dt(dt: Any) -> float:
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
        raise ValueError(f"dt must be a positive sample interval in seconds; got {dt!r}")
    return float(dt)


def _check_reference(u: ArrayLike) -> np.ndarray:
    u = np.asarray(u, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] != 2:
        raise ValueError(
            f"u must hold the two reference accelerations, shape (N, 2); got {u.shape}"
        )
    bad = ~np.isfinite(u)
    if bad.any():
        k, ch = np.argwhere(bad)[0]
        raise ValueError(f"u is not finite at sample {k}, table {ch + 1}")
    return u


class PlantSimulation(Plant):
    """``simulate`` for the dual-table plants: their ``response`` as IOData with metadata.

    Implements the plant protocol of :mod:`sysid.plant`: inputs ``ref1``,
    ``ref2`` (the tables' reference accelerations, m/s²), default outputs
    ``acc1``, ``acc2`` (their measured accelerations, m/s²).
    """

    input_names: tuple[str, ...] = INPUTS
    #: The unit of every input (the references' m/s²; the open loop's valve commands, V).
    input_unit: str = "m/s^2"
    #: The plant's output signals and their units (:func:`signals_for`).
    signals: dict[str, str] = SIGNALS
    output_names: tuple[str, ...] = ("acc1", "acc2")
    #: Whether the plant refuses a drive past the tables' limits (:meth:`with_limits`).
    limits: bool = False

    def with_limits(self) -> PlantSimulation:
        """This plant run within its tables' stroke, velocity and valve limits.

        Its response then raises :class:`~plants.limits.StrokeLimitError`
        or :class:`~plants.limits.ValveLimitError` (naming the table, the
        limit and the time) for a drive that would pass one
        (:mod:`plants.limits`); within them its response is this plant's.

        Returns
        -------
        PlantSimulation
            A shallow copy with ``limits`` set; this plant is unchanged.
        """
        rig = copy.copy(self)
        rig.limits = True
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
        raise NotImplementedError

    def simulate(
        self,
        u: ArrayLike,
        dt: float,
        *,
        outputs: Sequence[str] | None = None,
        stiffness: StiffnessSchedule | None = None,
        antialias: bool = True,
        meta: dict[str, Any] | None = None,
    ) -> IOData:
        """Simulate from rest and return IOData: u = references, y = ``outputs``.

        Parameters
        ----------
        u : array_like (N, 2)
            Reference accelerations of tables 1 and 2, m/s², held over each dt.
        dt : float
            Sample interval, s.
        outputs : sequence of str, optional
            Signals for ``y`` (default :attr:`output_names`: the measured table
            accelerations, and with a frame specimen its storeys' too); see :attr:`signals`.
        stiffness : damage schedule, optional
        antialias : bool
            Record through the anti-aliasing filter (default) or sample directly.
        meta : dict, optional
            Extra metadata for the IOData.

        Returns
        -------
        IOData
            ``u`` (the :attr:`input_names`: ``ref1``, ``ref2`` in m/s², the open loop's
            ``cmd1``, ``cmd2`` in V) and ``y`` (the ``outputs``, with their units),
            with the plant's parameters, dt and the recording in the metadata.
        """
        outputs = tuple(self.output_names if outputs is None else outputs)
        y = self.response(u, dt, outputs, stiffness=stiffness, antialias=antialias)
        info = {**self.describe(), "dt": dt, "antialias": bool(antialias)}
        if self.limits:
            info["limits"] = "within the stroke, velocity and valve limits (past them: refused)"
        if antialias:
            info["antialias_filter"] = (
                f"4th-order Bessel, -3 dB at {recorder.ANTIALIAS_FRACTION / dt:g} Hz"
            )
        if stiffness is not None:
            info["stiffness_schedule"] = [[float(t), float(f)] for t, f in stiffness]
        info.update(meta or {})
        return IOData(
            u=u, y=y, dt=dt, input_names=list(self.input_names), output_names=list(outputs),
            units={**dict.fromkeys(self.input_names, self.input_unit),
                   **{o: self.signals[o] for o in outputs}},
            meta=info,
        )  # fmt: skip


class DualTable(PlantSimulation):
    """Linear model of two shaking tables under multi-parameter control with a flexible specimen.

    Parameters
    ----------
    table : TableParameters, optional
        Table 1 (default: the LNEC-based defaults).
    table2 : TableParameters, optional
        Table 2; defaults to the same as table 1. Give another one for an
        asymmetric pair (e.g. ``table.replace(M_t=2200.0)``).
    specimen : SpecimenParameters or FrameSpecimen, optional
        The flexible specimen (default 2 t, link mode 4 Hz, 5 % damping), or a
        multi-storey frame (:class:`~plants.frame.FrameSpecimen`).
    controller : ControllerGains, optional
        Gains of both tables' controllers (default: tuned, :mod:`plants.tuning`).
    controller2 : ControllerGains, optional
        Gains of table 2 if they differ.

    Raises
    ------
    ValueError, TypeError
        A non-physical parameter (the message names it).
    UnstableClosedLoopError
        The closed loop is unstable; the message lists the unstable poles.

    Examples
    --------
    >>> plant = DualTable()
    >>> data = plant.simulate(u, dt=0.01)        # doctest: +SKIP
    >>> G = plant.transfer_matrix()              # 2x2 system of seed Eq. 13
    """

    @classmethod
    def from_config(
        cls,
        *,
        table: dict[str, Any] | None = None,
        table2: dict[str, Any] | None = None,
        specimen: dict[str, Any] | None = None,
        controller: dict[str, Any] | None = None,
        controller2: dict[str, Any] | None = None,
    ) -> DualTable:
        """The plant from plain data: changes to the default parameters, per part.

        What a study's ``[plants.NAME]`` table gives (``table = {M_t = 2200.0}``);
        ``table2`` defaults to ``table`` and ``controller2`` to ``controller``.
        Unknown fields raise ``TypeError``, bad values ``ValueError``, both
        naming the part and the field.

        Parameters
        ----------
        table : dict, optional
            Changes to table 1's default :class:`~plants.parameters.TableParameters`
            (a nested mapping for ``valve`` and the sensors).
        table2 : dict, optional
            Changes for table 2 (default: table 1's).
        specimen : dict, optional
            Changes to the default :class:`~plants.parameters.SpecimenParameters`.
        controller : dict, optional
            Changes to the default :class:`~plants.parameters.ControllerGains`.
        controller2 : dict, optional
            Changes for table 2's controller (default: table 1's).

        Returns
        -------
        DualTable
            The plant with the changed parameters.
        """
        return cls(**config_parts(table, table2, specimen, controller, controller2))

    def __init__(
        self,
        table: TableParameters | None = None,
        table2: TableParameters | None = None,
        specimen: Specimen | None = None,
        controller: ControllerGains | None = None,
        controller2: ControllerGains | None = None,
    ) -> None:
        self.table1 = table if table is not None else TableParameters()
        self.table2 = table2 if table2 is not None else self.table1
        self.specimen = specimen if specimen is not None else SpecimenParameters()
        self.gains1 = controller if controller is not None else ControllerGains()
        self.gains2 = controller2 if controller2 is not None else self.gains1
        for obj, where, cls in (
            (self.table1, "table", TableParameters),
            (self.table2, "table2", TableParameters),
            (self.specimen, "specimen", (SpecimenParameters, FrameSpecimen)),
            (self.gains1, "controller", ControllerGains),
            (self.gains2, "controller2", ControllerGains),
        ):
            if not isinstance(obj, cls):
                kinds = " or ".join(c.__name__ for c in (cls if isinstance(cls, tuple) else (cls,)))
                raise TypeError(f"{where} must be a {kinds}; got {type(obj).__name__}")
            obj.validate(where)
        self.signals = signals_for(self.specimen)
        if self.specimen.n_storeys > 1:  # a modal test measures the storeys too
            storeys = tuple(a for _, _, a in storey_signals(self.specimen.n_storeys))
            self.output_names = ("acc1", "acc2", *storeys)
        self.system = self._build_system()
        self._check_stable(np.linalg.eigvals(self.system.A))
        self._discrete: dict[
            tuple[float, tuple[str, ...], bool, tuple[str, ...]],
            tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
        ] = {}

    def _build_system(self) -> control.StateSpace:
        """The interconnected system: the closed loop (the open loop builds its own)."""
        return build_closed_loop(self.table1, self.table2, self.specimen, self.gains1, self.gains2)

    def _check_stable(self, poles: np.ndarray) -> None:
        unstable = poles[poles.real >= 0]
        if unstable.size:
            shown = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in unstable[:8])
            raise UnstableClosedLoopError(
                f"the closed loop is unstable: {unstable.size} pole(s) with Re >= 0: {shown} "
                "(rad/s); lower the feedback gains or retune (plants.tuning.tune_controller)"
            )

    def __repr__(self) -> str:
        sym = "symmetric" if self.table1 == self.table2 else "asymmetric"
        storeys = self.specimen.n_storeys
        what = "specimen" if storeys == 1 else f"{storeys}-storey specimen, first"
        return (
            f"{type(self).__name__}({sym}, M_t={self.table1.M_t:g} kg, "
            f"M_s={self.specimen.M_s:g} kg, {what} mode {self.specimen.mode_frequency:.2f} Hz, "
            f"{self.system.nstates} states)"
        )

    @property
    def symmetric(self) -> bool:
        """True when both tables have the same parameters."""
        return self.table1 == self.table2 and self.gains1 == self.gains2

    def replace(self, **changes: Any) -> DualTable:
        """A new plant with some of table, table2, specimen, controller, controller2 changed.

        Parameters
        ----------
        **changes
            New constructor arguments by name (``table``, ``table2``, ``specimen``,
            ``controller``, ``controller2``); note that ``table2`` does not follow a new
            ``table``.

        Returns
        -------
        DualTable
            A new plant; this one is unchanged.

        Raises
        ------
        TypeError
            A name that is not a constructor argument.
        """
        args: dict[str, Any] = {
            "table": self.table1,
            "table2": self.table2,
            "specimen": self.specimen,
            "controller": self.gains1,
            "controller2": self.gains2,
        }
        unknown = sorted(set(changes) - set(args))
        if unknown:
            raise TypeError(f"replace() got unknown arguments {unknown}; valid: {sorted(args)}")
        args.update(changes)
        return type(self)(**args)

    # ----------------------------------------------------------- plant protocol
    @property
    def is_linear(self) -> bool:
        """The dual-table model is linear time-invariant."""
        return True

    def true_frequency_response(self, freqs_hz: ArrayLike, dt: float) -> np.ndarray:
        """The sampled plant's response, :meth:`recorded_frequency_response` (F, ny, 2).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.
        dt : float
            Sample interval, s.

        Returns
        -------
        ndarray of complex, shape (F, ny, 2)
            From the inputs to the :attr:`output_names`, anti-aliasing filter
            included.
        """
        return self.recorded_frequency_response(freqs_hz, dt)

    def true_modes(
        self, dt: float, outputs: Sequence[str], band_hz: tuple[float, float] = (0.0, 20.0)
    ) -> tuple[Mode, ...]:
        """The specimen's modes in the sampled data, :func:`plants.modes.true_modes`.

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
        from plants.modes import true_modes

        return true_modes(self, dt, outputs, band_hz=band_hz)

    # ---------------------------------------------------------------- LTI views
    def poles(self) -> np.ndarray:
        """Closed-loop poles, rad/s.

        Returns
        -------
        ndarray of complex
            The eigenvalues of the continuous-time closed loop, rad/s.
        """
        return np.linalg.eigvals(self.system.A)

    def subsystem(self, outputs: Sequence[str]) -> control.StateSpace:
        """The state-space system from (ref1, ref2) to the named output signals.

        Parameters
        ----------
        outputs : sequence of str
            Names from :attr:`signals`.

        Returns
        -------
        control.StateSpace
            The continuous-time system, inputs and outputs named.

        Raises
        ------
        ValueError
            A name that is not a signal.
        """
        unknown = [o for o in outputs if o not in self.signals]
        if unknown:
            raise ValueError(f"unknown signals {unknown}; available: {list(self.signals)}")
        import control

        idx = [self._signal_index(o) for o in outputs]
        s = self.system
        return control.ss(
            s.A, s.B, s.C[idx], s.D[idx], inputs=list(self.input_names), outputs=list(outputs)
        )

    def transfer_matrix(self, output: str = "acceleration") -> control.StateSpace:
        """The 2 x 2 continuous-time system of seed Eq. 13.

        ``output="acceleration"``: from the references to the true table
        accelerations ``s² x_i`` (exactly Eq. 13); ``"measured"``: to the
        accelerometer signals. Returned in state-space form, whose frequency
        response is ``[[G11, G12], [G21, G22]]``; ``control.ss2tf`` gives
        polynomials, ill-conditioned at this order (30 states).

        Parameters
        ----------
        output : {"acceleration", "measured"}, default "acceleration"
            True table accelerations ``a1``, ``a2``, or the accelerometers' ``acc1``,
            ``acc2`` (m/s²).

        Returns
        -------
        control.StateSpace
            The 2 x 2 continuous-time system.

        Raises
        ------
        ValueError
            Another ``output``.
        """
        if output not in ("acceleration", "measured"):
            raise ValueError(f"output must be 'acceleration' or 'measured'; got {output!r}")
        return self.subsystem(["a1", "a2"] if output == "acceleration" else ["acc1", "acc2"])

    def frequency_response(self, freqs_hz: ArrayLike, output: str = "acceleration") -> np.ndarray:
        """Complex ``G(j2πf)`` of :meth:`transfer_matrix`, shape (F, 2, 2).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.
        output : {"acceleration", "measured"}, default "acceleration"
            As for :meth:`transfer_matrix`.

        Returns
        -------
        ndarray of complex, shape (F, 2, 2)
            The continuous-time response (seed Eq. 13), dimensionless (m/s² per m/s²).
        """
        f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
        sys_ = self.transfer_matrix(output)
        # directly on a balanced realisation: python-control's evaluation depends on
        # whether slycot is installed, and loses this badly scaled model when it is
        return lti.state_space_response(sys_.A, sys_.B, sys_.C, sys_.D, 2j * np.pi * f)

    def recorded_frequency_response(
        self, freqs_hz: ArrayLike, dt: float, *, antialias: bool = True
    ) -> np.ndarray:
        """Frequency response of the sampled system the data come from, shape (F, 2, 2).

        From the references held over each sample (zero-order hold) to the
        measured accelerations sampled every ``dt`` (through the recorder's
        anti-aliasing filter by default): what an identified discrete model
        of :meth:`simulate`'s data should match, ``G(e^{jωdt})``.

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.
        dt : float
            Sample interval, s.
        antialias : bool, default True
            Include the recorder's anti-aliasing filter.

        Returns
        -------
        ndarray of complex, shape (F, ny, 2)
            From the inputs to the :attr:`output_names` (``acc1``, ``acc2``; with a
            frame specimen its storeys' accelerations too).
        """
        Ad, Bd, C, D = self.discretize(dt, self.output_names, antialias=antialias)
        z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float)) * dt)
        return lti.state_space_response(Ad, Bd, C, D, z)

    def loop_transfer(self, table: int = 1) -> control.StateSpace:
        """Loop transfer function of table ``table``'s loop, cut at its valve command.

        The other table's loop stays closed. Stability margins:
        ``control.stability_margins(plant.loop_transfer(1))``.

        Parameters
        ----------
        table : {1, 2}, default 1
            The table whose loop is cut.

        Returns
        -------
        control.StateSpace
            The SISO loop transfer function (continuous time).

        Raises
        ------
        ValueError
            ``table`` neither 1 nor 2.
        """
        if table not in (1, 2):
            raise ValueError(f"table must be 1 or 2; got {table!r}")
        return -build_closed_loop(
            self.table1, self.table2, self.specimen, self.gains1, self.gains2, open_at=table
        )

    # --------------------------------------------------------------- simulation
    def discretize(
        self,
        dt: float,
        outputs: Sequence[str] = ("acc1", "acc2"),
        *,
        antialias: bool = True,
        raw: Sequence[str] = (),
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Exact zero-order-hold ``(A_d, B_d, C, D)`` at ``dt`` from the references to ``outputs``.

        With ``antialias`` (the default) each output passes the recorder's
        anti-aliasing filter (:mod:`plants.recorder`) before it is sampled; its
        states are part of the discretisation. The signals ``raw`` follow the
        outputs, sampled without the filter (the same state: one simulation
        gives both). Cached per arguments.

        Parameters
        ----------
        dt : float
            Sample interval, s.
        outputs : sequence of str, default ("acc1", "acc2")
            Signals from :attr:`signals`.
        antialias : bool, default True
            Pass the outputs through the anti-aliasing filter.
        raw : sequence of str, optional
            Signals appended after ``outputs``, without the filter.

        Returns
        -------
        A_d : ndarray, shape (n, n)
            State matrix of the discrete-time system (with ``antialias``, the filters' states
            included).
        B_d : ndarray, shape (n, 2)
            Its input matrix, from ``ref1``, ``ref2``.
        C : ndarray, shape (len(outputs) + len(raw), n)
            Its output matrix, ``outputs`` then ``raw``.
        D : ndarray, shape (len(outputs) + len(raw), 2)
            Its feedthrough.

        Raises
        ------
        ValueError
            A non-positive ``dt`` or an unknown signal.
        """
        dt = _check_dt(dt)
        outputs, raw = tuple(outputs), tuple(raw)
        key = (dt, outputs, bool(antialias), raw)
        if key not in self._discrete:
            idx = [self._signal_index(o) for o in outputs]
            A, B = self.system.A, self.system.B
            C, D = self.system.C[idx], self.system.D[idx]
            if antialias:
                A, B, C, D = recorder.append_filters(A, B, C, D, dt)
            if raw:
                sampled = [self._signal_index(o) for o in raw]
                direct = np.zeros((len(raw), A.shape[0]))
                direct[:, : self.system.A.shape[0]] = self.system.C[sampled]  # the plant's states
                C, D = np.vstack([C, direct]), np.vstack([D, self.system.D[sampled]])
            Ad, Bd = zoh(A, B, dt)
            self._discrete[key] = (Ad, Bd, C, D)
        return self._discrete[key]

    @cached_property
    def _output_index(self) -> dict[str, int]:
        return {name: i for i, name in enumerate(self.signals)}

    def _signal_index(self, name: str) -> int:
        if name not in self._output_index:
            raise ValueError(f"unknown signal {name!r}; available: {list(self.signals)}")
        return self._output_index[name]

    def response(
        self,
        u: ArrayLike,
        dt: float,
        outputs: Sequence[str] = ("acc1", "acc2"),
        *,
        stiffness: StiffnessSchedule | None = None,
        antialias: bool = True,
    ) -> np.ndarray:
        """Sampled response (N, len(outputs)) to the references ``u`` (N, 2), from rest.

        ``stiffness`` is a damage schedule (:data:`StiffnessSchedule`): the
        link stiffness changes at the given times, the state carrying over.
        ``antialias=False`` samples the signals without the recorder's filter.
        Within its limits (:meth:`with_limits`) the same simulation samples
        the signals of :data:`~plants.limits.LIMIT_SIGNALS` and raises the
        first limit they pass.

        Parameters
        ----------
        u : array_like, shape (N, 2)
            Reference accelerations of tables 1 and 2, m/s², held over each dt.
        dt : float
            Sample interval, s.
        outputs : sequence of str, default ("acc1", "acc2")
            The signals sampled (:attr:`signals`).
        stiffness : sequence of (float, float), optional
            Damage schedule ``[(t, factor), ...]``: from t (s) on, the link stiffness
            is ``factor · k``.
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
        StrokeLimitError, ValveLimitError
            Within its limits, a drive that passes one.
        """
        u = _check_reference(u)
        dt = _check_dt(dt)
        raw = LIMIT_SIGNALS if self.limits else ()
        segments = _segments(stiffness, u.shape[0], dt)
        x = None
        parts = []
        for start, stop, factor in segments:
            plant = self if factor == 1.0 else self.replace(specimen=self.specimen.scaled(factor))
            Ad, Bd, C, D = plant.discretize(dt, outputs, antialias=antialias, raw=raw)
            x = np.zeros(Ad.shape[0]) if x is None else x
            y, x = _ss_loop(Ad, Bd, C, D, np.ascontiguousarray(u[start:stop]), x)
            parts.append(y)
        y = np.vstack(parts)
        if raw:
            check_linear_limits(y[:, len(outputs) :], (self.table1, self.table2), dt)
        return y[:, : len(outputs)]

    def describe(self) -> dict[str, Any]:
        """Plant parameters as plain data (for metadata and reports).

        Returns
        -------
        dict
            ``plant`` (``"linear"``) and each table's, the specimen's and each
            controller's parameters as dicts.
        """
        import dataclasses

        def flat(obj: Any) -> dict[str, Any]:
            return dataclasses.asdict(obj)

        return {
            "plant": "linear",
            "table1": flat(self.table1),
            "table2": flat(self.table2),
            "specimen": flat(self.specimen),
            "controller1": flat(self.gains1),
            "controller2": flat(self.gains2),
        }


def config_parts(
    table: dict[str, Any] | None,
    table2: dict[str, Any] | None,
    specimen: dict[str, Any] | None,
    controller: dict[str, Any] | None,
    controller2: dict[str, Any] | None,
    *,
    base_specimen: Specimen | None = None,
) -> dict[str, Any]:
    """Keyword arguments of :class:`DualTable` from per-part changes to the defaults.

    ``base_specimen`` is the specimen the ``specimen`` changes apply to (default
    the seed's one-mass :class:`~plants.parameters.SpecimenParameters`); given, it
    is the plant's specimen even without changes.
    """
    args: dict[str, Any] = {}
    parts = (
        ("table", table, TableParameters()),
        ("table2", table2, TableParameters()),
        ("specimen", specimen, base_specimen or SpecimenParameters()),
        ("controller", controller, ControllerGains()),
        ("controller2", controller2, ControllerGains()),
    )
    for name, values, default in parts:
        if values is not None:
            args[name] = with_overrides(default, values, name)
    if base_specimen is not None and "specimen" not in args:
        args["specimen"] = base_specimen
    if "table" in args and "table2" not in args:
        args["table2"] = args["table"]
    return args


def _segments(
    stiffness: StiffnessSchedule | None, n: int, dt: float
) -> list[tuple[int, int, float]]:
    """Sample ranges of constant stiffness factor for a schedule."""
    if stiffness is None:
        return [(0, n, 1.0)]
    points = [(float(t), float(f)) for t, f in stiffness]
    for t, f in points:
        if not math.isfinite(t) or t < 0:
            raise ValueError(f"stiffness schedule times must be >= 0 s; got {t}")
        if not math.isfinite(f) or f <= 0:
            raise ValueError(f"stiffness schedule factors must be positive; got {f}")
    if any(b[0] <= a[0] for a, b in itertools.pairwise(points)):
        raise ValueError(f"stiffness schedule times must increase; got {[p[0] for p in points]}")
    bounds = [(0, 1.0)] + [(min(n, math.ceil(t / dt - 1e-9)), f) for t, f in points]
    out = []
    for (start, factor), (stop, _) in zip(bounds, [*bounds[1:], (n, 0.0)], strict=True):
        if stop > start:
            out.append((start, stop, factor))
    return out
