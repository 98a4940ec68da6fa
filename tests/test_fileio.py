"""IOData files: bit-exact round trips through .npz, .csv and .mat; clear errors."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.io
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from sysid import IOData
from sysid.data import MAX_MAGNITUDE
from sysid.exceptions import DataFormatError, RecordWarning


def awkward(n=257, seed=0) -> IOData:
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2)) * np.array([1e-300, 1e140])  # IOData refuses 1e150 and up
    y = rng.standard_normal((n, 3)) / 3.0
    y[0, 0] = -0.0
    y[1, 1] = 5e-324  # subnormal
    return IOData(
        u=u,
        y=y,
        dt=1.0 / 3.0,
        t0=0.1,
        input_names=["ref1", "ref2"],
        output_names=["acc1", "acc2", "acc3"],
        units={"ref1": "m/s^2", "acc2": "m/s^2"},
        meta={"wave": "El Centro", "seed": 7, "pga": 0.3188, "nested": {"a": [1, 2.5]}},
    )


def bit_equal(a: IOData, b: IOData) -> bool:
    return (
        a == b
        and a.u.tobytes() == b.u.tobytes()
        and a.y.tobytes() == b.y.tobytes()
        and np.float64(a.dt).tobytes() == np.float64(b.dt).tobytes()
    )


@pytest.mark.parametrize("suffix", ["npz", "csv", "mat"])
def test_round_trip_is_bit_exact(tmp_path, suffix):
    d = awkward()
    path = d.save(tmp_path / f"run.{suffix}")
    back = IOData.load(path)
    assert bit_equal(d, back)


@settings(max_examples=25, deadline=None)
@given(
    arrays(
        np.float64,
        st.tuples(st.integers(2, 30), st.just(2)),
        elements=st.floats(-MAX_MAGNITUDE, MAX_MAGNITUDE, exclude_min=True, exclude_max=True),
    ),
    st.floats(min_value=1e-6, max_value=10.0),
)
def test_round_trip_any_finite_values(tmp_path_factory, values, dt):
    d = IOData(u=values, y=values[:, ::-1], dt=dt)
    folder = tmp_path_factory.mktemp("rt")
    for suffix in ("npz", "csv", "mat"):
        assert bit_equal(d, IOData.load(d.save(folder / f"x.{suffix}")))


def test_mat_file_has_iddata_fields(tmp_path):
    d = awkward(20)
    path = d.save(tmp_path / "run.mat")
    m = scipy.io.loadmat(path)
    for key in ("y", "u", "Ts", "InputName", "OutputName", "InputUnit", "OutputUnit", "Tstart"):
        assert key in m
    assert m["y"].shape == (20, 3) and m["u"].shape == (20, 2)
    assert float(m["Ts"][0, 0]) == d.dt
    assert [str(x[0]) for x in m["InputName"].ravel()] == ["ref1", "ref2"]


def test_foreign_mat_needs_iddata_variables(tmp_path):
    path = tmp_path / "other.mat"
    scipy.io.savemat(path, {"y": np.zeros((5, 1))})
    with pytest.raises(
        DataFormatError, match=r"lacks the iddata variables u and y; name the channel"
    ):
        IOData.load(path)
    scipy.io.savemat(path, {"y": np.ones((5, 1)), "u": np.zeros((5, 1)), "Ts": 0.5})
    d = IOData.load(path)
    assert d.dt == 0.5 and d.input_names == ("u1",)


def test_npz_is_loaded_without_pickle(tmp_path):
    path = tmp_path / "evil.npz"
    np.savez(
        path,
        u=np.zeros(3),
        y=np.zeros(3),
        dt=np.array(0.1),
        t0=np.array(0.0),
        input_names=np.array([object()], dtype=object),
        output_names=np.array(["y1"]),
        units=np.array("{}"),
        meta=np.array("{}"),
    )
    with pytest.raises(DataFormatError, match="pickled objects"):
        IOData.load(path)
    np.savez(tmp_path / "partial.npz", u=np.zeros(3))
    with pytest.raises(DataFormatError, match="missing arrays"):
        IOData.load(tmp_path / "partial.npz")


def test_foreign_csv_with_time_column(tmp_path):
    path = tmp_path / "lab.csv"
    path.write_text("# exported by a controller\ntime,ref,acc\n0.0,1,2\n0.01,3,4\n0.02,5,6\n")
    d = IOData.load(path, inputs=["ref"], outputs=["acc"])
    assert d.dt == pytest.approx(0.01)
    np.testing.assert_array_equal(d.u[:, 0], [1, 3, 5])
    with pytest.raises(DataFormatError, match="which columns are inputs"):
        IOData.load(path)
    with pytest.raises(DataFormatError, match=r"outputs \['nope'\] are not columns"):
        IOData.load(path, inputs=["ref"], outputs=["nope"])


def test_csv_errors_name_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,ref,acc\n0.0,1,2\n0.01,x,4\n")
    with pytest.raises(DataFormatError, match=r"bad.csv, line 3: 'x' is not a number"):
        IOData.load(bad, inputs=["ref"], outputs=["acc"])
    short = tmp_path / "short.csv"
    short.write_text("time,ref,acc\n0.0,1,2\n0.01,3\n")
    with pytest.raises(DataFormatError, match=r"short.csv, line 3: 2 columns where 3"):
        IOData.load(short, inputs=["ref"], outputs=["acc"])
    jump = tmp_path / "jump.csv"
    jump.write_text("time,ref,acc\n0.0,1,2\n0.01,3,4\n0.05,5,6\n")
    with pytest.raises(DataFormatError, match=r"jump.csv, line 4: time step"):
        IOData.load(jump, inputs=["ref"], outputs=["acc"])


def test_unknown_format_and_missing_file(tmp_path):
    d = awkward(5)
    with pytest.raises(ValueError, match="cannot tell the file format"):
        d.save(tmp_path / "run.xlsx")
    with pytest.raises(FileNotFoundError):
        IOData.load(tmp_path / "none.npz")


def test_failed_write_leaves_no_file(tmp_path, monkeypatch):
    d = awkward(5)
    target = tmp_path / "run.npz"

    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savez", boom)
    with pytest.raises(OSError, match="disk full"):
        d.save(target)
    assert list(tmp_path.iterdir()) == []


def test_users_mat_with_row_vectors_and_chosen_channels(tmp_path):
    # MATLAB row vectors (1xN) and a channels-by-samples array (the bugs on main)
    t = np.arange(100) * 0.01
    path = tmp_path / "rows.mat"
    scipy.io.savemat(
        path,
        {"u": np.vstack([np.sin(t), np.cos(t)]), "y": np.sin(2 * t)[None, :], "Ts": 0.01,
         "InputName": np.array(["acc_ref1", "acc_ref2"], dtype=object),
         "OutputName": np.array(["acc1"], dtype=object)},
    )  # fmt: skip
    with pytest.warns(RecordWarning, match=r"u is stored 2x100, channels in rows"):
        d = IOData.load(path)
    assert d.u.shape == (100, 2) and d.y.shape == (100, 1)
    np.testing.assert_array_equal(d.u[:, 1], np.cos(t))
    with pytest.warns(RecordWarning):
        one = IOData.load(path, inputs=["acc_ref2"], outputs=["acc1"])
    assert one.input_names == ("acc_ref2",) and one.u.shape == (100, 1)
    with pytest.warns(RecordWarning), pytest.raises(DataFormatError, match=r"inputs \['x'\]"):
        IOData.load(path, inputs=["x"], outputs=["acc1"])
    per_channel = tmp_path / "vars.mat"
    scipy.io.savemat(per_channel, {"acc_ref1": np.sin(t), "acc1": np.cos(t), "Ts": 0.01})
    d = IOData.load(per_channel, inputs=["acc_ref1"], outputs=["acc1"])
    assert d.n_samples == 100 and d.dt == 0.01
    bad_ts = tmp_path / "ts.mat"
    scipy.io.savemat(bad_ts, {"u": np.zeros((5, 1)), "y": np.zeros((5, 1)), "Ts": [0.1, 0.2]})
    with pytest.raises(DataFormatError, match="Ts must be one number"):
        IOData.load(bad_ts)


def test_users_parquet_with_chosen_columns(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    t = np.arange(50) * 0.02
    df = pd.DataFrame({"time": t, "acc_ref1": np.sin(t), "acc_ref2": np.cos(t), "acc1": t})
    path = tmp_path / "run.parquet"
    df.to_parquet(path)
    d = IOData.load(path, inputs=["acc_ref1", "acc_ref2"], outputs=["acc1"])
    assert d.dt == pytest.approx(0.02) and d.input_names == ("acc_ref1", "acc_ref2")
    np.testing.assert_array_equal(d.y[:, 0], t)
    with pytest.raises(DataFormatError, match="which columns are inputs"):
        IOData.load(path)
    with pytest.raises(ValueError, match="is read only"):
        d.save(tmp_path / "out.parquet")


def test_sysid_fit_on_a_users_csv_with_chosen_columns(tmp_path, capsys):
    from sysid.cli import main

    rng = np.random.default_rng(1)
    u = rng.standard_normal((400, 2))
    y = np.zeros((400, 1))
    for k in range(1, 400):
        y[k] = 0.5 * y[k - 1] + u[k - 1, 0] - 0.3 * u[k - 1, 1]
    path = tmp_path / "mine.csv"
    table = np.column_stack([0.01 * np.arange(400), u, y, np.zeros(400)]).tolist()
    rows = "\n".join(",".join(map(repr, row)) for row in table)
    path.write_text(f"time,acc_ref1,acc_ref2,acc1,unused\n{rows}\n")
    code = main(["fit", "--estimator", "arx", "--data", str(path), "--inputs", "acc_ref1,acc_ref2",
                 "--outputs", "acc1", "--split", "0.5", "--na", "1", "--nb", "1"])  # fmt: skip
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert "acc1" in captured.out and "simulation" in captured.out


@pytest.mark.parametrize(
    "label, scale", [("time_s", 1.0), ("Time (s)", 1.0), ("t", 1.0), ("t [ms]", 1e3),
                     ("time_ms", 1e3)],
)  # fmt: skip
def test_a_lab_csv_time_column_and_the_units_in_its_labels(tmp_path, label, scale):
    """The labels a lab's logger writes: the time column in s or ms, units at a label's end."""
    rows = "\n".join(f"{0.01 * k * scale:g},{k % 3},{0.5 * k}" for k in range(20))
    path = tmp_path / "lab.csv"
    path.write_text(f"{label},ref (mm),acc (m/s^2)\n{rows}\n")
    data = IOData.load(path, inputs=["ref (mm)"], outputs=["acc (m/s^2)"])
    assert data.dt == pytest.approx(0.01) and data.n_samples == 20
    assert data.units == {"ref (mm)": "mm", "acc (m/s^2)": "m/s^2"}


def test_a_column_that_only_looks_like_time_is_a_channel(tmp_path):
    """``T (degC)``, ``t_ref`` or a channel the caller names are no clock; ``time (kg)`` is none."""
    path = tmp_path / "lab.csv"
    path.write_text("time (kg),u,y\n0,1,2\n1,2,3\n")
    with pytest.raises(DataFormatError, match="no dt given and no 'time' column"):
        IOData.load(path, inputs=["u"], outputs=["y"])
    rows = "\n".join(f"{0.01 * k:g},{k},{k % 2},{2 * k}" for k in range(10))
    path.write_text(f"time,T (degC),t_ref,t\n{rows}\n")
    data = IOData.load(path, inputs=["T (degC)", "t_ref"], outputs=["t"])
    assert data.dt == pytest.approx(0.01) and list(data.output_names) == ["t"]
    named = IOData(u=np.ones((5, 1)), y=np.arange(5.0)[:, None], dt=0.1, input_names=["T"],
                   output_names=["t_out"])  # fmt: skip
    back = IOData.load(named.save(tmp_path / "named.csv"))
    assert list(back.input_names) == ["T"] and back.dt == pytest.approx(0.1)
    indexed = tmp_path / "indexed.csv"
    indexed.write_text("time,u(1),y (m)\n0,1,2\n0.01,2,3\n0.02,3,4\n")
    units = IOData.load(indexed, inputs=["u(1)"], outputs=["y (m)"]).units
    assert units == {"u(1)": "", "y (m)": "m"}  # an index is no unit


def test_a_parquet_date_time_column_is_the_time_in_seconds(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    stamps = pd.date_range("2026-12-24 10:00", periods=50, freq="10ms")
    frame = pd.DataFrame({"stamp": stamps, "u": np.arange(50.0), "y": np.arange(50.0) ** 2})
    path = tmp_path / "log.parquet"
    frame.to_parquet(path)
    data = IOData.load(path, inputs=["u"], outputs=["y"])
    assert data.dt == pytest.approx(0.01) and data.t0 == 0.0  # not 1e7 s
    frame["stamp"] = stamps - stamps[0]  # an elapsed-time (timedelta) column
    frame.to_parquet(path)
    assert IOData.load(path, inputs=["u"], outputs=["y"]).dt == pytest.approx(0.01)
