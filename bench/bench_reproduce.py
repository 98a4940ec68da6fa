"""Benchmark: the main job, ``make reproduce``.

Targets: at most 30 minutes on this 2-core machine (the seed-budget LSTM's
fits are most of it), and a rerun from the results store within 10 s. Runs
``sysid reproduce`` twice in fresh processes: first with an empty store
(every run computed, two worker processes), then again with the store kept
(every run read back). The reports go to a scratch folder, so the committed
ones are not touched — unless ``--out DIR --store FILE`` name them (the store
is emptied first): then the measured run is also the one that regenerates the
committed reports.

Run: ``python bench/bench_reproduce.py [--out reports --store results/paper.sqlite]``
(writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import common  # puts the repository on sys.path


def _run(out: Path, store: Path, parts: str | None = None) -> float:
    cmd = [
        sys.executable,
        "-m",
        "sysid.cli",
        "reproduce",
        "--out",
        str(out),
        "--store",
        str(store),
        "--no-progress",
    ]
    if parts:
        cmd += ["--parts", parts]
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, cwd=common.ROOT)
    return time.perf_counter() - t0


def main() -> None:
    from sysid.study import expand, load_config

    cfg = load_config(common.ROOT / "configs" / "paper.toml")
    specs = expand(cfg)
    conditions = len({(s.plant.name, s.protocol.name, s.snr_db) for s in specs})
    noisy = len({(s.plant.name, s.protocol.name, s.snr_db) for s in specs if s.snr_db is not None})
    levels = ", ".join("none" if v is None else f"{v:g} dB" for v in cfg.snr_db)
    n_estimators = len(cfg.estimators)
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, help="reports folder (default: a scratch one)")
    parser.add_argument("--store", type=Path, help="results store, emptied first")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp) / "reports"
        store = args.store or Path(tmp) / "paper.sqlite"
        for leftover in (store, Path(f"{store}-wal"), Path(f"{store}-shm")):
            leftover.unlink(missing_ok=True)  # from an empty store
        fresh = _run(out, store)
        rerun = _run(out, store)
        paper_only = _run(out, store, "paper")
    rows = "\n".join(
        [
            f"| `sysid reproduce`, empty results store | {fresh:.0f} s ({fresh / 60:.1f} min) | "
            f"<= 1800 s: {'met' if fresh <= 1800 else 'NOT MET'} |",
            f"| `sysid reproduce` again, every run from the store | {rerun:.1f} s | <= 10 s: "
            f"{'met' if rerun <= 10 else 'NOT MET'} |",
            f"| of which the paper study and its report alone | {paper_only:.1f} s | |",
        ]
    )
    body = f"""
Script: `bench/bench_reproduce.py`. Machine: {common.machine()}.

`sysid reproduce` (what `make reproduce` runs) in a fresh process each time:
the paper study of `configs/paper.toml` — {len(specs)} runs: {conditions} training conditions
(the idealised, realistic and nonlinear tables × the travelling-wave protocol and a designed
input at the noise levels {levels}, and the noise-free components protocol), the {noisy} noisy
ones repeated over {len(cfg.seeds)} draws, each with {n_estimators} estimators (orders chosen on
the training data; the three networks on the seed's protocol only, the seed-budget LSTM on two
draws) and its references, scored on {len(cfg.tests)} test conditions, in 2 worker
processes — its report, and the synthetic, plant and damage-tracking reports.

| what | wall time | target |
|---|---|---|
{rows}

The rerun finds every run in the store and rewrites no part whose inputs (the study's runs, the
code) are unchanged. The fresh run's target: {"met" if fresh <= 1800 else "NOT MET"}; the rerun's:
{"met" if rerun <= 10 else "NOT MET"}.
"""
    print(body)
    path = common.write_section("reproduce", "The main job: make reproduce", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
