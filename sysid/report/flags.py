"""The warnings of the fits as the report's tables mark them: a letter per kind of warning.

Each fit's warnings (:mod:`sysid.exceptions`) become letters (:data:`FLAGS`)
next to the numbers they qualify; a training condition's draws are marked
with how many of them raised each (:func:`flags_over_draws`).
"""

from __future__ import annotations

from collections.abc import Sequence

import pandas as pd

__all__ = [
    "FLAGS",
    "FLAG_WORDS",
    "condition_flags",
    "dependent_protocols",
    "flags_of",
    "flags_over_draws",
]

#: Warning classes abbreviated next to the numbers they qualify.
FLAGS = {
    "IdentifiabilityWarning": "I",
    "UnstableModelWarning": "U",
    "MarginalStabilityWarning": "M",
    "RankDeficientWarning": "R",
    "ConvergenceWarning": "C",
    "IllConditionedWarning": "K",
}
#: The words of each flag, for the report's legend.
FLAG_WORDS = {
    "I": "inputs cannot separate the paths (identifiability)",
    "U": "unstable model",
    "M": "marginally stable model (a pole within 1e-6 of the unit circle)",
    "R": "rank-deficient estimate",
    "C": "optimiser did not converge",
    "K": "ill-conditioned regressor",
    "B": "(replication only) the band alone decides: the model ends within 0.1 dB of the true "
    "model inverted in the same band at the same settings",
    "Z": "(replication only) the final drive does no better than no drive: its error is within "
    "0.1 dB of 0 dB, as large as the target",
}


def dependent_protocols(runs: pd.DataFrame) -> dict[str, bool]:
    """Per protocol: whether most of its fitted (non-reference) runs are flagged I — trained
    where the inputs cannot separate the paths."""
    learned = runs[~runs["is_reference"]]
    return {
        p: bool(g["flags"].map(lambda f: "I" in f).mean() > 0.5)
        for p, g in learned.groupby("protocol", sort=False)
    }


def condition_flags(runs: pd.DataFrame) -> dict[tuple[str, str, str, str], str]:
    """The flags of each (plant, protocol, noise, estimator) over its draws
    (:func:`flags_over_draws`)."""
    from sysid.report.conditions import noise_label  # conditions marks its tables with flags

    noise = runs["snr_db"].map(noise_label)
    keys = [runs["plant"], runs["protocol"], noise, runs["estimator"]]
    return {
        (str(p), str(q), str(n), str(e)): flags_over_draws(list(g))
        for (p, q, n, e), g in runs["flags"].groupby(keys, sort=False)
    }


def flags_over_draws(flags: Sequence[str]) -> str:
    """The flags of a training condition's draws: ``U`` when every draw raised it, ``C 2/5`` when
    two of five did (letters in :data:`FLAGS`' order, separated by spaces)."""
    n = len(flags)
    out = []
    for letter in FLAGS.values():
        k = sum(letter in f for f in flags)
        if k:
            out.append(letter if k == n else f"{letter} {k}/{n}")
    return " ".join(out)


def flags_of(warnings: Sequence[str]) -> str:
    """The letters of :data:`FLAGS` for a run's warnings, in a fixed order."""
    seen = {w.split(":", 1)[0] for w in warnings}
    return "".join(letter for name, letter in FLAGS.items() if name in seen)
