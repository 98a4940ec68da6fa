"""Estimator tags: what an estimator *is*, declared by the estimator itself.

In the manner of scikit-learn's ``__sklearn_tags__``, every estimator answers
``__sysid_tags__()`` with an :class:`EstimatorTags`. Studies and reports read
the tags (and the arrays an estimator hands over in
:meth:`~sysid.estimator.Estimator.artifacts`) instead of knowing estimators
by name: a Bode plot is drawn for every estimator tagged ``lti_model``, a
parameter-trajectory plot for every one tagged ``parameter_trajectory``, and
the report's comparison of linear models with nonlinear ones follows
``linear``. A third-party estimator declares its tags the same way and
appears in the same places.

Override ``__sysid_tags__`` by extending the parent's tags::

    def __sysid_tags__(self) -> EstimatorTags:
        return dataclasses.replace(super().__sysid_tags__(), linear=True)

:func:`sysid.testing.check_tags` checks that the tags tell the truth.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from sysid.estimator import Estimator

__all__ = ["ERROR_CRITERIA", "EstimatorTags", "get_tags"]

#: The criteria an estimator may minimise (``error_criterion``).
ERROR_CRITERIA = (
    "equation error",
    "output error",
    "prediction error",
    "instrumental variables",
    "subspace",
    "unknown",
)


@dataclass(frozen=True)
class EstimatorTags:
    """What an estimator is and what it can hand over.

    Attributes
    ----------
    linear : bool
        The identified model is linear in the inputs (ARX, FIR, a
        state-space model; not a neural network).
    lti_model : bool
        The fitted model is linear time-invariant and answers
        ``frequency_response(freqs_hz)`` with an ``(F, ny, nu)`` complex
        array ``G(e^{jωdt})``; its artifacts then hold that response.
    error_criterion : str
        What the fit minimises, one of :data:`ERROR_CRITERIA`: the
        *equation error* (least-squares ARX, seed Eq. 16: the one-step error
        with measured past outputs), the *output error* (the simulation
        error, as the LSTM and an OE model are fitted), the *prediction
        error* of a noise model (ARMAX, Box-Jenkins), *instrumental
        variables* (an IV estimate of an ARX model), *subspace* (N4SID and
        its relatives, which minimise no prediction error), or ``unknown``.
    uses_measured_outputs : bool
        One-step prediction feeds back measured past outputs. False for an
        output-error model, whose one-step prediction *is* its simulation.
    recursive : bool
        The estimate is updated sample by sample (``partial_fit``, ``update``).
    parameter_trajectory : bool
        The fit keeps θ(k) for every sample (when configured to: see
        ``artifacts``); the report draws it.
    training_curve : bool
        The fit records a loss per epoch (artifact ``train_loss``).
    stochastic : bool
        The fit draws random numbers and takes a ``random_state``
        hyperparameter; a study passes its seed there.
    requires : tuple of str
        Optional packages the estimator needs (``("torch",)``).
    order_params : tuple of str
        The hyperparameters that count samples — orders, delays, horizons,
        windows (``("na", "nb", "nk")``): a study refuses values that the
        training data cannot hold before anything runs.
    """

    linear: bool = False
    lti_model: bool = False
    error_criterion: str = "unknown"
    uses_measured_outputs: bool = True
    recursive: bool = False
    parameter_trajectory: bool = False
    training_curve: bool = False
    stochastic: bool = False
    requires: tuple[str, ...] = ()
    order_params: tuple[str, ...] = ()


def get_tags(estimator: Estimator) -> EstimatorTags:
    """The tags of ``estimator`` (an instance: tags may depend on hyperparameters)."""
    tags = estimator.__sysid_tags__()
    if not isinstance(tags, EstimatorTags):
        raise TypeError(
            f"{type(estimator).__name__}.__sysid_tags__() must return sysid.tags.EstimatorTags; "
            f"got {type(tags).__name__}"
        )
    return tags
