"""The section "Replicating a target": how well each model drives its plant to a target.

From the runs' replication scores (:mod:`sysid.study.replicating`, ``mode =
"replication"``):

* **the table** (:func:`replication_table`): per plant, protocol, noise level,
  target and model, the error against the clean accelerations after 0, 1, 3
  and the last iteration — the median over draws and outputs, with its
  bootstrap interval, on the report's scale — the iterations to the tolerance
  (the median over the draws that reached it, measured, and how many did) and
  the outcomes over the draws;
* **the sentences** (:func:`replication_findings`), each by its rule: per
  condition, the models with which the iteration converges in most draws and
  those with which it diverges in most; the *cross path*: the same models
  trained where the paths cannot be told apart (a protocol whose fits are
  mostly flagged I) against trained where they can, paired by draw (each
  draw's median over the models) by the sign test at 5 % ("worse", "better",
  "no different"; with fewer than six draws by value alone, not tested);
  the *frequency response*: Spearman's rank correlation, over the
  identified models (not the references) trained on one protocol of a plant
  at one noise level, between each model's median worst-path
  frequency-response error and its median error after the last iteration
  ("follows it" when ρ ≥ :data:`FOLLOWS_RHO` at p < 0.05, with at least
  :data:`MIN_MODELS` models; pooling protocols would rank the protocols);
* **the figure** (:func:`replication_figures`): the median error against
  iteration per model, a panel per protocol, for each plant at its noisiest
  level.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import astuple
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from sysid.replication import TARGET_RESIDUAL_DB, noise_floor_db
from sysid.report import conditions as cond
from sysid.report import figures
from sysid.report import flags as report_flags
from sysid.report.conditions import score_in_text as _db
from sysid.report.figure_plan import data_key
from sysid.report.headline import noisiest
from sysid.report.model import FigureSpec, ReplicationSummary
from sysid.report.replication_rows import (
    BAND_FLAG,
    KEYS,
    PRECISION_DB,
    SAME_BAND_COLUMN,
    UNDRIVEN_FLAG,
    Prepared,
    by_key,
    cross_path,
    crosstalk_sentences,
    decided_by_band,
    final_worst,
    per_iteration,
    rows_of,
    undriven,
)
from sysid.report.uncertainty import ALPHA, MIN_DRAWS, median_interval, score_median
from sysid.study.replicating import SAME_BAND

__all__ = [
    "FOLLOWS_RHO",
    "MIN_MODELS",
    "WORSE_DB",
    "replication_figures",
    "replication_findings",
    "replication_table",
    "summary",
]

#: A rank correlation at least this large (and significant) says the errors follow each other.
FOLLOWS_RHO = 0.5
#: Fewer models than this give no rank-correlation sentence.
MIN_MODELS = 5
#: A model whose median error after the last iteration is this much (dB) above after iteration 0
#: ends worse than its first drive (the convergence sentence names it).
WORSE_DB = 1.0


#: The other metrics the table gives at the last iteration: (column, metric, worst output, how
#: a number prints; None: a score in dB on the report's scale).
LAST_METRICS = (
    ("corr (last)", "correlation", "min", "{:.4f}"),
    ("peak % (last)", "peak_error_pct", "abs", "{:.1f}"),
    ("spectrum dB (last)", "spectrum_error_db", "max", None),
)


def _median_and_interval(values: np.ndarray, fmt: str | None) -> tuple[float | str, str]:
    """The median over the draws and its interval; with ``fmt`` both printed as it does (the
    median as text: a correlation to four decimals, beside an interval to four)."""
    if fmt is None:
        return cond.median_with_interval(values)
    median, low, high = median_interval(values)
    lo, hi = fmt.format(low), fmt.format(high)
    text = "NaN" if np.isnan(median) else fmt.format(median)
    return text, "" if np.sum(~np.isnan(values)) < 2 or lo == hi else f"[{lo}, {hi}]"


def _reached(draws: pd.DataFrame) -> str:
    v = draws["value"].to_numpy(dtype=float)
    hit = v[np.isfinite(v)]
    if not len(hit):
        return f"never (0 of {len(v)})"
    return f"{float(np.median(hit)):g} ({len(hit)} of {len(v)})"


def _outcomes(draws: pd.DataFrame) -> str:
    counts = draws["outcome"].value_counts()
    return ", ".join(f"{o} {n}/{len(draws)}" for o, n in counts.items())


def replication_table(
    results: pd.DataFrame, order: Sequence[str], prepared: Prepared | None = None
) -> pd.DataFrame | None:
    """The section's table (module docstring); None without replication scores."""
    rows, it, draws = astuple(prepared or Prepared.of(results))
    if rows.empty:
        return None
    last = int(it["k"].max()) if len(it) else 0
    shown = sorted({k for k in (0, 1, 3, last) if k <= last})
    at_end = rows[rows["split"] == f"iteration {last}"]
    at_last: dict[str, tuple[dict[Any, np.ndarray], str | None]] = {}  # the draws' values per key
    for column, metric, worst, fmt in LAST_METRICS:  # off-scale draws counted as worst
        frame = per_iteration(at_end, metric, worst)
        at_last[column] = (by_key(frame["value"], frame[KEYS]), fmt)
    same = final_worst(rows, SAME_BAND)  # the true model, inverted in the model's band
    at_last[SAME_BAND_COLUMN] = (by_key(pd.Series(cond.bounded(same["value"])), same[KEYS]), None)
    by_model = dict(tuple(it.groupby(KEYS, sort=False, dropna=False)))
    out = []
    for key, d in draws.groupby(KEYS, sort=False, dropna=False):
        row: dict[str, Any] = dict(zip(KEYS, key, strict=True))
        mine = by_model.get(key, it.iloc[:0])
        for k in shown:
            v = mine[mine["k"] == k]["value"].to_numpy(dtype=float)
            row[f"after {k}"], row[f"after {k}{cond.INTERVAL}"] = cond.median_with_interval(v)
        for column, (values, fmt) in at_last.items():
            v = values.get(key, np.array([np.nan]))
            row[column], row[column + cond.INTERVAL] = _median_and_interval(v, fmt)
        row["to tolerance"] = _reached(d)
        row["outcomes"] = _outcomes(d)
        out.append(row)
    rank = {e: i for i, e in enumerate(order)}
    seen = {c: i for i, c in enumerate(dict.fromkeys(tuple(r[k] for k in KEYS[:-1]) for r in out))}
    out.sort(key=lambda r: (seen[tuple(r[k] for k in KEYS[:-1])],  # the study's order
                            rank.get(r["estimator"], len(rank))))  # fmt: skip
    return pd.DataFrame(out)


