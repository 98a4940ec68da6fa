"""The command line on bad input: one line, exit 2, nothing half-written."""

from __future__ import annotations

import os

import numpy as np

from sysid.cli import main
from sysid.data import IOData


def test_a_record_too_long_for_memory_is_refused_before_allocating(capsys):
    import time

    start = time.perf_counter()
    code = main(["simulate", "--wave", "kobe", "--plant", "linear", "--duration", "1e9",
                 "--out", "never.npz"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "1e+11 samples" in err and err.count("\n") == 1
    assert time.perf_counter() - start < 10 and not os.path.exists("never.npz")


def test_fit_split_takes_a_sample_index_as_split_does(tmp_path, capsys):
    rng = np.random.default_rng(0)
    data = IOData(u=rng.standard_normal((600, 2)), y=rng.standard_normal((600, 2)), dt=0.01)
    path = data.save(tmp_path / "d.npz")
    assert main(["fit", "--estimator", "arx", "--data", str(path), "--split", "400",
                 "--na", "1", "--nb", "1"]) == 0  # fmt: skip
    assert "the last 200 samples (split at 400)" in capsys.readouterr().out


def test_writing_onto_a_folder_is_one_line_and_exit_2(tmp_path, capsys):
    folder = tmp_path / "out.npz"
    folder.mkdir()
    code = main(["simulate", "--wave", "kobe", "--plant", "linear", "--duration", "5",
                 "--out", str(folder)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("sysid simulate: error:") and err.count("\n") == 1


def test_stale_temporaries_of_a_killed_write_are_removed(tmp_path):
    import time

    from sysid._atomic import atomic_write_text

    target = tmp_path / "f.txt"
    stale = tmp_path / ".f.txt.abc123.tmp"
    stale.write_bytes(b"x" * 1000)
    old = time.time() - 7200
    os.utime(stale, (old, old))
    fresh = tmp_path / ".f.txt.def456.tmp"  # another writer's, still running
    fresh.write_bytes(b"y")
    atomic_write_text(target, "done")
    assert target.read_text() == "done" and not stale.exists() and fresh.exists()


def test_an_estimator_parameter_without_a_value_is_one_line_and_exit_2(tmp_path, capsys):
    rng = np.random.default_rng(0)
    data = IOData(u=rng.standard_normal((300, 1)), y=rng.standard_normal((300, 1)), dt=0.01)
    path = data.save(tmp_path / "d.npz")
    code = main(["fit", "--estimator", "arx", "--data", str(path), "--nb", "2", "--na"])
    err = capsys.readouterr().err
    assert code == 2 and err == "sysid fit: error: parameter --na needs a value (--na VALUE)\n"
    code = main(["fit", "--estimator", "arx", "--data", str(path), "--na", "--nb", "2"])
    err = capsys.readouterr().err
    assert code == 2 and "parameter --na needs a value" in err  # not "unexpected argument '2'"
    code = main(["fit", "--estimator", "arx", "--data", str(path), "stray"])
    err = capsys.readouterr().err
    assert code == 2 and "unexpected argument 'stray'" in err and err.count("\n") == 1


def test_a_plugin_that_takes_a_built_in_name_is_named_in_one_line(monkeypatch, capsys):
    """Other commands and ``--version`` keep working; the ones that need the estimators say who."""
    import functools
    from importlib import metadata

    import pytest

    from sysid import registry

    real = registry._group_entry_points
    clash = metadata.EntryPoint("arx", "evil_plugin:ARX", "shaketable_sysid.estimators")

    @functools.wraps(real)
    def with_plugin(group):
        found = real(group)
        return [*found, ("evil-plugin", clash)] if group == clash.group else found

    monkeypatch.setattr(registry, "_group_entry_points", with_plugin)
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and "shaketable-sysid" in capsys.readouterr().out
    assert main(["plants"]) == 0
    capsys.readouterr()
    assert main(["estimators"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "the plugin 'evil-plugin' registers estimator 'arx'" in err


def test_a_full_disk_while_writing_a_report_is_one_line_naming_the_file(
    tmp_path, monkeypatch, capsys, mini_study
):
    import errno

    from sysid import _atomic
    from sysid.study import load_config, run_study

    store = tmp_path / "s.sqlite"
    run_study(load_config(mini_study("full")), store, n_jobs=1, progress=False)
    capsys.readouterr()

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(_atomic.os, "fsync", full)
    out = tmp_path / "out"
    assert main(["report", str(store), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith("sysid report: error: [Errno 28] No space left on device: ")
    assert str(out) in err
    # nothing half-written: no temporary is left beside the files
    assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
