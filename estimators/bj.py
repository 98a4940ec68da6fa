"""Box-Jenkins identification: ``y(t) = Σ_j B_j(q)/F_j(q) u_j(t) + C(q)/D(q) e(t)``, or one F.

The most general of the common structures (Box and Jenkins 1970; Ljung,
*System Identification*, 2nd ed., Eq. 4.31; MATLAB ``bj``): the plant G and
the noise H have their own denominators, so neither biases the other. With
``C = D = 1`` it is OE. Each output has its own model (multi-input), fitted
by the engine of :mod:`estimators.pem`, started from its plant part fitted
as OE (itself from least-squares, IV4 and N4SID starts), with C = D = 1 and
with Hannan and Rissanen's C/D from that fit's residuals. With
``denominator="shared"`` the plant part has one F per output for all its
inputs, ``y = (Σ_j B_j u_j) / F + C/D e`` (as :class:`~estimators.OE`'s).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from estimators.pem import PolynomialOrders
from estimators.pem_init import bj_starts, oe_starts
from estimators.pem_model import PEMData, PredictionErrorModel, output_orders

__all__ = ["BJ"]


class BJ(PredictionErrorModel):
    """MISO-per-output Box-Jenkins model ``y_i = Σ_j B_ij/F_ij u_j + C_i/D_i e_i``.

    With ``denominator="shared"``: ``y_i = (Σ_j B_ij u_j) / F_i + C_i/D_i e_i``.

    Parameters
    ----------
    nb, nf, nk : int or array_like (ny, nu)
        Orders of each B_ij (coefficients after the delay) and F_ij, and the
        delay; with ``denominator="shared"``, ``nf`` is the order of each
        output's one F_i (an int or ``ny`` ints).
    nc, nd : int or array_like (ny,)
        Orders of each output's noise polynomials C_i and D_i.
    tol, max_iter :
        Stopping rule of the minimisation (:class:`~estimators.OE`).
    initial_condition : {"estimate", "zero", "backcast"}
        How the unknown past enters the criterion (:class:`~estimators.OE`).
    denominator : {"per_input", "shared"}
        One F_ij per input's path (MATLAB's ``bj``, the default) or one F_i
        per output shared by its inputs (:class:`~estimators.OE`).

    Attributes
    ----------
    See :class:`~estimators.pem_model.PredictionErrorModel`.
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
        "check_regressors_no_decision_function",
        "check_estimators_nan_inf",
        "check_n_features_in_after_fitting",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"nb": 1, "nc": 1, "nd": 1, "nf": 1, "nk": 0}

    structure_name = "BJ"
    order_params = ("nb", "nc", "nd", "nf", "nk")

    def __init__(
        self,
        nb: Any = 2,
        nc: Any = 2,
        nd: Any = 2,
        nf: Any = 2,
        nk: Any = 1,
        tol: float = 1e-5,
        max_iter: int = 200,
        initial_condition: str = "estimate",
        denominator: str = "per_input",
    ) -> None:
        self.nb = nb
        self.nc = nc
        self.nd = nd
        self.nf = nf
        self.nk = nk
        self.tol = tol
        self.max_iter = max_iter
        self.initial_condition = initial_condition
        self.denominator = denominator

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"nb": 2, "nc": 1, "nd": 1, "nf": 2, "nk": 1}]

    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        return output_orders(
            ny, nu, nb=self.nb, nc=self.nc, nd=self.nd, nf=self.nf, nk=self.nk,
            denominator=self.denominator,
        )  # fmt: skip

    def _starts(self, orders: PolynomialOrders, data: PEMData) -> list[tuple[str, np.ndarray]]:
        plant = dataclasses.replace(orders, na=0, nc=0, nd=0)  # the plant part, as OE
        tried = self._minimise_from_starts(plant, oe_starts(plant, data), data)
        best = min(tried, key=lambda f: f.loss if np.isfinite(f.loss) else np.inf)
        p = plant.unpack(best.theta)
        return bj_starts(orders, data, (p.F, p.B))