def _names(models: Sequence[str], references: Sequence[str]) -> str:
    """Estimators as the page names them (ARX), references as they are (true model)."""
    return ", ".join(m if m in references else m.upper() for m in models)


def _converge_sentences(
    table: pd.DataFrame,
    draws: pd.DataFrame,
    tolerances: Mapping[str, float],
    references: Sequence[str],
) -> list[str]:
    """Per condition: the models whose most frequent outcome over the draws is converged, those
    whose is diverged and those whose is refused (the first of equally frequent ones, in the
    order of the draws)."""
    majority = (
        draws.groupby(KEYS, sort=False, dropna=False)["outcome"]
        .agg(lambda o: o.value_counts(sort=True).index[0])
        .to_dict()
    )
    out = []
    last = [c for c in table.columns if c.startswith("after ") and not c.endswith(cond.INTERVAL)]
    for (plant, protocol, noise, test), g in table.groupby(
        ["plant", "protocol", "noise", "test"], sort=False
    ):
        major = {e: majority[(plant, protocol, noise, test, e)] for e in g["estimator"]}
        good = [e for e, o in major.items() if o == "converged"]
        bad = [e for e, o in major.items() if o == "diverged"]
        tol = tolerances.get(str(test), float("nan"))
        head = f"**{plant} plant, {protocol} protocol, noise {noise}, target `{test}`:** "
        if good:
            text = (
                f"the drive iteration reaches {tol:g} dB (measured) in most draws with "
                + _names(good, references)
            )
        else:
            text = f"no model reaches {tol:g} dB (measured)"
        text += f"; it diverges with {_names(bad, references)}" if bad else "; none diverges"
        refused = [e for e, o in major.items() if o == "refused"]
        if refused:
            text += f"; the table refuses the drives of {_names(refused, references)}"
        if last and "after 0" in g.columns:
            first, end = cond.bounded(g["after 0"]), cond.bounded(g[last[-1]])
            worse = [str(e) for e, a, b in zip(g["estimator"], first, end, strict=True)
                     if b > a + WORSE_DB]  # fmt: skip
            if worse:
                text += (f"; it ends more than {WORSE_DB:g} dB worse than the first drive "
                         f"(iteration 0) with {_names(worse, references)}")  # fmt: skip
        rest = g[~g["estimator"].isin([*good, *bad, *refused])]  # the models not yet named
        if len(rest) and last:
            worst = _db(float(np.nanmax(cond.bounded(rest[last[-1]]))))
            k = int(last[-1].split()[1])
            text += (
                f"; the others end at most at {worst} (after {k} "
                f"iteration{'' if k == 1 else 's'}, clean, the worst output)"
            )
        out.append(head + text + ".")
    return out


