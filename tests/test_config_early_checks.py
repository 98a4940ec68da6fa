"""Bad input is refused in one line before any work: study values, and output folders.

Each study case is a value that used to pass the configuration check and fail
only inside the runs (the study then exited 0 with failed runs): a test delay
longer than the record, estimator orders that leave nothing to fit, designed
inputs too short or with no frequency line in their band or of a peak no
shaking table produces, estimator orders with more parameters per output than
the training data leaves rows, record parts too short to train or score on, a
record of zeros, a seed numpy refuses, a worker count joblib reads as
something else. An output folder that takes no files (read-only, full, a
file where a folder should be) is refused before ``sysid replicate`` identifies
and iterates, not after.
"""

from __future__ import annotations

import errno
import os

import pytest

from sysid import registry
from sysid._paths import check_output, check_writable
from sysid.cli import main
from sysid.study import ConfigError, load_config


@pytest.mark.parametrize(
    "old, new, match",
    [
        # a test's or a protocol's delay against the record
        ("nb = 2", "nb = 2\n[tests.far]\ndelay = 1e9",
         r"mini\.toml: \[tests\.far\] delay = 1e\+09 s must be shorter than \[data\] "
         r"duration = 10 s"),
        ('train = "elcentro"', 'train = "elcentro"\ndelay = 10.0',
         r"\[protocols\.seed\] delay = 10 s must be shorter than \[data\] duration = 10 s"),
        # orders that leave an output nothing to fit, whatever the estimator
        ("na = 2\nnb = 2", "na = 0\nnb = 0",
         r"\[estimators\.arx\] na = 0, nb = 0 cannot be fitted on plant 'linear' \(2 outputs, "
         r"2 inputs\): output 0 has no parameters.*valid: orders"),
        ('type = "arx"\nna = 2\nnb = 2', 'type = "oe"\nnb = 0\nnf = 2',
         r"\[estimators\.arx\] nb = 0, nf = 2 cannot be fitted on plant 'linear'"),
        ('type = "arx"\nna = 2\nnb = 2', 'type = "rls"\nna = 0\nnb = 0',
         r"\[estimators\.arx\] na = 0, nb = 0 cannot be fitted"),
        ('type = "arx"\nna = 2\nnb = 2',
         'type = "order-search"\nestimator = "arx"\norders = [0]\norder_params = ["na", "nb"]',
         r"orders = \[0\] cannot be fitted .*every order of \[0\]"),
        ("na = 2", "na = [[1, 1, 1], [1, 1, 1], [1, 1, 1]]",
         r"\[estimators\.arx\] na = .* cannot be fitted on plant 'linear'.*shape \(2, 2\)"),
        ("na = 2\nnb = 2", 'na = 30\nnb = 2\n[tests.short]\ninput = "noise"\nduration = 0.2',
         r"\[estimators\.arx\] na = 30 is not shorter than the test data of \[tests\.short\]"),
        # orders with more parameters per output than the shortest training set leaves rows
        ("na = 2\nnb = 2", "na = 200\nnb = 200",
         r"\[estimators\.arx\] na = 200, nb = 200 cannot be fitted on plant 'linear' \(2 outputs, "
         r"2 inputs\) on the shortest training set it fits on, \[protocols\.seed\] \(500 samples "
         r"at dt = 0\.01 s\): output '\w+' has 800 parameters and the 500 samples less the "
         r"largest lag \(200\) leave 300 rows; valid: fewer parameters per output than rows"),
        ("na = 2\nnb = 2", 'na = 200\nnb = 50\nstructure = "diagonal"',
         r"output '\w+' has 300 parameters and the 500 samples less the largest lag \(200\) "
         r"leave 300 rows"),
        ('type = "arx"\nna = 2\nnb = 2', 'type = "bj"\nnb = 60\nnc = 60\nnd = 60\nnf = 60',
         r"nb = 60, nc = 60, nd = 60, nf = 60 cannot be fitted .* has 360 parameters and the "
         r"500 samples less the largest lag \(180\) leave 320 rows"),
        ("nb = 2", 'nb = 40\n[protocols.short]\ninput = "noise"\nduration = 1.0',
         r"training set it fits on, \[protocols\.short\] \(100 samples at dt = 0\.01 s\): "
         r"output '\w+' has 84 parameters and the 100 samples less the largest lag \(40\) leave "
         r"60 rows"),
        ('type = "arx"\nna = 2\nnb = 2',
         'type = "order-search"\nestimator = "arx"\norders = [150, 200]\n'
         'order_params = ["na", "nb"]',
         r"every order of \[150, 200\] \(each fitted on its first 375 samples\): output '\w+' "
         r"has 600 parameters"),
        # the peak of a designed input, in g, as of the waves' pga
        ("nb = 2", 'nb = 2\n[protocols.d]\ninput = "noise"\nduration = 10.0\namplitude = 1e300',
         r"mini\.toml: \[protocols\.d\] amplitude = 1e\+300 g is above 10 g, more than any "
         r"shaking table can produce .*; valid: 0 < amplitude <= 10, the peak reference "
         r"acceleration in g \(not m/s\^2\)$"),
        ("nb = 2", 'nb = 2\n[tests.d]\ninput = "multisine"\namplitude = 50.0\nband = [0.5, 15.0]',
         r"\[tests\.d\] amplitude = 50 g is above 10 g"),
        ("nb = 2", 'nb = 2\n[tests.d]\ninput = "noise"\namplitude = -1.0',
         r"\[tests\.d\] amplitude must be a finite number > 0; got -1\.0"),
        ("duration = 10.0", "duration = 10.0\npga = 50.0", r"\[data\] pga = 50 g is above 10 g"),
        # the waves' parts and the designed inputs
        ("duration = 10.0", "duration = 10.0\nsplit = 0.999",
         r"\[data\] duration = 10 s and split = 0\.999 leave the waves' test part 1 samples"),
        ("duration = 10.0", "duration = 0.3",
         r"\[data\] .* leave the waves' training part 15 samples .* at least 16"),
        ("nb = 2", 'nb = 2\n[protocols.d]\ninput = "noise"\nduration = 0.05',
         r"\[protocols\.d\] duration = 0\.05 s is 5 samples at dt = 0\.01 s"),
        ("nb = 2", 'nb = 2\n[protocols.d]\ninput = "multisine"\nduration = 5\nband = [0.1, 0.15]',
         r"\[protocols\.d\] band \[0\.1, 0\.15\] Hz holds 0 frequency lines of a 5 s record"),
        ("nb = 2", 'nb = 2\n[tests.d]\ninput = "noise"\nduration = 5\nband = [0.1, 0.15]',
         r"\[tests\.d\] band \[0\.1, 0\.15\] Hz holds 0 frequency lines"),
        ("duration = 10.0", 'duration = 10.0\ndt = 0.05\n[protocols.d]\ninput = "noise"',
         r"\[protocols\.d\] band must be \[low, high\] Hz with 0 <= low < high <= 10 "
         r"\(Nyquist\); got \[0\.1, 15\.0\] \(the default\)"),
        ("nb = 2",
         'nb = 2\n[protocols.d]\ninput = "noise"\nlevels = [0.1, 1]\nlevel_seconds = 0.001',
         r"\[protocols\.d\] level_seconds = 0\.001 s must be longer than half a sample"),
        ("nb = 2", 'nb = 2\n[tests.d]\ninput = "noise"\nseed = -1',
         r"\[tests\.d\] seed must be an integer from 0 to 2\*\*63 - 1; got -1"),
        # records as long as the durations asked of them
        ("duration = 10.0", "duration = 60.0",
         r"\[data\] duration = 60 s is longer than record 'elcentro-180' of wave 'elcentro' "
         r"\(53\.72 s\); valid: at most 53\.72 s, or \[data\] pad = true"),
        ("nb = 2", 'nb = 2\n[replication.r]\nwave = "elcentro"\nduration = 500',
         r"\[replication\.r\] duration = 500 s is longer than record 'elcentro-180'"),
        # the study's conditions and workers
        ("duration = 10.0", "duration = 10.0\nsnr_db = [30, 30]",
         r"\[data\] modes and snr_db list each condition once.*snr_db = \[30, 30\]"),
        ("duration = 10.0", 'duration = 10.0\nmodes = ["same", "same"]',
         r"\[data\] modes and snr_db list each condition once; got modes = \['same', 'same'\]"),
        ('name = "mini"', 'name = "mini"\nn_jobs = -5',
         r"\[study\] n_jobs must be a positive integer or -1 \(every core\); got -5"),
        ('name = "mini"', 'name = "mini"\nn_jobs = 1.5',
         r"\[study\] n_jobs must be a positive integer or -1 \(every core\); got 1\.5"),
    ],
)  # fmt: skip
def test_a_value_a_run_would_refuse_is_refused_when_read(mini_study, old, new, match):
    with pytest.raises(ConfigError, match=match):
        load_config(mini_study("mini", replace=[(old, new)]))


