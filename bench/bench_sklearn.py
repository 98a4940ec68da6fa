"""Benchmark: scikit-learn's GridSearchCV over ARX orders, serial against ``n_jobs=2``.

Target: ``GridSearchCV(n_jobs=2)`` is not slower than serial on a search that
takes seconds (it was 6x slower when every worker imported the toolkit's
heavy dependencies). The search: ARX orders na, nb in 1..6 (36 candidates) on
a 60 000-sample record of the synthetic coupled pair, three forward-chaining
folds, scored by simulation RMSE (dB). The parallel search runs twice: with
fresh worker processes (their start-up and imports included) and with the
workers joblib keeps.

Run: ``python bench/bench_sklearn.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import time
import warnings

import common  # puts the repository on sys.path
import numpy as np


def _search(blocks: list, n_jobs: int) -> float:
    from sklearn.model_selection import GridSearchCV

    from estimators import ARX
    from sysid.model_selection import ForwardChainingSplit, make_scorer

    grid = {"na": [1, 2, 3, 4, 5, 6], "nb": [1, 2, 3, 4, 5, 6]}
    search = GridSearchCV(ARX(nk=1), grid, cv=ForwardChainingSplit(3),
                          scoring=make_scorer("rmse_db"), n_jobs=n_jobs)  # fmt: skip
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        search.fit(blocks)
    return time.perf_counter() - t0


def main() -> None:
    from plants.synthetic import coupled_pair
    from sysid.model_selection import time_blocks

    plant = coupled_pair()
    data = plant.simulate(np.random.default_rng(4).standard_normal((60000, 2)), plant.dt)
    blocks = time_blocks(data, 5)
    serial = min(_search(blocks, 1) for _ in range(2))
    cold = _search(blocks, 2)
    warm = _search(blocks, 2)
    met = "met" if cold <= serial else "NOT MET"
    body = f"""
Script: `bench/bench_sklearn.py`. Machine: {common.machine()}.

{__doc__.split("Run:")[0].split(chr(10), 2)[2].strip()}

| search | wall time | target |
|---|---|---|
| serial (`n_jobs=1`), best of 2 | {serial:.2f} s | |
| `n_jobs=2`, fresh workers | {cold:.2f} s | not slower than serial: {met} |
| `n_jobs=2`, workers kept | {warm:.2f} s | |
"""
    print(body)
    path = common.write_section("sklearn", "GridSearchCV: serial vs two workers", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
