"""Computing the report of a study from its results store: tables, findings, figure data.

:func:`compute_report` reads the runs of one study (typed:
:class:`~sysid.study.results.StoredRun`) and their tidy results, and computes
what the report shows into a :class:`~sysid.report.model.StudyReport`: the
tables over training and test conditions (:mod:`sysid.report.conditions`),
the sentences that say what they show (:mod:`sysid.report.findings`) and the
data of every figure (:mod:`sysid.report.figure_plan`).

The report knows no estimator, plant or wave by name. It reads the tags each
run stored (:mod:`sysid.tags`) and its artifacts (:mod:`sysid.artifacts`):
*classical* estimators are those tagged ``linear``, one-step prediction is
compared for those that use measured outputs, and the reference of a plant
is the one its run marks ``exact``.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from sysid import artifacts as art
from sysid.report import conditions as cond
from sysid.report import effort, figure_plan, findings
from sysid.report.model import ReportTables, StudyReport
from sysid.report.tables import comparison_table
from sysid.study.plan import ReferenceSpec, RunSpec
from sysid.study.results import StoredRun
from sysid.study.store import COLUMNS, ResultsStore
from sysid.waves.paper import wave_label

__all__ = ["ArtifactReader", "compute_report", "runs_frame"]


class ArtifactReader:
    """The artifacts of a store's runs, each run's read once per report (figures share them)."""

    def __init__(self, db: ResultsStore) -> None:
        self._db = db
        self._kept: dict[str, dict[str, np.ndarray]] = {}

    def __call__(
        self, config_hash: str, keys: Sequence[str] | None = None
    ) -> dict[str, np.ndarray]:
        """The arrays of run ``config_hash`` (only ``keys``, when given)."""
        if config_hash in self._kept:
            stored = self._kept[config_hash]
            return stored if keys is None else {k: stored[k] for k in keys if k in stored}
        if keys is not None:  # a few arrays: not worth keeping
            return self._db.artifacts(config_hash, keys)
        self._kept[config_hash] = self._db.artifacts(config_hash)
        return self._kept[config_hash]


def runs_frame(stored: Sequence[StoredRun]) -> pd.DataFrame:
    """One row per run, in the study's order: condition, model, flags, tags, orders, the run."""
    rows = []
    for r in stored:
        spec = r.spec
        rows.append({
            "config_hash": r.config_hash, "plant": spec.plant.name,
            "protocol": spec.protocol.name, "estimator": spec.name,
            "excitation": spec.excitation, "snr_db": spec.snr_db, "seed": spec.seed,
            "is_reference": spec.is_reference, "is_identity": spec.is_identity,
            "exact": isinstance(spec.model, ReferenceSpec) and spec.model.exact,
            "tags": r.record.tags, "orders": r.record.orders, "position": r.record.position,
            "fit_seconds": r.fit_seconds, "warnings": list(r.warnings),
            "flags": cond.flags_of(r.warnings), "run": r,
        })  # fmt: skip
    frame = pd.DataFrame(rows)
    # the run that stored the measured data: the identity, else (a plant without one) the reference
    with_identity = set(frame[frame["is_identity"]]["plant"])
    frame["keeps_data"] = frame["is_identity"] | (
        frame["is_reference"] & ~frame["plant"].isin(with_identity)
    )
    return frame.sort_values("position", kind="mergesort").reset_index(drop=True)


def _pick_study(db: ResultsStore, study: str | None) -> str:
    studies = db.studies()
    if study is None:
        if len(studies) != 1:
            raise ValueError(f"{db.path} holds studies {studies}; name one with study=")
        return studies[0]
    if study not in studies:
        raise ValueError(f"{db.path} holds no study {study!r}; studies: {studies}")
    return study


