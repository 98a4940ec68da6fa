"""The plugin's own tests: the toolkit's conformance check and each model's limits."""

import numpy as np
import pytest
from sysid_example_plugin import FIR, RidgeARX

from estimators import ARX
from sysid import IOData
from sysid.exceptions import RankDeficientRegressorError
from sysid.testing import check_estimator, conformance_data, parametrize_with_checks


@parametrize_with_checks([RidgeARX(na=2, nb=2, nk=1), FIR(nb=8, nk=1)])
def test_contract_rule_by_rule(estimator, check):
    check(estimator)  # one test per rule of the toolkit's contract, named after it


def test_contract():
    check_estimator(RidgeARX(na=2, nb=2, nk=1))
    check_estimator(FIR(nb=8, nk=1))


def test_alpha_zero_is_least_squares():
    d = conformance_data()
    np.testing.assert_allclose(
        RidgeARX(na=2, nb=2, nk=1, alpha=0.0).fit(d).theta_,
        ARX(na=2, nb=2, nk=1).fit(d).theta_,
        atol=1e-8,
    )


def test_fir_recovers_a_known_impulse_response_exactly():
    rng = np.random.default_rng(0)
    nb, nk, n = 6, 2, 400
    coef = rng.standard_normal((nb, 2, 2))  # B_{nk+i}: 2 outputs x 2 inputs
    u = rng.standard_normal((n, 2))
    y = np.zeros((n, 2))
    for i in range(nb):
        lag = nk + i
        y[lag:] += u[: n - lag] @ coef[i].T
    fir = FIR(nb=nb, nk=nk).fit(IOData(u=u, y=y, dt=0.01))
    np.testing.assert_allclose(fir.coef_, coef, atol=1e-10)
    np.testing.assert_allclose(
        fir.predict(IOData(u=u, y=y, dt=0.01))[nb + nk :], y[nb + nk :], atol=1e-10
    )
    # at 0 Hz the frequency response is the sum of the impulse response
    np.testing.assert_allclose(fir.frequency_response([0.0])[0], coef.sum(axis=0), atol=1e-10)


def test_fir_refuses_inputs_that_are_delayed_copies():
    u1 = np.random.default_rng(1).standard_normal(300)
    u = np.column_stack([u1, np.r_[np.zeros(3), u1[:-3]]])  # input 2 = input 1, 3 samples later
    d = IOData(u=u, y=u @ [[1.0, 0.5], [0.2, 1.0]], dt=0.01)
    FIR(nb=3, nk=1).fit(d)  # lags 1-3 of u1 and 4-6 of u1: independent
    with pytest.raises(RankDeficientRegressorError, match="depend on the others"):
        FIR(nb=4, nk=1).fit(d)