@pytest.mark.parametrize(
    "old, new",
    [
        ("nb = 2", "nb = 2\n[tests.far]\ndelay = 9.9"),  # shorter than the record: runs
        ("na = 2", "na = 0"),  # nb still gives every output parameters
        ('type = "arx"\nna = 2\nnb = 2',
         'type = "order-search"\nestimator = "arx"\norders = [0, 2]\norder_params = ["na", "nb"]'),
        ('type = "arx"\nna = 2\nnb = 2', 'type = "arx"\nna = "auto"\nnb = "auto"'),
        ("nb = 2", 'nb = 2\n[tests.d]\ninput = "prbs"\nband = [0.5, 10]'),  # a PRBS starts at 0
        ('name = "mini"', 'name = "mini"\nn_jobs = -1'),
        ("duration = 10.0", "duration = 60.0\npad = true"),  # the zeros asked for
        ("na = 2\nnb = 2", "na = 100\nnb = 50"),  # 300 parameters, 400 rows
        ('type = "arx"\nna = 2\nnb = 2',  # one candidate the data can hold is enough
         'type = "order-search"\nestimator = "arx"\norders = [2, 200]\n'
         'order_params = ["na", "nb"]'),
        ('type = "arx"\nna = 2\nnb = 2',  # no initial conditions estimated: every sample a row
         'type = "oe"\nnb = 90\nnf = 90\ninitial_condition = "zero"'),
        ("nb = 2", 'nb = 2\n[protocols.d]\ninput = "noise"\namplitude = 10.0'),  # at the limit
        ("nb = 2", 'nb = 2\n[tests.d]\ninput = "multisine"\namplitude = 5.0\nband = [0.5, 15]'),
    ],
)  # fmt: skip
def test_values_the_runs_take_are_still_taken(mini_study, old, new):
    load_config(mini_study("mini", replace=[(old, new)]))


