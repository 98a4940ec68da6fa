"""Benchmark: oversubscription — each study worker's own BLAS and torch threads.

A study runs its fits in as many worker processes as cores
(``sysid.study.backends.joblib``). Each worker computes with one thread
(``sysid.study.execution.execute`` runs every fit under
``threadpool_limits(1)``; the LSTM sets torch's threads to 1). Here the same
fits run in two workers on this machine's two cores twice: as the study runs
them, and with every worker's libraries left to their own thread counts
(OpenBLAS and OpenMP at the number of cores, torch's intra-op pool too), so
that 2 workers x 2 threads compete for 2 cores. Measured: wall time of the
batch, and the CPU time per fit (all of a worker's threads).

Run: ``python bench/bench_threads.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import time
import warnings

import common  # puts the repository on sys.path
from joblib import Parallel, delayed, parallel_config

FITS = ("n4sid", "oe", "ssest", "lstm")


def fit(name: str, limited: bool) -> tuple[str, float]:
    """CPU seconds of one fit in this worker (all its threads)."""
    import contextlib

    import torch
    from threadpoolctl import threadpool_limits

    from estimators import LSTM, N4SID, OE, SSEST
    from plants import paper_datasets

    train = paper_datasets(plant="nonlinear", snr_db=30.0, seed=1)["elcentro"][0]
    make = {
        "n4sid": lambda: N4SID(),
        "oe": lambda: OE(nb=6, nf=6, nk=1),
        "ssest": lambda: SSEST(),
        "lstm": lambda: LSTM(epochs=20, verbose=False, device="cpu", n_threads=None),
    }[name]
    if not limited:
        torch.set_num_threads(2)
    ctx = threadpool_limits(limits=1) if limited else contextlib.nullcontext()
    with ctx, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = make()
        if name == "lstm" and not limited:
            est.set_params(n_threads=2)
        start = time.process_time()
        est.fit(train)
        return name, time.process_time() - start


def batch(limited: bool) -> tuple[float, dict[str, float]]:
    """Wall time of every fit twice over two workers, and the median CPU time per fit."""
    jobs = [f for f in FITS for _ in range(2)]
    start = time.perf_counter()
    # inner_max_num_threads=2 lets a worker's libraries use both cores (joblib caps them at
    # cores // workers otherwise): the oversubscribed case
    with parallel_config(backend="loky", inner_max_num_threads=None if limited else 2):
        out = Parallel(n_jobs=2)(delayed(fit)(f, limited) for f in jobs)
    wall = time.perf_counter() - start
    cpu: dict[str, list[float]] = {}
    for name, seconds in out:
        cpu.setdefault(name, []).append(seconds)
    return wall, {k: sorted(v)[len(v) // 2] for k, v in cpu.items()}


def main() -> None:
    batch(True)  # warm-up: imports, numba's cache
    wall_one, cpu_one = batch(True)
    wall_many, cpu_many = batch(False)
    rows = "\n".join(
        f"| `{k}` | {cpu_one[k]:.2f} s | {cpu_many[k]:.2f} s | {cpu_many[k] / cpu_one[k]:.1f}x |"
        for k in FITS
    )
    body = f"""
Script: `bench/bench_threads.py`. Machine: {common.machine()}.

Each fit twice, in two worker processes on the two cores (the nonlinear table at 30 dB,
El Centro's training half): as a study runs them (one thread per worker) and with each
worker's BLAS, OpenMP and torch threads at the number of cores (2 workers x 2 threads).

| fit | CPU per fit, one thread per worker (the study) | CPU per fit, 2 threads per worker | ratio |
|---|---|---|---|
{rows}

Wall time of the batch: {wall_one:.1f} s with one thread per worker, {wall_many:.1f} s with two.
The study computes every fit with one thread per worker
(`sysid.study.execution.execute`: `threadpool_limits(1)`; the LSTM sets torch's threads to 1).
"""
    print(body)
    path = common.write_section("threads", "Oversubscription: threads per study worker", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
