"""Conformance of estimators to the contract: ``check_estimator(MyEstimator(...))``.

Every estimator of the toolkit passes it, and a third party runs it from its
own tests, all at once (:func:`check_estimator`, which lists every broken
rule) or one named check per test (:func:`parametrize_with_checks`). The
checks (:data:`CHECKS`, module :mod:`sysid.testing.checks`) cover:

* ``__init__`` stores its hyperparameters under their own names;
  ``get_params``/``set_params``/``clone`` round-trip (and ``sklearn.base.clone`` where
  scikit-learn is installed); unknown parameters raise
  ``TypeError``; the tags tell the truth;
* ``predict`` before ``fit`` raises :class:`~sysid.exceptions.NotFittedError`;
* ``fit`` returns ``self``, leaves the hyperparameters unchanged, and every
  public attribute it adds ends in ``_``; fitting is deterministic; a list of
  experiments is accepted;
* ``predict`` returns finite ``(N, ny)`` arrays; ``horizon=None``
  (simulation) reads no measured output after the initial window;
  ``horizon=1`` uses measured past outputs (or equals the simulation for an
  output-error model); ``horizon=k`` is causal; ``k >= N`` is the simulation;
* wrong shapes, types, dt and horizons raise clear errors; ``score`` has one
  row per output with the standard metrics;
* ``artifacts`` hands over what the tags promise; an LTI model's frequency
  response is what its simulation does to a sinusoid; a recursive
  estimator's ``partial_fit`` ends where ``fit`` ends;
* a fitted estimator pickles; no numpy floating-point warning leaks from a
  fit or a prediction.

Pass a configured, quick-to-fit instance (few epochs for a neural network;
an estimator's ``_conformance_params()`` gives such settings).
"""

from sysid.testing import checks
from sysid.testing.checks import *  # noqa: F403
from sysid.testing.data import conformance_data

__all__ = [*checks.__all__, "conformance_data"]
