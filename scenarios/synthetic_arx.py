"""A known 2-input 2-output CAR system identified end to end with least-squares ARX.

Written by ``sysid reproduce`` (its ``synthetic`` part, registered under the
entry-point group ``shaketable_sysid.reports``) to ``reports/synthetic_arx.md``:

1. noise-free data: θ is recovered to machine precision;
2. noisy data (white equation error): orders chosen by BIC and by validation
   loss, estimates against the true θ with standard errors, residual tests;
3. validation metrics for one-step prediction and free-run simulation, a
   Bode comparison (magnitude and phase) and a time-domain overlay.

:func:`compute` identifies, :func:`bode_plot` and :func:`simulation_plot`
draw, :func:`write_report` writes. Everything is seeded; the same run gives
the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from estimators.arx import ARX
from estimators.order_selection import OrderSelection, select_order
from plants.synthetic import KnownARXSystem, coupled_pair
from sysid import __version__, defaults, lti, plot
from sysid._atomic import atomic_write_text
from sysid.data import IOData
from sysid.estimator import score_table
from sysid.report import markdown

__all__ = ["SyntheticResult", "bode_plot", "compute", "simulation_plot", "write_report"]

SEED = 20240917
N_SAMPLES = 4000
DT = defaults.DT
NOISE_STD = 0.01


@dataclass
class SyntheticResult:
    """What the identification of the known system found."""

    system: KnownARXSystem
    exact_error: float
    exact_simulation_db: pd.Series
    by_bic: OrderSelection
    by_validation: OrderSelection
    model: ARX
    params: pd.DataFrame
    metrics: pd.DataFrame
    ljung_box: pd.DataFrame
    validation: IOData


def _inputs(seed: int, n: int = N_SAMPLES) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, 2))


def _metrics(model: ARX, system: KnownARXSystem, data: IOData) -> pd.DataFrame:
    """Validation metrics of the estimate and, as the reference, of the true system."""
    k0 = model.n_initial_
    tabs = []
    for h in (1, None):
        est = model.score_table(data, horizon=h)
        est.insert(0, "model", "ARX estimate")
        true = score_table(data, lti.predict(system.A, system.B, data.u, data.y, h, k0=k0), k0, h)
        true.insert(0, "model", "true system")
        tabs += [est, true]
    df = pd.concat(tabs).reset_index()
    cols = [
        "output",
        "mode",
        "model",
        "rmse_db",
        "rmse_db_abs",
        "correlation",
        "spectral_correlation",
        "fit_percent",
        "n_samples",
    ]
    return df[cols]


def compute() -> SyntheticResult:
    """Identify the known system: exactly from clean data, with order selection from noisy data."""
    system = coupled_pair(dt=DT)
    seeds = {"train_1": SEED, "train_2": SEED + 1, "validation": SEED + 2}

    # 1. noise-free: exact recovery
    clean = [system.simulate(_inputs(seeds[k])) for k in ("train_1", "train_2")]
    clean_val = system.simulate(_inputs(seeds["validation"]))
    exact = ARX(na=system.na, nb=system.nb, nk=system.nk).fit(clean)
    theta_true = exact.structure_.theta_from_polynomials(system.A, system.B)
    exact_err = float(np.max(np.abs(exact.theta_ - theta_true)))
    exact_sim = exact.score_table(clean_val)["rmse_db"]

    # 2. noisy: order selection, estimates, tests
    noisy = [
        system.simulate(_inputs(seeds[k]), noise_std=NOISE_STD, seed=seeds[k] + 100)
        for k in ("train_1", "train_2")
    ]
    noisy_val = system.simulate(
        _inputs(seeds["validation"]), noise_std=NOISE_STD, seed=seeds["validation"] + 100
    )
    grid: dict[str, Any] = {"na": range(1, 5), "nb": range(1, 5), "nk": range(0, 3)}
    by_bic = select_order(noisy, **grid, criterion="bic")
    by_val = select_order(noisy, **grid, criterion="validation", validation=noisy_val)
    model = by_bic.best_estimator
    res = model.result_
    try:  # the true θ in the chosen structure (zeros for extra terms)
        theta_chosen = model.structure_.theta_from_polynomials(system.A, system.B)
    except ValueError:  # the chosen structure is too small to hold the truth
        theta_chosen = np.full_like(model.theta_, np.nan)
    rows = []
    for i, name in enumerate(system.output_names):
        tab = res.params_table(i)
        truth = pd.Series(theta_chosen[model.free_[:, i], i], index=tab.index)
        rows.append(
            pd.DataFrame(
                {
                    "output": name,
                    "regressor": tab.index,
                    "true": truth.to_numpy(),
                    "estimate": tab["coef"].to_numpy(),
                    "std err": tab["std err"].to_numpy(),
                    "z = (est - true) / se": ((tab["coef"] - truth) / tab["std err"]).to_numpy(),
                }
            )
        )
    params = pd.concat(rows, ignore_index=True)
    metrics = _metrics(model, system, noisy_val)
    lb = res.ljung_box(20)

    return SyntheticResult(
        system=system, exact_error=exact_err, exact_simulation_db=exact_sim, by_bic=by_bic,
        by_validation=by_val, model=model, params=params, metrics=metrics, ljung_box=lb,
        validation=noisy_val,
    )  # fmt: skip


def bode_plot(res: SyntheticResult) -> Figure:
    """Bode figure (magnitude and phase) of the true system and of the BIC-chosen ARX estimate."""
    system, model, by_bic = res.system, res.model, res.by_bic
    freqs = np.logspace(-1, np.log10(0.5 / DT), 300)
    label = "ARX({na},{nb},{nk}) estimate".format(**by_bic.best)
    return plot.bode_plot(
        freqs,
        {label: model.frequency_response(freqs)},
        true=lti.frequency_response(system.A, system.B, freqs, DT),
        input_names=system.input_names,
        output_names=system.output_names,
        title="Known 2x2 system: true (black) and identified frequency responses",
    )


def _overlay(
    t: np.ndarray,
    y: np.ndarray,
    yhat: np.ndarray,
    names: Sequence[str],
    *,
    title: str,
    unit: str = "",
    labels: tuple[str, str] = ("Actual", "Predicted"),
) -> Figure:
    """Measured and predicted outputs with their difference, one row per channel."""
    ny = y.shape[1]
    fig = Figure(figsize=(9, 2.6 * ny), layout="constrained")
    axes = fig.subplots(ny, 1, sharex=True, squeeze=False)[:, 0]
    for i, ax in enumerate(axes):
        ax.plot(t, y[:, i], color="0.15", lw=1.0, label=labels[0])
        ax.plot(t, yhat[:, i], color="tab:red", lw=0.9, ls="--", label=labels[1])
        ax.plot(t, y[:, i] - yhat[:, i], color="tab:blue", lw=0.7, label="Error")
        ax.set_ylabel(f"{names[i]}" + (f" [{unit}]" if unit else ""))
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", ncol=3, fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title)
    return fig


def simulation_plot(res: SyntheticResult) -> Figure:
    """The validation data's first 4 s after the initial window against the free-run simulation."""
    model, noisy_val, system = res.model, res.validation, res.system
    sim = model.predict(noisy_val)
    k0 = model.n_initial_
    window = slice(k0, k0 + 400)
    return _overlay(
        noisy_val.time[window],
        noisy_val.y[window],
        sim[window],
        system.output_names,
        title="Validation data: measured output and free-run simulation of the ARX model",
        labels=("Actual (noisy)", "Simulated"),
    )


