"""The linear dual-table model: blocks vs the seed's closed form, tuning figures, ZOH simulation."""

from __future__ import annotations

import json
import subprocess
import sys

import control
import numpy as np
import pytest

from plants import (
    ControllerGains,
    DualTable,
    SpecimenParameters,
    TableParameters,
    UnstableClosedLoopError,
)
from plants.closed_form import eq12_response
from plants.tuning import feedforward_inversion, performance, tune_controller
from sysid import lti, metrics

FREQS = np.logspace(-1.5, 2.5, 60)


@pytest.fixture(scope="module")
def plant():
    return DualTable()


def test_named_signals(plant):
    s = plant.system
    assert s.input_labels == ["ref1", "ref2"]
    for name in ("acc1", "acc2", "x1", "x2", "p1", "p2", "xs", "as", "cmd1", "spool2"):
        assert name in s.output_labels
    assert s.nstates == 30


def test_blocks_agree_with_closed_form_eqs_10_to_13(plant):
    G = plant.frequency_response(FREQS)
    G11, G12 = eq12_response(plant.table1, plant.specimen, plant.gains1, FREQS)
    np.testing.assert_allclose(G[:, 0, 0], G11, rtol=1e-7)
    np.testing.assert_allclose(G[:, 0, 1], G12, rtol=1e-6)
    np.testing.assert_allclose(G[:, 1, 1], G11, rtol=1e-7)  # G22 = G11
    np.testing.assert_allclose(G[:, 1, 0], G12, rtol=1e-6)  # G21 = G12


def test_closed_form_holds_for_other_parameters():
    t = TableParameters(M_t=3000.0, V=4e-3, c_t=8000.0)
    sp = SpecimenParameters.from_mode(mass=1000.0, frequency_hz=7.0, damping_ratio=0.08)
    g = ControllerGains(k_v=2.0, k_a=0.005, k_j=0.0, f_d=10.0)
    p = DualTable(table=t, specimen=sp, controller=g)
    G = p.frequency_response(FREQS)
    G11, G12 = eq12_response(t, sp, g, FREQS)
    np.testing.assert_allclose(G[:, 0, 0], G11, rtol=1e-7)
    np.testing.assert_allclose(G[:, 0, 1], G12, rtol=1e-6)


def test_transfer_matrix_is_eq13(plant):
    G = plant.transfer_matrix()
    assert isinstance(G, control.StateSpace) and G.isctime()
    assert G.output_labels == ["a1", "a2"] and G.input_labels == ["ref1", "ref2"]
    # evaluated from the realisation's matrices (python-control's own G(s) depends on slycot)
    np.testing.assert_allclose(
        lti.state_space_response(G.A, G.B, G.C, G.D, [2j * np.pi * 5.0])[0],
        plant.frequency_response([5.0])[0],
    )
    assert plant.transfer_matrix("measured").output_labels == ["acc1", "acc2"]
    with pytest.raises(ValueError, match="'acceleration' or 'measured'"):
        plant.transfer_matrix("force")


def test_default_gains_reproduce_the_reference(plant):
    perf = performance(plant)
    assert perf.deviation_db <= 1.5, perf  # synchronous response within ±1.5 dB, 0.5-15 Hz
    assert perf.peak_db <= 4.0, perf  # no resonance peak above +4 dB
    assert perf.gain_margin_db >= 6.0 and perf.phase_margin_deg >= 45.0
    assert 19 < perf.oil_column_hz_loaded < perf.oil_column_hz_bare < 25
    assert perf.specimen_mode_hz == pytest.approx(4.0)
    assert perf.meets_spec()


def test_without_acceleration_feedback_the_oil_column_peaks():
    p = DualTable(controller=ControllerGains(k_a=0.0, k_j=0.0))
    assert performance(p).peak_db > 4.0


