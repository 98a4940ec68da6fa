"""The paper's datasets: layout, modes, noise, seeds, cache, stand-ins."""

from __future__ import annotations

import numpy as np
import pytest

import plants.datasets as ds
from plants import PAPER_WAVES, identification_data, paper_datasets
from sysid import metrics
from sysid.data import IOData


@pytest.fixture(scope="module")
def default_sets():
    return paper_datasets()


def test_four_waves_with_the_default_split(default_sets):
    assert list(default_sets) == ["elcentro", "chichi", "kobe", "artificial"]
    for wave, (train, test) in default_sets.items():
        assert (len(train), len(test)) == (2000, 2000)
        assert train.dt == 0.01 and test.t0 == pytest.approx(20.0)
        assert train.input_names == ("ref1", "ref2") and train.output_names == ("acc1", "acc2")
        meta = train.meta
        assert meta["wave"] == wave and meta["config"]["duration"] == 40.0
        assert meta["stands_in_for"] == PAPER_WAVES[wave].stands_in_for
    assert default_sets["chichi"][0].meta["stands_in_for"] == "Wenchuan 2008"
    assert default_sets["kobe"][0].meta["stands_in_for"] == "Taft 1952"


def test_the_tables_track_their_references(default_sets):
    for train, _ in default_sets.values():
        # the hold and the recorder delay y by about 1.3 samples
        assert np.all(metrics.correlation(train.u, train.y) > 0.8)
        assert np.all(metrics.correlation(train.u[:-1], train.y[1:]) > 0.95)


def test_same_seed_same_data_and_seed_matters():
    a = paper_datasets(include=["artificial", "kobe"], snr_db=30.0, seed=4)
    b = paper_datasets(include=["artificial", "kobe"], snr_db=30.0, seed=4)
    c = paper_datasets(include=["artificial", "kobe"], snr_db=30.0, seed=5)
    for w in a:
        assert a[w][0] == b[w][0] and a[w][1] == b[w][1]
        assert not np.array_equal(a[w][0].y, c[w][0].y)
    assert not np.array_equal(a["artificial"][0].u, c["artificial"][0].u)
    np.testing.assert_array_equal(
        a["kobe"][0].u, c["kobe"][0].u
    )  # records do not depend on the seed


def test_excitation_modes():
    same = paper_datasets(mode="same", include=["elcentro"])["elcentro"][0]
    np.testing.assert_array_equal(same.u[:, 0], same.u[:, 1])
    delayed = paper_datasets(mode="delayed", delay=0.05, include=["elcentro"])["elcentro"][0]
    np.testing.assert_allclose(delayed.u[5:, 1], delayed.u[:-5, 0], atol=1e-12)
    comp = paper_datasets(mode="components", include=["elcentro", "artificial"])
    assert comp["elcentro"][0].meta["records"] == ["elcentro-180", "elcentro-270"]
    assert abs(metrics.correlation(comp["elcentro"][0].u[:, 0], comp["elcentro"][0].u[:, 1])) < 0.5
    with pytest.raises(
        ValueError, match=r"mode must be one of \['delayed', 'same', 'components'\]"
    ):
        paper_datasets(mode="opposite")


def test_pga_scaling_and_snr():
    clean = paper_datasets(include=["kobe"], pga=0.2)["kobe"][0]
    assert np.max(np.abs(clean.u)) / 9.80665 <= 0.2 + 1e-12
    noisy = paper_datasets(include=["kobe"], pga=0.2, snr_db=20.0)["kobe"][0]
    full_clean = ds.make_dataset("kobe", ds.DatasetConfig(pga=0.2))
    full_noisy = ds.make_dataset("kobe", ds.DatasetConfig(pga=0.2, snr_db=20.0))
    snr = 10 * np.log10(
        np.mean(full_clean.y**2, axis=0) / np.mean((full_noisy.y - full_clean.y) ** 2, axis=0)
    )
    np.testing.assert_allclose(snr, 20.0, atol=0.3)
    assert noisy.meta["snr_db"] == 20.0


def test_dt_duration_and_split_are_settings():
    d = paper_datasets(dt=0.02, duration=40.0, split=1500, include=["elcentro"])["elcentro"]
    assert d[0].dt == 0.02 and (len(d[0]), len(d[1])) == (1500, 500)


def test_nonlinear_and_damaged_datasets():
    lin = paper_datasets(include=["elcentro"])["elcentro"][1]
    nl = paper_datasets(include=["elcentro"], plant="nonlinear")["elcentro"][1]
    assert nl.meta["plant"] == "nonlinear"
    assert -70 < metrics.rmse_db(lin.y, nl.y).max() < -20
    dmg = paper_datasets(include=["elcentro"], stiffness=[(20.0, 0.7)])["elcentro"]
    intact = paper_datasets(include=["elcentro"])["elcentro"]
    np.testing.assert_array_equal(dmg[0].y, intact[0].y)  # before the drop: identical
    assert not np.allclose(dmg[1].y, intact[1].y)
    assert dmg[1].meta["stiffness_schedule"] == [[20.0, 0.7]]


def test_cache_round_trip_and_corruption(tmp_path, monkeypatch):
    first = paper_datasets(include=["kobe"], cache_dir=tmp_path)
    files = list(tmp_path.glob("kobe-*.npz"))
    assert len(files) == 1
    monkeypatch.setattr(
        ds, "make_dataset", lambda *a, **k: pytest.fail("regenerated despite the cache")
    )
    second = paper_datasets(include=["kobe"], cache_dir=tmp_path)
    assert first["kobe"][0] == second["kobe"][0]
    files[0].write_bytes(b"garbage")
    monkeypatch.undo()
    with pytest.warns(RuntimeWarning, match=r"unreadable .*it is made again"):
        third = paper_datasets(include=["kobe"], cache_dir=tmp_path)
    assert third["kobe"][0] == first["kobe"][0]
    assert IOData.load(files[0]).n_samples == 4000  # the cache file was written again


def test_bad_settings():
    with pytest.raises(ValueError, match=r"unknown wave 'taft': not a paper wave"):
        paper_datasets(include=["taft"])
    with pytest.raises(ValueError, match="dt must be a positive number"):
        paper_datasets(dt=0.0)
    with pytest.raises(ValueError, match="plant must be one of"):
        paper_datasets(plant="quantum")


def test_identification_data():
    for kind in ("noise", "multisine", "prbs"):
        d = identification_data(kind, duration=20.0, amplitude=0.3)
        assert len(d) == 2000 and d.meta["kind"] == kind
        assert np.max(np.abs(d.u)) <= 0.3 * 9.80665 + 1e-9
    with pytest.raises(ValueError, match="kind must be"):
        identification_data("chirp")
