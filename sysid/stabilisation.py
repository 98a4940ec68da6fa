"""The stabilisation diagram: which modes stay as the model order grows.

A fixed order is a choice: fitted at too low an order, a model merges or
misses modes; at a high one it adds modes of its own — the noise's, the
fit's — that a lab must not read as the structure's. The classical answer
(Peeters & De Roeck, *Mech. Syst. Signal Process.* 13 (1999); the SSI
stabilisation chart of every modal-analysis package) is to fit over a range of
orders and keep the modes that **stay**: a pole at order ``n`` is *stable* when
the next lower order has one within

* ``frequency_tolerance`` in natural frequency (default 1 %),
* ``damping_tolerance`` in damping ratio (default 5 %, relative), and
* ``1 - mac_tolerance`` in MAC of the shapes at the outputs (default 0.98),

*frequency-stable* when only the first holds and *new* otherwise.

**The rule this toolkit states for telling structural modes from spurious
ones** (:meth:`StabilisationDiagram.physical_modes`): a mode is the
structure's when it lies in the band the test excited, is damped less than
``max_damping`` (default 20 %: a table's oil column and a fit's noise poles
are damped more) and is stable at ``min_stable`` orders or more (default 3) —
the mode reported is the one at the highest of them. Everything else is
out of band, over-damped, or the order's own.

:func:`stabilisation_diagram` computes it from any estimator with an order
parameter; :func:`sysid.plot.stabilisation_plot` draws it.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sysid.modal import Mode, mac, structural_modes

__all__ = ["StabilisationDiagram", "stabilisation_diagram"]

STABLE, FREQUENCY, NEW = "stable", "frequency", "new"


@dataclass(frozen=True)
class StabilisationDiagram:
    """The modes of a model fitted at each order, and how each compares with the last order.

    Parameters
    ----------
    orders : tuple of int
        The orders fitted, ascending.
    modes : tuple of tuple of Mode
        Per order, its modes in the band below ``max_damping``.
    status : tuple of tuple of str
        Per order and mode: ``"stable"``, ``"frequency"`` or ``"new"`` (module docstring).
    band_hz : (float, float)
        The band, Hz.
    max_damping : float
        The damping limit of the modes kept.
    failed : tuple of (int, str)
        Orders whose fit failed, with the error's message.
    warnings : tuple of (int, str)
        What the fits warned of (each message once per order): kept, not shown
        (a sweep over orders meets unstable and ill-conditioned fits by design).
    """

    orders: tuple[int, ...]
    modes: tuple[tuple[Mode, ...], ...]
    status: tuple[tuple[str, ...], ...]
    band_hz: tuple[float, float]
    max_damping: float
    failed: tuple[tuple[int, str], ...] = ()
    warnings: tuple[tuple[int, str], ...] = ()

    def physical_modes(
        self, min_stable: int = 3, frequency_tolerance: float = 0.01
    ) -> tuple[Mode, ...]:
        """The structural modes by the stated rule (module docstring).

        Stable poles within ``frequency_tolerance`` of each other form one
        mode; it counts when it is stable at ``min_stable`` orders or more,
        and is given as it is at the highest.

        Parameters
        ----------
        min_stable : int, default 3
            The fewest orders at which the mode must be stable.
        frequency_tolerance : float, default 0.01
            Relative frequency difference within which stable poles are one mode.

        Returns
        -------
        tuple of Mode
            By frequency.
        """
        clusters: list[list[Mode]] = []
        for row, status in zip(self.modes, self.status, strict=True):
            for m, st in zip(row, status, strict=True):
                if st != STABLE:
                    continue
                for cluster in clusters:
                    f0 = cluster[-1].frequency_hz
                    if abs(m.frequency_hz - f0) <= frequency_tolerance * f0:
                        cluster.append(m)
                        break
                else:
                    clusters.append([m])
        kept = [c[-1] for c in clusters if len(c) >= min_stable]
        return tuple(sorted(kept, key=lambda m: m.frequency_hz))

    def counts(self) -> dict[str, int]:
        """How many poles of each status the diagram holds.

        Returns
        -------
        dict
            ``{"stable": ..., "frequency": ..., "new": ...}``.
        """
        flat = [st for row in self.status for st in row]
        return {k: flat.count(k) for k in (STABLE, FREQUENCY, NEW)}


def _status(m: Mode, previous: Sequence[Mode], f_tol: float, d_tol: float, mac_min: float) -> str:
    best = NEW
    for p in previous:
        if abs(m.frequency_hz - p.frequency_hz) > f_tol * p.frequency_hz:
            continue
        d_ok = abs(m.damping - p.damping) <= d_tol * max(p.damping, 1e-12)
        if d_ok and mac(m.shape, p.shape) >= mac_min:
            return STABLE
        best = FREQUENCY
    return best


def stabilisation_diagram(
    estimator: Any,
    data: Any,
    orders: Sequence[int],
    band_hz: tuple[float, float],
    *,
    order_param: str = "order",
    max_damping: float = 0.2,
    frequency_tolerance: float = 0.01,
    damping_tolerance: float = 0.05,
    mac_tolerance: float = 0.98,
) -> StabilisationDiagram:
    """Fit ``estimator`` at each order and compare each order's modes with the last's.

    Parameters
    ----------
    estimator : Estimator
        Any estimator with a linear ``model_`` and an order parameter (N4SID,
        SSEST: ``order``; an ARX: ``na``); it is copied for each order, not fitted.
    data : IOData or sequence of IOData
        The identification data.
    orders : sequence of int
        The orders, ascending.
    band_hz : (float, float)
        The excited band, Hz.
    order_param : str, default "order"
        The parameter set to each order.
    max_damping : float, default 0.2
        Modes damped more are left out.
    frequency_tolerance, damping_tolerance, mac_tolerance : float
        The stability criteria (module docstring).

    Returns
    -------
    StabilisationDiagram

    Raises
    ------
    ValueError
        Orders not ascending positive integers, a tolerance out of range,
        ``order_param`` not a parameter of the estimator, or no order fitted
        (each order's error is in the message).
    """
    orders = _checked_orders(orders, frequency_tolerance, damping_tolerance, mac_tolerance)
    if order_param not in estimator.get_params():
        raise ValueError(f"{type(estimator).__name__} has no parameter {order_param!r}; "
                         f"its parameters: {sorted(estimator.get_params())}")  # fmt: skip
    rows: list[tuple[Mode, ...]] = []
    statuses: list[tuple[str, ...]] = []
    failed: list[tuple[int, str]] = []
    said: list[tuple[int, str]] = []
    fitted: list[int] = []
    for n in orders:
        est = copy.deepcopy(estimator).set_params(**{order_param: n})
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                est.fit(data)
        except (ValueError, ArithmeticError, RuntimeError) as exc:
            failed.append((n, str(exc)))
            continue
        said.extend((n, m) for m in dict.fromkeys(str(w.message) for w in caught))
        found = structural_modes(est.model_, band_hz, max_damping)
        previous = rows[-1] if rows else ()
        statuses.append(tuple(_status(m, previous, frequency_tolerance, damping_tolerance,
                                      mac_tolerance) for m in found))  # fmt: skip
        rows.append(found)
        fitted.append(n)
    if not fitted:
        raise ValueError("stabilisation_diagram: no order could be fitted: "
                         + "; ".join(f"order {n}: {why}" for n, why in failed))  # fmt: skip
    return StabilisationDiagram(tuple(fitted), tuple(rows), tuple(statuses),
                                (float(band_hz[0]), float(band_hz[1])), float(max_damping),
                                tuple(failed), tuple(said))  # fmt: skip


def _checked_orders(
    orders: Sequence[int], frequency_tolerance: float, damping_tolerance: float,
    mac_tolerance: float,
) -> tuple[int, ...]:  # fmt: skip
    """The orders as integers, once they and the tolerances are checked."""
    given = tuple(orders)
    if any(isinstance(n, bool) or int(n) != n for n in given):
        raise ValueError(f"orders must be ascending positive integers; got {given}")
    orders = tuple(int(n) for n in given)
    if not orders or any(n < 1 for n in orders) or list(orders) != sorted(set(orders)):
        raise ValueError(f"orders must be ascending positive integers; got {given}")
    for name, value in (("frequency_tolerance", frequency_tolerance),
                        ("damping_tolerance", damping_tolerance)):  # fmt: skip
        if not value > 0:
            raise ValueError(f"{name} must be positive; got {value!r}")
    if not 0 < mac_tolerance <= 1:
        raise ValueError(f"mac_tolerance must be in (0, 1]; got {mac_tolerance!r}")
    return orders
