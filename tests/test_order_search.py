"""OrderSearch: orders chosen on a validation slice of the training data, for any estimator."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pandas as pd
import pytest
import scipy.signal

from estimators import ARX, OE
from estimators.order_search import OrderSearch, _ranked_rows
from sysid import IOData, registry
from sysid.exceptions import UnstableModelWarning
from sysid.experiments import identification_experiment
from sysid.model_selection import simulation_loss_db
from sysid.testing import check_estimator

from .conftest import white_inputs


def test_the_true_order_of_a_known_system_is_chosen_and_refitted(system, clean_data):
    search = OrderSearch("arx", orders=[1, 2, 3, 4], order_params=["na", "nb"], params={"nk": 1})
    search.fit(clean_data)
    # noise-free ARX(2,2,1): order 1 cannot fit it, 2 is exact, 3 and 4 buy nothing
    assert search.best_params_ == {"nk": 1, "na": 2, "nb": 2}
    assert search.orders_ == {"na": 2, "nb": 2}
    assert search.search_["chosen"].tolist() == [False, True, False, False]
    assert search.search_.loc[0, "validation_db"] > -60 > search.search_.loc[1, "validation_db"]
    # refitted on all of the data: the true parameters, and the chosen model's predictions
    np.testing.assert_allclose(search.best_estimator_.A_, system.A, atol=1e-9)
    test = system.simulate(white_inputs(500, 9))
    np.testing.assert_array_equal(search.predict(test), search.best_estimator_.predict(test))
    np.testing.assert_array_equal(
        search.predict(test, horizon=1), search.best_estimator_.predict(test, horizon=1)
    )
    assert search.n_initial_ == search.best_estimator_.n_initial_
    assert search.spectral_radius_ == search.best_estimator_.spectral_radius_  # delegated
    assert "chosen: {'nk': 1, 'na': 2, 'nb': 2}" in search.summary()


def test_it_makes_the_same_choice_as_arx_own_automatic_orders(noisy_data):
    """ARX(na='auto') uses the same split and rule: both pick the same orders and model."""
    own = ARX(na="auto", nb="auto", nk=1, max_order=5, validation_fraction=0.25).fit(noisy_data)
    search = OrderSearch(
        "arx", orders=range(1, 6), order_params=["na", "nb"], params={"nk": 1},
        validation_fraction=0.25,
    ).fit(noisy_data)  # fmt: skip
    assert search.orders_ == {"na": own.orders_["na"], "nb": own.orders_["nb"]}
    np.testing.assert_allclose(
        search.search_["validation_db"].to_numpy(), own.order_search_["validation_db"].to_numpy()
    )
    np.testing.assert_array_equal(search.best_estimator_.theta_, own.theta_)


def test_tags_and_artifacts_are_the_searched_estimators():
    search = OrderSearch("oe", orders=[1, 2], order_params=["nb", "nf"])
    tags = search.__sysid_tags__()
    oe = OE(nb=1, nf=1).__sysid_tags__()
    assert tags == dataclasses.replace(oe, order_params=("orders",))  # its own sample counts
    assert tags.error_criterion == "output error" and not tags.uses_measured_outputs


def test_validation_loss_is_the_simulation_error_and_infinite_when_it_diverges(clean_data):
    class Fixed:
        n_initial_ = 2

        def __init__(self, yhat):
            self.yhat = yhat

        def predict(self, data):
            return self.yhat

    y = np.asarray(clean_data.y)
    half = Fixed(0.5 * y)  # error = y / 2: -6.02 dB
    assert simulation_loss_db(half, [clean_data]) == pytest.approx(20 * np.log10(0.5))
    bad = 0.5 * y
    bad[100] = np.inf
    assert simulation_loss_db(Fixed(bad), [clean_data]) == np.inf


def test_every_candidate_failing_raises_naming_the_notes(clean_data):
    search = OrderSearch("arx", orders=[300], order_params=["na", "nb"])
    with pytest.raises(ValueError, match="no candidate of orders \\[300\\]"):
        search.fit(clean_data[:400])


@pytest.mark.parametrize(
    ("params", "match"),
    [
        ({"estimator": "nonsense"}, "registered estimator name"),
        ({"estimator": "order-search"}, "cannot search another OrderSearch"),
        ({"orders": []}, "non-empty list"),
        ({"orders": [2, -1]}, "non-empty list of integers"),
        ({"order_params": ["nq"]}, "not hyperparameters of 'arx'"),
        ({"params": {"na": 3}}, "are searched"),
        ({"validation_fraction": 1.0}, "validation_fraction"),
        ({"parsimony_db": -1.0}, "parsimony_db"),
    ],
)
def test_bad_settings_are_named(params, match, clean_data):
    with pytest.raises(ValueError, match=match):
        OrderSearch(**params).fit(clean_data)


def test_conformance():
    check_estimator(OrderSearch("arx", orders=[1, 2], order_params=["na", "nb"]))


def test_an_unstable_candidate_ranks_below_every_stable_one():
    """The rule on a table: the unstable n = 2 scores best on the slice, the stable n = 4 wins.

    Without a stable candidate the best unstable one is chosen; models without
    poles (stable None) count as stable.
    """
    table = pd.DataFrame(
        {
            "n": [2, 4, 6, 8],
            "validation_db": [-40.0, -30.0, -29.8, -35.0],
            "stable": [False, True, True, False],
        }
    )
    assert _ranked_rows(table, parsimony_db=0.5) == [1, 2, 0, 3]
    assert _ranked_rows(table.assign(stable=False), 0.5)[0] == 0
    assert _ranked_rows(table.assign(stable=None), 0.5)[0] == 0
    mixed = table.astype({"stable": object})
    mixed.loc[0, "stable"] = None  # no poles: as good as stable
    assert _ranked_rows(mixed, 0.5)[0] == 0


def test_the_search_table_says_which_candidates_are_stable_and_the_choice_is_stable():
    """IV4 without its stability safeguard on three draws of the dual table (orders 2-8).

    Its unstable candidates diverge on the validation slice and are marked
    unstable; the chosen one is stable wherever a stable candidate exists.
    """
    plant = registry.create_plant("linear")
    design = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}
    for seed in range(3):
        train = identification_experiment(plant, "noise", snr_db=40.0, seed=seed, **design)
        search = OrderSearch(
            "iv", orders=[2, 4, 6, 8], order_params=["na", "nb"],
            params={"nk": 1, "enforce_stability": False},
        )  # fmt: skip
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            search.fit(train)
        table = search.search_
        assert table["stable"].isin([True, False]).all()
        assert not table.loc[table["stable"] == False, "chosen"].any()  # noqa: E712
        assert table["stable"].any(), seed


class _UnstableOnLongData(ARX):
    """ARX whose poles read unstable (|z| = 1.5) fitted on over 800 samples with na <= top."""

    top = 2

    @property
    def poles_(self):
        if self.na <= self.top and sum(e.n_samples for e in self._fitted_on) > 800:
            return np.array([1.5])
        return super().poles_

    def _fit(self, experiments):
        self._fitted_on = experiments
        super()._fit(experiments)


@pytest.fixture()
def flaky(monkeypatch):
    monkeypatch.setattr(registry.ESTIMATORS, "_runtime", {})
    registry.register("unstable-on-long-data", _UnstableOnLongData)
    rng = np.random.default_rng(4)
    u = rng.standard_normal((1000, 1))
    y = scipy.signal.lfilter([0.0, 1.0, 0.5], [1.0, -1.2, 0.5], u[:, 0])
    return IOData(u=u, y=(y + 0.05 * rng.standard_normal(1000))[:, None], dt=1.0)


def test_a_best_candidate_unstable_on_all_the_data_gives_way_to_the_next_stable_one(flaky):
    """n = 2 wins on the validation slice (750 samples) but reads unstable refitted on 1000."""
    search = OrderSearch("unstable-on-long-data", orders=[2, 4], params={"nk": 1})
    with pytest.warns(UnstableModelWarning, match=r"n = 2 \(\|z\| = 1\.5\) is unstable refitted"):
        search.fit(flaky)
    table = search.search_
    assert table["stable"].tolist() == [True, True]  # on the validation slice
    assert search.orders_ == {"na": 4, "nb": 4} and search.spectral_radius_ < 1.0
    assert table.loc[table["chosen"], "n"].tolist() == [4]
    assert "unstable refitted on all the data" in table.loc[table["n"] == 2, "note"].iloc[0]


def test_when_no_candidate_is_stable_on_all_the_data_the_best_is_kept_and_named(flaky, monkeypatch):
    monkeypatch.setattr(_UnstableOnLongData, "top", 4)
    search = OrderSearch("unstable-on-long-data", orders=[2, 4], params={"nk": 1})
    with pytest.warns(UnstableModelWarning, match="none is stable refitted, so the best, n = 2"):
        search.fit(flaky)
    assert search.orders_ == {"na": 2, "nb": 2} and search.spectral_radius_ == 1.5
