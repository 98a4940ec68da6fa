"""Benchmark: the LSTM on the nonlinear table, beside the best linear model.

The nonlinear dual table (``plants.NonlinearDualTable``: servo-valve flow,
friction, stroke limits) is where a recurrent network should earn its place. On
the travelling-wave data (El Centro's training half, as the seed trains; every
wave's test half; table 2's reference table 1's delayed 0.05 s — this project's
assumption, the seed states no relation), without noise and at 30 dB SNR on the
measured outputs, this script fits

* the LSTM at its default budget (the seed's 15 units), with a larger network
  (30 units) and in autoregressive mode (y(t-1) as an input), and
* the linear estimators ARX, N4SID and SSEST with their automatic orders,

and scores every model by simulation (free run from the initial window) against
the clean outputs of every wave's test half: median RMSE in dB relative
(Eq. 17) and worst correlation (Eq. 18). Every fit states its time, its work in
reference steps (one Adam step of the default network on 32 windows of 210
samples, measured in the same run) and, for the LSTM, its convergence record.

Run: ``python bench/bench_lstm_nonlinear.py`` (about half an hour on one core;
writes its section of reports/benchmarks.md).
"""

from __future__ import annotations

import time
import warnings

import common  # puts the repository on sys.path
import numpy as np
import torch
from bench_lstm import reference_step

from estimators import ARX, LSTM, N4SID, SSEST
from plants import paper_datasets
from sysid.estimator import score_table

SNR_DB = 30.0
DEFAULT = "LSTM, 15 units (default)"
CANDIDATES = {
    DEFAULT: lambda: LSTM(verbose=False),
    "LSTM, 30 units": lambda: LSTM(verbose=False, hidden_size=30),
    "LSTM, 15 units, autoregressive": lambda: LSTM(verbose=False, autoregressive=True),
    "ARX (automatic orders)": lambda: ARX(na="auto", nb="auto"),
    "N4SID (automatic order)": lambda: N4SID(),
    "SSEST (automatic order)": lambda: SSEST(),
}


def scores(est, measured, clean) -> tuple[float, float]:
    """Median simulation RMSE (dB, relative to the clean signal) and worst correlation."""
    rmse, corr = [], []
    for wave, (_, test) in measured.items():
        table = score_table(clean[wave][1], est.predict(test), est.n_initial_, None)
        rmse += list(table["rmse_db"])
        corr += list(table["correlation"])
    return float(np.median(rmse)), float(np.min(corr))


def main() -> None:
    torch.set_num_threads(1)
    clean = paper_datasets(plant="nonlinear")
    noisy = paper_datasets(plant="nonlinear", snr_db=SNR_DB, seed=0)
    t_ref = None
    rows = []
    for label, measured in (("noise-free", clean), (f"{SNR_DB:g} dB SNR", noisy)):
        train = measured["elcentro"][0]
        for name, make in CANDIDATES.items():
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                t0 = time.perf_counter()
                est = make().fit(train)
                t_fit = time.perf_counter() - t0
            if t_ref is None and isinstance(est, LSTM):
                t_ref = reference_step(est)
            median_db, worst = scores(est, measured, clean)
            if isinstance(est, LSTM):
                note = f"{est.n_steps_} Adam steps; {est.convergence_.summary()}"
            else:
                note = f"order {getattr(est, 'order_', None) or est.orders_}"
                if caught:
                    note += "; " + "; ".join(sorted({type(w.message).__name__ for w in caught}))
            rows.append((label, name, median_db, worst, t_fit, note))
            print(rows[-1], flush=True)
    assert t_ref is not None
    write(rows, t_ref)


def verdicts(rows: list[tuple[str, str, float, float, float, str]]) -> list[str]:
    """Per data condition: the best linear model, the best LSTM, and how far apart (dB)."""
    out = []
    for label in dict.fromkeys(r[0] for r in rows):
        mine = [r for r in rows if r[0] == label]
        lstm = min((r for r in mine if r[1].startswith("LSTM")), key=lambda r: r[2])
        linear = min((r for r in mine if not r[1].startswith("LSTM")), key=lambda r: r[2])
        unconverged = sum("not converged" in r[5] for r in mine if r[1].startswith("LSTM"))
        better, worse = (linear, lstm) if linear[2] < lstm[2] else (lstm, linear)
        by_name = {r[1]: r[2] for r in mine}
        default = by_name[DEFAULT]
        others = "; ".join(
            f"{name.removeprefix('LSTM, ')}: {by_name[name] - default:+.1f} dB against the default"
            for name in by_name if name.startswith("LSTM") and name != DEFAULT
        )  # fmt: skip
        out.append(
            f"* {label}: the best is {better[1]} ({better[2]:.1f} dB), {worse[2] - better[2]:.1f} "
            f"dB better than the best {'LSTM' if worse is lstm else 'linear model'} "
            f"({worse[1]}, {worse[2]:.1f} dB); {others}; {unconverged} of the "
            f"{sum(r[1].startswith('LSTM') for r in mine)} LSTM fits had not converged by their "
            "rule."
        )
    return out


def write(rows: list[tuple[str, str, float, float, float, str]], t_ref: float) -> None:
    """Write the section of reports/benchmarks.md from the fits' rows."""
    table = "\n".join(
        f"| {lab} | {name} | {db:.1f} | {corr:.4f} | {t:.1f} s ({t / t_ref:,.0f}) | {note} |"
        for lab, name, db, corr, t, note in rows
    )
    summary = "\n".join(verdicts(rows))
    body = f"""
Script: `bench/bench_lstm_nonlinear.py`. Machine: {common.machine()}; torch {torch.__version__},
1 thread. Nonlinear dual table, travelling-wave data (El Centro's training half; every wave's
test half; the 0.05 s delay of table 2 is this project's assumption); simulation scored against
the clean outputs. Work in reference steps: one Adam step of the default network on 32 windows
of 210 samples, {t_ref * 1e3:.2f} ms in this run.

| data | model | median RMSE (dB) | worst correlation | fit time (reference steps) | note |
|---|---|---|---|---|---|
{table}

{summary}

(Negative: better than the default network.) Every LSTM fit had the estimator's default
budget, 11 200 Adam steps; where its rule says "not converged", the comparison is with a
network still learning. "Best linear" is the best of the three linear estimators here (the
study's BJ and OE are not among them); every number is one initialisation and one noise draw
(seed 0), scored on the training relation only (the travelling-wave test halves).
"""
    print(body)
    path = common.write_section("lstm-nonlinear", "The LSTM on the nonlinear table", body)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
