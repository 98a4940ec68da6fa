"""The report of a study: computed from its results store, plotted, written.

:func:`compute_report` reads a store and computes everything a report shows —
tables, plain-words findings and the arrays of every figure — into a
:class:`StudyReport`; :mod:`sysid.report.figures` plots; :func:`write_report`
writes, under ``out``:

* ``<name>.md`` — the page;
* ``<name>_results.csv`` — the tidy results;
* ``<name>_table.md/.csv/.tex`` — wave × table × estimator, one-step and
  simulation side by side, with fit times;
* ``<name>_seed_table_<estimator>.md/.csv/.tex`` — the seed's Supplementary
  Table 2 layout, the seed's own numbers beside ours;
* ``figures/<name>_*.png``.

The report knows no estimator and no plant by name. It reads the tags each
run stored (:mod:`sysid.tags`) and its artifacts (:mod:`sysid.artifacts`):
the Bode figure shows every run with a frequency response, against the
frequency response stored by the reference run of the plant whose reference
is exact; the trajectory figure every run with a parameter trajectory; the
loss figure every run with a training curve; the overlays, spectra and seed
tables the best classical (``linear``-tagged) estimator and every nonlinear
one. The sample interval comes from the stored data.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from sysid import __version__
from sysid import artifacts as art
from sysid._atomic import atomic_write_text
from sysid.experiments import DatasetConfig
from sysid.report import figures, markdown
from sysid.report.findings import findings, median_simulation, plant_comparisons
from sysid.report.plotting import data_key, save_cached
from sysid.report.tables import comparison_table, formatted, seed_table, wave_label, write_table
from sysid.study.runner import IDENTITY, REFERENCE_TYPE
from sysid.study.store import ResultsStore
from sysid.tags import EstimatorTags
from sysid.waves.paper import PAPER_WAVES

__all__ = ["FigureSpec", "StudyReport", "compute_report", "write_report"]


@dataclass
class FigureSpec:
    """One figure of a report: how to draw it, a digest of its data, and what it shows.

    ``series`` names the runs drawn (estimators and references), in order.
    """

    draw: Callable[[], Figure]
    key: str
    series: tuple[str, ...] = ()


@dataclass
class StudyReport:
    """Everything the report of one study shows (:func:`compute_report`)."""

    study: str
    name: str
    results: pd.DataFrame
    runs: pd.DataFrame
    comparison: pd.DataFrame
    shown: pd.DataFrame
    main_plant: str
    main_protocol: str
    dt: float
    seed_tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    statements: list[str] = field(default_factory=list)
    figures: dict[str, FigureSpec] = field(default_factory=dict)


def _pick_study(db: ResultsStore, study: str | None) -> str:
    studies = db.studies()
    if study is None:
        if len(studies) != 1:
            raise ValueError(f"{db.path} holds studies {studies}; name one with study=")
        return studies[0]
    if study not in studies:
        raise ValueError(f"{db.path} holds no study {study!r}; studies: {studies}")
    return study


def _tags(spec: dict[str, Any]) -> EstimatorTags:
    """The tags a run stored (defaults for a reference or a run stored without them)."""
    stored = spec.get("tags") or {}
    known = {k: v for k, v in stored.items() if k in EstimatorTags.__dataclass_fields__}
    if "requires" in known:
        known["requires"] = tuple(known["requires"])
    return EstimatorTags(**known)


def _runs(db: ResultsStore, study: str) -> pd.DataFrame:
    runs = db.runs()
    runs = runs[runs["study"] == study].copy()
    for key, path in (
        ("plant", ("plant", "name")),
        ("protocol", ("protocol", "name")),
        ("estimator", ("estimator", "name")),
    ):
        runs[key] = runs["spec"].map(lambda s, p=path: s[p[0]][p[1]])
    for key in ("excitation", "snr_db", "seed"):
        runs[key] = runs["spec"].map(lambda s, k=key: s[k])
    runs["is_reference"] = runs["spec"].map(
        lambda s: s["estimator"]["type"].startswith(REFERENCE_TYPE)
    )
    runs["is_identity"] = runs["spec"].map(
        lambda s: s["estimator"]["type"] == REFERENCE_TYPE + IDENTITY
    )
    runs["exact"] = runs["spec"].map(lambda s: bool(s["estimator"]["params"].get("exact", False)))
    runs["tags"] = runs["spec"].map(_tags)
    # the study's own order (references first, estimators as configured), not the finish order
    runs["position"] = runs["spec"].map(lambda s: s.get("position", np.inf))
    return runs.sort_values("position", kind="mergesort").reset_index(drop=True)


def _median_table(cmp: pd.DataFrame) -> pd.DataFrame:
    med = cmp.groupby(["plant", "protocol", "estimator"], sort=False)["sim RMSE dB rel"].median()
    return med.unstack("estimator")


class _Selection:
    """Runs of the report's main set-up: one plant, protocol, excitation, noise level, seed."""

    def __init__(self, runs: pd.DataFrame, plant: str, protocol: str) -> None:
        first = runs.iloc[0]
        self.runs = runs
        self.plant, self.protocol = plant, protocol
        self.base = {k: first[k] for k in ("excitation", "snr_db", "seed")}

    def run(self, estimator: str, plant: str | None = None) -> Any:
        runs = self.runs
        sel = runs[
            (runs["estimator"] == estimator)
            & (runs["plant"] == (plant or self.plant))
            & (runs["protocol"] == self.protocol)
        ]
        for k, v in self.base.items():
            same = [
                (x is None and v is None) or (x is not None and v is not None and x == v)
                for x in sel[k]
            ]
            sel = sel.loc[np.array(same, dtype=bool)]
        return sel.iloc[0] if len(sel) else None


