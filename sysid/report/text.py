"""The page of a study's report, in plain words: every sentence from the report model.

:func:`page` writes the Markdown of a :class:`~sysid.report.model.StudyReport`
section by section — the set-up, the plants, what the numbers show (the rule-
based sentences of :mod:`sysid.report.findings`), the tables over conditions,
the orders and fit times, the sections a package added
(:class:`~sysid.report.model.Section`), the per-wave tables, failures,
warnings and figures. It speaks of inputs, outputs and paths; the names of
plants, protocols, tests, waves and estimators come from the study.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence
from pathlib import Path

import pandas as pd

from sysid.report import conditions as cond
from sysid.report import findings, markdown
from sysid.report import flags as report_flags
from sysid.report import uncertainty as unc
from sysid.report.figure_plan import band
from sysid.report.model import Section, StudyReport
from sysid.report.plants import distortion_text, plant_text
from sysid.report.tables import formatted
from sysid.study.config import ProtocolSpec, TestSpec
from sysid.study.plan import RecordRun, ReferenceSpec, RunSpec
from sysid.waves.paper import wave_label

__all__ = [
    "condition_lines",
    "numbers",
    "orders_lines",
    "plants_and_findings",
    "protocol_label",
    "reading",
    "section_lines",
    "setup_lines",
    "test_label",
    "versions",
    "warning_kinds",
]


def _difference_text(v: float) -> str:
    """A difference of scores (dB): ``NaN``, ``off scale`` (+inf: one of them was) or ``5.1``."""
    if pd.isna(v):
        return "NaN"
    return cond.OFF_SCALE if v == float("inf") else f"{v:.1f}"


def numbers(df: pd.DataFrame, scores: Sequence[str] = (), missing: str = "NaN") -> str:
    """A table with its numbers (dB) to one decimal (inf, -inf and NaN written as such).

    The columns ``scores`` hold errors on the report's scale
    (:func:`~sysid.report.conditions.score_text`: ``exact``, ``off scale``),
    ``missing`` where a score is NaN; a score's interval column
    (``<score> interval``), where the table has one, is printed in the
    score's cell: ``-31.6 [-32.0, -31.1]``.
    """
    shown = df.copy()
    for c in list(shown.columns):
        if c not in shown.columns:  # an interval column, printed in its score's cell
            continue
        if c in scores:
            text = shown[c].map(lambda v: missing if pd.isna(v) else cond.score_text(v))
            if c + cond.INTERVAL in shown.columns:
                ci = shown.pop(c + cond.INTERVAL).astype(str)
                text = text.where(ci == "", text + " " + ci)
            shown[c] = text
        elif shown[c].dtype.kind == "f":  # a difference of scores: +inf when one is off scale
            shown[c] = shown[c].map(
                lambda v: (
                    "NaN" if pd.isna(v) else cond.OFF_SCALE if v == float("inf") else f"{v:.1f}"
                )
            )
    return markdown.table(shown, index=False)


def test_label(t: TestSpec) -> str:
    """How the page names a test condition."""
    if t.design is not None:
        return f"a held-out designed input ({t.design.input})"
    mode = t.mode or "in the study's excitation mode"
    delay = f", the inputs {t.delay:g} s apart" if t.delay is not None else ""
    return f"the waves' test parts, {mode}{delay}"


def protocol_label(p: ProtocolSpec) -> str:
    """How the page describes a protocol."""
    if p.train is not None:
        relation = f"in mode `{p.mode}`" if p.mode else "in the study's excitation mode"
        if p.delay is not None:
            relation += f", the inputs {p.delay:g} s apart"
        levels = ["none" if v is None else v for v in p.noise_levels or ()]
        only = f" (noise levels {levels} only)" if p.noise_levels is not None else ""
        return f"trained on the training part of {wave_label(p.train)}, {relation}{only}"
    assert p.design is not None
    d = p.design
    settings = ", ".join(
        f"{k} = {list(v) if isinstance(v, tuple) else v}"
        for k, v in (("amplitude", d.amplitude), ("band", d.band), ("duration", d.duration),
                     ("levels", d.levels), ("level_seconds", d.level_seconds))
        if v is not None
    )  # fmt: skip
    return (
        f"trained on a designed identification input ({d.input}"
        + (f"; {settings}" if settings else "")
        + "), independent on every input"
    )


#: What the delayed mode is: a relation between the inputs that the study assumes.
_ASSUMED = (
    ": a travelling-wave relation, each input a delayed copy of the first — this project's "
    "assumption; the seed paper states no relation between the inputs"
)


def versions(results: pd.DataFrame) -> str:
    found = results.attrs.get("versions") or []
    return "; ".join(f"`{v}`" for v in found) if found else "not recorded"


def _record_text(run: RecordRun) -> str:
    """A user's record as the set-up names it: its file(s), units and sample interval."""
    r = run.record
    files = f"file `{Path(r.file).name}`"
    if r.second:
        files = f"files `{Path(r.file).name}` and `{Path(r.second).name}`"
    stated = [f"units {r.units}" if r.units else "units as the file states them"]
    if r.dt:
        stated.append(f"dt = {r.dt:g} s")
    return f"{files} ({', '.join(stated)}; digest {run.digest[:12]})"


