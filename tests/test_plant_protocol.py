"""The plant protocol: every plant says what it knows of itself, and any plant runs in a study."""

from __future__ import annotations

import textwrap

import numpy as np
import pytest
import scipy.signal

from plants import DualTable, NonlinearDualTable, SpecimenParameters, coupled_pair, paper_datasets
from sysid import IOData, experiments, lti, registry
from sysid.plant import Plant
from sysid.report import compute_report
from sysid.report.conditions import EXACT_DB
from sysid.study import load_config, run_study


def test_every_plant_of_the_toolkit_follows_the_protocol():
    for name in ("linear", "nonlinear", "coupled_pair"):
        plant = registry.create_plant(name)
        assert isinstance(plant, Plant)
        assert len(plant.input_names) == 2 and plant.describe()
        ref = plant.reference_model()
        assert ref is not None and ref.plant.is_linear
        assert (ref.name, ref.exact) == (
            ("true model", True) if plant.is_linear else ("linearised plant", False)
        )


def test_the_synthetic_system_knows_its_frequency_response_exactly():
    system = coupled_pair()
    freqs = np.array([0.5, 4.0, 20.0])
    np.testing.assert_array_equal(
        system.true_frequency_response(freqs, system.dt),
        lti.frequency_response(system.A, system.B, freqs, system.dt),
    )
    with pytest.raises(ValueError, match=r"defined at dt = 0.01 s; got dt = 0.02 s"):
        system.simulate(np.zeros((10, 2)), 0.02)
    u = np.random.default_rng(0).standard_normal((50, 2))
    assert system.simulate(u, 0.01) == system.simulate(u)  # dt may be given or left out


def test_the_dual_tables_answer_through_the_protocol():
    linear = DualTable()
    freqs = np.array([1.0, 8.0])
    np.testing.assert_array_equal(
        linear.true_frequency_response(freqs, 0.01), linear.recorded_frequency_response(freqs, 0.01)
    )
    nonlinear = NonlinearDualTable()
    assert nonlinear.true_frequency_response(freqs, 0.01) is None and not nonlinear.is_linear
    assert nonlinear.linearization() is nonlinear.linear
    assert nonlinear.linearization().describe() == linear.describe()


def test_plants_are_made_from_plain_data_by_the_registry():
    plant = registry.create_plant("linear", specimen={"M_s": 3000.0})
    assert plant.describe() == DualTable(specimen=SpecimenParameters(M_s=3000.0)).describe()
    nested = registry.create_plant("linear", table={"valve": {"zeta": 0.6}})
    assert nested.table1.valve.zeta == 0.6 and nested.table2.valve.zeta == 0.6
    assert registry.create_plant("nonlinear", clip=True).clip
    with pytest.raises(TypeError, match=r"plant 'linear' has no options \['clip'\]; valid"):
        registry.create_plant("linear", clip=True)
    with pytest.raises(TypeError, match=r"specimen: unknown parameters \['mass'\]"):
        registry.create_plant("linear", specimen={"mass": 3.0})
    with pytest.raises(ValueError, match=r"table: TableParameters.M_t must be positive"):
        registry.create_plant("linear", table={"M_t": -1.0})
    with pytest.raises(ValueError, match=r"unknown plant 'quantum'; available: \['coupled_pair'"):
        registry.create_plant("quantum")


def test_the_paper_datasets_are_the_framework_experiments_on_the_dual_table():
    """Moving the experiments into sysid changed no number."""
    ours = paper_datasets(include=["kobe"], snr_db=30.0, seed=3)["kobe"]
    plant = DualTable()
    cfg = experiments.DatasetConfig(snr_db=30.0, seed=3)
    framework = experiments.wave_datasets(plant, cfg, include=["kobe"])["kobe"]
    for a, b in zip(ours, framework, strict=True):
        np.testing.assert_array_equal(a.u, b.u)
        np.testing.assert_array_equal(a.y, b.y)


