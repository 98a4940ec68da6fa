"""Running a study: expand it into runs, execute each, store the results.

A **run** is one estimator (or reference) on one plant variant, excitation
mode, noise level, seed and training protocol: it is fitted once, on the
protocol's training data, and scored on the test half of every wave in both
modes — free-run simulation and one-step prediction — and on its training
data. Its config hash (of everything that determines it, the package version
included) is its key in the results store: a run already there is skipped.

References are runs too: the identity baseline ŷ = u on every plant, the true
model on a linear plant (the plant's noise-free response) and the linearised
plant on a nonlinear one. They need no fitting.

Runs execute serially, in ``n_jobs`` joblib processes, or on a Dask cluster
(``scheduler`` address). Workers compute; the calling process writes each
finished run to the store in one transaction, so an interrupted study
resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import hashlib
import time
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sysid import __version__, registry
from sysid.data import IOData, to_json
from sysid.estimator import horizon_label, score_table
from sysid.study.config import EstimatorSpec, PlantSpec, ProtocolSpec, StudyConfig
from sysid.study.store import ResultsStore

__all__ = ["REFERENCES", "RunSpec", "execute", "expand", "run_study"]

REFERENCES = ("identity", "true model", "linearised plant")
HORIZONS = (None, 1)
FREQS = np.logspace(-1, np.log10(50.0), 200)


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
        """True for the identity baseline and the true/linearised plant."""
        return self.estimator["type"].startswith("reference:")


def expand(cfg: StudyConfig) -> list[RunSpec]:
    """All runs of a study, references first, in a stable order."""
    cfg.validate()
    specs = []
    for plant in cfg.plants:
        refs = ["identity", "true model" if plant.kind == "linear" else "linearised plant"]
        for excitation in cfg.modes:
            for snr in cfg.snr_db:
                for seed in cfg.seeds:
                    for protocol in cfg.protocols:
                        estimators = [
                            {"name": r, "type": f"reference:{r}", "params": {}} for r in refs
                        ]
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


def _cached(key: Any, make):
    k = to_json(key)
    if k not in _CACHE:
        if len(_CACHE) > 16:
            _CACHE.clear()
        _CACHE[k] = make()
    return _CACHE[k]


def _datasets(
    spec: RunSpec, snr: float | None, plant: Any = None
) -> dict[str, tuple[IOData, IOData]]:
    from plants import paper_datasets

    waves = list(
        dict.fromkeys([*spec.waves, *([spec.protocol["train"]] if spec.protocol["train"] else [])])
    )

    def make():
        sim = plant if plant is not None else PlantSpec(**spec.plant).build()
        return paper_datasets(
            mode=spec.excitation, snr_db=snr, plant=sim, seed=spec.seed, include=waves, **spec.data
        )

    key = {"plant": spec.plant if plant is None else "linearised:" + to_json(spec.plant),
           "excitation": spec.excitation, "snr": snr, "seed": spec.seed, "waves": waves,
           "data": spec.data}  # fmt: skip
    return _cached(key, make)


def _training_data(spec: RunSpec, sets: dict[str, tuple[IOData, IOData]]) -> IOData:
    from plants import identification_data

    proto = ProtocolSpec(**spec.protocol)
    if proto.train is not None:
        return sets[proto.train][0]
    settings = dict(proto.settings)
    settings.setdefault("snr_db", spec.snr_db)
    dt = spec.data.get("dt", 0.01)
    duration = settings.pop("duration", spec.data.get("duration", 40.0) * 0.5)
    band = tuple(settings.pop("band", (0.1, 15.0)))
    levels = settings.pop("levels", None)

    def make():
        return identification_data(
            proto.input,
            dt=dt,
            duration=duration,
            band=band,
            levels=tuple(levels) if levels is not None else None,
            plant=PlantSpec(**spec.plant).build(),
            seed=spec.seed,
            **settings,
        )

    key = {"plant": spec.plant, "protocol": spec.protocol, "snr": spec.snr_db, "seed": spec.seed,
           "dt": dt}  # fmt: skip
    return _cached(key, make)


# ---------------------------------------------------------------------- runs
def _rows(
    spec: RunSpec,
    table: pd.DataFrame,
    wave: str,
    split: str,
    fit_s: float,
    pred_s: float,
    versions: str,
    note: str | None,
) -> list[dict[str, Any]]:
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
        "note": note,
    }
    for output, rec in table.iterrows():
        for metric, value in rec.items():
            if metric in ("mode", "n_samples"):
                continue
            rows.append(
                {
                    **base,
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


def _reference_predictions(spec: RunSpec, sets, data: IOData, wave: str, split: int) -> np.ndarray:
    kind = spec.estimator["type"].split(":", 1)[1]
    if kind == "identity":
        return np.array(data.u)
    if kind == "true model":
        clean = _datasets(spec, None)
    else:  # linearised plant: the linear model with the same parameters
        clean = _datasets(spec, None, plant=PlantSpec(**{**spec.plant, "kind": "linear"}).build())
    return np.array(clean[wave][split].y)


def execute(spec: RunSpec) -> dict[str, Any]:
    """Fit and score one run: rows, artifacts, timings and warnings (runs in a worker)."""
    import warnings

    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = _execute(spec)
    out["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    return out


def _scored(
    data: IOData, yhat: np.ndarray, k0: int, horizon: int | None
) -> tuple[pd.DataFrame, str | None]:
    """Metrics of a prediction, with a note when it diverged.

    Non-finite predictions give NaN metrics; finite ones that grow beyond a
    million times the measured signal are scored as they are (their RMSE in dB
    says how far off they are) and noted: the identified model is unstable.
    """
    label = horizon_label(horizon)
    finite = np.all(np.isfinite(yhat[k0:]), axis=1)
    if not finite.all():
        bad = int(np.flatnonzero(~finite)[0]) + k0
        table = score_table(data, np.zeros_like(yhat), k0, horizon) * np.nan
        table["mode"] = label
        return table, f"{label} diverged (non-finite from sample {bad}): the model is unstable"
    note = None
    peak, ref = float(np.max(np.abs(yhat[k0:]))), float(np.max(np.abs(data.y[k0:])))
    if peak > 1e6 * ref:
        note = f"{label} diverged (|ŷ| reached {peak:.3g}, |y| {ref:.3g}): the model is unstable"
    return score_table(data, yhat, k0, horizon), note


def _execute(spec: RunSpec) -> dict[str, Any]:
    versions = _versions()
    sets = _datasets(spec, spec.snr_db)
    train = _training_data(spec, sets)
    artifacts: dict[str, np.ndarray] = {}
    rows: list[dict[str, Any]] = []
    fit_s = pred_s = 0.0
    if spec.is_reference:
        evaluations = []
        for wave in spec.waves:
            test = sets[wave][1]
            yhat = _reference_predictions(spec, sets, test, wave, 1)
            for h in HORIZONS:
                evaluations.append((wave, "test", *_scored(test, yhat, 0, h)))
            artifacts[f"sim/{wave}"] = yhat
            if spec.estimator["name"] == "identity":  # the measured data, for the report's figures
                artifacts[f"y/{wave}"] = np.array(test.y)
                artifacts[f"t/{wave}"] = test.time
    else:
        est_spec = EstimatorSpec(**spec.estimator)
        cls = registry.get(est_spec.type)
        params = dict(est_spec.params)
        names = cls._get_param_names()
        if "random_state" in names:
            params.setdefault("random_state", spec.seed)
        if "verbose" in names:
            params.setdefault("verbose", False)
        est = registry.create(est_spec.type, **params)
        t0 = time.perf_counter()
        est.fit(train)
        fit_s = time.perf_counter() - t0
        evaluations = []
        t0 = time.perf_counter()
        for wave in spec.waves:
            test = sets[wave][1]
            for h in HORIZONS:
                with np.errstate(over="ignore", invalid="ignore"):
                    yhat = est.predict(test, horizon=h)
                evaluations.append((wave, "test", *_scored(test, yhat, est.n_initial_, h)))
                if h is None:
                    artifacts[f"sim/{wave}"] = np.nan_to_num(yhat, posinf=np.nan, neginf=np.nan)
        for h in HORIZONS:
            with np.errstate(over="ignore", invalid="ignore"):
                yhat = est.predict(train, horizon=h)
            evaluations.append(("train", "train", *_scored(train, yhat, est.n_initial_, h)))
        pred_s = time.perf_counter() - t0
        artifacts.update(_model_artifacts(est))
    for wave, split, table, note in evaluations:
        rows += _rows(spec, table, wave, split, fit_s, pred_s, versions, note)
    return {
        "spec": spec,
        "rows": rows,
        "artifacts": artifacts,
        "fit_seconds": fit_s,
        "predict_seconds": pred_s,
    }


def _model_artifacts(est: Any) -> dict[str, np.ndarray]:
    out: dict[str, np.ndarray] = {}
    if hasattr(est, "frequency_response") and hasattr(est, "theta_"):
        G = est.frequency_response(FREQS)
        out["freqs"] = FREQS
        out["G_real"], out["G_imag"] = G.real, G.imag
    if getattr(est, "history", False) and hasattr(est, "theta_history_"):
        step = max(1, len(est.theta_history_) // 1000)
        out["theta_history"] = est.theta_history_[::step]
        out["time_history"] = est.time_history_[::step]
        out["regressor_names"] = np.array(est.regressor_names_, dtype=str)
    if hasattr(est, "history_") and isinstance(est.history_, pd.DataFrame):
        out["train_loss"] = est.history_["train_loss"].to_numpy()
    return out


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
    db = ResultsStore(store) if owned else store
    try:
        done = db.finished()
        todo = [s for s in specs if s.hash not in done]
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
                spec.to_dict(),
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
