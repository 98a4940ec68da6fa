"""Running a study: expand it into runs, execute each, store the results.

A **run** is one estimator (or reference) on one training condition — plant
variant, excitation mode, noise level, seed and training protocol: it is
fitted once, on the protocol's training data, and scored on every **test
condition** of the study (:class:`~sysid.study.config.TestSpec`: the waves'
test halves in a mode and delay, or a held-out designed input) in both modes
— free-run simulation and one-step prediction — and on its training data,
each against the **measured** outputs and against the **clean** (noise-free)
ones (:data:`TARGETS`). The noise is set on each part that is scored
(:func:`sysid.experiments.noisy_split`); the clean outputs are the same
simulation without it. Its config hash (of everything that determines it,
the package version included) is its key in the results store: a run
already there is skipped.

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
import uuid
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sysid import __version__, defaults, experiments, registry
from sysid import artifacts as art
from sysid._optional import require
from sysid.data import IOData, to_json
from sysid.estimator import score_table
from sysid.frequency import frequency_response_estimate
from sysid.plant import Plant, ReferenceModel
from sysid.study.config import (
    DEFAULT_TESTS,
    HELD_OUT_SEED,
    EstimatorSpec,
    PlantSpec,
    ProtocolSpec,
    RecordSpec,
    StudyConfig,
    TestSpec,
)
from sysid.study.store import ResultsStore
from sysid.tags import get_tags

__all__ = [
    "REFERENCES",
    "TARGETS",
    "RunSpec",
    "chosen_orders",
    "execute",
    "expand",
    "frequency_grid",
    "run_study",
]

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
    tests: tuple[dict[str, Any], ...] = tuple(dataclasses.asdict(t) for t in DEFAULT_TESTS)
    version: str = __version__
    records: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The run's specification as plain data (``records`` only when the run uses any)."""
        out = dataclasses.asdict(self)
        if not out["records"]:
            del out["records"]
        return out

    def wave(self, name: str) -> Any:
        """What :func:`sysid.waves.resolve` takes for the wave ``name`` of this run."""
        rec = self.records.get(name)
        if rec is None:
            return name
        source = RecordSpec(**{k: v for k, v in rec.items() if k != "digest"}).source()
        if source.digest() != rec["digest"]:
            raise ValueError(
                f"record {name!r} ({rec['file']}) has changed since the study was configured"
            )
        return source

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
    used = set(cfg.waves) | {p.train for p in cfg.protocols if p.train}
    records = {r.name: r.to_run() for r in cfg.records if r.name in used}
    specs = []
    for plant in cfg.plants:
        refs = _reference_entries(_plant(dataclasses.asdict(plant)))
        for excitation in cfg.modes:
            for snr in cfg.snr_db:
                for seed in cfg.seeds:
                    for protocol in cfg.protocols:
                        levels = protocol.noise_levels
                        if levels is not None and snr not in levels:
                            continue
                        estimators = [dict(r) for r in refs]
                        estimators += [dataclasses.asdict(e) for e in cfg.estimators]
                        for est in estimators:
                            specs.append(RunSpec(
                                study=cfg.name, plant=dataclasses.asdict(plant),
                                excitation=excitation,
                                snr_db=snr, seed=seed, protocol=dataclasses.asdict(protocol),
                                estimator=est, data=dict(cfg.data), waves=tuple(cfg.waves),
                                tests=tuple(dataclasses.asdict(t) for t in cfg.tests),
                                records=records,
                            ))  # fmt: skip
    return specs


# ------------------------------------------------------------------ datasets
_CACHE: dict[str, Any] = {}


def _cached(key: Any, make: Callable[[], Any]) -> Any:
    k = to_json(key)
    if k not in _CACHE:
        if len(_CACHE) > 48:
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


def _dataset_config(spec: RunSpec, **changes: Any) -> experiments.DatasetConfig:
    return experiments.DatasetConfig(
        **{**spec.data, "mode": spec.excitation, "snr_db": None, "seed": spec.seed, **changes}
    )


#: One scored dataset: (wave or test name, measured data, the same with noise-free outputs).
Scored = tuple[str, IOData, IOData]


