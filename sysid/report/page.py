"""The report of a study: computed from its results store, plotted, written.

:func:`compute_report` reads a store and computes everything a report shows —
tables, plain-words findings and the arrays of every figure — into a
:class:`StudyReport`; :mod:`sysid.report.figures` plots; :func:`write_report`
writes, under ``out``:

* ``<name>.md`` — the page;
* ``<name>_results.csv.gz`` — the tidy results (gzip: every wave, table,
  test condition, target, mode and metric);
* ``<name>_frequency_errors.csv`` — each model's per-path frequency-response
  error against the plant, every training condition;
* ``<name>_table.md/.csv/.tex`` — wave × table × estimator on the first test
  condition against the clean outputs, one-step and simulation side by side,
  with fit times;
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
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from sysid import __version__
from sysid import artifacts as art
from sysid._atomic import atomic_write_bytes, atomic_write_text
from sysid.experiments import DatasetConfig
from sysid.report import conditions as cond
from sysid.report import figures, findings, markdown
from sysid.report.plotting import data_key, save_cached
from sysid.report.tables import comparison_table, formatted, seed_table, wave_label, write_table
from sysid.study.runner import IDENTITY, REFERENCE_TYPE
from sysid.study.store import COLUMNS, ResultsStore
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
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    tests: list[dict[str, Any]] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)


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
    runs = runs[runs["spec"].map(lambda s: s.get("status", "ok") != "failed")]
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
            same = [(pd.isna(x) and pd.isna(v)) or (not pd.isna(x) and x == v) for x in sel[k]]
            sel = sel.loc[np.array(same, dtype=bool)]
        return sel.iloc[0] if len(sel) else None


class _Memo:
    """A results store whose artifacts are read once per report (figures and tables share them)."""

    def __init__(self, db: ResultsStore) -> None:
        self._db = db
        self._artifacts: dict[str, dict[str, np.ndarray]] = {}

    def artifacts(
        self, config_hash: str, keys: Sequence[str] | None = None
    ) -> dict[str, np.ndarray]:
        if config_hash in self._artifacts:
            stored = self._artifacts[config_hash]
            return stored if keys is None else {k: stored[k] for k in keys if k in stored}
        if keys is not None:  # a few arrays: not worth keeping
            return self._db.artifacts(config_hash, keys)
        self._artifacts[config_hash] = self._db.artifacts(config_hash)
        return self._artifacts[config_hash]

    def __getattr__(self, name: str) -> Any:
        return getattr(self._db, name)


def compute_report(
    store: str | Path | ResultsStore,
    study: str | None = None,
    name: str | None = None,
    runs: Iterable[str] | None = None,
) -> StudyReport:
    """Read ``study`` from ``store`` and compute its tables, findings and figure data.

    ``runs`` (config hashes) keeps only those runs: the ones of the study's
    current configuration, when the store also holds runs of an earlier one.
    """
    keep = None if runs is None else set(runs)
    opened = store if isinstance(store, ResultsStore) else ResultsStore(store, create=False)
    db = cast(ResultsStore, _Memo(opened))
    try:
        study = _pick_study(db, study)
        # the version records are long and the same on every row: read once, apart
        results = db.results(study, hashes=keep, columns=[c for c in COLUMNS if c != "versions"])
        results.attrs["versions"] = db.versions(study)
        table = _runs(db, study)
        if keep is not None:
            table = table[table["config_hash"].isin(keep)].reset_index(drop=True)
        if table.empty:
            raise ValueError(f"{opened.path} holds no runs of study {study!r} to report")
        report = _compute(db, results, table, study, name or (
            f"{study}_reproduction" if study == "paper" else study
        ))  # fmt: skip
        everything = db.runs()
        failed = everything[(everything["study"] == study) & everything["spec"].map(
            lambda s: s.get("status") == "failed"
        )]  # fmt: skip
        if keep is not None:
            failed = failed[failed["config_hash"].isin(keep)]
        report.failures = [
            f"{s['estimator']['name']} on {s['plant']['name']}/{s['protocol']['name']}, "
            f"{s['excitation']}, SNR {s['snr_db']}, seed {s['seed']}: {s.get('error', '')}"
            for s in failed["spec"]
        ]
        return report
    finally:
        if not isinstance(store, ResultsStore):
            opened.close()


def _tests(runs: pd.DataFrame) -> list[dict[str, Any]]:
    """The study's test conditions, in the configured order (the first is the seed's)."""
    tests = runs.iloc[0]["spec"].get("tests") or [{"name": "as-trained"}]
    return [dict(t) for t in tests]


def _home_test(runs: pd.DataFrame, protocol: str, tests: list[dict[str, Any]]) -> str | None:
    """The test condition in the input relation ``protocol`` trained in (None: none)."""
    spec = runs[runs["protocol"] == protocol]["spec"].iloc[0]
    p = spec["protocol"]
    if not p["train"]:
        return None
    data = DatasetConfig(**spec["data"])
    mode = p["settings"].get("mode") or spec["excitation"]
    delay = p["settings"].get("delay", data.delay)
    for t in tests:
        if t.get("input"):
            continue
        t_mode = t.get("mode") or spec["excitation"]
        t_delay = t["delay"] if t.get("delay") is not None else data.delay
        if t_mode == mode and (mode != "delayed" or float(t_delay) == float(delay)):
            return str(t["name"])
    return None


def _test_label(t: dict[str, Any]) -> str:
    if t.get("input"):
        return f"a held-out designed input ({t['input']})"
    mode = t.get("mode") or "in the study's excitation mode"
    delay = f", table 2 delayed {t['delay']:g} s" if t.get("delay") is not None else ""
    return f"the waves' test halves, {mode}{delay}"


def _slug(text: str) -> str:
    """A file-name part from a configured name: safe characters only, else a digest."""
    safe = "".join(c if c.isalnum() or c in "-_" else "-" for c in str(text))
    if safe != str(text):
        safe = f"{safe[:24]}-{data_key('name', text)[:8]}"
    return safe


def _compute(
    db: ResultsStore, results: pd.DataFrame, runs: pd.DataFrame, study: str, name: str
) -> StudyReport:
    tests = _tests(runs)
    test_names = [t["name"] for t in tests]
    primary = test_names[0]
    cmp = comparison_table(results, target="clean")
    main_rows = cmp[cmp["test"] == primary]
    varying = [k for k in ("excitation", "snr_db", "seed") if cmp[k].nunique(dropna=False) > 1]
    shown = main_rows.drop(
        columns=[k for k in ("excitation", "snr_db", "seed") if k not in varying] + ["target"]
    )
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
    references = list(dict.fromkeys(runs[runs["is_reference"]]["estimator"]))
    ident = next(iter(runs[runs["is_identity"]]["estimator"]), None)
    everyone = [*estimators, *references]

    med = cond.medians(results)
    med_one = cond.medians(results, mode="one-step")
    corr = cond.medians(results, metric="correlation")
    flags = {
        (r["plant"], r["protocol"], cond.noise_label(r["snr_db"]), r["estimator"]):
            cond.flags_of(r["warnings"])
        for _, r in runs.iterrows()
    }  # fmt: skip
    tables: dict[str, pd.DataFrame] = {}
    tables["best"] = cond.best_table(med, estimators, test_names, baseline=ident)
    home = {p: _home_test(runs, p, tests) for p in protocols}
    tables["relation"] = cond.relation_table(med, everyone, test_names, flags, home=home)
    tables["noise"] = cond.noise_table(med, everyone, primary)
    tables["orders"] = cond.orders_table(runs, estimators)
    truths, freq_entries = _frequency_entries(db, runs, estimators, flags, ident)
    if truths:
        outputs, inputs = _channel_names(db, runs)
        tables["frequency"] = cond.frequency_error_table(freq_entries, outputs, inputs)
        tables["plants"] = cond.plant_table(truths)
    criteria = {e: tags[e].error_criterion for e in estimators}
    dependent = {
        p: bool(
            (runs[(runs["protocol"] == p) & ~runs["is_reference"]]["warnings"]
             .map(lambda ws: "I" in cond.flags_of(ws))).mean() > 0.5
        )
        for p in protocols
    }  # fmt: skip
    statements = findings.best_per_condition(tables["best"], test_names)
    statements += findings.relation_loss(tables["relation"], estimators)
    trained_on = {
        p: (runs[runs["protocol"] == p]["spec"].iloc[0]["protocol"]["train"], dependent[p])
        for p in protocols
    }
    statements += findings.relation_cause(tables["relation"], estimators, trained_on)
    statements += findings.noise_degradation(tables["noise"], estimators, criteria)
    if "frequency" in tables:
        statements += findings.frequency_paths(
            tables["frequency"][tables["frequency"]["noise"] == "none"], estimators
        )
    statements += findings.classical_vs_nonlinear(med, linear, nonlinear, primary)
    if ident:
        statements += findings.identity_baseline(med, ident, corr, primary)
    statements += findings.one_step_gap(med, med_one, one_step, primary)

    report = StudyReport(
        study=study, name=name, results=results, runs=runs, comparison=cmp, shown=shown,
        main_plant=main_plant, main_protocol=main_protocol, dt=0.0, statements=statements,
    )  # fmt: skip
    report.tables = tables
    report.tests = tests
    finite = {
        e: float(np.nanmedian(main_rows[(main_rows["estimator"] == e)
                                        & (main_rows["plant"] == main_plant)
                                        & (main_rows["protocol"] == main_protocol)
                                        & main_rows["snr_db"].isna()]["sim RMSE dB rel"]))
        for e in linear
    }  # fmt: skip
    finite = {e: v for e, v in finite.items() if np.isfinite(v)}
    best_linear = [min(finite, key=lambda e: finite[e])] if finite else []
    featured = [e for e in [*nonlinear, *best_linear] if sel.run(e) is not None]
    ident_run = sel.run(ident) if ident else None
    ident_art = db.artifacts(ident_run["config_hash"]) if ident_run is not None else {}
    report.dt = _dt(db, runs, ident_art)
    base = runs.iloc[0]
    noise_free = results[results["snr_db"].isna()] if results["snr_db"].isna().any() else results
    for est in featured:
        report.seed_tables[est] = seed_table(
            noise_free[noise_free["excitation"] == base["excitation"]], est, main_plant,
            main_protocol, test=primary,
        )  # fmt: skip
    _figures(report, db, sel, ident_art, featured, estimators, colors)
    _bode_figures(report, db, runs, estimators, colors, truths)
    return report


def _channel_names(db: ResultsStore, runs: pd.DataFrame) -> tuple[list[str], list[str]]:
    ident = runs[runs["is_identity"]]
    stored = db.artifacts(ident.iloc[0]["config_hash"]) if len(ident) else {}
    inputs = [str(s) for s in stored.get(art.INPUT_NAMES, np.array(["u1", "u2"]))]
    outputs = [str(s) for s in stored.get(art.OUTPUT_NAMES, np.array(["y1", "y2"]))]
    return outputs, inputs


def _band(runs: pd.DataFrame, dt: float) -> tuple[float, float]:
    data = DatasetConfig(**runs.iloc[0]["spec"]["data"])
    return (data.highpass_hz or 0.0, data.lowpass or 0.5 / dt)


def _frequency_entries(
    db: ResultsStore,
    runs: pd.DataFrame,
    estimators: list[str],
    flags: dict[tuple[str, str, str, str], str],
    ident: str | None,
) -> tuple[dict[str, tuple[np.ndarray, np.ndarray, str]], list[Any]]:
    """Each plant's true response, and each run's per-path error against it."""
    truths: dict[str, tuple[np.ndarray, np.ndarray, str]] = {}
    for _, r in runs[runs["is_reference"] & ~runs["is_identity"]].iterrows():
        if r["plant"] in truths:
            continue
        response = art.read_frequency_response(
            db.artifacts(r["config_hash"], (art.FREQS, art.G_REAL, art.G_IMAG))
        )
        if response is not None:
            truths[r["plant"]] = (response[0], response[1], str(r["estimator"]))
    entries = []
    frf = (art.FREQS, art.G_REAL, art.G_IMAG)
    band = _band(runs, _dt(db, runs, {}))
    for _, r in runs.iterrows():
        if r["plant"] not in truths:
            continue
        freqs, true, _ = truths[r["plant"]]
        if r["is_identity"]:
            G = np.broadcast_to(np.eye(true.shape[1], true.shape[2]), true.shape)
        elif r["is_reference"]:
            G = true  # the reference the errors are measured against: -inf on every path
        else:
            response = art.read_frequency_response(db.artifacts(r["config_hash"], frf))
            if response is None:
                continue
            G = response[1]
        noise = cond.noise_label(r["snr_db"])
        err = cond.frequency_error(freqs, G, true, band)
        entries.append(
            (
                r["plant"],
                r["protocol"],
                noise,
                r["estimator"],
                err,
                flags.get((r["plant"], r["protocol"], noise, r["estimator"]), ""),
            )
        )
    references = [str(e) for e in runs[runs["is_reference"]]["estimator"].unique() if e != ident]
    order = {e: i for i, e in enumerate([*estimators, ident, *references])}
    entries.sort(key=lambda x: (x[2] != "none", order.get(x[3], 99)))
    return truths, entries


def _bode_figures(
    report: StudyReport,
    db: ResultsStore,
    runs: pd.DataFrame,
    estimators: list[str],
    colors: dict[str, str],
    truths: dict[str, tuple[np.ndarray, np.ndarray, str]],
) -> None:
    """One all-paths Bode figure per (plant, protocol), noise-free training."""
    outputs, inputs = _channel_names(db, runs)
    band = _band(runs, report.dt)
    quiet = runs[runs["snr_db"].isna()] if runs["snr_db"].isna().any() else runs
    for (plant, protocol), g in quiet.groupby(["plant", "protocol"], sort=False):
        if plant not in truths:
            continue
        freqs, true, ref = truths[plant]
        models: dict[str, np.ndarray] = {}
        measured = None
        for _, r in g.iterrows():
            if r["is_identity"]:
                measured = art.read_measured_frequency_response(db.artifacts(r["config_hash"]))
            elif not r["is_reference"] and r["estimator"] in estimators:
                frf = (art.FREQS, art.G_REAL, art.G_IMAG)
                response = art.read_frequency_response(db.artifacts(r["config_hash"], frf))
                if response is not None:
                    models[str(r["estimator"])] = response[1]
        if not models:
            continue
        title = f"{plant} plant, {protocol} protocol, no noise: models vs the {ref}"
        key = f"bode_{_slug(plant)}_{_slug(protocol)}"
        report.figures[key] = FigureSpec(
            functools.partial(
                figures.bode_plot, freqs, true, models, inputs, outputs, band=band, title=title,
                colors=colors, measured=measured,
            ),
            data_key("bode-all-2", true, models, band, title, measured),
            tuple(models),
        )  # fmt: skip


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
    histories: dict[str, tuple[np.ndarray, np.ndarray, list[str]]] = {}
    for est in estimators:
        r = sel.run(est)
        if r is None:
            continue
        stored = db.artifacts(r["config_hash"])
        if art.THETA_HISTORY in stored:
            histories[est] = (
                stored[art.TIME_HISTORY],
                stored[art.THETA_HISTORY],
                [str(s) for s in stored[art.REGRESSOR_NAMES]],
            )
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
    runs: Iterable[str] | None = None,
    figure_format: str = "png",
) -> list[Path]:
    """Write the report of ``study`` from ``store`` under ``out``; return the paths written.

    ``runs``: as for :func:`compute_report`. ``figure_format``: ``png`` (the
    default; a figure drawn from unchanged data is not redrawn), ``svg`` or
    ``pdf`` (vector figures for a paper, drawn every time).
    """
    from sysid import plot

    if figure_format not in plot.FORMATS:
        raise ValueError(
            f"figure_format must be one of {list(plot.FORMATS)}; got {figure_format!r}"
        )
    report = compute_report(store, study, name, runs)
    from sysid.waves.sources import check_name

    check_name(report.name, "report name (the study's name)")  # it becomes file names under out
    out = Path(out)
    paths: list[Path] = []
    tidy = out / f"{report.name}_results.csv.gz"
    key = data_key("tidy", sorted(report.runs["config_hash"]), len(report.results), __version__)
    if _gzip_key(tidy) != key:  # a rerun from the same store rewrites nothing
        atomic_write_bytes(tidy, _gzip_csv(report.results, key))
    paths.append(tidy)
    if "frequency" in report.tables:
        freq = out / f"{report.name}_frequency_errors.csv"
        atomic_write_text(freq, report.tables["frequency"].to_csv(index=False))
        paths.append(freq)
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
    fig_paths = {}
    for key, spec in report.figures.items():
        stem = f"{report.name}_{_file(key)}"
        if "/" in stem or "\\" in stem or ".." in stem or "\0" in stem:
            raise ValueError(f"figure name {stem!r} (from names in the store) is not a file name")
        path = out / "figures" / f"{stem}.{figure_format}"
        if figure_format == "png":
            fig_paths[key] = save_cached(spec.draw, path, spec.key)
        else:
            fig_paths[key] = plot.save(spec.draw(), path)
    paths += list(fig_paths.values())
    page = out / f"{report.name}.md"
    atomic_write_text(page, _page(report, fig_paths, out))
    paths.append(page)
    return paths


#: Columns the tidy CSV leaves out: the same in every row (the page states them).
CONSTANT_COLUMNS = ("study", "versions")


def _gzip_csv(df: pd.DataFrame, key: str) -> bytes:
    """The tidy CSV without :data:`CONSTANT_COLUMNS`, gzip-compressed with a fixed timestamp.

    ``key`` (a digest of the runs it holds) goes in the gzip header's file name.
    """
    import gzip
    import io

    keep = [c for c in df.columns if c not in CONSTANT_COLUMNS or df[c].nunique(dropna=False) > 1]
    buf = io.BytesIO()
    with gzip.GzipFile(filename=key, mode="wb", fileobj=buf, mtime=0, compresslevel=6) as gz:
        gz.write(df[keep].to_csv(index=False).encode())
    return buf.getvalue()


def _gzip_key(path: Path) -> str | None:
    """The file name stored in a gzip file's header (RFC 1952), or None."""
    try:
        with open(path, "rb") as fh:
            head = fh.read(512)
    except OSError:
        return None
    if len(head) < 10 or head[:2] != b"\x1f\x8b" or not head[3] & 0x08:
        return None
    end = head.find(b"\x00", 10)
    return head[10:end].decode("latin-1") if end > 10 else None


