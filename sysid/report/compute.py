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

import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from sysid.distortion import NonlinearDistortion, estimate_distortion, record_multisines
from sysid.exceptions import PlantLimitError
from sysid.hankel import hankel_singular_values
from sysid.plant import Plant
from sysid.report import conditions as cond
from sysid.report import (
    effort,
    figure_plan,
    findings,
    headline,
    networks,
    ranking,
    replicating,
    scale,
    training,
)
from sysid.report import flags as report_flags
from sysid.report.holdings import holdings, no_fits, pick_study, refuse_two_configurations
from sysid.report.model import ReportTables, StudyReport
from sysid.report.plants import distortion_table, plant_table
from sysid.report.tables import comparison_table
from sysid.study.datasets import training_data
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
            "flags": report_flags.flags_of(r.warnings), "run": r,
        })  # fmt: skip
    frame = pd.DataFrame(rows)
    # the run that stored the measured data: the identity, else (a plant without one) the reference
    with_identity = set(frame[frame["is_identity"]]["plant"])
    frame["keeps_data"] = frame["is_identity"] | (
        frame["is_reference"] & ~frame["plant"].isin(with_identity)
    )
    return frame.sort_values("position", kind="mergesort").reset_index(drop=True)


def compute_report(
    store: str | Path | ResultsStore,
    study: str | None = None,
    name: str | None = None,
    runs: Iterable[str] | None = None,
    partial: bool = False,
) -> StudyReport:
    """Read ``study`` from ``store`` and compute its tables, findings and figure data.

    ``name`` is the report's (default: the study's); ``runs`` (config hashes)
    keeps only those runs: the ones of the study's current configuration,
    when the store also holds runs of an earlier one. A study the store holds
    only in part (runs missing or refused) raises
    :class:`~sysid.report.holdings.IncompleteStudyError` unless ``partial``
    (:func:`~sysid.report.holdings.holdings`; the report's ``holdings`` say it).
    """
    keep = None if runs is None else set(runs)
    db = (store if isinstance(store, ResultsStore)
          else ResultsStore(store, create=False, partial=partial))  # fmt: skip
    try:
        study = pick_study(db, study)
        plan = _latest_plan(db, study, partial) if keep is None else None
        scope = keep if plan is None else {h for h, _ in plan}
        every = db.runs(study)
        stored = [r for r in every if scope is None or r.config_hash in scope]
        earlier = len(every) - len(stored) if keep is None else 0
        held = holdings(db, study, keep, stored, partial, earlier)
        ok = [r for r in stored if not r.failed]
        if not any(not r.spec.is_reference for r in ok):
            raise ValueError(no_fits(db, study, stored))
        refuse_two_configurations(ok, str(db.path))
        # the version records are long and the same on every row: read once, apart
        results = db.results(study, hashes=scope, columns=[c for c in COLUMNS if c != "versions"])
        results = scale.canonical(results)  # the report's scale: exact, off scale, the digits
        results.attrs["versions"] = db.versions(study)
        report = _compute(ArtifactReader(db), results, runs_frame(ok), study, name or study)
        report.failures = [f"{r.spec.label}: {r.record.error or ''}" for r in stored if r.failed]
        report.holdings = held
        return report
    finally:
        if not isinstance(store, ResultsStore):
            db.close()


def _latest_plan(db: ResultsStore, study: str, partial: bool) -> list[tuple[str, str]] | None:
    """The study's latest plan (from the store alone, the report is of its runs); one that
    cannot be read stops the report unless ``partial`` (then every stored run is reported)."""
    try:
        return db.plan(study)
    except RuntimeError:
        if not partial:
            raise
        return None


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
        self.criteria = {  # each nonlinear model's criterion on its own (networks differ in
            # structure and budget: never pooled with the linear models or with each other)
            e: self.tags[e].error_criterion + ("" if self.tags[e].linear else f" ({e})")
            for e in self.estimators
        }


@dataclass(frozen=True)
class _Scores:
    """The test scores the tables and the findings share: medians with intervals, observations."""

    med: pd.DataFrame
    obs: pd.DataFrame

    @classmethod
    def of(cls, results: pd.DataFrame) -> _Scores:
        return cls(cond.medians(results), cond.observations(results))


