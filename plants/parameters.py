"""Physical parameters of the dual-table system, in SI units, with their sources.

The seed paper (Eqs. 1-13) gives the model structure but not its numbers; its
Supplementary Table 1 is not available. The defaults below are the consistent
set of ``shared/design/plant-parameters.md``: one uniaxial table of the public
LNEC (Lisbon) model, identified on a real table, a second-order servo valve
and sensors with typical bandwidths, and a 2 t flexible specimen between the
tables. Every value can be changed; :meth:`validate` (called by the plant
classes) rejects non-physical ones and names the field.

Sign conventions: displacements, velocities and accelerations positive in the
same direction for both tables; load pressure ``p_L`` positive when it pushes
the table in the positive direction (``F = A_p p_L``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "ControllerGains",
    "SecondOrder",
    "SpecimenParameters",
    "TableParameters",
]


def _check(obj: Any, names: tuple[str, ...], condition: str | None) -> None:
    """Each field in ``names`` must be a finite number and satisfy ``condition``."""
    for name in names:
        value = getattr(obj, name)
        where = f"{type(obj).__name__}.{name}"
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or not math.isfinite(value)
        ):
            raise TypeError(f"{where} must be a finite number; got {value!r}")
        if condition == "positive" and value <= 0:
            raise ValueError(f"{where} must be positive; got {value!r}")
        if condition == "non-negative" and value < 0:
            raise ValueError(f"{where} must be non-negative; got {value!r}")


def _positive(obj: Any, *names: str) -> None:
    _check(obj, names, "positive")


def _non_negative(obj: Any, *names: str) -> None:
    _check(obj, names, "non-negative")


def _finite(obj: Any, *names: str) -> None:
    _check(obj, names, None)


@dataclass(frozen=True)
class SecondOrder:
    """A unit-gain second-order lag ``ω² / (s² + 2ζωs + ω²)`` (servo valve, sensors).

    Parameters
    ----------
    omega : float
        Natural frequency, rad/s.
    zeta : float
        Damping ratio (dimensionless).
    """

    omega: float
    zeta: float

    @classmethod
    def from_hz(cls, f_hz: float, zeta: float) -> SecondOrder:
        """The lag with natural frequency ``f_hz`` given in Hz.

        Parameters
        ----------
        f_hz : float
            Natural frequency, Hz (ω = 2π f_hz).
        zeta : float
            Damping ratio (dimensionless).

        Returns
        -------
        SecondOrder
            The lag, not validated.
        """
        return cls(2 * math.pi * f_hz, zeta)

    def validate(self, where: str = "SecondOrder") -> None:
        """Raise ``ValueError`` naming a non-physical field.

        Parameters
        ----------
        where : str, default "SecondOrder"
            The name the message gives the parameter set (a plant passes the
            argument's, e.g. ``"table2"``; a table passes ``"table2.valve"`` to its valve).

        Raises
        ------
        ValueError
            ``omega`` or ``zeta`` not positive.
        TypeError
            A field that is not a finite number.
        """
        try:
            _positive(self, "omega", "zeta")
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{where}: {exc}") from None


@dataclass(frozen=True)
class TableParameters:
    """One shaking table: moving mass, actuator, servo valve, sensors and limits.

    Hydraulics follow seed Eqs. 3-7: ``Q_L = k_q E - K_c p_L`` (valve, linearised)
    and ``Q_L = A_p ẋ + V/(4β_e) ṗ_L + C_c p_L`` (continuity), ``F = A_p p_L``.

    Parameters
    ----------
    M_t : float
        Moving mass of the table (platen and piston), kg. LNEC model: 1975 kg.
    A_p : float
        Piston area, m². LNEC: 0.012456 m².
    k_q : float
        Valve flow gain, servo amplifier included, m³/(s·V). LNEC: 1.9345e-3.
    K_c : float
        Valve flow-pressure coefficient at null, m³/(s·Pa). LNEC gives
        K_c + C_c = 1.674e-10, split half and half.
    C_c : float
        Cross-chamber leakage coefficient, m³/(s·Pa). Half of 1.674e-10.
    V : float
        Total compressed oil volume, m³. LNEC: 2.66e-3 m³.
    beta_e : float
        Effective bulk modulus (hoses and entrained air included), Pa. LNEC:
        1.94e8 Pa (textbook oil 0.7-1.4e9 Pa).
    c_t : float
        Viscous damping of actuator and platen at small amplitude, N·s/m.
        LNEC: 5780. The nonlinear plant splits it into a viscous part and the
        small-velocity slope of its Coulomb friction, so both plants share it.
    P_s : float
        Supply pressure, Pa (orifice law of the nonlinear plant). Typical: 21 MPa.
    valve : SecondOrder
        Servo-valve dynamics from command to spool (expressed in volts of E).
        Typical: 100 Hz, ζ = 0.7 (LNEC uses first order, τ = 0.0246 s).
    displacement_sensor, acceleration_sensor : SecondOrder
        LVDT and accelerometer dynamics. Typical: 500 Hz, ζ = 0.7.
    command_limit : float
        Servo-amplifier saturation of the controller output, V (nonlinear plant).
    spool_limit : float
        Spool (valve opening) saturation in volts of E (nonlinear plant); with
        ``k_q`` it sets the rated no-load flow ``k_q · spool_limit``.
    coulomb_friction : float
        Coulomb friction force of seals and bearings, N (nonlinear plant).
        Typical for hydrostatic bearings: 100 N (0.5 % of the platen weight).
    friction_velocity : float
        Velocity scale of the smooth Coulomb law ``F_c tanh(v / v_s)``, m/s.
    stroke : float
        Half stroke: the table must stay within ``± stroke``, m (nonlinear plant).
    velocity_limit : float
        Largest admissible table speed, m/s (nonlinear plant).
    """

    M_t: float = 1975.0
    A_p: float = 0.012456
    k_q: float = 1.9345e-3
    K_c: float = 0.837e-10
    C_c: float = 0.837e-10
    V: float = 2.66e-3
    beta_e: float = 1.94e8
    c_t: float = 5780.0
    P_s: float = 21e6
    valve: SecondOrder = field(default_factory=lambda: SecondOrder.from_hz(100.0, 0.7))
    displacement_sensor: SecondOrder = field(
        default_factory=lambda: SecondOrder.from_hz(500.0, 0.7)
    )
    acceleration_sensor: SecondOrder = field(
        default_factory=lambda: SecondOrder.from_hz(500.0, 0.7)
    )
    command_limit: float = 10.0
    spool_limit: float = 10.0
    coulomb_friction: float = 100.0
    friction_velocity: float = 0.02
    stroke: float = 0.25
    velocity_limit: float = 1.5

    def validate(self, where: str = "TableParameters") -> None:
        """Raise an error naming the first non-physical field.

        Parameters
        ----------
        where : str, default "TableParameters"
            The name the message gives the parameter set (a plant passes the
            argument's, e.g. ``"table2"``; a table passes ``"table2.valve"`` to its valve).

        Raises
        ------
        ValueError
            A field out of range (masses, areas, volumes, limits not positive; leakage,
            damping, friction negative), or Coulomb friction steeper than ``c_t``.
        TypeError
            A field that is not a finite number.
        """
        try:
            _positive(
                self,
                "M_t",
                "A_p",
                "k_q",
                "V",
                "beta_e",
                "P_s",
                "command_limit",
                "spool_limit",
                "friction_velocity",
                "stroke",
                "velocity_limit",
            )
            _non_negative(self, "K_c", "C_c", "c_t", "coulomb_friction")
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{where}: {exc}") from None
        if self.coulomb_friction / self.friction_velocity > self.c_t:
            raise ValueError(
                f"{where}: coulomb_friction / friction_velocity = "
                f"{self.coulomb_friction / self.friction_velocity:g} N s/m exceeds the "
                "small-amplitude "
                f"damping c_t = {self.c_t:g} N s/m it is part of; lower coulomb_friction or raise "
                "friction_velocity"
            )
        for name in ("valve", "displacement_sensor", "acceleration_sensor"):
            getattr(self, name).validate(f"{where}.{name}")

    def replace(self, **changes: Any) -> TableParameters:
        """A copy with some fields changed (e.g. an asymmetric second table).

        Parameters
        ----------
        **changes
            New values of fields, by name.

        Returns
        -------
        TableParameters
            A new parameter set; this one is unchanged.
        """
        return dataclasses.replace(self, **changes)

    # ----------------------------------------------------- derived quantities
    @property
    def hydraulic_stiffness(self) -> float:
        """Oil-column stiffness ``4 β_e A_p² / V``, N/m."""
        return 4 * self.beta_e * self.A_p**2 / self.V

    def oil_column_frequency(self, payload: float = 0.0) -> float:
        """Oil-column natural frequency with a rigid ``payload`` (kg) on the table, Hz.

        Parameters
        ----------
        payload : float, default 0.0
            Rigid mass on the table, kg.

        Returns
        -------
        float
            ``sqrt(4 β_e A_p² / (V (M_t + payload))) / 2π``, Hz.
        """
        return math.sqrt(self.hydraulic_stiffness / (self.M_t + payload)) / (2 * math.pi)

    def hydraulic_damping_ratio(self, payload: float = 0.0) -> float:
        """Damping ratio of the oil column from ``K_c + C_c`` and ``c_t``.

        Parameters
        ----------
        payload : float, default 0.0
            Rigid mass on the table, kg.

        Returns
        -------
        float
            The damping ratio (dimensionless).
        """
        m = self.M_t + payload
        kce = self.K_c + self.C_c
        return (kce / self.A_p) * math.sqrt(self.beta_e * m / self.V) + (
            self.c_t / (4 * self.A_p) * math.sqrt(self.V / (self.beta_e * m))
        )

    @property
    def rated_velocity(self) -> float:
        """No-load speed at full spool opening ``k_q · spool_limit / A_p``, m/s."""
        return self.k_q * self.spool_limit / self.A_p


@dataclass(frozen=True)
class SpecimenParameters:
    """The flexible specimen between the tables (seed Eq. 1).

    The specimen mass ``M_s`` is joined to each table by a link of stiffness
    ``k`` and damping ``c``. With both tables fixed its mode lies at
    ``sqrt(2k / M_s)`` with damping ratio ``c / sqrt(2 k M_s)``.

    Defaults: 2 t (the LNEC examples use 1-2 t), link mode at 4 Hz with 5 %
    damping — inside the 2-10 Hz, 2-10 % range of the design note.

    Parameters
    ----------
    M_s : float
        Specimen mass, kg.
    k : float
        Stiffness of each table-specimen link, N/m.
    c : float
        Damping of each link, N·s/m.
    """

    M_s: float = 2000.0
    k: float = 2000.0 * (2 * math.pi * 4.0) ** 2 / 2
    c: float = 0.05 * 2 * math.sqrt(2 * (2000.0 * (2 * math.pi * 4.0) ** 2 / 2) * 2000.0) / 2

    @classmethod
    def from_mode(
        cls, mass: float = 2000.0, frequency_hz: float = 4.0, damping_ratio: float = 0.05
    ) -> SpecimenParameters:
        """A specimen whose mode on its links (tables fixed) has this frequency and damping.

        Parameters
        ----------
        mass : float, default 2000.0
            Specimen mass ``M_s``, kg.
        frequency_hz : float, default 4.0
            Natural frequency of the mode, Hz.
        damping_ratio : float, default 0.05
            Damping ratio of the mode.

        Returns
        -------
        SpecimenParameters
            With ``k = M_s (2π f)² / 2`` (N/m) and ``c = ζ sqrt(2 k M_s)`` (N·s/m).
        """
        k = mass * (2 * math.pi * frequency_hz) ** 2 / 2
        c = damping_ratio * math.sqrt(2 * k * mass)
        return cls(M_s=mass, k=k, c=c)

    @property
    def n_storeys(self) -> int:
        """One storey: the seed's specimen (:class:`~plants.frame.FrameSpecimen` has more)."""
        return 1

    @property
    def masses(self) -> tuple[float, ...]:
        """``(M_s,)``: the storey masses of the frame protocol, kg."""
        return (self.M_s,)

    @property
    def stiffnesses(self) -> tuple[float, ...]:
        """``(k,)``: each base link's stiffness, N/m."""
        return (self.k,)

    @property
    def dampings(self) -> tuple[float, ...]:
        """``(c,)``: each base link's damping, N·s/m."""
        return (self.c,)

    def scaled(self, factor: float) -> SpecimenParameters:
        """The specimen with its link stiffness times ``factor`` (a damage schedule's step).

        Parameters
        ----------
        factor : float
            Stiffness factor, positive.

        Returns
        -------
        SpecimenParameters
        """
        return dataclasses.replace(self, k=self.k * factor)

    @property
    def mode_frequency(self) -> float:
        """Natural frequency of the specimen on its links with the tables fixed, Hz."""
        return math.sqrt(2 * self.k / self.M_s) / (2 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """Damping ratio of that mode, ζ = 2c / (2 sqrt(2k M_s)) (two links, each k and c)."""
        return self.c / math.sqrt(2 * self.k * self.M_s)

    def validate(self, where: str = "SpecimenParameters") -> None:
        """Raise ``ValueError`` naming a non-physical field.

        Parameters
        ----------
        where : str, default "SpecimenParameters"
            The name the message gives the parameter set (a plant passes the
            argument's, e.g. ``"table2"``; a table passes ``"table2.valve"`` to its valve).

        Raises
        ------
        ValueError
            ``M_s`` or ``k`` not positive, or ``c`` negative.
        TypeError
            A field that is not a finite number.
        """
        try:
            _positive(self, "M_s", "k")
            _non_negative(self, "c")
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{where}: {exc}") from None

    def replace(self, **changes: Any) -> SpecimenParameters:
        """A copy with some fields changed (checked by ``validate`` when a plant is built).

        Parameters
        ----------
        **changes
            New values of fields, by name.

        Returns
        -------
        SpecimenParameters
            A new parameter set; this one is unchanged.
        """
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class ControllerGains:
    """Multi-parameter control: three-variable control plus jerk (seed Section 2.2).

    **Reference generator** (seed Fig. 2, the block ``G4`` of Eq. 9). The
    reference is the desired table acceleration ``r`` (the earthquake wave).
    Displacement, velocity, acceleration and jerk references are derived from
    one drift-free trajectory::

        x_r = r / (s² + α s + β),   v_r = s x_r,   a_r = s² x_r,
        j_r = s a_r / (T_D s + 1)

    so the integral gains α (1/s) and β (1/s²) set a second-order high-pass
    against displacement drift (α = 2ζω_c, β = ω_c²) and ``T_D`` is the
    differentiation time constant of the jerk.

    **Controller** (the sum of Eq. 9)::

        i = f_d x_r + f_v v_r + f_a a_r + f_j j_r                 (feedforward)
          + k_d (x_r - x_m) + k_v (v_r - v_m) + k_a (a_r - a_m) + k_j (j_r - j_m)

    with ``x_m`` (LVDT) and ``a_m`` (accelerometer) measured, ``v_m`` from the
    velocity synthesizer (seed Fig. 3) ``v_m = (ω_v s x_m + a_m) / (s + ω_v)``
    and ``j_m = s a_m / (T_D s + 1)``. The feedback part is the block ``G5``.

    Units: ``k_d``, ``f_d`` in V/m; ``k_v``, ``f_v`` in V/(m/s); ``k_a``,
    ``f_a`` in V/(m/s²); ``k_j``, ``f_j`` in V/(m/s³).

    The defaults are tuned for the default tables and the 2 t specimen; see
    :mod:`plants.tuning`, which documents the procedure and reruns it.

    Parameters
    ----------
    T_D : float
        Differentiation time constant of the jerk, s.
    alpha : float
        Integral gain α of the reference generator, 1/s (2ζω_c).
    beta : float
        Integral gain β of the reference generator, 1/s² (ω_c²).
    velocity_crossover : float
        Crossover ω_v of the velocity synthesizer (seed Fig. 3), rad/s.
    k_d, k_v, k_a, k_j : float
        Feedback gains of displacement (V/m), velocity (V/(m/s)), acceleration
        (V/(m/s²)) and jerk (V/(m/s³)), >= 0.
    f_d, f_v, f_a, f_j : float
        Feedforward gains of the same references, in the same units.
    """

    T_D: float = 0.0005
    alpha: float = 2 * 0.7 * 2 * math.pi * 0.1
    beta: float = (2 * math.pi * 0.1) ** 2
    velocity_crossover: float = 2 * math.pi * 2.0
    k_d: float = 194.1
    k_v: float = 0.0
    k_a: float = 0.01458
    k_j: float = 1.185e-4
    f_d: float = 0.0
    f_v: float = 6.479
    f_a: float = 0.02495
    f_j: float = 2.811e-4

    def validate(self, where: str = "ControllerGains") -> None:
        """Raise an error naming the first non-physical gain or time constant.

        Parameters
        ----------
        where : str, default "ControllerGains"
            The name the message gives the parameter set (a plant passes the
            argument's, e.g. ``"table2"``; a table passes ``"table2.valve"`` to its valve).

        Raises
        ------
        ValueError
            ``T_D``, ``alpha``, ``beta`` or ``velocity_crossover`` not positive, or a
            feedback gain negative.
        TypeError
            A field that is not a finite number.
        """
        try:
            _positive(self, "T_D", "alpha", "beta", "velocity_crossover")
            _non_negative(self, "k_d", "k_v", "k_a", "k_j")
            _finite(self, "f_d", "f_v", "f_a", "f_j")
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"{where}: {exc}") from None

    def replace(self, **changes: Any) -> ControllerGains:
        """A copy with some fields changed (checked by ``validate`` when a plant is built).

        Parameters
        ----------
        **changes
            New values of fields, by name.

        Returns
        -------
        ControllerGains
            A new parameter set; this one is unchanged.
        """
        return dataclasses.replace(self, **changes)


def with_overrides(base: Any, values: Any, where: str) -> Any:
    """``base`` (a parameter dataclass) with the fields in ``values`` (a mapping) changed.

    A nested parameter set (a table's ``valve``) takes a mapping too. Unknown
    fields raise ``TypeError`` naming ``where`` and the valid fields; the
    result is validated (``ValueError`` naming the field).
    """
    if not isinstance(values, dict):
        raise TypeError(
            f"{where} must be a table of parameters (a mapping); got {type(values).__name__}"
        )
    fields = [f.name for f in dataclasses.fields(base)]
    unknown = sorted(set(values) - set(fields))
    if unknown:
        raise TypeError(f"{where}: unknown parameters {unknown}; valid: {fields}")
    changes = {}
    for key, value in values.items():
        current = getattr(base, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            value = with_overrides(current, value, f"{where}.{key}")
        changes[key] = value
    out = dataclasses.replace(base, **changes)
    out.validate(where)
    return out
