"""How the networks compare with the classical models: the test over draws, and the room the
plant's nonlinearity leaves them.

Two rules of "What the numbers show" (:mod:`sysid.report.findings` has the
others, and the same conventions): :func:`classical_vs_nonlinear` counts the
training conditions in which the best classical model beats each network by
the sign test over the draws, the independent fits
(:func:`~sysid.report.uncertainty.compare_over_draws`), with its power and a
sign test pooled over the conditions; :func:`nonlinearity_room` reads a
nonlinear plant's distortion (:mod:`sysid.distortion`) and its own
linearisation's error beside the best identified linear model's.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from sysid.distortion import FLOOR_DB
from sysid.report.findings import condition_scores
from sysid.report.ranking import condition_best
from sysid.report.uncertainty import (
    ALPHA,
    MIN_DRAWS,
    POWER,
    compare_over_draws,
    per_draw,
    sign_test,
    sign_test_reach,
)

__all__ = ["ESTIMATION_GAP_DB", "classical_vs_nonlinear", "nonlinearity_room"]

#: A best identified linear model more than this many dB worse than the plant's own
#: linearisation misses mostly estimation error, not the nonlinearity.
ESTIMATION_GAP_DB = 6.0


def _up(name: str) -> str:
    return str(name).upper()


def classical_vs_nonlinear(
    med: pd.DataFrame,
    obs: pd.DataFrame,
    linear: Sequence[str],
    nonlinear: Sequence[str],
    test: str,
    budgets: Mapping[str, str] | None = None,
) -> list[str]:
    """In how many training conditions the best classical model beats each nonlinear one.

    The evidence is the draw (an independent fit): per draw, each model's
    median over the waves and outputs, and the two-sided sign test of their
    differences (:func:`~sysid.report.uncertainty.compare_over_draws`; its
    power with the study's draws is stated; not tested below
    :data:`~sysid.report.uncertainty.MIN_DRAWS` draws that tell them apart).
    The best classical model of
    a condition is the best table's (:func:`~sysid.report.ranking.condition_best`)
    when that is classical, else the same rule's among the classical models
    alone. A classical model exact in every draw beats a network that is not
    without a margin (round-off is not a number to rank); margins are over
    the conditions where neither is exact. A condition where the network is
    off scale in some draw is counted apart.
    ``budgets`` says each network's training budget and convergence in words.
    """
    out = []
    sel = med[(med["test"] == test) & (med["target"] == "clean")]
    for model in nonlinear:
        verdicts: list[str] = []
        margins, draws = [], []
        pooled: list[float] = []
        for (plant, protocol, noise), g in sel.groupby(["plant", "protocol", "noise"], sort=False):
            if g[g["estimator"] == model].empty:
                continue
            here = condition_scores(obs, str(plant), str(protocol), str(noise), test)
            champion = condition_best(g, here, [*linear, *nonlinear]).best  # the table's
            if champion not in linear:
                champion = condition_best(g, here, linear).best
            if champion is None:
                continue  # every classical model off scale: nothing to compare
            result = compare_over_draws(per_draw(here, champion), per_draw(here, model))
            verdicts.append(result.verdict)
            draws.append(result.n)
            if result.differences:  # neither exact nor off scale: numbers to subtract
                margins.append(-result.median_db)
                pooled += result.differences
        if verdicts:
            out.append(_verdict_sentence(model, test, verdicts, margins, draws, pooled, budgets))
    return out


def _verdict_sentence(
    model: str,
    test: str,
    verdicts: Sequence[str],
    margins: Sequence[float],
    draws: Sequence[int],
    pooled: Sequence[float],
    budgets: Mapping[str, str] | None,
) -> str:
    """The sentence of :func:`classical_vs_nonlinear` for one network."""
    count = {v: list(verdicts).count(v) for v in set(verdicts)}
    n = max(set(draws), key=list(draws).count)
    budget = f" ({budgets[model]})" if budgets and model in budgets else ""
    rest = [
        f"{count[v]} {words}" for v, words in (
            ("not tested", f"not tested (fewer than {MIN_DRAWS} draws that tell them apart)"),
            ("a exact", "with the classical model exact in every draw and the network not (lower "
             "by value, no test)"),
            ("b exact", "with the network exact in every draw and the classical model not"),
            ("off scale", f"with the {_up(model)} off scale in some draw"),
            ("exact", "both exact"),
        ) if count.get(v)
    ]  # fmt: skip
    margin = (
        f"; median margin {np.median(margins):+.1f} dB by value where neither is exact "
        "(positive: the classical model is better)" if margins else ""
    )  # fmt: skip
    text = (
        f"On `{test}`, the best classical model beats the {_up(model)}{budget} by the test in "
        f"{count.get('better', 0)} of {len(verdicts)} training conditions and loses in "
        f"{count.get('worse', 0)}; in {count.get('tied', 0)} the test does not separate them"
        + "".join(f", {r}" for r in rest)
        + f"{margin}. The test: the two-sided sign test over the draws (the independent fits) "
        f"at {ALPHA:.0%}, as in the best table; the {_up(model)} has {n} draws per condition"
        + (
            f": over {n} the test separates the two with {POWER:.0%} power when one is the "
            f"lower in {sign_test_reach(n):.0%} of draws."
            if n >= MIN_DRAWS
            else f", fewer than the {MIN_DRAWS} a sign test needs."
        )
    )
    if pooled:
        worse, better, p = sign_test(np.asarray(pooled), np.zeros(len(pooled)))
        text += (
            f" Over the draws of every condition where neither is exact (independent fits, "
            f"{len(pooled)} in all), the classical model is lower in {better} and higher in "
            f"{worse} (two-sided sign test, p = {p:.3g})."
        )
    return text


def nonlinearity_room(
    distortion: Mapping[str, float],
    med: pd.DataFrame,
    linear: Sequence[str],
    references: Sequence[str],
    test: str,
) -> list[str]:
    """How much of the best linear model's error is the plant's nonlinearity, per nonlinear plant.

    ``distortion``: each plant's nonlinear distortion, dB of its output
    (:mod:`sysid.distortion`, noise-free; plants at round-off left out).
    On ``test`` without noise, the plant's own linearisation (its reference
    model among ``references``) errs by L: the nonlinearity on these very
    waves — no linear model reproduces more of it, and modelling the
    nonlinearity gains at most that over the best possible linear model. The
    best identified linear model errs by E (the lowest classical median over
    the plant's protocols). When E is more than :data:`ESTIMATION_GAP_DB`
    above L, what the identified models miss is estimation error, which a
    linear model need not make, and the rule says a network earns no place
    there by its nonlinearity.
    """
    out = []
    quiet = med[(med["test"] == test) & (med["target"] == "clean") & (med["noise"] == "none")]
    for plant, level in distortion.items():
        if level <= FLOOR_DB:
            continue
        mine = quiet[quiet["plant"] == plant]

        def lowest(names: Sequence[str], g: pd.DataFrame = mine) -> tuple[str, float] | None:
            sel = g[g["estimator"].isin(list(names))]
            sel = sel[np.isfinite(sel["value"].to_numpy(dtype=float))]
            if sel.empty:
                return None
            row = sel.loc[sel["value"].idxmin()]
            return str(row["estimator"]), float(row["value"])

        best, reference = lowest(linear), lowest(references)
        if best is None or reference is None:
            continue
        text = (
            f"The {plant} plant's nonlinear distortion is {level:.1f} dB of its output "
            "(multisines at the training wave's RMS, the plant table); on the "
            f"`{test}` waves without noise its own linearisation (`{reference[0]}`) errs by "
            f"{reference[1]:.1f} dB, the best identified linear model by {best[1]:.1f} dB "
            f"({_up(best[0])}, the lowest median over the protocols)"
        )
        if best[1] - reference[1] > ESTIMATION_GAP_DB:
            text += (
                ": what the identified linear models miss is estimation error that a linear "
                f"model need not make, not the nonlinearity, which costs {reference[1]:.1f} dB "
                "at most — on these waves a network earns no place by its nonlinearity."
            )
        else:
            text += ": the nonlinearity is as large as the identified models' error."
        out.append(text)
    return out
