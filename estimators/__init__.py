"""Identification methods, one module each, all on the :mod:`sysid.estimator` contract.

* :class:`ARX` — least-squares CAR/ARX (seed Eqs. 14-16), with
  :func:`select_order` and :func:`estimate_delay`.
"""

from estimators.arx import ARX, ARXResult
from estimators.order_selection import OrderSelection, estimate_delay, select_order
from estimators.regressor import ARXStructure

__all__ = ["ARX", "ARXResult", "ARXStructure", "OrderSelection", "estimate_delay", "select_order"]
