"""Study configurations are checked when read: a bad value fails with its key's path, at once."""

from __future__ import annotations

import pytest

from sysid.study import ConfigError, load_config, run_study
from tests.test_own_records import STUDY as RECORDS_STUDY
from tests.test_own_records import _config as records_config
from tests.test_study import FAST, _write
from tests.test_study_conditions import STUDY as CONDITIONS_STUDY

DESIGNED = """
[protocols.designed]
input = "multisine"
{setting}
"""


@pytest.mark.parametrize(
    "setting, match",
    [
        ("duration = -20", r"\[protocols.designed\] duration must be a finite number > 0; got -20"),
        ('amplitude = "big"', r"\[protocols.designed\] amplitude must be a finite number"),
        ("amplitude = inf", r"\[protocols.designed\] amplitude must be a finite number"),
        ("band = [20, 1]", r"\[protocols.designed\] band must be \[low, high\] Hz"),
        ("band = [1, 80]", r"band must be \[low, high\] Hz with 0 <= low < high <= 50"),
        ("band = [0, 0]", r"\[protocols.designed\] band must be \[low, high\] Hz"),  # empty
        ("levels = [-0.5, 1]", r"\[protocols.designed\] levels must be \[low, high\]"),
    ],
)
def test_designed_input_settings_are_checked_when_read(mini_study, setting, match):
    path = mini_study("h", extra=DESIGNED.format(setting=setting))
    with pytest.raises(ConfigError, match=match):
        load_config(path)


@pytest.mark.parametrize(
    "old, new, match",
    [
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsnr_db = [nan]',
         r"snr_db entries must each be a finite number or 'none'; got nan"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsnr_db = 20',
         r"\[data\] snr_db must be a list .*\(e.g. snr_db = \[20\]\)"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\npga = inf', r"\[data\] pga must be"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\ndelay = nan', r"\[data\] delay must be"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsnr_db = "none"', r"snr_db must be a list"),
        ('name = "h"', 'name = "h"\nseeds = 0', r"\[study\] seeds must be a list of integers"),
        ('name = "h"', 'name = "h"\nseeds = []', r"seeds is empty"),
        ("na = 2", "na = 5000", r"\[estimators.arx\] na = 5000 is not shorter than half"),
        ("na = 2", "na = -1", r"\[estimators.arx\] na must be non-negative"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsplit = 5000',
         r"\[data\].*split = 5000 leaves no test part: the waves have 1000 samples"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nhighpass_hz = 20.0\nlowpass_hz = 5.0',
         r"\[data\].*highpass_hz = 20 Hz must be below lowpass_hz = 5 Hz"),
        ("[plants.linear]\nkind = \"linear\"",
         "[plants.linear]\nkind = \"nonlinear\"\nclip = \"false\"",
         r"\[plants.linear\].*clip must be true or false; got 'false'"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\ndelay = inf', r"\[data\] delay must be"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\ndelay = 100',
         r"\[data\].*delay = 100 s must be shorter than the duration of 10 s"),
        ('name = "h"', 'name = "h"\nseeds = [9223372036854775808]',
         r"\[study\] seeds must be integers from 0 to 2\*\*63 - 1"),
        ('train = "elcentro"', 'train = "elcentro"\ndelay = nan',
         r"\[protocols.seed\] delay"),
        ('nb = 2', 'nb = 2\n[tests.far]\nmode = "delayed"\ndelay = inf',
         r"\[tests.far\] delay must be"),
        ('nb = 2', 'nb = 2\n[replication.r]\nwave = "elcentro"\nduration = 1e6',
         r"\[replication.r\] duration = 1e\+06 s at dt = 0.01 s is 1e\+08 samples; simulating "
         r"it needs about"),
    ],
)  # fmt: skip
def test_config_values_are_checked_before_any_work(tmp_path, mini_study, old, new, match):
    path = mini_study("h", replace=[(old, new)])
    store = tmp_path / "never.sqlite"
    with pytest.raises(ConfigError, match=match):
        run_study(load_config(path), store, progress=False)
    assert not store.exists()


