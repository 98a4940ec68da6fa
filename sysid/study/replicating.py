"""A run's drive iterations: every model of a study drives its plant to replicate the targets.

For each ``[replication.NAME]`` target of a run
(:class:`~sysid.study.config.ReplicationSpec`) the run's model becomes the
frequency response a drive iteration inverts
(:class:`~sysid.replication.ModelResponse`: an estimator's own, or its
linearisation at the target's rms from :data:`LINEARISATION_S` s of white
noise; the plant's reference model's; the
identity's Ĥ = I for ŷ = u, the drive that is the target itself), and
:func:`sysid.replication.replicate` iterates the drives of the run's plant
with the run's sensor noise and seed.

The scores are :class:`~sysid.study.results.Score` rows with ``mode =
"replication"``, ``test`` the target's name, ``wave`` its wave and ``output``
the table:

* ``split = "iteration k"`` for k = 0 … ``iterations``: every metric of
  :class:`~sysid.replication.ReplicationMetrics` against the ``measured`` and
  the ``clean`` accelerations. Every iteration is run (no early stop at the
  tolerance, so divergence shows); only a drive the plant refuses (after the
  back-off at half gain) ends it, and the later iterations then repeat the
  last admitted drive's scores: every model has a score at every iteration.
* ``split = "final"``: ``iterations_to_tolerance`` (the first iteration at the
  tolerance on every table, measured; +inf when none) and ``crosstalk_db``
  (what the other tables' drives alone put on this one), with the outcome
  (:attr:`~sysid.replication.ReplicationResult.outcome`) as their note. A
  model that cannot be inverted (an unstable model has no linearisation) or
  whose first drive the plant refuses has only these rows, NaN, and the
  reason in the note.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from sysid import experiments
from sysid.exceptions import PlantLimitError
from sysid.replication import ModelResponse, ReplicationResult, replicate
from sysid.study.datasets import cached, plant_of, reference_of, run_config, wave_key
from sysid.study.results import Score

if TYPE_CHECKING:
    from sysid.data import IOData
    from sysid.estimator import Estimator
    from sysid.study.config import ReplicationSpec
    from sysid.study.plan import RunSpec

__all__ = ["MODE", "model_scores", "reference_scores", "target"]

#: The ``mode`` of a replication score.
MODE = "replication"
#: Seconds of white noise a nonlinear model simulates to be linearised (its H1 estimate).
LINEARISATION_S = 40.0
#: The metrics of a :class:`~sysid.replication.ReplicationMetrics`, as scores name them.
METRICS = ("rms_db", "correlation", "peak_error_pct", "spectrum_error_db")


def target(spec: RunSpec, rep: ReplicationSpec) -> np.ndarray:
    """The target accelerations (N, tables) of ``rep``: the study's wave data settings, the
    target's relation and duration, the run's seed (an artificial wave's realisation)."""
    delay = spec.data.delay if rep.delay is None else rep.delay
    cfg = run_config(spec, mode=rep.mode, duration=rep.duration, delay=delay)
    key = wave_key(spec, cfg, replication=rep.wave)
    return cached(key, lambda: experiments.wave_references(spec.wave(rep.wave), cfg)[0])


def _iteration_scores(rep: ReplicationSpec, result: ReplicationResult) -> list[Score]:
    names = result.table_names
    stopped = {it.index: it for it in result.iterations}
    kept = result.iterations[-1]
    out = []
    for k in range(rep.iterations + 1):
        it = stopped.get(k, kept)
        for target_name, m in (("measured", it.scores), ("clean", it.clean_scores)):
            for metric in METRICS:
                values = getattr(m, metric)
                for i, table in enumerate(names):
                    row = (f"iteration {k}", target_name, table, MODE, metric, float(values[i]))
                    out.append(Score(rep.name, rep.wave, *row, None))
    return out


def _final_scores(
    rep: ReplicationSpec, names: tuple[str, ...], result: ReplicationResult | None, note: str
) -> list[Score]:
    reached = None if result is None else result.iterations_to(rep.tolerance_db)
    to_tol = np.nan if result is None else (np.inf if reached is None else float(reached))
    out = []
    for i, name in enumerate(names):
        cross = np.nan
        if result is not None:
            others = [v for j, v in enumerate(result.crosstalk_db[i]) if j != i]
            cross = float(np.nanmax(others)) if np.isfinite(others).any() else np.nan
        out += [
            Score(rep.name, rep.wave, "final", "measured", name, MODE, "iterations_to_tolerance",
                  to_tol, note),
            Score(rep.name, rep.wave, "final", "clean", name, MODE, "crosstalk_db", cross, note),
        ]  # fmt: skip
    return out


def _scores(
    spec: RunSpec, rep: ReplicationSpec, goal: np.ndarray, model: ModelResponse | str
) -> list[Score]:
    """The scores of one target ``goal`` (module docstring); ``model`` a reason when there is
    none."""
    plant = plant_of(spec)
    names = tuple(plant.output_names[: goal.shape[1]])
    if isinstance(model, str):
        return _final_scores(rep, names, None, f"no model to invert: {model}")
    try:
        result = replicate(plant, goal, spec.data.dt, model, iterations=rep.iterations,
                           gain=rep.gain, tolerance_db=rep.tolerance_db, snr_db=spec.snr_db,
                           seed=spec.seed, stop_early=False)  # fmt: skip
    except (ValueError, PlantLimitError) as exc:
        return _final_scores(rep, names, None, f"refused: {exc}")
    return _iteration_scores(rep, result) + _final_scores(rep, names, result, result.outcome)


def model_scores(spec: RunSpec, estimator: Estimator, trained_on: IOData) -> list[Score]:
    """The replication scores of a fitted estimator on every target of its run; it is inverted
    only where its training data ``trained_on`` excited the plant."""
    out: list[Score] = []
    for rep in spec.replications:
        goal = target(spec, rep)
        try:
            model: ModelResponse | str = ModelResponse.from_estimator(
                estimator, spec.data.dt, name=spec.name, seed=spec.seed,
                amplitude=float(np.sqrt(np.mean(goal**2))), duration=LINEARISATION_S,
                trained_on=trained_on,
            )  # fmt: skip
        except ValueError as exc:
            model = str(exc)
        out += _scores(spec, rep, goal, model)
    return out


def reference_scores(spec: RunSpec) -> list[Score]:
    """The replication scores of a reference run: the plant's own model, or Ĥ = I."""
    out: list[Score] = []
    plant = plant_of(spec)
    for rep in spec.replications:
        if spec.is_identity:
            n = len(plant.input_names)
            freqs = np.array([0.0, 0.5 / spec.data.dt])
            model = ModelResponse(spec.name, freqs, np.tile(np.eye(n, dtype=complex), (2, 1, 1)),
                                  "ŷ = u: the drive is the target")  # fmt: skip
        else:
            model = ModelResponse.from_plant(reference_of(spec).plant, spec.data.dt, spec.name)
        out += _scores(spec, rep, target(spec, rep), model)
    return out