def _hankel_values(runs: pd.DataFrame) -> dict[str, np.ndarray]:
    """Each plant's Hankel singular values, from its reference's sampled frequency response.

    A plant without a linear reference, or one too lightly damped for the
    computation's samples, has none (its orders print as a dash).
    """
    out = {}
    for plant, g in runs.groupby("plant", sort=False):
        spec: RunSpec = g["run"].iloc[0].spec
        reference = spec.plant.build().reference_model()
        if reference is None:
            continue
        dt, linear = spec.data.dt, reference.plant
        if linear.true_frequency_response(np.zeros(1), dt) is None:
            continue

        def response(f: np.ndarray, linear: Plant = linear, dt: float = dt) -> np.ndarray:
            G = linear.true_frequency_response(f, dt)
            assert G is not None  # checked above
            return G

        try:
            out[str(plant)] = hankel_singular_values(response, dt)
        except ValueError:
            continue
    return out


#: Each plant's distortion measurement on its own outputs, and at each SNR of the study.
_Distortions = tuple[dict[str, NonlinearDistortion], dict[str, dict[float, NonlinearDistortion]]]


def _distortion(runs: pd.DataFrame) -> _Distortions:
    """Each plant's nonlinear distortion (:mod:`sysid.distortion`) at its training input's RMS.

    Measured on the plant's own outputs and, from the same simulations, with
    the study's white noise at each of its SNRs. The amplitude is the RMS of
    the training input of the plant's first wave protocol (its first run's otherwise).
    """
    clean, noisy = {}, {}
    snrs = sorted({float(s) for s in runs["snr_db"].dropna()})
    for plant, g in runs.groupby("plant", sort=False):
        specs = [r.spec for r in g["run"]]
        spec = next((s for s in specs if s.protocol.train), specs[0])
        u = training_data(spec).measured.u
        rms = np.sqrt(np.mean(u**2, axis=0))
        if not np.all(rms > 0):
            continue  # an input that is zero in training: no amplitude to measure at
        try:
            record = record_multisines(spec.plant.build(), spec.data.dt, rms)
        except PlantLimitError as exc:
            warnings.warn(
                f"the {plant} plant's nonlinear distortion is not measured: {exc}", stacklevel=2
            )
            continue
        clean[str(plant)] = estimate_distortion(record)
        noisy[str(plant)] = {s: estimate_distortion(record, snr_db=s) for s in snrs}
    return clean, noisy


def _tables(
    read: ArtifactReader,
    scores: _Scores,
    runs: pd.DataFrame,
    roles: _Roles,
    steps: dict[str, list[int]],
    distortions: _Distortions,
) -> tuple[ReportTables, dict[str, tuple[np.ndarray, np.ndarray, str]]]:
    """The tables over conditions, and each plant's true frequency response.

    ``steps``: the optimizer steps of every fit of each estimator that trains by epochs;
    ``distortions``: each plant's nonlinear distortion, clean and at the study's SNRs.
    """
    tests = [t.name for t in runs["run"].iloc[0].spec.tests]
    flags = report_flags.condition_flags(runs)
    protocols = list(dict.fromkeys(runs["protocol"]))
    home = {p: _home_test(_first_spec(runs, p)) for p in protocols}
    truths, entries = figure_plan.frequency_entries(read, runs, roles.estimators, roles.identity)
    frequency = plants = distortion = None
    if truths:
        outputs, inputs = figure_plan.channel_names(read, runs)
        frequency = cond.frequency_error_table(entries, outputs, inputs)
        clean, noisy = distortions
        plants = plant_table(truths, hankel=_hankel_values(runs), distortion=clean)
        distortion = distortion_table(clean, noisy) if clean else None
    quiet = cond.noise_label(cond.quietest(list(runs["snr_db"])))
    med, obs = scores.med, scores.obs
    tables = ReportTables(
        best=ranking.best_table(
            med, obs, roles.estimators, tests, baseline=roles.identity, flags=flags
        ),
        relation=cond.relation_table(med, roles.everyone, tests, flags, noise=quiet, home=home),
        noise=cond.noise_table(med, roles.everyone, tests[0], flags),
        orders=effort.orders_table(runs, roles.estimators),
        frequency=frequency,
        plants=plants,
        distortion=distortion,
        budget=effort.budget_table(
            runs, roles.estimators, steps, effort.iterations(read, runs, roles.estimators)
        ),
    )
    return tables, truths