def test_the_command_line_refuses_a_bad_delay_in_one_line_before_any_run(
    tmp_path, mini_study, capsys
):
    path = mini_study("mini", replace=[("nb = 2", "nb = 2\n[tests.far]\ndelay = 1e9")])
    store = tmp_path / "never.sqlite"
    code = main(["study", "run", str(path), "--store", str(store), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "[tests.far] delay = 1e+09 s" in err
    assert str(path) in err and not store.exists()


def test_the_command_line_refuses_orders_with_nothing_to_fit_before_any_run(
    tmp_path, mini_study, capsys
):
    path = mini_study("mini", replace=[("na = 2\nnb = 2", "na = 0\nnb = 0")])
    store = tmp_path / "never.sqlite"
    code = main(["study", "run", str(path), "--store", str(store), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "[estimators.arx] na = 0, nb = 0" in err
    assert not store.exists()


def _record(path, acc) -> str:
    """Write a two-column record (time, acceleration in g) at dt = 0.01 s; return its name."""
    import numpy as np

    t = np.arange(len(acc)) * 0.01
    np.savetxt(path, np.column_stack([t, acc]), delimiter=",", header="time,acc (g)", comments="")
    return path.name


def _record_study(mini_study, tmp_path, first, second, mode="delayed"):
    import numpy as np

    t = np.arange(2000) * 0.01
    shapes = {"zeros": 0 * t, "steady": 0 * t + 0.1,
              "motion": 0.1 * np.sin(2 * np.pi * 1.3 * t) * np.exp(-t / 8)}  # fmt: skip
    files = [_record(tmp_path / f"{name}_{i}.csv", shapes[name]) for i, name in
             enumerate((first, second))]  # fmt: skip
    text = f'[records.lab]\nfile = "{files[0]}"\nsecond = "{files[1]}"\n'
    return mini_study(extra=text, replace=[
        ('"elcentro"', '"lab"'), ('"elcentro"', '"lab"'),
        ("duration = 10.0", f'duration = 10.0\nmodes = ["{mode}"]'),
    ])  # fmt: skip


@pytest.mark.parametrize(
    "first, second, mode, match",
    [
        ("zeros", "motion", "delayed",
         r"mini\.toml: \[records\.lab\] file = '.*zeros_0\.csv' is all zeros \(record "
         r"'zeros_0'\): there is no motion to identify from; valid: a record with motion"),
        ("motion", "zeros", "components", r"\[records\.lab\] second = '.*zeros_1\.csv' is all "
                                          r"zeros"),
        ("steady", "motion", "delayed",
         r"\[records\.lab\] file = '.*steady_0\.csv' holds no motion over the 10 s window from "
         r"0 s the study takes of it \(after the baseline correction and the \[data\] band\)"),
    ],
)  # fmt: skip
def test_a_record_without_motion_where_the_study_uses_it_is_refused(
    mini_study, tmp_path, first, second, mode, match
):
    with pytest.raises(ConfigError, match=match):
        load_config(_record_study(mini_study, tmp_path, first, second, mode))


def test_a_record_with_motion_is_taken_and_an_unused_second_component_is_not_read_for_it(
    mini_study, tmp_path
):
    load_config(_record_study(mini_study, tmp_path, "motion", "zeros", "delayed"))


@pytest.mark.parametrize(
    "old, new, words",
    [
        ("nb = 2", 'nb = 2\n[protocols.d]\ninput = "noise"\namplitude = 1e300',
         "[protocols.d] amplitude = 1e+300 g is above 10 g"),
        ("na = 2\nnb = 2", "na = 200\nnb = 200", "[estimators.arx] na = 200, nb = 200 cannot be"),
    ],
)  # fmt: skip
def test_the_command_line_refuses_an_amplitude_or_orders_beyond_the_data_before_any_run(
    tmp_path, mini_study, capsys, old, new, words
):
    path = mini_study("mini", replace=[(old, new)])
    store = tmp_path / "never.sqlite"
    code = main(["study", "run", str(path), "--store", str(store), "--no-progress"])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and words in err and not store.exists()


# ------------------------------------------------------------------ output folders
def test_a_writable_folder_passes_and_keeps_nothing_of_the_check(tmp_path):
    assert check_writable(tmp_path) == tmp_path
    assert check_writable(tmp_path / "new" / "deeper") == tmp_path / "new" / "deeper"
    assert list(tmp_path.iterdir()) == []  # no probe left, no folder made


def test_a_file_where_a_folder_should_be_is_refused(tmp_path):
    (tmp_path / "plain").write_text("x")
    with pytest.raises(OSError, match=r"cannot write into the output folder .*plain/sub: .*plain "
                                      r"is not a folder"):  # fmt: skip
        check_writable(tmp_path / "plain" / "sub")
    with pytest.raises(OSError, match=r"--out .* is a folder; give a file name"):
        check_output(tmp_path, "--out")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_folder_without_write_permission_is_refused(tmp_path):
    folder = tmp_path / "locked"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(OSError, match=r"cannot write into the output folder .*locked"):
            check_writable(folder / "new")
    finally:
        folder.chmod(0o755)


def _failing(code: int, words: str):
    def fail(*args, **kwargs):
        raise OSError(code, words)

    return fail


@pytest.mark.parametrize(
    "patch, words",
    [
        ("fsync", "No space left on device"),  # a full disk refuses the synced block
        ("mkstemp", "Read-only file system"),  # a read-only folder refuses the file
    ],
)
def test_replicate_refuses_a_full_or_read_only_folder_before_any_work(
    tmp_path, monkeypatch, capsys, patch, words
):
    import tempfile

    code = errno.ENOSPC if patch == "fsync" else errno.EROFS
    monkeypatch.setattr(os if patch == "fsync" else tempfile, patch, _failing(code, words))

    def no_work(*args, **kwargs):
        raise AssertionError("replicate started its work before checking its output folder")

    monkeypatch.setattr(registry, "create_plant", no_work)
    out = tmp_path / "results" / "best.npz"
    assert main(["replicate", "--plant", "linear", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err == f"sysid replicate: error: cannot write into the output folder {out.parent}: "\
        f"{words}\n"  # fmt: skip


def test_replicate_refuses_a_plot_path_under_a_file_before_any_work(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(registry, "create_plant", _failing(errno.EIO, "work started"))
    (tmp_path / "plain").write_text("x")
    assert main(["replicate", "--plot", str(tmp_path / "plain" / "fig.png")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "plain: it is not a folder" in err and "work started" not in err
