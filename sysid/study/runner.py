"""Running a study: plan its runs, claim those not yet stored, execute them, store each.

:func:`run_study` is the orchestration; each step has its module:

==========================  ===================================================
step                        module
==========================  ===================================================
configuration → runs        :mod:`sysid.study.plan` (:func:`~sysid.study.plan.expand`)
a run's datasets            :mod:`sysid.study.datasets`
one run → its result        :mod:`sysid.study.execution`
where runs execute          :mod:`sysid.study.backends` (serial, joblib, Dask)
results → the store         :mod:`sysid.study.store`
==========================  ===================================================

A run already in the store is skipped, so an interrupted study resumes where
it stopped (a run the store cannot vouch for — its rows changed after it was
stored — is run again and replaced, with a warning). Before it runs anything
a study records its plan in the store (every run of its configuration), so
that a report from the store alone can say what it lacks. An interrupted
study (Ctrl-C, SIGTERM) raises :class:`StudyInterrupted`, saying how many
runs are stored and that the same call resumes. Runs are **claimed** before
they run: two study processes on one store share the work and never run one
run twice. The calling process writes each finished run to the store in one
transaction, and a progress bar says what is being fitted (serially) or done.
"""

from __future__ import annotations

import dataclasses
import os
import uuid
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pandas as pd

from sysid.progress import ProgressEvent
from sysid.study import backends
from sysid.study.config import StudyConfig
from sysid.study.plan import RunSpec, expand
from sysid.study.results import RunResult
from sysid.study.store import ResultsStore, ResultsStoreError

__all__ = ["StudyInterrupted", "run_study", "usable_jobs"]


class StudyInterrupted(KeyboardInterrupt):
    """A study stopped by Ctrl-C or SIGTERM: every finished run is stored; the message says how
    many, and that running the same study again resumes."""


def usable_jobs(n_jobs: int, runs: int) -> int:
    """The worker processes a study of ``runs`` runs can use: ``n_jobs`` (-1: every core), at
    most one per core and one per run; a request beyond the cores is cut with a warning."""
    cores = os.cpu_count() or 1
    if n_jobs == -1:
        n_jobs = cores
    if n_jobs < 1:
        raise ValueError(f"n_jobs must be a positive number of worker processes or -1 (all "
                         f"cores); got {n_jobs}")  # fmt: skip
    if n_jobs > cores:
        warnings.warn(
            f"n_jobs = {n_jobs} asks for more worker processes than this machine's {cores} "
            f"cores; the study uses {min(cores, max(runs, 1))}",
            RuntimeWarning,
            stacklevel=3,
        )
    return max(1, min(n_jobs, cores, runs))


@dataclasses.dataclass
class _Plan:
    """The runs of a study and what this process is to do of them."""

    runs: list[RunSpec]
    todo: list[RunSpec]
    retry: set[str]
    owner: str
    skipped: list[str] = dataclasses.field(default_factory=list)


def _plan(runs: list[RunSpec], db: ResultsStore, retry_failed: bool, owner: str) -> _Plan:
    mine = {s.hash for s in runs}
    study = runs[0].study if runs else None
    if study is not None and (dropped := db.drop_orphan_rows(study)):
        warnings.warn(
            f"{db.path}: {dropped} result rows of study {study!r} belonged to no stored run "
            "(an entry deleted, or rows added by hand) and were removed",
            RuntimeWarning,
            stacklevel=3,
        )
    refused = {r.config_hash: r for r in db.refused(study) if r.config_hash in mine}
    if refused:
        warnings.warn(
            f"{db.path}: {len(refused)} stored run(s) do not match their digest and are run "
            "again: " + "; ".join(r.text() for r in list(refused.values())[:3]),
            RuntimeWarning,
            stacklevel=3,
        )
    done = db.finished(include_failed=not retry_failed) - set(refused)
    retry = (db.failed() if retry_failed else set()) | set(refused)
    return _Plan(runs, [s for s in runs if s.hash not in done], retry, owner)


def _longest_first(todo: list[RunSpec]) -> list[RunSpec]:
    """The runs in the order workers should take them: those that train by epochs (tag
    ``training_curve``, the long ones) first, the most epochs first, then the rest in order —
    so that no long fit starts last and leaves a worker idle (the store keeps the plan's order)."""
    from sysid import registry
    from sysid.study.config import EstimatorSpec
    from sysid.tags import get_tags

    cost: dict[str, float] = {}
    for spec in todo:
        model = spec.model
        if isinstance(model, EstimatorSpec) and model.name not in cost:
            est = registry.create(model.type, **model.params.to_dict())
            epochs = getattr(est, "epochs", 1)
            cost[model.name] = float(epochs) if get_tags(est).training_curve else 0.0
    order = {id(s): i for i, s in enumerate(todo)}
    return sorted(todo, key=lambda s: (-cost.get(s.model.name, 0.0), order[id(s)]))


