"""Benchmark: LSTM training and inference on this CPU.

Targets: the default training (seed protocol: El Centro's training split) in
at most 120 s, goal 60 s; and the inference time for 4000 steps.

Peers in the same run: the same training without the initial-state encoder
(``init_window=0``, the seed's zero initial state, same number of
iterations); batch ARX(4,4,1) on the same data, for scale; and, for
inference, a bare ``torch.nn.LSTM`` forward pass of the same size.

Run: ``python bench/bench_lstm.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import time

import common  # puts the repository on sys.path
import numpy as np
import torch

from estimators import ARX, LSTM
from plants import paper_datasets
from sysid import IOData


def timed(fn) -> tuple[float, object]:
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def main() -> None:
    ds = paper_datasets()
    train, test = ds["elcentro"]
    t_fit, est = timed(lambda: LSTM(verbose=False).fit(train))
    t_zero, _ = timed(lambda: LSTM(verbose=False, init_window=0).fit(train))
    t_arx = common.best_time(lambda: ARX(na=4, nb=4, nk=1).fit(train))
    long = IOData(u=np.vstack([train.u, test.u]), y=np.vstack([train.y, test.y]), dt=train.dt)
    t_pred = common.best_time(lambda: est.predict(long), repeats=10)
    lstm = torch.nn.LSTM(2, 15, 1, batch_first=True)
    x = torch.zeros(1, 4000, 2)

    def bare():
        with torch.no_grad():
            lstm(x)

    with torch.no_grad():
        torch.set_num_threads(1)
        t_bare = common.best_time(bare, repeats=10)
    iterations = len(est.history_) * int(np.ceil(((len(train) - 210) // 2 + 1) / 32))
    verdict = "met (goal of 60 s too)" if t_fit <= 60 else ("met" if t_fit <= 120 else "NOT MET")
    table = [
        ("default `LSTM().fit` on El Centro's training split", f"{t_fit:.1f} s",
         f"target <= 120 s, goal 60 s: {verdict}; {iterations} Adam iterations"),
        ("the same with `init_window=0` (seed's zero initial state)", f"{t_zero:.1f} s",
         "peer: the encoder's share of the cost"),
        ("`ARX(4,4,1).fit` on the same data", f"{t_arx * 1e3:.2f} ms", "for scale"),
        ("`predict` of 4000 steps (simulation)", f"{t_pred * 1e3:.2f} ms",
         "scalers, initial state, read-out included"),
        ("bare `torch.nn.LSTM(2, 15)` forward over 4000 steps", f"{t_bare * 1e3:.2f} ms", "peer"),
    ]  # fmt: skip
    rows = "\n".join(f"| {a} | {b} | {c} |" for a, b, c in table)
    body = f"""
Script: `bench/bench_lstm.py`. Machine: {common.machine()}; torch {torch.__version__}, 1 thread.

| what | time | note |
|---|---|---|
{rows}
"""
    print(body)
    path = common.write_section("lstm", "LSTM training and inference", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
