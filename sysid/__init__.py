"""shaketable-sysid: identification of earthquake-simulation shaking tables.

The framework package: :class:`IOData` (the data container), the Estimator
contract (:mod:`sysid.estimator`, with :mod:`sysid.tags` and
:mod:`sysid.artifacts`), the plant protocol (:mod:`sysid.plant`), the
registries (:mod:`sysid.registry`), metrics (:mod:`sysid.metrics`), the
experiments any plant runs (:mod:`sysid.experiments`), the conformance suite
(:mod:`sysid.testing`), studies, reports and the command line
(:mod:`sysid.cli`). It imports no estimator and no plant: the packages
``estimators`` and ``plants`` (and any plugin) are found through entry points.
"""

from sysid._version import __version__
from sysid.data import IOData, as_experiments
from sysid.estimator import Estimator, clone
from sysid.exceptions import NotFittedError

__all__ = ["Estimator", "IOData", "NotFittedError", "__version__", "as_experiments", "clone"]