def compute_report(
    store: str | Path | ResultsStore,
    study: str | None = None,
    name: str | None = None,
    runs: Iterable[str] | None = None,
) -> StudyReport:
    """Read ``study`` from ``store`` and compute its tables, findings and figure data.

    ``name`` is the report's (default: the study's); ``runs`` (config hashes)
    keeps only those runs: the ones of the study's current configuration,
    when the store also holds runs of an earlier one.
    """
    keep = None if runs is None else set(runs)
    db = store if isinstance(store, ResultsStore) else ResultsStore(store, create=False)
    try:
        study = _pick_study(db, study)
        every = db.runs(study)
        stored = [r for r in every if keep is None or r.config_hash in keep]
        if keep is not None and len(stored) < len(keep):
            raise ValueError(
                f"{db.path} holds {len(stored)} of the {len(keep)} runs asked for of study "
                f"{study!r}: run the study (`sysid study run`) before reporting it"
            )
        ok = [r for r in stored if not r.failed]
        if not ok:
            raise ValueError(f"{db.path} holds no runs of study {study!r} to report")
        _refuse_two_configurations(ok, str(db.path))
        # the version records are long and the same on every row: read once, apart
        results = db.results(study, hashes=keep, columns=[c for c in COLUMNS if c != "versions"])
        results.attrs["versions"] = db.versions(study)
        report = _compute(ArtifactReader(db), results, runs_frame(ok), study, name or study)
        report.failures = [f"{r.spec.label}: {r.record.error or ''}" for r in stored if r.failed]
        return report
    finally:
        if not isinstance(store, ResultsStore):
            db.close()


def _refuse_two_configurations(runs: Sequence[StoredRun], where: str) -> None:
    """Raise when two runs are the same model on the same training condition (two configs)."""
    seen: dict[str, str] = {}
    for r in runs:
        label = r.spec.label
        if label in seen and seen[label] != r.config_hash:
            raise ValueError(
                f"{where} holds two runs of {label} (config hashes {seen[label]} and "
                f"{r.config_hash}): the study was run again after its configuration changed; "
                "report the current one with `sysid report --config FILE` (runs= in Python)"
            )
        seen[label] = r.config_hash


def _home_test(spec: RunSpec) -> str | None:
    """The test condition in the input relation the run's protocol trained in (None: none)."""
    p = spec.protocol
    if p.train is None:
        return None
    mode = p.mode or spec.excitation
    delay = p.delay if p.delay is not None else spec.data.delay
    for t in spec.tests:
        if t.design is not None:
            continue
        t_mode = t.mode or spec.excitation
        t_delay = t.delay if t.delay is not None else spec.data.delay
        if t_mode == mode and (mode != "delayed" or float(t_delay) == float(delay)):
            return t.name
    return None


def _first_spec(runs: pd.DataFrame, protocol: str) -> RunSpec:
    spec: RunSpec = runs[runs["protocol"] == protocol]["run"].iloc[0].spec
    return spec


class _Roles:
    """Who is who in the report: estimators by their tags, the references, the identity."""

    def __init__(self, runs: pd.DataFrame) -> None:
        learned = runs[~runs["is_reference"]].drop_duplicates("estimator")
        self.estimators = list(learned["estimator"])
        self.tags = dict(zip(learned["estimator"], learned["tags"], strict=True))
        self.linear = [e for e in self.estimators if self.tags[e].linear]
        self.nonlinear = [e for e in self.estimators if not self.tags[e].linear]
        self.one_step = [e for e in self.linear if self.tags[e].uses_measured_outputs]
        self.references = list(dict.fromkeys(runs[runs["is_reference"]]["estimator"]))
        self.identity = next(iter(runs[runs["is_identity"]]["estimator"]), None)
        self.everyone = [*self.estimators, *self.references]
        self.criteria = {e: self.tags[e].error_criterion for e in self.estimators}


def _tables(
    read: ArtifactReader,
    results: pd.DataFrame,
    runs: pd.DataFrame,
    roles: _Roles,
    steps: dict[str, list[int]],
) -> tuple[ReportTables, dict[str, tuple[np.ndarray, np.ndarray, str]]]:
    """The tables over conditions, and each plant's true frequency response.

    ``steps``: the optimizer steps of every fit of each estimator that trains by epochs.
    """
    tests = [t.name for t in runs["run"].iloc[0].spec.tests]
    med = cond.medians(results)
    flags = {
        (r["plant"], r["protocol"], cond.noise_label(r["snr_db"]), r["estimator"]): r["flags"]
        for _, r in runs.iterrows()
    }  # fmt: skip
    protocols = list(dict.fromkeys(runs["protocol"]))
    home = {p: _home_test(_first_spec(runs, p)) for p in protocols}
    truths, entries = figure_plan.frequency_entries(
        read, runs, roles.estimators, flags, roles.identity
    )
    frequency = plants = None
    if truths:
        outputs, inputs = figure_plan.channel_names(read, runs)
        frequency = cond.frequency_error_table(entries, outputs, inputs)
        plants = cond.plant_table(truths)
    quiet = cond.noise_label(cond.quietest(list(runs["snr_db"])))
    tables = ReportTables(
        best=cond.best_table(med, roles.estimators, tests, baseline=roles.identity),
        relation=cond.relation_table(med, roles.everyone, tests, flags, noise=quiet, home=home),
        noise=cond.noise_table(med, roles.everyone, tests[0], flags),
        orders=effort.orders_table(runs, roles.estimators),
        frequency=frequency,
        plants=plants,
        budget=effort.budget_table(runs, roles.estimators, steps),
    )
    return tables, truths


