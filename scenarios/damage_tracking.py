"""The damage scenario: batch ARX against RLS and the Kalman tracker when the specimen cracks.

Written by ``sysid reproduce`` (its ``tracking`` part, registered under the
entry-point group ``shaketable_sysid.reports``) to
``reports/damage_tracking.md`` with its figure. The specimen's link
stiffness drops by 30 % halfway through an 80 s test
(:func:`plants.damage_scenario`), which moves its mode from 4.0 to 3.35 Hz.
Batch least squares fits one model to both halves and averages over the
change; RLS with forgetting and the Kalman tracker follow it. The identified
mode is read from θ(k) at every step (poles of A(q⁻¹)).

:func:`compute` runs the scenario, :func:`tracking_plot` draws it and
:func:`write_report` writes the page.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from estimators.arx import ARX
from estimators.kalman import KalmanTracker
from estimators.n4sid import N4SID
from estimators.regressor import ARXStructure
from estimators.rls import RLS
from plants import DualTable, SpecimenParameters
from plants.datasets import damage_scenario
from sysid import lti, plot
from sysid._atomic import atomic_write_text
from sysid.data import IOData
from sysid.modal import Mode, bootstrap_modes, match_modes
from sysid.report import markdown

__all__ = [
    "TrackingResult",
    "compute",
    "interval_table",
    "mode_table",
    "simulation_table",
    "tracking_plot",
    "write_report",
]

ORDERS: dict[str, Any] = {"na": 4, "nb": 4, "nk": 1}
#: The subspace model fitted to each half for the modes' intervals (N4SID with covariance).
HALF_ORDER = 6
#: Refits of the parametric bootstrap that gives each half's interval.
HALF_BOOT = 20
LAM = 0.99
Q = 1e-9
STRIDE = 10


def _mode(struct: ARXStructure, theta: np.ndarray, dt: float, near: float = 3.7) -> float:
    A, B = struct.polynomials(theta)
    freqs, _ = lti.modes(A, B, dt)
    return float(freqs[np.argmin(np.abs(freqs - near))]) if freqs.size else np.nan


def _rolling_db(err: np.ndarray, ref_rms: float, window: int) -> np.ndarray:
    kernel = np.ones(window) / window
    ms = np.convolve(err**2, kernel, mode="same")
    return 10 * np.log10(np.maximum(ms, 1e-300) / ref_rms**2)


@dataclass
class TrackingResult:
    """What the damage scenario shows: the data, the fitted models and their tracks."""

    data: IOData
    f_before: float
    f_after: float
    batch: ARX
    halves: list[ARX]
    rls: RLS
    kalman: KalmanTracker
    r: float
    tracks: dict[str, tuple[np.ndarray, np.ndarray]]
    modes: dict[str, tuple[np.ndarray, np.ndarray]]
    f_batch: float
    errors: dict[str, tuple[np.ndarray, np.ndarray]]
    half_modes: tuple[Mode | None, Mode | None]
    true_modes: tuple[Mode, Mode]


def compute() -> TrackingResult:
    """Run the damage scenario: fit batch ARX, ARX per half, RLS and the Kalman tracker."""
    data = damage_scenario()
    dt = data.dt
    f_before = 4.0
    f_after = f_before * np.sqrt(1 - data.meta["drop"])
    first, second = data.split(0.5)
    batch = ARX(**ORDERS).fit(data)
    halves = [ARX(**ORDERS).fit(first), ARX(**ORDERS).fit(second)]
    r = float(ARX(**ORDERS).fit(data[: round(10 / dt)]).noise_covariance_[0, 0])
    rls = RLS(**ORDERS, lam=LAM, history=True).fit(data)
    kf = KalmanTracker(**ORDERS, q=Q, r=r, p0=1.0, history=True, smooth=True).fit(data)
    struct = rls.structure_
    # each estimator's θ(k) on its own time axis (a warm start begins it later)
    tracks = {
        f"RLS (λ = {LAM})": (rls.time_history_, rls.theta_history_),
        f"Kalman (q = {Q:g}, r = {r:.2g})": (kf.time_history_, kf.theta_history_),
        "Kalman, RTS-smoothed": (kf.time_history_, kf.theta_smoothed_),
    }
    modes = {
        name: (t[::STRIDE], np.array([_mode(struct, th, dt) for th in hist[::STRIDE]]))
        for name, (t, hist) in tracks.items()
    }
    f_batch = _mode(struct, batch.theta_, dt)

    # tracking error: rolling one-step error relative to the signal
    phi, Y = struct.regressor(data)
    ref = float(np.sqrt(np.mean(Y**2)))
    window = round(1.0 / dt)
    errors = {
        "batch ARX (one θ)": (
            data.time[struct.k0 :],
            _rolling_db((Y - phi @ batch.theta_)[:, 0], ref, window),
        ),
        f"RLS (λ = {LAM})": (rls.time_history_, _rolling_db(rls.innovations_[:, 0], ref, window)),
        "Kalman": (kf.time_history_, _rolling_db(kf.innovations_[:, 0], ref, window)),
    }

    truth = (
        DualTable().true_modes(dt, data.output_names)[0],
        DualTable(specimen=SpecimenParameters().scaled(1 - data.meta["drop"])).true_modes(
            dt, data.output_names
        )[0],
    )
    half_modes = tuple(_half_mode(part, ref) for part, ref in zip((first, second), truth,
                                                                strict=True))  # fmt: skip
    return TrackingResult(
        data=data, f_before=f_before, f_after=f_after, batch=batch, halves=halves, rls=rls,
        kalman=kf, r=r, tracks=tracks, modes=modes, f_batch=f_batch, errors=errors,
        half_modes=(half_modes[0], half_modes[1]), true_modes=truth,
    )  # fmt: skip


def _half_mode(part: IOData, reference: Mode) -> Mode | None:
    """The specimen's mode of N4SID on one half, with its bootstrap spread, paired with truth."""
    est = N4SID(order=HALF_ORDER, horizon=20).fit(part)
    found = bootstrap_modes(est, part, (0.2, 15.0), max_damping=0.3, n_boot=HALF_BOOT, seed=0)
    return match_modes(found, [reference])[0]


