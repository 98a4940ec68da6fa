"""Running a study: expand it into runs, execute each, store the results.

A **run** is one estimator (or reference) on one plant variant, excitation
mode, noise level, seed and training protocol: it is fitted once, on the
protocol's training data, and scored on the test half of every wave in both
modes — free-run simulation and one-step prediction — and on its training
data. Its config hash (of everything that determines it, the package version
included) is its key in the results store: a run already there is skipped.

References are runs too: the identity baseline ŷ = u on every plant (which
also stores the measured data and the nonparametric frequency response of the
training data, :mod:`sysid.frequency`), and the
reference model each plant offers through the plant protocol
(:meth:`sysid.plant.Plant.reference_model`): a linear plant's own noise-free
response (``true model``), a nonlinear plant's linearisation (``linearised
plant``). They need no fitting. A reference run stores the plant's true
frequency response where it has one; an estimator's run stores what its
:meth:`~sysid.estimator.Estimator.artifacts` hand over.

Runs execute serially, in ``n_jobs`` joblib processes, or on a Dask cluster
(``scheduler`` address). Workers compute; the calling process writes each
finished run to the store in one transaction, so an interrupted study
resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sysid import __version__, defaults, experiments, registry
from sysid import artifacts as art
from sysid.data import IOData, to_json
from sysid.estimator import score_table
from sysid.frequency import frequency_response_estimate
from sysid.plant import Plant, ReferenceModel
from sysid.study.config import EstimatorSpec, PlantSpec, ProtocolSpec, StudyConfig
from sysid.study.store import ResultsStore
from sysid.tags import get_tags

__all__ = ["REFERENCES", "RunSpec", "execute", "expand", "frequency_grid", "run_study"]

#: Names of the references of the toolkit's plants (a plant may name its own).
REFERENCES = ("identity", "true model", "linearised plant")
#: The reference that every plant has: ŷ = u.
IDENTITY = "identity"
#: Prefix of a reference run's estimator type.
REFERENCE_TYPE = "reference:"
HORIZONS = (None, 1)


def frequency_grid(dt: float) -> np.ndarray:
    """The frequencies (Hz) at which runs store frequency responses: 200 from 0.1 Hz to Nyquist."""
    return np.logspace(-1, np.log10(0.5 / dt), 200)


#: The grid at the default dt (kept for code that imported it).
FREQS = frequency_grid(defaults.DT)


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run (JSON-able; its hash is the store key)."""

    study: str
    plant: dict[str, Any]
    excitation: str
    snr_db: float | None
    seed: int
    protocol: dict[str, Any]
    estimator: dict[str, Any]
    data: dict[str, Any]
    waves: tuple[str, ...]
    version: str = __version__

    def to_dict(self) -> dict[str, Any]:
        """The run's specification as plain data."""
        return dataclasses.asdict(self)

    @property
    def hash(self) -> str:
        """Stable hash of the specification: a stored run with this hash is skipped."""
        return hashlib.sha256(to_json(self.to_dict()).encode()).hexdigest()[:20]

    @property
    def is_reference(self) -> bool:
        """True for the identity baseline and the plant's reference model."""
        return bool(self.estimator["type"].startswith(REFERENCE_TYPE))


def _reference_entries(plant: Plant) -> list[dict[str, Any]]:
    """The reference runs of a plant: the identity baseline and the plant's reference model."""
    out: list[dict[str, Any]] = [
        {"name": IDENTITY, "type": REFERENCE_TYPE + IDENTITY,
         "params": {"description": "ŷ = u", "exact": False}},
    ]  # fmt: skip
    ref = plant.reference_model()
    if ref is not None:
        out.append(
            {"name": ref.name, "type": REFERENCE_TYPE + "plant",
             "params": {"description": ref.description, "exact": ref.exact}}
        )  # fmt: skip
    return out


