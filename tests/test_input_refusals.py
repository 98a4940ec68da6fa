"""Bad inputs end in one clear line naming what is wrong and where: no traceback, no numpy
warning, no silent wrong value (data files, record files and the simulate options)."""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest

from sysid import experiments, noise, waves
from sysid.cli import main
from sysid.data import IOData
from sysid.exceptions import DataFormatError, RecordWarning
from sysid.waves import units

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

DT = 0.01
PLANTS = Path(__file__).resolve().parents[1] / "plants"


def _record(path: Path, peak_g: float = 0.3, seconds: float = 6.0) -> Path:
    """A short record file: time (s) and acceleration (g) columns, a burst peaking at ``peak_g``."""
    t = np.arange(round(seconds / DT)) * DT
    burst = np.sin(2 * np.pi * 2.0 * t) * np.exp(-(((t - 2.5) / 1.0) ** 2))
    acc = burst / np.max(np.abs(burst)) * peak_g if peak_g else np.zeros_like(t)
    rows = "\n".join(f"{ti:.2f},{float(a)!r}" for ti, a in zip(t, acc, strict=True))
    path.write_text(f"time,acc (g)\n{rows}\n")
    return path


def _error_line(capsys: pytest.CaptureFixture[str], command: str) -> str:
    """The one line the command wrote to stderr, checked to be its error line."""
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith(f"sysid {command}: error: "), err
    return err[0]


# ------------------------------------------------------------- time columns in milliseconds
def _ms_table(k: int = 50) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A 100 Hz record's time in milliseconds, an input and the output of a stable system."""
    t = 10.0 * np.arange(k)
    u = np.random.default_rng(1).standard_normal(k)
    y = np.zeros(k)
    for i in range(1, k):
        y[i] = 0.5 * y[i - 1] + u[i - 1]
    return t, u, y


def _ms_csv(path: Path, k: int = 50) -> Path:
    """A lab CSV ``time,u,y`` whose time column is in milliseconds and says no unit."""
    rows = zip(*(c.tolist() for c in _ms_table(k)), strict=True)
    path.write_text("time,u,y\n" + "".join(f"{t:g},{u!r},{y!r}\n" for t, u, y in rows))
    return path


def test_an_unlabelled_time_column_in_milliseconds_warns_as_the_wave_reader_does(tmp_path):
    csv = _ms_csv(tmp_path / "ms.csv")
    with pytest.warns(RecordWarning, match=r"ms.csv: its sample interval is 10 s, outside "
                      r"0.0001-0.1 s: is the time unit right\? .*\(time_ms\)"):  # fmt: skip
        IOData.load(csv, inputs=["u"], outputs=["y"])
    t, u, _ = _ms_table()
    record = tmp_path / "ms_record.csv"
    rows = zip(t, 0.01 * u, strict=True)
    record.write_text("time,acc (g)\n" + "".join(f"{a:g},{b:g}\n" for a, b in rows))
    with pytest.warns(RecordWarning, match=r"its sample interval is 10 s, outside 0.0001-0.1 s"):
        waves.read(record)  # the same check, the same words
    labelled = tmp_path / "labelled.csv"
    labelled.write_text(csv.read_text().replace("time,", "time_ms,", 1))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert IOData.load(labelled, inputs=["u"], outputs=["y"]).dt == pytest.approx(0.01)