# ---------------------------------------------------------- the whole configuration
@pytest.mark.parametrize(
    "change, match",
    [
        (
            ('type = "arx"', 'type = "narmax"'),
            r"study.toml: \[estimators.arx\] type = 'narmax' is not an estimator; valid: \[.*'arx'",
        ),
        (
            ("na = 4", "order = 4"),
            r"\[estimators.arx\] .*no parameters \['order'\]; valid parameters: \[.*'na', 'nb'",
        ),
        (("na = 4", 'na = "four"'), r"\[estimators.arx\] na must be a non-negative integer"),
        (
            ('waves = ["elcentro", "kobe"]', 'waves = ["taft"]'),
            r"\[data\] waves \['taft'\] are not paper waves",
        ),
        (('modes = ["delayed"]', 'modes = ["opposite"]'), r"\[data\] modes \['opposite'\]"),
        (
            ('snr_db = ["none"]', 'snr_db = ["loud"]'),
            r"snr_db entries must each be a finite number or 'none'; got 'loud'",
        ),
        (
            ('kind = "linear"', 'kind = "linear"\nspecimen = { mass = 3.0 }'),
            r"\[plants.linear\] specimen: unknown parameters \['mass'\]; "
            r"valid: \['M_s', 'k', 'c'\]",
        ),
        (
            ('kind = "linear"', 'kind = "linear"\ntable = { M_t = -5.0 }'),
            r"\[plants.linear\] table: TableParameters.M_t must be positive",
        ),
        (
            ('kind = "linear"', 'kind = "quantum"'),
            r"kind = 'quantum'; valid: \['coupled_pair', 'frame', 'frame-nonlinear', "
            r"'frame-realistic', 'linear', 'nonlinear', 'open-loop', 'realistic'\]",
        ),
        (
            ('train = "elcentro"', 'train = "elcentro"\ninput = "noise"'),
            r"give exactly one of train",
        ),
        (("[data]", "[data]\nsmoothing = 3"), r"\[data\] unknown keys \['smoothing'\]"),
        (("[study]", "[stuff]\nx = 1\n[study]"), r"unknown tables \['stuff'\]"),
        (("seeds = [0]", "seeds = [0.5]"), r"seeds entries must each be an integer; got 0.5"),
        (("seeds = [0]", "seeds = [-1]"), r"seeds must be integers from 0 to 2\*\*63 - 1; got -1"),
        (("[study]", "[study"), r"not valid TOML"),
    ],
)
def test_bad_configs_are_rejected_before_any_run(tmp_path, change, match):
    path = _write(tmp_path, FAST.replace(*change))
    with pytest.raises(ConfigError, match=match):
        load_config(path)


# ------------------------------------------------------ [tests] and [protocols] tables
@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ('[tests.x]\nmode = "sideways"\n', "mode = 'sideways'"),
        ('[tests.x]\ninput = "multisine"\ndelay = 0.1\n', "takes no mode or delay"),
        ('[tests.x]\ninput = "chirp"\n', "input = 'chirp'"),
        ("[tests.x]\nwobble = 1\n", r"unknown keys \['wobble'\]"),
        ('[tests.x]\ninput = "prbs"\nwobble = 1\n', r"unknown keys \['wobble'\]"),
        ("[tests.x]\ndelay = -0.1\n", "delay must be >= 0"),
        ("[tests.train]\n", "'train' names the training data"),
    ],
)
def test_bad_test_conditions_are_rejected_before_any_run(tmp_path, extra, match):
    path = tmp_path / "bad.toml"
    path.write_text(CONDITIONS_STUDY + extra)
    with pytest.raises(ConfigError, match=match):
        load_config(path)


@pytest.mark.parametrize(
    ("extra", "match"),
    [
        ('[protocols.x]\ntrain = "kobe"\nmode = "sideways"\n', "mode = 'sideways'"),
        ('[protocols.x]\ntrain = "kobe"\ndelay = -1\n', "delay must be >= 0"),
        ('[protocols.x]\ninput = "noise"\nsnr_db = 30\n', "set by \\[data\\] snr_db"),
        ('[protocols.x]\ntrain = "kobe"\nnoise_levels = [20]\n', "noise_levels \\[20\\]"),
        ('[protocols.x]\ninput = "noise"\nmode = "same"\n', r"unknown keys \['mode'\]"),
    ],
)
def test_bad_protocols_are_rejected_before_any_run(tmp_path, extra, match):
    path = tmp_path / "bad.toml"
    path.write_text(CONDITIONS_STUDY + extra)
    with pytest.raises(ConfigError, match=match):
        load_config(path)


# ---------------------------------------------------------------- [records] tables
@pytest.mark.parametrize(
    "setting, match",
    [('units = 5', r"\[records.plain\].*units must be a string"),
     ('units = ["g"]', r"\[records.plain\].*units must be a string"),
     ('file = ""', r"\[records.plain\].*file is empty; give a path")],
)  # fmt: skip
def test_a_records_table_value_of_the_wrong_kind_is_refused_when_read(record_files, setting, match):
    key = setting.split(" = ")[0]
    old = 'file = "kobe_plain.txt"'
    new = setting if key == "file" else f"{old}\n{setting}"
    with pytest.raises(ConfigError, match=match):
        load_config(records_config(record_files, RECORDS_STUDY.replace(old, new)))
