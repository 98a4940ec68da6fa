"""Identification methods, one module each, all on the :mod:`sysid.estimator` contract.

* :class:`ARX` — least-squares CAR/ARX (seed Eqs. 14-16), with
  :func:`select_order` and :func:`estimate_delay`;
* :class:`RLS` — recursive least squares with forgetting;
* :class:`KalmanTracker` — Kalman-filter tracking of the ARX parameters;
* :class:`IV` — instrumental-variable ARX (IV4), consistent under coloured noise;
* :class:`OE`, :class:`ARMAX`, :class:`BJ` — prediction-error polynomial
  models (output error, ARMAX, Box-Jenkins), one engine (:mod:`estimators.pem`);
* :class:`N4SID` — subspace identification of a MIMO state-space model, and
  :class:`SSEST`, its prediction-error refinement;
* :class:`OrderSearch` — any estimator's orders (and forms) chosen by
  validation;
* :class:`LSTM` — the seed's LSTM (imported on first use: it needs the
  ``lstm`` extra, PyTorch), and :class:`LinearBypassLSTM`, the best linear
  model with an LSTM beside it on its residual.
"""

from typing import TYPE_CHECKING

from sysid._lazy import lazy_names

if TYPE_CHECKING:  # the names below are imported on first use (a fast `import estimators`)
    from estimators.armax import ARMAX
    from estimators.arx import ARX, ARXResult
    from estimators.bj import BJ
    from estimators.iv import IV
    from estimators.kalman import KalmanTracker
    from estimators.lstm import LSTM
    from estimators.lstm_bypass import LinearBypassLSTM
    from estimators.n4sid import N4SID
    from estimators.oe import OE
    from estimators.order_search import OrderSearch
    from estimators.order_selection import OrderSelection, estimate_delay, select_order
    from estimators.recursive import CovarianceError
    from estimators.regressor import ARXStructure
    from estimators.rls import RLS
    from estimators.ssest import SSEST

#: Where each public name lives (imported on first use: a fast ``sysid --help``).
_WHERE = {
    "ARMAX": "armax", "ARX": "arx", "ARXResult": "arx", "BJ": "bj", "IV": "iv",
    "KalmanTracker": "kalman", "N4SID": "n4sid", "OE": "oe", "OrderSearch": "order_search",
    "OrderSelection": "order_selection",
    "estimate_delay": "order_selection", "select_order": "order_selection",
    "CovarianceError": "recursive", "ARXStructure": "regressor", "RLS": "rls", "LSTM": "lstm",
    "LinearBypassLSTM": "lstm_bypass", "SSEST": "ssest",
}  # fmt: skip

__all__ = [
    "ARMAX",
    "ARX",
    "BJ",
    "IV",
    "LSTM",
    "N4SID",
    "OE",
    "RLS",
    "SSEST",
    "ARXResult",
    "ARXStructure",
    "CovarianceError",
    "KalmanTracker",
    "LinearBypassLSTM",
    "OrderSearch",
    "OrderSelection",
    "estimate_delay",
    "select_order",
]

__getattr__, __dir__ = lazy_names("estimators", _WHERE, globals())