def compute_report(
    store: str | Path | ResultsStore, study: str | None = None, name: str | None = None
) -> StudyReport:
    """Read ``study`` from ``store`` and compute its tables, findings and figure data."""
    db = store if isinstance(store, ResultsStore) else ResultsStore(store)
    try:
        study = _pick_study(db, study)
        results = db.results(study)
        runs = _runs(db, study)
        return _compute(db, results, runs, study, name or (
            f"{study}_reproduction" if study == "paper" else study
        ))  # fmt: skip
    finally:
        if not isinstance(store, ResultsStore):
            db.close()


def _compute(
    db: ResultsStore, results: pd.DataFrame, runs: pd.DataFrame, study: str, name: str
) -> StudyReport:
    cmp = comparison_table(results)
    varying = [k for k in ("excitation", "snr_db", "seed") if cmp[k].nunique(dropna=False) > 1]
    shown = cmp.drop(columns=[k for k in ("excitation", "snr_db", "seed") if k not in varying])
    shown.insert(shown.columns.get_loc("wave") + 1, "wave name", shown["wave"].map(wave_label))

    plants = list(dict.fromkeys(runs["plant"]))
    protocols = list(dict.fromkeys(runs["protocol"]))
    exact_plants = list(dict.fromkeys(runs[runs["exact"]]["plant"]))
    main_plant = exact_plants[0] if exact_plants else plants[0]
    main_protocol = next(
        (p for p in protocols if runs[runs["protocol"] == p]["spec"].iloc[0]["protocol"]["train"]),
        protocols[0],
    )
    sel = _Selection(runs, main_plant, main_protocol)

    learned = runs[~runs["is_reference"]].drop_duplicates("estimator")
    estimators = list(learned["estimator"])
    tags = dict(zip(learned["estimator"], learned["tags"], strict=True))
    colors = {e: figures.color_of(i) for i, e in enumerate(estimators)}
    colors.update({e: figures.color_of(None) for e in runs[runs["is_reference"]]["estimator"]})
    linear = [e for e in estimators if tags[e].linear]
    nonlinear = [e for e in estimators if not tags[e].linear]
    one_step = [e for e in linear if tags[e].uses_measured_outputs]
    medians = {e: median_simulation(cmp, main_plant, main_protocol, e) for e in linear}
    finite = {e: v for e, v in medians.items() if np.isfinite(v)}
    best_linear = [min(finite, key=lambda e: finite[e])] if finite else []
    featured = [e for e in [*nonlinear, *best_linear] if sel.run(e) is not None]

    ident = next(iter(runs[runs["is_identity"]]["estimator"]), None)
    ident_run = sel.run(ident) if ident else None
    ident_art = db.artifacts(ident_run["config_hash"]) if ident_run is not None else {}
    dt = _dt(db, runs, ident_art)

    references = {
        p: str(r["estimator"])
        for p in plants
        for _, r in runs[(runs["plant"] == p) & runs["is_reference"]].iterrows()
        if r["estimator"] != ident
    }
    statements = findings(cmp, linear, nonlinear, one_step, identity=ident or IDENTITY)
    statements += plant_comparisons(
        cmp, estimators, main_plant if exact_plants else None,
        [p for p in plants if p != main_plant], main_protocol,
        [p for p in protocols if p != main_protocol], references,
    )  # fmt: skip

    report = StudyReport(
        study=study, name=name, results=results, runs=runs, comparison=cmp, shown=shown,
        main_plant=main_plant, main_protocol=main_protocol, dt=dt, statements=statements,
    )  # fmt: skip
    base = runs.iloc[0]
    for est in featured:
        report.seed_tables[est] = seed_table(
            results[results["excitation"] == base["excitation"]], est, main_plant, main_protocol
        )
    _figures(report, db, sel, ident_art, featured, estimators, colors)
    return report


