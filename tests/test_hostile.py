"""Hostile input (issue 15): nothing written outside its folder, no bad input passing silently,
no failing run stopping a study. Each case was a defect on main and is reproduced here.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import sqlite3
import textwrap
import zipfile

import numpy as np
import pytest

from sysid import registry
from sysid.cli import main
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import DataFormatError
from sysid.study import ConfigError, ResultsStore, load_config, run_study

# ---------------------------------------------------------------- security

STUDY = """
[study]
name = "{name}"
[data]
waves = ["elcentro"]
duration = 10.0
[plants.linear]
kind = "linear"
[protocols.seed]
train = "elcentro"
[estimators.arx]
type = "arx"
na = 2
nb = 2
"""


def _config(tmp_path, name="h", extra=""):
    path = tmp_path / "h.toml"
    path.write_text(textwrap.dedent(STUDY.format(name=name)) + textwrap.dedent(extra))
    return path


@pytest.mark.parametrize("name", ["/tmp/owned", "../../../tmp/x", "a/b", "..", "x y", ""])
def test_a_study_name_that_is_a_path_is_refused_when_read(tmp_path, name):
    with pytest.raises(ConfigError, match=r"study name|name must be a non-empty string"):
        load_config(_config(tmp_path, name))


def test_a_store_with_a_hostile_study_name_writes_nothing_outside_out(tmp_path):
    store = tmp_path / "s.sqlite"
    with ResultsStore(store) as db:
        db.add_run("h1", "../../escaped", {"study": "../../escaped"}, [], {}, 0.0, 0.0)
    out = tmp_path / "deep" / "out"
    code = main(["report", str(store), "--out", str(out)])
    assert code == 2
    assert not list(tmp_path.rglob("*escaped*"))


# ------------------------------------------------------- studies and store


class Boom(Estimator):
    """Raises in fit: a run that fails."""

    def __init__(self, when: str = "fit") -> None:
        self.when = when

    def _fit(self, experiments):
        raise np.linalg.LinAlgError("singular matrix (on purpose)")


@pytest.fixture()
def boom():
    registry.register("boom", Boom, overwrite=True)
    yield
    registry.ESTIMATORS.unregister("boom")


def test_a_failing_run_is_recorded_and_the_study_goes_on(tmp_path, boom, capsys):
    path = _config(tmp_path, extra='[estimators.bad]\ntype = "boom"\n')
    store = tmp_path / "s.sqlite"
    df = run_study(load_config(path), store, progress=False)
    assert "arx" in set(df["estimator"]) and "bad" not in set(df["estimator"])
    assert len(df.attrs["failed"]) == 1
    with ResultsStore(store) as db:
        failed = db.failed()
        spec = db.runs().set_index("config_hash").loc[next(iter(failed)), "spec"]
    assert spec["status"] == "failed" and "LinAlgError: singular matrix" in spec["error"]
    # a rerun does not repeat it unless asked
    again = run_study(load_config(path), store, progress=False)
    assert again.attrs["executed"] == 0
    retried = run_study(load_config(path), store, progress=False, retry_failed=True)
    assert retried.attrs["executed"] == 1 and len(retried.attrs["failed"]) == 1
    assert main(["results", "list", "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert "failed" in out and "LinAlgError" in out
    assert main(["report", str(store), "--out", str(tmp_path / "r")]) == 0
    page = (tmp_path / "r" / "h.md").read_text()
    assert "## Failed runs" in page and "bad on linear/seed" in page


def _open_store(path: str) -> None:
    with ResultsStore(path) as db:
        db.finished()


def test_many_processes_creating_one_store_all_succeed(tmp_path):
    ctx = multiprocessing.get_context("fork")
    for trial in range(30):
        path = str(tmp_path / f"race{trial}.sqlite")
        procs = [ctx.Process(target=_open_store, args=(path,)) for _ in range(4)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(60)
        assert [p.exitcode for p in procs] == [0, 0, 0, 0], trial
        _open_store(path)


def _killed_during_creation(path: str) -> None:
    con = sqlite3.connect(path, isolation_level=None)
    con.execute("BEGIN EXCLUSIVE")
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute("CREATE TABLE runs (x)")
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_store_killed_during_creation_or_empty_is_new(tmp_path):
    path = tmp_path / "killed.sqlite"
    p = multiprocessing.get_context("fork").Process(target=_killed_during_creation, args=(path,))
    p.start()
    p.join(30)
    assert p.exitcode == -signal.SIGKILL
    _open_store(str(path))  # usable: the uncommitted creation was rolled back
    empty = tmp_path / "empty.sqlite"
    empty.write_bytes(b"")
    _open_store(str(empty))
    with ResultsStore(empty) as db:
        assert db.finished() == set()


def test_a_mistyped_store_is_not_created_by_reading_commands(tmp_path, capsys):
    missing = tmp_path / "no" / "such.sqlite"
    assert main(["results", "list", "--store", str(missing)]) == 2
    assert main(["report", str(missing), "--out", str(tmp_path / "r")]) == 2
    assert "no such results store" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_export_of_an_unknown_study_writes_nothing(tmp_path, capsys):
    store = tmp_path / "s.sqlite"
    run_study(load_config(_config(tmp_path)), store, progress=False)
    out = tmp_path / "x.csv"
    assert main(["results", "export", str(out), "--store", str(store), "--study", "nope"]) == 2
    assert "holds no study 'nope'" in capsys.readouterr().err and not out.exists()


# ------------------------------------------------------------ input files


def _data(n=50):
    rng = np.random.default_rng(0)
    return IOData(u=rng.standard_normal((n, 2)), y=rng.standard_normal((n, 2)), dt=0.01)


def test_corrupt_npz_files_are_data_format_errors(tmp_path):
    good = _data().save(tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    renamed = tmp_path / "array.npz"
    with open(renamed, "wb") as fh:
        np.save(fh, np.zeros(3))
    for path in (truncated, empty, renamed):
        with pytest.raises(DataFormatError, match=str(path.name)):
            IOData.load(path)
    bad_dt = tmp_path / "dt.npz"
    with zipfile.ZipFile(good) as z:
        arrays = {n[:-4]: np.load(z.open(n), allow_pickle=False) for n in z.namelist()}
    arrays["dt"] = np.array([0.01, 0.02])
    np.savez(bad_dt, **arrays)
    with pytest.raises(DataFormatError, match=r"dt.npz: dt must be one number"):
        IOData.load(bad_dt)
    arrays["dt"] = np.array(0.01)
    arrays["units"] = np.array('["m", "s"]')
    np.savez(bad_dt, **arrays)
    with pytest.raises(DataFormatError, match=r"dt.npz: units must be a JSON object"):
        IOData.load(bad_dt)


def test_bad_csv_tags_name_the_file(tmp_path):
    data = _data()
    path = data.save(tmp_path / "run.csv")
    text = path.read_text()
    for old, new, match in (
        ("# dt = 0.01", "# dt = fast", r"run.csv: the '# dt' tag 'fast' is not a number"),
        ("# meta = {", "# meta = {oops", r"run.csv: the '# meta' tag is not valid JSON"),
    ):
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(DataFormatError, match=match):
            IOData.load(path)


def test_a_csv_cut_at_a_row_boundary_or_with_a_repeated_column_is_refused(tmp_path):
    path = _data(50).save(tmp_path / "run.csv")
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-10]))
    with pytest.raises(DataFormatError, match=r"run.csv: 40 rows where the header says 50"):
        IOData.load(path)
    dup = tmp_path / "dup.csv"
    dup.write_text("time,a,a,y\n0,1,2,3\n0.1,1,2,3\n")
    with pytest.raises(DataFormatError, match=r"dup.csv: repeated column names \['a'\]"):
        IOData.load(dup, inputs=["a"], outputs=["y"])


def test_a_csv_dt_tag_that_disagrees_with_its_time_column_is_refused(tmp_path):
    path = _data().save(tmp_path / "run.csv")
    path.write_text(path.read_text().replace("# dt = 0.01", "# dt = 0.02", 1))
    with pytest.raises(DataFormatError, match=r"differs from dt = 0.02"):
        IOData.load(path)


def test_complex_data_are_refused():
    with pytest.raises(ValueError, match=r"u is complex"):
        IOData(u=np.ones((5, 1)) * (1 + 1j), y=np.ones((5, 1)), dt=0.1)


def test_predict_refuses_swapped_channels():
    from estimators.arx import ARX

    data = _data(400)
    named = data.replace(input_names=("ref1", "ref2"), output_names=("acc1", "acc2"))
    model = ARX(na=1, nb=1).fit(named)
    swapped = named.replace(u=named.u[:, ::-1], input_names=("ref2", "ref1"))
    with pytest.raises(
        ValueError, match=r"inputs \('ref2', 'ref1'\) .* fitted on \('ref1', 'ref2'\)"
    ):
        model.predict(swapped)
    model.predict(named)  # the same names: fine


# ------------------------------------------------------------------ configs

DESIGNED = """
[protocols.designed]
input = "multisine"
{setting}
"""


@pytest.mark.parametrize(
    "setting, match",
    [
        ("duration = -20", r"\[protocols.designed\] duration must be a number > 0; got -20"),
        ('amplitude = "big"', r"\[protocols.designed\] amplitude must be a number > 0"),
        ("band = [20, 1]", r"\[protocols.designed\] band must be \[low, high\] Hz"),
        ("band = [1, 80]", r"band must be \[low, high\] Hz with 0 <= low <= high <= 50"),
        ("levels = [-0.5, 1]", r"\[protocols.designed\] levels must be \[low, high\]"),
    ],
)
def test_designed_input_settings_are_checked_when_read(tmp_path, setting, match):
    path = _config(tmp_path, extra=DESIGNED.format(setting=setting))
    with pytest.raises(ConfigError, match=match):
        load_config(path)


@pytest.mark.parametrize(
    "old, new, match",
    [
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsnr_db = [nan]', r"must be finite numbers"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsnr_db = 20',
         r"\[data\] snr_db must be a list \(e.g. snr_db = \[20\]\)"),
        ('waves = ["elcentro"]', 'waves = ["elcentro"]\nsnr_db = "none"', r"snr_db must be a list"),
        ('name = "h"', 'name = "h"\nseeds = 0', r"\[study\] seeds must be a list of integers"),
        ('name = "h"', 'name = "h"\nseeds = []', r"seeds is empty"),
        ("na = 2", "na = 5000", r"\[estimators.arx\] na = 5000 is not shorter than half"),
        ("na = 2", "na = -1", r"\[estimators.arx\] na must be non-negative"),
    ],
)  # fmt: skip
def test_config_values_are_checked_before_any_work(tmp_path, old, new, match):
    path = _config(tmp_path)
    path.write_text(path.read_text().replace(old, new, 1))
    store = tmp_path / "never.sqlite"
    with pytest.raises(ConfigError, match=match):
        run_study(load_config(path), store, progress=False)
    assert not store.exists()


# --------------------------------------------------------------- the CLI


def test_a_record_too_long_for_memory_is_refused_before_allocating(capsys):
    import time

    start = time.perf_counter()
    code = main(["simulate", "--wave", "kobe", "--plant", "linear", "--duration", "1e9",
                 "--out", "never.npz"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "1e+11 samples" in err and err.count("\n") == 1
    assert time.perf_counter() - start < 10 and not os.path.exists("never.npz")


def test_fit_split_takes_a_sample_index_as_split_does(tmp_path, capsys):
    data = _data(600)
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


# ------------------------------------------------------------------- LSTM


@pytest.fixture(scope="module")
def lstm_file(tmp_path_factory):
    torch = pytest.importorskip("torch")
    from estimators.lstm import LSTM
    from sysid.testing import conformance_data

    est = LSTM(epochs=2, window=40, stride=20, hidden_size=6, init_window=5, verbose=False)
    path = est.fit(conformance_data()).save(tmp_path_factory.mktemp("lstm") / "m.pt")
    return torch, LSTM, path


def _rewrite(torch, src, dst, change):
    payload = torch.load(src, weights_only=True)
    change(payload)
    torch.save(payload, dst)
    return dst


def test_lstm_files_with_bad_weights_or_configs_are_refused(lstm_file, tmp_path):
    import json as _json

    torch, LSTM, good = lstm_file
    LSTM.load(good)  # the file as saved loads

    def nan_weight(p):
        key = next(iter(p["state_dict"]))
        p["state_dict"][key] = p["state_dict"][key].clone().fill_(float("nan"))

    def flipped(p):
        key = next(iter(p["state_dict"]))
        w = p["state_dict"][key].clone()
        w.view(-1)[0] += 1e-3  # a small change: a bit flip's kind
        p["state_dict"][key] = w

    def nan_scaler(p):
        c = _json.loads(p["config"])
        c["input_scaler"]["scale"][0] = float("nan")
        p["config"] = _json.dumps(c)

    def extra_key(p):
        c = _json.loads(p["config"])
        c["surprise"] = 1
        p["config"] = _json.dumps(c)

    def wrong_type(p):
        c = _json.loads(p["config"])
        c["input_names"] = 7
        p["config"] = _json.dumps(c)

    for change, match in (
        (nan_weight, "checksum"),
        (flipped, "checksum differs from the one saved"),
        (nan_scaler, "input_scaler holds values that are not finite"),
        (extra_key, r"unexpected keys \['surprise'\]"),
        (wrong_type, "configuration is not what shaketable-sysid writes"),
    ):
        bad = _rewrite(torch, good, tmp_path / f"{change.__name__}.pt", change)
        with pytest.raises(DataFormatError, match=match):
            LSTM.load(bad)


def test_lstm_divergence_is_caught_before_the_loss_is_infinite():
    pytest.importorskip("torch")
    from estimators.lstm import LSTM, TrainingDivergedError
    from sysid.testing import conformance_data

    est = LSTM(epochs=20, lr=1e6, grad_clip=None, window=40, stride=20, hidden_size=6,
               init_window=5, verbose=False)  # fmt: skip
    with pytest.raises(TrainingDivergedError, match=r"times its first value"):
        est.fit(conformance_data())


def _run_in_child(path: str, store: str, queue) -> None:
    df = run_study(load_config(path), store, progress=False, collect=False)
    queue.put(df.attrs["executed"])


def test_two_studies_on_one_store_do_each_run_once(tmp_path):
    path = _config(tmp_path, extra='[estimators.rls]\ntype = "rls"\nna = 2\nnb = 2\n')
    store = tmp_path / "shared.sqlite"
    ResultsStore(store).close()
    n = len(__import__("sysid.study", fromlist=["expand"]).expand(load_config(path)))
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_run_in_child, args=(str(path), str(store), queue)) for _ in range(2)
    ]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    executed = [queue.get(timeout=5) for _ in procs]
    assert [p.exitcode for p in procs] == [0, 0]
    assert sum(executed) == n  # every run once, none twice
    with ResultsStore(store) as db:
        assert len(db.finished()) == n


@pytest.mark.slow
def test_no_worker_outlives_a_killed_parallel_study(tmp_path):
    import subprocess
    import sys
    import time

    psutil = pytest.importorskip("psutil")
    extra = '[estimators.lstm]\ntype = "lstm"\nepochs = 400\nstride = 4\n'
    path = _config(tmp_path, extra=extra + '[estimators.lstm2]\ntype = "lstm"\nepochs = 400\n')
    proc = subprocess.Popen(
        [sys.executable, "-m", "sysid.cli", "study", "run", str(path), "--store",
         str(tmp_path / "p.sqlite"), "--n-jobs", "2", "--no-progress"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    parent = psutil.Process(proc.pid)
    workers: list = []
    deadline = time.time() + 120
    while time.time() < deadline and len(workers) < 2:
        time.sleep(0.5)
        workers = [c for c in parent.children(recursive=True) if "python" in c.name().lower()]
    assert len(workers) >= 2, "the study started no workers"
    time.sleep(3)  # the workers are fitting
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    time.sleep(10)
    alive = [w.pid for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
    assert alive == []


def test_bad_mat_notes_and_tstart_name_the_file(tmp_path):
    import scipy.io

    path = tmp_path / "bad.mat"
    scipy.io.savemat(path, {"u": np.zeros((5, 1)), "y": np.zeros((5, 1)), "Ts": 0.1,
                            "Notes": "not json"})  # fmt: skip
    with pytest.raises(DataFormatError, match=r"bad.mat: Notes is not valid JSON"):
        IOData.load(path)
    scipy.io.savemat(path, {"u": np.zeros((5, 1)), "y": np.zeros((5, 1)), "Ts": 0.1,
                            "Tstart": [1.0, 2.0]})  # fmt: skip
    with pytest.raises(DataFormatError, match=r"bad.mat: Tstart must be one number"):
        IOData.load(path)


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@FUZZ
@given(blob=st.binary(max_size=600), suffix=st.sampled_from([".npz", ".csv", ".mat"]))
def test_any_bytes_load_or_fail_with_a_data_format_error(tmp_path, blob, suffix):
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(blob)
    try:
        IOData.load(path)
    except DataFormatError as exc:
        assert str(path) in str(exc)


SPELLINGS = ["/s^2", "/s2", "/sec/sec", "/s/s"]


@FUZZ
@given(
    body=st.lists(st.floats(-1e3, 1e3, allow_nan=False), min_size=2, max_size=30),
    prefix=st.sampled_from(["cm", "mm", "m"]),
    spelling=st.sampled_from(SPELLINGS),
)
def test_the_unit_of_a_column_label_is_read_exactly(tmp_path, body, prefix, spelling):
    from sysid import waves

    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{v!r}" for i, v in enumerate(body))
    path.write_text(f"time,acc ({prefix}{spelling})\n{rows}\n")
    factor = {"cm": 0.01, "mm": 0.001, "m": 1.0}[prefix]
    np.testing.assert_allclose(waves.read(path).acc, np.array(body) * factor)


@pytest.mark.parametrize("table", ["plants", "protocols", "estimators"])
def test_every_name_that_reaches_a_file_name_is_checked(tmp_path, table):
    old = {"plants": "[plants.linear]", "protocols": "[protocols.seed]",
           "estimators": "[estimators.arx]"}[table]  # fmt: skip
    path = _config(tmp_path)
    text = path.read_text().replace(old, old.replace(old.split(".")[1][:-1], '"../x"'), 1)
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"\[{table}\] name '../x' is not allowed"):
        load_config(path)
