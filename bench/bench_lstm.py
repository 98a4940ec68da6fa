"""Benchmark: LSTM training and inference on this CPU.

Targets: the default training (seed protocol: El Centro's training split) in
at most 120 s, goal 60 s; and the inference time for 4000 steps. The training
work is also stated in **reference steps**: the time of one Adam step of the
default network on one batch of the default size (32 windows of 210 samples,
forward, backward, clipping and update), measured in the same run, so that the
figure does not depend on the machine's load. Beside it: the default fit's
accuracy on the seed protocol (every wave's test half), its convergence record,
and where the time of a training step goes (``torch.profiler``).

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


def reference_step(est: LSTM, batch: int = 32, length: int = 210) -> float:
    """Best time of one Adam step of ``est``'s network on a default-sized batch (module doc)."""
    net = est.network_.train()
    gen = torch.Generator().manual_seed(0)
    X = torch.randn(batch, length, net.lstm.input_size, generator=gen)
    Y = torch.randn(batch, length, est.n_outputs_, generator=gen)
    opt = torch.optim.Adam(net.parameters(), lr=1e-9)  # the cost, not the weights, is measured
    nu = est.n_inputs_

    def step() -> None:
        opt.zero_grad()
        loss = est._loss(net, X, Y, nu, int(est.init_window))
        loss.backward()
        torch.nn.utils.clip_grad_norm_(net.parameters(), 1.0)
        opt.step()

    t = common.best_time(step, repeats=20)
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        for _ in range(10):
            step()
    reference_step.profile = prof.key_averages().table(  # type: ignore[attr-defined]
        sort_by="self_cpu_time_total", row_limit=8
    )
    net.eval()
    return t


def accuracy(est: LSTM, ds) -> tuple[float, float]:
    """Median simulation RMSE (dB, relative) and worst correlation over every wave's test half."""
    rmse, corr = [], []
    for _, test in ds.values():
        s = est.score_table(test)
        rmse += list(s["rmse_db"])
        corr += list(s["correlation"])
    return float(np.median(rmse)), float(np.min(corr))


def main() -> None:
    torch.set_num_threads(1)
    ds = paper_datasets()
    train, test = ds["elcentro"]
    t_fit, est = timed(lambda: LSTM(verbose=False).fit(train))
    t_ref = reference_step(est)
    median_db, worst_corr = accuracy(est, ds)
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
    iterations = est.n_steps_
    verdict = "met (goal of 60 s too)" if t_fit <= 60 else ("met" if t_fit <= 120 else "NOT MET")
    work = t_fit / t_ref
    table = [
        ("default `LSTM().fit` on El Centro's training split", f"{t_fit:.1f} s",
         f"target <= 120 s, goal 60 s: {verdict}; {iterations} Adam iterations"),
        ("reference step (one Adam step, 32 windows of 210 samples)", f"{t_ref * 1e3:.2f} ms",
         f"the default fit is {work:,.0f} reference steps of work"),
        ("default fit's accuracy, every wave's test half (simulation)", f"{median_db:.1f} dB",
         f"median RMSE relative; worst correlation {worst_corr:.4f}; "
         f"{est.convergence_.summary()}"),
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

Target of a faster default (same accuracy, worst correlation >= 0.999 and median <= -26 dB,
with at most a seventh of this work, {work / 7:,.0f} reference steps): **NOT MET** — the default
is unchanged. In trials made outside this script (not rerun here), at that budget every
variant lands near -20 dB: shorter windows (50, 30), fewer window starts (strides 10, 20,
100), random-phase windows, full-batch L-BFGS, 11 200 steps of 4 windows, and cosine
schedules from lr 0.005, 0.01 or 0.02 down to 1e-6 (-17.1, -18.1,
-19.8 dB; worst correlation 0.966-0.982). The time is the LSTM kernel's (table below), linear
in windows x samples; oneDNN's kernel is already 4x faster than the reference one. A network
started from the best linear model (N4SID in standardised units written into the LSTM's
weights at small signal amplitude: the cell is then linear to -55 to -60 dB) reaches -55 to
-60 dB without training, but no optimizer tried could refine it: with Adam the training loss
rose 1000-fold within the first epoch even at lr = 1e-7 (five steps on the nonlinear plant: each
tensor's step put back alone showed the gate biases, the input weights and the encoder to carry
the rise), and L-BFGS (strong Wolfe) took no step that lowered it. Without a refinement such a
start makes the LSTM the linear model in another form, and it is not the default.

Where a training step's time goes (`torch.profiler`, 10 reference steps, top operators by self
time):

```
{reference_step.profile}
```
"""
    print(body)
    path = common.write_section("lstm", "LSTM training and inference", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
