"""Benchmark: how fast the command line answers, and compilation kept out of fit times.

Targets: ``sysid --help``, ``sysid estimators``, ``sysid plants`` and
``from estimators import ARX`` under 1 s, side by
side with a peer in the same run (``python -c "import numpy"``: the floor of
any scientific Python command); and on a fresh install (an empty numba
cache) the compilation of the recursive estimators' kernels is paid in
:meth:`~sysid.estimator.Estimator.warm_up` — reported apart — while the
timed fit after it runs at its warm speed.

Run: ``python bench/bench_cli.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import common  # puts the repository on sys.path


def _wall(args: list[str], repeats: int = 5, env: dict[str, str] | None = None) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, capture_output=True, cwd=common.ROOT, env=env)
        best = min(best, time.perf_counter() - t0)
    return best


FIT = """
import json, time, warnings
warnings.simplefilter("ignore")
import numpy as np
from estimators.rls import RLS
from sysid.data import IOData
rng = np.random.default_rng(0)
data = IOData(u=rng.standard_normal((2000, 2)), y=rng.standard_normal((2000, 2)), dt=0.01)
compile_s = RLS.warm_up()
t0 = time.perf_counter(); RLS(na=4, nb=4).fit(data); fit_s = time.perf_counter() - t0
print(json.dumps({"compile": compile_s, "fit": fit_s}))
"""


def _fresh_fit() -> tuple[dict[str, float], dict[str, float]]:
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):  # an empty cache, then the cache the first run wrote
            out = subprocess.run([sys.executable, "-c", FIT], check=True, capture_output=True,
                                 text=True, cwd=common.ROOT, env=env)  # fmt: skip
            runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    return runs[0], runs[1]


def main() -> None:
    peer = _wall([sys.executable, "-c", "import numpy"])
    help_s = _wall([sys.executable, "-m", "sysid.cli", "--help"])
    est_s = _wall([sys.executable, "-m", "sysid.cli", "estimators"])
    plants_s = _wall([sys.executable, "-m", "sysid.cli", "plants"])
    arx_s = _wall([sys.executable, "-c", "from estimators import ARX"])
    fresh, cached = _fresh_fit()
    ok = max(help_s, est_s, plants_s, arx_s) < 1 and fresh["fit"] < 0.5
    met = {
        k: "met" if v < 1 else "NOT MET"
        for k, v in (("help", help_s), ("est", est_s), ("plants", plants_s), ("arx", arx_s))
    }
    body = f"""
Script: `bench/bench_cli.py`. Machine: {common.machine()}. Best of 5 fresh processes.

| command | wall time | target |
|---|---|---|
| peer: `python -c "import numpy"` | {peer:.2f} s | |
| `sysid --help` | {help_s:.2f} s | < 1 s: {met["help"]} |
| `sysid estimators` (every estimator with its defaults) | {est_s:.2f} s | < 1 s: {met["est"]} |
| `sysid plants` (every plant with its options) | {plants_s:.2f} s | < 1 s: {met["plants"]} |
| `python -c "from estimators import ARX"` | {arx_s:.2f} s | < 1 s: {met["arx"]} |

`sysid estimators` reads each estimator's defaults from its source (no
estimator module, torch, pandas or numba is imported); python-control (which
imports matplotlib.pyplot), scipy.signal, scipy.stats, pandas and statsmodels
are imported where they are used, not when ARX or a plant is.

Compilation and fit time of RLS(4, 4) on 2000 samples, 2 outputs, in a fresh
process with an empty numba cache (a fresh install) and again with the cache
that run wrote:

| numba cache | `warm_up()` (compilation, reported apart) | timed fit |
|---|---|---|
| empty (fresh install) | {fresh["compile"]:.2f} s | {fresh["fit"] * 1e3:.1f} ms |
| written by the first run | {cached["compile"]:.2f} s | {cached["fit"] * 1e3:.1f} ms |

A study calls `warm_up()` once per process and class before its first timed
fit (stored per run as `compile_seconds`): no fit time in a report includes
compilation. Targets: {"met" if ok else "NOT MET"}.
"""
    print(body)
    path = common.write_section("cli", "Command-line start-up and compilation", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
