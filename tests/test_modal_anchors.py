"""The specimen's modes against independent implementations: pyoma-2's SSI and sdypy-ema's LSCF.

One record of the three-storey specimen on the closed-loop tables
(:func:`plants.frame.frame_table`): independent band-limited noise (0.5-20 Hz,
peak 0.1 g) on both references, 300 s at dt = 0.01 s, the five accelerations
at 50 dB. The project's N4SID (order 16), pyoma-2's covariance-driven SSI on
the outputs alone (operational modal analysis, 20 block rows, the pole
nearest each true frequency at order 16 by its own ``mpe``) and sdypy-ema's
LSCF on the 5 x 2 H1 frequency response (polynomial order 16, the pole
nearest each true frequency among those with positive damping, shapes from
its LSFD residues) must find the same three modes — the two close ones near
3.2 and 3.8 Hz and the one near 9.4 Hz — as the plant's true modes
(:func:`plants.modes.true_modes`).

Stated tolerances: N4SID within 0.05 % in frequency and 2 % in damping of
the true modes, MAC >= 0.999; each peer within 0.5 % in frequency of the true
modes and of N4SID's, MAC >= 0.99 against both; damping within 30 % (SSI,
output-only) and 40 % (LSCF on a Hann-windowed H1, which widens the peaks) —
loose, but a spurious pole or a swapped close mode is off by far more. On
this record the peers' errors are at most about 0.15 % in frequency and
26 % in damping; on 60 s records (bench/bench_modal.py) they scatter several
times more, which is why the record is long.
"""

from __future__ import annotations

import logging
import warnings

import numpy as np
import pytest
import scipy.signal

from estimators.n4sid import N4SID
from plants.datasets import identification_data
from plants.frame import frame_table
from sysid.modal import mac, structural_modes

# a 300 s record and three identifications: the full suite's
pytestmark = pytest.mark.slow

DT = 0.01
OUTPUTS = ("acc1", "acc2", "as1", "as2", "as3")
ORDER = 16
FREQ_TOL = 0.005  # relative, every method against the truth and the peers against N4SID


@pytest.fixture(scope="module")
def anchor():
    """The record, the true modes and N4SID's modes matched to them."""
    plant = frame_table()
    true = plant.true_modes(DT, OUTPUTS)
    data = identification_data("noise", plant=plant, dt=DT, duration=300.0, amplitude=0.1,
                               band=(0.5, 20.0), outputs=OUTPUTS, seed=0, snr_db=50.0)  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # out-of-band poles of the order-16 model
        est = N4SID(order=ORDER, horizon=20, enforce_stability=False).fit(data)
    found = structural_modes(est.model_, (0.5, 20.0), 0.2)
    ours = [found[int(np.argmin([abs(m.frequency_hz - t.frequency_hz) for m in found]))]
            for t in true]  # fmt: skip
    return data, true, ours


def relative(a: float, b: float) -> float:
    return abs(a / b - 1)


def check(name, freqs, dampings, shapes, true, ours, damping_tol) -> None:
    """Every mode within the stated tolerances of the true modes and of N4SID's."""
    assert len(true) == 3
    for k, (f, z, shape, t, o) in enumerate(zip(freqs, dampings, shapes, true, ours, strict=True)):
        label = f"{name}, mode {k + 1} ({t.frequency_hz:.4f} Hz)"
        assert relative(f, t.frequency_hz) <= FREQ_TOL, f"{label}: {f:.4f} Hz against the truth"
        assert relative(f, o.frequency_hz) <= FREQ_TOL, f"{label}: {f:.4f} Hz against N4SID's"
        assert relative(z, t.damping) <= damping_tol, f"{label}: damping {z:.4f}, {t.damping:.4f}"
        assert mac(shape, t.shape) >= 0.99, f"{label}: MAC {mac(shape, t.shape):.4f}, the truth"
        assert mac(shape, o.shape) >= 0.99, f"{label}: MAC {mac(shape, o.shape):.4f}, N4SID's"