def _clean_waves(spec: RunSpec, plant: Plant, **changes: Any) -> dict[str, tuple[IOData, IOData]]:
    """Noise-free (train, test) halves of the run's waves through ``plant`` (cached)."""
    train = [spec.protocol["train"]] if spec.protocol["train"] else []
    waves = list(dict.fromkeys([*spec.waves, *train]))
    cfg = _dataset_config(spec, **changes)
    key = {"plant": plant.describe(), "config": cfg.to_dict(), "waves": waves}
    if spec.records:
        key["records"] = spec.records
    sets: dict[str, tuple[IOData, IOData]] = _cached(
        key,
        lambda: experiments.wave_datasets(plant, cfg, include=[spec.wave(w) for w in waves]),
    )
    return sets


def _designed(
    spec: RunSpec, plant: Plant, kind: str, settings: dict[str, Any], seed: int
) -> tuple[IOData, IOData]:
    """A designed input through ``plant``: (measured at the run's SNR, noise-free), cached."""
    settings = dict(settings)
    data = _dataset_config(spec)
    duration = settings.pop("duration", data.duration * 0.5)
    band = tuple(settings.pop("band", defaults.IDENTIFICATION_BAND_HZ))
    levels = settings.pop("levels", None)

    def make() -> IOData:
        return experiments.identification_experiment(
            plant, kind, dt=data.dt, duration=duration, band=(float(band[0]), float(band[1])),
            levels=tuple(levels) if levels is not None else None, seed=seed, **settings,
        )  # fmt: skip

    key = {"plant": plant.describe(), "kind": kind, "settings": settings, "seed": seed,
           "dt": data.dt, "duration": duration, "band": band, "levels": levels}  # fmt: skip
    clean: IOData = _cached(key, make)
    # the same noise identification_experiment(..., snr_db=snr) adds
    rng = np.random.default_rng([seed, 104729])
    snr = spec.snr_db
    measured = clean.replace(
        y=experiments.add_measurement_noise(clean.y, snr, rng), meta={**clean.meta, "snr_db": snr}
    )
    return measured, clean


def _training_data(spec: RunSpec, plant: Plant | None = None) -> tuple[IOData, IOData]:
    """The run's training data: (measured, noise-free outputs)."""
    sim = _plant(spec.plant) if plant is None else plant
    proto = ProtocolSpec(**spec.protocol)
    if proto.train is not None:
        relation = {k: proto.settings[k] for k in ("mode", "delay") if k in proto.settings}
        clean = _clean_waves(spec, sim, **relation)[proto.train]
        noisy = experiments.noisy_split(clean, spec.snr_db, spec.seed, proto.train)
        return noisy[0], clean[0]
    settings = {k: v for k, v in proto.settings.items() if k != "noise_levels"}
    return _designed(spec, sim, str(proto.input), settings, spec.seed)


def _test_sets(spec: RunSpec, test: dict[str, Any], plant: Plant | None = None) -> list[Scored]:
    """The datasets of one test condition through the run's plant (or ``plant``)."""
    sim = _plant(spec.plant) if plant is None else plant
    t = TestSpec(**test)
    if t.input is not None:
        settings = dict(t.settings)
        seed = int(settings.pop("seed", spec.seed + HELD_OUT_SEED))
        measured, clean = _designed(spec, sim, t.input, settings, seed)
        return [(t.name, measured, clean)]
    changes: dict[str, Any] = {"mode": t.mode or spec.excitation}
    if t.delay is not None:
        changes["delay"] = float(t.delay)
    clean_sets = _clean_waves(spec, sim, **changes)
    out = []
    for wave in spec.waves:
        noisy = experiments.noisy_split(clean_sets[wave], spec.snr_db, spec.seed, wave)
        out.append((wave, noisy[1], clean_sets[wave][1]))
    return out


# ---------------------------------------------------------------------- runs
#: What a prediction is scored against: the measured outputs, and the noise-free ones.
TARGETS = ("measured", "clean")
#: The ``test`` of the rows that score the training data.
TRAIN = "train"