def _dt(db: ResultsStore, runs: pd.DataFrame, ident_art: dict[str, np.ndarray]) -> float:
    """The sample interval of the stored data."""
    if art.DT in ident_art:
        return float(ident_art[art.DT])
    stored = db.artifacts(runs.iloc[0]["config_hash"])
    if art.DT in stored:
        return float(stored[art.DT])
    return float(DatasetConfig(**runs.iloc[0]["spec"]["data"]).dt)


def _figures(
    report: StudyReport,
    db: ResultsStore,
    sel: _Selection,
    ident_art: dict[str, np.ndarray],
    featured: list[str],
    estimators: list[str],
    colors: dict[str, str],
) -> None:
    """The data and drawing of every figure the stored artifacts allow."""
    figs = report.figures
    if not ident_art:
        return
    inputs = [str(s) for s in ident_art.get(art.INPUT_NAMES, np.array(["u1", "u2"]))]
    outputs = [str(s) for s in ident_art.get(art.OUTPUT_NAMES, np.array(["y1", "y2"]))]
    preds_by = {
        e: db.artifacts(r["config_hash"]) for e in featured if (r := sel.run(e)) is not None
    }
    waves = [k.split("/", 1)[1] for k in ident_art if k.startswith("y/")]
    for wave in waves:
        y, t = ident_art[f"y/{wave}"], ident_art[f"t/{wave}"]
        preds = {e: a[f"sim/{wave}"] for e, a in preds_by.items() if f"sim/{wave}" in a}
        names = outputs[: y.shape[1]]
        key = data_key("overlay", wave, t, y, preds)
        figs[f"overlay_{wave}"] = FigureSpec(
            functools.partial(figures.overlay_plot, t, y, preds, wave, names, colors=colors),
            key,
            tuple(preds),
        )
        figs[f"spectrum_{wave}"] = FigureSpec(
            functools.partial(
                figures.spectrum_plot, report.dt, y, preds, wave, names, colors=colors
            ),
            data_key("spectrum", key, report.dt),
            tuple(preds),
        )
    truth = None
    exact = sel.runs[
        sel.runs["exact"]
        & (sel.runs["plant"] == sel.plant)
        & (sel.runs["protocol"] == sel.protocol)
    ]
    if len(exact):
        truth = art.read_frequency_response(db.artifacts(exact.iloc[0]["config_hash"]))
    models: dict[str, np.ndarray] = {}
    histories: dict[str, tuple[np.ndarray, np.ndarray, list[str]]] = {}
    for est in estimators:
        r = sel.run(est)
        if r is None:
            continue
        stored = db.artifacts(r["config_hash"])
        response = art.read_frequency_response(stored)
        if response is not None:
            models[est] = response[1]
        if art.THETA_HISTORY in stored:
            histories[est] = (
                stored[art.TIME_HISTORY],
                stored[art.THETA_HISTORY],
                [str(s) for s in stored[art.REGRESSOR_NAMES]],
            )
    if models and truth is not None:
        freqs, true = truth
        spec = sel.runs.iloc[0]["spec"]
        data = DatasetConfig(**spec["data"])
        band = (data.highpass_hz or 0.0, data.lowpass or 0.5 / report.dt)
        title = (
            f"Identified models ({sel.protocol} protocol, {sel.plant} plant) vs the sampled plant"
        )
        measured = art.read_measured_frequency_response(ident_art)
        figs["bode"] = FigureSpec(
            lambda: figures.bode_plot(
                freqs, true, models, inputs, outputs, band=band, title=title, colors=colors,
                measured=measured,
            ),
            data_key("bode", true, models, band, title, measured),
            tuple(models),
        )  # fmt: skip
    if histories:
        first = next(iter(histories.values()))[2]
        entries = _trajectory_entries(first, inputs, outputs)
        protocol = sel.runs[sel.runs["protocol"] == sel.protocol]["spec"].iloc[0]["protocol"]
        trained = (
            f"training half of {wave_label(protocol['train'])}"
            if protocol["train"]
            else f"designed {protocol['input']} input"
        )
        figs["trajectories"] = FigureSpec(
            lambda: figures.trajectory_plot(
                histories, entries, xlabel=f"time [s] ({trained})", output=outputs[0],
                colors=colors,
            ),
            data_key("trajectories", {k: v[1] for k, v in histories.items()}, entries, trained),
            tuple(histories),
        )  # fmt: skip
    curves = {}
    learned = report.runs[~report.runs["is_reference"]]
    several = learned[learned["tags"].map(lambda t: t.training_curve)]["estimator"].nunique() > 1
    for _, r in learned.iterrows():
        if not r["tags"].training_curve:
            continue
        stored = db.artifacts(r["config_hash"])
        if art.TRAIN_LOSS in stored:
            label = f"{r['plant']} plant, {r['protocol']} protocol"
            curves[f"{r['estimator']}: {label}" if several else label] = stored[art.TRAIN_LOSS]
    if curves:
        figs["training_loss"] = FigureSpec(
            lambda: figures.loss_plot(curves), data_key("loss", curves), tuple(curves)
        )