def interval_table(res: TrackingResult) -> pd.DataFrame:
    """The specimen's frequency and damping before and after, each with its 95 % interval.

    From N4SID fitted to each half, its interval from a parametric bootstrap
    (:func:`sysid.modal.bootstrap_modes`), beside the plant's true modes.

    Parameters
    ----------
    res : TrackingResult

    Returns
    -------
    pandas.DataFrame
        One row per half.
    """
    rows = []
    for label, m, ref in zip(("intact half", "damaged half"), res.half_modes, res.true_modes,
                             strict=True):  # fmt: skip
        lo, hi = m.frequency_interval() if m else (np.nan, np.nan)
        zlo, zhi = m.damping_interval() if m else (np.nan, np.nan)
        rows.append({
            "half": label, "true f [Hz]": ref.frequency_hz,
            "f [Hz]": m.frequency_hz if m else np.nan, "f 95 % interval": f"[{lo:.4f}, {hi:.4f}]",
            "true ζ": ref.damping, "ζ": m.damping if m else np.nan,
            "ζ 95 % interval": f"[{zlo:.4f}, {zhi:.4f}]",
        })  # fmt: skip
    return pd.DataFrame(rows)


def change_sentence(res: TrackingResult) -> str:
    """Whether the frequency drop is damage or noise, by the rule a test exercises.

    The change is *damage* when ``|f_after - f_before|`` exceeds 1.96 times its
    standard error ``sqrt(σ_before² + σ_after²)`` (the two halves' fits are
    independent), and *not distinguishable from noise* otherwise.

    Parameters
    ----------
    res : TrackingResult

    Returns
    -------
    str
    """
    before, after = res.half_modes
    if before is None or after is None:
        return "The specimen's mode was not identified on both halves: no change is stated."
    diff = after.frequency_hz - before.frequency_hz
    se = math.hypot(before.frequency_std, after.frequency_std)
    ratio = abs(diff) / se
    kind = "damage, not noise" if ratio > 1.96 else "not distinguishable from noise"
    rel = diff / before.frequency_hz
    return (f"The specimen's frequency moves by {diff:+.3f} Hz ({rel:+.1%}), "
            f"{ratio:.3g} times its standard error of {se:.2g} Hz: {kind}.")  # fmt: skip


