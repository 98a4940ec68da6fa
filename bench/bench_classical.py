"""Benchmark: the classical estimators against their peers.

* **OE** (2 inputs, 2 outputs, nb = nf = 5, nk = 1, N = 4000) against SIPPY's
  OE (``sippy-unipi``, IPOPT on a multiple-shooting NLP). Data from a known
  MIMO output-error system with fifth-order paths and 5 % output noise.
  SIPPY fits its own structure — one denominator per output, shared by both
  inputs — ours MATLAB's, one F per input (more parameters); each is timed on
  its own problem, and both losses are printed. Target: <= 0.2 s and >= 10x.
* **N4SID** (2x2, N = 4000, horizon 20, order 20) against ``nfoursid``
  (PO-MOESP, ``num_block_rows = 20``, ``rank = 20``) on data from a known
  20-state system with 1 % output noise. Target: <= 0.1 s and >= 5x.
* **N4SID and SSEST** against SLICOT's ``n4sid`` and ``moesp`` (Octave's
  control package: ``bench/octave/slicot_n4sid.m``, run live when
  ``octave-cli`` is installed, which also rewrites the committed results
  ``bench/fixtures/slicot_n4sid.json``; otherwise read from them), SIPPY's
  N4SID and nfoursid on the same 20-state task with 21 block rows: time and
  frequency-response error against the true system. Target: N4SID at least
  as fast as SLICOT, each weighting (MOESP, N4SID) against SLICOT's routine
  of the same name.
* **The defaults on the dual table over draws**: ``N4SID()``, ``SSEST()``,
  ``IV()`` and OE(10, 10, 1) in both forms, draw by draw of the dual table's
  identification experiment (idealised and nonlinear plants, 40 dB): stable
  draws, test-wave error and time, beside SIPPY's N4SID with its defaults and
  SIPPY's OE with one denominator per output. Target: every default stable on
  every draw.
* **The measured frequency response** of 4000 samples (2x2, H1, Hann, 50 %
  overlap, 14 segments of 256) against the same estimate assembled from
  ``scipy.signal.csd`` for every pair. Target: <= 10 ms.

Every fit runs with one BLAS thread for both sides (``threadpool_limits(1)``,
as the study's workers run); the OE and N4SID rows are repeated with the
library default. Run: ``python bench/bench_classical.py``.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import time
import warnings
from pathlib import Path

import common
import numpy as np
import pandas as pd
import scipy.linalg
import scipy.signal
from threadpoolctl import threadpool_limits

from estimators import IV, N4SID, OE, SSEST
from sysid import IOData, metrics, registry
from sysid.exceptions import OutOfBandPoleWarning
from sysid.experiments import DatasetConfig, identification_experiment, wave_datasets
from sysid.frequency import frequency_response_estimate
from sysid.models.innovations import innovations_run


def oe_data(n: int = 4000) -> IOData:
    rng = np.random.default_rng(0)
    poles = [
        [0.9 * np.exp(1j * 0.3), 0.9 * np.exp(-1j * 0.3), 0.7 * np.exp(1j), 0.7 * np.exp(-1j), 0.5],
        [0.85 * np.exp(0.5j), 0.85 * np.exp(-0.5j), 0.6 * np.exp(1.5j), 0.6 * np.exp(-1.5j), 0.3],
    ]
    u = rng.standard_normal((n, 2))
    y = np.zeros((n, 2))
    for i in range(2):
        for j in range(2):
            F = np.real(np.poly(poles[(i + j) % 2]))
            B = np.random.default_rng(10 * i + j).standard_normal(5)
            B *= (1.0 if i == j else 0.3) * F.sum() / B.sum()
            y[:, i] += scipy.signal.lfilter(np.concatenate([[0.0], B]), F, u[:, j])
    y += 0.05 * np.std(y, axis=0) * rng.standard_normal((n, 2))
    return IOData(u=u, y=y, dt=0.01)


def n4sid_system(
    order: int = 20, rng: np.random.Generator | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The benchmark's known 20-state 2x2 system ``(A, B, C)`` (D = 0), drawn from ``rng``."""
    rng = np.random.default_rng(0) if rng is None else rng
    radius = np.linspace(0.6, 0.95, order // 2)
    angle = np.linspace(0.2, 2.8, order // 2)
    blocks = [np.array([[r * np.cos(a), r * np.sin(a)], [-r * np.sin(a), r * np.cos(a)]])
              for r, a in zip(radius, angle, strict=True)]  # fmt: skip
    T = rng.standard_normal((order, order))
    A = T @ scipy.linalg.block_diag(*blocks) @ np.linalg.inv(T)
    B, C = rng.standard_normal((order, 2)), rng.standard_normal((2, order))
    return A, B, C


def n4sid_data(n: int = 4000, order: int = 20) -> IOData:
    rng = np.random.default_rng(0)
    A, B, C = n4sid_system(order, rng)  # the system first, then the signals, from one stream
    u = rng.standard_normal((n, 2))
    y, _, _ = innovations_run(A, B, C, np.zeros((2, 2)), None, u, None, np.zeros(order))
    y = y + 0.01 * np.std(y) * rng.standard_normal(y.shape)
    return IOData(u=u, y=y, dt=0.01)


def once(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def bench_oe() -> tuple[list[str], str]:
    from sippy_unipi import system_identification

    data = oe_data()
    model = OE(5, 5, 1)
    shared = OE(5, 5, 1, denominator="shared")  # SIPPY's structure: like with like
    with threadpool_limits(limits=1):
        t_ours = common.best_time(lambda: model.fit(data), repeats=5)
        t_shared = common.best_time(lambda: shared.fit(data), repeats=5)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            peer = None

            def run_peer():
                nonlocal peer
                peer = system_identification(
                    data.y.T, data.u.T, "OE", OE_orders=[[[5, 5], [5, 5]], [5, 5], [[0, 0], [0, 0]]]
                )

            t_peer = once(run_peer)
    t_default = common.best_time(lambda: model.fit(data), repeats=3)
    assert peer is not None
    sim = model.predict(data)
    k0 = model.n_initial_
    ours_mse = np.mean((data.y[k0:] - sim[k0:]) ** 2, axis=0)
    shared_mse = np.mean((data.y[k0:] - shared.predict(data)[k0:]) ** 2, axis=0)
    peer_mse = np.mean((data.y.T - np.asarray(peer.Yid)) ** 2, axis=1)
    ratio = t_peer / t_ours
    print(f"OE: ours {t_ours:.3f} s (default threads {t_default:.3f} s), SIPPY {t_peer:.2f} s, "
          f"{ratio:.0f}x; simulation MSE ours {ours_mse}, SIPPY {peer_mse}")  # fmt: skip
    verdict = "met" if t_ours <= 0.2 and ratio >= 10 else "NOT MET"
    row = (
        f"| OE, 2x2, nb = nf = 5, N = 4000 | {t_ours:.3f} | {t_default:.3f} | SIPPY OE (IPOPT) "
        f"| {t_peer:.2f} | {ratio:.0f}x | <= 0.2 s, >= 10x: **{verdict}** |"
    )
    shared_verdict = "met" if t_shared <= 0.2 and t_peer / t_shared >= 10 else "NOT MET"
    shared_row = (
        f"| OE, one F per output (SIPPY's structure), 2x2, nb = nf = 5 | {t_shared:.3f} | — | "
        f"SIPPY OE (IPOPT) | {t_peer:.2f} | {t_peer / t_shared:.0f}x | "
        f"<= 0.2 s, >= 10x: **{shared_verdict}** |"
    )
    note = (
        f"OE iterations per output {model.n_iter_}; simulation MSE per output: ours, one F per "
        f"input {np.array2string(ours_mse, precision=3)}, ours, one F per output "
        f"{np.array2string(shared_mse, precision=3)}, SIPPY "
        f"{np.array2string(peer_mse, precision=3)} (SIPPY's model has one denominator per "
        'output, as our `denominator="shared"`).'
    )
    return [row, shared_row], note


def bench_n4sid() -> list[str]:
    from nfoursid.nfoursid import NFourSID

    data = n4sid_data()
    frame = pd.DataFrame(np.hstack([data.u, data.y]), columns=["u1", "u2", "y1", "y2"])
    model = N4SID(order=20, horizon=20, weighting="moesp")

    def peer() -> None:
        nf = NFourSID(frame, output_columns=["y1", "y2"], input_columns=["u1", "u2"],
                      num_block_rows=20)  # fmt: skip
        nf.subspace_identification()
        nf.system_identification(rank=20)

    with threadpool_limits(limits=1):
        t_ours = common.best_time(lambda: model.fit(data), repeats=5)
        t_peer = common.best_time(peer, repeats=3)
    t_default = common.best_time(lambda: model.fit(data), repeats=3)
    ratio = t_peer / t_ours
    print(f"N4SID: ours {t_ours:.3f} s (default threads {t_default:.3f} s), nfoursid "
          f"{t_peer:.3f} s, {ratio:.1f}x")  # fmt: skip
    verdict = "met" if t_ours <= 0.1 and ratio >= 5 else "NOT MET"
    return [
        f"| N4SID, 2x2, N = 4000, horizon 20, order 20 | {t_ours:.3f} | {t_default:.3f} | "
        f"nfoursid | {t_peer:.3f} | {ratio:.1f}x | <= 0.1 s, >= 5x: **{verdict}** |"
    ]


#: SLICOT's n4sid and moesp (Octave's control package) on the 20-state task, committed.
SLICOT_FIXTURE = Path(__file__).with_name("fixtures") / "slicot_n4sid.json"
SLICOT_SCRIPT = Path(__file__).with_name("octave") / "slicot_n4sid.m"
#: Frequencies (Hz) at which the fixture keeps SLICOT's frequency responses.
FIXTURE_FREQS = np.array([0.5, 2.0, 5.0, 12.0, 30.0])


def slicot_results() -> tuple[dict, str]:
    """SLICOT's results on the 20-state task: run now when Octave is here, else the fixture.

    A live run rewrites the fixture (with the Octave and control versions and
    this machine), so the committed file always comes from the committed script.
    """
    octave = shutil.which("octave-cli")
    if octave is None:
        fixture = json.loads(SLICOT_FIXTURE.read_text())
        return fixture, f"from the committed fixture ({fixture['machine']}, {fixture['date']})"
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "task.csv"
        out = Path(tmp) / "out.json"
        data = n4sid_data()
        np.savetxt(csv, np.hstack([data.u, data.y]), delimiter=",", header="u1,u2,y1,y2",
                   comments="", fmt="%.17g")  # fmt: skip
        subprocess.run([octave, "--no-gui", "--quiet", str(SLICOT_SCRIPT), str(csv), str(out)],
                       check=True, capture_output=True, timeout=600)  # fmt: skip
        result = json.loads(out.read_text())
    result["machine"] = common.machine()
    result["date"] = time.strftime("%Y-%m-%d")
    SLICOT_FIXTURE.parent.mkdir(exist_ok=True)
    SLICOT_FIXTURE.write_text(json.dumps(result, indent=1) + "\n")
    return result, "run now, side by side"


def frf_error(G: np.ndarray, freqs: np.ndarray) -> float:
    """Relative frequency-response error against the task's true system."""
    A, B, C = n4sid_system()
    z = np.exp(2j * np.pi * freqs * 0.01)
    T = np.stack([C @ np.linalg.solve(zf * np.eye(A.shape[0]) - A, B) for zf in z])
    return float(np.linalg.norm(G - T) / np.linalg.norm(T))


def bench_state_space() -> tuple[list[str], str]:
    """N4SID and SSEST against SLICOT (Octave), SIPPY and nfoursid on the 20-state task."""
    from nfoursid.nfoursid import NFourSID
    from sippy_unipi import system_identification

    data = n4sid_data()
    slicot, provenance = slicot_results()
    freqs = FIXTURE_FREQS
    rows = []
    frame = pd.DataFrame(np.hstack([data.u, data.y]), columns=["u1", "u2", "y1", "y2"])

    def nfoursid_fit():
        nf = NFourSID(frame, output_columns=["y1", "y2"], input_columns=["u1", "u2"],
                      num_block_rows=21)  # fmt: skip
        nf.subspace_identification()
        return nf.system_identification(rank=20)[0]

    def sippy_fit():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return system_identification(data.y.T, data.u.T, "N4SID", SS_fixed_order=20, SS_f=21)

    ours = {
        "N4SID (moesp)": N4SID(order=20, horizon=21, weighting="moesp"),
        "N4SID (n4sid)": N4SID(order=20, horizon=21, weighting="n4sid"),
        "N4SID() defaults: order and weighting by validation": N4SID(horizon=21),
        "SSEST": SSEST(order=20, horizon=21, weighting="moesp"),
    }
    with threadpool_limits(limits=1):
        for name, model in ours.items():
            repeats = 15 if model.order is not None else 3
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # SSEST says where it stopped; the table shows it
                t = common.best_time(lambda model=model: model.fit(data), repeats=repeats)
            G = model.frequency_response(freqs)
            rows.append((name, "ours", t, frf_error(G, freqs)))
        t = common.best_time(nfoursid_fit, repeats=3)
        ss = nfoursid_fit()
        G = np.stack([ss.c @ np.linalg.solve(np.exp(2j * np.pi * f * 0.01) * np.eye(20) - ss.a,
                                             ss.b) + ss.d for f in freqs])  # fmt: skip
        rows.append(("nfoursid (PO-MOESP)", "peer", t, frf_error(G, freqs)))
        t = common.best_time(sippy_fit, repeats=3)
        sp = sippy_fit()
        G = np.stack([sp.C @ np.linalg.solve(np.exp(2j * np.pi * f * 0.01) * np.eye(20) - sp.A,
                                             sp.B) + sp.D for f in freqs])  # fmt: skip
        rows.append(("SIPPY N4SID", "peer", t, frf_error(G, freqs)))
    for method in ("n4sid", "moesp"):
        r = slicot[method]
        G = np.array(r["frf_real"]) + 1j * np.array(r["frf_imag"])
        G = G.reshape((freqs.size, 2, 2), order="F")  # Octave's G(:) is column-major
        rows.append((f"SLICOT {method} (Octave)", "peer", r["seconds"], frf_error(G, freqs)))
    # like with like: each of our weightings against SLICOT's routine of the same name
    pairs = [(method, rows[k][2], slicot[method]["seconds"])
             for k, method in enumerate(("moesp", "n4sid"))]  # fmt: skip
    verdict = "met" if all(ours <= peer for _, ours, peer in pairs) else "NOT MET"
    timings = "; ".join(f"{m}: ours {ours:.3f} s, SLICOT {peer:.3f} s" for m, ours, peer in pairs)
    table = [f"| {name} | {who} | {t:.3f} | {err:.2e} |" for name, who, t, err in rows]
    print("\n".join(table))
    note = (
        f"SLICOT: Octave {slicot['octave']}, control {slicot['control']}, {provenance}; "
        f"script `bench/octave/slicot_n4sid.m`, results `bench/fixtures/slicot_n4sid.json`. "
        f"Target, N4SID at least as fast as SLICOT with the same weighting ({timings}): "
        f"**{verdict}**."
    )
    return table, note


def scipy_h1(data: IOData, nperseg: int) -> np.ndarray:
    """H1 from scipy.signal.csd for every pair (the peer)."""
    nu, ny = data.n_inputs, data.n_outputs
    kw = {"fs": 1 / data.dt, "nperseg": nperseg, "window": "hann", "noverlap": nperseg // 2}
    Suu = np.empty((nperseg // 2 + 1, nu, nu), complex)
    Syu = np.empty((nperseg // 2 + 1, ny, nu), complex)
    for a in range(nu):
        for b in range(nu):
            Suu[:, a, b] = scipy.signal.csd(data.u[:, b], data.u[:, a], **kw)[1]
        for i in range(ny):
            Syu[:, i, a] = scipy.signal.csd(data.u[:, a], data.y[:, i], **kw)[1]
    return Syu @ np.linalg.inv(Suu)


def bench_frf() -> list[str]:
    data = n4sid_data()
    with threadpool_limits(limits=1):
        t_ours = common.best_time(lambda: frequency_response_estimate(data, nperseg=256))
        t_peer = common.best_time(lambda: scipy_h1(data, 256))
    ours = frequency_response_estimate(data, nperseg=256).G
    np.testing.assert_allclose(ours[1:], scipy_h1(data, 256)[1:], rtol=1e-8, atol=1e-12)
    print(f"FRF: ours {t_ours * 1e3:.2f} ms, scipy.signal.csd {t_peer * 1e3:.2f} ms")
    verdict = "met" if t_ours <= 0.01 else "NOT MET"
    return [
        f"| measured FRF (H1), 2x2, N = 4000 | {t_ours * 1e3:.2f} ms | — | scipy.signal.csd H1 "
        f"| {t_peer * 1e3:.2f} ms | {t_peer / t_ours:.1f}x | <= 10 ms: **{verdict}** |"
    ]


#: The dual table's identification experiment of the tutorial and the tests (40 dB sensor noise).
DUAL_TABLE = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}
#: Draws (noise and input seeds) of that experiment per plant.
DRAWS = range(5)
#: Samples at the start of each test wave left out of the score: every model simulates from
#: rest (as the peers can), and a test half starts mid-record.
SETTLE = 300
#: SIPPY's OE orders for OE(10, 10, 1) on 2 inputs and 2 outputs.
SIPPY_OE_ORDERS = [[[10, 10], [10, 10]], [10, 10], [[1, 1], [1, 1]]]
#: SIPPY's OE takes about a minute a fit: it runs on the first draws of the nonlinear table.
SIPPY_OE_DRAWS = range(2)


def _transfer_simulation(nums, dens, u: np.ndarray) -> np.ndarray:
    """The simulation of a transfer matrix given as SIPPY's NUMERATOR / DENOMINATOR lists."""
    y = np.zeros((u.shape[0], len(nums)))
    for i, (row_n, row_d) in enumerate(zip(nums, dens, strict=True)):
        for j, (b, a) in enumerate(zip(row_n, row_d, strict=True)):
            b, a = np.atleast_1d(np.asarray(b, float)), np.atleast_1d(np.asarray(a, float))
            b = np.concatenate([np.zeros(a.size - b.size), b]) if b.size < a.size else b
            y[:, i] += scipy.signal.lfilter(b, a, u[:, j])
    return y


def _state_space_simulation(A, B, C, D, u: np.ndarray) -> np.ndarray:
    """The simulation of ``x⁺ = A x + B u, y = C x + D u`` from rest."""
    return scipy.signal.dlsim((A, B, C, D, 1.0), u)[1]


def _test_error(simulate, tests) -> tuple[float, bool]:
    """Median over waves and tables of the test-wave simulation error (dB), and finite?"""
    scores = []
    with np.errstate(all="ignore"):
        for _, test in tests.values():
            sim = np.asarray(simulate(np.asarray(test.u, float)))
            if not np.all(np.isfinite(sim)):
                return float("inf"), False
            scores.append(metrics.rmse_db(test.y[SETTLE:], sim[SETTLE:]))
    return float(np.median(np.concatenate(scores))), True


def bench_defaults_over_draws() -> tuple[list[str], str]:
    """The default estimators on draws of the dual table's experiment, beside SIPPY's defaults."""
    from sippy_unipi import system_identification

    ours = {
        "N4SID()": lambda: N4SID(),
        "SSEST()": lambda: SSEST(),
        "IV()": lambda: IV(),
        "OE(10, 10, 1)": lambda: OE(10, 10, 1),
        'OE(10, 10, 1, denominator="shared")': lambda: OE(10, 10, 1, denominator="shared"),
    }
    rows: list[tuple[str, str, str, int, int, int | None, list[float], list[float]]] = []
    for plant_name in ("linear", "nonlinear"):
        plant = registry.create_plant(plant_name)
        tests = wave_datasets(plant, DatasetConfig(snr_db=40.0))
        draws = [identification_experiment(plant, "noise", snr_db=40.0, seed=seed, **DUAL_TABLE)
                 for seed in DRAWS]  # fmt: skip
        for name, make in ours.items():
            times, errors, stable, warned = [], [], 0, 0
            for train in draws:
                with warnings.catch_warnings(record=True) as caught, threadpool_limits(1):
                    warnings.simplefilter("always")
                    t0 = time.perf_counter()
                    model = make().fit(train)
                    times.append(time.perf_counter() - t0)
                stable += model.spectral_radius_ < 1.0
                warned += any(issubclass(w.category, OutOfBandPoleWarning) for w in caught)
                errors.append(_test_error(model.predict, tests)[0])
            rows.append((name, "ours", plant_name, len(draws), stable, warned, times, errors))
        peers = [("SIPPY N4SID (its defaults)", DRAWS, lambda train: system_identification(
            train.y.T, train.u.T, "N4SID", tsample=train.dt))]  # fmt: skip
        if plant_name == "nonlinear":
            peers.append(("SIPPY OE(10, 10, 1), one F per output", SIPPY_OE_DRAWS,
                          lambda train: system_identification(train.y.T, train.u.T, "OE",
                                                              OE_orders=SIPPY_OE_ORDERS,
                                                              tsample=train.dt)))  # fmt: skip
        for name, which, fit in peers:
            times, errors, stable = [], [], 0
            for seed in which:
                with warnings.catch_warnings(), threadpool_limits(1):
                    warnings.simplefilter("ignore")
                    t0 = time.perf_counter()
                    m = fit(draws[seed])
                    times.append(time.perf_counter() - t0)
                if hasattr(m, "A"):
                    radius = float(np.max(np.abs(np.linalg.eigvals(m.A))))
                    err, _ = _test_error(lambda u, m=m: _state_space_simulation(
                        m.A, m.B, m.C, m.D, u), tests)  # fmt: skip
                else:
                    radius = max(float(np.max(np.abs(np.roots(d)), initial=0.0))
                                 for row in m.DENOMINATOR for d in row)  # fmt: skip
                    err, _ = _test_error(lambda u, m=m: _transfer_simulation(
                        m.NUMERATOR, m.DENOMINATOR, u), tests)  # fmt: skip
                stable += radius < 1.0
                errors.append(err)
            rows.append((name, "peer", plant_name, len(which), stable, None, times, errors))
    table = []
    for name, who, plant_name, n, stable, warned, times, errors in rows:
        finite = [e for e in errors if np.isfinite(e)]
        med = f"{np.median(finite):.1f}" if len(finite) == n else "diverged"
        worst = f"{max(errors):.1f}" if len(finite) == n else "diverged"
        flagged = "—" if warned is None else f"{warned}/{n}"
        table.append(
            f"| {name} | {who} | {plant_name} | {stable}/{n} | {med} | {worst} | {flagged} | "
            f"{np.median(times):.2f} | {max(times):.2f} |"
        )
    print("\n".join(table))
    note = (
        f"Draws: seeds {DRAWS.start}-{DRAWS.stop - 1} of the identification experiment "
        "(band-limited noise, 20 s, 0.1-15 Hz, levels 1-100 %, 40 dB sensor noise) on the "
        "idealised (`linear`) and the `nonlinear` dual table; test: the test halves of the four "
        "waves at 40 dB, every model simulated from rest (a test half starts mid-record: "
        "the score starts at sample "
        f"{SETTLE}, and a slow mode's transient still counts, so these errors sit a few dB "
        "above those from the estimated initial state of `score_table`). SIPPY's OE takes "
        "about a minute a fit "
        f"and runs on the nonlinear table's seeds {SIPPY_OE_DRAWS.start}-"
        f"{SIPPY_OE_DRAWS.stop - 1} only. SLICOT is not run on these data: it needs Octave, "
        "which this machine lacks (its results on the 20-state task are the committed fixture "
        "below)."
    )
    return table, note


def main() -> None:
    oe_rows, oe_note = bench_oe()
    rows = oe_rows + bench_n4sid() + bench_frf()
    table = "\n".join(rows)
    ss_rows, ss_note = bench_state_space()
    ss_table = "\n".join(ss_rows)
    draw_rows, draw_note = bench_defaults_over_draws()
    draw_table = "\n".join(draw_rows)
    body = f"""
Script: `bench/bench_classical.py`. Machine: {common.machine()}.

Best of several repeats (SIPPY: one run, it takes seconds); ours and the peer
with one BLAS thread each, as the study's workers run (on this 2-vCPU machine
a second BLAS thread makes these small factorisations slower, see the
"default threads" column). OE data: a known MIMO output-error system with
fifth-order paths and 5 % output noise; N4SID and FRF data: a known 20-state
2x2 system with 1 % output noise. The FRF estimate agrees with the
`scipy.signal.csd` assembly to 1e-8.

| task | ours [s] | ours, default threads [s] | peer | peer [s] | speed-up | target |
|---|---|---|---|---|---|---|
{table}

{oe_note}

**State-space models on the 20-state task** (2x2, N = 4000, order 20, 21 block
rows: SLICOT needs more block rows than states), one BLAS thread, best of
several runs; the error is the relative frequency-response error against the
true system at 0.5, 2, 5, 12 and 30 Hz.

| estimator | | time [s] | FRF error |
|---|---|---|---|
{ss_table}

{ss_note}

**The defaults on the dual table, draw by draw.** Each estimator with its
default settings (orders as named) fitted to each draw of the dual table's
identification experiment, one BLAS thread: how many of the draws give a stable
model, the median over draws of the median test-wave simulation error ("error", dB, over
waves and tables), the worst draw's ("worst"), how many fits warned of lightly damped
poles outside the excited band (`OutOfBandPoleWarning`), and the median and
the longest fit time.

| estimator | | plant | stable | error [dB] | worst [dB] | out-of-band | time [s] | longest [s] |
|---|---|---|---|---|---|---|---|---|
{draw_table}

{draw_note}
"""
    path = common.write_section("classical", "OE, N4SID and the measured FRF vs their peers", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
