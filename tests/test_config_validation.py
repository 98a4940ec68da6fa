"""Study configurations are checked when read: a bad value fails with its key's path, at once."""

from __future__ import annotations

import pytest

from sysid.study import ConfigError, load_config, run_study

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