def setup_lines(report: StudyReport, sections: Sequence[Section]) -> list[str]:
    runs = report.runs
    spec: RunSpec = runs["run"].iloc[0].spec
    data = spec.data
    plants = {r["plant"]: r["run"].spec.plant for _, r in runs.iterrows()}
    protocols = {r["protocol"]: r["run"].spec.protocol for _, r in runs.iterrows()}
    refs = {r["estimator"]: r["run"].spec.model for _, r in runs[runs["is_reference"]].iterrows()}
    estimators = list(dict.fromkeys(runs[~runs["is_reference"]]["estimator"]))
    noise = ", ".join(dict.fromkeys(cond.noise_label(s) for s in runs["snr_db"]))
    records = {r.record.name: r for r in spec.records}
    lines = [
        f"* waves: {', '.join(wave_label(w) for w in report.waves)};",
        *[f"* record `{name}`: {_record_text(r)};" for name, r in records.items()],
        f"* sampling: dt = {report.dt:g} s, {data.duration:g} s per wave, split at {data.split};",
        "* excitation mode of the wave data: "
        f"{', '.join(dict.fromkeys(map(str, runs['excitation'])))} (delay between the inputs "
        f"{data.delay:g} s{_ASSUMED if 'delayed' in set(runs['excitation']) else ''}); "
        f"noise levels: {noise} (white, per output channel, at that SNR on "
        f"the part scored); seeds: {', '.join(map(str, dict.fromkeys(runs['seed'])))} "
        f"({runs['seed'].nunique()} draws of every noisy training condition; a noise-free one "
        "runs on the first);",
    ]
    for name, p in plants.items():
        options = ", ".join(f"{k} = {v}" for k, v in p.options.items())
        lines.append(f"* `{name}`: kind `{p.kind}`" + (f" ({options})" if options else ""))
    lines += [f"* protocol `{n}`: {protocol_label(p)}" for n, p in protocols.items()]
    lines += [f"* test `{t.name}`: {test_label(t)}" for t in report.tests]
    ref_text = "; ".join(
        f"`{n}`: {m.description}" for n, m in refs.items() if isinstance(m, ReferenceSpec)
    )
    lines.append(
        f"* estimators: {', '.join(f'`{e}`' for e in estimators)}; references: {ref_text}."
    )
    lines += [f"* {line}" for line in report.budgets]
    for section in sections:
        lines += [f"* {line}" for line in section.setup]
    if report.training is not None:
        lines += [
            "",
            "Training of each network, per training condition: its Adam steps, what the last "
            "doubling of its budget gained (the loss from half its epochs to the end, dB), and "
            "whether the estimator's own rule calls that converged (the LSTM's: a gain of at most "
            "1 dB, after a fall of at least 3 dB from the first epoch). The rule reads the curve "
            "of one schedule: under a learning rate annealed over the budget (the LSTM's default "
            "cosine) the curve flattens at its end because the rate does, so a *no* is reliable "
            "and a *yes* is not a guarantee that a longer training would not gain more:",
            "",
            markdown.table(report.training, index=False),
        ]
    return ["## Set-up", "", *lines, ""]


_NUMBER = re.compile(r"(?<![A-Za-z_])[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_LIST = re.compile(r"\[[^\]]*\]")


def warning_kinds(warnings: Iterable[str]) -> list[tuple[str, int]]:
    """Each kind of warning and its count: numbers become ``#``, bracketed lists ``[...]``.

    The digits of a warning (a pole at |z| = 0.9999999095, rank 19 of 36)
    are round-off of one machine; the kind is what the page reports.
    """
    counts: dict[str, int] = {}
    for w in warnings:
        kind = _NUMBER.sub("#", _LIST.sub("[...]", w))
        counts[kind] = counts.get(kind, 0) + 1
    return sorted(counts.items())


