"""The effort each estimator got in a study: the orders it searched and chose, its optimizer steps.

A comparison is fair only when every method is at its best: its order grid
reaches the order the data need, and a trained model's budget is stated. From
each run's configuration (``[estimators.NAME]``) and the orders it chose:
:func:`search_grid` reads the grid, :func:`orders_table` shows the choices per
training condition (a choice at the top of its grid marked), and
:func:`budget_table` puts every estimator's effort side by side.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from sysid.report.conditions import noise_label

__all__ = ["SearchGrid", "budget_table", "orders_table", "search_grid"]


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
    reach the order the data need.
    """
    learned = runs[~runs["is_reference"]]
    rows = []
    for (plant, protocol, snr), g in learned.groupby(
        ["plant", "protocol", learned["snr_db"].map(noise_label)], sort=False
    ):
        row: dict[str, Any] = {"plant": plant, "protocol": protocol, "noise": snr}
        for est in estimators:
            r = g[g["estimator"] == est]
            orders = r["orders"].iloc[0] if len(r) else None
            text = " ".join(f"{k}={_order_text(v)}" for k, v in orders.items()) if orders else "—"
            if len(r) and search_grid(r["run"].iloc[0].spec.model).at_top(orders):
                text += " (top)"
            row[est] = text
        rows.append(row)
    return pd.DataFrame(rows)


def budget_table(
    runs: pd.DataFrame, estimators: Sequence[str], steps: Mapping[str, Sequence[int]]
) -> pd.DataFrame:
    """Each estimator's effort, side by side: orders searched, chosen, at the top, optimizer steps.

    One row per estimator: the search grid (:func:`search_grid`), the range
    of the orders it chose over the training conditions, in how many of them
    the choice sat at the top of the grid, and ``steps`` (optimizer steps per
    fit, for estimators that train by epochs: median, range).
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
                "at the top": f"{top} of {len(mine)}" if grid.top is not None else "—",
                "optimizer steps per fit": (
                    f"{int(np.median(mine_steps)):,} ({min(mine_steps):,}-{max(mine_steps):,})"
                    if mine_steps else "—"
                ),
            }
        )  # fmt: skip
    return pd.DataFrame(rows)


def _order_text(v: Any) -> str:
    return str(v) if not isinstance(v, list) else str(np.asarray(v).tolist())
