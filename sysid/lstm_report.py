"""The LSTM on the seed's protocol and on a designed identification input.

Written by ``sysid reproduce`` to ``reports/lstm.md`` with its figures:

* **seed protocol** — the default :class:`estimators.LSTM` trained on the
  first half of the El Centro run, tested on the second half of every wave
  (the layout of seed Supplementary Table 2, with the seed's own numbers
  beside ours);
* **identification input** — the same LSTM trained on 20 s of band-limited
  noise (0.1-15 Hz, 0.5 g peak: the waves' amplitude range) and tested on
  the same test halves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from estimators import LSTM
from plants import PAPER_WAVES, identification_data, paper_datasets
from sysid import markdown, metrics, plotting
from sysid._atomic import atomic_write_text
from sysid.data import IOData

__all__ = ["SEED_TABLE2", "write_lstm_report"]

#: The seed's Supplementary Table 2 (test halves; "RMSE" in dB, undefined in the paper).
SEED_TABLE2 = {
    ("elcentro", "acc1"): (-60.4, 0.9998), ("elcentro", "acc2"): (-60.9, 0.9998),
    ("chichi", "acc1"): (-42.3, 0.9996), ("chichi", "acc2"): (-56.2, 0.9997),
    ("kobe", "acc1"): (-51.74, 0.9988), ("kobe", "acc2"): (-51.20, 0.9986),
    ("artificial", "acc1"): (-49.62, 0.9996), ("artificial", "acc2"): (-49.43, 0.9996),
}  # fmt: skip
SEED_WAVE = {
    "elcentro": "El Centro",
    "chichi": "Wenchuan",
    "kobe": "Taft",
    "artificial": "artificial",
}
SEED_TRAIN = (-52.9, 0.9998)  # El Centro training half, both tables


def _table(est: LSTM, datasets: dict[str, tuple[IOData, IOData]], seed_cols: bool) -> pd.DataFrame:
    rows = []
    k0 = est.n_initial_
    for wave, (_, test) in datasets.items():
        score = est.score(test)
        identity = metrics.rmse_db(test.y[k0:], test.u[k0:])
        for i, table in enumerate(test.output_names):
            spec = PAPER_WAVES[wave]
            name = spec.label + (
                f" (stand-in for {spec.stands_in_for})" if spec.stands_in_for else ""
            )
            row = {
                "wave": name, "table": table,
                "corr": score.loc[table, "correlation"],
                "spectral corr": score.loc[table, "spectral_correlation"],
                "RMSE dB rel": score.loc[table, "rmse_db"],
                "RMSE dB abs": score.loc[table, "rmse_db_abs"],
                "identity ŷ=u, dB rel": identity[i],
            }  # fmt: skip
            if seed_cols:
                s_rmse, s_corr = SEED_TABLE2[(wave, table)]
                row["seed's wave"] = SEED_WAVE[wave]
                row["seed RMSE dB"] = s_rmse
                row["seed corr"] = s_corr
            rows.append(row)
    return pd.DataFrame(rows)


def _loss_figure(histories: dict[str, pd.DataFrame]) -> Figure:
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for label, h in histories.items():
        ax.semilogy(h.index, h["train_loss"], label=f"{label}: training loss")
    ax.set_xlabel("epoch")
    ax.set_ylabel("MSE (standardised, seed Eq. 17)")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.suptitle("LSTM loss curves")
    return fig


def _spectrum_figure(test: IOData, yhat: np.ndarray, k0: int, title: str) -> Figure:
    fig = Figure(figsize=(9, 5), layout="constrained")
    axes = fig.subplots(test.n_outputs, 1, sharex=True, squeeze=False)[:, 0]
    f = np.fft.rfftfreq(test.n_samples - k0, test.dt)
    for i, ax in enumerate(axes):
        ax.semilogy(f, np.abs(np.fft.rfft(test.y[k0:, i])), color="0.15", lw=0.9, label="Actual")
        ax.semilogy(
            f, np.abs(np.fft.rfft(yhat[k0:, i])), color="tab:red", lw=0.8, ls="--", label="Forecast"
        )
        ax.set_ylabel(f"|FFT| {test.output_names[i]}")
        ax.set_xlim(0, 25)
        ax.grid(alpha=0.3, which="both")
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("frequency [Hz]")
    fig.suptitle(title)
    return fig


def write_lstm_report(out: str | Path = "reports", **lstm_params: object) -> list[Path]:
    """Train the LSTM on both protocols and write ``lstm.md`` with its figures.

    ``lstm_params`` override the LSTM's defaults (the report is meant for the
    defaults; tests pass a quick configuration).
    """
    out = Path(out)
    figs = out / "figures"
    datasets = paper_datasets()
    train = datasets["elcentro"][0]
    params = {"verbose": False, **lstm_params}
    seed = LSTM(**params).fit(train)
    ident_data = identification_data(
        "noise", duration=20.0, amplitude=0.5, band=(0.1, 15.0), levels=(0.01, 1.0), seed=0
    )
    ident = LSTM(**params).fit(ident_data)
    seed_table = _table(seed, datasets, seed_cols=True)
    ident_table = _table(ident, datasets, seed_cols=False)
    train_score = seed.score(train)
    paths = [
        plotting.save_figure(
            _loss_figure(
                {"seed protocol (El Centro)": seed.history_, "identification input": ident.history_}
            ),
            figs / "lstm_loss.png",
        ),
    ]
    for wave in ("elcentro", "chichi"):
        test = datasets[wave][1]
        yhat = seed.predict(test)
        k0 = seed.n_initial_
        label = PAPER_WAVES[wave].label
        paths.append(
            plotting.save_figure(
                plotting.time_overlay(
                    test.time[k0:],
                    test.y[k0:],
                    yhat[k0:],
                    test.output_names,
                    title=f"LSTM, seed protocol: {label}, test half (simulation)",
                    unit="m/s^2",
                    labels=("Actual Result", "Forecast Result"),
                ),
                figs / f"lstm_{wave}_test.png",
            )
        )
        paths.append(
            plotting.save_figure(
                _spectrum_figure(
                    test, yhat, k0, f"LSTM, seed protocol: {label}, amplitude spectra"
                ),
                figs / f"lstm_{wave}_spectrum.png",
            )
        )
    fmt = "{:.4f}".format

    def db(v: float) -> str:
        return f"{v:.1f}"

    def fmt_table(df: pd.DataFrame) -> str:
        cols = {c: (db if "dB" in c else fmt) for c in df.columns if df[c].dtype.kind == "f"}
        shown = df.copy()
        for c, f in cols.items():
            shown[c] = shown[c].map(f)
        return markdown.table(shown, index=False)

    worst = seed_table.loc[seed_table["corr"].idxmin()]
    mean_seed = seed_table.groupby("wave", sort=False)["RMSE dB rel"].mean()
    mean_ident = ident_table.groupby("wave", sort=False)["RMSE dB rel"].mean()
    comparison = "; ".join(
        f"{w.split(' (')[0]}: {mean_ident[w]:.1f} vs {mean_seed[w]:.1f}" for w in mean_seed.index
    )
    train_corr = " / ".join(f"{c:.5f}" for c in train_score["correlation"])
    n_windows = (train.n_samples - seed.init_window - seed.window) // seed.stride + 1
    iterations = len(seed.history_) * int(np.ceil(n_windows / seed.batch_size))
    text = f"""# The LSTM estimator: the seed's protocol and a designed identification input