def _final_errors(it: pd.DataFrame) -> pd.DataFrame:
    last = it["k"].max()
    return it[it["k"] == last]


def _frequency_sentences(
    it: pd.DataFrame, frequency: pd.DataFrame | None, references: Sequence[str]
) -> list[str]:
    if frequency is None or frequency.empty:
        return []
    paths = [c for c in frequency.columns if cond.path_indices(c) is not None]
    freq = frequency.assign(worst=cond.bounded(frequency[paths]).max(axis=1))
    final = _final_errors(it).groupby(KEYS, sort=False)["value"].agg(score_median).reset_index()
    both = final.merge(freq[["plant", "protocol", "noise", "estimator", "worst"]],
                       on=["plant", "protocol", "noise", "estimator"])  # fmt: skip
    both = both[~both["estimator"].isin(list(references))]  # identified models only
    out = []
    for (plant, noise, test), g in both.groupby(["plant", "noise", "test"], sort=False):
        parts, held = [], 0
        for protocol, h in g.groupby("protocol", sort=False):  # models, not protocols, ranked
            h = h[~(h["worst"].isna() | h["value"].isna())]
            printed = np.round(h["value"].to_numpy(dtype=float), 1)  # as the page prints them
            paths = np.round(h["worst"].to_numpy(dtype=float), 1)
            if (
                len(h) < MIN_MODELS
                or min(len(np.unique(printed)), len(np.unique(paths))) < MIN_MODELS
            ):
                continue  # errors that print alike are round-off apart: no ranking of them
            rho, p = spearmanr(paths, printed)
            if not np.isfinite(rho):
                continue
            held += bool(rho >= FOLLOWS_RHO and p < ALPHA)
            distinct = len(np.unique(printed))
            parts.append(f"`{protocol}` ρ = {rho:.4f} (p = {p:.3g}, {len(h)} models, "
                         f"{distinct} distinct errors)")  # fmt: skip
        if not parts:
            continue
        verdict = (
            "follows"
            if held == len(parts)
            else "does not follow"
            if not held
            else f"follows in {held} of {len(parts)} protocols"
        )
        out.append(
            f"On the {plant} plant (noise {noise}, target `{test}`), the error after the last "
            f"iteration {verdict} the models' worst-path frequency-response error, by the "
            f"Spearman rank correlation over the models trained on one protocol: "
            + ", ".join(parts)
            + "."
        )
    return out


