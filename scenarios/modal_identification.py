"""The specimen's modes, identified: the seed's next plants and what a structural lab reads.

Written by ``sysid reproduce`` (its ``modal`` part, registered under the
entry-point group ``shaketable_sysid.reports``) to
``reports/modal_identification.md`` with its figures.

**The condition.** The multi-storey specimen (:meth:`plants.frame.FrameSpecimen.three_storey`:
two closely spaced, lightly damped modes and a third) on four plants — the
idealised and the realistic closed loop, the nonlinear closed loop, and the
open loop (:mod:`plants.open_loop`) — tested with a designed input:
independent band-limited noise on the two tables (0.5-15 Hz; 0.1 g peak
references in closed loop, 0.3 V peak valve commands in open loop), 40 s at
dt = 0.01 s, white measurement noise at 30 dB on every recorded channel: the
two table accelerometers and one accelerometer per storey. Each draw is a new
record (a new input and a new noise), the unit of evidence.

**The estimators.** N4SID (with the parameter covariance of its estimate) and
SSEST at the order the stabilisation diagram of the first draw gives
(:func:`choose_order`), ARX by its own order search, and the LSTM through its
linearisation (:func:`lstm_linearisation`). Every model's modes are read by
:func:`sysid.modal.structural_modes` in the excited band and paired with the
plant's true modes (:func:`plants.modes.true_modes`) by
:func:`sysid.modal.match_modes`.

**The rule of the sentences** (:func:`verdict`): an estimator *recovers* a
mode when it finds it in every draw within 1 % in frequency, 20 % (relative)
in damping and with MAC >= 0.95; otherwise the sentence says in how many
draws it did. An interval statement needs per-draw intervals (the
covariance's) and is made over the draws; with fewer than
:data:`MIN_DRAWS_FOR_COVERAGE` draws it is "not tested".
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from estimators.arx import ARX
from estimators.n4sid import N4SID
from estimators.ssest import SSEST
from plants.datasets import identification_data
from sysid import plot
from sysid._atomic import atomic_write_text
from sysid.data import IOData
from sysid.modal import Mode, ModeRecovery, mode_recovery, structural_modes
from sysid.plant import Plant
from sysid.report import markdown
from sysid.stabilisation import StabilisationDiagram, stabilisation_diagram

__all__ = [
    "CONDITIONS",
    "Condition",
    "ModalResult",
    "choose_order",
    "compute",
    "lstm_linearisation",
    "recovery_table",
    "verdict",
    "write_report",
]

DT = 0.01
DURATION = 40.0
BAND = (0.5, 15.0)
SNR_DB = 30.0
OUTPUTS = ("acc1", "acc2", "as1", "as2", "as3")
MAX_DAMPING = 0.2
HORIZON = 20
#: The orders of the stabilisation diagram.
DIAGRAM_ORDERS = tuple(range(4, 31, 2))
#: The tolerances of a recovered mode (the rule of the sentences).
FREQUENCY_TOLERANCE, DAMPING_TOLERANCE, MAC_MIN = 0.01, 0.20, 0.95
#: The fewest draws over which an interval's coverage is stated.
MIN_DRAWS_FOR_COVERAGE = 10
#: The coverage a 95 % interval must reach over the draws to be called calibrated.
COVERAGE_MIN = 0.85
LSTM_EPOCHS = 40


@dataclass(frozen=True)
class Condition:
    """One plant of the study: how it is built and driven, and how many draws each estimator gets."""

    name: str
    build: Callable[[], Plant]
    amplitude: float
    unit: str
    draws: int
    ssest_draws: int
    lstm_draws: int


def _frame() -> Plant:
    from plants.frame import frame_table

    return frame_table()


def _realistic() -> Plant:
    from plants.realistic import realistic_frame_table

    return realistic_frame_table()


def _nonlinear() -> Plant:
    from plants.nonlinear import NonlinearDualTable

    return NonlinearDualTable.frame_from_config()


def _open_loop() -> Plant:
    from plants.open_loop import OpenLoopTable

    return OpenLoopTable()


#: The plants, their drives and draws (module docstring).
CONDITIONS = (
    Condition("idealised", _frame, 0.1, "g", draws=20, ssest_draws=20, lstm_draws=2),
    Condition("realistic", _realistic, 0.1, "g", draws=20, ssest_draws=10, lstm_draws=0),
    Condition("nonlinear", _nonlinear, 0.1, "g", draws=20, ssest_draws=10, lstm_draws=0),
    Condition("open loop", _open_loop, 0.3, "V", draws=20, ssest_draws=10, lstm_draws=2),
)


def _data(cond: Condition, seed: int) -> IOData:
    return identification_data(
        "noise", plant=cond.build(), dt=DT, duration=DURATION, amplitude=cond.amplitude,
        band=BAND, outputs=OUTPUTS, seed=seed, snr_db=SNR_DB,
    )  # fmt: skip


def choose_order(diagram: StabilisationDiagram) -> int:
    """The lowest order at which every mode the diagram keeps is present and stable.

    Parameters
    ----------
    diagram : StabilisationDiagram
        N4SID's diagram on the first draw.

    Returns
    -------
    int
        That order (the highest order of the diagram when none is).
    """
    kept = diagram.physical_modes()
    for n, row, status in zip(diagram.orders, diagram.modes, diagram.status, strict=True):
        stable = [m for m, st in zip(row, status, strict=True) if st == "stable"]
        if kept and all(any(abs(m.frequency_hz / k.frequency_hz - 1) <= 0.01 for m in stable)
                        for k in kept):  # fmt: skip
            return n
    return diagram.orders[-1]


def lstm_linearisation(lstm: Any, data: IOData, order: int) -> Any:
    """The LSTM's linearisation: N4SID's model of the network's response to a new input.

    The network has no poles; the linear model of what it does where it was
    trained — its noise-free simulation of a new designed input like its
    training input, identified by N4SID at ``order`` — has, and those are the
    modes it is read by (the empirical linearisation of
    :meth:`sysid.replication.ModelResponse.from_estimator`, as a state-space model).

    Parameters
    ----------
    lstm : LSTM
        The fitted network.
    data : IOData
        A new record of the same experiment (its inputs are used, its outputs not).
    order : int
        The linear model's order.

    Returns
    -------
    StateSpaceModel
    """
    simulated = data.replace(y=lstm.predict(data))
    return N4SID(order=order, horizon=HORIZON, enforce_stability=False).fit(simulated).model_


def _fits(cond: Condition, seed: int, order: int) -> dict[str, tuple[Mode, ...]]:
    """Every estimator's structural modes on draw ``seed`` of ``cond``."""
    data = _data(cond, seed)
    fitted: dict[str, Any] = {
        "N4SID": N4SID(order=order, horizon=HORIZON, enforce_stability=False, covariance=True),
        "ARX": ARX(na="auto", nb="auto", nk=1, max_order=12),
    }
    if seed < cond.ssest_draws:
        fitted["SSEST"] = SSEST(order=order, horizon=HORIZON)
    out: dict[str, tuple[Mode, ...]] = {}
    with warnings.catch_warnings():  # the order limits and stability are reported by the table
        warnings.simplefilter("ignore")
        for name, est in fitted.items():
            out[name] = structural_modes(est.fit(data).model_, BAND, MAX_DAMPING)
        if seed < cond.lstm_draws:
            from estimators.lstm import LSTM

            net = LSTM(epochs=LSTM_EPOCHS, random_state=seed, verbose=False, n_threads=1).fit(data)
            model = lstm_linearisation(net, _data(cond, 1000 + seed), order)
            out["LSTM (linearised)"] = structural_modes(model, BAND, MAX_DAMPING)
    return out


