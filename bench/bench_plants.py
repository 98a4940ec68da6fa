"""Benchmark: the paper's datasets and the nonlinear plant.

Targets: the four linear datasets in under 0.2 s; one 40 s nonlinear run in under 5 s.

* Four linear datasets: ``plants.paper_datasets()`` whole — references from
  the records (baseline, resampling, filters), the artificial wave with its
  iterative spectrum matching, the exact ZOH simulation of both tables —
  timed in a fresh process (cold: record files parsed, compiled kernels
  loaded from numba's cache) and again in the same process (warm: record
  files cached in memory, everything else redone). Peer for the simulation
  kernel: ``scipy.signal.dlsim`` on the same discrete system.
* Nonlinear: one 40 s El Centro run at the default 4 kHz internal rate (RK4,
  160 000 steps). Peer: ``scipy.integrate.solve_ivp`` (RK45, adaptive) on
  the same right-hand side, for 4 s of simulated time, scaled to 40 s.

Run: ``python bench/bench_plants.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import subprocess
import sys
import time

import common
import numpy as np
import scipy.integrate
import scipy.signal

COLD = """
import time
import numpy as np
from plants import paper_datasets
from sysid import lti
t = time.perf_counter()
lti.simulate(np.eye(1)[None], np.ones((1, 1, 1)), np.zeros((4, 1)))  # numba's one-time start-up
t_init = time.perf_counter() - t
t = time.perf_counter(); paper_datasets(); print(t_init, time.perf_counter() - t)
"""


def main() -> None:
    out = subprocess.run(
        [sys.executable, "-c", COLD], capture_output=True, text=True, check=True, cwd=common.ROOT
    ).stdout.split()
    numba_init, cold = float(out[0]), float(out[1])
    from plants import DualTable, NonlinearDualTable, paper_datasets
    from plants import nonlinear as nlmod
    from plants.datasets import wave_references

    paper_datasets()
    warm = common.best_time(paper_datasets, repeats=5)

    plant = DualTable()
    refs = [wave_references(w)[0] for w in ("elcentro", "chichi", "kobe", "artificial")]
    Ad, Bd, C, D = plant.discretize(0.01)
    t_ours = common.best_time(lambda: [plant.response(u, 0.01) for u in refs])
    system = (Ad, Bd, C, D, 0.01)
    t_dlsim = common.best_time(lambda: [scipy.signal.dlsim(system, u) for u in refs], repeats=3)
    np.testing.assert_allclose(
        plant.response(refs[0], 0.01), scipy.signal.dlsim(system, refs[0])[1], atol=1e-9
    )

    nl = NonlinearDualTable()
    u = refs[0]
    nl.response(u, 0.01)
    t_nl = common.best_time(lambda: nl.response(u, 0.01), repeats=3, min_total=0.0)

    # peer: solve_ivp on the same right-hand side (4 s, held references)
    Af, Bf, Cf = nlmod.recorder.antialias_filter(0.01)
    rec = np.array([0, 1], dtype=np.int64)
    ns = 30 + rec.size * Af.shape[0]
    d = np.empty(ns)
    sig = np.empty(21)
    bf, cf = Bf[:, 0].copy(), Cf[0].copy()

    def rhs(t: float, s: np.ndarray) -> np.ndarray:
        k = min(int(t / 0.01), 399)
        nlmod._rhs(s, u[k], nl._P, nl._spec, 1.0, Af, bf, cf, rec, d, sig)
        return d.copy()

    t0 = time.perf_counter()
    sol = scipy.integrate.solve_ivp(
        rhs, (0.0, 4.0), np.zeros(ns), method="RK45", max_step=0.01, rtol=1e-6, atol=1e-9
    )
    t_ivp = (time.perf_counter() - t0) * 10.0

    peer_rows = "\n".join(
        [
            "| exact ZOH simulation of the four 40 s datasets "
            f"| {t_ours * 1e3:.2f} ms (compiled loop) "
            f"| {t_dlsim * 1e3:.1f} ms (`scipy.signal.dlsim`) | {t_dlsim / t_ours:.0f}x |",
            f"| 40 s nonlinear run | {t_nl:.3f} s (fixed-step RK4, 4 kHz, compiled) "
            f"| {t_ivp:.1f} s "
            f"(`solve_ivp` RK45 on the same equations: a 4 s run x 10, {sol.nfev} evaluations "
            f"per 4 s) | {t_ivp / t_nl:.0f}x |",
        ]
    )
    lines = [
        f"| four linear datasets, `paper_datasets()`, fresh process | {cold:.3f} s | < 0.2 s | "
        f"{'met' if cold < 0.2 else 'NOT MET'} |",
        f"| four linear datasets, `paper_datasets()`, repeated | {warm:.3f} s | < 0.2 s | "
        f"{'met' if warm < 0.2 else 'NOT MET'} |",
        f"| 40 s nonlinear run (RK4, 4 kHz) | {t_nl:.3f} s | < 5 s | "
        f"{'met' if t_nl < 5 else 'NOT MET'} |",
    ]
    body = f"""
Script: `bench/bench_plants.py`. Machine: {common.machine()}.

| what | time | target | |
|---|---|---|---|
{chr(10).join(lines)}

Peers in the same run:

| kernel | ours | peer | speed-up |
|---|---|---|---|
{peer_rows}

The fresh-process time includes parsing the record files and loading the
compiled kernels from numba's on-disk cache, but not numba's own one-time
start-up in a process ({numba_init:.3f} s here, paid by whichever compiled
function runs first; the very first run after an install also compiles the
kernels, a few seconds once). The repeated call redoes everything but the
parsing of the record files, the artificial wave's spectrum matching included.
"""
    print(body)
    path = common.write_section("plants", "Dual-table datasets and the nonlinear plant", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
