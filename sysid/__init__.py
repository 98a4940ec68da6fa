"""shaketable-sysid: identification of earthquake-simulation shaking tables.

The framework package: :class:`IOData` (the data container), the Estimator
contract (:mod:`sysid.estimator`), the registry of estimators
(:mod:`sysid.registry`), metrics (:mod:`sysid.metrics`), the conformance check
(:mod:`sysid.testing`) and the command line (:mod:`sysid.cli`).
Estimators live in the package ``estimators``, plant simulators in ``plants``.
"""

from sysid._version import __version__
from sysid.data import IOData, as_experiments
from sysid.estimator import Estimator, clone
from sysid.exceptions import NotFittedError

__all__ = ["Estimator", "IOData", "NotFittedError", "__version__", "as_experiments", "clone"]
