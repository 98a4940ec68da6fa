"""What a results store vouches for: digests checked on every read, a study's completeness said,
damaged files named, and every stop a clean one."""

from __future__ import annotations

import os
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from sysid.cli import main
from sysid.study import RefusedRunsError, ResultsStore, expand, load_config, run_study
from sysid.study.store import ResultsStoreError
from tests.conftest import mini_study_text

TIMES = ["fit_seconds", "predict_seconds"]
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def stored(tmp_path_factory):
    """The mini study (two seeds at 30 dB: 6 runs) run once into a store; tests take copies."""
    folder = tmp_path_factory.mktemp("stored")
    config = folder / "m.toml"
    config.write_text(mini_study_text("m", replace=[
        ('name = "m"\n', 'name = "m"\nseeds = [0, 1]\n'), ('[data]\n', '[data]\nsnr_db = [30.0]\n'),
    ]))  # fmt: skip
    store = folder / "s.sqlite"
    frame = run_study(load_config(config), store, n_jobs=1, progress=False)
    return config, store, frame


@pytest.fixture()
def store(stored, tmp_path):
    _, original, _ = stored
    copy = tmp_path / "s.sqlite"
    shutil.copy(original, copy)
    return copy


def _edit(path: Path, sql: str, *params: object) -> int:
    with sqlite3.connect(path) as conn:
        return conn.execute(sql, params).rowcount


def _hashes(path: Path) -> list[str]:
    with sqlite3.connect(path) as conn:
        return [r[0] for r in conn.execute("SELECT config_hash FROM runs ORDER BY finished")]


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# --------------------------------------------------------------- tampering
TAMPERING = {
    "a value": "UPDATE results SET value = -999 WHERE rowid IN "
    "(SELECT rowid FROM results WHERE config_hash = ? LIMIT 1)",
    "a run's rows deleted": "DELETE FROM results WHERE config_hash = ?",
    "some rows deleted": "DELETE FROM results WHERE rowid IN "
    "(SELECT rowid FROM results WHERE config_hash = ? LIMIT 3)",
    "the study renamed in its rows": "UPDATE results SET study = 'x' WHERE config_hash = ?",
    "the study renamed in its entry": "UPDATE runs SET study = 'x' WHERE config_hash = ?",
    "its timings edited": "UPDATE runs SET fit_seconds = 1 WHERE config_hash = ?",
    "its code version edited": "UPDATE runs SET code = 'other' WHERE config_hash = ?",
    "its versions edited": "UPDATE results SET versions = '{}' WHERE config_hash = ?",
    "its entry deleted, rows kept": "DELETE FROM runs WHERE config_hash = ?",
}


@pytest.mark.parametrize("how", list(TAMPERING))
def test_a_tampered_run_is_refused_by_every_read(store, how):
    key = _hashes(store)[-1]  # the ARX run of the last seed
    assert _edit(store, TAMPERING[how], key) >= 1
    with ResultsStore(store, create=False) as db:
        for read in (db.runs, db.results, db.versions):
            with pytest.raises(RefusedRunsError, match=key[:12]):
                read()
    with ResultsStore(store, create=False, partial=True) as db:
        assert [r.config_hash for r in db.refused()] == [key]
        assert key not in {r.config_hash for r in db.runs()}
        assert key not in set(db.results()["config_hash"])


def test_an_untouched_store_vouches_for_every_run(stored):
    _, store, frame = stored
    with ResultsStore(store, create=False) as db:
        assert db.refused() == []
        assert len(db.runs()) == len(_hashes(store)) == 6
        pd.testing.assert_frame_equal(db.results(), frame)
        assert db.completeness("m").complete


def test_tampered_arrays_are_refused_when_read(store):
    key = _hashes(store)[-1]
    _edit(store, "UPDATE artifacts SET data = randomblob(200) WHERE config_hash = ?", key)
    with ResultsStore(store, create=False) as db:
        with pytest.raises(ResultsStoreError, match=r"arrays of run .* do not match their digest"):
            db.artifacts(key)


