"""The training of the estimators that train by epochs (the LSTM): budgets and convergence.

A trained estimator (tag ``training_curve``) stores its optimizer steps and
its convergence record with every run (:mod:`sysid.artifacts`:
``TRAIN_STEPS``, ``TRAIN_GAIN_DB``, ``TRAIN_CONVERGED``). The report states
the steps per fit beside the seed's own budget (:func:`training_budgets`) and
tabulates, per training condition, the steps and what the last doubling of
the budget gained (:func:`training_table`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from sysid import artifacts as art
from sysid.report import conditions as cond

__all__ = [
    "SEED_ITERATIONS",
    "budget_words",
    "optimizer_steps",
    "training_budgets",
    "training_table",
]

#: Reads a run's stored arrays: ``read(config_hash)``.
Read = Callable[[str], Mapping[str, np.ndarray]]

#: The seed's LSTM training budget (iterations), quoted beside every trained estimator's.
SEED_ITERATIONS = 20_000


def optimizer_steps(read: Read, runs: pd.DataFrame, trained: Sequence[str]) -> dict[str, list[int]]:
    """Per estimator that trains by epochs: the optimizer steps of each of its fits (stored)."""
    steps: dict[str, list[int]] = {}
    for e in trained:
        for h in runs[runs["estimator"] == e]["config_hash"]:
            stored = read(h).get(art.TRAIN_STEPS)
            if stored is not None and len(stored):
                steps.setdefault(e, []).append(int(stored[-1]))
    return steps


def _not_converged(runs: pd.DataFrame, estimator: str) -> tuple[int, int]:
    """``(fits that did not converge, fits)`` of ``estimator``: a ConvergenceWarning each."""
    mine = runs[runs["estimator"] == estimator]
    late = sum(any(w.startswith("ConvergenceWarning") for w in ws) for ws in mine["warnings"])
    return late, len(mine)


def budget_words(runs: pd.DataFrame, steps: dict[str, list[int]]) -> dict[str, str]:
    """Per trained estimator, its budget and convergence in a few words for a sentence."""
    out = {}
    for e, fits in steps.items():
        late, n = _not_converged(runs, e)
        none = n - len(fits)  # fits that trained nothing (a linear branch that was exact)
        out[e] = (
            f"a median of {int(np.median(fits)):,} Adam steps per fit; {len(fits) - late} of "
            f"{len(fits)} trained fits converged by its own rule"
            + (f", {none} trained no network" if none > 0 else "")
        )
    return out


def training_budgets(runs: pd.DataFrame, steps: dict[str, list[int]]) -> tuple[str, ...]:
    """Each trained estimator's optimizer steps per fit and how many fits did not converge.

    A fit that did not converge by its estimator's own rule raised a
    ConvergenceWarning (the run's flag C, its text in the warnings list).
    """
    lines = []
    for e, fits in steps.items():
        late, n = _not_converged(runs, e)[0], len(fits)  # the fits that trained something
        verdict = (
            "every fit converged by the estimator's own rule"
            if late == 0
            else f"{late} of {n} fits did not converge by the estimator's own rule (flag C; "
            "the training table of the set-up says which and by how much)"
        )
        lines.append(
            f"`{e}` training budget: a median of {int(np.median(fits)):,} optimizer steps per "
            f"fit ({min(fits):,} to {max(fits):,} over {len(fits)} fits; the seed trained its "
            f"LSTM for {SEED_ITERATIONS:,} iterations); {verdict}."
        )
    return tuple(lines)


def _gain_text(gain_db: float) -> str:
    """A convergence gain to two decimals; a dash where the record could not judge (NaN)."""
    return "—" if np.isnan(gain_db) else f"{gain_db:.2f}"


def training_table(read: Read, runs: pd.DataFrame, trained: Sequence[str]) -> pd.DataFrame | None:
    """Per training condition and trained estimator: its budget and its convergence record.

    ``last doubling (dB)`` is what the second half of the epochs gained, the
    estimator's own measure of what doubling the budget again would gain (the
    median over a condition's draws, and their range); its rule (the
    estimator's ``convergence_``) gives ``converged`` (in how many of the
    draws); a dash where the record could not judge (too few epochs, or an
    early stop, which converges by the rule). None when no run kept a record.
    """
    rows = []
    for e in trained:
        mine = runs[runs["estimator"] == e]
        noise = mine["snr_db"].map(cond.noise_label)
        for (plant, protocol, level), g in mine.groupby(
            [mine["plant"], mine["protocol"], noise], sort=False
        ):
            stored = [read(h) for h in g["config_hash"]]
            kept = [a for a in stored if art.TRAIN_GAIN_DB in a and art.TRAIN_STEPS in a]
            if not kept:
                continue
            steps = [int(a[art.TRAIN_STEPS][-1]) for a in kept]
            gains = np.array([float(a[art.TRAIN_GAIN_DB][0]) for a in kept])
            converged = sum(int(a[art.TRAIN_CONVERGED][0]) for a in kept)
            spread = (
                f" ({_gain_text(np.nanmin(gains))} to {_gain_text(np.nanmax(gains))})"
                if len(kept) > 1 and np.isfinite(gains).any() else ""
            )  # fmt: skip
            rows.append(
                {
                    "plant": plant,
                    "protocol": protocol,
                    "noise": level,
                    "estimator": e,
                    "fits": len(kept),
                    "Adam steps": int(np.median(steps)),
                    "last doubling (dB)": _gain_text(float(np.nanmedian(gains))) + spread
                    if np.isfinite(gains).any() else "—",
                    "converged": f"{converged} of {len(kept)}" if len(kept) > 1
                    else ("yes" if converged else "no"),
                }
            )  # fmt: skip
    return pd.DataFrame(rows) if rows else None