@dataclass(frozen=True)
class ModalResult:
    """One condition's outcome: its true modes, its diagram, and each estimator's recovery."""

    condition: Condition
    true_modes: tuple[Mode, ...]
    diagram: StabilisationDiagram
    order: int
    recovery: dict[str, tuple[ModeRecovery, ...]]


def compute(conditions: tuple[Condition, ...] = CONDITIONS, n_jobs: int = 2) -> list[ModalResult]:
    """Run every condition's draws (two workers) and gather each estimator's recovery.

    Parameters
    ----------
    conditions : tuple of Condition
        The plants (default :data:`CONDITIONS`).
    n_jobs : int, default 2
        Worker processes (joblib); the draws are independent and seeded, so
        the result does not depend on it.

    Returns
    -------
    list of ModalResult
    """
    from joblib import Parallel, delayed

    results = []
    for cond in conditions:
        plant = cond.build()
        truth = plant.true_modes(DT, OUTPUTS, band_hz=BAND)
        diagram = stabilisation_diagram(N4SID(horizon=HORIZON, enforce_stability=False),
                                        _data(cond, 0), DIAGRAM_ORDERS, BAND)  # fmt: skip
        order = choose_order(diagram)
        draws = Parallel(n_jobs=n_jobs)(delayed(_fits)(cond, s, order) for s in range(cond.draws))
        names = list(dict.fromkeys(k for d in draws for k in d))
        recovery = {name: mode_recovery([d[name] for d in draws if name in d], truth)
                    for name in names}  # fmt: skip
        results.append(ModalResult(cond, truth, diagram, order, recovery))
    return results