def _statements(
    results: pd.DataFrame,
    scores: _Scores,
    runs: pd.DataFrame,
    tables: ReportTables,
    roles: _Roles,
    budgets: Mapping[str, str],
    distortion: Mapping[str, float],
) -> dict[str, list[str]]:
    """Every sentence of "What the numbers show" by rule (:mod:`findings`, :mod:`networks`), in
    the page's order; the first screen takes some groups whole (:mod:`headline`)."""
    tests = [t.name for t in runs["run"].iloc[0].spec.tests]
    primary = tests[0]
    med_one = cond.medians(results, mode="one-step", intervals=False)
    corr = cond.medians(results, metric="correlation", intervals=False)
    med, obs = scores.med, scores.obs
    protocols = list(dict.fromkeys(runs["protocol"]))
    dependent = report_flags.dependent_protocols(runs)
    trained_on = {  # a protocol whose every fit failed has no fitted run to flag
        p: (_first_spec(runs, p).protocol.train, dependent.get(p, False)) for p in protocols
    }
    quiet = cond.noise_label(cond.quietest(list(runs["snr_db"])))
    out: dict[str, list[str]] = {}
    out["best"] = findings.best_per_condition(tables.best, tests, noise=quiet)
    out["loss"] = findings.relation_loss(tables.relation, roles.estimators)
    out["cause"] = findings.relation_cause(tables.relation, roles.estimators, trained_on)
    out["noise"] = findings.noise_degradation(
        tables.noise, tables.best, roles.estimators, roles.criteria, primary
    )
    if tables.frequency is not None:
        at_quiet = tables.frequency[tables.frequency["noise"] == quiet]
        out["paths"] = findings.frequency_paths(at_quiet, roles.estimators)
    out["networks"] = networks.classical_vs_nonlinear(
        med, obs, roles.linear, roles.nonlinear, primary, budgets=budgets
    )
    plant_models = [r for r in roles.references if r != roles.identity]
    out["room"] = networks.nonlinearity_room(distortion, med, roles.linear, plant_models, primary)
    if roles.identity:
        out["identity"] = findings.identity_baseline(med, roles.identity, corr, primary)
    out["one-step"] = findings.one_step_gap(med, med_one, roles.one_step, primary)
    if tables.budget is not None:
        out["grid"] = findings.grid_tops(tables.budget)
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
    scores: _Scores, roles: _Roles, selection: figure_plan.Selection, test: str
) -> list[str]:
    """The best linear estimator of the main set-up at its noise level (the best table's rule
    among the linear ones, :func:`~sysid.report.ranking.condition_best`), and every nonlinear
    one."""
    noise = cond.noise_label(selection.snr)
    where = {"plant": selection.plant, "protocol": selection.protocol, "noise": noise}
    med, obs = scores.med, scores.obs
    keep_m = (med["test"] == test) & (med["target"] == "clean")
    keep_o = (obs["test"] == test) & (obs["target"] == "clean")
    for k, v in where.items():
        keep_m &= med[k] == v
        keep_o &= obs[k] == v
    best = ranking.condition_best(med[keep_m], obs[keep_o], roles.linear).best
    return [*roles.nonlinear, *([best] if best is not None else [])]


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
    trained = [e for e in roles.estimators if roles.tags[e].training_curve]
    steps = training.optimizer_steps(
        read, runs, trained
    )  # read once: the budget table and the set-up
    scores = _Scores.of(results)
    distortions = _distortion(runs)
    tables, truths = _tables(read, scores, runs, roles, steps, distortions)
    levels = {  # the louder output's distortion over the band, per plant
        p: max(d.level_db(i)[0] for i in range(len(d.output_names)))
        for p, d in distortions[0].items()
    }
    words = training.budget_words(runs, steps)
    groups = _statements(results, scores, runs, tables, roles, words, levels)
    plant, protocol = _main_setup(runs)
    selection = figure_plan.Selection(runs, plant, protocol)
    featured = [
        e
        for e in _featured(scores, roles, selection, tests[0].name)
        if selection.run(e) is not None
    ]
    report = StudyReport(
        study=study, name=name, results=results, runs=runs, comparison=cmp, shown=shown,
        tables=tables, tests=tests, waves=first.waves, main_plant=plant, main_protocol=protocol,
        main_excitation=first.excitation, main_snr=selection.snr,
        dt=figure_plan.sample_interval(read, runs, selection),
        featured=tuple(featured),
        statements=[s for group in groups.values() for s in group],
        units=figure_plan.output_units(read, runs), budgets=training.training_budgets(runs, steps),
        training=training.training_table(read, runs, trained),
    )  # fmt: skip
    report.replication = replicating.summary(
        results, runs, roles.everyone, roles.estimators, tables.frequency
    )
    if report.replication is not None:
        groups["replication"] = list(report.replication.headline)
    report.headline = headline.findings(tables, groups, tests[0].name, [t.name for t in tests])
    colors = figure_plan.colors(roles.estimators, roles.references)
    report.figures.update(
        headline.ranking_figure(scores.med, roles.estimators, tests[0].name, colors)
    )
    report.figures.update(figure_plan.figures_of(report, read, selection, roles.estimators, colors))
    report.figures.update(replicating.replication_figures(results, colors))
    report.figures.update(figure_plan.bode_figures(report, read, roles.estimators, colors, truths))
    return report
