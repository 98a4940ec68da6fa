"""Benchmark: the modes of the three-storey specimen against pyoma-2 and sdypy-ema.

The specimen of :meth:`plants.frame.FrameSpecimen.three_storey` (two closely
spaced, lightly damped modes near 3.2 and 3.8 Hz, a third near 9.4 Hz) on the
closed-loop tables (:func:`plants.frame.frame_table`, references in g) and on
the open loop (:class:`plants.open_loop.OpenLoopTable`, valve commands in V).
The same records feed every method: independent band-limited noise
(0.5-20 Hz) on both inputs, 60 s at dt = 0.01 s, the five accelerations
``acc1, acc2, as1, as2, as3`` with white noise at 30 dB per channel, seeds
0-4. Each identified mode is compared with the true mode of the sampled plant
(:func:`plants.modes.true_modes`): frequency, damping ratio, MAC of the shape
at the five outputs.

* **Ours** (input-output): ``N4SID(order=16, horizon=20,
  enforce_stability=False, covariance=True)`` and ``SSEST(order=16,
  horizon=20)``; ``structural_modes(model, (0.5, 20), 0.2)``, each true mode
  taking the nearest identified one, with the delta-method standard
  deviations the models carry. SSEST takes tens of seconds a fit and runs on
  the first two seeds only (the script's runtime).
* **pyoma-2** (output-only, operational modal analysis of the five outputs):
  ``SSI(method="cov")`` and ``SSI(method="dat")`` with ``br = 20`` block rows
  (our horizon), orders 0-40 in steps of 2 and pyoma-2's default hard and soft
  criteria; the poles are picked by pyoma-2's ``mpe(sel_freq=[true
  frequency], order_in=16)``: the pole nearest the true frequency at order 16,
  our order. pyoma-2's automatic clustering (``Clustering(quick="Reynders")``
  and ``quick="hier_avg"``) is run on the SSIcov poles as well, and what it
  finds is tabled apart.
* **sdypy-ema** (input-output, frequency domain): ``Model(...).get_poles("lscf")``
  on the whole 5 x 2 H1 frequency response (``scipy.signal.csd``, Hann
  window, 2048 samples, 50 % overlap; its ten entries share the common
  denominator), fitted over 1-15 Hz as accelerance; the pole nearest each
  true frequency among those with positive damping at polynomial order 16,
  then ``get_constants()`` (LSFD) for the residues: the shape is the leading
  left singular vector of each mode's 5 x 2 residue matrix.

Every fit runs with one BLAS thread. Run: ``python bench/bench_modal.py``
(about four minutes; writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from importlib.metadata import version

os.environ.setdefault("TQDM_DISABLE", "1")  # pyoma-2 and sdypy-ema draw progress bars
os.environ.setdefault("PYOMA_LOG_LEVEL", "ERROR")  # and pyoma-2 logs every step at INFO

import common  # puts the repository on sys.path
import numpy as np
import scipy.signal
from threadpoolctl import threadpool_limits

from estimators.n4sid import N4SID
from estimators.ssest import SSEST
from plants.datasets import identification_data
from plants.frame import frame_table
from plants.open_loop import OpenLoopTable
from sysid import IOData
from sysid.modal import Mode, mac, structural_modes

DT = 0.01
DURATION = 60.0
BAND = (0.5, 20.0)
OUTPUTS = ("acc1", "acc2", "as1", "as2", "as3")
SNR_DB = 30.0
SEEDS = range(5)
#: SSEST takes tens of seconds a fit: it runs on these seeds only.
SSEST_SEEDS = range(2)
ORDER = 16
HORIZON = 20
#: pyoma-2's SSI: block rows, the largest order and the order step of its stabilisation chart.
SSI_BR, SSI_ORDMAX, SSI_STEP = 20, 40, 2
#: sdypy-ema's LSCF: H1 segment length and the fitted band, Hz.
LSCF_NPERSEG = 2048
LSCF_BAND = (1.0, 15.0)
#: A true mode with no identified pole within this relative distance is missed.
MATCH_TOL = 0.05
#: pyoma-2's automatic clustering presets, tabled apart; a cluster within CLUSTER_TOL of a true
#: mode finds it.
CLUSTERINGS = ("Reynders", "hier_avg")
CLUSTER_TOL = 0.01
#: plant label -> (factory, input amplitude, unit)
PLANTS: dict[str, tuple[Callable[[], object], float, str]] = {
    "closed loop": (frame_table, 0.1, "g"),
    "open loop": (OpenLoopTable, 0.3, "V"),
}
MODE_HEADER = (
    "| plant | true mode | method | found | f [Hz] | Δf [%] | ζ [%] | Δζ [%] "
    "| σ_f / σ_ζ (delta method) | MAC (min) |\n|---|---|---|---|---|---|---|---|---|---|"
)


@dataclass(frozen=True)
class Pick:
    """One identified mode matched to a true one."""

    frequency_hz: float
    damping: float
    shape: np.ndarray | None
    frequency_std: float = math.nan
    damping_std: float = math.nan
    stable: bool | None = None


def record(plant, amplitude: float, seed: int) -> IOData:
    return identification_data("noise", plant=plant, dt=DT, duration=DURATION,
                               amplitude=amplitude, band=BAND, outputs=OUTPUTS, seed=seed,
                               snr_db=SNR_DB)  # fmt: skip


def assign(freqs: Sequence[float], true: Sequence[Mode]) -> list[int | None]:
    """For each true mode the index of the nearest frequency (None: missed or taken by another)."""
    freqs = np.asarray(freqs, dtype=float)
    out: list[int | None] = []
    for t in true:
        if freqs.size == 0 or not np.any(np.isfinite(freqs)):
            out.append(None)
            continue
        k = int(np.nanargmin(np.abs(freqs - t.frequency_hz)))
        out.append(k if abs(freqs[k] / t.frequency_hz - 1) <= MATCH_TOL else None)
    for i, k in enumerate(out):  # one identified mode answers one true mode: the nearer one
        for j in range(i + 1, len(out)):
            if k is not None and out[j] == k:
                di = abs(freqs[k] - true[i].frequency_hz)
                dj = abs(freqs[k] - true[j].frequency_hz)
                out[j if dj > di else i] = None
    return out


# ------------------------------------------------------------------ the methods
def ours(make: Callable[[], object], log: list) -> Callable[[IOData, Sequence[Mode]], list]:
    def fit(data: IOData, true: Sequence[Mode]) -> list[Pick | None]:
        est = make()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # out-of-band poles, SSEST's stopping note
            est.fit(data)
        log.append(getattr(est, "converged_", None))
        found = structural_modes(est.model_, BAND, 0.2)
        picks = assign([m.frequency_hz for m in found], true)
        return [None if k is None else Pick(found[k].frequency_hz, found[k].damping,
                                            found[k].shape, found[k].frequency_std,
                                            found[k].damping_std)
                for k in picks]  # fmt: skip

    return fit


def pyoma_ssi(method: str, clusters: dict | None = None):
    """pyoma-2's SSI on the outputs alone; ``clusters`` collects its automatic clustering."""
    from pyoma2.algorithms import SSI
    from pyoma2.algorithms.data.run_params import Clustering
    from pyoma2.setup.single import SingleSetup

    def run(data: IOData) -> SSI:
        setup = SingleSetup(np.asarray(data.y, dtype=float), fs=1.0 / data.dt)
        alg = SSI(name="ssi", method=method, br=SSI_BR, ordmax=SSI_ORDMAX, step=SSI_STEP)
        setup.add_algorithms(alg)
        setup.run_by_name("ssi")
        return alg

    def fit(data: IOData, true: Sequence[Mode]) -> list[Pick | None]:
        alg = run(data)
        res = alg.result
        col = ORDER // SSI_STEP
        picks: list[Pick | None] = []
        for t in true:  # pyoma-2's own extraction at a fixed order, one frequency at a time
            alg.mpe(sel_freq=[t.frequency_hz], order_in=ORDER, rtol=MATCH_TOL)
            fn = np.atleast_1d(res.Fn)
            if fn.size == 0:
                picks.append(None)
                continue
            k = int(np.nanargmin(np.abs(res.Fn_poles[:, col] - fn[0])))
            picks.append(Pick(float(fn[0]), float(np.atleast_1d(res.Xi)[0]),
                              np.asarray(res.Phi).reshape(len(OUTPUTS), -1)[:, 0],
                              stable=bool(res.Lab[k, col] == 1)))  # fmt: skip
        # one identified pole answers one true mode
        keep = assign([p.frequency_hz if p else math.nan for p in picks], true)
        picks = [p if keep[i] == i else None for i, p in enumerate(picks)]
        return picks

    def cluster(data: IOData, true: Sequence[Mode]) -> None:
        alg = run(data)
        # pyoma-2's k-means (the Reynders preset) draws from numpy's global state: fix it
        np.random.seed(0)  # noqa: NPY002
        for quick in CLUSTERINGS:
            alg.add_clustering(Clustering(name=quick, quick=quick, freqlim=BAND))
            alg.run_clustering(quick)
            fn = np.atleast_1d(alg.result.clustering_results[quick].Fn)
            hits = [bool(np.any(np.abs(fn / t.frequency_hz - 1) <= CLUSTER_TOL)) for t in true]
            assert clusters is not None
            clusters.setdefault(quick, []).append((hits, fn.size))

    fit.cluster = cluster  # type: ignore[attr-defined]
    return fit


