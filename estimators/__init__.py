"""Identification methods, one module each, all on the :mod:`sysid.estimator` contract.

* :class:`ARX` — least-squares CAR/ARX (seed Eqs. 14-16), with
  :func:`select_order` and :func:`estimate_delay`;
* :class:`RLS` — recursive least squares with forgetting;
* :class:`KalmanTracker` — Kalman-filter tracking of the ARX parameters.
"""

from estimators.arx import ARX, ARXResult
from estimators.kalman import KalmanTracker
from estimators.order_selection import OrderSelection, estimate_delay, select_order
from estimators.recursive import CovarianceError
from estimators.regressor import ARXStructure
from estimators.rls import RLS

__all__ = [
    "ARX",
    "RLS",
    "ARXResult",
    "ARXStructure",
    "CovarianceError",
    "KalmanTracker",
    "OrderSelection",
    "estimate_delay",
    "select_order",
]
