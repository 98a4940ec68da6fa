"""Example plugin for shaketable-sysid: two estimators from outside the toolkit.

* :class:`RidgeARX` (``ridge_arx``) — a CAR/ARX model with a ridge penalty,
  built on the toolkit's polynomial-model base class;
* :class:`FIR` (``fir``) — a finite-impulse-response model written from
  scratch on the bare :class:`sysid.estimator.Estimator` contract.

Both register through the entry points declared in this package's
``pyproject.toml`` (group ``shaketable_sysid.estimators``); after
installation ``sysid.registry.create("ridge_arx", alpha=...)`` makes one and
studies name them in their configuration.
"""

from sysid_example_plugin.fir import FIR
from sysid_example_plugin.ridge import RidgeARX

__all__ = ["FIR", "RidgeARX"]
__version__ = "0.1.0"
