"""What each plant of a study is like: its direct and cross paths, and the order it needs.

:func:`plant_table` reads each plant's reference frequency response (the
sampled response the data record) and its Hankel singular values
(:mod:`sysid.hankel`): the state dimension a model needs to reach the plant
within each of :data:`ORDER_FLOORS_DB` — the figure the estimators' order
grids are set against — and how nonlinear each plant is, measured the way the
field measures it (:mod:`sysid.distortion`: the best linear approximation
from random-phase multisines at the training wave's RMS, its nonlinear
distortion and the output noise, per output and band: :func:`distortion_table`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from sysid import distortion as nld
from sysid.distortion import FLOOR_DB, NonlinearDistortion
from sysid.hankel import hankel_order

__all__ = [
    "DISTORTION_BANDS",
    "ORDER_FLOORS_DB",
    "distortion_table",
    "distortion_text",
    "level_text",
    "plant_table",
    "plant_text",
]

#: The bands (Hz) over which the distortion table states each plant's distortion and noise.
DISTORTION_BANDS = ((0.5, 2.0), (2.0, 5.0), (5.0, 10.0), (10.0, 15.0))


#: The floors (dB relative to the largest Hankel singular value) of the plant table's orders.
ORDER_FLOORS_DB = (-60.0, -120.0)


def plant_table(
    responses: Mapping[str, tuple[np.ndarray, np.ndarray, str]],
    band: tuple[float, float] = (0.2, 10.0),
    at_hz: float = 10.0,
    hankel: Mapping[str, np.ndarray] | None = None,
    distortion: Mapping[str, NonlinearDistortion] | None = None,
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
    ``distortion`` maps a plant to its noise-free distortion measurement:
    the column ``nonlinear distortion dB`` gives each output's over the
    excited band, relative to the output (:func:`level_text`).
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
        if distortion is not None:
            d = distortion.get(plant)
            row["nonlinear distortion dB"] = (
                "—"
                if d is None
                else ", ".join(
                    f"{name} {level_text(d.level_db(i)[0])}"
                    for i, name in enumerate(d.output_names)
                )
            )
        rows.append(row)
    return pd.DataFrame(rows)


def level_text(db: float) -> str:
    """A distortion or noise level as the tables print it: round-off says so."""
    return f"none (<= {FLOOR_DB:g})" if db <= FLOOR_DB else f"{db:.1f}"


def distortion_table(
    clean: Mapping[str, NonlinearDistortion],
    noisy: Mapping[str, Mapping[float, NonlinearDistortion]] | None = None,
    bands: Sequence[tuple[float, float]] = DISTORTION_BANDS,
) -> pd.DataFrame:
    """Per plant, output and band: the nonlinear distortion and the noise, dB of the output.

    ``clean`` maps a plant to its measurement on its own (noise-free)
    outputs: ``distortion dB``; ``noisy`` to its measurements at the study's
    SNRs (the same simulations, the study's white noise added): ``noise dB at
    S dB SNR`` — whether a distortion stands above the noise a model is
    trained on. Levels at round-off print as such (:func:`level_text`).
    """
    rows = []
    for plant, d in clean.items():
        for i, name in enumerate(d.output_names):
            for band in bands:
                row: dict[str, Any] = {
                    "plant": plant, "output": name, "band": f"{band[0]:g}-{band[1]:g} Hz",
                    "distortion dB": level_text(d.level_db(i, band)[0]),
                }  # fmt: skip
                for snr, m in sorted((noisy or {}).get(plant, {}).items()):
                    row[f"noise dB at {snr:g} dB SNR"] = level_text(m.level_db(i, band)[1])
                rows.append(row)
    return pd.DataFrame(rows)


def distortion_text() -> str:
    """The paragraph above the distortion table: how it was measured and what it says."""
    return (
        "How nonlinear each plant is, measured as the field measures it (the robust method of "
        "Pintelon & Schoukens: the best linear approximation from random-phase multisines, "
        f"{nld.REALISATIONS} realisations x {nld.PERIODS} periods of {nld.PERIOD} samples after "
        f"{nld.TRANSIENT} settling periods, the inputs independent and each at the RMS of the "
        f"plant's training wave, flat over {nld.BAND_HZ[0]:g}-{nld.BAND_HZ[1]:g} Hz): the "
        "**nonlinear distortion**, what of the output no linear model can reproduce (it stays "
        "over periods and changes with the phases), and the **noise** a model trained at the "
        "study's SNR sees (it changes from period to period), each in dB of the output's power "
        "in the band. A linear plant has no distortion: round-off prints as *none*. The level "
        "depends on the multisine's amplitude and band: it is larger at the waves' peaks and "
        "below 0.5 Hz, which the flat multisine leaves out to stay within the stroke."
    )


def plant_text() -> str:
    """The paragraph above the plant table: what its columns are."""
    return (
        "From each plant's reference frequency response as the data record it (sampled at dt, "
        "with the hold and the anti-alias filter): the range of each direct path |G_ii| over "
        "0.2-10 Hz, its phase at 10 Hz, and the largest cross path in the band; and the order a "
        "model needs to reach the plant within -60 and -120 dB: how many of its Hankel singular "
        "values lie above that floor relative to the largest (a state-space grid should reach "
        "it; a polynomial model of order n per output has up to n times as many states as "
        "outputs). The last column is how nonlinear each plant is, per output (below)."
    )
