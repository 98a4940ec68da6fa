"""ARMAX identification: ``A(q) y(t) = Σ_j B_j(q) u_j(t) + C(q) e(t)``.

ARX with a moving-average noise model (Ljung, *System Identification*, 2nd
ed., Eq. 4.15; MATLAB ``armax``): the equation error of the seed's CAR model
(Eq. 14) is allowed to be coloured, ``ξ = C(q) e``, which is the case as soon
as the outputs carry measurement noise (then ``C ≈ A``). Least squares on
Eq. 16 is biased there; the prediction-error estimate, whose predictor
``ŷ = (1 - A/C) y + (B/C) u`` filters the data by ``1/C``, is consistent.
Each output has its own model (multi-input), fitted by the engine of
:mod:`estimators.pem` from Hannan and Rissanen's two-stage start.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from estimators.pem import PolynomialOrders
from estimators.pem_init import armax_start
from estimators.pem_model import PEMData, PredictionErrorModel, output_orders

__all__ = ["ARMAX"]


class ARMAX(PredictionErrorModel):
    """MISO-per-output ARMAX model ``A_i y_i = Σ_j B_ij u_j + C_i e_i`` (module docstring).

    Parameters
    ----------
    na, nc : int or array_like (ny,)
        Orders of A_i and C_i.
    nb, nk : int or array_like (ny, nu)
        Coefficients of each B_ij and its delay in samples.
    tol, max_iter :
        Stopping rule of the minimisation (:class:`~estimators.OE`).

    Attributes
    ----------
    See :class:`~estimators.pem_model.PredictionErrorModel`.
    """

    structure_name = "ARMAX"
    order_params = ("na", "nb", "nc", "nk")

    def __init__(
        self,
        na: Any = 2,
        nb: Any = 2,
        nc: Any = 2,
        nk: Any = 1,
        tol: float = 1e-8,
        max_iter: int = 200,
    ) -> None:
        self.na = na
        self.nb = nb
        self.nc = nc
        self.nk = nk
        self.tol = tol
        self.max_iter = max_iter

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"na": 2, "nb": 2, "nc": 1, "nk": 1}]

    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        return output_orders(ny, nu, na=self.na, nb=self.nb, nc=self.nc, nk=self.nk)

    def _start(self, orders: PolynomialOrders, data: PEMData) -> np.ndarray:
        return armax_start(orders, data)
