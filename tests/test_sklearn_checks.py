"""scikit-learn's ``check_estimator``: every check passes or is declared not applicable, with why.

Each registered estimator is checked on its :func:`~sysid.testing.sklearn.sklearn_check_instance`
with scikit-learn's own runner: the checks that fail are exactly those it declares
(``sklearn_not_applicable``, reasons in :data:`sysid.testing.sklearn.REASONS`), no more —
and no declaration is stale (each declared check does fail) — and with the declaration
``check_estimator`` passes.
"""

from __future__ import annotations

import warnings

import pytest
from sklearn.utils.estimator_checks import check_estimator

from sysid import registry
from sysid.testing.sklearn import REASONS, expected_failed_checks, sklearn_check_instance

#: Run in the full suite only (each takes seconds: iterative fits of every check's data).
SLOW = {"lstm", "lstm-bypass", "oe", "armax", "bj", "ssest", "order-search"}
NAMES = [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n for n in registry.available()]


@pytest.mark.parametrize("name", NAMES)
def test_every_check_passes_or_is_declared_not_applicable(name):
    est = sklearn_check_instance(registry.get(name))
    declared = expected_failed_checks(est)
    assert all(len(reason) > 60 for reason in declared.values())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        results = check_estimator(est, on_fail=None)
    failed = {r["check_name"] for r in results if r["status"] == "failed"}
    assert failed == set(declared), (
        f"failing but not declared: {sorted(failed - set(declared))}; "
        f"declared but passing: {sorted(set(declared) - failed)}"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_estimator(est, expected_failed_checks=declared)


def test_every_reason_names_why():
    for name, reason in REASONS.items():
        assert name.startswith("check_") and reason.startswith("not applicable")
