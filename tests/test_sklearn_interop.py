"""scikit-learn interoperability, tested with scikit-learn itself."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

sklearn = pytest.importorskip("sklearn")
from sklearn.base import clone  # noqa: E402
from sklearn.model_selection import GridSearchCV, cross_validate  # noqa: E402

from estimators.arx import ARX  # noqa: E402
from estimators.order_search import OrderSearch  # noqa: E402
from plants.synthetic import coupled_pair  # noqa: E402
from sysid.model_selection import (  # noqa: E402
    ExperimentSplit,
    ForwardChainingSplit,
    make_scorer,
    time_blocks,
)


@pytest.fixture(scope="module")
def record():
    plant = coupled_pair()
    rng = np.random.default_rng(4)
    u = rng.standard_normal((3000, 2))
    data = plant.simulate(u, plant.dt)
    return data.replace(y=data.y + 0.01 * rng.standard_normal(data.y.shape)), plant


def test_sklearn_clone_and_deep_params():
    est = ARX(na=3)
    copy = clone(est)
    assert copy is not est and copy.get_params() == est.get_params() and copy.na == 3
    search = OrderSearch("arx", orders=(1, 2), params={"nk": 1})
    assert clone(search).get_params(deep=False) == search.get_params(deep=False)
    fitted = ARX(na=2, nb=2).fit(
        coupled_pair().simulate(np.random.default_rng(0).standard_normal((400, 2)))
    )
    assert not hasattr(clone(fitted), "theta_")  # a clone is unfitted


def test_grid_search_over_arx_orders_finds_the_true_order(record):
    data, _plant = record
    blocks = time_blocks(data, 5)
    search = GridSearchCV(
        ARX(nk=1),
        {"na": [1, 2, 3], "nb": [1, 2, 3]},
        cv=ForwardChainingSplit(3),
        scoring=make_scorer("rmse_db"),
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        search.fit(blocks)
    # the known system has na = nb = 2; larger orders fit the noise a little, never better
    # by more than round-off in simulation on held-out later blocks
    best = search.best_params_
    assert (best["na"], best["nb"]) in {(2, 2), (2, 3), (3, 2), (3, 3)}
    results = search.cv_results_
    scores = dict(zip(map(str, results["params"]), results["mean_test_score"], strict=True))
    assert scores[str({"na": 1, "nb": 1})] < search.best_score_ - 3  # a dB-scale difference
    assert isinstance(search.best_estimator_, ARX) and search.best_estimator_.na == best["na"]


def test_forward_chaining_never_tests_before_it_fits():
    folds = list(ForwardChainingSplit(3).split(list(range(6))))
    assert len(folds) == 3
    for train, test in folds:
        assert train.max() < test.min()
        assert set(train) | set(test) <= set(range(6))
    limited = list(ForwardChainingSplit(2, max_train=1).split(list(range(4))))
    assert [(list(a), list(b)) for a, b in limited] == [([1], [2]), ([2], [3])]
    with pytest.raises(ValueError, match=r"needs at least 4 blocks; got 3"):
        list(ForwardChainingSplit(3).split([0, 1, 2]))


def test_leave_one_experiment_out_and_the_scorer(record):
    data, _ = record
    blocks = time_blocks(data, 3)
    res = cross_validate(ARX(na=2, nb=2, nk=1), blocks, cv=ExperimentSplit(),
                         scoring=make_scorer("fit_percent"))  # fmt: skip
    assert res["test_score"].shape == (3,) and np.all(res["test_score"] > 90)
    fitted = ARX(na=2, nb=2, nk=1).fit(blocks[0])
    table = fitted.score_table(blocks[1])
    assert make_scorer("rmse_db")(fitted, [blocks[1]]) == pytest.approx(-table["rmse_db"].mean())
    with pytest.raises(ValueError, match="unknown metric 'r2'"):
        make_scorer("r2")
    with pytest.raises(TypeError, match="cut one record with time_blocks"):
        list(ExperimentSplit().split(data))


def test_time_blocks_are_contiguous_and_whole(record):
    data, _ = record
    blocks = time_blocks(data, 4)
    assert sum(b.n_samples for b in blocks) == data.n_samples
    np.testing.assert_array_equal(np.vstack([b.u for b in blocks]), data.u)
    assert blocks[1].t0 == pytest.approx(data.t0 + blocks[0].n_samples * data.dt)
    with pytest.raises(ValueError, match="n_blocks must be an integer >= 2"):
        time_blocks(data, 1)


def test_fit_refuses_a_separate_y(record):
    data, _ = record
    with pytest.raises(TypeError, match="the outputs are in the IOData; y must be None"):
        ARX().fit(data, data.y)


def test_a_pipeline_with_detrend_in_a_grid_search(record):
    from sklearn.pipeline import Pipeline

    from sysid.model_selection import Detrend

    data, _ = record
    offset = data.replace(y=data.y + 3.0, u=data.u - 1.5)  # an operating point to remove
    blocks = time_blocks(offset, 5)
    pipe = Pipeline([("detrend", Detrend()), ("arx", ARX(nk=1))])
    search = GridSearchCV(pipe, {"arx__na": [1, 2], "arx__nb": [1, 2]},
                          cv=ForwardChainingSplit(3), scoring=make_scorer("rmse_db"))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        search.fit(blocks)
    assert search.best_params_ == {"arx__na": 2, "arx__nb": 2}
    assert clone(pipe).get_params()["arx__na"] == 4  # sklearn's clone of the pipeline
    # the refitted pipeline is exactly ARX on the detrended blocks
    by_hand = ARX(na=2, nb=2, nk=1).fit([b.detrend() for b in blocks])
    np.testing.assert_array_equal(search.best_estimator_[-1].theta_, by_hand.theta_)


def test_score_is_one_number_and_grid_search_needs_no_scorer(record):
    """``score`` is the mean fit % of free-run simulation (higher is better): GridSearchCV's
    default scoring works on a list of experiments, and picks the true order."""
    data, _ = record
    blocks = time_blocks(data, 5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fitted = ARX(na=2, nb=2, nk=1).fit(blocks[:4])
        search = GridSearchCV(ARX(nk=1), {"na": [1, 2], "nb": [1, 2]},
                              cv=ForwardChainingSplit(3)).fit(blocks)  # fmt: skip
    value = fitted.score(blocks[4])
    assert isinstance(value, float)
    assert value == pytest.approx(float(fitted.score_table(blocks[4])["fit_percent"].mean()))
    assert fitted.score(blocks[3:]) == pytest.approx(
        np.mean([fitted.score_table(b)["fit_percent"].to_numpy() for b in blocks[3:]])
    )
    assert search.best_params_ == {"na": 2, "nb": 2}


def test_a_fitted_pipeline_predicts_and_scores_one_experiment(record):
    from sklearn.pipeline import make_pipeline

    from sysid.model_selection import Detrend

    data, _ = record
    offset = data.replace(y=data.y + 3.0, u=data.u - 1.5)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        pipe = make_pipeline(Detrend(), ARX(na=2, nb=2, nk=1)).fit(offset)
    yhat = pipe.predict(offset)
    assert yhat.shape == offset.y.shape
    np.testing.assert_allclose(yhat, pipe[-1].predict(offset.detrend()))
    assert isinstance(pipe.score(offset), float) and pipe.score(offset) > 90.0


def test_score_takes_no_y_and_its_horizon_by_keyword(record):
    data, _ = record
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = ARX(na=2, nb=2, nk=1).fit(data)
    with pytest.raises(TypeError, match="y must be None"):
        model.score(data, 1)  # once the horizon: now refused, never silently ignored
    assert model.score(data, horizon=1) >= model.score(data)  # one-step is the easier


def test_scikit_learns_own_scorers_work_on_arrays_of_inputs_and_outputs(record):
    """X the record [u, y], y the outputs (time in samples): r2 is sklearn's, on the IOData path."""
    from sklearn.metrics import r2_score
    from sklearn.model_selection import TimeSeriesSplit, cross_val_score

    data, _ = record
    u, y = np.asarray(data.u), np.asarray(data.y)
    X = np.column_stack([u, y])
    cv = TimeSeriesSplit(3)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        scores = cross_val_score(ARX(na=2, nb=2, nk=1), X, y, cv=cv, scoring="r2",
                                 error_score="raise")  # fmt: skip
        train, test = list(cv.split(u))[-1]
        by_hand = ARX(na=2, nb=2, nk=1).fit(data.replace(dt=1.0)[train[0] : train[-1] + 1])
    assert np.all(np.isfinite(scores)) and scores.min() > 0.9
    expected = r2_score(y[test], by_hand.predict(data.replace(dt=1.0)[test[0] : test[-1] + 1]))
    assert scores[-1] == pytest.approx(expected, rel=1e-12)  # the IOData path's initial window
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        grid = {"na": [1, 2, 3], "nb": [1, 2, 3]}
        mse = "neg_mean_squared_error"
        search = GridSearchCV(ARX(nk=1), grid, cv=cv, scoring=mse, error_score="raise").fit(X, y)
    results = search.cv_results_
    score = {
        (p["na"], p["nb"]): v
        for p, v in zip(results["params"], results["mean_test_score"], strict=True)
    }
    assert all(np.isfinite(v) for v in score.values())
    # below the true order (na = nb = 2) the squared error is at least twice the truth's
    assert all(v < 2.0 * score[(2, 2)] for (na, nb), v in score.items() if na < 2 or nb < 2)
    with pytest.raises(TypeError, match="a 1-step prediction reads the measured outputs"):
        search.best_estimator_.predict(u, horizon=1)


def test_scikit_learns_own_scorers_on_experiments_without_a_y_are_not_silent(record):
    """IOData blocks hold their outputs, so sklearn's r2 scorer has no y: sklearn says so."""
    data, _ = record
    blocks = time_blocks(data, 5)
    search = GridSearchCV(ARX(nk=1), {"na": [1, 2]}, cv=ForwardChainingSplit(3), scoring="r2")
    with pytest.warns(UserWarning, match="Scoring failed"):
        search.fit(blocks)
    with pytest.raises(TypeError, match="y_true"):
        GridSearchCV(ARX(nk=1), {"na": [1, 2]}, cv=ForwardChainingSplit(3), scoring="r2",
                     error_score="raise").fit(blocks)  # fmt: skip
