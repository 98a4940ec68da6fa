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


# ------------------------------------------------------------- values whose squares overflow
def _npz(path: Path, u: np.ndarray, y: np.ndarray) -> Path:
    """An IOData .npz file holding ``u`` and ``y`` as given (IOData.save would refuse them)."""
    IOData(u=np.zeros_like(u), y=np.zeros_like(y), dt=DT).save(path)
    with np.load(path, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    np.savez(path, **{**arrays, "u": u, "y": y})
    return path


def test_values_whose_squares_overflow_are_refused_naming_the_channel_and_sample(tmp_path):
    from sysid.data import MAX_MAGNITUDE

    ok = np.ones((40, 2))
    big = ok.copy()
    big[7, 1] = -1e200
    words = r"overflow the sums of squares every estimate takes; rescale the data"
    with pytest.raises(ValueError, match=rf"u holds -1e\+200 at sample 7, channel 1 .*{words}"):
        IOData(u=big, y=ok, dt=DT)
    with pytest.raises(ValueError, match=r"y holds 1e\+150 at sample 0, channel 0"):
        IOData(u=ok, y=np.full((40, 2), MAX_MAGNITUDE), dt=DT)
    assert IOData(u=ok * 0.99 * MAX_MAGNITUDE, y=ok, dt=DT).n_samples == 40  # below: kept
    with pytest.raises(DataFormatError, match=r"huge.npz: y holds -1e\+300 at sample 7, channel 0"):
        IOData.load(_npz(tmp_path / "huge.npz", ok, big[:, ::-1] * 1e100))
    csv = tmp_path / "huge.csv"
    csv.write_text("time,u,y\n" + "".join(f"{k * DT:g},1e300,{k}\n" for k in range(30)))
    with pytest.raises(DataFormatError, match=r"huge.csv: u holds 1e\+300 at sample 0"):
        IOData.load(csv, inputs=["u"], outputs=["y"])


def test_fit_on_values_whose_squares_overflow_is_one_line_and_no_numpy_warning(tmp_path, capsys):
    rng = np.random.default_rng(0)
    path = _npz(tmp_path / "io_huge.npz", rng.standard_normal((200, 2)) * 1e300,
                rng.standard_normal((200, 2)) * 1e300)  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        assert main(["fit", "--estimator", "arx", "--data", str(path)]) == 2
    line = _error_line(capsys, "fit")
    assert "io_huge.npz: u holds" in line and "sample 0, channel 0" in line


def test_a_parquet_or_mat_file_that_imports_bad_values_is_named(tmp_path):
    import scipy.io

    u = np.ones((20, 1))
    u[5] = np.nan
    scipy.io.savemat(tmp_path / "nan.mat", {"u": u, "y": np.ones((20, 1)), "Ts": DT})
    with pytest.raises(DataFormatError, match=r"nan.mat: u contains NaN at sample 5"):
        IOData.load(tmp_path / "nan.mat")
    ones = np.ones((20, 1))
    scipy.io.savemat(tmp_path / "ts0.mat", {"u": ones, "y": ones, "Ts": -1.0})
    with pytest.raises(DataFormatError, match=r"ts0.mat: dt must be a positive"):
        IOData.load(tmp_path / "ts0.mat")
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    pd.DataFrame({"time": np.arange(20) * DT, "u": np.ones(20), "y": u[:, 0]}).to_parquet(
        tmp_path / "nan.parquet"
    )
    with pytest.raises(DataFormatError, match=r"nan.parquet: y contains NaN at sample 5"):
        IOData.load(tmp_path / "nan.parquet", inputs=["u"], outputs=["y"])


# ------------------------------------------------------------- a second record the mode ignores
def test_a_second_record_is_refused_outside_components_mode(tmp_path, capsys):
    first, second = _record(tmp_path / "first.csv"), _record(tmp_path / "second.csv", 0.2)
    out = tmp_path / "p.npz"
    for mode in (None, "delayed", "same"):
        extra = [] if mode is None else ["--mode", mode]
        assert main(["simulate", "--wave", str(first), "--second", str(second), "--out",
                     str(out), "--duration", "5", *extra]) == 2  # fmt: skip
        line = _error_line(capsys, "simulate")
        assert "--second" in line and "only with --mode components" in line
        assert f"--mode {mode or 'delayed'}" in line
    assert not out.exists()
    assert main(["replicate", "--wave", str(first), "--second", str(second), "--mode", "same",
                 "--duration", "5"]) == 2  # fmt: skip
    assert "only with --mode components" in _error_line(capsys, "replicate")
    assert main(["simulate", "--wave", str(first), "--second", str(second), "--out", str(out),
                 "--duration", "5", "--mode", "components"]) == 0  # fmt: skip
    assert "+ second" in capsys.readouterr().out


def test_the_api_refuses_a_pair_of_records_a_mode_would_ignore(tmp_path):
    g = waves.read(_record(tmp_path / "a.csv"))
    h = waves.read(_record(tmp_path / "b.csv", 0.2))
    cfg = experiments.DatasetConfig(duration=5.0)
    with pytest.raises(ValueError, match=r"a pair of records is used only in mode 'components'.*"
                       r"mode 'delayed' makes every input from the first"):  # fmt: skip
        experiments.wave_references((g, h), cfg)
    with pytest.raises(ValueError, match=r"mode 'same' makes every input from the first"):
        experiments.wave_references([g, h], experiments.DatasetConfig(duration=5.0, mode="same"))
    both = experiments.DatasetConfig(duration=5.0, mode="components")
    u, meta = experiments.wave_references((g, h), both)
    assert u.shape == (500, 2) and meta["records"] == ["a", "b"]
    experiments.wave_references(g, cfg)  # one record: delayed copies of it, as asked


# ------------------------------------------------------------- a dt too coarse for the datasets
def test_a_record_too_short_for_the_band_filters_is_refused_in_samples(capsys, tmp_path):
    from sysid.defaults import MIN_SAMPLES

    with pytest.raises(ValueError, match=rf"duration = 10 s at dt = 1 s is 10 samples; .* at "
                       rf"least {MIN_SAMPLES} \({MIN_SAMPLES:g} s at this dt\)"):  # fmt: skip
        experiments.DatasetConfig(duration=10.0, dt=1.0).validate()
    experiments.DatasetConfig(duration=MIN_SAMPLES * 0.5, dt=0.5).validate()
    out = str(tmp_path / "o.npz")
    assert main(["simulate", "--wave", "elcentro", "--out", out, "--duration", "10",
                 "--dt", "1"]) == 2  # fmt: skip
    line = _error_line(capsys, "simulate")
    assert "is 10 samples" in line and "padlen" not in line


def test_a_dt_too_coarse_for_the_tables_band_says_so_not_the_parameter(capsys, tmp_path):
    nyquist = r"its Nyquist frequency 0.5/dt = 0.05 Hz"
    corner = r"its low-pass corner 0.4/dt = 0.1 Hz \(Nyquist 0.125 Hz\)"
    for dt, why in ((10.0, nyquist), (4.0, corner)):
        cfg = experiments.DatasetConfig(dt=dt, duration=200 * dt, pad=True)
        with pytest.raises(ValueError, match=rf"dt = {dt:g} s is too coarse for the table's band "
                           rf"\(high-pass at 0.1 Hz, .*\): {why} is not above the high-pass "
                           r"corner of 0.1 Hz; use dt < 4 s, or keep the record's band "
                           r"\(highpass_hz and lowpass_hz None; --no-band-limit"):  # fmt: skip
            cfg.validate()
        import dataclasses

        dataclasses.replace(cfg, highpass_hz=None, lowpass_hz=None).validate()
    out = str(tmp_path / "o.npz")
    assert main(["simulate", "--wave", "elcentro", "--out", out, "--duration", "300", "--pad",
                 "--dt", "10"]) == 2  # fmt: skip
    line = _error_line(capsys, "simulate")
    assert "dt = 10 s is too coarse" in line and "highpass_hz must be" not in line
    with pytest.raises(ValueError, match=r"highpass_hz must be None or in \(0, Nyquist"):
        experiments.DatasetConfig(highpass_hz=60.0).validate()  # a corner set: named as set


# ------------------------------------------------------------- replicate's numbers
@pytest.mark.parametrize(
    "option, value",
    [("--tolerance", "nan"), ("--tolerance", "inf"), ("--gain", "nan"), ("--delay", "inf"),
     ("--highpass", "nan"), ("--duration", "nan"), ("--identify-duration", "inf")],
)  # fmt: skip
def test_replicate_refuses_a_non_finite_number_before_any_work(capsys, option, value):
    assert main(["replicate", "--wave", "elcentro", "--model", "true", option, value]) == 2
    line = _error_line(capsys, "replicate")
    assert f"{option} must be a finite number; got {value}" in line
    assert not capsys.readouterr().out  # nothing identified, nothing iterated


def test_replicate_refuses_a_gain_or_iterations_before_identifying(capsys):
    for option, value, words in (("--gain", "2", "(0, 1]"), ("--iterations", "-1", "0 or more")):
        assert main(["replicate", "--wave", "elcentro", option, value]) == 2
        assert words in _error_line(capsys, "replicate")


def test_the_replicate_api_refuses_a_non_finite_tolerance():
    from sysid import registry
    from sysid.replication import ModelResponse, replicate

    plant = registry.create_plant("linear")
    model = ModelResponse.from_plant(plant, DT)
    target = np.zeros((64, 2))
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match=r"tolerance_db must be a finite number of dB"):
            replicate(plant, target, DT, model, tolerance_db=bad)
    with pytest.raises(ValueError, match=r"regularisation must be a finite number >= 0"):
        replicate(plant, target, DT, model, regularisation=math.nan)


