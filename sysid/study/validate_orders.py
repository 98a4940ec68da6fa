"""Checking a study's estimator orders against its plants and its data, before anything runs.

One job: say, without data, whether each estimator's orders can be fitted on
what the study gives it — the samples of each dataset (:func:`samples`), the
hyperparameters that count samples (tag ``order_params``) shorter than the
data, every output of every plant left something to fit, and no output given
as many parameters as the shortest training set leaves regressor rows. The
sizes come from the estimator's own structure code (``_output_orders``,
``_make_structure``; an order search's candidates) on the plant's channels, so
nothing here knows an estimator. :func:`sysid.study.validate.validate` calls
:func:`check_orders`; errors are :class:`~sysid.study.schema.ConfigError`.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import TYPE_CHECKING

from sysid import registry
from sysid.study.schema import ConfigError
from sysid.tags import get_tags

if TYPE_CHECKING:
    from sysid.estimator import Estimator
    from sysid.study.config import DesignSpec, EstimatorSpec, StudyConfig

__all__ = ["check_orders", "samples"]

#: Per output, its free parameters and the samples its regressor needs before its first row.
Sizes = list[tuple[int, int]]


def samples(cfg: StudyConfig, d: DesignSpec | None, part: int = 0) -> int:
    """Samples of a designed input ``d`` (default: half the record, as the runs make it), or
    (None) of the waves' training (0) or test (1) part ([data] duration, dt, split)."""
    if d is not None:
        return round((d.duration or 0.5 * cfg.data.duration) / cfg.data.dt)
    n_total, split = round(cfg.data.duration / cfg.data.dt), cfg.data.split
    n_train = split if isinstance(split, int) else round(split * n_total)
    return (n_train, n_total - n_train)[part]


def check_orders(cfg: StudyConfig, e: EstimatorSpec, est: Estimator, at: str) -> None:
    """The orders of estimator ``e`` (made as ``est``) against the study's plants and data."""
    mine = [p for p in cfg.protocols if e.protocols is None or p.name in e.protocols]
    fit = min((samples(cfg, p.design), f"[protocols.{p.name}]") for p in mine)
    _lengths(cfg, e, est, at, fit)
    _structure(cfg, e, est, at, fit)


