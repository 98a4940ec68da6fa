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

**The estimators.** N4SID and SSEST at order :data:`ORDER` (a choice; the
stabilisation diagram of each plant's first draw shows whether every mode it
keeps is stable there, :func:`stable_at`), ARX at the orders its own search
chooses on the first draw, and the LSTM through its linearisation
(:func:`lstm_linearisation`). Intervals per draw: SSEST's from its parameter
covariance (the delta method, :func:`sysid.modal.modes`), N4SID's from a
parametric bootstrap of :data:`N_BOOT` refits (:func:`sysid.modal.bootstrap_modes`:
its own spread, which the prediction-error covariance at its estimate
understates); ARX and the LSTM have none per draw (their spread over the
draws is given). Every model's modes are read by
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
from sysid.modal import (
    Mode,
    ModeRecovery,
    bootstrap_modes,
    match_modes,
    mode_recovery,
    structural_modes,
)
from sysid.plant import Plant
from sysid.report import markdown
from sysid.stabilisation import StabilisationDiagram, stabilisation_diagram

__all__ = [
    "CONDITIONS",
    "Condition",
    "ModalResult",
    "calibrated",
    "compute",
    "coverage_words",
    "lstm_linearisation",
    "recovery_table",
    "stable_at",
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
#: The subspace and prediction-error models' order: the plant's modes in the band and
#: what the sensors, the filters and the loop add (a choice, checked by :func:`stable_at`).
ORDER = 24
#: Refits of N4SID's parametric bootstrap.
N_BOOT = 8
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
    """One plant of the study: how it is built and driven, and each estimator's draws."""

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
    Condition("idealised", _frame, 0.1, "g", draws=20, ssest_draws=10, lstm_draws=1),
    Condition("realistic", _realistic, 0.1, "g", draws=10, ssest_draws=2, lstm_draws=0),
    Condition("nonlinear", _nonlinear, 0.1, "g", draws=10, ssest_draws=2, lstm_draws=0),
    Condition("open loop", _open_loop, 0.3, "V", draws=20, ssest_draws=2, lstm_draws=1),
)


def _data(cond: Condition, seed: int) -> IOData:
    return identification_data(
        "noise", plant=cond.build(), dt=DT, duration=DURATION, amplitude=cond.amplitude,
        band=BAND, outputs=OUTPUTS, seed=seed, snr_db=SNR_DB,
    )  # fmt: skip


def stable_at(diagram: StabilisationDiagram, order: int) -> bool:
    """Whether every mode the diagram keeps is stable at ``order`` (within 1 % in frequency).

    Parameters
    ----------
    diagram : StabilisationDiagram
        N4SID's diagram on the first draw.
    order : int
        An order of the diagram.

    Returns
    -------
    bool
        False too when the diagram did not fit that order or keeps no mode.
    """
    kept = diagram.physical_modes()
    if order not in diagram.orders or not kept:
        return False
    k = diagram.orders.index(order)
    stable = [m for m, st in zip(diagram.modes[k], diagram.status[k], strict=True)
              if st == "stable"]  # fmt: skip
    return all(any(abs(m.frequency_hz / ref.frequency_hz - 1) <= 0.01 for m in stable)
               for ref in kept)  # fmt: skip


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


@dataclass(frozen=True)
class DrawFit:
    """One draw's identified modes per estimator, and what each fit warned of."""

    modes: dict[str, tuple[Mode, ...]]
    warned: dict[str, tuple[str, ...]]


def _fits(cond: Condition, seed: int, arx_orders: dict[str, int]) -> DrawFit:
    """Every estimator's structural modes on draw ``seed`` of ``cond``."""
    data = _data(cond, seed)
    modes: dict[str, tuple[Mode, ...]] = {}
    warned: dict[str, tuple[str, ...]] = {}

    def run(name: str, fit: Callable[[], tuple[Mode, ...]]) -> None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            modes[name] = fit()
        warned[name] = tuple(dict.fromkeys(type(w.message).__name__ for w in caught))

    n4sid = N4SID(order=ORDER, horizon=HORIZON)  # stabilised: its replicates are simulated
    run("N4SID", lambda: bootstrap_modes(n4sid.fit(data), data, BAND, max_damping=MAX_DAMPING,
                                         n_boot=N_BOOT, seed=seed))  # fmt: skip
    if seed < cond.ssest_draws:
        ssest = SSEST(order=ORDER, horizon=HORIZON)
        run("SSEST", lambda: structural_modes(ssest.fit(data).model_, BAND, MAX_DAMPING))
    arx = ARX(na=arx_orders["na"], nb=arx_orders["nb"], nk=1)
    run("ARX", lambda: structural_modes(arx.fit(data).model_, BAND, MAX_DAMPING))
    if seed < cond.lstm_draws:
        from estimators.lstm import LSTM

        net = LSTM(epochs=LSTM_EPOCHS, random_state=seed, verbose=False, n_threads=1)
        run(
            "LSTM (linearised)",
            lambda: structural_modes(
                lstm_linearisation(net.fit(data), _data(cond, 1000 + seed), ORDER),
                BAND,
                MAX_DAMPING,
            ),
        )
    return DrawFit(modes, warned)