def h1(data: IOData, nperseg: int) -> tuple[np.ndarray, np.ndarray]:
    """The H1 estimate (n_freq, ny, nu) from scipy.signal.csd for every pair."""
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


def sdypy_lscf(data: IOData, true: Sequence[Mode]) -> list[Pick | None]:
    from sdypy import EMA

    f, G = h1(data, LSCF_NPERSEG)
    ny, nu = G.shape[1:]
    frf = G.reshape(f.size, ny * nu).T  # row i * nu + j: output i, input j
    model = EMA.Model(frf=frf, freq=f, lower=LSCF_BAND[0], upper=LSCF_BAND[1],
                      pol_order_high=ORDER // 2, frf_form="accelerance")  # fmt: skip
    model.get_poles(method="lscf", show_progress=False)
    k = ORDER // 2 - 1  # the list holds polynomial orders 2, 4, ..., ORDER
    pf, px = np.asarray(model.pole_freq[k]), np.asarray(model.pole_xi[k])
    physical = np.flatnonzero((px > 0) & (pf > 0))
    keep = assign(pf[physical], true)
    chosen = [(i, int(physical[j])) for i, j in enumerate(keep) if j is not None]
    if not chosen:
        return [None] * len(true)
    model.pole_ind = np.array([[k, j] for _, j in chosen])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        _, residues = model.get_constants(whose_poles="own", f_upper=float(model.freq[-1]))
    prev_f, prev_x = np.asarray(model.pole_freq[k - 1]), np.asarray(model.pole_xi[k - 1])
    picks: list[Pick | None] = [None] * len(true)
    for col, (i, j) in enumerate(chosen):
        R = residues[:, col].reshape(ny, nu)
        shape = np.linalg.svd(R)[0][:, 0]
        # sdypy's stabilisation test (its defaults): a pole of the previous order within
        # 0.1 % in frequency and 5 % in damping
        stable = bool(np.any((np.abs(prev_f / pf[j] - 1) < 1e-3)
                             & (np.abs(prev_x / px[j] - 1) < 0.05)))  # fmt: skip
        picks[i] = Pick(float(pf[j]), float(px[j]), shape, stable=stable)
    return picks


# ------------------------------------------------------------------ the table
def summarise(picks: list[list[Pick | None]], true: Mode) -> dict:
    got = [p for p in picks if p is not None]
    out: dict = {"n": len(picks), "found": len(got)}
    if not got:
        return out
    f = np.array([p.frequency_hz for p in got])
    z = np.array([p.damping for p in got])
    out.update(f=f.mean(), f_sd=f.std(ddof=1) if f.size > 1 else math.nan,
               z=z.mean(), z_sd=z.std(ddof=1) if z.size > 1 else math.nan,
               df=100 * (f.mean() / true.frequency_hz - 1), dz=100 * (z.mean() / true.damping - 1),
               f_std=np.mean([p.frequency_std for p in got]),
               z_std=np.mean([p.damping_std for p in got]))  # fmt: skip
    macs = [mac(p.shape, true.shape) for p in got if p.shape is not None]
    out["mac"] = min(macs) if macs else math.nan
    stable = [p.stable for p in got if p.stable is not None]
    out["stable"] = (sum(stable), len(stable)) if stable else None
    return out


def fmt(x: float, spec: str) -> str:
    return "—" if x is None or not np.isfinite(x) else format(x, spec)


def main() -> None:
    t_start = time.perf_counter()
    ssest_log: list = []
    clusters: dict[str, list] = {}
    ssicov = pyoma_ssi("cov", clusters)
    methods: dict[str, tuple[str, Callable, Sequence[int]]] = {
        "N4SID (ours)": ("input-output", ours(lambda: N4SID(
            order=ORDER, horizon=HORIZON, enforce_stability=False, covariance=True), []), SEEDS),
        "SSEST (ours)": ("input-output", ours(lambda: SSEST(order=ORDER, horizon=HORIZON),
                                              ssest_log), SSEST_SEEDS),
        "pyoma-2 SSIcov": ("output only", ssicov, SEEDS),
        "pyoma-2 SSIdat": ("output only", pyoma_ssi("dat"), SEEDS),
        "sdypy-ema LSCF": ("input-output (H1)", sdypy_lscf, SEEDS),
    }  # fmt: skip
    rows, time_rows, truth = [], {}, {}
    for plant_name, (make_plant, amplitude, _) in PLANTS.items():
        plant = make_plant()
        true = plant.true_modes(DT, OUTPUTS)
        truth[plant_name] = true
        records = {seed: record(plant, amplitude, seed) for seed in SEEDS}
        for name, (_, fit, seeds) in methods.items():
            picks, times = [], []
            for seed in seeds:
                with threadpool_limits(limits=1), contextlib.redirect_stderr(io.StringIO()):
                    t0 = time.perf_counter()
                    picks.append(fit(records[seed], true))
                    times.append(time.perf_counter() - t0)
            if name.startswith("SSEST"):  # tens of seconds a fit: the mean of its single runs
                t_fit = float(np.mean(times))
            else:
                with threadpool_limits(limits=1), contextlib.redirect_stderr(io.StringIO()):
                    t_fit = common.best_time(lambda f=fit, d=records[0], t=true: f(d, t), repeats=3)
            time_rows.setdefault(name, {})[plant_name] = t_fit
            for m, t in enumerate(true):
                rows.append((plant_name, m, t, name, summarise([p[m] for p in picks], t)))
            print(
                f"{plant_name}, {name}: {t_fit:.3f} s a fit; "
                + "; ".join(f"{r[4].get('f', math.nan):.4f} Hz" for r in rows[-len(true) :])
            )
        with threadpool_limits(limits=1), contextlib.redirect_stderr(io.StringIO()):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # sklearn's notes on its defaults
                for seed in SEEDS:
                    ssicov.cluster(records[seed], true)
        for quick in CLUSTERINGS:
            clusters.setdefault(f"{quick}@{plant_name}", clusters.pop(quick))

    body = report(rows, time_rows, truth, clusters, methods, ssest_log)
    path = common.write_section(
        "modal", "Modes of the three-storey specimen vs pyoma-2 and sdypy-ema", body
    )
    print(f"wrote {path} in {time.perf_counter() - t_start:.0f} s")


def report(rows, time_rows, truth, clusters, methods, ssest_log) -> str:
    table = []
    for plant_name, m, t, name, s in rows:
        mode = f"{m + 1}: {t.frequency_hz:.4f} Hz, ζ {100 * t.damping:.2f} %"
        if not s.get("found"):
            table.append(f"| {plant_name} | {mode} | {name} | 0/{s['n']} | — | — | — | — | — | — |")
            continue
        delta = ("—" if not np.isfinite(s["f_std"]) else
                 f"{s['f_std']:.4f} / {100 * s['z_std']:.3f}")  # fmt: skip
        table.append(
            f"| {plant_name} | {mode} | {name} | {s['found']}/{s['n']} | "
            f"{s['f']:.4f} ± {fmt(s['f_sd'], '.4f')} | {s['df']:+.3f} | "
            f"{100 * s['z']:.3f} ± {fmt(100 * s['z_sd'], '.3f')} | {s['dz']:+.1f} | {delta} | "
            f"{fmt(s['mac'], '.4f')} |"
        )
    stable_of: dict[str, list[int]] = {}
    for _, _, _, name, s in rows:
        if s.get("stable"):
            a, b = stable_of.setdefault(name, [0, 0]), s["stable"]
            a[0], a[1] = a[0] + b[0], a[1] + b[1]
    plants = list(PLANTS)
    timing = []
    for name, (kind, _, seeds) in methods.items():
        st = stable_of.get(name)
        timing.append(
            f"| {name} | {kind} | {len(seeds)} | "
            + " | ".join(f"{time_rows[name][p]:.3f}" for p in plants)
            + f" | {'—' if st is None else f'{st[0]}/{st[1]}'} |"
        )
    cluster_rows = []
    for key, runs in clusters.items():
        quick, plant_name = key.split("@")
        hits = np.array([h for h, _ in runs])
        per_mode = ", ".join(f"{int(n)}/{len(runs)}" for n in hits.sum(axis=0))
        counts = [c for _, c in runs]
        cluster_rows.append(
            f"| {quick} | {plant_name} | {per_mode} | {min(counts)}-{max(counts)} |"
        )
    lead = lead_paragraph(rows, time_rows, clusters)
    ssest_stops = sum(1 for c in ssest_log if c is False)
    true_lines = "; ".join(
        f"{p}: " + ", ".join(f"{t.frequency_hz:.4f} Hz (ζ {100 * t.damping:.2f} %)" for t in modes)
        for p, modes in truth.items()
    )
    return f"""
Script: `bench/bench_modal.py`. Machine: {common.machine()}. pyoma-2
{version("pyOMA_2")}, sdypy-ema {version("sdypy-EMA")}.

{lead}

Records: the three-storey specimen on the closed-loop tables (`frame_table()`,
band-limited noise of peak 0.1 g on both references) and on the open loop
(`OpenLoopTable()`, 0.3 V on both valve commands); 0.5-20 Hz, 60 s at
dt = 0.01 s, the five accelerations `{", ".join(OUTPUTS)}` at {SNR_DB:.0f} dB, seeds
{SEEDS.start}-{SEEDS.stop - 1} (SSEST: {SSEST_SEEDS.start}-{SSEST_SEEDS.stop - 1}, it takes
tens of seconds a fit). True modes of the sampled plants ({true_lines}). Per method and mode:
how many records gave the mode (a pole within {100 * MATCH_TOL:.0f} % of the true frequency,
one pole per true mode), the mean ± standard deviation over those records of the frequency
and of the damping ratio, the error of the mean against the true mode, the mean of the
delta-method standard deviations our models carry (σ_f in Hz / σ_ζ in %), and the smallest
MAC against the true shape at the five outputs.

{MODE_HEADER}
{chr(10).join(table)}

**Time per fit** (one BLAS thread; best of 3 repeats after a warm-up on seed 0; SSEST: the
mean of its single runs), and how many of the picked poles the peer's own stabilisation
test labels stable:

| method | data | records | closed loop [s] | open loop [s] | picks labelled stable |
|---|---|---|---|---|---|
{chr(10).join(timing)}

How the poles were picked. Ours: `structural_modes(model, (0.5, 20), 0.2)` of the order-{ORDER}
model, each true mode the nearest. pyoma-2 (`SSI`, output-only, `br = {SSI_BR}`, orders
0-{SSI_ORDMAX} in steps of {SSI_STEP}, its default hard criteria and soft criteria 5 % /
10 % / 5 % in frequency / damping / MAC against the previous order): `mpe(sel_freq=[true
frequency], order_in={ORDER}, rtol={MATCH_TOL})`, the pole nearest the true frequency at order
{ORDER}; its shapes are those at the five outputs. sdypy-ema (`Model.get_poles("lscf")` on
the 5 x 2 H1 estimate, Hann, {LSCF_NPERSEG} samples, 50 % overlap, fitted over
{LSCF_BAND[0]:g}-{LSCF_BAND[1]:g} Hz as accelerance; segment length chosen from 1024, 2048
and 3000 as the one with the least damping bias on these records, which favours the peer):
the pole nearest the true frequency among those with positive damping at polynomial order
{ORDER}, set as `pole_ind`, then `get_constants()` (LSFD); the shape is the leading left
singular vector of the mode's 5 x 2 residue matrix; "stable" is sdypy's default test against
the previous order (0.1 % in frequency, 5 % in damping). sdypy's `select_closest_poles`
is not used: on these records it returned 0 Hz for every mode (its search windows are
absolute, 50 Hz by default, and the zeros of its masked stable-pole matrix fall inside a
window around a mode below 25 Hz). SSEST stopped short of its convergence test
("statistically insignificant progress") in {ssest_stops} of its {len(ssest_log)} fits.

**pyoma-2's automatic picking** (clustering of the SSIcov poles of orders 0-{SSI_ORDMAX}, presets
`{CLUSTERINGS[0]}` and `{CLUSTERINGS[1]}`, `freqlim` 0.5-20 Hz): on how many records a cluster
lies within {100 * CLUSTER_TOL:.0f} % of each true mode, and the number of clusters it returns.

| preset | plant | mode 1, 2, 3 found | clusters |
|---|---|---|---|
{chr(10).join(cluster_rows)}
"""


def lead_paragraph(rows, time_rows, clusters) -> str:
    """Sentences that follow from the table's numbers (computed, not written by hand)."""
    by_method: dict[str, list[dict]] = {}
    by_plant: dict[tuple[str, str], list[dict]] = {}
    for plant_name, _, _, name, s in rows:
        by_method.setdefault(name, []).append(s)
        by_plant.setdefault((name, plant_name), []).append(s)
    missed = {n: sum(s["n"] - s["found"] for s in ss) for n, ss in by_method.items()}
    out = []
    if all(v == 0 for v in missed.values()):
        out.append("Every method finds all three modes on every record of both plants.")
    else:
        out.append("Modes missed (record-modes): " + ", ".join(
            f"{n} {v}" for n, v in missed.items()) + ".")  # fmt: skip

    def worst(name: str, key: str) -> float:
        vals = [abs(s[key]) for s in by_method[name] if s.get("found")]
        return max(vals) if vals else math.nan

    out.append("The largest error of a mean frequency is " + ", ".join(
        f"{worst(n, 'df'):.3f} % ({n})" for n in by_method) + "; of a mean damping ratio "
        + ", ".join(f"{worst(n, 'dz'):.1f} % ({n})" for n in by_method) + ".")  # fmt: skip
    macs = {n: min(s["mac"] for s in ss if s.get("found")) for n, ss in by_method.items()}
    out.append("The smallest MAC against the true shapes is " + ", ".join(
        f"{v:.3f} ({n})" for n, v in macs.items()) + ".")  # fmt: skip
    reference = "N4SID (ours)"
    short = "N4SID"
    spreads = []
    for name in by_method:
        if name == reference or by_method[name][0]["n"] < 3:  # too few records for a spread
            continue
        r = [s["f_sd"] / o["f_sd"] for plant_name in PLANTS
             for s, o in zip(by_plant[(name, plant_name)], by_plant[(reference, plant_name)],
                             strict=True) if s.get("found") and o["f_sd"] > 0]  # fmt: skip
        spreads.append(f"{min(r):.0f}-{max(r):.0f} times ({name})")
    out.append(
        f"Over the {SEEDS.stop - SEEDS.start} seeds the frequencies of the peers scatter "
        + ", ".join(spreads)
        + f" as much as {short}'s."
    )
    for plant_name in PLANTS:
        ss = [s for s in by_plant[(reference, plant_name)] if s["f_sd"] > 0 and s["z_sd"] > 0]
        rf = [s["f_std"] / s["f_sd"] for s in ss]
        rz = [s["z_std"] / s["z_sd"] for s in ss]
        out.append(
            f"On the {plant_name}, {short}'s delta-method σ is {min(rf):.1f}-"
            f"{max(rf):.1f} times the spread of its frequencies over the seeds and "
            f"{min(rz):.1f}-{max(rz):.1f} times that of its damping ratios."
        )
    out.append(
        "(A ratio near 1 is a calibrated σ; five seeds give a spread to within about ±35 %.)"
    )
    found = {key: np.array([h for h, _ in runs]).all(axis=0) for key, runs in clusters.items()}
    every = [k.replace("@", " on the ") for k, v in found.items() if v.all()]
    out.append(
        "pyoma-2's automatic clustering finds all three modes on every record with "
        + ", ".join(every)
        + "."
        if every
        else "pyoma-2's automatic clustering misses at least one of the three modes on some "
        "record with each of its presets, on both plants."
    )
    times = {n: max(t.values()) for n, t in time_rows.items()}
    out.append("A fit takes at most " + ", ".join(
        f"{t:.2f} s ({n})" for n, t in times.items()) + ".")  # fmt: skip
    return " ".join(out)


if __name__ == "__main__":
    main()
