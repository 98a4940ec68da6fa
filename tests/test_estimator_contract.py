"""The Estimator base class, clone, and the conformance check itself."""

from __future__ import annotations

import numpy as np
import pytest

from estimators import ARX
from sysid import IOData, NotFittedError, clone
from sysid.testing import conformance_data

from .test_conformance import Mean


def test_get_set_params_and_clone():
    est = ARX(na=3, nb=[[1, 2], [2, 1]], structure="diagonal")
    params = est.get_params()
    assert params["na"] == 3 and params["structure"] == "diagonal"
    assert sorted(params) == sorted(ARX._get_param_names())
    assert {"na", "nb", "nk", "solver", "strict", "ridge_alpha", "max_order"} <= set(params)
    twin = clone(est)
    assert twin is not est and twin.get_params() == params
    assert twin.nb is not est.nb  # deep copy of mutable hyperparameters
    assert est.set_params(na=5) is est and est.na == 5
    assert "na=5" in repr(est) and "solver" not in repr(est)


def test_clone_of_fitted_is_unfitted():
    d = conformance_data()
    est = ARX(na=2, nb=2).fit(d)
    with pytest.raises(NotFittedError):
        clone(est).predict(d)
    with pytest.raises(TypeError):
        clone("arx")


def test_score_reports_mode_and_skips_initial_window():
    d = conformance_data()
    est = ARX(na=2, nb=2).fit(d)
    sim = est.score_table(d)
    one = est.score_table(d, horizon=1)
    three = est.score_table(d, horizon=3)
    assert set(sim["mode"]) == {"simulation"}
    assert set(one["mode"]) == {"one-step"}
    assert set(three["mode"]) == {"3-step"}
    assert (sim["n_samples"] == len(d) - est.n_initial_).all()
    assert (one["rmse_db"] < sim["rmse_db"]).all()


def test_varargs_init_is_rejected():
    class Loose(Mean):
        def __init__(self, **kwargs):
            self.kwargs = kwargs

    with pytest.raises(TypeError, match=r"\*args/\*\*kwargs are not allowed"):
        Loose().get_params()


def test_predict_rejects_a_sequence_of_experiments():
    d = conformance_data()
    est = ARX(na=2, nb=2).fit(d)
    with pytest.raises(TypeError, match="takes one IOData"):
        est.predict([d])
    with pytest.raises(TypeError, match="horizon must be None"):
        est.predict(d, horizon=True)
    assert est.predict(d, horizon=np.int64(2)).shape == (len(d), 2)
    with pytest.raises(TypeError):
        est.fit(IOData)
