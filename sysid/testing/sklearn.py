"""scikit-learn's ``check_estimator`` on an estimator of dynamics: which checks apply, and why.

scikit-learn's checks are written for estimators of independent rows. An
estimator of the toolkit identifies a dynamic system from a record, so two
kinds of check do not apply to it, and each estimator declares which
(``sklearn_not_applicable``, a tuple of check names, reasons here):

* **the order of the samples is time** — reordering a record or predicting it
  one row at a time changes what each prediction's past is;
* **records too short to identify a model** — several checks fit 1 to 40
  samples of as many as 10 inputs and 5 outputs; a model whose structure
  needs more rows than that (a coupled MIMO model, a Hankel matrix of a few
  block rows) refuses the record, naming the rows it needs, before the
  check's point is reached.

Every other check passes. :func:`expected_failed_checks` gives the
declaration in the form scikit-learn takes it::

    from sklearn.utils.estimator_checks import check_estimator
    est = sklearn_check_instance(ARX)
    check_estimator(est, expected_failed_checks=expected_failed_checks(est))

and :func:`sklearn_check_instance` the instance to run them on: the class's
``_sklearn_check_params()``, the smallest structure that fits the checks'
tiny data (as scikit-learn sets its own estimators' parameters for them).
"""

from __future__ import annotations

from sysid.estimator import Estimator

__all__ = ["REASONS", "expected_failed_checks", "sklearn_check_instance"]

_TIME = (
    "not applicable to a model of dynamics: the samples of a record are in time order, and "
    "each prediction depends on the samples before it; "
)
_SHORT = (
    "not applicable to this model: the check fits a record too short to identify its "
    "structure (the check's "
)

#: Why each check that does not apply does not, by check name.
REASONS: dict[str, str] = {
    "check_methods_sample_order_invariance": _TIME
    + "reordering the rows gives each row another past, so its prediction differs",
    "check_methods_subset_invariance": _TIME
    + "predicting one row at a time leaves each row without the past it is predicted from",
    "check_regressor_multioutput": _SHORT
    + "11 samples of 10 inputs and 5 outputs; the model refuses it naming the rows it needs)",
    "check_regressors_no_decision_function": _SHORT
    + "10 samples of 4 inputs; the model refuses it naming the rows it needs)",
    "check_estimators_nan_inf": _SHORT
    + "10 samples of 3 inputs, before any NaN; the model refuses it naming the rows it needs)",
    "check_n_features_in_after_fitting": _SHORT
    + "15 samples of 4 inputs; the model refuses it naming the rows it needs)",
    "check_estimators_dtypes": _SHORT
    + "20 samples of 5 inputs; the model refuses it naming the rows it needs)",
    "check_fit2d_1feature": _SHORT
    + "10 samples of 1 input; the model refuses it naming the rows it needs)",
    "check_fit2d_1sample": _SHORT
    + "1 sample: the model refuses it naming the samples it needs, in words other than the "
    "check's)",
}


def sklearn_check_instance(cls: type[Estimator]) -> Estimator:
    """An instance of ``cls`` for scikit-learn's checks: ``cls(**cls._sklearn_check_params())``.

    ``cls`` is an :class:`~sysid.estimator.Estimator` subclass (not listed under
    Parameters: numpydoc reads a first argument named ``cls`` as a class method's).

    Returns
    -------
    Estimator
        An unfitted instance with the class's parameters for the checks' tiny data.
    """
    return cls(**cls._sklearn_check_params())


def expected_failed_checks(estimator: Estimator) -> dict[str, str]:
    """The checks of ``check_estimator`` that do not apply to ``estimator``, with the reason.

    The form ``check_estimator(..., expected_failed_checks=...)`` and
    ``parametrize_with_checks(..., expected_failed_checks=...)`` take.

    Parameters
    ----------
    estimator : Estimator
        An estimator; its class's ``sklearn_not_applicable`` names the checks.

    Returns
    -------
    dict of str to str
        Check name to the reason it does not apply (:data:`REASONS`).

    Raises
    ------
    ValueError
        The class declares a check that has no reason in :data:`REASONS`.
    """
    names = type(estimator).sklearn_not_applicable
    unknown = [n for n in names if n not in REASONS]
    if unknown:
        raise ValueError(f"{type(estimator).__name__} declares checks with no reason: {unknown}")
    return {name: REASONS[name] for name in names}
