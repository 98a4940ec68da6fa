"""Fitted linear models as values: polynomial (``idpoly``) and state-space (``idss``) forms.

Every linear estimator of the toolkit sets ``model_`` to one of these after
``fit`` and predicts through it. A model is immutable; it simulates and
predicts (:meth:`~LinearModel.predict`, :meth:`~LinearModel.simulate`),
gives its frequency response, poles, zeros and step response, exports its
plant and noise model as python-control systems of one kind
(:meth:`~LinearModel.to_control`) and is saved and loaded bit for bit
(:meth:`~LinearModel.save`, :func:`load`).
"""

from sysid.models.base import ControlSystems, LinearModel, load
from sysid.models.polynomial import PolynomialModel
from sysid.models.statespace import StateSpaceModel

__all__ = ["ControlSystems", "LinearModel", "PolynomialModel", "StateSpaceModel", "load"]
