"""The effort each estimator got in a study: the orders it searched and chose, its optimizer steps.

A comparison is fair only when every method is at its best: its order grid
reaches the order the data need, and a trained model's budget is stated. From
each run's configuration (``[estimators.NAME]``) and the orders it chose:
:func:`search_grid` reads the grid, :func:`orders_table` shows the choices per
training condition (a choice at the top of its grid marked), and
:func:`budget_table` puts every estimator's effort side by side.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from sysid import artifacts as art
from sysid.report.conditions import noise_label

__all__ = ["Iterations", "SearchGrid", "budget_table", "iterations", "orders_table", "search_grid"]


@dataclass(frozen=True)
class SearchGrid:
    """The orders a study let an estimator search, read from its configuration.

    ``names``: the order parameters searched (empty: none searched);
    ``top``: the largest candidate (None when the estimator's own range, not
    stated in the configuration, is searched); ``text``: how the page says it.
    """

    names: tuple[str, ...]
    top: int | None
    text: str

    def at_top(self, orders: Mapping[str, Any] | None) -> bool:
        """Whether a chosen ``orders`` sits at the top of the grid (in every searched order)."""
        if self.top is None or not self.names or not orders:
            return False
        chosen = [orders.get(n) for n in self.names]
        return all(isinstance(v, (int, np.integer)) and v >= self.top for v in chosen)


def search_grid(spec: Any) -> SearchGrid:
    """The :class:`SearchGrid` of an estimator spec (``[estimators.NAME]``).

    ``type = "order-search"``: its ``order_params`` over its ``orders``;
    ``"auto"`` orders (ARX): 1 to ``max_order``; a subspace or state-space
    model given no ``order``: its own validation range; else none searched.
    """
    params = dict(spec.params)
    if spec.type == "order-search":
        names = tuple(params.get("order_params", ()))
        orders = [int(o) for o in params.get("orders", ())]
        listed = ", ".join(map(str, orders))
        return SearchGrid(
            names, max(orders) if orders else None, f"{', '.join(names)} in {{{listed}}}"
        )
    auto = tuple(k for k, v in params.items() if v == "auto")
    if auto:
        top = params.get("max_order")
        text = f"{', '.join(auto)} in 1..{top}" if top else f"{', '.join(auto)}: automatic"
        return SearchGrid(auto, int(top) if top else None, text)
    if spec.type in ("n4sid", "ssest") and "order" not in params:
        return SearchGrid(("order",), None, "order: its own held-out validation")
    return SearchGrid((), None, "none (as configured)")


def orders_table(runs: pd.DataFrame, estimators: Sequence[str]) -> pd.DataFrame:
    """The orders each estimator chose, per training condition (rows) and estimator (columns).

    ``runs`` has a row per run with its ``orders`` (a mapping of order names to
    values, or None) and its ``run``. An order at the top of the estimator's
    search grid (:func:`search_grid`) is marked ``(top)``: the grid may not
    reach the order the data need. A condition repeated over noise draws lists
    each choice with how many draws made it (``na=4 nb=4 ×3; na=6 nb=6 ×2``),
    the most frequent first.
    """
    learned = runs[~runs["is_reference"]]
    rows = []
    for (plant, protocol, snr), g in learned.groupby(
        ["plant", "protocol", learned["snr_db"].map(noise_label)], sort=False
    ):
        row: dict[str, Any] = {"plant": plant, "protocol": protocol, "noise": snr}
        for est in estimators:
            r = g[g["estimator"] == est]
            grid = search_grid(r["run"].iloc[0].spec.model) if len(r) else None
            texts = [_orders_text(o, grid) for o in r["orders"]]
            counts = Counter(texts)
            ranked = sorted(counts, key=lambda t: (-counts[t], texts.index(t)))
            row[est] = (
                "; ".join(t if len(counts) == 1 else f"{t} ×{counts[t]}" for t in ranked) or "—"
            )
        rows.append(row)
    return pd.DataFrame(rows)


def _orders_text(orders: Mapping[str, Any] | None, grid: SearchGrid | None) -> str:
    """``na=4 nb=4 nk=1``, with ``(top)`` at the top of the grid; ``—`` without orders."""
    if not orders:
        return "—"
    text = " ".join(f"{k}={_order_text(v)}" for k, v in orders.items())
    return text + " (top)" if grid is not None and grid.at_top(orders) else text


@dataclass(frozen=True)
class Iterations:
    """An iterative estimator's optimiser iterations over its fits (the most of any output
    in each fit), and the limit it was given (None: not stated)."""

    per_fit: tuple[int, ...]
    limit: int | None


def iterations(
    read: Callable[..., Mapping[str, np.ndarray]], runs: pd.DataFrame, estimators: Sequence[str]
) -> dict[str, Iterations]:
    """Per estimator whose fits stored their iterations (:data:`sysid.artifacts.ITERATIONS`).

    ``read(config_hash, keys)`` reads those arrays of a run
    (:class:`~sysid.report.compute.ArtifactReader`).
    """
    out = {}
    keys = [art.ITERATIONS, art.ITERATION_LIMIT]
    for est in estimators:
        per_fit, limits = [], set()
        for h in runs[runs["estimator"] == est]["config_hash"]:
            stored = read(h, keys)
            if art.ITERATIONS in stored and len(stored[art.ITERATIONS]):
                per_fit.append(int(np.max(stored[art.ITERATIONS])))
                if art.ITERATION_LIMIT in stored:
                    limits.add(int(stored[art.ITERATION_LIMIT][0]))
        if per_fit:
            out[est] = Iterations(tuple(per_fit), limits.pop() if len(limits) == 1 else None)
    return out


def budget_table(
    runs: pd.DataFrame,
    estimators: Sequence[str],
    steps: Mapping[str, Sequence[int]],
    iterations: Mapping[str, Iterations] | None = None,
) -> pd.DataFrame:
    """Each estimator's effort, side by side: orders searched, chosen, at the top, optimizer steps.

    One row per estimator: the search grid (:func:`search_grid`), the range
    of the orders it chose over the training conditions, in how many of them
    the choice sat at the top of the grid (of its fits: one per training
    condition and draw), its random starts (one per fit, drawn from the fit's
    seed, for an estimator tagged ``stochastic``) and ``steps`` (optimizer
    steps per fit, for estimators that train by epochs: median, range).
    """
    learned = runs[~runs["is_reference"]]
    rows = []
    for est in estimators:
        mine = learned[learned["estimator"] == est]
        if mine.empty:
            continue
        grid = search_grid(mine["run"].iloc[0].spec.model)
        chosen = [
            int(o[n]) for o in mine["orders"] if o for n in grid.names
            if isinstance(o.get(n), (int, np.integer))
        ]  # fmt: skip
        top = sum(grid.at_top(o) for o in mine["orders"])
        mine_steps = list(steps.get(est, ()))
        rows.append(
            {
                "estimator": est,
                "orders searched": grid.text,
                "orders chosen": f"{min(chosen)}-{max(chosen)}" if chosen else "—",
                "fits": len(mine),
                "at the top": f"{top} of {len(mine)}" if grid.top is not None else "—",
                "random starts": (
                    "one per fit (its seed's)" if mine["tags"].iloc[0].stochastic
                    else "none (deterministic)"
                ),
                "optimizer steps per fit": (
                    f"{int(np.median(mine_steps)):,} ({min(mine_steps):,}-{max(mine_steps):,})"
                    if mine_steps else "—"
                ),
                "iterations per fit": _iterations_text((iterations or {}).get(est)),
            }
        )  # fmt: skip
    return pd.DataFrame(rows)


def _iterations_text(it: Iterations | None) -> str:
    """``12 (3-40) of at most 100``: median, range and limit of the iterations; ``—`` if none."""
    if it is None:
        return "—"
    fits = it.per_fit
    limit = f" of at most {it.limit:,}" if it.limit is not None else ""
    return f"{int(np.median(fits)):,} ({min(fits):,}-{max(fits):,}){limit}"


def _order_text(v: Any) -> str:
    return str(v) if not isinstance(v, list) else str(np.asarray(v).tolist())