def test_the_commands_name_a_tampered_run_and_partial_reports_the_rest(store, capsys, tmp_path):
    key = _hashes(store)[-1]
    _edit(store, TAMPERING["a value"], key)
    out = tmp_path / "export.csv"
    assert main(["results", "export", str(out), "--store", str(store)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert key[:12] in line and "--partial" in line and not out.exists()
    assert main(["results", "export", str(out), "--store", str(store), "--partial"]) == 0
    err = capsys.readouterr().err
    assert "were left out" in err and key[:12] in err
    assert key not in set(pd.read_csv(out)["config_hash"])
    assert main(["results", "list", "--store", str(store)]) == 1
    listed = capsys.readouterr()
    assert f"REFUSED {key}: its result rows were changed" in listed.out
    assert "do not match their digest" in _one_line(listed.err)


def test_a_rerun_replaces_a_tampered_run_with_the_same_rows(stored, store):
    config, _, frame = stored
    key = _hashes(store)[-1]
    _edit(store, TAMPERING["some rows deleted"], key)
    with pytest.warns(RuntimeWarning, match="do not match their digest and are run again"):
        again = run_study(load_config(config), store, n_jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.drop(columns=TIMES), frame.drop(columns=TIMES))


# ----------------------------------------------------------- completeness
def test_a_store_alone_says_what_it_lacks_and_who_claims_it(stored, store):
    import socket

    hashes = _hashes(store)
    for key in hashes[-3:]:  # three runs lost; two claimed by live processes, one expired
        _edit(store, "DELETE FROM results WHERE config_hash = ?", key)
        _edit(store, "DELETE FROM runs WHERE config_hash = ?", key)
    with ResultsStore(store) as db:
        db.claim(hashes[-3:-1], "live")
        db.claim(hashes[-1:], "gone")
    _edit(store, "UPDATE claims SET pid = 999999999, host = ? WHERE owner = 'gone'",
          socket.gethostname())  # fmt: skip
    with ResultsStore(store, create=False) as db:
        c = db.completeness("m")
    assert (c.planned, c.held, len(c.lacking), len(c.live), len(c.expired)) == (6, 3, 3, 2, 1)
    assert "holds 3 of the 6 runs" in c.text() and "2 claimed by a live process" in c.text()


def test_a_report_of_an_incomplete_store_refuses_unless_partial(store, tmp_path, capsys):
    key = _hashes(store)[-1]
    _edit(store, "DELETE FROM results WHERE config_hash = ?", key)
    _edit(store, "DELETE FROM runs WHERE config_hash = ?", key)
    out = tmp_path / "report"
    assert main(["report", str(store), "--out", str(out)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "holds 5 of the 6 runs" in line and "1 by no process" in line and "--partial" in line
    assert not out.exists()  # nothing written, not even the folder


@pytest.mark.slow
def test_a_partial_report_says_so_at_its_top(store, tmp_path, capsys):
    key = _hashes(store)[-1]
    _edit(store, TAMPERING["a value"], key)
    out = tmp_path / "report"
    assert main(["report", str(store), "--out", str(out), "--partial"]) == 0
    page = (out / "m.md").read_text()
    top = page.split("## Findings")[0]
    assert "**A partial study.**" in top and "holds 5 of the 6 runs" in top
    assert "1 stored run(s) refused" in top and key[:12] in top


@pytest.mark.slow
def test_a_complete_report_says_it_holds_every_run(stored, tmp_path, capsys):
    _, store, _ = stored
    assert main(["report", str(store), "--out", str(tmp_path / "r")]) == 0
    top = (tmp_path / "r" / "m.md").read_text().split("## Findings")[0]
    assert "holds every one of the study's 6 planned runs" in top
    page = (tmp_path / "r" / "m.md").read_text()
    assert "_sections.md" not in page  # no sections added: no link to a page not written
    for text in page, (tmp_path / "r" / "m_setup.md").read_text():
        assert "seed-budget" not in text and "LSTM" not in text  # no network in this study


@pytest.mark.slow
def test_failed_fits_are_said_at_the_top_and_a_study_of_none_is_refused(
    stored, tmp_path, monkeypatch
):
    from estimators.arx import ARX
    from sysid.report import compute_report

    config, _, _ = stored
    text = config.read_text() + '[estimators.arx4]\ntype = "arx"\nna = 4\nnb = 4\n'
    (tmp_path / "two.toml").write_text(text)
    real = ARX._fit

    def fails_at_order_four(self, experiments):
        if self.na == 4:
            raise RuntimeError("the fit broke")
        return real(self, experiments)

    monkeypatch.setattr(ARX, "_fit", fails_at_order_four)
    store = tmp_path / "s.sqlite"
    run_study(load_config(tmp_path / "two.toml"), store, n_jobs=1, progress=False)
    held = compute_report(store).holdings
    assert "every one of the study's 8 planned runs" in held
    assert "2 of them failed" in held and "the protocol `seed`" in held

    def fails(self, experiments):
        raise RuntimeError("every fit broke")

    monkeypatch.setattr(ARX, "_fit", fails)
    none = tmp_path / "none.sqlite"
    run_study(load_config(tmp_path / "two.toml"), none, n_jobs=1, progress=False)
    with pytest.raises(ValueError, match=r"every fit of study 'm' failed \(4 runs; the first"):
        compute_report(none)


def test_a_claim_dated_in_the_future_is_invalid(tmp_path):
    with ResultsStore(tmp_path / "s.sqlite") as db:
        db.claim(["a"], "other")
        with db._conn:
            db._conn.execute("UPDATE claims SET started = ?", (time.time() + 1e12,))
        table = db.claims()
        assert table["state"].tolist() == ["dated in the future: invalid"]
        assert table["age s"].isna().all()  # never a negative age
        assert db.claim(["a"], "me") == ["a"]  # it blocks nothing


# --------------------------------------------------------------- damage
def _damage(path: Path, pages: int = 10) -> None:
    size = path.stat().st_size
    with path.open("r+b") as fh:
        for i in range(pages):
            fh.seek(4096 * (2 + i * max(1, size // 4096 // (pages + 2))))
            fh.write(os.urandom(4096))


@pytest.mark.parametrize(
    "command",
    [["results", "list"], ["results", "export", "x.csv"], ["report"], ["results", "claims"]],
    ids=lambda c: " ".join(c[:2]),
)
def test_a_damaged_store_is_one_line_naming_the_file(store, command, capsys, tmp_path):
    _damage(store)
    args = [*command, "--store", str(store)] if command[0] == "results" else [*command, str(store)]
    if command == ["report"]:
        args += ["--out", str(tmp_path / "r")]
    with pytest.MonkeyPatch.context() as mp:
        mp.chdir(tmp_path)
        assert main(args) == 2
    line = _one_line(capsys.readouterr().err)
    assert str(store) in line and ("damaged" in line or "not a readable" in line)


def test_a_study_on_a_damaged_store_is_one_line(stored, store, capsys):
    config, _, _ = stored
    _damage(store)
    assert main(["study", "run", str(config), "--store", str(store), "--no-progress"]) == 2
    assert str(store) in _one_line(capsys.readouterr().err)


def test_a_store_in_a_read_only_folder_is_said_to_be_read_only(tmp_path, stored, capsys):
    if os.geteuid() == 0:
        pytest.skip("root writes into read-only folders")
    config, _, _ = stored
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        assert main(["study", "run", str(config), "--store", str(folder / "s.sqlite")]) == 2
    finally:
        folder.chmod(0o755)
    assert "is read-only" in _one_line(capsys.readouterr().err)


def test_a_read_only_folder_is_named_before_the_store_is_opened(tmp_path, monkeypatch):
    """As root ignores permissions, the check is of what the folder says (os.access)."""
    from sysid.study import storefile

    monkeypatch.setattr(storefile.os, "access", lambda path, mode: False)
    with pytest.raises(ResultsStoreError, match="is read-only"):
        ResultsStore(tmp_path / "new.sqlite")
    assert not (tmp_path / "new.sqlite").exists()


# ------------------------------------------------------------ clean stops
def test_n_jobs_beyond_the_machine_is_capped_with_a_warning(stored, tmp_path):
    from sysid.study.runner import usable_jobs

    with pytest.warns(RuntimeWarning, match="n_jobs = 100000 asks for more worker processes"):
        assert usable_jobs(100000, 4) == min(os.cpu_count() or 1, 4)
    assert usable_jobs(-1, 1) == 1 and usable_jobs(1, 50) == 1
    with pytest.raises(ValueError, match="n_jobs must be a positive number"):
        usable_jobs(0, 3)


def test_a_full_disk_during_a_report_leaves_the_folder_as_it_was(stored, tmp_path, monkeypatch):
    import errno

    from sysid.report import write as report_write

    _, store, _ = stored
    out = tmp_path / "r"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    written = []

    def full(path, text):
        if len(written) >= 2:
            raise OSError(errno.ENOSPC, "No space left on device", str(path))
        written.append(path)
        return report_write.atomic_write_bytes(path, text.encode())

    monkeypatch.setattr(report_write, "atomic_write_text", full)
    with pytest.raises(OSError, match="No space left"):
        report_write.write_report(store, out)
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def _study_process(config: Path, store: Path, tmp_path: Path) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(
        [sys.executable, "-m", "sysid.cli", "study", "run", str(config), "--store", str(store),
         "--no-progress", "--native-numerics"],
        cwd=tmp_path, env=env, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_a_stopped_study_says_how_many_runs_are_stored_and_resumes(stored, tmp_path, sig):
    config, _, _ = stored
    slow = tmp_path / "slow.toml"
    seeds = ", ".join(str(k) for k in range(12))  # long enough to be stopped midway under load
    slow.write_text(config.read_text().replace("seeds = [0, 1]", f"seeds = [{seeds}]"))
    store = tmp_path / "s.sqlite"
    proc = _study_process(slow, store, tmp_path)
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        time.sleep(0.5)
        if store.exists():
            with sqlite3.connect(store) as conn:
                if conn.execute("SELECT count(*) FROM runs").fetchone()[0] >= 2:
                    break
    assert proc.poll() is None, "the study ended before it could be stopped"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (130 if sig == signal.SIGINT else 143), err
    line = _one_line(err)
    assert "runs of study 'm' are stored in" in line and "the same command resumes" in line
    again = run_study(load_config(slow), store, n_jobs=1, progress=False)
    complete = run_study(load_config(slow), tmp_path / "fresh.sqlite", n_jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.drop(columns=TIMES), complete.drop(columns=TIMES))
    assert again.attrs["runs"] == len(expand(load_config(slow)))


# ------------------------------------------------------ what a reviewer broke
def test_every_read_of_the_digests_is_one_snapshot(store, monkeypatch):
    """The scan reads rows, arrays and runs in one read transaction: a run another process
    commits meanwhile is never seen half (rows without its entry, or the reverse)."""
    from sysid.study import integrity

    seen = []
    scan = integrity.Integrity._scan

    def watched(self, study):
        seen.append(self._conn.in_transaction)
        return scan(self, study)

    monkeypatch.setattr(integrity.Integrity, "_scan", watched)
    with ResultsStore(store, create=False) as db:
        db.results()
        db.runs()
    assert seen and all(seen)


def test_an_export_or_a_report_never_overwrites_its_store(stored, tmp_path, capsys):
    _, original, _ = stored
    store = tmp_path / "m_results.csv.gz"  # a store named as a report file
    shutil.copy(original, store)
    before = store.read_bytes()
    assert main(["results", "export", str(store), "--store", str(store)]) == 2
    assert "must end in .csv or .parquet" in _one_line(capsys.readouterr().err)
    copy = tmp_path / "s.csv"
    shutil.copy(original, copy)
    assert main(["results", "export", str(copy), "--store", str(copy)]) == 2
    assert "is the results store itself" in _one_line(capsys.readouterr().err)
    assert main(["report", str(store), "--out", str(tmp_path)]) == 2
    assert "is the file this command reads" in _one_line(capsys.readouterr().err)
    assert store.read_bytes() == before and not list(tmp_path.glob(".sysid-staging-*"))


def test_an_edited_or_deleted_plan_makes_no_report_complete(store, tmp_path, capsys):
    key = _hashes(store)[-1]
    _edit(store, "UPDATE plans SET runs = (SELECT json_group_array(value) FROM json_each(runs) "
                 "WHERE json_extract(value, '$[0]') != ?)", key)  # fmt: skip
    for table in ("results", "runs", "artifacts"):
        _edit(store, f"DELETE FROM {table} WHERE config_hash = ?", key)
    assert main(["report", str(store), "--out", str(tmp_path / "r")]) == 2
    assert "plan of study 'm' is damaged" in _one_line(capsys.readouterr().err)
    _edit(store, "DELETE FROM plans")
    assert main(["report", str(store), "--out", str(tmp_path / "r")]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "no plan of the study" in line and "--partial" in line


def test_damaged_or_missing_arrays_are_refused_and_run_again(stored, store):
    config, _, frame = stored
    hashes = _hashes(store)
    _edit(store, "UPDATE artifacts SET data = randomblob(500) WHERE config_hash = ?", hashes[-1])
    _edit(store, "DELETE FROM artifacts WHERE config_hash = ?", hashes[-2])
    with ResultsStore(store, create=False) as db:
        why = {r.config_hash: r.reason for r in db.refused()}
    assert why == {hashes[-1]: "its arrays were changed or damaged after it was stored",
                   hashes[-2]: "its arrays are missing"}  # fmt: skip
    with pytest.warns(RuntimeWarning, match="2 stored run.s. do not match"):
        again = run_study(load_config(config), store, n_jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.drop(columns=TIMES), frame.drop(columns=TIMES))


def test_rows_of_no_run_are_refused_and_removed_by_the_study(stored, store, capsys):
    config, _, frame = stored
    rows = "('m', 'deadbeef', 'rmse_db', -500), ('m', NULL, 'rmse_db', -1)"
    _edit(store, f"INSERT INTO results (study, config_hash, metric, value) VALUES {rows}")
    assert main(["results", "list", "--store", str(store)]) == 1
    out = capsys.readouterr().out
    assert "REFUSED deadbeef: 1 result rows without a stored run" in out and "REFUSED None" in out
    with pytest.warns(RuntimeWarning, match="2 result rows of study 'm' belonged to no stored"):
        again = run_study(load_config(config), store, n_jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.drop(columns=TIMES), frame.drop(columns=TIMES))


@pytest.mark.parametrize("started", ["'abc'", "NULL", "1e308"])
def test_a_claim_row_that_holds_no_valid_time_blocks_nothing(tmp_path, started, capsys):
    path = tmp_path / "s.sqlite"
    with ResultsStore(path) as db:
        db.claim(["a"], "other")
    _edit(path, f"UPDATE claims SET started = {started}, pid = 99999999999999")
    assert main(["results", "claims", "--store", str(path)]) == 0
    assert "invalid" in capsys.readouterr().out
    with ResultsStore(path) as db:
        assert db.claim(["a"], "me") == ["a"]


def test_an_unfinished_write_is_said_to_be_one_not_damage(store, capsys):
    code = (
        "import os, sqlite3, sys\n"
        "c = sqlite3.connect(sys.argv[1], isolation_level=None)\n"
        "c.execute('PRAGMA cache_size = 1'); c.execute('BEGIN')\n"
        "c.execute('UPDATE results SET value = value + 1')\n"
        "os._exit(9)\n"
    )
    subprocess.run([sys.executable, "-c", code, str(store)], check=False)
    journal = store.with_name(store.name + "-journal")
    if not journal.is_file() or journal.stat().st_size == 0:
        pytest.skip("SQLite kept this write in memory: no hot journal to read")
    assert main(["results", "list", "--store", str(store)]) == 2
    line = _one_line(capsys.readouterr().err)
    assert "unfinished write" in line and "rolls it back" in line


@pytest.mark.slow
def test_a_report_from_the_store_alone_is_of_the_latest_plan(stored, tmp_path):
    from sysid.report import compute_report

    config, original, _ = stored
    store = tmp_path / "s.sqlite"
    shutil.copy(original, store)
    fewer = tmp_path / "fewer.toml"
    fewer.write_text(config.read_text().replace("seeds = [0, 1]", "seeds = [0]"))
    run_study(load_config(fewer), store, n_jobs=1, progress=False)
    report = compute_report(store)
    assert "every one of the study's 3 planned runs" in report.holdings
    assert "also holds 3 runs of earlier configurations" in report.holdings
    assert set(report.runs["seed"]) == {0}


def test_the_rows_digest_depends_on_the_values_alone():
    from sysid.study.integrity import rows_digest

    shared = "ARX" * 3
    one = [(shared, 1.5, None, 2), (shared, -0.0, "x", 3)]
    two = [("".join(["ARX"] * 3), 1.5, None, 2), ("ARXARXARX", -0.0, "x", 3)]
    assert two[0][0] is not two[1][0] and one[0][0] is one[1][0]
    assert rows_digest(one) == rows_digest(two)
    assert rows_digest(one) != rows_digest([(shared, 1.5000000000000002, None, 2), one[1]])
    assert rows_digest(one) != rows_digest(one[::-1])


def test_an_export_reads_everything_before_it_writes(store, tmp_path, capsys):
    """A plan that cannot be read is a warning of the export, said before it writes; a listing
    reads everything before it prints."""
    _edit(store, "UPDATE plans SET digest = 'edited'")
    out = tmp_path / "x.csv"
    assert main(["results", "export", str(out), "--store", str(store)]) == 0
    err = capsys.readouterr().err
    assert out.exists() and "its plan cannot be read" in err and "edited after it was" in err
    assert main(["results", "list", "--store", str(store)]) == 0
    assert "its plan cannot be read" in capsys.readouterr().out


def test_a_stop_before_the_study_runs_says_what_the_store_holds(stored, monkeypatch, capsys):
    """Ctrl-C while the configuration loads: the store's runs are counted, and resuming said."""
    import sysid.study

    config, original, _ = stored

    def interrupted(path):
        raise KeyboardInterrupt

    monkeypatch.setattr(sysid.study, "load_config", interrupted)
    assert main(["study", "run", str(config), "--store", str(original)]) == 130
    line = _one_line(capsys.readouterr().err)
    assert "interrupted: 6 runs are stored in" in line and "the same command resumes" in line


@pytest.mark.slow
def test_a_study_part_reports_the_stores_only_study_when_none_is_named(stored, tmp_path):
    from sysid.reproduce import StudyPart

    _, original, _ = stored
    part = StudyPart(config=ROOT / "plants" / "configs" / "paper.toml", name="mine")
    paths = part.write(original, tmp_path / "r")
    assert (tmp_path / "r" / "mine.md") in paths