def expand(cfg: StudyConfig) -> list[RunSpec]:
    """All runs of a study, references first, in a stable order."""
    cfg.validate()
    specs = []
    for plant in cfg.plants:
        refs = _reference_entries(_plant(dataclasses.asdict(plant)))
        for excitation in cfg.modes:
            for snr in cfg.snr_db:
                for seed in cfg.seeds:
                    for protocol in cfg.protocols:
                        estimators = [dict(r) for r in refs]
                        estimators += [dataclasses.asdict(e) for e in cfg.estimators]
                        for est in estimators:
                            specs.append(RunSpec(
                                study=cfg.name, plant=dataclasses.asdict(plant),
                                excitation=excitation,
                                snr_db=snr, seed=seed, protocol=dataclasses.asdict(protocol),
                                estimator=est, data=dict(cfg.data), waves=tuple(cfg.waves),
                            ))  # fmt: skip
    return specs


# ------------------------------------------------------------------ datasets
_CACHE: dict[str, Any] = {}


def _cached(key: Any, make: Callable[[], Any]) -> Any:
    k = to_json(key)
    if k not in _CACHE:
        if len(_CACHE) > 16:
            _CACHE.clear()
        _CACHE[k] = make()
    return _CACHE[k]


def _plant(spec: dict[str, Any]) -> Plant:
    """The plant of a run (built once per process and specification)."""
    plant: Plant = _cached({"plant": spec}, lambda: PlantSpec(**spec).build())
    return plant


def _reference(spec: RunSpec) -> ReferenceModel:
    ref = _plant(spec.plant).reference_model()
    if ref is None:  # pragma: no cover - expand() made no reference run for such a plant
        raise RuntimeError(f"plant {spec.plant['name']!r} offers no reference model")
    return ref


def _dataset_config(spec: RunSpec, snr: float | None) -> experiments.DatasetConfig:
    return experiments.DatasetConfig(
        **{**spec.data, "mode": spec.excitation, "snr_db": snr, "seed": spec.seed}
    )


def _datasets(
    spec: RunSpec, snr: float | None, plant: Plant | None = None
) -> dict[str, tuple[IOData, IOData]]:
    """The wave datasets of a run through its plant (or through ``plant``)."""
    sim = _plant(spec.plant) if plant is None else plant
    train = [spec.protocol["train"]] if spec.protocol["train"] else []
    waves = list(dict.fromkeys([*spec.waves, *train]))
    cfg = _dataset_config(spec, snr)
    key = {"plant": sim.describe(), "config": cfg.to_dict(), "waves": waves}
    sets: dict[str, tuple[IOData, IOData]] = _cached(
        key, lambda: experiments.wave_datasets(sim, cfg, include=waves)
    )
    return sets


def _training_data(spec: RunSpec, sets: dict[str, tuple[IOData, IOData]]) -> IOData:
    proto = ProtocolSpec(**spec.protocol)
    if proto.train is not None:
        return sets[proto.train][0]
    settings = dict(proto.settings)
    settings.setdefault("snr_db", spec.snr_db)
    data = _dataset_config(spec, spec.snr_db)
    duration = settings.pop("duration", data.duration * 0.5)
    band = tuple(settings.pop("band", defaults.IDENTIFICATION_BAND_HZ))
    levels = settings.pop("levels", None)
    plant = _plant(spec.plant)

    def make() -> IOData:
        return experiments.identification_experiment(
            plant,
            str(proto.input),
            dt=data.dt,
            duration=duration,
            band=(float(band[0]), float(band[1])),
            levels=tuple(levels) if levels is not None else None,
            seed=spec.seed,
            **settings,
        )

    key = {"plant": spec.plant, "protocol": spec.protocol, "snr": spec.snr_db, "seed": spec.seed,
           "dt": data.dt}  # fmt: skip
    training: IOData = _cached(key, make)
    return training