def verdict(rec: ModeRecovery) -> str:
    """The rule of the sentences (module docstring), in words.

    Parameters
    ----------
    rec : ModeRecovery
        One estimator's recovery of one mode.

    Returns
    -------
    str
        ``"recovered"``, ``"recovered in k of n draws"`` or ``"missed"``.
    """
    if rec.found == 0:
        return "missed"
    ok = ((np.abs(rec.frequency_error) <= FREQUENCY_TOLERANCE)
          & (np.abs(rec.damping_error) <= DAMPING_TOLERANCE) & (rec.macs >= MAC_MIN))  # fmt: skip
    good = int(np.sum(ok))
    if good == rec.draws:
        return "recovered"
    return f"recovered in {good} of {rec.draws} draws"


def coverage_words(rec: ModeRecovery) -> str:
    """What the per-draw 95 % frequency intervals say over the draws.

    Parameters
    ----------
    rec : ModeRecovery

    Returns
    -------
    str
        ``"k of n"`` draws covered, or ``"not tested"`` (no per-draw interval,
        or fewer than :data:`MIN_DRAWS_FOR_COVERAGE` draws).
    """
    if math.isnan(rec.coverage) or rec.found < MIN_DRAWS_FOR_COVERAGE:
        return "not tested"
    return f"{round(rec.coverage * rec.found)} of {rec.found}"


def recovery_table(result: ModalResult) -> pd.DataFrame:
    """The modal table of one plant: true vs identified, per estimator and mode.

    Parameters
    ----------
    result : ModalResult

    Returns
    -------
    pandas.DataFrame
        One row per estimator and true mode.
    """
    rows = []
    for name, recs in result.recovery.items():
        for k, rec in enumerate(recs):
            f_lo, f_hi = rec.interval(rec.frequency_hz)
            z_lo, z_hi = rec.interval(rec.damping)
            has = rec.found > 0
            rows.append({
                "estimator": name, "mode": k + 1,
                "true f [Hz]": rec.reference.frequency_hz, "true ζ": rec.reference.damping,
                "found": f"{rec.found}/{rec.draws}",
                "f [Hz]": float(np.mean(rec.frequency_hz)) if has else math.nan,
                "f 95 % over draws": _interval(f_lo, f_hi, 3),
                "ζ": float(np.mean(rec.damping)) if has else math.nan,
                "ζ 95 % over draws": _interval(z_lo, z_hi, 4),
                "max |Δf| %": 100 * float(np.max(np.abs(rec.frequency_error))) if has else math.nan,
                "max |Δζ| %": 100 * float(np.max(np.abs(rec.damping_error))) if has else math.nan,
                "min MAC": float(np.min(rec.macs)) if has else math.nan,
                "own 95 % interval covers f": coverage_words(rec),
                "verdict": verdict(rec),
            })  # fmt: skip
    return pd.DataFrame(rows)


def _interval(lo: float, hi: float, digits: int) -> str:
    if math.isnan(lo):
        return "not tested"
    return f"[{lo:.{digits}f}, {hi:.{digits}f}]"


def _sentences(result: ModalResult) -> list[str]:
    """The findings of one plant, by the rule of :func:`verdict` and :func:`coverage_words`."""
    n = len(result.true_modes)
    out = []
    for name, recs in result.recovery.items():
        words = [verdict(r) for r in recs]
        draws = recs[0].draws if recs else 0
        if all(w == "recovered" for w in words):
            text = f"{name} recovers all {n} modes in every one of its {draws} draws"
        elif all(w == "missed" for w in words):
            text = f"{name} misses all {n} modes in its {draws} draws"
        else:
            text = f"{name}: " + "; ".join(f"mode {k + 1} {w}" for k, w in enumerate(words))
        covered = [coverage_words(r) for r in recs]
        if any(c != "not tested" for c in covered):
            text += (" — its own 95 % frequency intervals cover the true frequency in "
                     + ", ".join(f"{c} (mode {k + 1})" for k, c in enumerate(covered)))  # fmt: skip
        out.append(text + ".")
    return out