def test_an_unlabelled_parquet_time_column_in_milliseconds_warns(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    t, u, y = _ms_table()
    path = tmp_path / "ms.parquet"
    pd.DataFrame({"t": t, "u": u, "y": y}).to_parquet(path)
    with pytest.warns(RecordWarning, match=r"ms.parquet: its sample interval is 10 s"):
        IOData.load(path, inputs=["u"], outputs=["y"])


def test_at_the_command_line_the_millisecond_warning_is_one_line(tmp_path, capsys):
    csv = _ms_csv(tmp_path / "ms.csv", 200)
    code = main(["fit", "--estimator", "arx", "--data", str(csv), "--inputs", "u",
                 "--outputs", "y", "--na", "1", "--nb", "1", "--nk", "1"])  # fmt: skip
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 0
    assert len(err) == 1 and err[0].startswith("sysid fit: warning: "), err
    assert "sample interval is 10 s" in err[0] and "time_ms" in err[0]


# ------------------------------------------------------------- a duration beyond the record
def test_a_duration_beyond_the_record_is_refused_unless_padding_is_asked(tmp_path, capsys):
    rec = _record(tmp_path / "short.csv", seconds=6.0)
    out = tmp_path / "o.npz"
    assert main(["simulate", "--wave", str(rec), "--duration", "8", "--out", str(out)]) == 2
    line = _error_line(capsys, "simulate")
    assert "record 'short' is 6 s long" in line and "duration = 8 s" in line
    assert "--pad" in line and not out.exists()
    assert main(["simulate", "--wave", str(rec), "--duration", "8", "--pad", "--out",
                 str(out)]) == 0  # fmt: skip
    assert IOData.load(out).n_samples == 800
    assert "padded" in capsys.readouterr().out  # said, not silent


def test_the_paper_record_of_53_s_is_not_padded_to_100_s(tmp_path, capsys):
    out = str(tmp_path / "o.npz")
    assert main(["simulate", "--wave", "elcentro", "--duration", "100", "--out", out]) == 2
    line = _error_line(capsys, "simulate")
    assert "'elcentro-180' is 53.72 s long" in line and "duration = 100 s" in line


def test_replicate_refuses_a_duration_beyond_the_record_unless_padding_is_asked(tmp_path, capsys):
    rec = _record(tmp_path / "short.csv", seconds=6.0)
    base = ["replicate", "--wave", str(rec), "--plant", "linear", "--model", "true",
            "--mode", "same", "--iterations", "1", "--duration", "8"]  # fmt: skip
    assert main(base) == 2
    line = _error_line(capsys, "replicate")
    assert "record 'short' is 6 s long" in line and "--pad" in line
    assert main([*base, "--pad"]) == 0


def test_the_api_refuses_it_too_and_pads_when_told():
    g = waves.from_array(np.sin(np.arange(500) * 0.1), DT, units="m/s^2", name="half")
    cfg = experiments.DatasetConfig(duration=8.0)
    with pytest.raises(ValueError, match=r"record 'half' is 5 s long; duration = 8 s is longer"):
        experiments.wave_references(g, cfg)
    u, meta = experiments.wave_references(g, experiments.DatasetConfig(duration=8.0, pad=True))
    assert u.shape == (800, 2) and meta["padded_s"] == pytest.approx(3.0)
    with pytest.raises(ValueError, match="pad must be True or False"):
        experiments.DatasetConfig(pad="yes").validate()  # type: ignore[arg-type]


def test_the_paper_study_waves_are_as_long_as_its_datasets():
    """The main study pads no record past its end: its records hold its 40 s."""
    study = tomllib.loads((PLANTS / "configs" / "paper.toml").read_text(encoding="utf-8"))
    durations = [study["data"]["duration"]]
    durations += [r.get("duration", 20.0) for r in study.get("replication", {}).values()]
    for wave in study["data"]["waves"]:
        source = waves.resolve(wave)
        for g in (source.first, source.second):
            if g is not None:
                assert g.duration >= max(durations), (wave, g.name, g.duration)


def test_a_window_that_would_run_past_the_record_starts_earlier_instead():
    """Kobe NIS (40.96 s): its strong motion starts at 3.9 s, so a 40 s window from there would
    end in zeros; it starts at 0.96 s instead and ends with the record, nothing padded."""
    g = waves.resolve("kobe").first
    assert g is not None and g.strong_motion_start() > g.duration - 40.0
    _, meta = experiments.wave_references("kobe", experiments.DatasetConfig(duration=40.0))
    assert meta["padded_s"] == 0.0
    assert meta["window_start_s"] == pytest.approx(g.duration - 40.0)
    _, meta = experiments.wave_references("elcentro", experiments.DatasetConfig(duration=40.0))
    assert meta["window_start_s"] == pytest.approx(
        waves.resolve("elcentro").first.strong_motion_start()
    )


# ------------------------------------------------------------- magnitudes no table produces
def test_a_record_of_absurd_magnitude_is_refused_naming_the_limit(tmp_path, capsys):
    for peak, name in ((1e300, "huge.csv"), (30.0, "cm_as_g.csv")):
        rec = _record(tmp_path / name, peak_g=peak)
        with pytest.raises(DataFormatError, match=rf"{name}: its PGA is .* g in the units read "
                           rf"\('g'\), above {units.MAX_PGA_G:g} g"):  # fmt: skip
            waves.read(rec)
        out = str(tmp_path / "o.npz")
        assert main(["simulate", "--wave", str(rec), "--duration", "5", "--out", out]) == 2
        line = _error_line(capsys, "simulate")
        assert "about 4 g" in line and "--units" in line and len(line) < 400


def test_a_pga_no_table_can_produce_is_refused(tmp_path, capsys):
    rec = _record(tmp_path / "rec.csv")
    for pga in ("50", "1e300"):
        out = str(tmp_path / "o.npz")
        code = main(["simulate", "--wave", str(rec), "--duration", "5", "--pga", pga, "--out", out])
        assert code == 2
        line = _error_line(capsys, "simulate")
        assert "pga" in line and f"above {units.MAX_PGA_G:g} g" in line and "about 4 g" in line
    with pytest.raises(ValueError, match=rf"above {units.MAX_PGA_G:g} g"):
        waves.from_array(np.ones(10) * 200.0, DT, units="m/s^2")
    with pytest.raises(ValueError, match=rf"above {units.MAX_PGA_G:g} g"):
        waves.read(rec).scale(pga=20.0)


# ------------------------------------------------------------- damaged data files
def test_random_bytes_in_an_npz_are_not_an_archive_not_pickles(tmp_path, capsys):
    path = tmp_path / "random.npz"
    path.write_bytes(np.random.default_rng(0).bytes(600))
    with pytest.raises(DataFormatError, match=r"random.npz: not an .npz archive") as info:
        IOData.load(path)
    assert "pickle" not in str(info.value)
    cut = tmp_path / "cut.npz"
    IOData(u=np.ones((5, 1)), y=np.ones((5, 1)), dt=0.1).save(cut)
    cut.write_bytes(cut.read_bytes()[:200])  # a zip archive cut short
    with pytest.raises(DataFormatError, match=r"cut.npz: not a readable .npz file") as info:
        IOData.load(cut)
    assert "pickle" not in str(info.value)
    assert main(["fit", "--estimator", "arx", "--data", str(path)]) == 2
    assert "not an .npz archive" in _error_line(capsys, "fit")


def test_a_table_without_rows_says_so(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    empty = pd.DataFrame({"time": np.array([], float), "u": np.array([], float),
                          "y": np.array([], float)})  # fmt: skip
    empty.to_parquet(tmp_path / "empty.parquet")
    empty.drop(columns="time").to_parquet(tmp_path / "no_time.parquet")
    (tmp_path / "empty.csv").write_text("time,u,y\n")
    for name, options in (("empty.parquet", {}), ("no_time.parquet", {"dt": 0.01}),
                          ("empty.csv", {})):  # fmt: skip
        with pytest.raises(DataFormatError, match=rf"{name}: .*no (data )?rows \(no samples\)"):
            IOData.load(tmp_path / name, inputs=["u"], outputs=["y"], **options)


# ------------------------------------------------------------- noise and zero records
def test_a_non_finite_snr_is_refused_where_it_is_given(tmp_path, capsys):
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match=r"snr_db must be None \(noise-free\) or a finite"):
            experiments.DatasetConfig(snr_db=bad).validate()
        with pytest.raises(ValueError, match=r"snr_db"):
            noise.add_measurement_noise(np.ones(4), bad, np.random.default_rng(0))
    rec = _record(tmp_path / "rec.csv")
    out = str(tmp_path / "o.npz")
    assert main(["simulate", "--wave", str(rec), "--duration", "5", "--snr", "nan",
                 "--out", out]) == 2  # fmt: skip
    line = _error_line(capsys, "simulate")
    assert "snr_db" in line and "y contains" not in line
    for option in ("--snr", "--identify-snr"):
        assert main(["replicate", "--wave", str(rec), "--duration", "5", option, "nan"]) == 2
        assert option in _error_line(capsys, "replicate")


def test_an_all_zero_record_with_a_pga_is_one_error_and_no_numpy_warning(tmp_path, capsys):
    rec = _record(tmp_path / "zeros.csv", peak_g=0.0)
    out = str(tmp_path / "o.npz")
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        code = main(["simulate", "--wave", str(rec), "--duration", "5", "--pga", "0.3",
                     "--out", out])  # fmt: skip
    assert code == 2
    line = _error_line(capsys, "simulate")
    assert "zeros" in line and "all zero" in line and "pga" in line
    assert not os.path.exists(out)
    with pytest.raises(ValueError, match=r"all zero"):
        waves.read(rec).scale(pga=0.3)


def test_a_time_column_that_does_not_increase_is_named(tmp_path):
    path = tmp_path / "still.csv"
    path.write_text("time,u,y\n1,1,2\n1,2,3\n1,3,4\n")
    with pytest.raises(DataFormatError, match=r"still.csv, line 3: the time column does not"):
        IOData.load(path, inputs=["u"], outputs=["y"])


@pytest.mark.parametrize("option, name", [("--out", "best.txt"), ("--plot", "iter.jpg")])
def test_replicate_refuses_an_output_format_before_any_work(tmp_path, capsys, option, name):
    base = ["replicate", "--wave", "elcentro", "--plant", "linear", "--model", "true",
            "--iterations", "1", "--duration", "4"]  # fmt: skip
    assert main([*base, option, str(tmp_path / name)]) == 2
    line = _error_line(capsys, "replicate")
    assert name in line and not list(tmp_path.iterdir())


def test_simulate_refuses_a_format_it_cannot_write_before_simulating(tmp_path, capsys):
    out = tmp_path / "o.parquet"
    assert main(["simulate", "--wave", "elcentro", "--duration", "4", "--out", str(out)]) == 2
    assert "parquet is read only" in _error_line(capsys, "simulate")
