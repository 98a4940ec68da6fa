"""A study and its report for any registered plant: one input and one output, or three outputs.

The framework names no plant, wave or table: plants registered here, with
channel counts the dual table does not have, run through the whole pipeline
— configuration, datasets, fits, store, report — and the page speaks of their
own channels and paths.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import scipy.signal

from sysid import registry
from sysid.data import IOData
from sysid.plant import Plant
from sysid.report import compute_report, write_report
from sysid.study import load_config, run_study
from tests.report_pages import read_report


class ARXPlant(Plant):
    """A known noise-free ARX system: y_i = B_ij(q)/A_i(q) u_j, one denominator per output."""

    def __init__(self, den: list[list[float]], num: list[list[list[float]]]) -> None:
        self.den, self.num = den, num
        self.input_names = tuple(f"drive{j + 1}" for j in range(len(num[0])))
        self.output_names = tuple(f"sensor{i + 1}" for i in range(len(num)))

    @property
    def is_linear(self) -> bool:
        return True

    def simulate(self, u, dt):
        u = np.atleast_2d(np.asarray(u, dtype=float).T).T
        y = np.column_stack([
            sum(scipy.signal.lfilter(b, a, u[:, j]) for j, b in enumerate(row))
            for a, row in zip(self.den, self.num, strict=True)
        ])  # fmt: skip
        units = {n: "V" for n in self.output_names}
        return IOData(u=u, y=y, dt=dt, input_names=self.input_names,
                      output_names=self.output_names, units=units)  # fmt: skip

    def describe(self):
        return {"plant": "known ARX", "den": self.den, "num": self.num}

    def true_frequency_response(self, freqs_hz, dt):
        z = np.exp(1j * 2 * np.pi * np.asarray(freqs_hz) * dt)
        G = np.empty((z.size, len(self.num), len(self.num[0])), dtype=complex)
        for i, (a, row) in enumerate(zip(self.den, self.num, strict=True)):
            for j, b in enumerate(row):
                G[:, i, j] = np.polyval(b[::-1], 1 / z) / np.polyval(a[::-1], 1 / z)
        return G


A1 = [1.0, -1.5, 0.7]
A2 = [1.0, -1.2, 0.5]
A3 = [1.0, -0.9, 0.3]


def single() -> ARXPlant:
    return ARXPlant([A1], [[[0.0, 0.4, 0.2]]])


def three_outputs() -> ARXPlant:
    return ARXPlant(
        [A1, A2, A3],
        [[[0.0, 0.5, 0.1], [0.0, 0.1, 0.0]],
         [[0.0, 0.0, 0.2], [0.0, 0.6, 0.1]],
         [[0.0, 0.3, 0.0], [0.0, 0.3, 0.2]]],
    )  # fmt: skip


STUDY = """
[study]
name = "{name}"

[data]
waves = ["elcentro"]
modes = ["components"]
duration = 16.0
snr_db = ["none", 40]

[plants.known]
kind = "{kind}"

[protocols.wave]
train = "elcentro"

[estimators.arx]
type = "arx"
na = 2
nb = 3
nk = 0

[estimators.rls]
type = "rls"
na = 2
nb = 3
nk = 0
history = true