def _true_table(results: list[ModalResult]) -> pd.DataFrame:
    rows = []
    for r in results:
        for k, m in enumerate(r.true_modes):
            rows.append({"plant": r.condition.name, "mode": k + 1, "f [Hz]": m.frequency_hz,
                         "ζ": m.damping, "shape |as1 : as2 : as3|": ":".join(
                             f"{abs(v):.2f}" for v in m.shape[2:])})  # fmt: skip
    return pd.DataFrame(rows)


def write_report(out: str | Path = "reports") -> list[Path]:
    """Run the study and write ``modal_identification.md`` with its stabilisation diagrams.

    Parameters
    ----------
    out : str or Path, default "reports"
        The report folder.

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(out)
    results = compute()
    fmt = "{:.4g}".format
    written = []
    sections = []
    findings = []
    for r in results:
        slug = r.condition.name.replace(" ", "_")
        fig = plot.stabilisation_plot(r.diagram, reference=r.true_modes)
        path = plot.save(fig, out / "figures" / f"modal_stabilisation_{slug}.png", dpi=110)
        written.append(path)
        findings += [f"- **{r.condition.name}**: {s}" for s in _sentences(r)]
        kept = len(r.diagram.physical_modes())
        sections.append(
            f"## {r.condition.name.capitalize()} plant\n\n"
            f"Drive {r.condition.amplitude:g} {r.condition.unit} peak. Stabilisation diagram of "
            f"N4SID on the first draw (orders {r.diagram.orders[0]}-{r.diagram.orders[-1]}): "
            f"{kept} modes kept by the rule; every one of them is stable from order "
            f"{r.order}, the order N4SID and SSEST are fitted at.\n\n"
            f"![Stabilisation diagram, {r.condition.name}](figures/{path.name})\n\n"
            + markdown.table(recovery_table(r), fmt, index=False) + "\n"
        )
    text = _page(results, findings, sections, fmt)
    target = out / "modal_identification.md"
    atomic_write_text(target, text)
    return [target, *written]


def _page(results: list[ModalResult], findings: list[str], sections: list[str], fmt: Any) -> str:
    lstm = ", ".join(f"{c.name} ({c.lstm_draws})" for c in CONDITIONS if c.lstm_draws)
    return f"""# The specimen's modes: a three-storey frame across the two tables

Generated by `sysid reproduce` (`scenarios.modal_identification`). What a structural lab reads
from identifying its table with a specimen on it: natural frequencies, damping ratios and mode
shapes, with intervals, from each estimator, on the seed's next plants (a multi-degree-of-freedom
specimen, and the open loop).

## Findings

A mode is *recovered* when it is found in every draw within {FREQUENCY_TOLERANCE:.0%} in
frequency, {DAMPING_TOLERANCE:.0%} (relative) in damping and with MAC >= {MAC_MIN} against the
true shape (`scenarios.modal_identification.verdict`).

{chr(10).join(findings)}

## The test

A designed input: independent band-limited noise ({BAND[0]:g}-{BAND[1]:g} Hz) on the two tables'
inputs, {DURATION:g} s at dt = {DT} s, white measurement noise at {SNR_DB:g} dB SNR on each of the
five recorded channels ({", ".join(OUTPUTS)}: both table accelerometers and one accelerometer per
storey). Each draw is a new record: a new input and a new noise. The specimen is
`FrameSpecimen.three_storey()` (`plants.frame`): a two-storey frame with a light appendage tuned to
its first mode, so that the first mode splits into two closely spaced, lightly damped ones.

The true modes are the plant's (`plants.modes.true_modes`): the specimen's modes as the data
contain them — on tables that are not rigid — told from the table's own (the oil column, the
valves, the loop) by the kinetic-energy share of the specimen (> 1/2); the nonlinear plant's are
those of its linearisation, which it equals at small amplitude.

{markdown.table(_true_table(results), fmt, index=False)}

N4SID keeps the parameter covariance of its estimate (`covariance=True`) and SSEST its own; each
mode's interval is then first-order (the delta method, `sysid.modal.modes`), and the table counts
the draws whose 95 % interval holds the true frequency. ARX is fitted by its own order search
(na, nb up to 12); it gives no state-space covariance, so its intervals are over the draws only.
The LSTM is read through its linearisation (N4SID's model of the network's response to a new
input, `lstm_linearisation`), on {lstm} draws, {LSTM_EPOCHS} epochs each: too few draws for an
interval ("not tested"). The columns "95 % over draws" are where a new draw's estimate falls
(mean ± t·sd·√(1 + 1/n)), the uncertainty of one test.

{chr(10).join(sections)}
"""
