"""A user's own records, from file to a study's report, with the public API and the CLI.

The tests write the files themselves (none ships with the package): a PEER
AT2 record, a CSV in cm/s², and a text file with plain header lines, all
made from a shipped record so that the datasets they give can be compared
with the paper datasets made from that record — the same code.
"""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import numpy as np
import pytest

from plants import StrokeLimitError, paper_datasets, record_datasets
from sysid import waves
from sysid.cli import main
from sysid.report import write_report
from sysid.study import ConfigError, load_config, run_study
from tests.report_pages import read_report

KOBE = "kobe-nis000"  # the first component of the paper's "kobe" wave


def _g_values() -> tuple[np.ndarray, float]:
    g = waves.load(KOBE)
    return g.acc / waves.G, g.dt


def write_at2(path: Path, acc_g: np.ndarray, dt: float) -> Path:
    lines = [
        "PEER NGA STRONG MOTION DATABASE RECORD",
        "Kobe 1995, Nishi-Akashi, 000 (written by the test)",
        "ACCELERATION TIME SERIES IN UNITS OF G",
        f"NPTS= {acc_g.size:6d}, DT= {dt:.4f} SEC",
    ]
    for i in range(0, acc_g.size, 5):
        lines.append("".join(f"{v:16.8E}" for v in acc_g[i : i + 5]))
    path.write_text("\n".join(lines) + "\n")
    return path


def write_csv_cm(path: Path, acc_g: np.ndarray, dt: float) -> Path:
    t = np.arange(acc_g.size) * dt
    cm = (acc_g * waves.G * 100).tolist()
    rows = "\n".join(f"{ti:.4f},{a!r}" for ti, a in zip(t, cm, strict=True))
    path.write_text(f"time (s),acceleration (cm/s^2)\n{rows}\n")
    return path


def write_plain_text(path: Path, acc_g: np.ndarray, dt: float) -> Path:
    t = np.arange(acc_g.size) * dt
    rows = "\n".join(f"{ti:.4f}  {a!r}" for ti, a in zip(t, acc_g.tolist(), strict=False))
    path.write_text(
        "Kobe 1995 Nishi-Akashi, component 000\nwritten by the test suite\n"
        f"baseline not corrected\nTime[s]  Accel[g]\n{rows}\n"
    )
    return path


def write_record_files(folder: Path) -> dict[str, Path]:
    """The three record files of Kobe NIS000 (the ``record_files`` fixture of conftest)."""
    acc_g, dt = _g_values()
    return {
        "at2": write_at2(folder / "kobe_own.AT2", acc_g, dt),
        "csv": write_csv_cm(folder / "kobe_cm.csv", acc_g, dt),
        "txt": write_plain_text(folder / "kobe_plain.txt", acc_g, dt),
    }


@pytest.mark.parametrize("kind", ["at2", "csv", "txt"])
def test_every_file_reads_back_the_record(record_files, kind):
    g = waves.read(record_files[kind])
    ref = waves.load(KOBE)
    assert g.dt == pytest.approx(ref.dt)
    # AT2 keeps 9 significant digits; the CSV/text round-trip is exact up to the unit factor
    np.testing.assert_allclose(g.acc, ref.acc, rtol=1e-7, atol=1e-9 * ref.pga)