def _statements(
    results: pd.DataFrame, runs: pd.DataFrame, tables: ReportTables, roles: _Roles
) -> list[str]:
    """Every sentence of "What the numbers show", each from its rule (:mod:`findings`)."""
    tests = [t.name for t in runs["run"].iloc[0].spec.tests]
    primary = tests[0]
    med = cond.medians(results)
    med_one = cond.medians(results, mode="one-step")
    corr = cond.medians(results, metric="correlation")
    protocols = list(dict.fromkeys(runs["protocol"]))
    learned = runs[~runs["is_reference"]]
    dependent = {
        p: bool((learned[learned["protocol"] == p]["flags"].map(lambda f: "I" in f)).mean() > 0.5)
        for p in protocols
    }
    trained_on = {p: (_first_spec(runs, p).protocol.train, dependent[p]) for p in protocols}
    quiet = cond.noise_label(cond.quietest(list(runs["snr_db"])))
    out = findings.best_per_condition(tables.best, tests, noise=quiet)
    out += findings.relation_loss(tables.relation, roles.estimators)
    out += findings.relation_cause(tables.relation, roles.estimators, trained_on)
    out += findings.noise_degradation(tables.noise, roles.estimators, roles.criteria)
    if tables.frequency is not None:
        at_quiet = tables.frequency[tables.frequency["noise"] == quiet]
        out += findings.frequency_paths(at_quiet, roles.estimators)
    out += findings.classical_vs_nonlinear(med, roles.linear, roles.nonlinear, primary)
    if roles.identity:
        out += findings.identity_baseline(med, roles.identity, corr, primary)
    out += findings.one_step_gap(med, med_one, roles.one_step, primary)
    if tables.budget is not None:
        out += findings.grid_tops(tables.budget)
    return out


def _main_setup(runs: pd.DataFrame) -> tuple[str, str]:
    """The plant and protocol of the per-wave figures: the first exact plant and wave protocol."""
    plants = list(dict.fromkeys(runs["plant"]))
    exact = list(dict.fromkeys(runs[runs["exact"]]["plant"]))
    protocols = list(dict.fromkeys(runs["protocol"]))
    wave_protocol = next(
        (p for p in protocols if _first_spec(runs, p).protocol.train), protocols[0]
    )
    return (exact[0] if exact else plants[0]), wave_protocol


def _featured(
    comparison: pd.DataFrame, roles: _Roles, selection: figure_plan.Selection, test: str
) -> list[str]:
    """The best linear estimator of the main set-up at its noise level, and every nonlinear one."""
    main = comparison[
        (comparison["test"] == test) & (comparison["plant"] == selection.plant)
        & (comparison["protocol"] == selection.protocol)
        & cond.same_noise(comparison["snr_db"], selection.snr)
    ]  # fmt: skip
    finite = {}
    for e in roles.linear:
        with np.errstate(all="ignore"):
            value = float(np.nanmedian(main[main["estimator"] == e]["sim RMSE dB rel"]))
        if np.isfinite(value):
            finite[e] = value
    best = [min(finite, key=lambda e: finite[e])] if finite else []
    return [*roles.nonlinear, *best]


#: The seed's LSTM training budget (iterations), quoted beside every trained estimator's.
SEED_ITERATIONS = 20_000


def _optimizer_steps(
    read: ArtifactReader, runs: pd.DataFrame, roles: _Roles
) -> dict[str, list[int]]:
    """Per estimator that trains by epochs: the optimizer steps of each of its fits (stored)."""
    steps: dict[str, list[int]] = {}
    for e in roles.estimators:
        if not roles.tags[e].training_curve:
            continue
        for h in runs[runs["estimator"] == e]["config_hash"]:
            stored = read(h).get(art.TRAIN_STEPS)
            if stored is not None and len(stored):
                steps.setdefault(e, []).append(int(stored[-1]))
    return steps