def reading() -> list[str]:
    flags = "; ".join(f"**{k}** {v}" for k, v in report_flags.FLAG_WORDS.items())
    level = f"{unc.ALPHA * 100:g} %"
    return [
        "A **training condition** is plant × protocol × noise level; a noisy one is repeated "
        "over the study's seeds (each a new noise draw on the training and the test data, a new "
        "realisation of a designed input and of a synthesised (artificial) wave, and a new "
        "start of a random-start estimator); without noise a deterministic fit runs once, on "
        "the first seed, a random-start one (a network) on every seed it is given, each a new "
        "start. Every model is scored on every test condition. Unless a table says otherwise "
        "a number is the median over the draws, the waves and the outputs of the **free-run "
        "simulation** RMSE in dB relative to the signal, 20·log10(rms(e)/rms(y)), against the "
        "**clean** (noise-free) outputs, after the initial window. One-step prediction is "
        "reported only where named.",
        "",
        "**The scale.** Each score is read before its median: an error at or below "
        f"{cond.EXACT_DB:g} dB (a millionth of the signal) is numerical, not identification: "
        f"**exact** (such models tie, on any machine); one above {cond.OFF_SCALE_DB:+g} dB (the "
        "error ten times the signal) is **off scale**, by one of two causes, named apart: "
        f"*{cond.DIVERGED}* (the simulation of an unstable model grew without bound: its note "
        f"says so) or *{cond.OFF_RELATION}* (a stable model whose bounded error is above the "
        "scale: a transfer path its training data could not separate). A median counts an "
        "off-scale score as the **worst** (it is a rank statistic; a group at least half off "
        "scale prints *off scale*), with the count and causes beside it. Losses, spreads and "
        f"gaps are computed on errors clipped at {cond.MATERIAL_DB:g} dB (two near-exact "
        "numbers make no loss) and where neither side is exact.",
        "",
        "**The median of a group with several draws** (every noisy condition; without noise, a "
        "random-start network's starts) is the median over its draws of each draw's score — "
        "the statistic the test ranks by; a single fit's (a deterministic fit without noise) "
        "is the median over its waves and outputs. **Intervals** "
        f"are percentile bootstrap {unc.CONFIDENCE * 100:g} % intervals of that median "
        f"({unc.RESAMPLES} resamples, a fixed seed) over the **draws** where a group has at "
        f"least {unc.MIN_DRAWS}, the **range** of its draws where it has fewer (two starts of "
        "a network: no interval a bootstrap could vouch for), and over the **waves** of a "
        "single fit (the spread over the waves, descriptive); none where both ends print alike.",
        "",
        "**Better** is a tested claim and the unit of evidence is the **draw**, an independent "
        "fit: each model's score in a draw is its median over that draw's waves and outputs; "
        "model A is better than model B only when the two-sided sign test over their shared "
        f"draws (a pair within {unc.RESOLUTION_DB:g} dB counts as equal) rejects equality at "
        f"the {level} level and A is the lower in more draws; otherwise the two are **tied**. "
        f"With fewer than {unc.MIN_DRAWS} shared draws no sign test can reach that level "
        f"(2/2⁵ > {level}): the cell says *not tested*, gives the lowest median and names by "
        f"value the models within {unc.TOLERANCE_DB:g} dB of it — never *tied*, never *no "
        "better than ŷ = u*. The **best** of a condition (the one definition the tables, the "
        "sentences, the margins and the figure use) is the lowest median among the models no "
        "other beats; it is *no better than ŷ = u* only when tested and not separated from the "
        "identity, *worse than ŷ = u* when the identity beats it, and an exact model is never "
        "called no better than one that is not. A cell says how many other models are off "
        "scale, by cause; the classical-vs-network sentence uses the same test (a network given "
        f"fewer than {unc.MIN_DRAWS} seeds has too few draws for it: not tested, by value). "
        "Flags next to the "
        f"numbers: the fit warned of {flags}.",
        "",
    ]


def plants_and_findings(report: StudyReport) -> list[str]:
    lines: list[str] = []
    if report.tables.plants is not None:
        lines += ["## The plants", "", plant_text(), "", numbers(report.tables.plants), ""]
    if report.tables.distortion is not None:
        lines += [distortion_text(), "", numbers(report.tables.distortion), ""]
    lines += ["## What the numbers show", ""]
    lines += [f"* {s}" for s in report.statements]
    lines += [
        "",
        f"(Rules: a model *loses off its relation* when it is more than {cond.LOSS_DB:g} dB worse "
        f"there; a loss of at most {findings.SMALL_LOSS_DB:g} dB *holds*; a path is identified "
        f"within {findings.PATH_DB:g} dB. Without noise each model is one deterministic fit: "
        "a sentence on a noise-free condition describes that fit over the waves and is no test. "
        "Each sentence is computed from the tables of the conditions page.)",
        "",
    ]
    return lines


def _quiet(report: StudyReport, what: str = "") -> str:
    """The noise level the quiet tables show: none, or the study's highest SNR."""
    if report.main_snr is None:
        return "Noise-free training." if what else "No noise."
    return f"Training at {report.main_snr:g} dB SNR, the study's lowest noise."