def tracking_plot(res: TrackingResult) -> Figure:
    """Identified mode, two θ entries and the rolling one-step error, over the test."""
    data, rls, kf, halves, batch = res.data, res.rls, res.kalman, res.halves, res.batch
    t_drop = data.meta["drop_time_s"]
    t_end, struct = float(data.time[-1]), rls.structure_
    f_before, f_after, f_batch, modes, errors = (
        res.f_before, res.f_after, res.f_batch, res.modes, res.errors
    )  # fmt: skip
    fig = Figure(figsize=(10, 10), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ax1.step(
        [0, t_drop, t_end],
        [f_before, f_after, f_after],
        where="post",
        color="k",
        lw=2,
        label="plant: specimen mode",
    )
    for name, (tm, f) in modes.items():
        ax1.plot(tm, f, lw=1.0, label=name)
    ax1.axhline(f_batch, color="tab:gray", ls="--", label=f"batch ARX: {f_batch:.2f} Hz")
    ax1.set_ylabel("identified mode [Hz]")
    ax1.set_ylim(3.0, 4.3)
    ax1.legend(fontsize=8, ncol=2)
    for c, name in ((0, "-as(k-1)"), (1, "-as(k-2)")):
        row = struct.names.index(name)
        ax2.plot(rls.time_history_, rls.theta_history_[:, row, 0], lw=0.8, label=f"RLS {name}")
        ax2.plot(kf.time_history_, kf.theta_history_[:, row, 0], lw=0.8, label=f"Kalman {name}")
        ax2.hlines(
            [halves[0].theta_[row, 0], halves[1].theta_[row, 0]],
            [0, t_drop],
            [t_drop, t_end],
            colors="k",
            linestyles=":",
            lw=1.2,
            label="ARX per half" if c == 0 else None,
        )
        ax2.axhline(
            batch.theta_[row, 0],
            color="tab:gray",
            ls="--",
            lw=1,
            label="batch ARX" if c == 0 else None,
        )
    ax2.set_ylabel("θ entries")
    ax2.legend(fontsize=8, ncol=3)
    for name, (te, e) in errors.items():
        ax3.plot(te, e, lw=0.9, label=name)
    ax3.set_ylabel("one-step error, 1 s RMS [dB re rms(y)]")
    ax3.set_xlabel("time [s]")
    ax3.legend(fontsize=8)
    for ax in (ax1, ax2, ax3):
        ax.axvline(t_drop, color="tab:red", lw=0.8)
        ax.grid(alpha=0.3)
    fig.suptitle("Damage scenario: the specimen loses 30 % of its stiffness at 40 s")
    return fig


def mode_table(res: TrackingResult) -> pd.DataFrame:
    """The identified mode before and after the drop, and how fast each estimator settles."""
    data, rls, halves = res.data, res.rls, res.halves
    dt, t_drop = data.dt, data.meta["drop_time_s"]
    struct = rls.structure_
    rows = []
    for name, (tm, f) in res.modes.items():
        late = tm > t_drop + 20
        before = (tm > t_drop - 10) & (tm < t_drop)
        after = tm > t_drop
        ok = np.abs(f[after] / res.f_after - 1) < 0.02
        settle = float(tm[after][np.argmax(ok)] - t_drop) if ok.any() else np.nan
        rows.append(
            {
                "estimator": name,
                "mode before [Hz]": np.median(f[before]),
                "mode after [Hz]": np.median(f[late]),
                "settling to ±2 % [s]": settle,
            }
        )
    rows.append(
        {
            "estimator": "batch ARX (whole record)",
            "mode before [Hz]": res.f_batch,
            "mode after [Hz]": res.f_batch,
            "settling to ±2 % [s]": np.nan,
        }
    )
    rows.append(
        {
            "estimator": "ARX on each half (reference)",
            "mode before [Hz]": _mode(struct, halves[0].theta_, dt),
            "mode after [Hz]": _mode(struct, halves[1].theta_, dt),
            "settling to ±2 % [s]": np.nan,
        }
    )
    return pd.DataFrame(rows)


def simulation_table(res: TrackingResult) -> pd.DataFrame:
    """Free-run simulation error (relative RMSE, dB) of the batch and per-half ARX models."""
    first, second = res.data.split(0.5)
    models = (
        ("batch ARX (whole record)", res.batch),
        ("ARX fitted on the intact half", res.halves[0]),
        ("ARX fitted on the damaged half", res.halves[1]),
    )
    return pd.DataFrame(
        [
            {
                "model": label,
                **{
                    f"{h} half": float(model.score_table(part)["rmse_db"].iloc[0])
                    for h, part in (("intact", first), ("damaged", second))
                },
            }
            for label, model in models
        ]
    )


def write_report(out: str | Path = "reports") -> list[Path]:
    """Run the damage scenario and write ``damage_tracking.md`` with its figure."""
    out = Path(out)
    res = compute()
    dt, t_drop = res.data.dt, res.data.meta["drop_time_s"]
    f_before, f_after = res.f_before, res.f_after
    fig_path = plot.save(tracking_plot(res), out / "figures" / "damage_tracking.png", dpi=110)
    table = mode_table(res)
    sims = simulation_table(res)
    fmt = "{:.4g}".format
    orders = "{na},{nb},{nk}".format(**ORDERS)
    text = f"""# Tracking a specimen that cracks: batch ARX, RLS and the Kalman tracker

Generated by `sysid reproduce`. Data: `plants.damage_scenario()` — band-limited
noise (0.2-15 Hz, 0.3 g peak) on both tables for 80 s at dt = {dt} s; at
{t_drop:g} s the specimen's link stiffness falls by 30 %, moving its mode from
{f_before:.2f} Hz to {f_after:.2f} Hz. Output: the specimen's acceleration
(where the change shows; the stiff tables barely feel it), 50 dB SNR.
All three estimators use ARX({orders}) in the θ layout of seed Eq. 16; the
mode is read from the poles of A(q⁻¹) of θ(k).

![Damage tracking](figures/damage_tracking.png)

## What the estimators see

{markdown.table(table, fmt, index=False)}

Batch least squares fits one θ to both halves: its mode sits between the
two states and it describes neither. RLS with λ = {LAM} (a memory of
{1 / (1 - LAM):.0f} samples, {1 / (1 - LAM) * dt:g} s) and the Kalman tracker (random-walk θ,
q = {Q:g} per row, r from the first 10 s) follow the drop within seconds;
the RTS smoother, which also uses the samples after each instant, centres
its transition on {t_drop:g} s instead of lagging behind it. The small offset
of all estimates from the plant's mode is the model's: an ARX(4,4,1) of the
recorded signal, through the anti-aliasing filter.

The individual θ entries (middle panel) wander much more than the mode: the
lags of a lightly damped output are nearly collinear, so single coefficients
are poorly determined while the combination that sets the pole is not. The
one-step error (bottom) jumps for a second when the stiffness changes — the
crack is a transient for the plant too — and then the trackers return to
the noise floor while the batch model stays about 3 dB above it.

## The specimen's modes before and after, with intervals

What a lab reads from the test: the specimen's frequency on the intact and on the damaged half,
each from N4SID (order {HALF_ORDER}) fitted to that half alone, with its 95 % t interval from a
parametric bootstrap of {HALF_BOOT} refits (`sysid.modal.bootstrap_modes`: N4SID's own spread at
its estimate; the prediction-error covariance at an N4SID estimate is not), beside the plant's true
modes (`plants.modes.true_modes`: on the closed-loop tables, not the fixed-base 4.0 and
3.35 Hz). {change_sentence(res)}

{markdown.table(interval_table(res), fmt, index=False)}

## Free-run simulation error (relative RMSE, dB)

{markdown.table(sims, fmt, index=False)}

A model of the intact specimen is useless on the damaged one; the averaged
batch model is poor on both. This is why a test whose specimen changes needs
a tracking estimator — and why its reports should say when the change happened.
"""
    report = out / "damage_tracking.md"
    atomic_write_text(report, text)
    return [fig_path, report]
