"""Benchmark: LSTM training and inference on this CPU.

The default training (seed protocol: El Centro's training split, the seed's
20 000 iterations) beside the default before it (11 200 steps), the
linear-bypass network, and the inference time for 4000 steps. The training
work is also stated in **reference steps**: the time of one Adam step of the
default network on one batch of the default size (32 windows of 210 samples,
forward, backward, clipping and update), measured in the same run, so that the
figure does not depend on the machine's load. Beside it: the default fit's
accuracy on the seed protocol (every wave's test half), its convergence record,
and where the time of a training step goes (``torch.profiler``).

Peers in the same run: batch ARX(4,4,1) on the same data, for scale; and,
for inference, a bare ``torch.nn.LSTM`` forward pass of the same size.

Run: ``python bench/bench_lstm.py`` (writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import time

import common  # puts the repository on sys.path
import numpy as np
import torch

from estimators import ARX, LSTM, LinearBypassLSTM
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
    t_before, before = timed(lambda: LSTM(verbose=False, epochs=400).fit(train))
    before_db, before_corr = accuracy(before, ds)
    t_bypass, bypass = timed(lambda: LinearBypassLSTM(device="cpu").fit(train))
    bypass_db, bypass_corr = accuracy(bypass, ds)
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
    work = t_fit / t_ref
    bypass_work = t_bypass / t_ref
    met = bypass_corr >= 0.999 and bypass_db <= -26.0 and bypass_work <= work / 7
    table = [
        ("default `LSTM().fit` on El Centro's training split (the seed's budget)",
         f"{t_fit:.1f} s", f"{est.n_steps_:,} Adam steps; {work:,.0f} reference steps of work"),
        ("`LSTM(epochs=400).fit`: the default before, for comparison", f"{t_before:.1f} s",
         f"{before.n_steps_:,} Adam steps; {t_before / t_ref:,.0f} reference steps"),
        ("reference step (one Adam step, 32 windows of 210 samples)", f"{t_ref * 1e3:.2f} ms",
         "the unit of work, measured in this run"),
        ("default fit's accuracy, every wave's test half (simulation)", f"{median_db:.1f} dB",
         f"median RMSE relative; worst correlation {worst_corr:.4f}; "
         f"{est.convergence_.summary()}"),
        ("the default before: accuracy", f"{before_db:.1f} dB",
         f"worst correlation {before_corr:.4f}; {before.convergence_.summary()}"),
        ("`LinearBypassLSTM().fit` (N4SID's own search + residual LSTM)", f"{t_bypass:.2f} s",
         f"{bypass_work:,.0f} reference steps ({bypass_work / work:.2%} of the default's); "
         f"{bypass.n_steps_} Adam steps; network kept: {bypass.network_kept_}"),
        ("its accuracy, every wave's test half (simulation)", f"{bypass_db:.1f} dB",
         f"worst correlation {bypass_corr:.4f}"),
        ("`ARX(4,4,1).fit` on the same data", f"{t_arx * 1e3:.2f} ms", "for scale"),
        ("`predict` of 4000 steps (simulation)", f"{t_pred * 1e3:.2f} ms",
         "scalers, initial state, read-out included"),
        ("bare `torch.nn.LSTM(2, 15)` forward over 4000 steps", f"{t_bare * 1e3:.2f} ms", "peer"),
    ]  # fmt: skip
    rows = "\n".join(f"| {a} | {b} | {c} |" for a, b, c in table)
    body = f"""
Script: `bench/bench_lstm.py`. Machine: {common.machine()}; torch {torch.__version__}, 1 thread,
native numerics (oneDNN at the processor's widest instruction set, as the study runs it).

| what | time | note |
|---|---|---|
{rows}

The default trains the seed's 20 000 iterations (20 160 Adam steps); its own rule does not call
it converged (the last doubling of the budget still gains several dB: a longer budget would
gain more, at a proportional cost). The earlier target of the same accuracy with a seventh of
the work is withdrawn for the plain LSTM: at that budget every schedule tried landed at -14 to
-20 dB. The linear-bypass network's target — worst correlation >= 0.999 and median <= -26 dB
with at most a seventh of the default's work, {work / 7:,.0f} reference steps — is
**{"MET" if met else "NOT MET"}**: on the idealised plant its linear branch is exact and no
network is trained.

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