@dataclass(frozen=True)
class ModalResult:
    """One condition's outcome: its true modes, its diagram, and each estimator's recovery."""

    condition: Condition
    true_modes: tuple[Mode, ...]
    diagram: StabilisationDiagram
    arx_orders: dict[str, int]
    recovery: dict[str, tuple[ModeRecovery, ...]]
    warned: dict[str, dict[str, int]]
    extra: dict[str, list[int]]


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

    setups = [_setup(cond) for cond in conditions]
    tasks = [(k, seed) for k, cond in enumerate(conditions) for seed in range(cond.draws)]
    # the draws with the slow fits (SSEST, the LSTM) first, so that two workers end together
    tasks.sort(key=lambda t: -(30 * (t[1] < conditions[t[0]].ssest_draws)
                               + 50 * (t[1] < conditions[t[0]].lstm_draws)))  # fmt: skip
    done = Parallel(n_jobs=n_jobs)(delayed(_fits)(conditions[k], seed, setups[k][2])
                                   for k, seed in tasks)  # fmt: skip
    results = []
    for k, cond in enumerate(conditions):
        truth, diagram, arx_orders = setups[k]
        draws = [d for (c, _), d in sorted(zip(tasks, done, strict=True), key=lambda x: x[0])
                 if c == k]  # fmt: skip
        names = list(dict.fromkeys(n for d in draws for n in d.modes))
        recovery = {name: mode_recovery([d.modes[name] for d in draws if name in d.modes], truth)
                    for name in names}  # fmt: skip
        warned = {name: _warning_counts([d.warned[name] for d in draws if name in d.warned])
                  for name in names}  # fmt: skip
        extra = {name: [len(d.modes[name]) - sum(m is not None for m in
                                                 match_modes(d.modes[name], truth))
                        for d in draws if name in d.modes] for name in names}  # fmt: skip
        results.append(ModalResult(cond, truth, diagram, arx_orders, recovery, warned, extra))
    return results


def _setup(cond: Condition) -> tuple[tuple[Mode, ...], StabilisationDiagram, dict[str, int]]:
    """A condition's true modes, N4SID's stabilisation diagram and ARX's orders (first draw)."""
    truth = cond.build().true_modes(DT, OUTPUTS, band_hz=BAND)
    if truth is None:
        raise TypeError(f"the {cond.name} plant does not know its modes")
    first = _data(cond, 0)
    diagram = stabilisation_diagram(N4SID(horizon=HORIZON, enforce_stability=False), first,
                                    DIAGRAM_ORDERS, BAND)  # fmt: skip
    with warnings.catch_warnings():  # the search's order limits: the orders it keeps count
        warnings.simplefilter("ignore")
        search = ARX(na="auto", nb="auto", nk=1, max_order=12).fit(first)
    return truth, diagram, {"na": int(search.orders_["na"]), "nb": int(search.orders_["nb"])}


def _warning_counts(per_draw: list[tuple[str, ...]]) -> dict[str, int]:
    """How many draws raised each kind of warning."""
    counts: dict[str, int] = {}
    for kinds in per_draw:
        for kind in kinds:
            counts[kind] = counts.get(kind, 0) + 1
    return counts


def verdict(rec: ModeRecovery) -> str:
    """The rule of the sentences (module docstring), in words.

    Parameters
    ----------
    rec : ModeRecovery
        One estimator's recovery of one mode.

    Returns
    -------
    str
        ``"recovered"``, ``"recovered in k of n draws"``, ``"found in k of n
        draws, never within the tolerances"`` or ``"missed"``.
    """
    if rec.found == 0:
        return "missed"
    ok = ((np.abs(rec.frequency_error) <= FREQUENCY_TOLERANCE)
          & (np.abs(rec.damping_error) <= DAMPING_TOLERANCE) & (rec.macs >= MAC_MIN))  # fmt: skip
    good = int(np.sum(ok))
    if good == rec.draws:
        return "recovered"
    if good == 0:
        return f"found in {rec.found} of {rec.draws} draws, never within the tolerances"
    return f"recovered in {good} of {rec.draws} draws"


def coverage_words(rec: ModeRecovery) -> str:
    """What the per-draw 95 % frequency intervals say over the draws.

    Parameters
    ----------
    rec : ModeRecovery

    Returns
    -------
    str
        ``"k of n"`` draws covered (a missed mode covers nothing), or ``"not
        tested"`` (no per-draw interval, or fewer than
        :data:`MIN_DRAWS_FOR_COVERAGE` draws).
    """
    if math.isnan(rec.coverage) or rec.draws < MIN_DRAWS_FOR_COVERAGE:
        return "not tested"
    return f"{rec.covered} of {rec.draws}"


