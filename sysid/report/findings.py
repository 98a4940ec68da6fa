"""What the numbers of a study show: sentences produced from the stored numbers by rules.

Each rule is a function of the report's tables (:mod:`sysid.report.conditions`)
that returns its sentences — none when its condition does not hold. A rule
states numbers and comparisons between them; it states a cause only when the
study holds the experiment that shows it (:func:`relation_cause` needs both
a dependent-input and an independent-input protocol on the same plant; the
noise rule needs a noise sweep). The tests alter the numbers and check that
every sentence changes or disappears.

*Classical* estimators are those tagged ``linear``; the others (the LSTM) are
named by their run names, never by a hard-coded list. The thresholds are
module constants, printed in the report beside the sentences.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from sysid.report.conditions import (
    EXACT_DB,
    INTERVAL,
    LOSS_DB,
    MATERIAL_DB,
    OFF_COUNTS,
    OFF_SCALE,
    OFF_SCALE_DB,
    path_indices,
)
from sysid.report.conditions import score_in_text as _score
from sysid.report.ranking import BestCell
from sysid.report.uncertainty import score_median

__all__ = [
    "LOSS_DB",
    "SMALL_LOSS_DB",
    "best_per_condition",
    "condition_scores",
    "frequency_paths",
    "grid_tops",
    "identity_baseline",
    "noise_degradation",
    "one_step_gap",
    "relation_cause",
    "relation_loss",
]

#: A loss off the training relation at most this large (dB) counts as "holds off it".
SMALL_LOSS_DB = 3.0
#: A path is identified when its frequency-response error is below this (dB, see conditions).
PATH_DB = -10.0


def _up(name: str) -> str:
    return str(name).upper()


def _fmt_list(items: Sequence[str]) -> str:
    return ", ".join(items)


def _at_floor(rel: pd.DataFrame) -> pd.Series:
    """Per row of a relation table: at or below :data:`~sysid.report.conditions.MATERIAL_DB` on
    every test (a test is a column with an interval column beside it): no loss to measure."""
    tests = [c for c in rel.columns if f"{c}{INTERVAL}" in rel.columns]
    return (rel[tests] <= MATERIAL_DB).all(axis=1)


def relation_loss(rel: pd.DataFrame, estimators: Sequence[str]) -> list[str]:
    """How much each training condition's models lose off the input relation trained on.

    One sentence per (plant, protocol) of the relation table: every model
    loses more than :data:`LOSS_DB`, none does, or which ones do. A protocol
    with no relation to the waves (a designed input: no ``loss dB``) gets the
    spread of its models' errors over the test conditions instead.
    """
    out = []
    for (plant, protocol), g in rel.groupby(["plant", "protocol"], sort=False):
        g = g[g["estimator"].isin(list(estimators))]
        if g.empty:
            continue
        if g["loss dB"].isna().all():
            floor = _at_floor(g).to_numpy()  # no spread to measure
            spread = g[~floor].set_index("estimator")["spread dB"]
            spread = spread.replace(np.inf, np.nan).dropna()
            lead = f"**{plant} plant, {protocol} protocol** (a designed input, no relation to "
            left = f"{int(floor.sum())} of {len(g)} models at or below {MATERIAL_DB:g} dB on every"
            if len(spread):
                out.append(
                    f"{lead}the waves): each model's error spreads over the test conditions by "
                    f"{_span(spread.min(), spread.max())} dB (median {spread.median():.1f}; "
                    f"errors below {MATERIAL_DB:g} dB count as {MATERIAL_DB:g}; {left} test "
                    "left out)."
                )
            continue
        loss = g.set_index("estimator")["loss dB"].astype(float).dropna()
        if loss.empty:
            continue
        big = loss[loss > LOSS_DB]  # an off-scale model (+inf) loses more than any bound
        lead = f"**{plant} plant, {protocol} protocol:**"
        if len(big) == len(loss):
            finite = loss[np.isfinite(loss)]
            off = [_up(str(e)) for e, v in loss.items() if v == np.inf]
            extent = (
                f"from {_span(finite.min(), finite.max(), ' to ')} dB" if len(finite) else ""
            ) + ("; " if len(finite) and off else "") + (
                f"{len(off)} off scale there: {_fmt_list(off)}" if off else ""
            )  # fmt: skip
            worst = "" if off else f"; worst {_up(str(loss.idxmax()))}"
            out.append(
                f"{lead} every model loses more than {LOSS_DB:g} dB in simulation off the input "
                f"relation it was trained on ({extent}{worst})."
            )
        elif big.empty:
            out.append(
                f"{lead} no model loses more than {LOSS_DB:g} dB off the input relation it was "
                f"trained on (largest loss {loss.max():.1f} dB, {_up(str(loss.idxmax()))})."
            )
        else:
            names = _fmt_list([f"{_up(str(e))} {_loss_text(v)}" for e, v in big.items()])
            out.append(
                f"{lead} {len(big)} of {len(loss)} models lose more than {LOSS_DB:g} dB off the "
                f"input relation they were trained on: {names}."
            )
    return out


def relation_cause(
    rel: pd.DataFrame, estimators: Sequence[str], protocols: Mapping[str, tuple[str | None, bool]]
) -> list[str]:
    """Why models lose off the relation — stated only when the study holds the experiment.

    ``protocols`` maps a protocol to ``(training wave or None, dependent)``,
    ``dependent`` True when its fits were flagged unidentifiable (inputs that
    are copies of each other). The experiment is two protocols that train on
    the *same* wave and differ only in the relation of the two references: when
    the dependent one's models lose a median of more than :data:`LOSS_DB` and
    the independent one's at most :data:`SMALL_LOSS_DB`, the loss is the
    relation, not the wave.
    """
    out = []
    for plant, g in rel.groupby("plant", sort=False):
        g = g[g["estimator"].isin(list(estimators))]
        floor = _at_floor(g)  # at or below it everywhere: no loss
        med = g[~floor].groupby("protocol", sort=False)["loss dB"].agg(score_median)
        med = med.reindex(list(dict.fromkeys(g["protocol"]))).fillna(0.0)
        for a, b in itertools.permutations(med.index, 2):
            wave_a, dep_a = protocols.get(a, (None, False))
            wave_b, dep_b = protocols.get(b, (None, True))
            if wave_a is None or wave_a != wave_b or not dep_a or dep_b:
                continue
            if med[a] > LOSS_DB and med[b] <= SMALL_LOSS_DB:
                mine = g[g["protocol"] == a]
                k = int((mine["loss dB"] == np.inf).sum())
                lost = (
                    f"{k} of {len(mine)} models go off scale (above {OFF_SCALE_DB:+g} dB) off "
                    f"their training relation ({_causes(mine)})"
                    if med[a] == np.inf
                    else f"models lose a median {med[a]:.1f} dB off their training relation"
                )
                out.append(
                    f"On the {plant} plant the loss comes from the relation of the inputs, not "
                    f"from the wave: trained on the same wave ({wave_a}), {lost} when one input "
                    f"is a copy of the other (`{a}`, flagged unidentifiable), and they lose a "
                    f"median {med[b]:.1f} dB when the inputs are independent (`{b}`; "
                    f"{int(floor[g['protocol'] == b].sum())} of {int((g['protocol'] == b).sum())} "
                    f"models at or below {MATERIAL_DB:g} dB on every test, no loss to measure, "
                    "are left out); without noise each model is one fit: a description by "
                    "value, not a test."
                )
    return out


def _causes(rows: pd.DataFrame) -> str:
    """``of 96 off-scale scores, 20 diverged and 76 off the relation``: the relation table's
    counts (:data:`~sysid.report.conditions.OFF_COUNTS`) of ``rows``."""
    if not set(OFF_COUNTS) <= set(rows.columns):
        return "causes not counted"
    off, diverged = (int(rows[c].sum()) for c in OFF_COUNTS)
    return f"of {off} off-scale scores, {diverged} diverged and {off - diverged} off the relation"


def _span(low: float, high: float, sep: str = " to ") -> str:
    """``6.1 to 93.0``, or ``6.3`` alone when both ends print alike."""
    a, b = f"{low:.1f}", f"{high:.1f}"
    return a if a == b else f"{a}{sep}{b}"


def _loss_text(v: float) -> str:
    """A loss off the relation in a sentence: ``12.3 dB``, or ``off scale`` when unbounded."""
    return OFF_SCALE if v == np.inf else f"{v:.1f} dB"


def best_per_condition(best: pd.DataFrame, tests: Sequence[str], noise: str = "none") -> list[str]:
    """Per (plant, protocol) at one noise level: the best model on the first test and off it.

    A best is the best-table's (:class:`~sysid.report.ranking.BestCell`): the
    lowest median with the models the test over the draws cannot separate from it.
    """
    out = []
    sel = best[best["noise"] == noise]
    for _, r in sel.iterrows():
        cells = [(t, c) for t in tests if isinstance(c := r.get(t), BestCell) and c.best]
        if not cells:
            continue
        first = cells[0]
        rest = [c for c in cells[1:] if set(c[1].winners) != set(first[1].winners)]
        text = (
            f"**{r['plant']} plant, {r['protocol']} protocol:** best on `{first[0]}`: "
            f"{first[1].text(' dB')}"
        )
        if rest:
            text += "; elsewhere " + _fmt_list([f"`{t}`: {c.text(' dB')}" for t, c in rest])
        else:
            text += ", and the same models are best on every other test condition"
        out.append(text + ".")
    return out


def condition_scores(
    obs: pd.DataFrame, plant: str, protocol: str, noise: str, test: str
) -> pd.DataFrame:
    """The observations against the clean outputs of one condition and test."""
    return obs[
        (obs["plant"] == plant) & (obs["protocol"] == protocol) & (obs["noise"] == noise)
        & (obs["test"] == test) & (obs["target"] == "clean")
    ]  # fmt: skip


def noise_degradation(
    noise: pd.DataFrame,
    best: pd.DataFrame,
    estimators: Sequence[str],
    criteria: Mapping[str, str],
    test: str,
) -> list[str]:
    """At the lowest SNR of the sweep: who is best and who has the highest median.

    Per (plant, protocol): the best on ``test`` at the lowest SNR against the
    clean outputs — the best table's own cell (``best``:
    :func:`~sysid.report.ranking.best_table`), one definition of best — the
    highest median there (by value) and, when the estimators have at least two
    fit criteria (tag ``error_criterion``), the median per criterion at that
    SNR and without noise (descriptive) — the noise sweep is the experiment
    behind the comparison.
    """
    out: list[str] = []
    cols = [c for c in noise.columns if c.endswith(" clean")]
    if "none" not in noise.columns or not cols or test not in best.columns:
        return out
    worst = cols[-1]
    level = worst.removesuffix(" clean")
    for (plant, proto), g in noise.groupby(["plant", "protocol"], sort=False):
        g = g[g["estimator"].isin(list(estimators))].set_index("estimator")
        row = best[
            (best["plant"] == plant) & (best["protocol"] == proto) & (best["noise"] == level)
        ]
        scored = g[worst].dropna()
        if row.empty or scored.empty or not isinstance(cell := row.iloc[0][test], BestCell):
            continue
        text = f"**{plant} plant, {proto} protocol, {level} SNR:** against the clean outputs "
        top = scored.idxmax()
        if cell.best is None:
            text += f"no model's median is on the scale ({cell.text()})"
        else:
            text += f"the best is {cell.text(' dB')}; the highest median {_up(str(top))} "
            text += f"({_score(float(scored[top]))})"
        # per criterion, the median of its members' medians (off scale counted as worst)
        crit = g.index.map(lambda e: criteria.get(e, "unknown"))
        by_noisy = g[worst].groupby(crit).agg(score_median).dropna()
        by_clean = g["none"].groupby(crit).agg(score_median)
        if len(by_noisy) >= 2:
            head = f"; medians per fit criterion (descriptive, not tested) at {level} "
            head += "(without noise): "
            text += head + _fmt_list(
                [f"{c} {_score(v)} ({_score(by_clean.get(c, np.nan)).removesuffix(' dB')})"
                 for c, v in by_noisy.sort_values().items()]
            )  # fmt: skip
        out.append(text + ".")
    return out


def identity_baseline(med: pd.DataFrame, identity: str, corr: pd.DataFrame, test: str) -> list[str]:
    """The identity baseline ŷ = u per plant: its error and correlation (correlation flatters)."""
    out = []
    sel = med[(med["estimator"] == identity) & (med["test"] == test) & (med["target"] == "clean")]
    c = corr[(corr["estimator"] == identity) & (corr["test"] == test) & (corr["target"] == "clean")]
    for plant, g in sel.groupby("plant", sort=False):
        k = c[c["plant"] == plant]["value"]
        if k.empty:
            continue
        err = float(g["value"].median())
        text = (
            f"The identity baseline ŷ = u on the {plant} plant scores {err:.1f} dB with a median "
            f"correlation of {float(k.median()):.4f}"
        )
        if float(k.median()) > 0.9 and err > -20.0:
            text += ": a correlation above 0.9 with an error only this far below the signal"
        out.append(text + ".")
    return out


def one_step_gap(
    med_sim: pd.DataFrame, med_one: pd.DataFrame, one_step: Sequence[str], test: str
) -> list[str]:
    """How much better one-step prediction looks than simulation, for models that feed y back.

    Against the clean and against the measured outputs separately: the two are never pooled.
    """
    keys = ["plant", "protocol", "noise", "estimator", "test", "target"]
    a = med_sim[med_sim["estimator"].isin(list(one_step)) & (med_sim["test"] == test)]
    b = med_one.set_index(keys)["value"]
    sim = a.set_index(keys)["value"]
    one = b.reindex(sim.index)
    floor = (sim <= EXACT_DB) | (one <= EXACT_DB) | ((sim <= MATERIAL_DB) & (one <= MATERIAL_DB))
    unbounded = np.isinf(sim) | np.isinf(one)
    keep = ~floor & ~unbounded
    gap = (np.maximum(sim, MATERIAL_DB) - np.maximum(one, MATERIAL_DB))[keep].dropna()
    by_target = {t: v for t, v in gap.groupby(level="target") if len(v)}
    if not by_target:
        return []
    parts = [
        f"{float(v.median()):.1f} dB against the {t} outputs ({len(v)} model medians)"
        for t, v in sorted(by_target.items())
    ]
    apart = [
        f"{int(k.sum())} with an {what} score" for k, what in (
            (floor & ~unbounded, f"exact or immaterial (both below {MATERIAL_DB:g} dB)"),
            (unbounded, "off-scale"),
        ) if k.any()
    ]  # fmt: skip
    left = f" (counted apart: {_fmt_list(apart)}; errors clipped at {MATERIAL_DB:g} dB)"
    return [
        "One-step prediction, which feeds the measured past outputs back, scores better than "
        f"free-run simulation by a median of {' and '.join(parts)}, for the models that feed "
        f"outputs back{left if apart else ''}: every number says which it is."
    ]


def frequency_paths(freq: pd.DataFrame, estimators: Sequence[str]) -> list[str]:
    """Per (plant, protocol): which models hold every path, and the best error off the diagonal.

    A model *holds* a path when its frequency-response error there is below
    :data:`PATH_DB`. With cross paths (i ≠ j) the sentence gives the best
    cross-path error of any model; a plant of one path gets its best error.
    """
    out: list[str] = []
    indices = {c: path_indices(c) for c in freq.columns}
    paths = [c for c, ij in indices.items() if ij is not None]
    cross = [c for c in paths if (ij := indices[c]) is not None and ij[0] != ij[1]]
    if not paths:
        return out
    every = f"all {len(paths)} paths" if len(paths) > 1 else "the path"
    for (plant, protocol), g in freq.groupby(["plant", "protocol"], sort=False):
        g = g[g["estimator"].isin(list(estimators))]
        if g.empty:
            continue
        which = cross or paths
        best = float(np.nanmin(g[which].to_numpy(dtype=float)))
        kind = "cross-path error" if cross else "error"
        worst = g[paths].max(axis=1)
        good = g[worst < PATH_DB]["estimator"].tolist()
        lead = f"**{plant} plant, {protocol} protocol:**"
        if good:
            out.append(
                f"{lead} {len(good)} of {len(g)} models have {every} within {PATH_DB:g} dB of "
                f"the plant's ({_fmt_list([_up(e) for e in good])}); best {kind} {_score(best)}."
            )
        elif best == np.inf:
            out.append(
                f"{lead} no model has {every} within {PATH_DB:g} dB of the plant's; every "
                f"model's {kind} is off scale (above {OFF_SCALE_DB:+g} dB: ten times the path)."
            )
        else:
            out.append(
                f"{lead} no model has {every} within {PATH_DB:g} dB of the plant's; the lowest "
                f"{kind} of any model is {_score(best)} (0 dB: as large as the path itself)."
            )
    return out


def grid_tops(budget: pd.DataFrame) -> list[str]:
    """Which estimators chose an order at the top of their search grid, and how often.

    From the budget table (:func:`~sysid.report.effort.budget_table`): a
    choice at the top says the grid may stop short of the order the data
    need, so the comparison may not give that estimator its best.
    """
    tops = []
    for _, r in budget.iterrows():
        count, _, total = str(r["at the top"]).partition(" of ")
        if count.isdigit() and int(count) > 0:
            tops.append((str(r["estimator"]), int(count), total, str(r["orders searched"])))
    if not tops:
        return []
    named = _fmt_list([f"{_up(e)} in {c} of {n} fits ({grid})" for e, c, n, grid in tops])
    return [
        f"{len(tops)} of {len(budget)} estimators chose an order at the top of their search grid "
        f"in some fits (one per training condition and draw) — {named}: there the grid may stop "
        "short of the order the data need, and a larger grid may do better (see *Orders chosen*)."
    ]
