"""What every estimator with an ARX model shares: prediction, export and the θ layout.

ARX, RLS and the Kalman tracker all learn θ in the layout of seed Eq. 16
(:mod:`estimators.regressor`). From ``structure_`` and ``theta_`` follow the
polynomial matrices ``A_`` and ``B_``, so prediction (free-run, one-step,
k-step), the python-control export and the frequency response are written
once, here.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from estimators.lti_model import LTIModel
from estimators.regressor import STRUCTURES, ARXStructure
from sysid import lti
from sysid.data import IOData
from sysid.tags import EstimatorTags

if TYPE_CHECKING:  # python-control imports matplotlib.pyplot: only on use
    import control

__all__ = ["PolynomialModel", "check_order_arg", "polynomial_poles"]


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


def polynomial_poles(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Poles of ``A(q) y = B(q) u``: the eigenvalues of the companion form of A(q⁻¹).

    (:func:`sysid.lti.state_space_matrices`.)
    """
    F, *_ = lti.state_space_matrices(A, B)
    return np.linalg.eigvals(F)


class PolynomialModel(LTIModel):
    """Base of estimators whose model is ``A(q⁻¹) y = B(q⁻¹) u`` with θ of seed Eq. 16.

    Subclasses set ``structure_`` and ``theta_`` (via :meth:`_set_theta`);
    ``A_``, ``B_``, prediction and export follow. Tagged linear, with an LTI
    model, fitted on the equation error (what least squares on seed Eq. 16
    minimises).
    """

    na: Any
    nb: Any
    nk: Any
    structure: str
    structure_: ARXStructure
    theta_: np.ndarray

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, an LTI model (:meth:`frequency_response`), equation error; orders na, nb, nk."""
        return dataclasses.replace(
            super().__sysid_tags__(),
            error_criterion="equation error",
            order_params=("na", "nb", "nk"),
        )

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
        self._check_fitted()
        return self.structure_.polynomials(self.theta_)[0]

    @property
    def B_(self) -> np.ndarray:
        """B(q⁻¹) as ``(nk+nb, ny, nu)`` matrices (from ``theta_``)."""
        self._check_fitted()
        return self.structure_.polynomials(self.theta_)[1]

    def _initial_window(self) -> int:
        return self.structure_.k0

    def _input_memory(self) -> int:
        """The span of the input lags in the regressor (``nb`` for an ARX(na, nb, nk))."""
        lags = [lag for kind, _, lag in self.structure_.columns if kind == "u"]
        return max(1, max(lags) - min(lags) + 1) if lags else 1

    def _poles(self) -> np.ndarray:
        return polynomial_poles(self.A_, self.B_)

    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        A, B = self.structure_.polynomials(self.theta_)
        return lti.predict(A, B, data.u, data.y, horizon, k0=self.structure_.k0)

    def to_state_space(self) -> control.StateSpace:
        """The model as a python-control discrete-time state-space system (``dt`` set).

        Use this form to simulate a MIMO model with python-control
        (``control.forced_response(model.to_state_space(), U=u.T)``): it works
        with or without slycot.
        """
        self._check_fitted()
        F, G, H, D = lti.state_space_matrices(self.A_, self.B_)
        import control

        return control.ss(
            F, G, H, D, self.dt_, inputs=list(self.input_names_), outputs=list(self.output_names_)
        )

    def to_control(self) -> control.TransferFunction:
        """The model ``A(z)⁻¹B(z)`` as a python-control discrete-time transfer-function matrix.

        For inspection (``tf.num``, ``tf.den``, printing). python-control
        simulates a MIMO transfer function only by converting it back to state
        space, which needs slycot; to simulate, use :meth:`to_state_space`.
        """
        import control

        tf = control.ss2tf(self.to_state_space())
        return control.tf(
            tf.num,
            tf.den,
            self.dt_,
            inputs=list(self.input_names_),
            outputs=list(self.output_names_),
        )

    def frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """Complex frequency response ``G(e^{jωdt})``, shape (len(freqs), ny, nu)."""
        self._check_fitted()
        return lti.frequency_response(self.A_, self.B_, np.asarray(freqs_hz, float), self.dt_)
