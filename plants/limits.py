"""A table's physical limits, and the errors raised when a drive would pass them.

A servo-hydraulic table cannot follow every drive: its actuator has a
**stroke** (± ``stroke``, m) and a **velocity limit** (``velocity_limit``,
m/s, set by the rated flow), and its servo-valve a **command limit** (the
servo amplifier's ``command_limit``, V) and a **spool opening limit**
(``spool_limit``, with k_q the rated flow). A lab keeps its drives within
them; a drive that would pass one is refused, not run.

* The nonlinear table (:class:`~plants.nonlinear.NonlinearDualTable`) has them
  in its physics: it raises :class:`StrokeLimitError` when a table leaves its
  stroke or exceeds its velocity, and saturates its valve as a real one does
  — unless run *within its limits*, when a saturated valve raises
  :class:`ValveLimitError` too (checked at every integration step).
* The linear tables (:class:`~plants.dual_table.DualTable`, the idealised and
  the realistic one) have no limits in their equations; run within their
  limits (:meth:`~plants.dual_table.PlantSimulation.with_limits`) they check
  the displacement, velocity, controller command and spool opening of every
  sample (:func:`check_linear_limits`) before they return a response.

Both errors are :class:`~sysid.exceptions.PlantLimitError`, which the
drive-signal iteration (:mod:`sysid.replication`) catches to back off.
"""

from __future__ import annotations

import numpy as np

from plants.parameters import TableParameters
from sysid.exceptions import PlantLimitError

__all__ = [
    "LIMIT_SIGNALS",
    "StrokeLimitError",
    "ValveLimitError",
    "check_linear_limits",
    "limit_error",
]

#: The signals (of :data:`plants.dual_table.SIGNALS`) a linear table's limits are checked on.
LIMIT_SIGNALS = ("x1", "x2", "v1", "v2", "cmd1", "cmd2", "spool1", "spool2")


class StrokeLimitError(PlantLimitError):
    """A table left its stroke or exceeded its velocity limit during a simulation."""


class ValveLimitError(PlantLimitError):
    """A table's servo-valve reached its command or spool-opening limit: the valve saturated,
    so the table could not follow the drive."""


def _limits(t: TableParameters) -> dict[str, tuple[float, str, type[PlantLimitError]]]:
    """Per signal prefix (:data:`LIMIT_SIGNALS`): the limit, how a message names passing it, and
    the error."""
    return {
        "x": (t.stroke, f"left its stroke of ± {t.stroke:g} m", StrokeLimitError),
        "v": (t.velocity_limit, f"exceeded its velocity limit of {t.velocity_limit:g} m/s",
              StrokeLimitError),
        "cmd": (t.command_limit,
                f"saturated its servo-valve: the command passed its limit of "
                f"± {t.command_limit:g} V", ValveLimitError),
        "spool": (t.spool_limit,
                  f"saturated its servo-valve: the spool reached its opening limit of "
                  f"± {t.spool_limit:g}", ValveLimitError),
    }  # fmt: skip


def limit_error(
    kind: str, table: int, params: TableParameters, k: int, dt: float, advice: str
) -> PlantLimitError:
    """The error for table ``table`` (from 0) passing its ``kind`` limit (a prefix of
    :data:`LIMIT_SIGNALS`) at sample ``k``: ``table 1 left its stroke of ± 0.25 m at
    t = 0.480 s (sample 48); <advice>``."""
    _, text, error = _limits(params)[kind]
    return error(f"table {table + 1} {text} at t = {k * dt:.3f} s (sample {k}); {advice}")


def check_linear_limits(
    signals: np.ndarray, tables: tuple[TableParameters, TableParameters], dt: float
) -> None:
    """Raise the first limit a linear table's response passes, naming the table and the time.

    ``signals`` (N, len(:data:`LIMIT_SIGNALS`)) are those signals, sampled
    without the recorder's filter. The earliest sample at which any table
    passes any limit is the one reported.
    """
    values = np.abs(np.asarray(signals))
    first: tuple[int, int, str] | None = None
    for i, table in enumerate(tables):
        for kind, (limit, _, _) in _limits(table).items():
            over = np.flatnonzero(values[:, LIMIT_SIGNALS.index(f"{kind}{i + 1}")] > limit)
            if over.size and (first is None or over[0] < first[0]):
                first = (int(over[0]), i, kind)
    if first is not None:
        k, i, kind = first
        raise limit_error(kind, i, tables[i], k, dt, ADVICE)


#: What a refused drive's message advises.
ADVICE = "scale the drive down, or run the plant without its limits"
