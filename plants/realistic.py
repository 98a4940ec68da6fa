"""A realistic dual table: a controller designed on nominal parameters, a plant that is not.

The default :class:`~plants.dual_table.DualTable` is *idealised*: its
controller was tuned on exactly the parameters it runs with, so its
feedforward inverts the plant and the table reproduces its reference almost
perfectly (|G11| within ±0.5 dB from 0.2 to 10 Hz, +0.5° of phase at 10 Hz).
Identification is needed because a real table is not like that. Here the
controller keeps the gains designed on the nominal model
(:class:`~plants.parameters.ControllerGains`, :mod:`plants.tuning`), with the
changes an operator makes, while the hardware differs from the nominal
values by amounts that are common in practice:

* **moving mass M_t**: +15 % (table 1), +10 % (table 2) — fixtures, foundation
  plates and cabling added to the platen; the nominal mass is the bare LNEC
  platen (``shared/design/plant-parameters.md``);
* **effective bulk modulus β_e**: -25 %, -15 % — entrained air and hose
  compliance lower the effective modulus well below the oil's (Merritt,
  *Hydraulic Control Systems*, 1967, ch. 2; the LNEC value is itself an
  identified effective one);
* **servo valve**: 60 Hz and 70 Hz instead of 100 Hz (ζ = 0.7) — a valve's
  bandwidth falls at large spool strokes (manufacturers' data sheets give the
  -90° frequency at ±40 % and at ±100 % input; the latter is lower);
* **specimen link stiffness k**: -20 % — estimated before the test, and a
  specimen cracks during it;
* **velocity feedback k_v**: 2 V/(m/s) on both tables — three-variable control
  closes a velocity loop for damping (seed Section 2.2); the idealised tuning
  has none;
* **acceleration feedforward f_a**: 50 % of the nominal design's — operators
  set it below the inversion so as not to excite the oil column.

The oil column moves from 19.6 Hz to about 16 Hz (table 1 with its half of
the specimen); the continuous-time |G11| of the measured acceleration
ranges -0.3 to +1.4 dB over 0.2-10 Hz with -9.7° of phase at 10 Hz (these
figures are checked by ``tests/test_plant_realistic.py``).

Every number is a keyword of :func:`realistic_table`, and changes to the
parts go on top as for the idealised plant (``table = {M_t = 2400.0}``).
"""

from __future__ import annotations

from typing import Any

from plants.dual_table import DualTable
from plants.frame import FrameSpecimen
from plants.parameters import (
    ControllerGains,
    SecondOrder,
    SpecimenParameters,
    TableParameters,
    with_overrides,
)

__all__ = ["DEVIATIONS", "realistic_frame_table", "realistic_table"]

#: The realistic deviations from the nominal parameters (module docstring).
DEVIATIONS: dict[str, Any] = {
    "mass_factor": (1.15, 1.10),
    "bulk_modulus_factor": (0.75, 0.85),
    "valve_hz": (60.0, 70.0),
    "specimen_stiffness_factor": 0.8,
    "velocity_feedback": 2.0,
    "acceleration_feedforward_factor": 0.5,
}


def _pair(value: Any, name: str) -> tuple[float, float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value), float(value)
    try:
        a, b = value
        return float(a), float(b)
    except (TypeError, ValueError):
        raise TypeError(
            f"{name} must be a number or a pair (table 1, table 2); got {value!r}"
        ) from None


def realistic_table(
    *,
    mass_factor: Any = DEVIATIONS["mass_factor"],
    bulk_modulus_factor: Any = DEVIATIONS["bulk_modulus_factor"],
    valve_hz: Any = DEVIATIONS["valve_hz"],
    specimen_stiffness_factor: float = DEVIATIONS["specimen_stiffness_factor"],
    velocity_feedback: float = DEVIATIONS["velocity_feedback"],
    acceleration_feedforward_factor: float = DEVIATIONS["acceleration_feedforward_factor"],
    table: dict[str, Any] | None = None,
    table2: dict[str, Any] | None = None,
    specimen: dict[str, Any] | None = None,
    controller: dict[str, Any] | None = None,
    frame: bool = False,
) -> DualTable:
    """The realistic dual table of the module docstring (a :class:`DualTable`).

    Parameters
    ----------
    mass_factor, bulk_modulus_factor : float or (float, float)
        Actual / nominal moving mass and effective bulk modulus, per table.
    valve_hz : float or (float, float)
        Actual servo-valve natural frequency per table, Hz (ζ = 0.7).
    specimen_stiffness_factor : float
        Actual / nominal stiffness of the specimen's links.
    velocity_feedback : float
        k_v of both controllers, V/(m/s).
    acceleration_feedforward_factor : float
        f_a of both controllers as a share of the nominal design's.
    table, table2, specimen, controller : dict, optional
        Further changes to the parts, applied on top (as for ``kind = "linear"``).
    frame : bool, default False
        The three-storey frame (:meth:`~plants.frame.FrameSpecimen.three_storey`,
        every stiffness times ``specimen_stiffness_factor``) instead of the
        seed's one-mass specimen; ``specimen`` then changes the frame's fields.

    Returns
    -------
    DualTable
        The realistic plant.
    """
    mass = _pair(mass_factor, "mass_factor")
    beta = _pair(bulk_modulus_factor, "bulk_modulus_factor")
    valve = _pair(valve_hz, "valve_hz")
    for name, values in (("mass_factor", mass), ("bulk_modulus_factor", beta), ("valve_hz", valve)):
        if not all(v > 0 for v in values):
            raise ValueError(f"{name} must be positive; got {values}")
    if not specimen_stiffness_factor > 0:
        raise ValueError(
            f"specimen_stiffness_factor must be positive; got {specimen_stiffness_factor}"
        )
    nominal = TableParameters()
    tables = [
        nominal.replace(
            M_t=nominal.M_t * m, beta_e=nominal.beta_e * b, valve=SecondOrder.from_hz(f, 0.7)
        )
        for m, b, f in zip(mass, beta, valve, strict=True)
    ]
    t1 = with_overrides(tables[0], table, "table") if table is not None else tables[0]
    t2_base = with_overrides(tables[1], table, "table") if table is not None else tables[1]
    t2 = with_overrides(t2_base, table2, "table2") if table2 is not None else t2_base
    sp: SpecimenParameters | FrameSpecimen = (
        FrameSpecimen.three_storey() if frame else SpecimenParameters()
    ).scaled(float(specimen_stiffness_factor))
    if specimen is not None:
        sp = with_overrides(sp, specimen, "specimen")
    g = ControllerGains()
    g = g.replace(k_v=float(velocity_feedback), f_a=g.f_a * float(acceleration_feedforward_factor))
    if controller is not None:
        g = with_overrides(g, controller, "controller")
    return DualTable(table=t1, table2=t2, specimen=sp, controller=g)


def realistic_frame_table(**options: Any) -> DualTable:
    """The realistic dual table with the three-storey frame (``kind = "frame-realistic"``).

    Parameters
    ----------
    **options
        The keywords of :func:`realistic_table` (``frame`` is set).

    Returns
    -------
    DualTable
    """
    if "frame" in options:
        raise TypeError("realistic_frame_table() sets frame itself; use realistic_table(frame=...)")
    return realistic_table(**options, frame=True)