# ---------------------------------------------------------------------- runs
def _rows(
    spec: RunSpec,
    table: pd.DataFrame,
    wave: str,
    split: str,
    fit_s: float,
    pred_s: float,
    versions: str,
    run_note: str | None,
) -> list[dict[str, Any]]:
    """The tidy rows of one scored table; a row's note joins the output's and the run's."""
    rows = []
    base = {
        "study": spec.study,
        "config_hash": spec.hash,
        "plant": spec.plant["name"],
        "excitation": spec.excitation,
        "snr_db": spec.snr_db,
        "seed": spec.seed,
        "protocol": spec.protocol["name"],
        "estimator": spec.estimator["name"],
        "wave": wave,
        "split": split,
        "fit_seconds": fit_s,
        "predict_seconds": pred_s,
        "versions": versions,
    }
    for output, rec in table.iterrows():
        note = "; ".join(n for n in (rec.get("note") or "", run_note or "") if n) or None
        for metric, value in rec.items():
            if metric in ("mode", "n_samples", "note"):
                continue
            rows.append(
                {
                    **base,
                    "note": note,
                    "table": output,
                    "mode": rec["mode"],
                    "metric": metric,
                    "value": float(value),
                }
            )
    return rows


def _versions() -> str:
    import numpy
    import scipy

    v = {"shaketable-sysid": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__}
    try:
        import torch

        v["torch"] = torch.__version__
    except ImportError:  # pragma: no cover
        pass
    return to_json(v)


def _reference_predictions(spec: RunSpec, data: IOData, wave: str) -> np.ndarray:
    """What a reference run predicts for a wave's test half."""
    if spec.estimator["type"] == REFERENCE_TYPE + IDENTITY:
        return np.array(data.u)
    # the plant's reference model: its noise-free response to the same inputs
    clean = _datasets(spec, None, plant=_reference(spec).plant)
    return np.array(clean[wave][1].y)


def _reference_artifacts(spec: RunSpec, dt: float) -> dict[str, np.ndarray]:
    """A plant reference's true frequency response (when the plant has one)."""
    if spec.estimator["type"] == REFERENCE_TYPE + IDENTITY:
        return {}
    freqs = frequency_grid(dt)
    G = _reference(spec).plant.true_frequency_response(freqs, dt)
    return {} if G is None else art.frequency_response(freqs, G)


def _measured_response(train: IOData) -> dict[str, np.ndarray]:
    """The nonparametric frequency response of the training data (:mod:`sysid.frequency`).

    NaN where the training inputs cannot separate the paths (the seed's
    delayed references): the estimate then warns, and the run records it.
    """
    est = frequency_response_estimate(train)
    return art.measured_frequency_response(est.freqs, est.G, est.radius, est.multiple_coherence)


