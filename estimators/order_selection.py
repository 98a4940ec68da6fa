"""Choosing ARX orders and delays, like MATLAB's ``arxstruc`` / ``selstruc`` / ``delayest``.

:func:`select_order` fits every (na, nb, nk) of a grid on the same rows of the
estimation data and ranks them by an information criterion (AIC, BIC, MDL,
FPE) or by the one-step prediction loss on separate validation data.
:func:`estimate_delay` estimates the dead time of each input-output pair.
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from estimators.arx import ARX
from sysid.data import IOData, as_experiments
from sysid.exceptions import (
    IdentifiabilityWarning,
    IllConditionedWarning,
    RankDeficientRegressorError,
    RankDeficientWarning,
    UnstableModelWarning,
)
from sysid.model_selection import simulation_loss_db

__all__ = ["CRITERIA", "OrderSelection", "estimate_delay", "select_order"]

CRITERIA = ("aic", "bic", "mdl", "fpe", "loss", "validation", "simulation")


def _grid(name: str, values: int | Iterable[int]) -> list[int]:
    vals = [values] if isinstance(values, (int, np.integer)) else list(values)
    if not vals:
        raise ValueError(f"{name} is empty; give an int or a range of orders")
    for v in vals:
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 0:
            raise ValueError(f"{name} must hold non-negative integers; got {v!r}")
    return [int(v) for v in vals]


def _trim(experiments: Sequence[IOData], skip: int) -> list[IOData]:
    """Drop ``skip`` leading samples so every candidate uses the same regressor rows."""
    return [e[skip:] if skip else e for e in experiments]


@dataclass
class OrderSelection:
    """Outcome of :func:`select_order`.

    Parameters
    ----------
    table : DataFrame
        One row per candidate (na, nb, nk): parameter count, loss, AIC, BIC,
        FPE, MDL, the spectral radius (largest pole |z|; the model is
        unstable when it is 1 or more), the validation losses when validation
        data were given, and a note: rank-deficient candidates (fitted by the
        minimum-norm solution), ill-conditioned, unstable and unidentifiable
        ones — noted here instead of warned once per candidate. Unstable
        candidates are chosen only when no candidate is stable.
    criterion : str
        The criterion the candidates were ranked by.
    best : dict
        ``{"na": .., "nb": .., "nk": ..}`` of the chosen candidate.
    best_estimator : ARX
        That candidate refitted on all of the estimation data.
    """

    table: pd.DataFrame
    criterion: str
    best: dict[str, int]
    best_estimator: ARX

    def __repr__(self) -> str:
        return f"OrderSelection(criterion={self.criterion!r}, best={self.best})"


def select_order(
    data: IOData | Sequence[IOData],
    na: int | Iterable[int] = range(1, 6),
    nb: int | Iterable[int] = range(1, 6),
    nk: int | Iterable[int] = 1,
    *,
    criterion: str = "bic",
    validation: IOData | Sequence[IOData] | None = None,
    structure: str = "full",
    strict: bool = False,
) -> OrderSelection:
    """Fit ARX models over a grid of orders and pick the best by ``criterion``.

    Parameters
    ----------
    data : IOData or sequence
        Estimation data.
    na, nb, nk : int or iterable of int
        Candidate orders (each applies to every channel pair).
    criterion : {"aic", "bic", "mdl", "fpe", "loss", "validation", "simulation"}
        ``validation`` ranks by ``det`` of the one-step prediction-error
        covariance on ``validation`` data (MATLAB ``arxstruc``);
        ``simulation`` by the free-run simulation error on them (dB, what
        MATLAB ``compare`` shows); ``loss`` by the estimation loss, which
        always prefers the largest model.
    validation : IOData or sequence, optional
        Validation data; required for ``criterion="validation"`` and
        ``"simulation"``.
    structure : {"full", "diagonal"}
    strict : bool
        Leave rank-deficient candidates out (as ``ARX(strict=True)`` refuses
        them) instead of fitting their minimum-norm solution.

    Returns
    -------
    OrderSelection
        The table of candidates, the chosen orders and the chosen model refitted.

    Raises
    ------
    ValueError
        An unknown criterion, a validation criterion without validation data, an
        empty or negative grid, or no candidate that could be fitted.

    Notes
    -----
    All candidates are fitted on the same regressor rows (those of the largest
    k0), so losses and criteria are comparable.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {list(CRITERIA)}; got {criterion!r}")
    if criterion in ("validation", "simulation") and validation is None:
        raise ValueError(f"criterion={criterion!r} needs validation= data")
    exps = as_experiments(data)
    val_exps = as_experiments(validation, "validation") if validation is not None else None
    grid = list(itertools.product(_grid("na", na), _grid("nb", nb), _grid("nk", nk)))
    k0_max = max(max(a, k + b - 1, 0) for a, b, k in grid)
    rows = [_candidate_row(exps, val_exps, a, b, k, k0_max, structure, strict) for a, b, k in grid]
    table = pd.DataFrame(rows)
    best = _best_orders(table, criterion)
    best_est = ARX(
        na=best["na"], nb=best["nb"], nk=best["nk"], structure=structure, strict=strict
    ).fit(exps)  # the chosen model's own warnings, once
    cols = ["na", "nb", "nk", "n_params", "loss", "aic", "bic", "fpe", "mdl", "spectral_radius"]
    if val_exps is not None:
        cols += ["validation", "simulation"]
    table = table.reindex(columns=[*cols, "note"])
    return OrderSelection(table=table, criterion=criterion, best=best, best_estimator=best_est)