def _trajectory_entries(names: list[str], inputs: list[str], outputs: list[str]) -> list[str]:
    """Two lags of the first output and the first lag of the first input (as θ names)."""
    own = [n for n in names if n.startswith(f"-{outputs[0]}(")][:2]
    drive = [n for n in names if n.startswith(f"{inputs[0]}(")][:1]
    return [*own, *drive] or names[:3]


def write_report(
    store: str | Path | ResultsStore,
    out: str | Path = "reports",
    *,
    study: str | None = None,
    name: str | None = None,
) -> list[Path]:
    """Write the report of ``study`` from ``store`` under ``out``; return the paths written."""
    report = compute_report(store, study, name)
    out = Path(out)
    paths: list[Path] = []
    tidy = out / f"{report.name}_results.csv"
    atomic_write_text(tidy, report.results.to_csv(index=False))
    paths.append(tidy)
    caption = (
        f"Study '{report.study}': test halves, free-run simulation (sim) and one-step prediction "
        "(1-step). RMSE dB rel = 20 log10(rms(e)/rms(y)); RMSE dB abs = 20 log10(rms(e)), "
        "y in m/s^2."
    )
    paths += write_table(report.shown, out / f"{report.name}_table", caption)
    for est, st in report.seed_tables.items():
        paths += write_table(
            st,
            out / f"{report.name}_seed_table_{est}",
            f"Seed's Supplementary Table 2 layout: {est.upper()}, {report.main_plant} plant, "
            f"{report.main_protocol} protocol (simulation, test halves)",
        )
    fig_paths = {
        key: save_cached(spec.draw, out / "figures" / f"{report.name}_{_file(key)}.png", spec.key)
        for key, spec in report.figures.items()
    }
    paths += list(fig_paths.values())
    page = out / f"{report.name}.md"
    atomic_write_text(page, _page(report, fig_paths, out))
    paths.append(page)
    return paths


def _file(key: str) -> str:
    """The figure file's suffix: ``overlay_kobe`` → ``kobe_overlay``."""
    kind, _, wave = key.partition("_")
    return f"{wave}_{kind}" if kind in ("overlay", "spectrum") else key