def _lengths(
    cfg: StudyConfig, e: EstimatorSpec, est: Estimator, at: str, fit: tuple[int, str]
) -> None:
    """The hyperparameters that count samples (tag ``order_params``) against the data: shorter
    than half the shortest training set the estimator trains on, and than every test set."""
    scores = [(samples(cfg, t.design, 1), f"[tests.{t.name}]") for t in cfg.tests]
    (n_fit, where_fit), (n_score, score), dt = fit, min(scores), cfg.data.dt
    for name in get_tags(est).order_params:
        value = e.params.get(name)
        values = [value] if isinstance(value, int) and not isinstance(value, bool) else (
            [v for v in value if isinstance(v, int)] if isinstance(value, list) else []
        )  # fmt: skip
        if any(v >= n_fit // 2 for v in values):
            raise ConfigError(
                f"{at} {name} = {value!r} is not shorter than half the training data "
                f"({n_fit} samples at dt = {dt:g} s, {where_fit})"
            )
        if any(v >= n_score for v in values):
            raise ConfigError(
                f"{at} {name} = {value!r} is not shorter than the test data of {score} "
                f"({n_score} samples at dt = {dt:g} s): nothing would be left to score"
            )


def _structure(
    cfg: StudyConfig, e: EstimatorSpec, est: Estimator, at: str, fit: tuple[int, str]
) -> None:
    """Orders that leave an output of a plant nothing to fit (``na = 0, nb = 0``), or more
    parameters than the shortest training set leaves rows, refused as the estimator's fit
    would refuse them on that plant's channels."""
    keys = {*get_tags(est).order_params, "order_params"}
    given = ", ".join(f"{k} = {v!r}" for k, v in e.params.items() if k in keys)
    for plant in cfg.plants:
        built = plant.build()
        inputs, outputs = list(built.input_names), list(built.output_names)
        on = f"on plant {plant.name!r} ({len(outputs)} outputs, {len(inputs)} inputs)"
        reason = _empty_output(est, inputs, outputs)
        if reason is not None:
            raise ConfigError(
                f"{at} {given or 'the default orders'} cannot be fitted {on}: {reason}; "
                "valid: orders of the plant's channels that give every output a parameter"
            )
        reason = _too_few_rows(est, inputs, outputs, fit[0])
        if reason is not None:
            raise ConfigError(
                f"{at} {given or 'the default orders'} cannot be fitted {on} on the shortest "
                f"training set it fits on, {fit[1]} ({fit[0]} samples at dt = "
                f"{cfg.data.dt:g} s): {reason}; valid: fewer parameters per output than rows "
                "(lower orders), or longer training data"
            )


def _candidates(est: Estimator) -> list[tuple[int, Estimator | str]] | None:
    """An order search's candidates (each made, or why it cannot be); None: not a search."""
    search = getattr(est, "_candidate_params", None)
    if not callable(search):
        return None
    out: list[tuple[int, Estimator | str]] = []
    for n in [int(n) for n in getattr(est, "orders", ())]:
        try:
            out.append((n, registry.create(getattr(est, "estimator", ""), **search(n))))
        except (TypeError, ValueError) as exc:  # this candidate fails; the search goes on
            out.append((n, str(exc)))
    return out


def _empty_output(est: Estimator, inputs: list[str], outputs: list[str]) -> str | None:
    """Why ``est`` cannot be fitted on a plant with these channels (None: it can), by its own
    structure code (``_output_orders``, ``_make_structure``; an order search's candidates)."""
    candidates = _candidates(est)
    if candidates is not None:  # an order search: every candidate it would fit
        reasons = [m if isinstance(m, str) else _empty_output(m, inputs, outputs)
                   for _, m in candidates]  # fmt: skip
        orders = [n for n, _ in candidates]
        return None if not reasons or None in reasons else f"every order of {orders}: {reasons[0]}"
    try:
        output_orders = getattr(est, "_output_orders", None)
        if callable(output_orders):
            found = output_orders(len(outputs), len(inputs))
            empty = [name for name, o in zip(outputs, found, strict=False) if o.n_params == 0]
            return f"output {empty[0]!r} has no parameters" if empty else None
        make, auto = getattr(est, "_make_structure", None), getattr(est, "_auto", None)
        if callable(make) and not (callable(auto) and auto()):  # automatic orders: searched
            make(SimpleNamespace(input_names=inputs, output_names=outputs))
    except (TypeError, ValueError) as exc:
        return str(exc)
    return None


def _sizes(est: Estimator, inputs: list[str], outputs: list[str]) -> Sizes | None:
    """Per output, the parameters and the regressor's largest lag, by the estimator's structure
    code (None: it has none, or its orders are chosen when fitted)."""
    output_orders = getattr(est, "_output_orders", None)
    if callable(output_orders):  # every output's model, from its own first sample on
        found = output_orders(len(outputs), len(inputs))
        lag = max(o.n_initial for o in found)
        if getattr(est, "initial_condition", None) == "zero":  # no initial conditions estimated
            lag = 0
        return [(int(o.n_params), int(lag)) for o in found]
    make, auto = getattr(est, "_make_structure", None), getattr(est, "_auto", None)
    if callable(make) and not (callable(auto) and auto()):
        struct = make(SimpleNamespace(input_names=inputs, output_names=outputs))
        return [(int(struct.free[:, i].sum()), int(struct.k0)) for i in range(len(outputs))]
    return None


def _too_few_rows(est: Estimator, inputs: list[str], outputs: list[str], n: int) -> str | None:
    """Why ``n`` training samples leave an output of ``est`` as many parameters as rows or more
    (rows: the samples less the regressor's largest lag), or None when they do not."""
    candidates = _candidates(est)
    if candidates is not None:  # a search fits each candidate on the start of the data
        fraction = float(getattr(est, "validation_fraction", 0.0))
        cut = n - max(1, round(fraction * n))
        reasons = [m if isinstance(m, str) else _too_few_rows(m, inputs, outputs, cut)
                   for _, m in candidates]  # fmt: skip
        orders = [n for n, _ in candidates]
        return None if not reasons or None in reasons else (
            f"every order of {orders} (each fitted on its first {cut} samples): {reasons[0]}"
        )  # fmt: skip
    try:
        sizes = _sizes(est, inputs, outputs)
    except (TypeError, ValueError):  # refused by the structure check, or nothing to say
        return None
    for name, (params, lag) in zip(outputs, sizes or (), strict=False):
        if max(0, n - lag) <= params:
            return (
                f"output {name!r} has {params} parameters and the {n} samples less the largest "
                f"lag ({lag}) leave {max(0, n - lag)} rows"
            )
    return None
