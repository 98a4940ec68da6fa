"""The open loop: the servo valves, actuators and tables without their control loops.

The seed's other next step. :class:`OpenLoopTable` keeps the hardware of
:class:`~plants.dual_table.DualTable` — each table's servo valve (a second
order lag), its hydraulics (seed Eqs. 4-6), the mechanics of the two tables
and the specimen (seed Eq. 1, or a frame, :mod:`plants.frame`) and the
sensors — and removes the reference generators, the velocity synthesizers
and the controllers: its inputs are the servo-amplifier commands ``cmd1``,
``cmd2`` (V) themselves, driving the valves.

Without the displacement loop nothing holds a table at its centre: a steady
command is a steady flow, so a steady speed
(``k_q E / (A_p + (K_c + C_c) c_t / A_p)``: the leakage and the table's
damping share the flow; nearly ``k_q E / A_p``), and the two
tables with the specimen have a rigid-body mode — a pole at ``s = 0`` (their
common displacement, an integrator). The accelerations do not see it
(they are the derivatives of velocities the leakage damps), so an identified
model from the commands to the accelerations is stable; the displacements
drift. A drive must therefore be free of slow content to stay within the
stroke — :func:`plants.datasets.identification_data` high-passes it, and the
plant run within its limits (:meth:`with_limits`) refuses a drive that leaves
the stroke. That is how a table is identified open loop in practice: short,
band-limited, small drives, the actuator centred by hand between them.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from plants.dual_table import DualTable, Specimen, UnstableClosedLoopError, config_parts
from plants.frame import FrameSpecimen
from plants.parameters import ControllerGains, TableParameters

if TYPE_CHECKING:
    import control

__all__ = ["COMMANDS", "OpenLoopTable", "open_loop_table"]

#: The open loop's inputs: the two servo-amplifier commands, V.
COMMANDS = ("cmd1", "cmd2")

#: The rigid-body pole's tolerance, rad/s: below it a real pole is the integrator ``s = 0``.
RIGID_BODY_TOLERANCE = 1e-6


def build_open_loop(
    table1: TableParameters, table2: TableParameters, specimen: Specimen
) -> control.StateSpace:
    """Valves, hydraulics, sensors and mechanics joined by name, the commands as inputs."""
    import control

    from plants import blocks
    from plants.dual_table import signals_for

    systems = [blocks.mechanics(table1, table2, specimen)]
    for i, t in ((1, table1), (2, table2)):
        systems += [
            control.ss(
                [], [], [], [[1.0]], inputs=[f"drive{i}"], outputs=[f"cmd{i}"], name=f"drive{i}"
            ),
            *blocks.sensors(t, i),
            *blocks.actuator(t, i),
        ]
    outs = list(signals_for(specimen))
    return control.interconnect(
        systems, inplist=["drive1", "drive2"], outlist=outs, inputs=list(COMMANDS),
        outputs=outs, check_unused=False, name="open_loop",
    )  # fmt: skip


class OpenLoopTable(DualTable):
    """The dual table without its control loops, driven by valve commands (module docstring).

    Parameters
    ----------
    table, table2 : TableParameters, optional
        As for :class:`~plants.dual_table.DualTable`.
    specimen : SpecimenParameters or FrameSpecimen, optional
        The specimen (default: the three-storey frame, :meth:`FrameSpecimen.three_storey`).
    controller, controller2 : ControllerGains, optional
        Kept for the interface (:meth:`replace`, the limits); the open loop has no controller.

    Raises
    ------
    UnstableClosedLoopError
        A pole with positive real part, or a real pole at the origin beyond the
        one rigid-body integrator.
    """

    input_names = COMMANDS
    input_unit = "V"

    def __init__(
        self,
        table: TableParameters | None = None,
        table2: TableParameters | None = None,
        specimen: Specimen | None = None,
        controller: ControllerGains | None = None,
        controller2: ControllerGains | None = None,
    ) -> None:
        specimen = specimen if specimen is not None else FrameSpecimen.three_storey()
        super().__init__(table, table2, specimen, controller, controller2)

    @classmethod
    def from_config(cls, **parts: Any) -> OpenLoopTable:
        """The plant from plain data: changes to the default parameters, per part.

        Parameters
        ----------
        **parts
            ``table``, ``table2`` and ``specimen`` as for
            :func:`open_loop_table`.

        Returns
        -------
        OpenLoopTable
        """
        return open_loop_table(**parts)

    def _build_system(self) -> control.StateSpace:
        return build_open_loop(self.table1, self.table2, self.specimen)

    def _check_stable(self, poles: np.ndarray) -> None:
        rigid = np.abs(poles) < RIGID_BODY_TOLERANCE
        unstable = poles[(poles.real >= 0) & ~rigid]
        if unstable.size or np.count_nonzero(rigid) > 1:
            shown = ", ".join(f"{p.real:.4g}{p.imag:+.4g}j" for p in unstable[:8])
            what = shown or "more than one pole at s = 0"
            raise UnstableClosedLoopError(
                f"the open loop is unstable beyond its rigid-body integrator: {what} (rad/s)"
            )

    def describe(self) -> dict[str, Any]:
        """Plant parameters as plain data, ``plant = "open-loop"`` (no controller).

        Returns
        -------
        dict
        """
        out = super().describe()
        out["plant"] = "open-loop"
        del out["controller1"], out["controller2"]
        return out


def open_loop_table(
    *,
    table: dict[str, Any] | None = None,
    table2: dict[str, Any] | None = None,
    specimen: dict[str, Any] | None = None,
) -> OpenLoopTable:
    """The open-loop plant of a study's ``kind = "open-loop"`` (module docstring).

    Parameters
    ----------
    table, table2 : dict, optional
        Changes to the tables' default parameters (``table2`` defaults to ``table``).
    specimen : dict, optional
        Changes to the default three-storey frame's fields (``masses``,
        ``stiffnesses``, ``dampings``).

    Returns
    -------
    OpenLoopTable
    """
    parts = config_parts(table, table2, specimen, None, None,
                         base_specimen=FrameSpecimen.three_storey())  # fmt: skip
    return OpenLoopTable(**parts)