def write_report(out: str | Path = "reports") -> list[Path]:
    """Run the synthetic ARX identification and write ``synthetic_arx.md`` with its figures."""
    out = Path(out)
    fig_dir = out / "figures"
    res = compute()
    system, by_bic, by_val, model = res.system, res.by_bic, res.by_validation, res.model
    exact_err, exact_sim = res.exact_error, res.exact_simulation_db
    params, metrics, lb = res.params, res.metrics, res.ljung_box
    paths = [
        plot.save(bode_plot(res), fig_dir / "synthetic_arx_bode.png", dpi=110),
        plot.save(simulation_plot(res), fig_dir / "synthetic_arx_simulation.png", dpi=110),
    ]

    # 4. tables and report
    metrics_csv = out / "synthetic_arx_metrics.csv"
    atomic_write_text(metrics_csv, metrics.to_csv(index=False))
    paths.append(metrics_csv)
    top_bic = by_bic.table.sort_values("bic").head(5)[
        ["na", "nb", "nk", "n_params", "loss", "bic", "aic"]
    ]
    top_val = by_val.table.sort_values("validation").head(5)[
        ["na", "nb", "nk", "n_params", "validation"]
    ]
    fmt = "{:.6g}".format
    text = f"""# Identifying a known 2-input 2-output system with least-squares ARX

Generated by `sysid reproduce` (shaketable-sysid {__version__}). Every random
choice is seeded (base seed {SEED}); running it again gives the same numbers.

This is the toolkit's end-to-end check on a system whose parameters are known
exactly: `plants.coupled_pair()`, two lightly damped channels (modes at 4 Hz
and 7 Hz, damping ratio 0.15, dt = {DT} s) coupled through the off-diagonal
entries of A(q⁻¹) and B(q⁻¹), the way the specimen couples the two tables in
seed Eq. 2. Its data satisfy the CAR model of seed Eq. 14 with white equation
error, so least squares (Eq. 16) is consistent on it.

**Data.** Two estimation experiments and one validation experiment of
{N_SAMPLES} samples ({N_SAMPLES * DT:g} s) each, driven by independent white
Gaussian inputs (unit variance). Regressor rows never straddle the two
estimation experiments.

**RMSE in dB** is stated two ways in every table: `rmse_db` is relative,
20·log10(rms(e)/rms(y)); `rmse_db_abs` is absolute, 20·log10(rms(e)) in dB re
1 unit of y. Metrics skip the initial window (the first k0 = max(na, nk+nb-1)
samples, where measured outputs initialise the simulation).

## 1. Noise-free data: exact recovery

ARX({system.na},{system.nb},{system.nk}) on noise-free data recovers θ with a largest
absolute error of **{exact_err:.2e}**; the free-run simulation of the
validation experiment has a relative RMSE of
**{exact_sim.iloc[0]:.1f} dB** (y1) and **{exact_sim.iloc[1]:.1f} dB** (y2), at the level of
floating-point round-off.

## 2. Noisy data (equation-error std {NOISE_STD})

### Order selection

Grid na = 1..4, nb = 1..4, nk = 0..2, every candidate on the same rows.
BIC chooses **{by_bic.best}**; the one-step loss on the validation experiment
(MATLAB `arxstruc` style) chooses **{by_val.best}**. The true orders are
na = {system.na}, nb = {system.nb}, nk = {system.nk}.

Best five by BIC:

{markdown.table(top_bic, fmt, index=False)}

Best five by validation loss (det of the one-step error covariance):

{markdown.table(top_val, fmt, index=False)}

### Estimates against the truth

The chosen model's θ (seed Eq. 16 layout), with standard errors
σ·sqrt(diag((ΦᵀΦ)⁻¹)). With white equation error the z-scores should look like
draws from N(0, 1).

{markdown.table(params, fmt, index=False)}

Residual whiteness (Ljung-Box, 20 lags):

{markdown.table(lb, fmt)}

### Validation metrics

One-step prediction and free-run simulation on the validation experiment,
for the estimate and, as the reference, for the true system itself. The
one-step error cannot fall below the equation noise (std {NOISE_STD}). In
simulation that noise, filtered by the lightly damped 1/A(q⁻¹), is part of the
measured output but cannot be predicted from the inputs: even the true system
simulates no better than the row marked "true system", and the estimate comes
within a few hundredths of a dB of it.

{markdown.table(metrics, fmt, index=False)}

![Bode figure, magnitude and phase](figures/synthetic_arx_bode.png)

![Free-run simulation on validation data](figures/synthetic_arx_simulation.png)

## 3. The fit summary

```text
{model.summary()}
```
"""
    report = out / "synthetic_arx.md"
    atomic_write_text(report, text)
    paths.append(report)
    return paths