def _results(
    plan: _Plan,
    db: ResultsStore,
    jobs: int,
    scheduler: str | None,
    bar: Any,
    on_progress: backends.OnProgress | None,
) -> Iterator[RunResult]:
    """The results of the runs this process claims, from the backend that fits the job."""
    if not scheduler:
        jobs = usable_jobs(jobs, len(plan.todo))
    if scheduler or not (jobs == 1 or len(plan.todo) <= 1):
        # a batch backend: claim every run now (another process gets none of them)
        got = set(db.claim([s.hash for s in plan.todo], plan.owner, again=plan.retry))
        plan.skipped += [s.hash for s in plan.todo if s.hash not in got]
        todo = _longest_first([s for s in plan.todo if s.hash in got])
        if scheduler:
            return backends.dask(todo, scheduler)
        return backends.joblib(todo, jobs, on_progress)

    def claimed(spec: RunSpec) -> bool:
        # serial: claim each run just before it runs, so two processes share the work
        if db.claim([spec.hash], plan.owner, again=plan.retry):
            bar.set_postfix_str(f"fitting {spec.label}")  # it says something meanwhile
            return True
        plan.skipped.append(spec.hash)
        return False

    return backends.serial(plan.todo, claimed, on_progress)


def _listener(bar: Any, on_progress: backends.OnProgress | None) -> backends.OnProgress:
    """Show each progress event on the bar, and pass it on to ``on_progress``."""

    def show(label: str, event: ProgressEvent) -> None:
        bar.set_postfix_str(f"fitting {label}: {event.text()}")  # refreshes the bar
        if on_progress is not None:
            on_progress(label, event)

    return show


def _store_each(results: Iterator[RunResult], plan: _Plan, db: ResultsStore, bar: Any) -> int:
    """Store each result as it comes (in its place in the plan); return how many."""
    position = {s.hash: i for i, s in enumerate(plan.runs)}
    executed = 0
    for result in results:
        record = dataclasses.replace(result.record, position=position[result.spec.hash])
        db.add_run(dataclasses.replace(result, record=record))
        db.heartbeat(plan.owner)  # the claims of a live study never expire
        executed += 1
        bar.set_postfix_str(f"done {result.spec.label}", refresh=False)
        bar.update()
    return executed


def _stopped(db: ResultsStore, runs: list[RunSpec], before: int, why: str) -> str:
    """What a stopped study says: how many of its runs are stored, and that it resumes."""
    try:
        stored = len(db.finished() & {s.hash for s in runs})
    except ResultsStoreError:
        return f"{why}; the same command resumes where it stopped"
    return (
        f"{why}: {stored} of the {len(runs)} runs of study {runs[0].study!r} are stored in "
        f"{db.path} ({stored - before} of them now); the same command resumes where it stopped"
    )


def run_study(
    cfg: StudyConfig,
    store: str | Path | ResultsStore,
    *,
    n_jobs: int | None = None,
    scheduler: str | None = None,
    progress: bool = True,
    collect: bool = True,
    retry_failed: bool = False,
    on_progress: backends.OnProgress | None = None,
) -> pd.DataFrame:
    """Run every run of ``cfg`` not yet in ``store``; return the study's tidy results.

    A run that raises is recorded as failed (status and error text, no rows)
    and the study goes on; ``sysid results list`` shows it, the report names
    it, and a rerun leaves it failed unless ``retry_failed``. The frame's
    ``attrs`` say how many ``runs`` the study has, how many were ``executed``
    now, which ``failed`` and which another process is running
    (``claimed_elsewhere``).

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
    on_progress : callable, optional
        Called as ``on_progress(run_label, event)`` with every progress event
        of a fit (:class:`sysid.progress.ProgressEvent`: an LSTM's epochs),
        serially or from the joblib workers (not from a Dask cluster); the
        progress bar shows the latest one either way.
    """
    from tqdm.auto import tqdm

    runs = expand(cfg)  # validates the configuration before the store is touched
    owned = not isinstance(store, ResultsStore)
    db = store if isinstance(store, ResultsStore) else ResultsStore(store)
    owner = uuid.uuid4().hex  # this process's claims on the runs it does
    before, bar = 0, None
    try:
        before = len(db.finished() & {s.hash for s in runs})
        db.record_plan(cfg.name, [(s.hash, s.label) for s in runs])
        plan = _plan(runs, db, retry_failed, owner)
        total = len(plan.runs)
        bar = tqdm(total=total, initial=total - len(plan.todo), desc=f"study {cfg.name}",
                   unit="run", disable=not progress)  # fmt: skip
        jobs = cfg.n_jobs if n_jobs is None else n_jobs
        listen = _listener(bar, on_progress) if progress or on_progress is not None else None
        executed = _store_each(_results(plan, db, jobs, scheduler, bar, listen), plan, db, bar)
        bar.close()
        hashes = [s.hash for s in plan.runs]
        elsewhere = sorted(set(plan.skipped) - db.finished())  # before the rows are read
        out = db.results(cfg.name, hashes=hashes) if collect else pd.DataFrame()
        out.attrs["runs"] = len(hashes)
        out.attrs["executed"] = executed
        out.attrs["failed"] = sorted(db.failed() & set(hashes))
        out.attrs["claimed_elsewhere"] = elsewhere
        return out
    except KeyboardInterrupt:  # Ctrl-C, SIGTERM (the command line): every finished run is kept
        if bar is not None:
            bar.close()
        raise StudyInterrupted(_stopped(db, runs, before, "interrupted")) from None
    except ResultsStoreError as exc:  # a full disk, a read-only file: what is stored is kept
        if "cannot write" not in str(exc):
            raise
        raise ResultsStoreError(_stopped(db, runs, before, str(exc))) from None
    finally:
        db.release(owner)
        if owned:
            db.close()