def _is_noise_column(column: str) -> bool:
    """A score column of the noise table: ``none``, ``30 dB measured``, ``30 dB clean``."""
    return column == "none" or column.endswith((" measured", " clean"))


def condition_lines(report: StudyReport) -> list[str]:
    t = report.tables
    level, name = cond.noise_label(report.main_snr), report.name
    lines = [
        "## Best estimator per training and test condition",
        "",
        "The best of each condition — the lowest median simulation error against the clean "
        "outputs among the models no other beats —, its flags, that error (dB rel) and its "
        "interval, and every estimator the sign test over the draws cannot separate from it "
        f"(*tied*); with fewer than {unc.MIN_DRAWS} draws, *not tested* and the models within "
        f"{unc.TOLERANCE_DB:g} dB by value (the rules are on the [set-up]({report.name}_setup.md) "
        "page). Exact models tie with each other.",
        "",
        markdown.table(t.best, index=False),
        "",
        "## Off the training input relation",
        "",
        f"{_quiet(report)} A column per test condition; **loss dB** = the worst test condition "
        "minus the one in the input relation the model was trained in (NaN for a designed "
        "training input, which has no relation to the waves); **spread dB** = the worst minus "
        "the best.",
        "",
        numbers(t.relation.drop(columns=list(cond.OFF_COUNTS)), [x.name for x in report.tests]),
        "",
        "## With sensor noise",
        "",
        f"Test `{report.primary_test}`. *measured*: against the noisy outputs (cannot go below "
        "-SNR); *clean*: against the noise-free outputs (the model's own error); *not run*: "
        "the study has no training at that level for the protocol.",
        "",
        numbers(
            t.noise, scores=[c for c in t.noise.columns if _is_noise_column(c)], missing="not run"
        ),
        "",
    ]
    if t.frequency is not None:
        lo, hi = band(report.runs, report.dt)
        lines += [
            "## Every path in the frequency domain",
            "",
            "Per path, 20·log10(rms|Ĝij − Gij| / rms|Gij|) over the band the waves occupy "
            f"({lo:g}-{hi:g} Hz), against the plant's reference (true or linearised) response; "
            f"0 dB: an error as large as the path itself. {_quiet(report, 'training')} With "
            "several draws, the median over them and its interval. Every noise level is in "
            f"[`{name}_frequency_errors.csv`]({name}_frequency_errors.csv).",
            "",
            numbers(
                t.frequency[t.frequency["noise"] == level].drop(columns="noise"),
                scores=[c for c in t.frequency.columns if cond.path_indices(c) is not None],
            ),
            "",
        ]
    return lines


def orders_lines(report: StudyReport) -> list[str]:
    return [
        "## Orders chosen",
        "",
        "The orders each fitted model ended with. An estimator that searches its orders (ARX's "
        "automatic orders, `order-search`, and a subspace or state-space model given no order, "
        "which validates every order on the last 30 % of its training data) chose them on its "
        "training data alone, by the simulation error on a validation slice at the end of each "
        "training set (its own rule and settings); the other orders are as configured. A "
        "state-space model's `order` is its state dimension; a condition repeated over noise "
        "draws lists each choice with its number of draws.",
        "",
        markdown.table(report.tables.orders, index=False),
        "",
        *_budget(report),
        f"Fit times per estimator are written beside this page, in `{report.name}_fit_times.csv`, "
        "by every report of the study: they are the timings of the machine that ran it (no fit "
        "time includes the compilation of the compiled kernels, a row of its own), so they "
        "differ from machine to machine and are no part of this page (nor of the repository).",
        "",
    ]


def _budget(report: StudyReport) -> list[str]:
    """The effort each estimator got, side by side (empty without a budget table)."""
    if report.tables.budget is None or report.tables.budget.empty:
        return []
    return [
        "The effort each estimator got: the orders its configuration let it search, the range it "
        "chose over its fits (one per training condition and draw), how often the choice sat at "
        "the top of the grid (marked *(top)* above: the grid may stop short of what the data "
        "need; the plant table gives the order the plant needs), its random starts, the "
        "optimizer steps of the estimators that train by epochs and the iterations of the "
        "iterative fits (for the order chosen, the most of any output; median, range and the "
        "limit).",
        "",
        markdown.table(report.tables.budget, index=False),
        "",
    ]


def section_lines(report: StudyReport, section: Section) -> list[str]:
    lines = [f"## {section.title}", "", *section.text, ""]
    for table in section.tables:
        stem = f"{report.name}_{table.suffix}"
        lines += [
            f"**{table.label}** ([csv]({stem}.csv), [LaTeX]({stem}.tex))",
            "",
            markdown.table(formatted(table.frame), index=False),
            "",
        ]
    return lines