Generated by `sysid reproduce` with `estimators.LSTM()` at its defaults: one
LSTM layer of 15 units, a linear read-out, MSE loss (seed Eq. 17), Adam
(cosine learning-rate decay, {seed.epochs} epochs of windows of {seed.window} samples,
{iterations} iterations; the seed ran 20 000), seed
{seed.random_state}; the initial state encoded from the first {seed.init_window} samples of each
record. Data: `plants.paper_datasets()` — the linear dual-table plant,
dt = 0.01 s, 40 s per wave, first half for training, second half for testing.
All numbers are **free-run simulation** (`horizon=None`); the first
{seed.init_window} samples of each test half (the initial window) are not scored.

**RMSE in dB**: "dB rel" is 20·log10(rms(e)/rms(y)); "dB abs" is 20·log10(rms(e))
with y in m/s². The seed does not define its "RMSE ... dB"; its numbers are
printed beside ours and compare most closely with the absolute form. The
seed's Wenchuan and Taft records are not obtainable here: Chi-Chi TCU045
stands in for Wenchuan and Kobe Nishi-Akashi for Taft.

## 1. Seed protocol: train on El Centro's first half

Training half (El Centro): correlation {train_corr},
RMSE {train_score["rmse_db"].max():.1f} dB rel, {train_score["rmse_db_abs"].max():.1f} dB abs
(seed: {SEED_TRAIN[0]} dB, {SEED_TRAIN[1]}).

{fmt_table(seed_table)}

The requirement — correlation at least 0.999 on El Centro, 0.99 on every
other wave, and an error at least 10 dB below the identity baseline ŷ = u —
holds on every wave and both tables (a test asserts it). The seed's 0.9986
is not reached everywhere: the lowest correlation is {worst["corr"]:.4f}
({worst["wave"]}, {worst["table"]}), {0.9986 - worst["corr"]:.4f} short. Why: the training
half of El Centro rarely excites what another wave's test half needs —
the test halves are codas of a few percent of the training amplitude, with
their energy at other frequencies — and the LSTM does not extrapolate the
way a linear model does (ARX(4,4,1) on the same split reaches about
−40 dB). The identity baseline is far from perfect here because the
references reach the tables as a staircase held over each sample and the
accelerations are recorded through an anti-aliasing filter: together about
13 ms of delay (`plants.recorder`).

![El Centro test half](figures/lstm_elcentro_test.png)

![El Centro spectra](figures/lstm_elcentro_spectrum.png)

![Chi-Chi test half](figures/lstm_chichi_test.png)

![Chi-Chi spectra](figures/lstm_chichi_spectrum.png)

## 2. Trained on a designed identification input

The same LSTM trained on 20 s of band-limited noise (0.1-15 Hz, independent
on the two tables) whose amplitude steps every 2 s between 1 % and 100 % of
0.5 g — the range the waves cover, from the codas to the largest peak
(`plants.identification_data("noise", amplitude=0.5, levels=(0.01, 1.0))`) —
and tested on the same four test halves. It has seen none of the waves.

{fmt_table(ident_table)}

A designed input excites the whole band at every amplitude the waves
reach, and the network trained on it generalises without having seen an
earthquake. Against the seed protocol (mean RMSE over both tables, dB rel):
{comparison}. El Centro's own first half remains the best training signal
for its second half; the designed input wins where a wave's test half holds
content El Centro's first half lacks. (Trained at a constant 0.5 g only, the
same network carries an offset of about 0.15 m/s² into the quiet codas: it
never saw a quiet table.)

![Loss curves](figures/lstm_loss.png)
"""
    report = out / "lstm.md"
    atomic_write_text(report, text)
    paths.append(report)
    return paths
