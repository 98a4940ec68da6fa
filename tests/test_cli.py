"""The sysid command line: fit, estimators, reproduce."""

from __future__ import annotations

import subprocess
import sys

import pytest

from sysid import IOData
from sysid.cli import main


@pytest.fixture()
def data_file(tmp_path, noisy_data):
    return str(noisy_data.save(tmp_path / "run.npz"))


def test_fit_prints_summary_and_both_modes(data_file, capsys):
    assert (
        main(
            [
                "fit",
                "--estimator",
                "arx",
                "--data",
                data_file,
                "--na",
                "2",
                "--nb",
                "2",
                "--nk",
                "1",
                "--split",
                "0.5",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "ARX (CAR) model" in out and "-y2(k-2)" in out
    assert "one-step" in out and "simulation" in out
    assert "rmse_db = 20 log10(rms(e)/rms(y))" in out
    assert "Metrics on the last 1500 samples" in out


def test_fit_accepts_matrix_orders_and_csv(tmp_path, noisy_data, capsys):
    path = noisy_data.save(tmp_path / "run.csv")
    assert (
        main(
            [
                "fit",
                "--estimator",
                "arx",
                "--data",
                str(path),
                "--na=[[2,0],[0,2]]",
                "--structure",
                "diagonal",
            ]
        )
        == 0
    )
    assert "diagonal" in capsys.readouterr().out


def test_fit_reports_bad_parameters(data_file, capsys):
    assert main(["fit", "--estimator", "arx", "--data", data_file, "--order", "4"]) == 2
    err = capsys.readouterr().err
    assert "no parameters ['order']" in err and "valid parameters" in err
    assert main(["fit", "--estimator", "nope", "--data", data_file]) == 2
    assert "available" in capsys.readouterr().err
    assert main(["fit", "--estimator", "arx", "--data", data_file + ".missing"]) == 2


def test_foreign_csv_options(tmp_path, capsys):
    import numpy as np

    rng = np.random.default_rng(0)
    u = rng.standard_normal(300)
    y = np.convolve(u, [0.0, 0.5, 0.2])[:300]
    path = tmp_path / "lab.csv"
    lines = ["t_s,ref,acc"] + [
        f"{k * 0.01},{a},{b}" for k, (a, b) in enumerate(zip(u, y, strict=True))
    ]
    path.write_text("\n".join(lines) + "\n")
    assert (
        main(
            [
                "fit",
                "--estimator",
                "arx",
                "--data",
                str(path),
                "--inputs",
                "ref",
                "--outputs",
                "acc",
                "--dt",
                "0.01",
                "--na",
                "1",
                "--nb",
                "2",
            ]
        )
        == 0
    )
    assert "acc" in capsys.readouterr().out
    assert IOData.load(path, inputs=["ref"], outputs=["acc"], dt=0.01).dt == 0.01


def test_estimators_command(capsys):
    assert main(["estimators"]) == 0
    assert "arx" in capsys.readouterr().out


def test_plants_command_lists_each_plants_true_modes(capsys):
    assert main(["plants", "--modes"]) == 0
    out = capsys.readouterr().out.splitlines()
    frame = out[[line.split()[0] for line in out].index("frame") + 1]
    assert frame.count(" Hz, damping ratio ") == 3 and "3.155 Hz" in frame
    pair = out[[line.split()[0] for line in out].index("coupled_pair") + 1]
    assert "not known to this plant" in pair


def test_plants_command_and_simulating_any_registered_plant(capsys, tmp_path):
    assert main(["plants"]) == 0
    listed = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert set(listed) == {"coupled_pair", "linear", "nonlinear", "realistic", "frame",
                           "frame-realistic", "frame-nonlinear", "open-loop"}  # fmt: skip
    assert "plants.dual_table:DualTable.from_config(table, table2, specimen" in listed["linear"]
    out = tmp_path / "pair.npz"
    args = ["simulate", "--wave", "kobe", "--plant", "coupled_pair", "--out", str(out)]
    assert main(args) == 0
    data = IOData.load(out)
    assert data.output_names == ("y1", "y2") and data.meta["plant_kind"] == "coupled_pair"
    assert main(["simulate", "--wave", "kobe", "--plant", "linear", "--clip", "--out", str(out)])
    assert "plant 'linear' has no options ['clip']" in capsys.readouterr().err


@pytest.mark.slow
def test_console_script_is_installed():
    out = subprocess.run(
        [sys.executable, "-m", "sysid.cli", "--version"], capture_output=True, text=True, check=True
    )
    assert "shaketable-sysid" in out.stdout


def test_waves_list_and_show(tmp_path, capsys):
    assert main(["waves", "list"]) == 0
    out = capsys.readouterr().out
    assert "chichi-tcu045-n" in out and "0.512" in out and "stands in for" in out
    plot = tmp_path / "spec.png"
    assert main(["waves", "show", "elcentro-180", "--plot", str(plot)]) == 0
    out = capsys.readouterr().out
    assert "dt=0.01 s" in out and "pga=0.2808 g" in out and plot.stat().st_size > 1000
    assert main(["waves", "show", "taft"]) == 2
    assert "unknown wave 'taft': not a paper wave" in capsys.readouterr().err


def test_simulate_writes_a_dataset(tmp_path, capsys):
    out = tmp_path / "kobe.npz"
    assert main(["simulate", "--wave", "kobe", "--plant", "linear", "--out", str(out)]) == 0
    d = IOData.load(out)
    assert len(d) == 4000 and d.meta["stands_in_for"] == "Taft 1952"
    assert "stand-in for Taft 1952" in capsys.readouterr().out
    assert (
        main(
            [
                "simulate",
                "--wave",
                "kobe",
                "--plant",
                "nonlinear",
                "--pga",
                "2.0",
                "--out",
                str(tmp_path / "x.npz"),
            ]
        )
        == 2
    )
    assert "left its stroke" in capsys.readouterr().err
    assert not (tmp_path / "x.npz").exists()


def test_fit_shows_the_lstm_training_and_validation_loss(data_file, capsys):
    """`sysid fit --estimator lstm` shows every epoch's loss; with a split, the validation loss."""
    pytest.importorskip("torch")
    args = ["fit", "--estimator", "lstm", "--data", data_file, "--epochs", "3", "--window", "40",
            "--stride", "40", "--hidden_size", "3", "--init_window", "2"]  # fmt: skip
    assert main([*args, "--validation_fraction", "0.3"]) == 0
    err = capsys.readouterr().err
    assert "LSTM" in err and "train=" in err and "val=" in err
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "train=" in err and "val=" not in err


def test_simulate_says_when_the_tables_band_changes_the_pga(tmp_path, capsys):
    """A record with energy above the table's low-pass: its PGA at the table is said, and how to
    keep the whole band."""
    import numpy as np

    t = np.arange(0, 40, 0.005)
    acc = 0.5 * np.sin(2 * np.pi * 1.0 * t) + 0.7 * np.sin(2 * np.pi * 35.0 * t)
    record = tmp_path / "sharp.csv"
    rows = "\n".join(f"{a:.3f},{b:.6f}" for a, b in zip(t, acc, strict=True))
    record.write_text("time,acc (g)\n" + rows)
    out = tmp_path / "d.npz"
    assert main(["simulate", "--wave", str(record), "--out", str(out), "--duration", "20",
                 "--mode", "same"]) == 0  # fmt: skip
    text = capsys.readouterr().out
    assert "note: the record's PGA over this window is 1.1" in text and "--no-band-limit" in text
    assert main(["simulate", "--wave", str(record), "--out", str(out), "--duration", "20",
                 "--mode", "same", "--no-band-limit"]) == 0  # fmt: skip
    assert "note:" not in capsys.readouterr().out