def test_feedforward_inversion_matches_design_note():
    ff = feedforward_inversion(TableParameters())
    assert ff["f_v"] == pytest.approx(6.48, rel=2e-3)  # design note: 6.48 V/(m/s)
    lnec = TableParameters(valve=TableParameters().valve)
    # with the LNEC first-order valve (tau = 0.0246 s) the note's 0.174 and 6.4e-4 follow
    tau = 0.0246
    c = feedforward_inversion(lnec.replace(valve=lnec.valve.__class__(omega=1e9, zeta=0.5)))
    assert c["f_a"] + tau * c["f_v"] == pytest.approx(0.174, rel=0.01)
    assert c["f_j"] + tau * c["f_a"] == pytest.approx(6.4e-4, rel=0.02)


@pytest.mark.slow
def test_tuning_runs_and_does_not_worsen():
    start = ControllerGains(k_a=0.008, k_j=5e-5)
    before = performance(DualTable(controller=start))
    result = tune_controller(start=start, maxiter=30)
    cost = max(result.performance.deviation_db / 1.5, result.performance.peak_db / 4.0)
    assert cost <= max(before.deviation_db / 1.5, before.peak_db / 4.0) + 1e-9


def test_loop_margins_for_asymmetric_tables():
    p = DualTable(table2=TableParameters(M_t=2400.0))
    assert not p.symmetric
    G = p.frequency_response([2.0, 10.0])
    assert not np.allclose(G[:, 0, 0], G[:, 1, 1])
    w = 2 * np.pi * np.logspace(-1, 2.3, 300)
    loop = p.loop_transfer(2)
    L = lti.state_space_response(loop.A, loop.B, loop.C, loop.D, 1j * w)[:, 0, 0]
    gm, pm = control.stability_margins(control.frd(L, w))[:2]
    assert gm > 1 and pm > 30


def test_zoh_simulation_is_exact(plant):
    rng = np.random.default_rng(0)
    u = rng.standard_normal((300, 2))
    q = 20
    coarse = plant.response(u, 0.01, outputs=("acc1", "x2", "p1"), antialias=False)
    fine = plant.response(
        np.repeat(u, q, axis=0), 0.01 / q, outputs=("acc1", "x2", "p1"), antialias=False
    )
    assert np.all(np.abs(coarse - fine[::q]) <= 1e-9 * np.abs(coarse).max(axis=0))


def test_simulate_returns_iodata_with_metadata(plant):
    u = np.random.default_rng(1).standard_normal((200, 2))
    d = plant.simulate(u, 0.01, meta={"note": "x"})
    assert d.input_names == ("ref1", "ref2") and d.output_names == ("acc1", "acc2")
    assert d.units["acc1"] == "m/s^2"
    assert d.meta["plant"] == "linear" and d.meta["note"] == "x" and d.meta["antialias"]
    assert d.meta["specimen"]["M_s"] == 2000.0
    with pytest.raises(ValueError, match="shape \\(N, 2\\)"):
        plant.simulate(u[:, :1], 0.01)
    with pytest.raises(ValueError, match=r"unknown signals?"):
        plant.simulate(u, 0.01, outputs=("acc3",))


def test_antialias_filter_is_in_band_transparent(plant):
    t = np.arange(2000) * 0.01
    u = np.column_stack([np.sin(2 * np.pi * 1.0 * t)] * 2) * np.minimum(1, t / 2)[:, None]
    raw = plant.response(u, 0.01, antialias=False)
    rec = plant.response(u, 0.01)
    # at 1 Hz the recorder only delays by a fraction of a sample
    assert metrics.correlation(raw[500:], rec[500:]).min() > 0.998


