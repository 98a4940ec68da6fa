"""What every estimator with an ARX model shares: the θ layout and the model it gives.

ARX, IV, RLS and the Kalman tracker all learn θ in the layout of seed Eq. 16
(:mod:`estimators.regressor`). From ``structure_`` and ``theta_`` follow the
polynomial matrices ``A_`` and ``B_`` and the fitted model ``model_``, a
:class:`sysid.models.PolynomialModel` of the ARX form, through which they
predict (free-run, one-step, k-step), export and give their frequency
response (:class:`ARXStructureMixin`).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from estimators.regressor import STRUCTURES, ARXStructure
from sysid.data import IOData
from sysid.models import PolynomialModel
from sysid.tags import EstimatorTags

__all__ = [
    "ARXStructureMixin",
    "arx_model",
    "check_order_arg",
    "polynomial_tags",
]


def check_order_arg(name: str, value: object, ndims: tuple[int, ...] = (2,)) -> None:
    """Data-free check of an order argument: a non-negative int or an int array.

    ``ndims`` are the array dimensions allowed: 2 for an order per channel
    pair (ARX's ``na``, ``nb``), 1 for one per output.
    """
    what = "matrix" if ndims == (2,) else "array"
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a non-negative integer or an integer {what}; got {value}")
    if isinstance(value, (int, np.integer)):
        if value < 0:
            raise ValueError(f"{name} must be non-negative; got {value}")
        return
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf" or arr.ndim not in ndims:
        shape = "a 2-D integer matrix (per channel pair)" if ndims == (2,) else "an integer array"
        raise TypeError(f"{name} must be a non-negative integer or {shape}; got {value!r}")
    if (arr < 0).any() or not np.all(arr == np.round(arr)):
        raise ValueError(f"{name} must hold non-negative integers; got {arr.tolist()}")


def polynomial_tags(tags: EstimatorTags) -> EstimatorTags:
    """Linear, an LTI model, fitted on the equation error; orders na, nb, nk."""
    return dataclasses.replace(
        tags, linear=True, lti_model=True, error_criterion="equation error",
        order_params=("na", "nb", "nk"),
    )  # fmt: skip


def arx_model(
    A: np.ndarray,
    B: np.ndarray,
    dt: float,
    k0: int,
    names: tuple[tuple[str, ...], tuple[str, ...]],
    noise_covariance: np.ndarray | None = None,
) -> PolynomialModel:
    """The :class:`~sysid.models.PolynomialModel` of ``A(q⁻¹) y = B(q⁻¹) u + e``.

    Parameters
    ----------
    A, B : ndarray
        The polynomial matrices, ``(na + 1, ny, ny)`` and ``(nk + nb, ny, nu)``.
    dt : float
        The sample time, s.
    k0 : int
        The initial window (the largest lag of the regressor).
    names : (tuple of str, tuple of str)
        The inputs' and the outputs' names.
    noise_covariance : ndarray, optional
        The residuals' covariance (ny, ny).

    Returns
    -------
    PolynomialModel
    """
    ny, nu = A.shape[1], B.shape[2]
    return PolynomialModel(
        A=[[A[:, i, k] for k in range(ny)] for i in range(ny)],
        B=[[B[:, i, j] for j in range(nu)] for i in range(ny)],
        dt=dt, n_initial=k0, input_names=names[0], output_names=names[1],
        noise_covariance=noise_covariance,
    )  # fmt: skip


class ARXStructureMixin:
    """The θ layout of seed Eq. 16 and the model it gives, for ARX, IV, RLS and Kalman.

    A mixin placed after :class:`~sysid.estimator.Estimator` in the bases:
    it adds names and overrides none. The estimator sets ``structure_`` and
    ``theta_`` (via :meth:`_set_theta`); ``A_``, ``B_`` and ``model_`` follow
    (``model_`` is rebuilt whenever θ has changed, as a recursive estimator's
    does at every update).
    """

    na: Any
    nb: Any
    nk: Any
    structure: str
    structure_: ARXStructure
    theta_: np.ndarray
    dt_: float
    input_names_: tuple[str, ...]
    output_names_: tuple[str, ...]

    def _check_structure_params(self, auto: tuple[str, ...] = ()) -> None:
        for name in ("na", "nb", "nk"):
            value = getattr(self, name)
            if name in auto and isinstance(value, str) and value == "auto":
                continue
            check_order_arg(name, value)
        if self.structure not in STRUCTURES:
            raise ValueError(f"structure must be one of {list(STRUCTURES)}; got {self.structure!r}")

    def _make_structure(
        self, first: IOData, orders: tuple[Any, Any, Any] | None = None
    ) -> ARXStructure:
        na, nb, nk = (self.na, self.nb, self.nk) if orders is None else orders
        return ARXStructure.from_orders(
            na, nb, nk,
            input_names=first.input_names, output_names=first.output_names,
            structure=self.structure,
        )  # fmt: skip

    def _set_theta(self, struct: ARXStructure, theta: np.ndarray) -> None:
        self.structure_ = struct
        self.theta_ = np.where(struct.free, theta, 0.0)
        self.free_ = np.array(struct.free)
        self.regressor_names_ = struct.names

    @property
    def A_(self) -> np.ndarray:
        """A(q⁻¹) as ``(na+1, ny, ny)`` matrices, ``A_[0] = I`` (from ``theta_``)."""
        return self.model_.A_matrix

    @property
    def B_(self) -> np.ndarray:
        """B(q⁻¹) as ``(nk+nb, ny, nu)`` matrices (from ``theta_``)."""
        return self.model_.B_matrix

    def _model_noise_covariance(self) -> np.ndarray | None:
        """The residuals' covariance the model carries (``noise_covariance_`` when fitted)."""
        return vars(self).get("noise_covariance_")

    @property
    def model_(self) -> PolynomialModel:
        """The fitted model at the current θ: a :class:`~sysid.models.PolynomialModel` (ARX)."""
        if "n_outputs_" not in vars(self):
            from sysid import exceptions

            raise exceptions.NotFittedError(
                f"this {type(self).__name__} is not fitted yet; call fit(data) before using "
                "its model"
            )
        key = (self.theta_.tobytes(), self.dt_, id(self.structure_))
        cached = vars(self).get("_model_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        A, B = self.structure_.polynomials(self.theta_)
        model = arx_model(A, B, self.dt_, self.structure_.k0,
                          (self.input_names_, self.output_names_),
                          self._model_noise_covariance())  # fmt: skip
        self._model_cache = (key, model)
        return model
