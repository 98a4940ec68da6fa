"""A ridge-regularised ARX estimator (seed Eqs. 14-16 with a penalty).

Built on :class:`estimators.polynomial.ARXStructureMixin`, whose ``model_``
(a :class:`sysid.models.PolynomialModel`) brings the prediction, simulation
and python-control export of an ARX model: the plugin only says how θ is
estimated.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from estimators.polynomial import ARXStructureMixin, polynomial_tags
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.tags import EstimatorTags

__all__ = ["RidgeARX"]


class RidgeARX(Estimator, ARXStructureMixin):
    """ARX (seed Eqs. 14-16) with a ridge penalty on the scaled parameters.

    θ minimises ``||Y - Φθ||² + alpha ||S θ||²``, where ``S`` scales every
    regressor column to unit length, so ``alpha`` is relative to the data's
    information in each direction. ``alpha = 0`` is ordinary least squares;
    a small ``alpha`` tames the ill-conditioned regressors of high-order models
    on narrow-band data.

    Parameters
    ----------
    na, nb, nk : int or array_like
        Orders, as for :class:`estimators.ARX`.
    structure : {"full", "diagonal"}
        Full matrix polynomial A or MATLAB's per-output form.
    alpha : float
        Ridge penalty, >= 0.

    Attributes
    ----------
    theta_ : ndarray, shape (n_columns, ny)
        Parameters in the layout of seed Eq. 16.
    """

    compiled_kernels = True  # the ARX predictor is a numba loop

    def __init__(
        self, na: Any = 4, nb: Any = 4, nk: Any = 1, structure: str = "full", alpha: float = 1e-3
    ) -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.structure = structure
        self.alpha = alpha

    def __sysid_tags__(self) -> EstimatorTags:
        """An ARX model (linear, LTI, equation error; orders na, nb, nk)."""
        return polynomial_tags(super().__sysid_tags__())

    def _validate_params(self) -> None:
        self._check_structure_params()
        a = self.alpha
        if isinstance(a, bool) or not isinstance(a, (int, float)) or not np.isfinite(a) or a < 0:
            raise ValueError(f"alpha must be a finite number >= 0; got {a!r}")

    def _fit(self, experiments: list[IOData]) -> None:
        struct = self._make_structure(experiments[0])
        phi, Y, _ = struct.stacked_regressor(experiments)
        theta = np.zeros((struct.n_columns, struct.ny))
        for i in range(struct.ny):
            cols = np.flatnonzero(struct.free[:, i])
            sub = phi[:, cols]
            scale = np.linalg.norm(sub, axis=0)
            scale[scale == 0] = 1.0
            sub = sub / scale
            lhs = sub.T @ sub + float(self.alpha) * np.eye(cols.size)
            theta[cols, i] = np.linalg.solve(lhs, sub.T @ Y[:, i]) / scale
        self._set_theta(struct, theta)