[tests.as-trained]
[tests.designed]
input = "multisine"
duration = 4.0
"""


@pytest.fixture()
def plants(monkeypatch):
    monkeypatch.setattr(registry.PLANTS, "_runtime", {})
    registry.PLANTS.register("single", single)
    registry.PLANTS.register("three", three_outputs)


@pytest.mark.parametrize(
    ("kind", "outputs", "inputs"),
    [
        pytest.param("single", ["sensor1"], ["drive1"], marks=pytest.mark.slow),
        pytest.param(
            "three", ["sensor1", "sensor2", "sensor3"], ["drive1", "drive2"], marks=pytest.mark.slow
        ),
    ],
)
def test_a_study_and_its_report_for_a_plant_of_other_channel_counts(
    tmp_path, plants, kind, outputs, inputs
):
    path = tmp_path / f"{kind}.toml"
    path.write_text(STUDY.format(name=kind, kind=kind))
    store = tmp_path / f"{kind}.sqlite"
    results = run_study(load_config(path), store, progress=False)
    assert set(results["table"]) == set(outputs)
    sim = results[(results["mode"] == "simulation") & (results["metric"] == "rmse_db")
                  & (results["split"] == "test") & (results["snr_db"].isna())]  # fmt: skip
    assert (sim[sim["estimator"] == "arx"]["value"] < -150).all()  # the exact system, found
    # the identity ŷ = u exists only where there are as many outputs as inputs
    assert ("identity" in set(results["estimator"])) == (len(outputs) == len(inputs))

    paths = write_report(store, tmp_path / "out")
    names = {p.name for p in paths}
    assert f"{kind}.md" in names and f"{kind}_table.csv" in names
    assert any(n.startswith(f"{kind}_bode_known_") for n in names)
    assert f"{kind}_elcentro_overlay.png" in names  # the measured data, from the reference run
    page = read_report(tmp_path / "out", kind)
    for o in outputs:
        for j, u in enumerate(inputs):
            assert f"G{outputs.index(o) + 1}{j + 1} ({o}←{u})" in page
    every = (
        "the path" if len(outputs) * len(inputs) == 1 else f"all {len(outputs) * len(inputs)} paths"
    )
    assert f"models have {every} within" in page
    assert "table 2" not in page and "acc1" not in page and "ref1" not in page
    report = compute_report(store)
    freq = report.tables.frequency
    assert freq is not None
    arx = freq[(freq["estimator"] == "arx") & (freq["noise"] == "none")]
    assert (arx.filter(regex=r"^G.*\)$").to_numpy() < -100).all()  # every path of the true plant
    table = pd.read_csv(tmp_path / "out" / f"{kind}_table.csv")
    assert set(table["table"]) == set(outputs)


@pytest.mark.slow
def test_a_study_with_only_noisy_levels_is_reported_at_its_lowest_noise(tmp_path, mini_study):
    path = mini_study("noisy", replace=[("duration = 10.0", "duration = 10.0\nsnr_db = [40, 30]")])
    store = tmp_path / "noisy.sqlite"
    run_study(load_config(path), store, progress=False)
    report = compute_report(store)
    assert report.main_snr == 40.0 and report.featured == ("arx",)
    assert set(report.tables.relation["estimator"]) >= {"arx", "identity"}  # at 40 dB
    paths = write_report(store, tmp_path / "out")
    page = read_report(tmp_path / "out", "noisy")
    assert "Training at 40 dB SNR, the study's lowest noise." in page
    assert (tmp_path / "out" / "figures" / "noisy_elcentro_overlay.png") in paths
    caption = (tmp_path / "out" / "noisy_table.md").read_text().splitlines()[0]
    assert caption.endswith("RMSE dB abs = 20 log10(rms(e)), y in m/s^2.")


@pytest.mark.slow
def test_a_study_rerun_after_a_config_edit_is_reported_from_its_current_runs(
    tmp_path, mini_study, capsys
):
    """The store holds both configurations' runs: from the store alone, the latest plan's runs
    (the earlier one's counted at the top); with ``--config``, that configuration's runs."""
    from sysid.cli import main

    store, out = tmp_path / "mini.sqlite", tmp_path / "out"
    first = tmp_path / "first" / "mini.toml"  # kept: the fixture rewrites mini.toml
    first.parent.mkdir()
    first.write_text(mini_study().read_text())
    run_study(load_config(first), store, progress=False)
    edited = mini_study(replace=[("na = 2", "na = 3")])
    run_study(load_config(edited), store, progress=False)
    assert main(["report", str(store), "--out", str(out)]) == 0
    page = read_report(out, "mini")
    assert "| linear | seed | none | na=3 nb=2 nk=1 |" in page and "na=2 nb=2" not in page
    assert "also holds 1 runs of earlier configurations" in page
    assert main(["report", str(store), "--out", str(out), "--config", str(first)]) == 0
    assert "| linear | seed | none | na=2 nb=2 nk=1 |" in read_report(out, "mini")
    assert main(["report", str(store), "--out", str(out), "--config", str(edited)]) == 0
    table = pd.read_csv(out / "mini_table.csv")
    assert set(table["estimator"]) >= {"arx", "identity"}
    assert "| linear | seed | none | na=3 nb=2 nk=1 |" in read_report(out, "mini")
    # a configuration whose runs are not all in the store is not reported half
    grown = mini_study(extra='[estimators.arx4]\ntype = "arx"\nna = 4\nnb = 4\n')
    assert main(["report", str(store), "--out", str(tmp_path / "o2"), "--config", str(grown)]) == 2
    assert "holds 3 of the 4 runs asked for" in capsys.readouterr().err


@pytest.mark.slow
def test_a_registered_study_part_reports_a_store_with_its_sections(tmp_path, mini_study, capsys):
    from sysid.cli import main

    path = mini_study("mine")
    store = tmp_path / "mine.sqlite"
    run_study(load_config(path), store, progress=False)
    out = tmp_path / "out"
    assert main(["report", str(store), "--out", str(out), "--part", "paper"]) == 0
    assert "Study `mine`" in (out / "paper_reproduction.md").read_text()  # the store's only one
    assert main(["report", str(store), "--out", str(out), "--part", "paper", "--study", "x"]) == 2
    assert "holds no study 'x'" in capsys.readouterr().err
    assert (
        main(["report", str(store), "--out", str(out), "--part", "paper", "--study", "mine"]) == 0
    )
    page = read_report(out, "paper_reproduction")  # the part's name and its section
    assert "## The seed's Supplementary Table 2, side by side" in page
    assert (out / "paper_reproduction_seed_table_arx.csv").is_file()
    assert main(["report", str(store), "--out", str(out), "--part", "plant"]) == 2
    assert "is a scenario report, not a study's" in capsys.readouterr().err