def _rows(
    spec: RunSpec,
    table: pd.DataFrame,
    where: tuple[str, str, str, str],
    fit_s: float,
    pred_s: float,
    versions: str,
    run_note: str | None,
) -> list[dict[str, Any]]:
    """The tidy rows of one scored table; a row's note joins the output's and the run's.

    ``where`` is (test condition, wave, split, target).
    """
    test, wave, split, target = where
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
        "test": test,
        "wave": wave,
        "split": split,
        "target": target,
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
        try:
            out = _execute(spec)
        except Exception as exc:  # a failing run is recorded; the study goes on
            out = _failure(spec, exc)
    out["warnings"] = sorted({f"{w.category.__name__}: {w.message}" for w in caught})
    return out


def _failure(spec: RunSpec, exc: BaseException) -> dict[str, Any]:
    """What a failed run stores: no rows, no artifacts, its status and the error's text."""
    return {
        "spec": spec, "rows": [], "artifacts": {}, "fit_seconds": float("nan"),
        "predict_seconds": float("nan"), "compile_seconds": 0.0, "tags": {}, "orders": None,
        "status": "failed", "error": f"{type(exc).__name__}: {exc}",
    }  # fmt: skip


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


def chosen_orders(est: Any) -> dict[str, Any] | None:
    """The orders a fitted estimator ended with (``orders_`` or ``order_``), as plain data."""
    orders = getattr(est, "orders_", None)
    if isinstance(orders, dict):
        return {str(k): np.asarray(v).tolist() for k, v in orders.items()}
    order = getattr(est, "order_", None)
    if isinstance(order, (int, np.integer)):
        return {"order": int(order)}
    return None


def _score(
    test: str,
    wave: str,
    split: str,
    data: IOData,
    clean: IOData,
    yhat: np.ndarray,
    k0: int,
    h: int | None,
) -> list[tuple[tuple[str, str, str, str], pd.DataFrame]]:
    """One prediction scored against the measured and the noise-free outputs."""
    return [
        ((test, wave, split, "measured"), score_table(data, yhat, k0, h)),
        ((test, wave, split, "clean"), score_table(clean, yhat, k0, h)),
    ]  # fmt: skip


def _execute(spec: RunSpec) -> dict[str, Any]:
    versions = _versions()
    train, train_clean = _training_data(spec)
    dt = train.dt
    tests = {t["name"]: _test_sets(spec, t) for t in spec.tests}
    primary = spec.tests[0]["name"]
    artifacts: dict[str, np.ndarray] = {art.DT: np.array(dt)}
    evaluations: list[tuple[tuple[str, str, str, str], pd.DataFrame]] = []
    fit_s = pred_s = compile_s = 0.0
    tags: dict[str, Any] | None = None
    run_note: str | None = None
    orders: dict[str, Any] | None = None
    identity = spec.estimator["type"] == REFERENCE_TYPE + IDENTITY
    if spec.is_reference:
        ref_plant = None if identity else _reference(spec).plant
        for test, sets in tests.items():
            ref_sets = None if ref_plant is None else {
                w: c for w, _, c in _test_sets(spec, _test_of(spec, test), ref_plant)
            }  # fmt: skip
            for wave, data, clean in sets:
                # identity: ŷ = u; the plant's reference model: its noise-free response
                yhat = np.array(data.u) if ref_sets is None else np.array(ref_sets[wave].y)
                for h in HORIZONS:
                    evaluations += _score(test, wave, "test", data, clean, yhat, 0, h)
                if test == primary:
                    artifacts[f"sim/{wave}"] = yhat
                    if identity:  # the measured data, for the figures
                        artifacts[f"y/{wave}"] = np.array(data.y)
                        artifacts[f"t/{wave}"] = data.time
                        artifacts[art.INPUT_NAMES] = np.array(data.input_names, dtype=str)
                        artifacts[art.OUTPUT_NAMES] = np.array(data.output_names, dtype=str)
        artifacts.update(_reference_artifacts(spec, dt))
        if identity:
            artifacts.update(_measured_response(train))
    else:
        est = _make_estimator(spec)
        compile_s = sum(
            _warm_up(cls, train.n_inputs, train.n_outputs) for cls in est.kernel_classes()
        )
        t0 = time.perf_counter()
        est.fit(train)
        fit_s = time.perf_counter() - t0
        k0 = est.n_initial_
        t0 = time.perf_counter()
        for test, sets in tests.items():
            for wave, data, clean in sets:
                for h in HORIZONS:
                    yhat = est.predict(data, horizon=h)
                    evaluations += _score(test, wave, "test", data, clean, yhat, k0, h)
                    if h is None and test == primary:
                        artifacts[f"sim/{wave}"] = np.nan_to_num(yhat, posinf=np.nan, neginf=np.nan)
        for h in HORIZONS:
            yhat = est.predict(train, horizon=h)
            evaluations += _score(TRAIN, TRAIN, "train", train, train_clean, yhat, k0, h)
        pred_s = time.perf_counter() - t0
        artifacts.update(est.artifacts(freqs_hz=frequency_grid(dt)))
        tags = dataclasses.asdict(get_tags(est))
        orders = chosen_orders(est)
        if not est.excitation_.identifiable:
            run_note = "identifiability: " + "; ".join(est.excitation_.problems())
    rows: list[dict[str, Any]] = []
    for where, table in evaluations:
        rows += _rows(spec, table, where, fit_s, pred_s, versions, run_note)
    return {
        "spec": spec,
        "rows": rows,
        "artifacts": artifacts,
        "fit_seconds": fit_s,
        "predict_seconds": pred_s,
        "compile_seconds": compile_s,
        "tags": tags,
        "orders": orders,
    }


