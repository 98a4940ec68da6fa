"""What each plant of a study is like: its direct and cross paths, and the order it needs.

:func:`plant_table` reads each plant's reference frequency response (the
sampled response the data record) and its Hankel singular values
(:mod:`sysid.hankel`): the state dimension a model needs to reach the plant
within each of :data:`ORDER_FLOORS_DB` — the figure the estimators' order
grids are set against.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np
import pandas as pd

from sysid.hankel import hankel_order

__all__ = ["ORDER_FLOORS_DB", "plant_table"]


#: The floors (dB relative to the largest Hankel singular value) of the plant table's orders.
ORDER_FLOORS_DB = (-60.0, -120.0)


def plant_table(
    responses: Mapping[str, tuple[np.ndarray, np.ndarray, str]],
    band: tuple[float, float] = (0.2, 10.0),
    at_hz: float = 10.0,
    hankel: Mapping[str, np.ndarray] | None = None,
) -> pd.DataFrame:
    """What each plant is like, from its reference's sampled frequency response.

    ``responses`` maps a plant to ``(freqs, G, reference name)``. Columns: the
    range of each direct path |G_ii| over ``band`` (dB), its phase at
    ``at_hz`` (degrees) and the largest cross path |G_ij|, i ≠ j, in the band
    (dB) — of the recorded, sampled response the data hold (hold and
    anti-alias filter included). ``hankel`` maps a plant to its reference's
    Hankel singular values (:func:`sysid.hankel.hankel_singular_values`): the
    columns ``order at -60 dB`` and ``order at -120 dB`` count those above each
    of :data:`ORDER_FLOORS_DB`, the state dimension a model needs to reach
    the plant that closely (the grids of the estimators are set against it).
    """
    rows = []
    for plant, (freqs, G, ref) in responses.items():
        inband = (freqs >= band[0]) & (freqs <= band[1])
        row: dict[str, Any] = {"plant": plant, "from": ref}
        for i in range(min(G.shape[1], G.shape[2])):
            with np.errstate(divide="ignore"):
                db = 20 * np.log10(np.abs(G[inband, i, i]))
            phase = np.degrees(np.unwrap(np.angle(G[:, i, i])))
            row[f"G{i + 1}{i + 1} gain min dB"] = float(db.min())
            row[f"G{i + 1}{i + 1} gain max dB"] = float(db.max())
            row[f"G{i + 1}{i + 1} phase at {at_hz:g} Hz deg"] = float(
                np.interp(at_hz, freqs, phase)
            )
        cross = ~np.eye(G.shape[1], G.shape[2], dtype=bool)
        if cross.any():
            largest = np.abs(G[inband][:, cross]).max()
            with np.errstate(divide="ignore"):
                row["largest cross path dB"] = float(20 * np.log10(largest))
        if hankel is not None:
            for floor in ORDER_FLOORS_DB:
                sv = hankel.get(plant)
                row[f"order at {floor:g} dB"] = "—" if sv is None else str(hankel_order(sv, floor))
        rows.append(row)
    return pd.DataFrame(rows)
