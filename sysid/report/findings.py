"""What the numbers of a study show, in plain words, computed from its comparison table.

Every sentence is built from the numbers of :func:`sysid.report.tables.comparison_table`
and from the estimators' tags, never from their names: *classical* means the
estimators tagged ``linear`` (ARX, IV, OE, ARMAX, BJ, N4SID, RLS, the Kalman
tracker, a plugin's linear model), the others are the nonlinear models (the
LSTM). The sentences state numbers and the comparisons between them; they
state no cause.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pandas as pd

__all__ = ["findings", "median_simulation", "plant_comparisons"]

SIM = "sim RMSE dB rel"


def median_simulation(cmp: pd.DataFrame, plant: str, protocol: str, estimator: str) -> float:
    """Median simulation RMSE (dB rel) of one estimator over the waves and tables."""
    sel = cmp[
        (cmp["plant"] == plant) & (cmp["protocol"] == protocol) & (cmp["estimator"] == estimator)
    ]
    return float(np.nanmedian(sel[SIM])) if len(sel) else np.nan


def findings(
    cmp: pd.DataFrame,
    linear: Sequence[str],
    nonlinear: Sequence[str],
    one_step: Sequence[str],
    identity: str = "identity",
) -> list[str]:
    """Plain-words statements computed from the comparison table.

    Parameters
    ----------
    cmp : DataFrame
        :func:`~sysid.report.tables.comparison_table` of the test halves.
    linear, nonlinear : sequence of str
        The estimators (run names) tagged ``linear`` and the others.
    one_step : sequence of str
        The linear estimators whose one-step prediction uses measured outputs.
    identity : str
        The name of the identity baseline ŷ = u.
    """
    out = []
    seen: set[str] = set()
    for (plant, protocol), g in cmp.groupby(["plant", "protocol"], sort=False):
        piv = g.pivot_table(
            index=["wave", "table"], columns="estimator", values=SIM, aggfunc="first"
        )
        classical = [c for c in linear if c in piv]
        for model in (m for m in nonlinear if m in piv):
            if not classical:
                break
            best = piv[classical].min(axis=1)
            wins = int((best < piv[model]).sum())
            winner = piv[classical].median().idxmin()
            label = model.upper()
            lead = f"**{plant} plant, {protocol} protocol:** "
            if wins > len(piv) / 2:
                margin = float(np.nanmedian((piv[model] - best)[best < piv[model]]))
                text = (
                    f"a classical estimator beats the {label} in simulation on {wins} of "
                    f"{len(piv)} wave-table pairs, by a median {margin:.1f} dB"
                )
            else:
                margin = float(np.nanmedian((best - piv[model])[best >= piv[model]]))
                text = (
                    f"the {label} beats every classical estimator in simulation on "
                    f"{len(piv) - wins} of {len(piv)} wave-table pairs, by a median {margin:.1f} dB"
                )
            out.append(
                f"{lead}{text}; the best classical estimator is {str(winner).upper()} (median "
                f"{piv[winner].median():.1f} dB against the {label}'s "
                f"{piv[model].median():.1f} dB)."
            )
        if identity in piv and plant not in seen:
            seen.add(plant)
            ident = g[g["estimator"] == identity]
            out.append(
                f"The identity baseline ŷ = u on the {plant} plant correlates at "
                f"{ident['sim corr'].min():.3f}-{ident['sim corr'].max():.3f} with the measured "
                f"response, yet its error is only {ident[SIM].max():.1f} to "
                f"{ident[SIM].min():.1f} dB below the signal: correlation alone flatters."
            )
    sel = cmp[cmp["estimator"].isin(list(one_step))]
    if len(sel):
        gap = float(np.nanmedian(sel[SIM] - sel["1-step RMSE dB rel"]))
        out.append(
            "One-step prediction, which feeds the measured past outputs back, is a median "
            f"{gap:.1f} dB better than free-run simulation for the classical estimators: every "
            "number here says which it is, and a one-step figure must never be read as a "
            "simulation figure."
        )
    return out


def plant_comparisons(
    cmp: pd.DataFrame,
    estimators: Sequence[str],
    exact_plant: str | None,
    other_plants: Sequence[str],
    main_protocol: str,
    other_protocols: Sequence[str],
    references: Mapping[str, str],
) -> list[str]:
    """The same estimators across plants and across training protocols, in numbers.

    ``exact_plant`` is the plant whose reference is exact (a linear plant);
    ``references`` maps each other plant to the name of its reference model.
    """
    out: list[str] = []
    if exact_plant is None:
        return out

    def medians(plant: str, protocol: str) -> list[tuple[str, float]]:
        return [
            (e, median_simulation(cmp, plant, protocol, e))
            for e in estimators
            if np.isfinite(median_simulation(cmp, plant, protocol, e))
        ]

    base = dict(medians(exact_plant, main_protocol))
    for plant in other_plants:
        pairs = [(e, base[e], v) for e, v in medians(plant, main_protocol) if e in base]
        if not pairs:
            continue
        ref = references.get(plant)
        gap = median_simulation(cmp, plant, main_protocol, ref) if ref else np.nan
        changes = "; ".join(f"{e.upper()} {a:.0f} → {b:.0f} dB" for e, a, b in pairs)
        lead = (
            f"the {ref} predicts the {plant} plant's response to {gap:.0f} dB; "
            if np.isfinite(gap)
            else ""
        )
        out.append(
            f"From the {exact_plant} to the {plant} plant ({main_protocol} protocol), {lead}the "
            f"median simulation error changes: {changes}."
        )
    for protocol in other_protocols:
        pairs = [(e, base[e], v) for e, v in medians(exact_plant, protocol) if e in base]
        if not pairs:
            continue
        changes = "; ".join(f"{e.upper()} {b:.0f} dB (against {a:.0f})" for e, a, b in pairs)
        out.append(
            f"Trained with the `{protocol}` protocol instead of `{main_protocol}`, on the "
            f"{exact_plant} plant: {changes}."
        )
    return out