def calibrated(recs: tuple[ModeRecovery, ...]) -> str | None:
    """Whether an estimator's intervals reach :data:`COVERAGE_MIN` on every mode.

    Parameters
    ----------
    recs : tuple of ModeRecovery
        One estimator's recovery of each mode.

    Returns
    -------
    str or None
        ``"calibrated"`` (every mode's coverage at least 85 %), ``"below 85 %
        on mode k"``, or None where a mode's coverage is not tested.
    """
    if any(coverage_words(r) == "not tested" for r in recs):
        return None
    low = [k + 1 for k, r in enumerate(recs) if r.coverage < COVERAGE_MIN]
    if not low:
        return f"at least {COVERAGE_MIN:.0%} on every mode"
    return f"below {COVERAGE_MIN:.0%} on mode " + ", ".join(map(str, low))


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
            few = rec.found < MIN_DRAWS_FOR_COVERAGE  # an interval over two draws says little
            f_lo, f_hi = (math.nan, math.nan) if few else rec.interval(rec.frequency_hz)
            z_lo, z_hi = (math.nan, math.nan) if few else rec.interval(rec.damping)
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
            level = calibrated(recs)
            if level is not None:
                text += f": {level}"
        extra = result.extra.get(name, [])
        if extra:
            text += (f"; besides them, {int(np.median(extra))} other in-band mode(s) per draw "
                     f"(median; {min(extra)}-{max(extra)})")  # fmt: skip
        said = result.warned.get(name, {})
        if said:
            text += " (warned: " + ", ".join(f"{kind} in {n} of {draws} draws"
                                            for kind, n in sorted(said.items())) + ")"  # fmt: skip
        out.append(text + ".")
    return out


def _true_table(results: list[ModalResult]) -> pd.DataFrame:
    rows = []
    for r in results:
        for k, m in enumerate(r.true_modes):
            rows.append({"plant": r.condition.name, "mode": k + 1, "f [Hz]": m.frequency_hz,
                         "ζ": m.damping, "shape as1 : as2 : as3 (real part)": ":".join(
                             f"{v.real:+.2f}" for v in m.shape[2:])})  # fmt: skip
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
        at = "every one of them is" if stable_at(r.diagram, ORDER) else "not all of them are"
        sections.append(
            f"## {r.condition.name.capitalize()} plant\n\n"
            f"Drive {r.condition.amplitude:g} {r.condition.unit} peak. Stabilisation diagram of "
            f"N4SID on the first draw (orders {r.diagram.orders[0]}-{r.diagram.orders[-1]}): "
            f"{kept} modes kept by the rule; {at} stable at order {ORDER}, the order N4SID and "
            f"SSEST are fitted at. ARX: na = {r.arx_orders['na']}, nb = {r.arx_orders['nb']} "
            "(its own search on the first draw, kept for every draw).\n\n"
            f"![Stabilisation diagram, {r.condition.name}](figures/{path.name})\n\n"
            + markdown.table(recovery_table(r), fmt, index=False)
            + "\n"
        )
    text = _page(results, findings, sections, fmt)
    target = out / "modal_identification.md"
    atomic_write_text(target, text)
    return [target, *written]


def _page(results: list[ModalResult], findings: list[str], sections: list[str], fmt: Any) -> str:
    lstm = " and ".join(f"{c.lstm_draws} of the {c.name} plant" for c in CONDITIONS
                        if c.lstm_draws)  # fmt: skip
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

N4SID and SSEST are fitted at order {ORDER}. SSEST's interval per draw is first-order, from its
parameter covariance (the delta method, `sysid.modal.modes`); N4SID's is a t interval from a
parametric bootstrap of {N_BOOT} refits (`sysid.modal.bootstrap_modes`: new innovations through
the fitted model, on the record's inputs); the table counts the draws whose 95 % interval holds
the true frequency. ARX is fitted at the orders of its own search on the first draw (na, nb up
to 12); it gives no state-space covariance, so its intervals are over the draws only.
The LSTM is read through its linearisation (N4SID's model of the network's response to a new
input, `lstm_linearisation`), on draws {lstm}, {LSTM_EPOCHS} epochs each: too few draws for
an interval ("not tested"). The columns "95 % over draws" are where a new draw's estimate falls
(mean ± t·sd·√(1 + 1/n)), the uncertainty of one test.

The warnings the findings count, and what they mean: SSEST's `ConvergenceWarning` — it stopped
when two steps in a row gained less than one unit of −2 log-likelihood (statistically
insignificant progress: near, not at, its minimum); the LSTM's — its budget ended while a doubling
of it still lowered the training loss by more than 1 dB (not converged); N4SID's and SSEST's
`OutOfBandPoleWarning` — the order-{ORDER} model has poles above the excited band, which the data do
not determine (`structural_modes` leaves them out: they are not read as modes).

{chr(10).join(sections)}
"""
