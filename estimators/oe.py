"""Output-error identification: ``y(t) = Σ_j B_j(q)/F_j(q) u_j(t) + e(t)``.

The output-error model (Ljung, *System Identification*, 2nd ed., Eq. 4.25;
MATLAB ``oe``) has no noise model: its one-step prediction is its
simulation, so minimising the prediction error minimises the **simulation
error** itself — the criterion the LSTM is trained on, and the one that
stays consistent when the output noise is coloured, where equation-error
ARX is biased (the noise only has to be uncorrelated with the inputs).
Each output of a multi-input system has its own model, and each input its
own denominator ``F_j`` (MATLAB's convention). Fitted by the prediction-error
engine of :mod:`estimators.pem`, started from IV4.

Example
-------
>>> from estimators import OE
>>> model = OE(nb=4, nf=4, nk=1).fit(train)      # doctest: +SKIP
>>> print(model.summary())                       # doctest: +SKIP
>>> model.to_control()                           # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import numpy as np

from estimators.pem import PolynomialOrders
from estimators.pem_init import oe_start
from estimators.pem_model import PEMData, PredictionErrorModel, output_orders

__all__ = ["OE"]


class OE(PredictionErrorModel):
    """MISO-per-output output-error model ``y_i = Σ_j B_ij/F_ij u_j + e_i`` (module docstring).

    Parameters
    ----------
    nb : int or array_like (ny, nu)
        Coefficients of each B_ij (after the delay).
    nf : int or array_like (ny, nu)
        Order of each denominator F_ij.
    nk : int or array_like (ny, nu)
        Input delay in samples (``nk = 0``: direct feedthrough).
    tol : float
        Stop when the Gauss-Newton step would improve the loss by less than
        this fraction.
    max_iter : int
        Largest number of Levenberg-Marquardt iterations per output.

    Attributes
    ----------
    See :class:`~estimators.pem_model.PredictionErrorModel`.
    """

    uses_measured_outputs = False
    structure_name = "OE"
    order_params = ("nb", "nf", "nk")

    def __init__(
        self, nb: Any = 2, nf: Any = 2, nk: Any = 1, tol: float = 1e-8, max_iter: int = 200
    ) -> None:
        self.nb = nb
        self.nf = nf
        self.nk = nk
        self.tol = tol
        self.max_iter = max_iter

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"nb": 2, "nf": 2, "nk": 1}]

    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        return output_orders(ny, nu, nb=self.nb, nf=self.nf, nk=self.nk)

    def _start(self, orders: PolynomialOrders, data: PEMData) -> np.ndarray:
        return oe_start(orders, data)
