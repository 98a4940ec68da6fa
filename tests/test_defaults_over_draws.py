"""The estimators' defaults on the dual table, draw by draw: stable, accurate, and honest.

Every draw (seed) of the dual table's identification experiment — the
designed input of the paper study with 1 % sensor noise (40 dB) — on the
idealised and the nonlinear plant: ``N4SID()`` and ``SSEST()`` stable on each
and at -25 dB or better on the test waves (median over waves and tables, then
over draws); ``OE(10, 10, 1)`` either that accurate or warning of the out-of-
band resonances it fitted; the order search at a fraction of the cost of a
visit of every order. A test on one draw is a test of that draw: these run
over six.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import N4SID, OE, SSEST
from estimators import n4sid as n4sid_module
from sysid import registry
from sysid.exceptions import OutOfBandPoleWarning
from sysid.experiments import DatasetConfig, identification_experiment, wave_datasets

IDENT = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}
DRAWS = range(6)
PLANTS = ["linear", "nonlinear"]


@pytest.fixture(scope="module", params=PLANTS)
def table(request):
    """A plant, its draws of the identification experiment and its test waves (40 dB)."""
    plant = registry.create_plant(request.param)
    draws = [identification_experiment(plant, "noise", snr_db=40.0, seed=s, **IDENT)
             for s in DRAWS]  # fmt: skip
    return request.param, draws, wave_datasets(plant, DatasetConfig(snr_db=40.0))


def _test_error(model, tests) -> float:
    """Median over the waves and tables of the test-wave simulation error (dB)."""
    scores = [model.score_table(test)["rmse_db"].to_numpy() for _, test in tests.values()]
    return float(np.median(np.concatenate(scores)))


def _fit(model, data):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit(data)
    return model, caught


def _stable_and_accurate(make, table) -> None:
    name, draws, tests = table
    errors = []
    for seed, train in zip(DRAWS, draws, strict=True):
        model, _ = _fit(make(), train)
        assert model.spectral_radius_ < 1.0, (name, seed, model.spectral_radius_)
        errors.append(_test_error(model, tests))
    assert np.all(np.isfinite(errors)), (name, errors)
    assert np.median(errors) <= -25.0, (name, errors)
    assert max(errors) <= -22.0, (name, errors)  # no draw far off


@pytest.mark.slow
def test_n4sid_defaults_are_stable_and_accurate_on_every_draw(table):
    """Before the regularised shift it diverged on most draws (+100 to +1100 dB)."""
    _stable_and_accurate(N4SID, table)


@pytest.mark.slow
def test_ssest_defaults_are_stable_and_accurate_on_every_draw(table):
    """From N4SID's stable start, with every step keeping A stable."""
    _stable_and_accurate(SSEST, table)


@pytest.mark.slow
def test_oe_at_a_high_order_is_accurate_or_warns_of_its_out_of_band_resonances():
    """OE(10, 10, 1) on the nonlinear table at 40 dB: -20 dB or better, or a warning saying where.

    Both forms, over three draws; when the warning comes, each pole it names
    is lightly damped and above the 15 Hz band of the training input.
    """
    plant = registry.create_plant("nonlinear")
    tests = wave_datasets(plant, DatasetConfig(snr_db=40.0))
    for seed in range(3):
        train = identification_experiment(plant, "noise", snr_db=40.0, seed=seed, **IDENT)
        for denominator in ("per_input", "shared"):
            model, caught = _fit(OE(10, 10, 1, denominator=denominator), train)
            warned = [w for w in caught if issubclass(w.category, OutOfBandPoleWarning)]
            error = _test_error(model, tests)
            assert error <= -20.0 or warned, (seed, denominator, error)
            if warned:
                assert model.out_of_band_poles_
                assert all(p.frequency_hz > 15.0 and p.damping < 0.05
                           for p in model.out_of_band_poles_)  # fmt: skip


def test_the_order_search_costs_a_fraction_of_a_visit_of_every_order(table, monkeypatch):
    """Candidates realised per draw: at most 80 % of the orders (a full search visits all).

    Near a flat plateau of held-out losses the search refines around every
    order within half a dB of the best below its pick; elsewhere it visits
    about 60 %.

    Counted, not timed: each visited order is one held-out realisation from the
    one LQ factorisation and SVD of the estimation part, and the refit is one
    more. The order chosen is the smallest visited within the tolerance of the
    lowest held-out loss.
    """
    name, draws, _ = table
    visits: list[int] = []
    held_out = n4sid_module.N4SID._held_out_loss

    def counted(self, *args, **kwargs):
        visits[-1] += 1
        return held_out(self, *args, **kwargs)

    monkeypatch.setattr(n4sid_module.N4SID, "_held_out_loss", counted)
    for train in draws[:3]:
        visits.append(0)
        model, _ = _fit(N4SID(), train)
        losses = model.validation_losses_["cva"]
        top = losses.size
        assert visits[-1] == np.count_nonzero(~np.isnan(losses)) <= 0.8 * top, (name, visits)
        best = np.nanmin(losses)
        assert losses[model.order_ - 1] <= best + n4sid_module.ORDER_TOLERANCE_DB


@pytest.mark.slow
def test_the_coarse_to_fine_search_picks_what_a_visit_of_every_order_picks(table, monkeypatch):
    """On the first three draws of each plant: the same order as the search with step 1."""
    name, draws, _ = table
    coarse = [N4SID().fit(train).order_ for train in draws[:3]]
    every = n4sid_module.searched_orders
    monkeypatch.setattr(n4sid_module, "searched_orders", lambda loss, top: every(loss, top, step=1))
    full = []
    for train in draws[:3]:
        model = N4SID().fit(train)
        assert not np.isnan(model.validation_losses_["cva"]).any()  # every order visited
        full.append(model.order_)
    assert coarse == full, (name, coarse, full)