def _file(key: str) -> str:
    """The figure file's suffix: ``overlay_kobe`` → ``kobe_overlay``."""
    kind, _, wave = key.partition("_")
    return f"{wave}_{kind}" if kind in ("overlay", "spectrum") else key


def _numbers(df: pd.DataFrame) -> str:
    """A table with its numbers (dB) to one decimal (inf, -inf and NaN written as such)."""
    shown = df.copy()
    for c in shown.columns:
        if shown[c].dtype.kind == "f":
            shown[c] = shown[c].map(lambda v: "NaN" if pd.isna(v) else f"{v:.1f}")
    return markdown.table(shown, index=False)


def _versions_text(results: pd.DataFrame) -> str:
    """The package versions the runs recorded (each distinct set once)."""
    found = results.attrs.get("versions") or []
    return "; ".join(f"`{v}`" for v in found) if found else "not recorded"


def _plant_lines(runs: pd.DataFrame) -> list[str]:
    lines = []
    for plant, g in runs.groupby("plant", sort=False):
        p = g.iloc[0]["spec"]["plant"]
        options = ", ".join(f"{k} = {v}" for k, v in p.get("overrides", {}).items())
        lines.append(f"* `{plant}`: kind `{p['kind']}`" + (f" ({options})" if options else ""))
    return lines


