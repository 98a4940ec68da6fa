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

from sysid._cache import use_user_cache

use_user_cache()  # numba's compiled kernels go to the user's cache folder (sysid._cache)

from sysid._version import __version__  # noqa: E402
from sysid.data import IOData, as_experiments  # noqa: E402
from sysid.estimator import Estimator, clone  # noqa: E402

__all__ = ["Estimator", "IOData", "NotFittedError", "__version__", "as_experiments", "clone"]


def __getattr__(name: str) -> object:
    """``NotFittedError`` on first use (:mod:`sysid.exceptions`: its base is scikit-learn's)."""
    if name == "NotFittedError":
        from sysid import exceptions

        return exceptions.NotFittedError
    raise AttributeError(f"module 'sysid' has no attribute {name!r}")