def _test_of(spec: RunSpec, name: str) -> dict[str, Any]:
    return next(t for t in spec.tests if t["name"] == name)


# ------------------------------------------------------------------- driving
_WARM: dict[tuple[type, int, int], float] = {}


def _warm_up(cls: type, n_inputs: int, n_outputs: int) -> float:
    """Seconds :meth:`~sysid.estimator.Estimator.warm_up` took in this process (0 after the first).

    A study reports them apart from the fit times (``compile_seconds`` in each
    stored run), which never include compilation.
    """
    key = (cls, n_inputs, n_outputs)
    if key in _WARM:
        return 0.0
    warm = getattr(cls, "warm_up", None)
    start = time.perf_counter()
    try:
        _WARM[key] = float(warm(n_inputs, n_outputs)) if callable(warm) else 0.0
    except Exception:  # a warm-up only compiles: its failure is not the run's
        _WARM[key] = time.perf_counter() - start
    return _WARM[key]


def _label(spec: RunSpec) -> str:
    """``estimator on plant/protocol, SNR, seed``: what a progress bar says a run is."""
    snr = "clean" if spec.snr_db is None else f"{spec.snr_db:g} dB"
    return (
        f"{spec.estimator['name']} on {spec.plant['name']}/{spec.protocol['name']}, "
        f"{spec.excitation}, {snr}, seed {spec.seed}"
    )


def _serial(
    todo: Sequence[RunSpec], claim: Callable[[RunSpec], bool] | None = None
) -> Iterator[dict[str, Any]]:
    for spec in todo:
        if claim is None or claim(spec):
            yield execute(spec)


_WATCHDOG: list[int] = []


def _end_with_parent(poll_s: float = 0.5) -> None:
    """In a worker process: exit as soon as the process that started it is gone.

    A study killed with ``kill -9`` cannot tell its workers; each worker
    watches its parent instead (a re-parented process has another parent
    pid) and ends itself within ``poll_s`` seconds, so no worker outlives the
    study. Started once per process.
    """
    import os
    import threading

    if _WATCHDOG:
        return
    parent = os.getppid()
    _WATCHDOG.append(parent)

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, name="sysid-end-with-parent", daemon=True).start()


def _worker_execute(spec: RunSpec) -> dict[str, Any]:
    """:func:`execute` in a worker process that ends with its parent."""
    _end_with_parent()
    return execute(spec)


def _joblib(todo: Sequence[RunSpec], n_jobs: int) -> Iterator[dict[str, Any]]:
    from joblib import Parallel, delayed

    yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
        delayed(_worker_execute)(s) for s in todo
    )


#: Seconds a Dask scheduler address has to answer before the study gives up.
CONNECT_TIMEOUT_S = 5.0