# ------------------------------------------------------------- --n-jobs
@pytest.mark.parametrize("argv", [["study", "run", "{cfg}", "--n-jobs", "0"],
                                  ["study", "run", "{cfg}", "--n-jobs=-5"],
                                  ["study", "run", "{cfg}", "--n-jobs", "two"],
                                  ["reproduce", "--n-jobs", "0"]])  # fmt: skip
def test_n_jobs_is_refused_as_it_is_parsed(tmp_path, capsys, argv):
    store = tmp_path / "new.sqlite"
    argv = [a.replace("{cfg}", str(tmp_path / "m.toml")) for a in argv]
    with pytest.raises(SystemExit) as done:
        main([*argv, "--store", str(store)])
    assert done.value.code == 2 and not store.exists()
    err = capsys.readouterr().err.strip().splitlines()
    given = argv[-1].removeprefix("--n-jobs=")
    assert len(err) == 1  # one line: the usage is in --help
    assert (f"argument --n-jobs: a positive number of worker processes, or -1 (one per core); "
            f"got {given!r}") in err[0]  # fmt: skip


def test_n_jobs_takes_a_positive_count_or_minus_one():
    from sysid.cli_arguments import n_jobs

    assert [n_jobs(t) for t in ("1", "8", "-1")] == [1, 8, -1]


