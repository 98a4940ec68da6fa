"""Users' own records: the readers' layouts, the units table and the warnings."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest

from sysid import waves
from sysid.exceptions import DataFormatError, RecordWarning
from sysid.waves.units import UNITS, canonical, find_units, to_si

ACC_G_LIST = [0.0, 0.1, -0.25, 0.3, -0.05, 0.02, 0.0]
ACC_G = np.array(ACC_G_LIST)


@pytest.mark.parametrize(
    "label, factor",
    [
        ("acc (cm/s^2)", 0.01),
        ("acc_cm/s2", 0.01),
        ("acc [cm/sec/sec]", 0.01),
        ("acc gal", 0.01),
        ("acc (mm/s^2)", 0.001),
        ("acc (m/s^2)", 1.0),
        ("acc m/s/s", 1.0),
        ("Accel[g]", waves.G),
        ("accel_g", waves.G),
    ],
)
def test_the_units_table_reads_each_label(tmp_path, label, factor):
    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{a!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"time,{label}\n{rows}\n")
    g = waves.read(path)
    np.testing.assert_allclose(g.acc, ACC_G * factor, rtol=1e-15)
    assert g.dt == pytest.approx(0.01)


def test_cm_per_s2_is_never_read_as_m_per_s2():
    # the bug on main: the m/s^2 pattern matched inside cm/s^2 (100x too large)
    assert find_units(["acceleration (cm/s^2)"]) == "cm/s^2"
    assert find_units(["units: cm/s2"]) == "cm/s^2"
    assert find_units(["mm/s^2"]) == "mm/s^2"
    assert to_si("cm/sec/sec") == 0.01 and to_si("Gal") == 0.01 and canonical("m/s²") == "m/s^2"
    assert set(UNITS) == {"g", "m/s^2", "cm/s^2", "gal", "mm/s^2"}


def test_two_units_in_one_header_are_refused(tmp_path):
    path = tmp_path / "rec.txt"
    path.write_text("units: g\nconverted to m/s^2\n0.0 1.0\n0.01 2.0\n")
    with pytest.raises(DataFormatError, match=r"rec.txt: the header states several units"):
        waves.read(path)
    assert waves.read(path, units="g").pga == pytest.approx(2 * waves.G)


def test_plain_header_lines_and_a_column_label(tmp_path):
    # the bug on main: "line 2: 5 columns where 2 were expected"
    path = tmp_path / "station.txt"
    body = "\n".join(f"{0.005 * i:.3f}  {a!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(
        "Station ABC, component 090\nRecorded by a survey instrument\n"
        f"Processed 2024-05-01 with a band-pass filter\nTime[s]  Accel[g]\n{body}\n"
    )
    g = waves.read(path)
    assert g.dt == pytest.approx(0.005) and g.npts == ACC_G.size
    np.testing.assert_allclose(g.acc, ACC_G * waves.G)
    assert g.meta["units"] == "g" and g.meta["dt_from"] == "time column"


def test_tsv_with_several_columns_needs_column(tmp_path):
    path = tmp_path / "three.tsv"
    rows = "\n".join(f"{0.01 * i:.2f}\t{a!r}\t{2 * a!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"time\tNS (g)\tEW (g)\n{rows}\n")
    with pytest.raises(DataFormatError, match=r"3 columns .* pass column="):
        waves.read(path)
    np.testing.assert_allclose(waves.read(path, column="EW (g)").acc, 2 * ACC_G * waves.G)
    np.testing.assert_allclose(waves.read(path, column=1).acc, ACC_G * waves.G)


def test_nga_text_with_flowing_values(tmp_path):
    path = tmp_path / "rec.txt"
    path.write_text(
        "PEER NGA STRONG MOTION DATABASE RECORD\nEVENT, STATION\n"
        "ACCELERATION TIME SERIES IN UNITS OF G\nNPTS=    7, DT=   .0200 SEC\n"
        "  0.0  0.1  -0.25  0.3\n  -0.05  0.02  0.0\n"
    )
    g = waves.read(path)
    assert g.dt == 0.02 and g.npts == 7
    np.testing.assert_allclose(g.acc, ACC_G * waves.G)


def test_cosmos_style_header_with_numeric_blocks(tmp_path):
    path = tmp_path / "rec.v2"
    path.write_text(
        "Corrected accelerogram   (Format v01.20 with 13 text lines)\n"
        "Station 1234, channel 1, units=cm/sec/sec\n"
        "  100  1  2  3  4  5\n  7.0  8.0  9.0\n"
        "     7 acceleration pts, approx 0.14 secs, at  .020 sec, units=cm/sec/sec\n"
        "   0.000  10.000  -25.000  30.000\n  -5.000   2.000   0.000\n"
        "End-of-data for channel 1\n"
    )
    g = waves.read(path)
    assert g.dt == 0.02 and g.npts == 7
    np.testing.assert_allclose(g.acc, ACC_G * 100 * 0.01)


def test_more_values_than_npts_warns(tmp_path):
    # the bug on main: cut to NPTS with no word
    path = tmp_path / "long.AT2"
    path.write_text(
        "PEER\nX\nACCELERATION IN UNITS OF G\nNPTS=      5, DT=   .0100 SEC,\n"
        "0.1 0.2 0.3 0.4 0.5\n0.6 0.7\n"
    )
    with pytest.warns(RecordWarning, match=r"declares NPTS = 5 but the file holds 7 values"):
        g = waves.read(path)
    assert g.npts == 5


def test_dt_overrides_warn_and_agreeing_ones_do_not(tmp_path):
    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{a!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"# dt = 0.02\ntime,acc (g)\n{rows}\n")
    with pytest.warns(RecordWarning, match=r"header's DT = 0.02 s disagrees with the time column"):
        assert waves.read(path).dt == pytest.approx(0.01)
    with pytest.warns(RecordWarning, match=r"dt=0.005 s overrides the time column's step"):
        assert waves.read(path, dt=0.005).dt == 0.005
    ok = tmp_path / "ok.csv"
    ok.write_text(f"# dt = 0.01\ntime,acc (g)\n{rows}\n")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert waves.read(ok).dt == pytest.approx(0.01)
        assert waves.read(ok, dt=0.01).dt == 0.01


def test_single_column_needs_dt_and_units_override_warns(tmp_path):
    path = tmp_path / "one.txt"
    path.write_text("acceleration in gal\n" + "\n".join(map(repr, ACC_G_LIST)) + "\n")
    with pytest.raises(DataFormatError, match=r"no time column and no DT .* pass dt="):
        waves.read(path)
    g = waves.read(path, dt=0.01)
    np.testing.assert_allclose(g.acc, ACC_G * 0.01)
    with pytest.warns(RecordWarning, match=r"units='g' overrides the 'gal' the file states"):
        waves.read(path, dt=0.01, units="g")
    with pytest.raises(DataFormatError, match=r"units='furlong': unknown acceleration unit"):
        waves.read(path, dt=0.01, units="furlong")


def test_a_bad_token_after_the_data_starts_names_the_line(tmp_path):
    path = tmp_path / "bad.txt"
    path.write_text("header\n0.0 1.0\n0.01 2.0\n0.02 oops\n")
    with pytest.raises(DataFormatError, match=r"bad.txt, line 4: 'oops' is not a number"):
        waves.read(path, units="g")


def test_from_array_converts_units():
    g = waves.from_array(ACC_G * 100, 0.01, units="cm/s^2", name="mine")
    np.testing.assert_allclose(g.acc, ACC_G)
    assert g.name == "mine" and g.meta["units"] == "cm/s^2"
    with pytest.raises(ValueError, match="unknown acceleration unit 'ft'"):
        waves.from_array(ACC_G, 0.01, units="ft")


@pytest.mark.parametrize(
    "statement", ["# PGA = 0.35 g", "# Station: Camp G", "# peak 0.35 g at 5.2 s"]
)
def test_a_g_that_is_not_a_statement_of_the_datas_unit_is_no_unit(tmp_path, statement):
    """A peak in g over cm/s² data, or a station's name, never makes the data g (29 g once)."""
    path = tmp_path / "rec.txt"
    rows = "\n".join(f"{0.01 * i:.2f} {a * 981:.3f}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"{statement}\n{rows}\n")
    with pytest.raises(DataFormatError, match="cannot tell the acceleration units"):
        waves.read(path)
    g = waves.read(path, units="cm/s^2")
    np.testing.assert_allclose(g.acc, ACC_G * 9.81, rtol=1e-12)
    assert find_units(["units: g"]) == "g" and find_units(["ACCELERATION IN G"]) == "g"
    for header in ("Acceleration, g", "Acceleration: g", "Accel g", "acc. g"):
        assert find_units([header]) == "g", header  # a statement about the data: its unit
    assert find_units(["CAMP_G station"]) is None and find_units([], ["accel_g"]) == "g"


@pytest.mark.parametrize("label", ["time_ms", "t (ms)", "Time [msec]"])
def test_a_time_column_in_milliseconds_is_read_as_such(tmp_path, label):
    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{10 * i},{a!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"{label},acc (g)\n{rows}\n")
    assert waves.read(path).dt == pytest.approx(0.01)  # not 10 s


def test_an_implausible_pga_or_sample_interval_warns_naming_the_file(tmp_path):
    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{a * 20!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"time,acc (g)\n{rows}\n")  # a PGA of 6 g: above any record, below 10 g
    with pytest.warns(RecordWarning, match=r"rec.csv: its PGA is 6 g .* units= \(--units"):
        waves.read(path)
    rows = "\n".join(f"{0.01 * i:.2f},{a * 100!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"time,acc (g)\n{rows}\n")  # cm/s² labelled as g: a PGA of 30 g, refused
    with pytest.raises(DataFormatError, match=r"rec.csv: its PGA is 30 g .* above 10 g"):
        waves.read(path)
    slow = tmp_path / "slow.csv"
    rows = "\n".join(f"{10 * i},{a!r}" for i, a in enumerate(ACC_G_LIST))
    slow.write_text(f"time,acc (g)\n{rows}\n")  # milliseconds, unlabelled: dt = 10 s
    with pytest.warns(RecordWarning, match=r"slow.csv: its sample interval is 10 s"):
        waves.read(slow)


@pytest.mark.parametrize(
    "label", ["time (days)", "time [yr]", "time (kg)", "t [ks]", "time_fortnights"]
)
def test_a_time_column_in_a_unit_that_is_not_read_is_refused(tmp_path, label):
    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{a!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"{label},acc (g)\n{rows}\n")  # dt = 0.01 of a unit that is not seconds
    with pytest.raises(DataFormatError, match=rf"rec.csv: the time column '{re.escape(label)}' "
                       r"states '\w+', not a unit of time"):  # fmt: skip
        waves.read(path)


def test_at_the_command_line_a_record_warning_is_one_line_naming_the_option(tmp_path, capsys):
    from sysid.cli import main

    slow = tmp_path / "slow.csv"
    rows = "\n".join(f"{10 * i},{a!r}" for i, a in enumerate(ACC_G_LIST))
    slow.write_text(f"time,acc (g)\n{rows}\n")  # milliseconds, unlabelled: dt = 10 s
    assert main(["waves", "show", str(slow), "--plot", str(tmp_path / "s.png")]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("sysid waves: warning: ")
    assert "sample interval is 10 s" in err[0] and "--record-dt on the command line" in err[0]
    assert ".py:" not in err[0]  # no source file and line
    assert main(["waves", "show", str(slow), "--record-dt", "0.01",
                 "--plot", str(tmp_path / "s.png")]) == 0  # fmt: skip
    assert "sample interval is" not in capsys.readouterr().err  # the advice is the option


def test_the_plausibility_warning_does_not_tell_to_give_the_units_that_were_given(tmp_path):
    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{a * 20!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"time,acc\n{rows}\n")
    with pytest.warns(RecordWarning, match=r"PGA is 6 g .*Check the units= given"):
        waves.read(path, units="g")
    rows = "\n".join(f"{0.01 * i:.2f},{a * 100!r}" for i, a in enumerate(ACC_G_LIST))
    path.write_text(f"time,acc\n{rows}\n")
    with pytest.raises(DataFormatError, match=r"PGA is 30 g .*above 10 g.*check the units= given"):
        waves.read(path, units="g")


def test_a_binary_file_given_as_a_record_is_one_line_with_no_bytes(tmp_path, capsys):
    from sysid.cli import main

    binary = tmp_path / "rec.txt"
    binary.write_bytes(bytes(range(256)) * 4)
    code = main(["waves", "show", str(binary)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "not a UTF-8 text file" in err
    assert "\\x" not in err and len(err) < 300
    at2 = tmp_path / "rec.AT2"  # valid UTF-8, but control bytes where the header should be
    at2.write_text("\n".join(["NPTS= \x00\x01\x1b[31m"] * 4 + ["0.1 0.2"] * 3) + "\n")
    code = main(["waves", "show", str(at2)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "holds control characters" in err
    assert "\\x" not in err and "\x1b" not in err