def replication_findings(
    results: pd.DataFrame,
    table: pd.DataFrame,
    tolerances: Mapping[str, float],
    dependent: Mapping[str, bool],
    estimators: Sequence[str],
    frequency: pd.DataFrame | None,
    references: Sequence[str] = (),
    trained_on: Mapping[str, str | None] | None = None,
    target_wave: Mapping[str, str] | None = None,
    prepared: Prepared | None = None,
) -> list[str]:
    """The section's sentences, each from its rule (module docstring); ``trained_on`` gives
    each protocol's training wave (None: a designed input), ``target_wave`` each target's."""
    _, it, draws = astuple(prepared or Prepared.of(results))
    out = _converge_sentences(table, draws, tolerances, references)
    out += cross_path(it, dependent, estimators, trained_on or {}, target_wave or {})
    out += _frequency_sentences(it, frequency, references)
    return out


def summary(
    results: pd.DataFrame,
    runs: pd.DataFrame,
    order: Sequence[str],
    estimators: Sequence[str],
    frequency: pd.DataFrame | None,
) -> ReplicationSummary | None:
    """The section (module docstring), or None when the study declares no target."""
    prepared = Prepared.of(results)
    table = replication_table(results, order, prepared)
    if table is None:
        return None
    reps = {r.name: r for r in runs["run"].iloc[0].spec.replications}
    dependent = report_flags.dependent_protocols(runs)
    tolerances = {n: r.tolerance_db for n, r in reps.items()}
    levels = sorted({float(v) for v in runs["snr_db"].dropna()})
    rules = "; ".join(
        f"target `{n}`: {r.wave} ({r.mode}), first {r.duration:g} s, at most {r.iterations} "
        f"iterations at gain {r.gain:g}, stopped at tolerance {r.tolerance_db:g} dB (measured)"
        + "".join(
            f", noise floor {noise_floor_db(v, r.gain):.1f} dB at {v:g} dB SNR" for v in levels
        )
        for n, r in reps.items()
    )
    references = list(dict.fromkeys(runs[runs["is_reference"]]["estimator"]))
    trained_on = {
        p: g["run"].iloc[0].spec.protocol.train for p, g in runs.groupby("protocol", sort=False)
    }
    waves = {n: r.wave for n, r in reps.items()}
    statements = replication_findings(
        results, table, tolerances, dependent, estimators, frequency, references,
        trained_on, waves, prepared,
    )  # fmt: skip
    statements += crosstalk_sentences(prepared.rows)
    flags = report_flags.condition_flags(runs)
    marks = [flags.get((str(r.plant), str(r.protocol), str(r.noise), str(r.estimator)), "")
             for r in table.itertuples()]  # fmt: skip
    table["flags"] = [
        " ".join(f for f in (flag, BAND_FLAG if band else "", UNDRIVEN_FLAG if idle else "") if f)
        for flag, band, idle in zip(marks, decided_by_band(table, references), undriven(table),
                                    strict=True)
    ]  # fmt: skip
    level = noisiest(list(prepared.it["noise"]))  # the first screen's: the noisiest level
    first = cross_path(
        prepared.it[prepared.it["noise"] == level], dependent, estimators, trained_on, waves
    )
    return ReplicationSummary(table, tuple(statements), rules, tuple(first))


def replication_figures(results: pd.DataFrame, colors: Mapping[str, str]) -> dict[str, FigureSpec]:
    """One figure per plant (module docstring)."""
    it = per_iteration(rows_of(results))
    out: dict[str, FigureSpec] = {}
    for plant, g in it.groupby("plant", sort=False):
        level = cond.noise_order(list(g["noise"]))[-1]  # the noisiest
        sel = g[g["noise"] == level]
        curves: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
        for (protocol, model), m in sel.groupby(["protocol", "estimator"], sort=False):
            med = m.groupby("k")["value"].agg(score_median)
            curves.setdefault(str(protocol), {})[str(model)] = (
                med.index.to_numpy(),
                med.to_numpy(dtype=float),
            )
        targets = ", ".join(f"`{t}`" for t in dict.fromkeys(sel["test"]))
        title = (f"{plant} plant, noise {level}: drive iteration on {targets},\nthe worst output, "
                 "median over draws")  # fmt: skip
        name = f"replication_{plant}"
        out[name] = FigureSpec(
            functools.partial(figures.iteration_plot, curves, dict(colors), title),
            data_key("replication", curves, title),
            tuple(dict.fromkeys(sel["estimator"])),
        )
    return out


