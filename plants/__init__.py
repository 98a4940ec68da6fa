"""Plants: simulators of the systems to identify, and the datasets built from them.

* :class:`DualTable` — the linear closed-loop dual-table model (seed Eqs. 1-13);
* :class:`NonlinearDualTable` — the same with orifice law, saturation, friction
  and stroke limits;
* :func:`paper_datasets` — the four-wave closed-loop datasets of the seed;
  :func:`record_datasets` — the same from a user's own record (a file, a
  GroundMotion, an array);
  :func:`identification_data` — a designed identification experiment;
  :func:`damage_scenario` — a specimen whose stiffness drops during the test;
* parameter dataclasses :class:`TableParameters`, :class:`SpecimenParameters`,
  :class:`ControllerGains`, :class:`SecondOrder`;
* :func:`coupled_pair` — a known 2-input 2-output CAR system (ground truth).
"""

from typing import TYPE_CHECKING

from sysid._lazy import lazy_names

if TYPE_CHECKING:  # the names below are imported on first use (a fast `sysid plants`)
    from plants.datasets import (
        PAPER_WAVES,
        DatasetConfig,
        damage_scenario,
        identification_data,
        make_dataset,
        paper_datasets,
        record_datasets,
    )
    from plants.dual_table import SIGNALS, DualTable, UnstableClosedLoopError
    from plants.limits import StrokeLimitError, ValveLimitError
    from plants.nonlinear import NonlinearDualTable
    from plants.parameters import ControllerGains, SecondOrder, SpecimenParameters, TableParameters
    from plants.synthetic import KnownARXSystem, coupled_pair

#: Where each public name lives (imported on first use).
_WHERE = {
    "PAPER_WAVES": "datasets", "DatasetConfig": "datasets", "damage_scenario": "datasets",
    "identification_data": "datasets", "make_dataset": "datasets", "paper_datasets": "datasets",
    "record_datasets": "datasets", "SIGNALS": "dual_table", "DualTable": "dual_table",
    "UnstableClosedLoopError": "dual_table", "NonlinearDualTable": "nonlinear",
    "StrokeLimitError": "limits", "ValveLimitError": "limits", "ControllerGains": "parameters",
    "SecondOrder": "parameters",
    "SpecimenParameters": "parameters", "TableParameters": "parameters",
    "KnownARXSystem": "synthetic", "coupled_pair": "synthetic",
}  # fmt: skip

__all__ = [
    "PAPER_WAVES",
    "SIGNALS",
    "ControllerGains",
    "DatasetConfig",
    "DualTable",
    "KnownARXSystem",
    "NonlinearDualTable",
    "SecondOrder",
    "SpecimenParameters",
    "StrokeLimitError",
    "TableParameters",
    "UnstableClosedLoopError",
    "ValveLimitError",
    "coupled_pair",
    "damage_scenario",
    "identification_data",
    "make_dataset",
    "paper_datasets",
    "record_datasets",
]

__getattr__, __dir__ = lazy_names("plants", _WHERE, globals())
