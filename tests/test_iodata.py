"""IOData: validation on construction, slicing, splitting, detrending, channels."""

from __future__ import annotations

import numpy as np
import pytest

from sysid import IOData, as_experiments


def make(n=100, nu=2, ny=2, dt=0.01, **kw):
    rng = np.random.default_rng(0)
    return IOData(u=rng.standard_normal((n, nu)), y=rng.standard_normal((n, ny)), dt=dt, **kw)


def test_shapes_names_and_time():
    d = make(50, dt=0.02, t0=1.0)
    assert (d.n_samples, d.n_inputs, d.n_outputs) == (50, 2, 2)
    assert d.input_names == ("u1", "u2") and d.output_names == ("y1", "y2")
    assert d.time[0] == 1.0 and d.time[-1] == pytest.approx(1.0 + 49 * 0.02)
    assert d.duration == pytest.approx(1.0)
    assert len(d) == 50


def test_one_dimensional_signals_are_one_channel():
    d = IOData(u=np.arange(10.0), y=np.arange(10.0) * 2, dt=0.1)
    assert d.u.shape == (10, 1) and d.y.shape == (10, 1)


def test_arrays_are_copied_and_read_only():
    u = np.zeros((10, 1))
    d = IOData(u=u, y=u, dt=1.0)
    u[0, 0] = 5.0
    assert d.u[0, 0] == 0.0
    with pytest.raises(ValueError):
        d.u[0, 0] = 1.0


@pytest.mark.parametrize(
    "bad, match",
    [
        ({"u": [[0.0, np.nan]] * 3}, r"u contains NaN at sample 0, channel 1"),
        ({"y": [1.0, 2.0, np.inf]}, r"y contains inf at sample 2, channel 0"),
        ({"u": np.zeros((3, 2, 2))}, r"u must be 1-D .* got shape \(3, 2, 2\)"),
        ({"y": np.zeros(4)}, r"u has 3 samples but y has 4"),
        ({"dt": 0.0}, r"dt must be a positive"),
        ({"dt": -0.01}, r"dt must be a positive"),
        ({"dt": float("nan")}, r"dt must be a positive"),
        ({"u": np.zeros((0, 1)), "y": np.zeros((0, 1))}, r"u has no samples"),
    ],
)
def test_construction_errors_name_the_problem(bad, match):
    args = {"u": np.zeros(3), "y": np.zeros(3), "dt": 0.01}
    args.update(bad)
    with pytest.raises(ValueError, match=match):
        IOData(**args)


def test_type_errors():
    with pytest.raises(TypeError, match="dt must be a number"):
        IOData(u=[1.0, 2.0], y=[1.0, 2.0], dt="0.01")
    with pytest.raises(TypeError, match="u must be a numeric array"):
        IOData(u=["a", "b"], y=[1.0, 2.0], dt=0.01)
    with pytest.raises(TypeError, match="meta must be JSON"):
        IOData(u=[1.0, 2.0], y=[1.0, 2.0], dt=0.01, meta={"f": object()})


def test_name_and_unit_validation():
    with pytest.raises(ValueError, match="input_names has 1 names but the data have 2"):
        make(input_names=["a"])
    with pytest.raises(ValueError, match="repeated"):
        make(input_names=["a", "b"], output_names=["a", "c"])
    with pytest.raises(ValueError, match="units has keys \\['zz'\\]"):
        make(units={"zz": "m"})
    d = make(units={"u1": "m/s^2"})
    assert d.units["u1"] == "m/s^2" and d.units["y2"] == ""


def test_slicing_keeps_time():
    d = make(100, dt=0.1)
    part = d[10:20]
    assert len(part) == 10
    assert part.t0 == pytest.approx(1.0)
    np.testing.assert_array_equal(part.u, d.u[10:20])
    with pytest.raises(ValueError, match="step 1"):
        d[::2]
    with pytest.raises(ValueError, match="empty"):
        d[50:50]
    with pytest.raises(TypeError, match="sliced by samples"):
        d[3]


def test_time_slice():
    d = make(100, dt=0.1)
    part = d.time_slice(2.0, 3.0)
    assert len(part) == 10 and part.t0 == pytest.approx(2.0)
    np.testing.assert_array_equal(part.y, d.y[20:30])
    with pytest.raises(ValueError, match="holds no samples"):
        d.time_slice(50.0, 60.0)


def test_split_by_fraction_and_index():
    d = make(100)
    a, b = d.split(0.5)
    assert (len(a), len(b)) == (50, 50)
    np.testing.assert_array_equal(np.vstack([a.u, b.u]), d.u)
    a, b = d.split(30)
    assert (len(a), len(b)) == (30, 70)
    for bad in (0.0, 1.0, 1.5):
        with pytest.raises(ValueError, match="fraction must lie in"):
            d.split(bad)
    with pytest.raises(ValueError, match="both parts must be non-empty"):
        d.split(100)
    with pytest.raises(TypeError):
        d.split("half")


def test_detrend():
    t = np.arange(200) * 0.01
    d = IOData(u=3.0 + 2.0 * t, y=np.column_stack([5.0 + np.sin(t), -1.0 + 0 * t]), dt=0.01)
    lin = d.detrend("linear")
    np.testing.assert_allclose(lin.u, 0.0, atol=1e-12)
    const = d.detrend()
    np.testing.assert_allclose(const.y.mean(axis=0), 0.0, atol=1e-12)
    assert const.meta["detrend"] == "constant"
    with pytest.raises(ValueError, match="kind must be"):
        d.detrend("quadratic")


def test_select_channels():
    d = make(20, input_names=["r1", "r2"], output_names=["a1", "a2"], units={"a2": "m/s^2"})
    s = d.select(inputs=["r2"], outputs=["a2"])
    assert s.input_names == ("r2",) and s.output_names == ("a2",)
    np.testing.assert_array_equal(s.u[:, 0], d.u[:, 1])
    assert s.units == {"r2": "", "a2": "m/s^2"}
    with pytest.raises(ValueError, match=r"unknown input channels \['x'\]"):
        d.select(inputs=["x"])


def test_as_experiments_checks_consistency():
    d = make(20)
    assert as_experiments(d) == [d]
    assert len(as_experiments([d, d])) == 2
    with pytest.raises(ValueError, match=r"data\[1\] has dt = 0.02 s"):
        as_experiments([d, make(20, dt=0.02)])
    with pytest.raises(ValueError, match=r"data\[1\] has 1 inputs"):
        as_experiments([d, make(20, nu=1)])
    with pytest.raises(TypeError, match=r"data\[0\] must be an IOData"):
        as_experiments([np.zeros(3)])
    with pytest.raises(ValueError, match="empty sequence"):
        as_experiments([])
    with pytest.raises(TypeError):
        as_experiments(np.zeros((3, 2)))


def test_equality_and_replace():
    d = make(10, meta={"wave": "El Centro"})
    assert d == d.replace()
    assert d != d.replace(dt=0.02)
    assert d.replace(meta={"wave": "Kobe"}).meta["wave"] == "Kobe"
    with pytest.raises(TypeError, match="unknown fields"):
        d.replace(foo=1)
    m = d.meta
    m["wave"] = "changed"
    assert d.meta["wave"] == "El Centro"