def page_lines(report: Any, scores: Any) -> list[str]:
    """The section's Markdown lines (none without targets); ``scores`` prints a score table."""
    rep = report.replication
    if rep is None:
        return []
    after = [c for c in rep.table.columns if c.startswith("after ") and cond.INTERVAL not in c]
    return [
        "## Replicating a target",
        "",
        "Every model drives its plant to replicate each target (drive-signal iteration with the "
        "model's regularised inverse, the run's sensor noise; `sysid.replication`): "
        f"{rep.rules}. As a lab iterates, a run stops at the first iteration whose measured "
        "error is within the tolerance on every output, and the later iterations carry that "
        "drive's scores; a run that does not get there runs every iteration. The *noise floor* "
        "is where an exact inverse that keeps iterating settles, clean: each correction copies "
        "the gain times the last measurement's noise into the drive (−SNR + 10 log10(g/(2 − g)) "
        "dB at gain g). An identified model is inverted where its training inputs excited the "
        "table and also wherever the target holds its energy (all but "
        f"{TARGET_RESIDUAL_DB:g} dB of it), so the target lies inside its band. "
        "**after k**: the error against the target after k iterations, of the worst output, "
        "against the clean accelerations (dB rel; median over the draws, its interval over "
        f"them); **{SAME_BAND_COLUMN}**: the same for the true model inverted in the model's "
        "band with the same gain, stop and noise draws, after the last iteration — what an exact "
        "inverse achieves under the same mask; the correlation (four decimals), peak error and "
        "response-spectrum error of the worst output after the last, each a median over the "
        "draws with its interval, on the scale (off-scale draws counted as worst); **to "
        "tolerance**: the median iteration at which the measured error first reached the "
        "tolerance on every output, over the draws that did; **outcomes** over the draws, at the "
        "last iteration (*converged*: within the tolerance, measured; *diverged*: more than 1 dB "
        "above its best and above the noise floor; *refused*: the table refused a drive past its "
        "stroke, velocity or servo-valve limit: the first drive, or a correction halved three "
        "times); **flags**: the fits' warnings over the draws, as in every table, and "
        f"**{BAND_FLAG}** where an identified model's error after the last iteration is within "
        f"{PRECISION_DB:g} dB of the true model's in the same band: the band and the settings, "
        f"not the model, set that number; **{UNDRIVEN_FLAG}** where it is within "
        f"{PRECISION_DB:g} dB of 0 dB, as large as the target itself: the final drive does no "
        "better than no drive at all (a near-empty inverse). The cross-talk of the final drives "
        "is said once per "
        "plant (below), not per model. Every number is computed from the scores as the tidy "
        f"file stores them. The figures `{report.name}_replication_*` draw the error against "
        f"iteration; the table is also in [CSV]({report.name}_replication.csv) and "
        f"[LaTeX]({report.name}_replication.tex).",
        "",
        *[f"* {s}" for s in rep.statements],
        "",
        "(Rules: a model *makes the iteration converge* when its last iteration is within the "
        "tolerance in most draws; the cross-path sentence pairs each draw's median over the "
        "models (their worst outputs) with the same draw's on a protocol not trained on the "
        f"target's wave, and calls a difference only at sign-test p < {ALPHA:g} over the draws "
        f"(with fewer than {MIN_DRAWS}: not tested, by value alone); the rank correlation "
        "takes each model's median error after the last iteration and its median worst-path "
        f"frequency-response error, both rounded to the printed {PRECISION_DB:g} dB (errors that "
        f"print alike tie), and is computed only where at least {MIN_MODELS} models' errors, "
        "and their frequency-response errors, print differently; an error *follows* the "
        f"frequency-response error when Spearman's ρ ≥ {FOLLOWS_RHO:g} at p < {ALPHA:g}.)",
        "",
        scores(rep.table, scores=[*after, SAME_BAND_COLUMN]),
        "",
    ]
