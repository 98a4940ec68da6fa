"""The first screen of a study's report: its few findings, each with its numbers and its test.

The page leads with its answer (:func:`findings`): the identifiability
experiment (the input relation the models were trained in, against
independent inputs), the ranking at the study's noisiest level, the
classical models against the networks with each network's budget in the
same sentence, what the drive iterations show, and how many cells of the
best table no test can decide — every line taken from the rule that writes
it in the appendix (:mod:`sysid.report.findings`, :mod:`sysid.report.networks`,
:mod:`sysid.report.replicating`), so the first screen and the appendix cannot
disagree. One figure goes with it (:func:`ranking_figure`): the medians at the
noisiest level per plant, with their intervals.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

from sysid.report import figures
from sysid.report.figure_plan import data_key
from sysid.report.model import FigureSpec, ReportTables
from sysid.report.ranking import BestCell
from sysid.report.uncertainty import MIN_DRAWS, POWER, TOLERANCE_DB, sign_test_reach

__all__ = ["RANKING_FIGURE", "findings", "noisiest", "ranking_figure", "untested_cells"]

#: The key of the first screen's figure.
RANKING_FIGURE = "ranking"


def noisiest(levels: Sequence[str]) -> str | None:
    """The noisiest of the noise labels (``"30 dB"`` before ``"40 dB"``, ``"none"`` last);
    None without any."""
    noisy = [v for v in dict.fromkeys(levels) if v != "none"]
    if noisy:
        return min(noisy, key=lambda v: float(v.split()[0]))
    return "none" if "none" in set(levels) else None


def _at(level: str) -> str:
    return "without noise" if level == "none" else f"at {level} SNR"


def untested_cells(best: pd.DataFrame, tests: Sequence[str]) -> str:
    """How many cells of the best table the test decides, in every comparison or in some, and
    how many it cannot decide at all."""
    cells = [c for t in tests if t in best for c in best[t] if isinstance(c, BestCell) and c.best]
    if not cells:
        return ""
    full = sum(c.tested for c in cells)
    none = sum(bool(c.untested) and len(c.untested) == c.others - len(c.off_scale) for c in cells)
    part = len(cells) - full - none
    return (
        f"**What no test can decide:** {none} of {len(cells)} cells of the best table are *not "
        "tested* (one fit per model, or too few informative draws: compared by value, within "
        f"{TOLERANCE_DB:g} dB); in {part} more the test decides some comparisons and the others "
        f"are by value (fewer than {MIN_DRAWS} draws that tell two models apart: the "
        f"a model given fewer seeds, or draws equal within the printed precision); {full} are "
        f"decided by the test in every comparison (the two-sided sign test over the draws; over "
        f"{MIN_DRAWS} it separates two models with {POWER:.0%} power when one is the lower in "
        f"{sign_test_reach(MIN_DRAWS):.0%} of draws)."
    )


def _ranking_lines(best: pd.DataFrame, level: str, test: str) -> list[str]:
    rows = best[best["noise"] == level]
    out = []
    for _, r in rows.iterrows():
        cell = r.get(test)
        if isinstance(cell, BestCell):
            out.append(f"  * {r['plant']} plant, `{r['protocol']}`: {cell.text(' dB')}")
    return out


def findings(
    tables: ReportTables,
    groups: Mapping[str, Sequence[str]],
    test: str,
    tests: Sequence[str],
) -> list[str]:
    """The first screen's findings, Markdown bullets (module docstring).

    ``groups``: the sentences of "What the numbers show" by rule (``cause``,
    ``networks``, ``replication``); ``test``: the primary test condition.
    """
    out = []
    if groups.get("cause"):
        out.append(
            "* **Identifiability** (the inputs' relation is this project's assumption; the seed "
            "states none): " + " ".join(groups["cause"])
        )
    level = noisiest(list(tables.best["noise"]))
    if level is not None:
        out.append(
            f"* **The best {_at(level)}** (test `{test}`, free-run simulation against the "
            "clean outputs; best and tied by the sign test over the draws):"
        )
        out += _ranking_lines(tables.best, level, test)
    if groups.get("networks"):
        out.append("* **Classical models against the networks** (one-step never enters):")
        out += [f"  * {s}" for s in groups["networks"]]
    if groups.get("replication"):
        out.append("* **Replicating a target:** " + " ".join(groups["replication"]))
    text = untested_cells(tables.best, tests)
    if text:
        out.append(f"* {text}")
    return out


def ranking_figure(
    med: pd.DataFrame, models: Sequence[str], test: str, colors: Mapping[str, str]
) -> dict[str, FigureSpec]:
    """The medians at the noisiest level on ``test`` (clean outputs) with their intervals: a
    panel per plant, a marker per protocol (``med``: :func:`~sysid.report.conditions.medians`)."""
    level = noisiest(list(med["noise"]))
    if level is None:
        return {}
    sel = med[(med["noise"] == level) & (med["test"] == test) & (med["target"] == "clean")]
    sel = sel[sel["estimator"].isin(list(models))]
    sel = sel.sort_values("estimator", key=lambda e: e.map(list(models).index), kind="stable")
    panels: dict[str, dict[str, dict[str, tuple[float, float, float]]]] = {}
    for r in sel.itertuples():
        rows = panels.setdefault(str(r.plant), {}).setdefault(str(r.protocol), {})
        rows[str(r.estimator)] = (float(r.value), float(r.low), float(r.high))
    if not panels:
        return {}
    over = "the waves" if level == "none" else "the draws (their range below six)"
    title = f"Medians {_at(level)} on `{test}` with their intervals over {over}"
    draw = functools.partial(figures.ranking_plot, panels, dict(colors), title)
    values = sel[["value", "low", "high"]].to_numpy(dtype=float)
    key = data_key("ranking", np.nan_to_num(values, posinf=1e9), title, tuple(sel["estimator"]))
    return {RANKING_FIGURE: FigureSpec(draw, key, tuple(dict.fromkeys(sel["estimator"])))}
