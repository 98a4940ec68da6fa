"""Benchmark: the main job, ``make reproduce``.

Targets: at most 10 minutes on this 2-core machine (goal 5), and a rerun from
the results store within 10 s. Runs ``sysid reproduce`` twice in fresh
processes: first with an empty store (every run computed, two worker
processes), then again with the store kept (every run read back). The
reports go to a scratch folder, so the committed ones are not touched.

Run: ``python bench/bench_reproduce.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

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
    with tempfile.TemporaryDirectory() as tmp:
        out, store = Path(tmp) / "reports", Path(tmp) / "paper.sqlite"
        fresh = _run(out, store)
        rerun = _run(out, store)
        paper_only = _run(out, store, "paper")
    goal = " (goal met)" if fresh <= 300 else ""
    rows = "\n".join(
        [
            f"| `sysid reproduce`, empty results store | {fresh:.0f} s | <= 600 s, goal 300 s: "
            f"{'met' if fresh <= 600 else 'NOT MET'}{goal} |",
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
the training data) and its references, scored on {len(cfg.tests)} test conditions, in 2 worker
processes — its report, and the synthetic, plant and damage-tracking reports.

| what | wall time | target |
|---|---|---|
{rows}

The rerun finds every run in the store and rewrites no part whose inputs (the study's runs, the
code) are unchanged. The fresh run's target: {"met" if fresh <= 600 else "NOT MET"}; the rerun's:
{"met" if rerun <= 10 else "NOT MET"}.
"""
    print(body)
    path = common.write_section("reproduce", "The main job: make reproduce", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