def test_n4sid_recovers_the_true_modes(anchor):
    _, true, ours = anchor
    for t, o in zip(true, ours, strict=True):
        assert relative(o.frequency_hz, t.frequency_hz) <= 5e-4, (o.frequency_hz, t.frequency_hz)
        assert relative(o.damping, t.damping) <= 0.02, (o.damping, t.damping)
        assert mac(o.shape, t.shape) >= 0.999, mac(o.shape, t.shape)
    assert len({round(o.frequency_hz, 3) for o in ours}) == 3  # three modes, not one twice


def test_pyoma2_ssicov_agrees_with_n4sid_and_the_true_modes(anchor):
    pytest.importorskip("pyoma2")
    from pyoma2.algorithms import SSI
    from pyoma2.setup.single import SingleSetup

    data, true, ours = anchor
    logging.getLogger("pyoma2").setLevel(logging.ERROR)
    setup = SingleSetup(np.asarray(data.y, dtype=float), fs=1.0 / data.dt)
    alg = SSI(name="ssicov", method="cov", br=20, ordmax=40, step=2)
    setup.add_algorithms(alg)
    setup.run_by_name("ssicov")
    alg.mpe(sel_freq=[t.frequency_hz for t in true], order_in=ORDER, rtol=0.05)
    res = alg.result
    assert np.size(res.Fn) == 3, res.Fn  # one pole near each true frequency at order 16
    shapes = np.asarray(res.Phi).T  # (modes, channels)
    check("pyoma-2 SSIcov", res.Fn, res.Xi, shapes, true, ours, damping_tol=0.30)


def h1(data, nperseg: int = 2048) -> tuple[np.ndarray, np.ndarray]:
    """The H1 estimate (n_freq, ny, nu) from scipy.signal.csd for every pair, Hann, 50 % overlap."""
    u, y = np.asarray(data.u, float), np.asarray(data.y, float)
    kw = {"fs": 1.0 / data.dt, "nperseg": nperseg, "window": "hann", "noverlap": nperseg // 2}
    f = scipy.signal.csd(u[:, 0], u[:, 0], **kw)[0]
    nu, ny = u.shape[1], y.shape[1]
    Suu = np.empty((f.size, nu, nu), complex)
    Syu = np.empty((f.size, ny, nu), complex)
    for a in range(nu):
        for b in range(nu):
            Suu[:, a, b] = scipy.signal.csd(u[:, b], u[:, a], **kw)[1]
        for i in range(ny):
            Syu[:, i, a] = scipy.signal.csd(u[:, a], y[:, i], **kw)[1]
    return f, Syu @ np.linalg.inv(Suu)


def test_sdypy_lscf_agrees_with_n4sid_and_the_true_modes(anchor):
    pytest.importorskip("sdypy.EMA")
    from sdypy import EMA

    data, true, ours = anchor
    f, G = h1(data)
    ny, nu = G.shape[1:]
    model = EMA.Model(frf=G.reshape(f.size, ny * nu).T, freq=f, lower=1.0, upper=15.0,
                      pol_order_high=ORDER // 2, frf_form="accelerance")  # fmt: skip
    model.get_poles(method="lscf", show_progress=False)
    k = ORDER // 2 - 1  # polynomial order 16
    pf, px = np.asarray(model.pole_freq[k]), np.asarray(model.pole_xi[k])
    physical = np.flatnonzero((px > 0) & (pf > 0))
    picked = [int(physical[np.argmin(abs(pf[physical] - t.frequency_hz))]) for t in true]
    assert len(set(picked)) == 3, pf[picked]  # three poles, one per mode
    model.pole_ind = np.array([[k, j] for j in picked])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, residues = model.get_constants(whose_poles="own", f_upper=float(model.freq[-1]))
    shapes = [np.linalg.svd(residues[:, m].reshape(ny, nu))[0][:, 0] for m in range(3)]
    check("sdypy-ema LSCF", pf[picked], px[picked], shapes, true, ours, damping_tol=0.40)