def _page(report: StudyReport, fig_paths: dict[str, Path], out: Path) -> str:
    runs, name, study = report.runs, report.name, report.study
    tables, tests = report.tables, report.tests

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
            mode = p["settings"].get("mode")
            relation = f"in mode `{mode}`" if mode else "in the study's excitation mode"
            levels = p["settings"].get("noise_levels")
            proto_lines.append(
                f"* protocol `{pname}`: trained on the first half of {wave_label(p['train'])}, "
                f"{relation}" + (f" (noise levels {levels} only)" if levels else "")
            )
        else:
            settings = ", ".join(f"{k} = {v}" for k, v in p["settings"].items())
            proto_lines.append(
                f"* protocol `{pname}`: trained on a designed identification input "
                f"({p['input']}; {settings}), independent on every input"
            )
    test_lines = [f"* test `{t['name']}`: {_test_label(t)}" for t in tests]
    warn = sorted({w for ws in runs["warnings"] for w in ws})
    fit_times = runs.groupby("estimator", sort=False)["fit_seconds"].median()
    compile_s = float(sum(spec.get("compile_seconds", 0.0) or 0.0 for spec in runs["spec"]))
    noise = ", ".join(dict.fromkeys(cond.noise_label(s) for s in runs["snr_db"]))
    primary = tests[0]["name"] if tests else "test"
    flag_text = "; ".join(f"**{k}** {v}" for k, v in cond.FLAG_WORDS.items())
    lines = [
        f"# Study `{study}`: every estimator on the same dual-table datasets",
        "",
        f"Generated by `sysid report` / `sysid reproduce` (shaketable-sysid {__version__}) from "
        f"the results store; the tidy results are in [`{name}_results.csv.gz`]"
        f"({name}_results.csv.gz) (every wave, table, test, target, mode and metric). "
        f"Versions: {_versions_text(report.results)}.",
        "",
        "## Set-up",
        "",
        f"* waves: {', '.join(wave_label(w) for w in spec['waves'])} — the seed's Wenchuan and "
        "Taft records are not obtainable here; the stand-ins are named as such in every table;",
        f"* sampling: dt = {report.dt:g} s, {data.duration:g} s per wave, split at {data.split} "
        "(the seed's sampling statements contradict each other; these are the settings used);",
        "* excitation mode of the wave data: "
        f"{', '.join(dict.fromkeys(map(str, runs['excitation'])))} "
        f"(delay {data.delay:g} s); noise levels: {noise} (white, per output channel, at that SNR "
        "on the part scored); seeds: "
        f"{', '.join(map(str, dict.fromkeys(runs['seed'])))};",
        *_plant_lines(runs),
        *proto_lines,
        *test_lines,
        f"* estimators: {', '.join(f'`{e}`' for e in estimators)}; references: {ref_text}.",
        "",
        "A **training condition** is plant × protocol × noise level: every model is trained once "
        "per training condition and scored on every test condition. Unless a table says "
        "otherwise a number is the median over the waves and the two tables of the **free-run "
        "simulation** RMSE in dB relative to the signal, 20·log10(rms(e)/rms(y)), against the "
        "**clean** (noise-free) outputs, after the initial window. One-step prediction is "
        "reported only where named. Flags next to the numbers: the fit warned of "
        f"{flag_text}.",
        "",
    ]
    if "plants" in tables:
        lines += [
            "## The plants",
            "",
            "From each plant's reference frequency response as the data record it (sampled at "
            "dt, with the hold and the anti-alias filter): the range of |G11| and |G22| over "
            "0.2-10 Hz, their phase at 10 Hz, and the largest cross path in the band.",
            "",
            _numbers(tables["plants"]),
            "",
        ]
    lines += ["## What the numbers show", ""]
    lines += [f"* {s}" for s in report.statements]
    lines += [
        "",
        f"(Rules: a model *loses off its relation* when it is more than {cond.LOSS_DB:g} dB worse "
        f"there; a loss of at most {findings.SMALL_LOSS_DB:g} dB *holds*; a path is identified "
        f"within {findings.PATH_DB:g} dB. Each sentence is computed from the tables below.)",
        "",
        "## Best estimator per training and test condition",
        "",
        "The estimator with the lowest median simulation error against the clean outputs, and "
        "that error (dB rel).",
        "",
        markdown.table(tables["best"], index=False),
        "",
        "## Off the training input relation",
        "",
        "No noise. A column per test condition; **loss dB** = the worst test condition minus "
        "the one in the input relation the model was trained in (for a designed training "
        "input, which has no relation to the waves: minus its best).",
        "",
        _numbers(tables["relation"]),
        "",
        "## With sensor noise",
        "",
        f"Test `{primary}`. *measured*: against the noisy outputs (cannot go below -SNR); "
        "*clean*: against the noise-free outputs (the model's own error).",
        "",
        _numbers(tables["noise"]),
        "",
    ]
    if "frequency" in tables:
        freq = tables["frequency"]
        lines += [
            "## The 2x2 plant in the frequency domain",
            "",
            "Per path, 20·log10(rms|Ĝij − Gij| / rms|Gij|) over the band the waves occupy "
            f"({_band(runs, report.dt)[0]:g}-{_band(runs, report.dt)[1]:g} Hz), against the "
            "plant's reference (true or linearised) response; 0 dB: an error as large as the path "
            "itself. Noise-free training; every noise level is in "
            f"[`{name}_frequency_errors.csv`]({name}_frequency_errors.csv).",
            "",
            _numbers(freq[freq["noise"] == "none"].drop(columns="noise")),
            "",
        ]
    lines += [
        "## Orders chosen",
        "",
        "Chosen on the last quarter of each training set by the validation simulation error "
        "(the smallest order within 0.5 dB of the best); N4SID's `order` is its state dimension.",
        "",
        markdown.table(tables["orders"], index=False),
        "",
        "Median fit time per run: "
        + ", ".join(f"{e} {t:.3g} s" for e, t in fit_times.items())
        + f". No fit time includes compilation: compiled (numba) kernels were compiled or loaded "
        f"from their cache before the first timed fit of each process, {compile_s:.3g} s in all "
        "(stored per run as `compile_seconds`).",
        "",
        "## The seed's Supplementary Table 2, side by side",
        "",
        f"{report.main_plant} plant, {report.main_protocol} protocol, no noise, test "
        f"`{primary}`, free-run simulation against the measured outputs. The seed does not define "
        "its RMSE in dB; its numbers compare most closely with the absolute form. **Caveat:** in "
        "the seed's protocol table 2's reference is table 1's delayed copy, in training and in "
        "test alike: such data cannot separate the two transfer paths, and these numbers hold "
        "only for inputs with that one relation (see *Off the training input relation*).",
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
        "## Per wave and table",
        "",
        f"Test `{primary}` against the clean outputs, every training condition, one-step and "
        f"simulation side by side: [CSV]({name}_table.csv), [Markdown]({name}_table.md), "
        f"[LaTeX]({name}_table.tex).",
        "",
    ]
    if report.failures:
        lines += ["## Failed runs", "", "These runs raised; they have no numbers above "
                  "(`sysid study run --retry-failed` runs them again):", ""]  # fmt: skip
        lines += [f"* {f}" for f in report.failures]
        lines.append("")
    if warn:
        lines += ["## Warnings raised during the runs", ""]
        lines += [f"* {w}" for w in warn[:60]]
        if len(warn) > 60:
            lines.append(f"* ... and {len(warn) - 60} more (in the results store)")
        lines.append("")
    lines += ["## Figures", ""]
    for key, p in fig_paths.items():
        title = key.replace("_", " ")
        for w in PAPER_WAVES:
            title = title.replace(w, wave_label(w))
        lines += [f"![{title}]({rel(p)})", ""]
    return "\n".join(lines)