def _candidate_row(
    exps: list[IOData],
    val_exps: list[IOData] | None,
    a: int,
    b: int,
    k: int,
    k0_max: int,
    structure: str,
    strict: bool,
) -> dict[str, Any]:
    """The table row of candidate ARX(a, b, k), fitted on the rows after ``k0_max``.

    Its criteria, spectral radius and notes, and with validation data its
    validation losses; a candidate with no parameters, or rank-deficient
    under ``strict``, gets only a note.
    """
    row: dict[str, Any] = {"na": a, "nb": b, "nk": k, "note": ""}
    if a + b == 0:
        row["note"] = "no parameters"
        return row
    k0 = max(a, k + b - 1, 0)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            model = ARX(na=a, nb=b, nk=k, structure=structure, strict=strict).fit(
                _trim(exps, k0_max - k0)
            )
    except RankDeficientRegressorError as exc:
        row["note"] = f"rank-deficient ({str(exc).split(',')[0]})"
        return row
    row["note"] = _notes(caught, model)
    res = model.result_
    row.update(
        n_params=res.n_params, loss=res.loss, aic=res.aic, bic=res.bic, fpe=res.fpe,
        mdl=res.mdl, spectral_radius=model.spectral_radius_,
    )  # fmt: skip
    if val_exps is not None:
        row.update(_validation_losses(model, val_exps, k0))
    return row


def _notes(caught: list[warnings.WarningMessage], model: ARX) -> str:
    """A candidate's warnings as its table note; any other warning is passed on unchanged."""
    notes = []
    for w in caught:
        if issubclass(w.category, RankDeficientWarning):
            res0 = model.result_
            rank = min(g[2].rank for g in res0.groups)
            notes.append(f"rank-deficient (rank {rank}): minimum-norm")
        elif issubclass(w.category, IllConditionedWarning):
            cond = max(model.result_.condition_numbers)
            notes.append(f"ill-conditioned (condition number {cond:.3g})")
        elif issubclass(w.category, UnstableModelWarning):
            notes.append(f"unstable (|z| = {model.spectral_radius_:.4g})")
        elif issubclass(w.category, IdentifiabilityWarning):
            notes.append("unidentifiable inputs")
        else:  # anything else is the caller's business: pass it on unchanged
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return "; ".join(dict.fromkeys(notes))


def _validation_losses(model: ARX, val_exps: list[IOData], k0: int) -> dict[str, float]:
    """``det`` of the one-step error covariance on the validation data, and the simulation loss."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnstableModelWarning)
        err = [e.y[k0:] - model.predict(e, horizon=1)[k0:] for e in val_exps]
    e_all = np.vstack(err)
    return {
        "validation": float(np.linalg.det(e_all.T @ e_all / e_all.shape[0])),
        "simulation": simulation_loss_db(model, val_exps),
    }


def _best_orders(table: pd.DataFrame, criterion: str) -> dict[str, int]:
    """The orders of the candidate of lowest ``criterion``; unstable ones only if all are."""
    score_col = "loss" if criterion == "loss" else criterion
    if score_col not in table or table[score_col].isna().all():
        raise ValueError(
            "no candidate order could be fitted; see the notes: "
            + "; ".join(sorted(set(table["note"]) - {""}))
        )
    ranked = table[np.isfinite(table[score_col].astype(float))]
    stable = ranked[ranked["spectral_radius"] < 1.0]
    best_row = (stable if len(stable) else ranked).sort_values(score_col, kind="mergesort").iloc[0]
    return {"na": int(best_row["na"]), "nb": int(best_row["nb"]), "nk": int(best_row["nk"])}


def estimate_delay(
    data: IOData | Sequence[IOData],
    na: int = 2,
    nb: int = 2,
    nk: Iterable[int] = range(0, 11),
) -> pd.DataFrame:
    """Dead time (samples) of every input-output pair, like MATLAB ``delayest``.

    For output i and input m, single-input ARX(na, nb, nk) models of y_i on
    u_m are fitted for each candidate nk on common rows; the delay is the nk
    of smallest loss.

    Parameters
    ----------
    data : IOData or sequence of IOData
        Estimation data.
    na : int, default 2
        Order of the A polynomial of each single-input model.
    nb : int, default 2
        Number of B coefficients of each single-input model.
    nk : iterable of int, default range(0, 11)
        Candidate delays, samples.

    Returns
    -------
    DataFrame
        Delays in samples, index outputs, columns inputs.
    """
    exps = as_experiments(data)
    nks = _grid("nk", nk)
    k0_max = max(max(na, k + nb - 1) for k in nks)
    first = exps[0]
    out = pd.DataFrame(0, index=list(first.output_names), columns=list(first.input_names))
    for yname in first.output_names:
        for uname in first.input_names:
            pair = [e.select(inputs=[uname], outputs=[yname]) for e in exps]
            losses = []
            for k in nks:
                k0 = max(na, k + nb - 1)
                try:
                    m = ARX(na=na, nb=nb, nk=k).fit(_trim(pair, k0_max - k0))
                    losses.append(m.result_.loss)
                except RankDeficientRegressorError:
                    losses.append(np.inf)
            out.loc[yname, uname] = nks[int(np.argmin(losses))]
    out.index.name = "output"
    out.columns.name = "input"
    return out
