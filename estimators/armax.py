"""ARMAX identification: ``A(q) y(t) = Σ_j B_j(q) u_j(t) + C(q) e(t)``.

ARX with a moving-average noise model (Ljung, *System Identification*, 2nd
ed., Eq. 4.15; MATLAB ``armax``): the equation error of the seed's CAR model
(Eq. 14) is allowed to be coloured, ``ξ = C(q) e``, which is the case as soon
as the outputs carry measurement noise (then ``C ≈ A``). Least squares on
Eq. 16 is biased there; the prediction-error estimate, whose predictor
``ŷ = (1 - A/C) y + (B/C) u`` filters the data by ``1/C``, is consistent.
A is a full matrix polynomial by default (each output's equation reads the
other outputs' past, as ARX's does), C diagonal; each output's equation is
fitted by the engine of :mod:`estimators.pem`, the other outputs entering it
as measured regressors, from Hannan and Rissanen's two-stage start and from
least squares (ARX).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from estimators.pem import PolynomialOrders
from estimators.pem_init import armax_starts
from estimators.pem_model import PEMData, PredictionErrorModel, output_orders
from estimators.regressor import _order_matrix

__all__ = ["ARMAX"]


class ARMAX(PredictionErrorModel):
    """MIMO ARMAX model ``Σ_k A_ik y_k = Σ_j B_ij u_j + C_i e_i`` (module docstring).

    Parameters
    ----------
    na : int or array_like
        Orders of A. ``structure="full"``: an int for every pair, or an
        (ny, ny) matrix (``na[i][k]`` past values of output k in output i's
        equation, as ARX's); ``"diagonal"``: an int or ny ints, A_ik = 0 for k ≠ i.
    nb, nk : int or array_like (ny, nu)
        Coefficients of each B_ij and its delay in samples.
    nc : int or array_like (ny,)
        Order of each output's C_i (the noise model is diagonal).
    structure : {"full", "diagonal"}
        Each output's equation reads the other outputs' past (a full matrix
        A, as ARX's default: the two tables' outputs share their modes, and
        a per-output common denominator needs a higher order to hold them),
        or its own only (MATLAB's per-output form).
    tol, max_iter :
        Stopping rule of the minimisation (:class:`~estimators.OE`).
    initial_condition : {"estimate", "zero", "backcast"}
        How the unknown past enters the criterion (:class:`~estimators.OE`).

    Attributes
    ----------
    See :class:`~estimators.pem_model.PredictionErrorModel`.
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"na": 1, "nb": 1, "nc": 1, "nk": 0}

    structure_name = "ARMAX"
    order_params = ("na", "nb", "nc", "nk")

    def __init__(
        self,
        na: Any = 2,
        nb: Any = 2,
        nc: Any = 2,
        nk: Any = 1,
        structure: str = "full",
        tol: float = 1e-5,
        max_iter: int = 200,
        initial_condition: str = "estimate",
    ) -> None:
        self.na = na
        self.nb = nb
        self.nc = nc
        self.nk = nk
        self.structure = structure
        self.tol = tol
        self.max_iter = max_iter
        self.initial_condition = initial_condition

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"na": 2, "nb": 2, "nc": 1, "nk": 1}]

    def _validate_params(self) -> None:
        super()._validate_params()
        if self.structure not in ("full", "diagonal"):
            raise ValueError(f"structure must be 'full' or 'diagonal'; got {self.structure!r}")

    def _coupled(self) -> bool:
        return self.structure == "full"

    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        if self.structure == "diagonal" or ny == 1:
            na = self.na
            if not isinstance(na, (int, np.integer)) and np.ndim(na) == 2:
                na = np.diag(np.asarray(na))
            return output_orders(ny, nu, na=na, nb=self.nb, nc=self.nc, nk=self.nk)
        na_m = _order_matrix("na", self.na, (ny, ny))
        own = output_orders(ny, nu, na=np.diag(na_m), nb=self.nb, nc=self.nc, nk=self.nk)
        out = []
        for i, o in enumerate(own):
            others = [int(na_m[i, k]) for k in range(ny) if k != i]
            out.append(
                dataclasses.replace(
                    o,
                    nb=o.nb + tuple(others),
                    nf=o.nf + (0,) * len(others),
                    nk=o.nk + (1,) * len(others),
                )
            )
        return out

    def _starts(self, orders: PolynomialOrders, data: PEMData) -> list[tuple[str, np.ndarray]]:
        return armax_starts(orders, data)