def check_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> tuple[str, int]:
    """``(host, port)`` of a ``tcp://host:port`` address that accepts a connection.

    Raises ``ConnectionError`` in at most ``timeout`` seconds, with one line
    naming the address, when nothing answers there (Dask itself retries for
    30 s and prints a long traceback).
    """
    import socket
    from urllib.parse import urlparse

    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    if parsed.scheme not in ("tcp", "tls") or not parsed.hostname:
        raise ValueError(
            f"scheduler address {address!r} is not tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)"
        )
    try:
        port = parsed.port or 8786
    except ValueError:
        raise ValueError(f"scheduler address {address!r} has an invalid port") from None
    try:
        with socket.create_connection((parsed.hostname, port), timeout=timeout):
            pass
    except OSError as exc:
        raise ConnectionError(
            f"no Dask scheduler answers at {address} within {timeout:g} s ({exc.strerror or exc})"
        ) from None
    return parsed.hostname, port


def _dask(todo: Sequence[RunSpec], scheduler: str) -> Iterator[dict[str, Any]]:
    require("distributed", "running on a Dask scheduler")
    from distributed import Client, as_completed

    check_scheduler(scheduler)
    with Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S:g}s") as client:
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
    collect: bool = True,
    retry_failed: bool = False,
) -> pd.DataFrame:
    """Run every run of ``cfg`` not yet in ``store``; return the study's tidy results.

    A run that raises is recorded as failed (status and error text, no rows)
    and the study goes on; ``sysid results list`` shows it, the report names
    it, and a rerun leaves it failed unless ``retry_failed``.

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
    collect : bool
        Read the study's tidy results back from the store and return them
        (False: an empty frame, for a caller that reads the store itself).
    retry_failed : bool
        Run again the runs stored as failed.
    """
    from tqdm.auto import tqdm

    specs = expand(cfg)
    owned = not isinstance(store, ResultsStore)
    db = store if isinstance(store, ResultsStore) else ResultsStore(store)
    owner = uuid.uuid4().hex  # this process's claims on the runs it does
    try:
        done = db.finished(include_failed=not retry_failed)
        todo = [s for s in specs if s.hash not in done]
        if retry_failed:
            db._retrying = db.failed()
        position = {s.hash: i for i, s in enumerate(specs)}
        jobs = cfg.n_jobs if n_jobs is None else n_jobs
        skipped: list[str] = []
        if scheduler or not (jobs == 1 or len(todo) <= 1):
            # a batch backend: claim every run now (another process gets none of them)
            got = set(db.claim([s.hash for s in todo], owner))
            skipped = [s.hash for s in todo if s.hash not in got]
            todo = [s for s in todo if s.hash in got]
            results = _dask(todo, scheduler) if scheduler else _joblib(todo, jobs)
        else:

            def claimed(spec: RunSpec) -> bool:
                # serial: claim each run just before it runs, so two processes share the work
                if db.claim([spec.hash], owner):
                    bar.set_postfix_str(f"fitting {_label(spec)}")  # it says something meanwhile
                    return True
                skipped.append(spec.hash)
                return False

            results = _serial(todo, claimed)
        bar = tqdm(
            total=len(specs),
            initial=len(specs) - len(todo),
            desc=f"study {cfg.name}",
            unit="run",
            disable=not progress,
        )
        executed = 0
        for res in results:
            spec = res["spec"]
            db.add_run(
                spec.hash,
                spec.study,
                {
                    **spec.to_dict(),
                    "tags": res["tags"],
                    "orders": res["orders"],
                    "compile_seconds": res["compile_seconds"],
                    "position": position[spec.hash],
                    "status": res.get("status", "ok"),
                    **({"error": res["error"]} if "error" in res else {}),
                },
                res["rows"],
                res["artifacts"],
                res["fit_seconds"],
                res["predict_seconds"],
                res["warnings"],
            )
            executed += 1
            bar.set_postfix_str(f"done {_label(spec)}", refresh=False)
            bar.update()
        bar.close()
        out = db.results(hashes=[s.hash for s in specs]) if collect else pd.DataFrame()
        out.attrs["executed"] = executed
        out.attrs["failed"] = sorted(db.failed() & {s.hash for s in specs})
        out.attrs["claimed_elsewhere"] = sorted(set(skipped) - db.finished())
        return out
    finally:
        db.release(owner)
        if owned:
            db.close()
