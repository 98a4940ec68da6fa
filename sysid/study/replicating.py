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
  the ``clean`` accelerations. The iteration stops as a lab stops it: at the
  first iteration whose measured error is within the tolerance on every
  table (``stop_on_growth=False``: a model that does not get there runs
  every iteration, so divergence shows), or at a drive the plant refuses
  (after the back-off at half gain); the later iterations repeat the
  stopped drive's scores, so every model has a score at every iteration.
* ``split = "final"``: ``iterations_to_tolerance`` (the iteration it stopped
  at the tolerance, measured; +inf when none), ``crosstalk_db`` (what the
  other tables' drives alone put on this one: mostly the plant's own
  coupling), ``band_floor_db`` (the target's energy outside the band the
  model is inverted in, dB rel the table's target:
  :func:`~sysid.replication.band_floor_db`) and ``true_same_band_db`` (the
  clean error, dB, of the plant's own model inverted in *this model's band*
  with the same gain, stop, noise and seed, at its last iteration: what an
  exact inverse achieves under the same mask), with the outcome
  (:attr:`~sysid.replication.ReplicationResult.outcome`) as their note. A
  model that cannot be inverted (an unstable model has no linearisation) or
  whose first drive the plant refuses has only these rows, NaN, and the
  reason in the note. A plant without a reference model has no
  ``true_same_band_db``.

The identified model is inverted where its training inputs excited the table
and also wherever the target holds its energy (the union of the two bands)
(:meth:`~sysid.replication.ModelResponse.from_estimator` with the target), so
the target lies inside its band.
"""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

import numpy as np

from sysid import experiments
from sysid.exceptions import PlantLimitError
from sysid.replication import ModelResponse, ReplicationResult, band_floor_db, replicate
from sysid.study.datasets import cached, plant_of, reference_of, run_config, wave_key
from sysid.study.results import Score

if TYPE_CHECKING:
    from sysid.data import IOData
    from sysid.estimator import Estimator
    from sysid.study.config import ReplicationSpec
    from sysid.study.plan import RunSpec

__all__ = ["MODE", "SAME_BAND", "model_scores", "reference_scores", "target"]

#: The ``mode`` of a replication score.
MODE = "replication"
#: Seconds of white noise a nonlinear model simulates to be linearised (its H1 estimate).
LINEARISATION_S = 40.0
#: The metrics of a :class:`~sysid.replication.ReplicationMetrics`, as scores name them.
METRICS = ("rms_db", "correlation", "peak_error_pct", "spectrum_error_db")
#: The metric of the true model's clean error, inverted in a model's band (module docstring).
SAME_BAND = "true_same_band_db"
#: The true model's runs in a band, kept per plant, noise, seed, target and band.
_SAME_BAND: dict[str, ReplicationResult | str] = {}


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
    rep: ReplicationSpec, names: tuple[str, ...], result: ReplicationResult | None, note: str,
    band: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[Score]:  # fmt: skip
    """The ``final`` rows (module docstring); ``band``: the band's floor and the true model's
    error in the band, per table (dB)."""
    reached = None if result is None else result.iterations_to(rep.tolerance_db)
    to_tol = np.nan if result is None else (np.inf if reached is None else float(reached))
    out = []
    for i, name in enumerate(names):
        cross = np.nan
        if result is not None:
            others = [v for j, v in enumerate(result.crosstalk_db[i]) if j != i]
            cross = float(np.nanmax(others)) if np.isfinite(others).any() else np.nan
        head = (rep.name, rep.wave, "final")
        out += [
            Score(*head, "measured", name, MODE, "iterations_to_tolerance", to_tol, note),
            Score(*head, "clean", name, MODE, "crosstalk_db", cross, note),
        ]
        if band is not None:
            out += [
                Score(*head, "clean", name, MODE, "band_floor_db", float(band[0][i]), note),
                Score(*head, "clean", name, MODE, SAME_BAND, float(band[1][i]), note),
            ]
    return out


def _run(spec: RunSpec, rep: ReplicationSpec, goal: np.ndarray, model: ModelResponse
         ) -> ReplicationResult:  # fmt: skip
    """The drive iteration of ``model`` on the run's plant, stopped at the tolerance."""
    return replicate(plant_of(spec), goal, spec.data.dt, model, iterations=rep.iterations,
                     gain=rep.gain, tolerance_db=rep.tolerance_db, snr_db=spec.snr_db,
                     seed=spec.seed, stop_early=True, stop_on_growth=False)  # fmt: skip


def _same_band(
    spec: RunSpec, rep: ReplicationSpec, goal: np.ndarray, model: ModelResponse
) -> tuple[np.ndarray, np.ndarray] | None:
    """The floor of ``model``'s band and the true model's clean error at its last iteration,
    inverted in that band with the run's settings, per table (dB); None without a true model."""
    reference = plant_of(spec).reference_model()
    if reference is None:
        return None
    truth = ModelResponse.from_plant(reference.plant, spec.data.dt, "true model")
    known = model.known_at(truth.freqs)
    key = "|".join(map(repr, (spec.plant, spec.data, spec.snr_db, spec.seed, rep)))
    key += hashlib.sha256(np.packbits(known).tobytes()).hexdigest()
    if key not in _SAME_BAND:
        if len(_SAME_BAND) > 64:
            _SAME_BAND.clear()
        try:
            _SAME_BAND[key] = _run(spec, rep, goal, truth.in_band_of(model))
        except (ValueError, PlantLimitError) as exc:
            _SAME_BAND[key] = str(exc)
    result = _SAME_BAND[key]
    ny = goal.shape[1]
    error = np.full(ny, np.nan) if isinstance(result, str) else result.clean_errors_db[-1]
    return band_floor_db(model, goal, spec.data.dt), error


def _scores(
    spec: RunSpec, rep: ReplicationSpec, goal: np.ndarray, model: ModelResponse | str
) -> list[Score]:
    """The scores of one target ``goal`` (module docstring); ``model`` a reason when there is
    none."""
    plant = plant_of(spec)
    names = tuple(plant.output_names[: goal.shape[1]])
    if isinstance(model, str):
        return _final_scores(rep, names, None, f"no model to invert: {model}")
    band = _same_band(spec, rep, goal, model)
    try:
        result = _run(spec, rep, goal, model)
    except (ValueError, PlantLimitError) as exc:
        return _final_scores(rep, names, None, f"refused: {exc}", band)
    return _iteration_scores(rep, result) + _final_scores(rep, names, result, result.outcome,
                                                          band)  # fmt: skip


def model_scores(spec: RunSpec, estimator: Estimator, trained_on: IOData) -> list[Score]:
    """The replication scores of a fitted estimator on every target of its run; it is inverted
    only where its training data ``trained_on`` excited the plant or the target holds its
    energy."""
    out: list[Score] = []
    for rep in spec.replications:
        goal = target(spec, rep)
        try:
            model: ModelResponse | str = ModelResponse.from_estimator(
                estimator, spec.data.dt, name=spec.name, seed=spec.seed,
                amplitude=float(np.sqrt(np.mean(goal**2))), duration=LINEARISATION_S,
                trained_on=trained_on, target=goal,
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