class Resonators(Plant):
    """A user's plant: each table a second-order resonator, written with scipy, not the toolkit.

    ``y_i = g (q⁻¹ + 0.5 q⁻²) / (1 - 1.5 q⁻¹ + 0.7 q⁻²) u_i``: an exact ARX(2,2,1).
    """

    input_names = ("ref1", "ref2")
    output_names = ("acc1", "acc2")
    num = (0.0, 1.0, 0.5)
    den = (1.0, -1.5, 0.7)

    def __init__(self, gain: float = 1.0) -> None:
        self.gain = gain

    @property
    def is_linear(self) -> bool:
        return True

    def simulate(self, u, dt):
        u = np.asarray(u, dtype=float)
        y = self.gain * scipy.signal.lfilter(self.num, self.den, u, axis=0)
        return IOData(u=u, y=y, dt=dt, input_names=self.input_names, output_names=self.output_names)

    def describe(self):
        return {"plant": "two resonators", "gain": self.gain}

    def true_frequency_response(self, freqs_hz, dt):
        _, h = scipy.signal.freqz(self.num, self.den, worN=np.asarray(freqs_hz), fs=1.0 / dt)
        return self.gain * h[:, None, None] * np.eye(2)[None]


def test_the_experiments_run_on_any_plant():
    plant = Resonators(2.0)
    sets = experiments.wave_datasets(plant, include=["elcentro"])
    train, test = sets["elcentro"]
    np.testing.assert_allclose(train.y, plant.simulate(train.u, 0.01).y)  # from rest
    assert train.meta["plant"] == "two resonators" and test.n_samples == 2000
    ident = experiments.identification_experiment(Resonators(), "multisine", duration=5.0)
    assert ident.input_names == ("ref1", "ref2") and ident.meta["kind"] == "multisine"
    with pytest.raises(TypeError, match="plant must follow the plant protocol"):
        experiments.wave_datasets(object())  # type: ignore[arg-type]


STUDY = textwrap.dedent("""
    [study]
    name = "protocol"

    [data]
    dt = 0.02
    waves = ["elcentro", "kobe"]
    modes = ["components"]  # two independent references: the 2x2 plant is identifiable

    [plants.resonators]
    kind = "resonators"
    gain = 0.5

    [plants.pair]
    kind = "coupled_pair"
    dt = 0.02

    [protocols.seed]
    train = "elcentro"

    [estimators.arx]
    type = "arx"
    na = 2
    nb = 2
    nk = 1
""")


def test_a_users_plant_runs_in_a_study_and_its_report(tmp_path, monkeypatch):
    monkeypatch.setattr(registry.PLANTS, "_runtime", {})
    registry.PLANTS.register("resonators", Resonators)
    cfg_path = tmp_path / "protocol.toml"
    cfg_path.write_text(STUDY)
    store = tmp_path / "protocol.sqlite"
    results = run_study(load_config(cfg_path), store, n_jobs=1, progress=False)
    sim = results[(results["mode"] == "simulation") & (results["metric"] == "rmse_db")]
    test = sim[sim["split"] == "test"]
    # both plants are exact ARX(2,2,1) systems (noise-free): ARX recovers them
    assert (test[test["estimator"] == "arx"]["value"] < -150).all()
    assert set(test["estimator"]) == {"identity", "true model", "arx"}
    report = compute_report(store)
    assert report.dt == 0.02 and report.main_plant == "resonators"
    bode = [k for k in report.figures if k.startswith("bode_resonators")]
    assert len(bode) == 1 and report.figures[bode[0]].series == ("arx",)
    freq = report.tables.frequency
    assert freq is not None
    arx = freq[(freq["estimator"] == "arx") & (freq["plant"] == "resonators")]
    assert (arx.filter(regex=r"^G.*\)$").to_numpy() < -100).all()  # every path of the true plant
    truth = freq[(freq["estimator"] == "true model") & (freq["plant"] == "resonators")]
    assert (
        len(truth) == 1 and (truth.filter(regex=r"^G.*\)$").to_numpy() == EXACT_DB).all()
    )  # exact
    # through the whole pipeline, the identified frequency response is the true one
    from sysid import artifacts as art
    from sysid.study import ResultsStore

    with ResultsStore(store) as db:
        by = {(r.spec.plant.name, r.spec.name): r.config_hash for r in db.runs()}
        for plant in ("resonators", "pair"):
            freqs, true = art.read_frequency_response(db.artifacts(by[(plant, "true model")]))
            f2, est = art.read_frequency_response(db.artifacts(by[(plant, "arx")]))
            np.testing.assert_array_equal(freqs, f2)
            assert freqs[-1] == pytest.approx(25.0)  # the grid ends at Nyquist of the stored dt
            np.testing.assert_allclose(est, true, atol=1e-8)