def test_damage_schedule_changes_response_after_the_drop(plant):
    u = np.random.default_rng(2).standard_normal((1000, 2))
    intact = plant.response(u, 0.01)
    damaged = plant.response(u, 0.01, stiffness=[(5.0, 0.7)])
    np.testing.assert_array_equal(intact[:500], damaged[:500])
    assert np.abs(intact[500:] - damaged[500:]).max() > 1e-3 * np.abs(intact).max()
    with pytest.raises(ValueError, match="factors must be positive"):
        plant.response(u, 0.01, stiffness=[(5.0, 0.0)])
    with pytest.raises(ValueError, match="must increase"):
        plant.response(u, 0.01, stiffness=[(5.0, 0.7), (4.0, 0.5)])


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"table": TableParameters(M_t=-1.0)}, r"table: TableParameters.M_t must be positive"),
        ({"table": TableParameters(A_p=0.0)}, r"TableParameters.A_p must be positive; got 0.0"),
        (
            {"table2": TableParameters(beta_e=float("nan"))},
            r"table2: TableParameters.beta_e must be a finite",
        ),
        ({"specimen": SpecimenParameters(M_s=0.0)}, r"SpecimenParameters.M_s must be positive"),
        ({"specimen": SpecimenParameters(c=-5.0)}, r"SpecimenParameters.c must be non-negative"),
        ({"controller": ControllerGains(T_D=0.0)}, r"ControllerGains.T_D must be positive"),
        (
            {"table": TableParameters(coulomb_friction=500.0)},
            r"exceeds the small-amplitude damping",
        ),
    ],
)
def test_non_physical_parameters_are_named(kwargs, match):
    with pytest.raises((ValueError, TypeError), match=match):
        DualTable(**kwargs)


def test_unstable_closed_loop_shows_its_poles():
    with pytest.raises(UnstableClosedLoopError, match=r"unstable: \d+ pole\(s\) with Re >= 0: .*j"):
        DualTable(controller=ControllerGains(k_a=0.5))
    with pytest.raises(TypeError, match="table must be a TableParameters"):
        DualTable(table="big")


@pytest.mark.parametrize("f_hz", [0.5, 4.0, 12.5])
def test_recorded_response_equals_the_time_domain_measurement(plant, f_hz):
    """The sampled plant's frequency response is what a sine test on its simulation measures.

    Holds with and without slycot: the evaluation is the toolkit's own, on a
    balanced realisation; the dev extra installs slycot, so this runs
    on the path that failed on main.
    """
    dt, settle, window = 0.01, 30.0, 20.0
    n0, nw = round(settle / dt), round(window / dt)
    t = np.arange(n0 + nw) * dt
    G = plant.recorded_frequency_response([f_hz], dt)[0]
    for j in range(2):
        u = np.zeros((t.size, 2))
        u[:, j] = np.sin(2 * np.pi * f_hz * t)
        y = plant.simulate(u, dt).y[n0:]
        # an integer number of periods in the window: one DFT bin, no leakage
        e = np.exp(-2j * np.pi * f_hz * t[n0:])
        measured = (y * e[:, None]).sum(axis=0) / (u[n0:, j] * e).sum()
        np.testing.assert_allclose(measured, G[:, j], rtol=1e-6, atol=1e-9)


@pytest.mark.slow
def test_frequency_response_is_the_same_with_and_without_slycot(plant):
    # the numbers main got with slycot installed: |G12(4 Hz)| 0.028 (true 0.104), DC gain 0.32
    G = plant.frequency_response([4.0, 1e-6])
    assert abs(G[0, 0, 1]) == pytest.approx(0.104, abs=0.002)
    assert abs(G[1, 0, 0]) < 1e-6  # acceleration at DC: zero
    _, G12 = eq12_response(plant.table1, plant.specimen, plant.gains1, np.array([4.0]))
    np.testing.assert_allclose(G[0, 0, 1], G12[0], rtol=1e-6)
    # the same numbers in a process where slycot cannot be imported (python-control's other path)
    code = (
        "import sys; sys.modules['slycot'] = None\n"
        "import numpy as np, json\n"
        "from plants import DualTable\n"
        "p = DualTable()\n"
        "G = p.frequency_response([0.5, 4.0]); R = p.recorded_frequency_response([4.0], 0.01)\n"
        "print(json.dumps([G.real.tolist(), G.imag.tolist(), R.real.tolist(), R.imag.tolist()]))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    gr, gi, rr, ri = (np.array(v) for v in json.loads(done.stdout))
    here = plant.frequency_response([0.5, 4.0])
    np.testing.assert_allclose(gr + 1j * gi, here, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(
        rr + 1j * ri, plant.recorded_frequency_response([4.0], 0.01), rtol=1e-12, atol=1e-15
    )
