"""Output-error identification: ``y(t) = Σ_j B_j(q)/F_j(q) u_j(t) + e(t)``, or with one F.

The output-error model (Ljung, *System Identification*, 2nd ed., Eq. 4.25;
MATLAB ``oe``) has no noise model: its one-step prediction is its
simulation, so minimising the prediction error minimises the **simulation
error** itself — the criterion the LSTM is trained on, and the one that
stays consistent when the output noise is coloured, where equation-error
ARX is biased (the noise only has to be uncorrelated with the inputs).
Each output of a multi-input system has its own model, and each input its
own denominator ``F_j`` (MATLAB's convention), or, with
``denominator="shared"``, every input the output's one denominator F:

.. math::

    y(t) = \\frac{1}{F(q)} \\sum_j B_j(q)\\, u_j(t) + e(t)

(SIPPY's MISO form), the structure of a plant whose inputs excite the same
modes — both references of the dual table drive its one set of poles —
with ``nf`` parameters per output instead of ``nu · nf``. Fitted by the
prediction-error engine of :mod:`estimators.pem`, from least-squares, IV4
and N4SID starts.

Example
-------
>>> from estimators import OE
>>> model = OE(nb=4, nf=4, nk=1).fit(train)      # doctest: +SKIP
>>> shared = OE(nb=10, nf=10, nk=1, denominator="shared").fit(train)  # doctest: +SKIP
>>> print(model.summary())                       # doctest: +SKIP
>>> model.to_control()                           # doctest: +SKIP
"""

from __future__ import annotations

from typing import Any

import numpy as np

from estimators.pem import PolynomialOrders
from estimators.pem_init import oe_starts
from estimators.pem_model import PEMData, PredictionErrorModel, output_orders

__all__ = ["OE"]


class OE(PredictionErrorModel):
    """MISO-per-output output-error model ``y_i = Σ_j B_ij/F_ij u_j + e_i`` (module docstring).

    With ``denominator="shared"``: ``y_i = (Σ_j B_ij u_j) / F_i + e_i``.

    Parameters
    ----------
    nb : int or array_like (ny, nu)
        Coefficients of each B_ij (after the delay).
    nf : int or array_like (ny, nu)
        Order of each denominator F_ij; with ``denominator="shared"`` the
        order of each output's one F_i (an int or ``ny`` ints).
    nk : int or array_like (ny, nu)
        Input delay in samples (``nk = 0``: direct feedthrough).
    tol : float
        Stop when the Gauss-Newton step would improve the loss by less than
        this fraction (1e-5: ten times stricter than MATLAB's default
        ``Tolerance`` of 0.01 %, and far below the loss's statistical resolution
        ``sqrt(2 / N)`` on noisy data).
    max_iter : int
        Largest number of Levenberg-Marquardt iterations per output and start.
    initial_condition : {"estimate", "zero", "backcast"}
        How the unknown past enters the criterion (MATLAB's
        ``InitialCondition``, :mod:`estimators.pem`): ``"estimate"``, the
        default, estimates it by least squares and is unbiased on records
        that do not start at rest; ``"zero"`` assumes rest; ``"backcast"``
        re-estimates it at every iterate but holds it fixed in each step, as
        MATLAB's backcasting does (the same estimate, to ``tol``).
    denominator : {"per_input", "shared"}
        One denominator F_ij per input's path (MATLAB's ``oe``, the
        default), or one F_i per output shared by all its inputs (SIPPY's
        MISO OE; :mod:`estimators.pem`): the structure of a plant whose
        inputs drive the same modes, with fewer parameters and a start
        (least squares on the common denominator) that is exact on
        noise-free data.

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
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"nb": 1, "nf": 1, "nk": 0}

    uses_measured_outputs = False
    structure_name = "OE"
    order_params = ("nb", "nf", "nk")

    def __init__(
        self,
        nb: Any = 2,
        nf: Any = 2,
        nk: Any = 1,
        tol: float = 1e-5,
        max_iter: int = 200,
        initial_condition: str = "estimate",
        denominator: str = "per_input",
    ) -> None:
        self.nb = nb
        self.nf = nf
        self.nk = nk
        self.tol = tol
        self.max_iter = max_iter
        self.initial_condition = initial_condition
        self.denominator = denominator

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"nb": 2, "nf": 2, "nk": 1}, {"nb": 2, "nf": 2, "nk": 1, "denominator": "shared"}]

    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        return output_orders(
            ny, nu, nb=self.nb, nf=self.nf, nk=self.nk, denominator=self.denominator
        )

    def _starts(self, orders: PolynomialOrders, data: PEMData) -> list[tuple[str, np.ndarray]]:
        return oe_starts(orders, data)