def test_record_datasets_is_the_code_of_the_paper_datasets(record_files):
    paper = paper_datasets(include=["kobe"])["kobe"]
    for source in (KOBE, waves.load(KOBE), waves.read(record_files["csv"])):
        train, test = record_datasets(source)
        np.testing.assert_allclose(train.u, paper[0].u, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(test.y, paper[1].y, rtol=1e-9, atol=1e-12)
    train, _ = record_datasets(record_files["csv"], mode="same", snr_db=30, seed=3)
    assert train.meta["wave"] == "kobe_cm" and train.meta["snr_db"] == 30
    np.testing.assert_array_equal(train.u[:, 0], train.u[:, 1])


def test_an_array_with_dt_and_a_second_component(record_files):
    acc_g, dt = _g_values()
    with pytest.raises(ValueError, match=r"has 1 component\(s\); 'components' mode for 2 inputs"):
        record_datasets(record_files["at2"], mode="components")
    train, _ = record_datasets(
        acc_g, record_dt=dt, units="g", name="mine", second=record_files["at2"], mode="components"
    )
    assert train.meta["wave"] == "mine" and train.meta["records"] == ["mine", "kobe_own"]
    with pytest.raises(ValueError, match=r"wave name 'my wave' is not allowed"):
        record_datasets(acc_g, record_dt=dt, units="g", name="my wave")


def test_a_record_too_strong_for_the_stroke_says_what_scale_fits():
    with pytest.raises(StrokeLimitError) as info:
        record_datasets(KOBE, plant="nonlinear", pga=2.5)
    message = str(info.value)
    m = re.search(r"scaled by at most about ([0-9.]+), to a PGA of ([0-9.]+) g", message)
    assert m, message
    assert float(m.group(2)) == pytest.approx(2.5 * float(m.group(1)), rel=0.01)


@pytest.mark.slow
def test_the_advised_scale_fits_and_a_larger_one_does_not():
    with pytest.raises(StrokeLimitError) as info:
        record_datasets(KOBE, plant="nonlinear", pga=2.5)
    fits = float(re.search(r"to a PGA of ([0-9.]+) g", str(info.value)).group(1))
    record_datasets(KOBE, plant="nonlinear", pga=fits)  # no error
    with pytest.raises(StrokeLimitError):
        record_datasets(KOBE, plant="nonlinear", pga=1.3 * fits)


STUDY = """
[study]
name = "own"

[records.at2]
file = "kobe_own.AT2"

[records.cm]
file = "kobe_cm.csv"

[records.plain]
file = "kobe_plain.txt"

[data]
waves = ["at2", "cm", "plain"]
duration = 20.0

[plants.linear]
kind = "linear"

[protocols.seed]
train = "at2"

[estimators.arx]
type = "arx"
na = 4
nb = 4
nk = 1
"""


def _config(record_files, text=STUDY):
    path = record_files["at2"].parent / "own.toml"
    path.write_text(textwrap.dedent(text))
    return path


@pytest.mark.slow
def test_study_from_files_to_a_report_with_the_public_api(record_files, tmp_path):
    cfg = load_config(_config(record_files))
    df = run_study(cfg, tmp_path / "own.sqlite", progress=False)
    assert set(df["wave"]) == {"at2", "cm", "plain", "train"}  # train: the training half
    # the three files hold one record: the three waves score the same
    arx = df[
        (df.estimator == "arx")
        & (df.metric == "rmse_db")
        & (df["mode"] == "simulation")
        & (df.wave != "train")
    ]
    spread = arx.groupby(["table", "target"])["value"].agg(lambda v: v.max() - v.min())
    assert float(spread.max()) < 1e-3
    paths = write_report(tmp_path / "own.sqlite", tmp_path / "reports")
    page = read_report(tmp_path / "reports", "own")
    assert tmp_path / "reports" / "own.md" in paths
    assert "waves: at2, cm, plain" in page
    # the page names each record's file, and carries none of the paper's boilerplate
    assert "* record `at2`: file `kobe_own.AT2` (units as the file states them" in page
    assert "* record `cm`: file `kobe_cm.csv`" in page
    assert "stand-in" not in page and "Supplementary Table 2" not in page


def test_study_record_errors_name_the_key(record_files):
    bad = STUDY.replace('file = "kobe_plain.txt"', 'file = "nope.txt"')
    with pytest.raises(ConfigError, match=r"\[records.plain\] no such record file"):
        load_config(_config(record_files, bad))
    bad = STUDY.replace("[records.cm]", "[records.elcentro]").replace('"cm"', '"elcentro"')
    with pytest.raises(ConfigError, match=r"'elcentro' is a built-in wave's name"):
        load_config(_config(record_files, bad))
    bad = STUDY.replace('name = "own"', 'name = "../../tmp/x"')
    with pytest.raises(ConfigError, match=r"study name '../../tmp/x' is not allowed"):
        load_config(_config(record_files, bad))


@pytest.mark.slow
def test_study_from_files_to_a_report_with_the_cli(record_files, tmp_path, capsys):
    config = _config(record_files)
    store = tmp_path / "cli.sqlite"
    assert main(["study", "run", str(config), "--store", str(store), "--no-progress"]) == 0
    assert main(["report", str(store), "--out", str(tmp_path / "out"), "--format", "svg"]) == 0
    page = read_report(tmp_path / "out", "own")
    svgs = sorted((tmp_path / "out" / "figures").glob("own_*.svg"))
    assert svgs and all(f"figures/{p.name}" in page for p in svgs)
    assert svgs[0].read_bytes().startswith(b"<?xml")


@pytest.mark.parametrize("kind", ["at2", "csv", "txt"])
def test_simulate_and_show_take_record_files(record_files, tmp_path, capsys, kind):
    out = tmp_path / f"{kind}.npz"
    code = main(
        ["simulate", "--wave", str(record_files[kind]), "--plant", "linear", "--out", str(out)]
    )
    assert code == 0, capsys.readouterr().err
    from sysid.data import IOData

    assert IOData.load(out).meta["wave"] == record_files[kind].stem
    assert main(["waves", "show", str(record_files[kind]), "--plot", str(tmp_path / "s.png")]) == 0
    assert "pga=" in capsys.readouterr().out


def test_one_naming_scheme_on_the_command_line(tmp_path, capsys):
    # main: simulate took only "kobe", waves show only "kobe-nis090"
    for name in ("kobe", "kobe-nis090"):
        assert main(["waves", "show", name, "--plot", str(tmp_path / f"{name}.png")]) == 0
        code = main(
            ["simulate", "--wave", name, "--plant", "linear", "--out", str(tmp_path / "x.npz")]
        )
        assert code == 0, capsys.readouterr().err
    assert main(["simulate", "--wave", "taft", "--plant", "linear", "--out", "x.npz"]) == 2
    assert "unknown wave 'taft'" in capsys.readouterr().err


def test_options_for_files_are_refused_for_built_in_waves():
    with pytest.raises(TypeError, match="'kobe' is a built-in wave: second=, units= and dt="):
        waves.resolve("kobe", units="g")
    assert waves.resolve("Kobe NIS090").name == "kobe-nis090"  # the catalogue's spellings


@pytest.mark.slow
def test_a_components_study_of_own_records_carries_no_delayed_copy_caveat(record_files, tmp_path):
    """Two components from the user's files, independent inputs: nothing of the travelling wave."""
    own = '[records.at2]\nfile = "kobe_own.AT2"'
    text = STUDY.replace(own, own + '\nsecond = "kobe_cm.csv"')
    text = text.replace('waves = ["at2", "cm", "plain"]', 'waves = ["at2"]\nmodes = ["components"]')
    cfg = load_config(_config(record_files, text))
    run_study(cfg, tmp_path / "own.sqlite", progress=False)
    write_report(tmp_path / "own.sqlite", tmp_path / "reports")
    page = read_report(tmp_path / "reports", "own")
    assert "excitation mode of the wave data: components" in page
    assert "* record `at2`: files `kobe_own.AT2` and `kobe_cm.csv`" in page
    for boilerplate in ("travelling-wave", "delayed copy", "stand-in", "Supplementary Table 2"):
        assert boilerplate not in page, boilerplate
