"""The seed paper's study on the dual table: its configuration, its Table 2 and its report section.

The framework's report (:mod:`sysid.report`) knows no paper; this module adds
what belongs to the seed (``../shared/paper``) and to the dual table:

* :data:`STUDY` — the report part ``paper`` of ``sysid reproduce``
  (registered under ``shaketable_sysid.reports``): the study of
  ``plants/configs/paper.toml`` (:func:`config_path`), reported as
  ``paper_reproduction`` with the section below;
* :data:`SEED_TABLE2` — the seed's Supplementary Table 2 (RMSE "dB" and
  correlation per wave and table) and :data:`SEED_WAVE`, the seed's name of
  each wave;
* :func:`seed_table` — our numbers in the layout of that table, the seed's
  beside them; :func:`seed_section` — the report section that shows them,
  with the caveats the comparison needs.

**Sampling.** The seed's statements contradict each other: dt = 0.02 s
(50 Hz) and 40 s of simulation, yet 4000 points per run with the first 2000
for training and the last 2000 for testing. 40 s at dt = 0.01 s gives 4000
points; the study uses dt = 0.01 s, 40 s and the split at the half.

**The relation of the two tables' references.** The seed states none. The
study's ``travelling-50ms`` protocol trains on El Centro's training half with table 2's
reference table 1's delayed 0.05 s — a travelling wave, this project's
assumption — and every model fitted there learns only that relation (the
report measures what it costs off it).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np
import pandas as pd

from sysid.report import Section, StudyReport, TableFile, comparison_table
from sysid.report.conditions import noise_label
from sysid.report.flags import condition_flags
from sysid.reproduce import StudyPart
from sysid.waves.paper import wave_label

__all__ = ["SEED_TABLE2", "SEED_WAVE", "STUDY", "config_path", "seed_section", "seed_table"]

#: The seed's Supplementary Table 2 (test halves): (RMSE "dB", correlation) per wave and table.
SEED_TABLE2 = {
    ("elcentro", "acc1"): (-60.4, 0.9998), ("elcentro", "acc2"): (-60.9, 0.9998),
    ("chichi", "acc1"): (-42.3, 0.9996), ("chichi", "acc2"): (-56.2, 0.9997),
    ("kobe", "acc1"): (-51.74, 0.9988), ("kobe", "acc2"): (-51.20, 0.9986),
    ("artificial", "acc1"): (-49.62, 0.9996), ("artificial", "acc2"): (-49.43, 0.9996),
}  # fmt: skip
#: The seed's name of each of the study's waves.
SEED_WAVE = {
    "elcentro": "El Centro",
    "chichi": "Wenchuan",
    "kobe": "Taft",
    "artificial": "artificial",
}


def config_path() -> Path:
    """The shipped configuration of the paper study (``plants/configs/paper.toml``)."""
    return Path(str(resources.files("plants") / "configs" / "paper.toml"))


def seed_table(
    results: pd.DataFrame, estimator: str, plant: str, protocol: str, test: str | None = None
) -> pd.DataFrame:
    """The seed's Supplementary Table 2 layout for one estimator, with the seed's numbers beside.

    Scored against the measured outputs on ``test`` (default: the first test
    condition of the results), as the seed scores its simulations; a row per
    draw (the seed of the fit: a random-start model has one per start), wave and table.
    """
    table = comparison_table(results, target="measured", waves=list(SEED_WAVE))
    test = test if test is not None else str(table["test"].iloc[0]) if len(table) else None
    t = table[
        (table["estimator"] == estimator)
        & (table["plant"] == plant)
        & (table["protocol"] == protocol)
        & (table["test"] == test)
    ]
    rows = []
    for _, r in t.iterrows():
        seed_rmse, seed_corr = SEED_TABLE2.get((r["wave"], r["table"]), (np.nan, np.nan))
        rows.append({
            "draw": r["seed"], "wave": wave_label(r["wave"]), "table": r["table"],
            "RMSE dB rel": r["sim RMSE dB rel"], "RMSE dB abs": r["sim RMSE dB abs"],
            "corr": r["sim corr"], "seed's wave": SEED_WAVE.get(r["wave"], ""),
            "seed RMSE dB": seed_rmse, "seed corr": seed_corr,
        })  # fmt: skip
    return pd.DataFrame(rows)


def seed_section(report: StudyReport) -> Section | None:
    """The report section of the seed's Table 2: our featured models beside the seed's numbers.

    The runs of the report's main set-up (plant, protocol, excitation mode and
    noise level: none when the study has noise-free runs), its first test
    condition, free-run simulation against the measured outputs. None when the
    report features no model.
    """
    if not report.featured:
        return None
    results = report.results
    level = results["snr_db"].isna() if report.main_snr is None else (
        results["snr_db"] == report.main_snr
    )  # fmt: skip
    quiet = results[level & (results["excitation"] == report.main_excitation)]
    noise = "no noise" if report.main_snr is None else f"{report.main_snr:g} dB SNR"
    plant, protocol, test = report.main_plant, report.main_protocol, report.primary_test
    flags = condition_flags(report.runs)
    level_label = noise_label(report.main_snr)

    def flagged(est: str) -> str:
        f = flags.get((plant, protocol, level_label, est), "")
        return f"; the fit's flags: {f}" if f else ""

    def budget(est: str) -> str:
        line = next((b for b in report.budgets if b.startswith(f"`{est}` training budget")), "")
        return f" — {line.removeprefix(f'`{est}` ').rstrip('.;')}" if line else ""

    tables = tuple(
        TableFile(
            suffix=f"seed_table_{est}",
            frame=seed_table(quiet, est, plant, protocol, test=test),
            label=est.upper() + budget(est),
            caption=f"Seed's Supplementary Table 2 layout: {est.upper()}, {plant} plant, "
            f"{protocol} protocol (simulation, test halves){flagged(est)}{budget(est)}",
        )
        for est in report.featured
    )
    return Section(
        title="The seed's Supplementary Table 2, side by side",
        text=(
            f"{plant} plant, {protocol} protocol, {noise}, test `{test}`, free-run simulation "
            "against the measured outputs. The seed does not define its RMSE in dB; its numbers "
            f"compare most closely with the absolute form ({report.unit_text}). **Caveat:** the "
            "seed states no relation between the two tables' references; this protocol gives "
            f"table 2 table 1's reference delayed {_delay(report):g} s (a travelling wave, the "
            "project's assumption) in "
            "training and in test alike: such data cannot separate the two transfer paths, and "
            "these numbers hold only for inputs with that one relation (see *Off the training "
            f"input relation* in [the conditions]({report.name}_conditions.md)). A row per draw: "
            "a noise-free deterministic fit has one, a random-start network one per start; each "
            "network's training budget is beside its name (the seed trained its LSTM for 20,000 "
            "iterations).",
        ),
        setup=_setup(report),
        tables=tables,
    )


def _delay(report: StudyReport) -> float:
    """The delay between the tables' references of the report's main protocol (s)."""
    runs = report.runs[report.runs["protocol"] == report.main_protocol]
    spec = runs["run"].iloc[0].spec
    return spec.protocol.delay if spec.protocol.delay is not None else spec.data.delay


#: The records that stand in for the seed's unobtainable ones, by wave.
_STAND_INS = {"chichi": "Chi-Chi TCU045", "kobe": "Kobe Nishi-Akashi"}


def _setup(report: StudyReport) -> tuple[str, ...]:
    """The section's set-up lines, from the study reported (its waves and sampling), never the
    paper study's constants: a user's study reported as this part has its own."""
    data = report.runs["run"].iloc[0].spec.data
    split = f"at sample {data.split}" if isinstance(data.split, int) else (
        "at the half" if data.split == 0.5 else f"at {data.split:g} of the record"
    )  # fmt: skip
    lines = [
        "the seed's sampling statements contradict each other (dt = 0.02 s and 40 s, yet 4000 "
        f"points split 2000 + 2000): dt = {data.dt:g} s, {data.duration:g} s and the split "
        f"{split} are the settings used;"
    ]
    used = [w for w in report.waves if w in _STAND_INS]
    if used:
        one = len(used) == 1
        lines.insert(0, (
            f"the seed's {' and '.join(SEED_WAVE[w] for w in used)} record"
            f"{' is' if one else 's are'} not obtainable here: "
            f"{' and '.join(_STAND_INS[w] for w in used)} stand{'s' if one else ''} in for "
            f"{'it' if one else 'them'}, named as {'a stand-in' if one else 'stand-ins'} in "
            "every table;"
        ))  # fmt: skip
    return tuple(lines)


#: The report part ``paper`` of ``sysid reproduce``: the paper study and its report.
STUDY = StudyPart(config=config_path(), name="paper_reproduction", sections=(seed_section,))