def _page(report: StudyReport, fig_paths: dict[str, Path], out: Path) -> str:
    runs, name, study = report.runs, report.name, report.study

    def rel(p: Path) -> str:
        return str(p.relative_to(out))

    spec = runs.iloc[0]["spec"]
    data = DatasetConfig(**spec["data"])
    estimators = list(dict.fromkeys(runs[~runs["is_reference"]]["estimator"]))
    refs = runs[runs["is_reference"]].drop_duplicates("estimator")
    ref_text = "; ".join(
        f"`{r['estimator']}`: {r['spec']['estimator']['params'].get('description', 'a reference')}"
        for _, r in refs.iterrows()
    )
    protocol_specs = {r["protocol"]: r["spec"]["protocol"] for _, r in runs.iterrows()}
    proto_lines = []
    for pname, p in protocol_specs.items():
        if p["train"]:
            proto_lines.append(
                f"* `{pname}`: trained on the first half of {wave_label(p['train'])}"
            )
        else:
            settings = ", ".join(f"{k} = {v}" for k, v in p["settings"].items())
            proto_lines.append(
                f"* `{pname}`: trained on a designed identification input "
                f"({p['input']}; {settings})"
            )
    med = _median_table(report.comparison)
    med_md = markdown.table(med.reset_index(), "{:.1f}".format, index=False)
    notes = sorted({n for n in report.comparison["note"] if n})
    warn = sorted({w for ws in runs["warnings"] for w in ws})
    fit_times = runs.groupby("estimator", sort=False)["fit_seconds"].median()
    noise = ", ".join(dict.fromkeys("none" if s is None else f"{s} dB SNR" for s in runs["snr_db"]))
    lines = [
        f"# Study `{study}`: every estimator on the same dual-table datasets",
        "",
        f"Generated by `sysid report` / `sysid reproduce` (shaketable-sysid {__version__}) from "
        f"the results store; the tidy results are in [`{name}_results.csv`]({name}_results.csv).",
        "",
        "## Set-up",
        "",
        f"* waves: {', '.join(wave_label(w) for w in spec['waves'])} — the seed's Wenchuan and "
        "Taft records are not obtainable here; the stand-ins are named as such in every table;",
        f"* plants: {', '.join(f'`{p}`' for p in dict.fromkeys(runs['plant']))}; excitation: "
        f"{', '.join(dict.fromkeys(map(str, runs['excitation'])))}; noise: "
        f"{noise}; "
        f"seeds: {', '.join(map(str, dict.fromkeys(runs['seed'])))};",
        f"* sampling: dt = {report.dt:g} s, {data.duration:g} s per wave, split at {data.split} "
        "(the seed's sampling statements contradict each other; these are the settings used);",
        f"* estimators: {', '.join(f'`{e}`' for e in estimators)}; references: {ref_text};",
        *proto_lines,
        "",
        "Every estimator is tested on the second half of every wave. **sim** = free-run "
        "simulation from the inputs (measured outputs used only in the initial window); "
        "**1-step** = one-step-ahead prediction. **RMSE dB rel** = 20·log10(rms(e)/rms(y)); "
        "**RMSE dB abs** = 20·log10(rms(e)) with y in m/s². *Classical* estimators are those "
        "tagged linear.",
        "",
        "## What the numbers show",
        "",
        *[f"* {s}" for s in report.statements],
        "",
        "Median simulation RMSE (dB rel) over the waves and tables:",
        "",
        med_md,
        "",
        "Median fit time per run: "
        + ", ".join(f"{e} {t:.3g} s" for e, t in fit_times.items())
        + ".",
        "",
        "## The seed's Supplementary Table 2, side by side",
        "",
        f"{report.main_plant} plant, {report.main_protocol} protocol, free-run simulation of the "
        "test halves. The seed does not define its RMSE in dB; its numbers compare most closely "
        "with the absolute form.",
        "",
    ]
    for est, st in report.seed_tables.items():
        lines += [
            f"**{est.upper()}** ([csv]({name}_seed_table_{est}.csv), "
            f"[LaTeX]({name}_seed_table_{est}.tex))",
            "",
            markdown.table(formatted(st), index=False),
            "",
        ]
    lines += [
        "## All results",
        "",
        f"Also as [CSV]({name}_table.csv) and [LaTeX]({name}_table.tex).",
        "",
        markdown.table(formatted(report.shown), index=False),
        "",
    ]
    if notes:
        lines += ["Notes on runs: " + "; ".join(notes) + ".", ""]
    if warn:
        lines += ["Warnings raised during the runs:", "", *[f"* {w}" for w in warn], ""]
    lines += ["## Figures", ""]
    for key, p in fig_paths.items():
        title = key.replace("_", " ")
        for w in PAPER_WAVES:
            title = title.replace(w, wave_label(w))
        lines += [f"![{title}]({rel(p)})", ""]
    return "\n".join(lines)