def execute(spec: RunSpec) -> dict[str, Any]:
    """Fit and score one run: rows, artifacts, timings and warnings (runs in a worker)."""
    import warnings

    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = _execute(spec)
    out["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    return out


def _make_estimator(spec: RunSpec) -> Any:
    """The run's estimator: a stochastic one gets the run's seed, a ``verbose`` one is quiet."""
    est_spec = EstimatorSpec(**spec.estimator)
    cls = registry.get(est_spec.type)
    params = dict(est_spec.params)
    probe = cls(**params)
    if get_tags(probe).stochastic:
        params.setdefault("random_state", spec.seed)
    if "verbose" in cls._get_param_names():
        params.setdefault("verbose", False)
    return registry.create(est_spec.type, **params)


def _execute(spec: RunSpec) -> dict[str, Any]:
    versions = _versions()
    sets = _datasets(spec, spec.snr_db)
    train = _training_data(spec, sets)
    dt = train.dt
    artifacts: dict[str, np.ndarray] = {art.DT: np.array(dt)}
    rows: list[dict[str, Any]] = []
    fit_s = pred_s = 0.0
    evaluations = []
    tags: dict[str, Any] | None = None
    run_note: str | None = None
    if spec.is_reference:
        for wave in spec.waves:
            test = sets[wave][1]
            yhat = _reference_predictions(spec, test, wave)
            for h in HORIZONS:
                evaluations.append((wave, "test", score_table(test, yhat, 0, h)))
            artifacts[f"sim/{wave}"] = yhat
            if spec.estimator["type"] == REFERENCE_TYPE + IDENTITY:  # measured data, for figures
                artifacts[f"y/{wave}"] = np.array(test.y)
                artifacts[f"t/{wave}"] = test.time
                artifacts[art.INPUT_NAMES] = np.array(test.input_names, dtype=str)
                artifacts[art.OUTPUT_NAMES] = np.array(test.output_names, dtype=str)
        artifacts.update(_reference_artifacts(spec, dt))
        if spec.estimator["type"] == REFERENCE_TYPE + IDENTITY:
            artifacts.update(_measured_response(train))
    else:
        est = _make_estimator(spec)
        t0 = time.perf_counter()
        est.fit(train)
        fit_s = time.perf_counter() - t0
        t0 = time.perf_counter()
        for wave in spec.waves:
            test = sets[wave][1]
            for h in HORIZONS:
                yhat = est.predict(test, horizon=h)
                evaluations.append((wave, "test", score_table(test, yhat, est.n_initial_, h)))
                if h is None:
                    artifacts[f"sim/{wave}"] = np.nan_to_num(yhat, posinf=np.nan, neginf=np.nan)
        for h in HORIZONS:
            yhat = est.predict(train, horizon=h)
            evaluations.append(("train", "train", score_table(train, yhat, est.n_initial_, h)))
        pred_s = time.perf_counter() - t0
        artifacts.update(est.artifacts(freqs_hz=frequency_grid(dt)))
        tags = dataclasses.asdict(get_tags(est))
        if not est.excitation_.identifiable:
            run_note = "identifiability: " + "; ".join(est.excitation_.problems())
    for wave, split, table in evaluations:
        rows += _rows(spec, table, wave, split, fit_s, pred_s, versions, run_note)
    return {
        "spec": spec,
        "rows": rows,
        "artifacts": artifacts,
        "fit_seconds": fit_s,
        "predict_seconds": pred_s,
        "tags": tags,
    }


# ------------------------------------------------------------------- driving
def _serial(todo: Sequence[RunSpec]) -> Iterator[dict[str, Any]]:
    for spec in todo:
        yield execute(spec)


def _joblib(todo: Sequence[RunSpec], n_jobs: int) -> Iterator[dict[str, Any]]:
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
        delayed(execute)(s) for s in todo
    )


def _dask(todo: Sequence[RunSpec], scheduler: str) -> Iterator[dict[str, Any]]:
    from distributed import Client, as_completed

    with Client(scheduler) as client:
        futures = client.map(execute, list(todo), pure=False)
        for fut in as_completed(futures):
            yield fut.result()


def run_study(
    cfg: StudyConfig,
    store: str | Path | ResultsStore,
    *,
    n_jobs: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
) -> pd.DataFrame:
    """Run every run of ``cfg`` not yet in ``store``; return the study's tidy results.

    Parameters
    ----------
    cfg : StudyConfig
    store : path or ResultsStore
        SQLite results store (created if absent).
    n_jobs : int, optional
        Worker processes (joblib); default the config's ``n_jobs``; -1: all cores.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``): run on that cluster.
    progress : bool
        A tqdm progress bar over the whole study.
    """
    from tqdm.auto import tqdm

    specs = expand(cfg)
    owned = not isinstance(store, ResultsStore)
    db = store if isinstance(store, ResultsStore) else ResultsStore(store)
    try:
        done = db.finished()
        todo = [s for s in specs if s.hash not in done]
        position = {s.hash: i for i, s in enumerate(specs)}
        jobs = cfg.n_jobs if n_jobs is None else n_jobs
        if scheduler:
            results = _dask(todo, scheduler)
        elif jobs == 1 or len(todo) <= 1:
            results = _serial(todo)
        else:
            results = _joblib(todo, jobs)
        bar = tqdm(
            total=len(specs),
            initial=len(specs) - len(todo),
            desc=f"study {cfg.name}",
            unit="run",
            disable=not progress,
        )
        for res in results:
            spec = res["spec"]
            db.add_run(
                spec.hash,
                spec.study,
                {**spec.to_dict(), "tags": res["tags"], "position": position[spec.hash]},
                res["rows"],
                res["artifacts"],
                res["fit_seconds"],
                res["predict_seconds"],
                res["warnings"],
            )
            bar.update()
        bar.close()
        out = db.results(hashes=[s.hash for s in specs])
        out.attrs["executed"] = len(todo)
        return out
    finally:
        if owned:
            db.close()
