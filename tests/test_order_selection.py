"""Order selection (arxstruc/selstruc) and delay estimation (delayest)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import estimate_delay, select_order
from plants import KnownARXSystem
from sysid.exceptions import (
    IdentifiabilityWarning,
    RankDeficientWarning,
)

from .conftest import white_inputs


def test_bic_and_validation_find_the_true_orders(noisy_data, noisy_validation):
    sel = select_order(noisy_data, na=range(1, 4), nb=range(1, 4), nk=range(0, 3), criterion="bic")
    assert sel.best == {"na": 2, "nb": 2, "nk": 1}
    assert len(sel.table) == 27
    assert sel.best_estimator.na == 2
    val = select_order(
        noisy_data,
        na=[1, 2, 3],
        nb=[2],
        nk=[1],
        criterion="validation",
        validation=noisy_validation,
    )
    v = val.table.set_index("na")["validation"]
    assert val.best["na"] >= 2  # never the under-fitted model
    assert v[1] > 1.5 * v[2] and v[3] == pytest.approx(v[2], rel=0.01)


def test_candidates_share_rows_and_loss_falls_with_size(noisy_data):
    sel = select_order(noisy_data, na=[1, 2, 3], nb=[2], nk=[1], criterion="loss")
    losses = sel.table.sort_values("na")["loss"].to_numpy()
    assert np.all(np.diff(losses) <= 0)  # nested models on the same rows
    assert sel.best["na"] == 3


def test_rank_deficient_candidates_are_fitted_and_noted(system):
    u = white_inputs(800, 3)[:, :1]
    d = system.simulate(np.hstack([u, u]), noise_std=0.01, seed=1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sel = select_order(d, na=[1, 2], nb=[1, 2], nk=[1])
    assert sel.table["note"].str.contains("rank-deficient").all()
    assert sel.table["note"].str.contains("unidentifiable inputs").all()
    assert {w.category for w in caught} >= {IdentifiabilityWarning, RankDeficientWarning}
    # strict=True keeps the old refusal: no candidate can be fitted
    with pytest.raises(ValueError, match=r"no candidate order could be fitted.*rank-deficient"):
        select_order(d, na=[1, 2], nb=[1, 2], nk=[1], strict=True)


def test_ill_conditioned_candidates_are_noted_once_not_warned_per_candidate(system):
    u = white_inputs(800, 3)[:, :1]
    rng = np.random.default_rng(4)
    d = system.simulate(np.hstack([u, u + 1e-9 * rng.standard_normal(u.shape)]), seed=1)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sel = select_order(d, na=[1, 2], nb=[1, 2], nk=[1], criterion="bic")
    notes = sel.table["note"]
    assert notes.str.startswith("ill-conditioned (condition number").all()
    assert notes.str.contains("unidentifiable inputs").all()  # u2 is u1 to 1e-9
    # the grid stays quiet; only the refit of the chosen order warns, once per finding
    assert sorted(w.category.__name__ for w in caught) == [
        "IdentifiabilityWarning",
        "IllConditionedWarning",
    ]


def test_bad_arguments(noisy_data):
    with pytest.raises(ValueError, match="criterion must be one of"):
        select_order(noisy_data, criterion="r2")
    with pytest.raises(ValueError, match="needs validation"):
        select_order(noisy_data, criterion="validation")
    with pytest.raises(ValueError, match="na must hold non-negative integers"):
        select_order(noisy_data, na=[-1, 2])


def test_estimate_delay_per_pair():
    A = np.zeros((2, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-0.7, 0.0], [0.0, -0.5]]
    B = np.zeros((6, 2, 2))
    B[1, 0, 0] = 1.0  # u1 -> y1 after 1 sample
    B[4, 0, 1] = 0.8  # u2 -> y1 after 4
    B[3, 1, 0] = 0.6  # u1 -> y2 after 3
    B[5, 1, 1] = 1.2  # u2 -> y2 after 5
    d = KnownARXSystem(A=A, B=B, dt=0.01).simulate(white_inputs(3000, 9), noise_std=0.01, seed=2)
    delays = estimate_delay(d, na=1, nb=1, nk=range(0, 8))
    assert delays.loc["y1", "u1"] == 1 and delays.loc["y1", "u2"] == 4
    assert delays.loc["y2", "u1"] == 3 and delays.loc["y2", "u2"] == 5