# ------------------------------------------------------------- words of the smaller refusals
def test_waves_show_refuses_its_plot_file_before_showing_anything(tmp_path, capsys):
    rec = _record(tmp_path / "rec.csv")
    (tmp_path / "file").write_text("")
    for plot in (tmp_path / "file" / "x.png", tmp_path / "x.jpg"):
        assert main(["waves", "show", str(rec), "--plot", str(plot)]) == 2
        captured = capsys.readouterr()
        assert not captured.out, captured.out
        err = captured.err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("sysid waves: error: ") and ".tmp" not in err[0]


def test_a_config_of_random_bytes_is_named_as_not_utf8_toml(tmp_path):
    from sysid.study import load_config
    from sysid.study.schema import ConfigError

    path = tmp_path / "rand.toml"
    path.write_bytes(b"\x88\xff" + np.random.default_rng(0).bytes(200))
    with pytest.raises(ConfigError, match=r"rand.toml: not UTF-8 TOML text \(at byte 0\)"):
        load_config(path)


def test_a_zero_dt_is_refused_as_a_dt(tmp_path, capsys):
    csv = tmp_path / "lab.csv"
    csv.write_text("time,u,y\n" + "".join(f"{k * DT:g},{k},{k}\n" for k in range(30)))
    with pytest.raises(ValueError, match=r"lab.csv: dt = 0: the sample interval must be a posi"):
        IOData.load(csv, inputs=["u"], outputs=["y"], dt=0)
    with pytest.raises(SystemExit):
        main(["fit", "--estimator", "arx", "--data", str(csv), "--dt", "0"])
    assert "argument --dt: a positive number of seconds; got '0'" in capsys.readouterr().err
    own = tmp_path / "own.csv"
    IOData(u=np.ones(30), y=np.ones(30), dt=DT).save(own)
    own.write_text(own.read_text().replace(f"# dt = {DT!r}", "# dt = 0"))
    with pytest.raises(DataFormatError, match=r"own.csv: the '# dt' tag '0' is no sample "
                       r"interval: dt must be a positive number"):  # fmt: skip
        IOData.load(own)


def test_a_folder_given_as_data_is_called_a_folder(tmp_path):
    (tmp_path / "x.npz").mkdir()
    with pytest.raises(IsADirectoryError, match=r"x.npz: is a folder, not a data file"):
        IOData.load(tmp_path / "x.npz")


def test_an_output_format_error_lists_only_the_formats_written(tmp_path):
    from sysid.fileio import saved_format

    with pytest.raises(ValueError, match=r"among \['npz', 'csv', 'mat'\]$"):
        saved_format(tmp_path / "o.xyz")
    with pytest.raises(ValueError, match=r"among \['npz', 'csv', 'mat', 'parquet'\]$"):
        IOData.load(tmp_path / "o.xyz")


def test_a_split_leaving_one_sample_is_refused_before_the_fit(tmp_path, capsys):
    csv = tmp_path / "lab.csv"
    rows = np.random.default_rng(0).standard_normal((40, 2))
    csv.write_text("time,u,y\n" + "".join(f"{k * DT:g},{a:.17g},{b:.17g}\n" for k, (a, b) in
                                          enumerate(rows)))  # fmt: skip
    for split, words in (("1", "leaves 1 sample(s) to fit on:"),
                         ("39", "leaves 39 sample(s) to fit on and 1 to score")):  # fmt: skip
        code = main(["fit", "--estimator", "arx", "--data", str(csv), "--inputs", "u",
                     "--outputs", "y", "--split", split])  # fmt: skip
        assert code == 2
        assert words in _error_line(capsys, "fit")  # and no warning line before it