def _training_budgets(runs: pd.DataFrame, steps: dict[str, list[int]]) -> tuple[str, ...]:
    """Each trained estimator's optimizer steps per fit and how many fits did not converge.

    A fit that did not converge by its estimator's own rule raised a
    ConvergenceWarning (the run's flag C, its text in the warnings list).
    """
    lines = []
    for e, fits in steps.items():
        mine = runs[runs["estimator"] == e]
        n = len(mine)
        late = sum(any(w.startswith("ConvergenceWarning") for w in ws) for ws in mine["warnings"])
        verdict = (
            "every fit converged by the estimator's own rule"
            if late == 0
            else f"{late} of {n} fits did not converge by the estimator's own rule (flag C; "
            "the table below says which and by how much)"
        )
        lines.append(
            f"`{e}` training budget: a median of {int(np.median(fits)):,} optimizer steps per "
            f"fit ({min(fits):,} to {max(fits):,} over {len(fits)} fits; the seed trained its "
            f"LSTM for {SEED_ITERATIONS:,} iterations); {verdict}."
        )
    return tuple(lines)


def _gain_text(gain_db: float) -> str:
    """A convergence gain to two decimals; a dash where the record could not judge (NaN)."""
    return "—" if np.isnan(gain_db) else f"{gain_db:.2f}"


def _training_table(read: ArtifactReader, runs: pd.DataFrame, roles: _Roles) -> pd.DataFrame | None:
    """Per training condition and trained estimator: its budget and its convergence record.

    ``last doubling (dB)`` is what the second half of the epochs gained, the
    estimator's own measure of what doubling the budget again would gain; its
    rule (the estimator's ``convergence_``) gives ``converged``; a dash where
    the record could not judge (too few epochs, or an early stop, which
    converges by the rule). None when no run kept a record.
    """
    rows = []
    for e in roles.estimators:
        if not roles.tags[e].training_curve:
            continue
        for _, run in runs[runs["estimator"] == e].iterrows():
            stored = read(run["config_hash"])
            if art.TRAIN_GAIN_DB not in stored or art.TRAIN_STEPS not in stored:
                continue
            rows.append(
                {
                    "plant": run["plant"],
                    "protocol": run["protocol"],
                    "noise": cond.noise_label(run["snr_db"]),
                    "estimator": e,
                    "Adam steps": int(stored[art.TRAIN_STEPS][-1]),
                    "last doubling (dB)": _gain_text(float(stored[art.TRAIN_GAIN_DB][0])),
                    "converged": "yes" if int(stored[art.TRAIN_CONVERGED][0]) else "no",
                }
            )
    return pd.DataFrame(rows) if rows else None


def _compute(
    read: ArtifactReader, results: pd.DataFrame, runs: pd.DataFrame, study: str, name: str
) -> StudyReport:
    first: RunSpec = runs["run"].iloc[0].spec
    tests = first.tests
    roles = _Roles(runs)
    cmp = comparison_table(results, target="clean", waves=first.waves)
    varying = [k for k in ("excitation", "snr_db", "seed") if cmp[k].nunique(dropna=False) > 1]
    shown = cmp[cmp["test"] == tests[0].name].drop(
        columns=[k for k in ("excitation", "snr_db", "seed") if k not in varying] + ["target"]
    )
    shown.insert(shown.columns.get_loc("wave") + 1, "wave name", shown["wave"].map(wave_label))
    steps = _optimizer_steps(read, runs, roles)  # read once: the budget table and the set-up
    tables, truths = _tables(read, results, runs, roles, steps)
    plant, protocol = _main_setup(runs)
    selection = figure_plan.Selection(runs, plant, protocol)
    featured = [
        e for e in _featured(cmp, roles, selection, tests[0].name) if selection.run(e) is not None
    ]
    report = StudyReport(
        study=study, name=name, results=results, runs=runs, comparison=cmp, shown=shown,
        tables=tables, tests=tests, waves=first.waves, main_plant=plant, main_protocol=protocol,
        main_excitation=first.excitation, main_snr=selection.snr,
        dt=figure_plan.sample_interval(read, runs, selection),
        featured=tuple(featured), statements=_statements(results, runs, tables, roles),
        units=figure_plan.output_units(read, runs), budgets=_training_budgets(runs, steps),
        training=_training_table(read, runs, roles),
    )  # fmt: skip
    colors = figure_plan.colors(roles.estimators, roles.references)
    report.figures.update(figure_plan.figures_of(report, read, selection, roles.estimators, colors))
    report.figures.update(figure_plan.bode_figures(report, read, roles.estimators, colors, truths))
    return report
