"""Report tables from the tidy study results: the comparison table, formats, files.

Every table says which RMSE in dB it prints: ``RMSE dB rel`` is
20·log10(rms(e)/rms(y)) and ``RMSE dB abs`` is 20·log10(rms(e)) in the
outputs' units. One-step prediction and free-run simulation sit side by
side. Written as Markdown, CSV and LaTeX.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from sysid._atomic import atomic_write_text
from sysid.report import markdown
from sysid.report.conditions import EXACT_DB, score_text
from sysid.report.scale import FLOAT_FORMAT

__all__ = ["comparison_table", "formatted", "latex_table", "table_files", "write_table"]

COLUMNS = [
    ("simulation", "rmse_db", "sim RMSE dB rel"),
    ("simulation", "rmse_db_abs", "sim RMSE dB abs"),
    ("simulation", "correlation", "sim corr"),
    ("simulation", "spectral_correlation", "sim spectral corr"),
    ("simulation", "fit_percent", "sim fit %"),
    ("one-step", "rmse_db", "1-step RMSE dB rel"),
    ("one-step", "correlation", "1-step corr"),
    ("one-step", "fit_percent", "1-step fit %"),
]
KEYS = [
    "plant", "excitation", "snr_db", "seed", "protocol", "test", "target", "wave", "table",
    "estimator",
]  # fmt: skip


def comparison_table(
    results: pd.DataFrame,
    split: str = "test",
    target: str | None = None,
    waves: Sequence[str] | None = None,
) -> pd.DataFrame:
    """One row per (plant, ..., protocol, test, target, wave, table, estimator).

    Metrics per mode (simulation and one-step side by side) and the fit time;
    ``target`` keeps the scores against the ``measured`` or the ``clean``
    outputs only (default: both, in the ``target`` column); ``waves`` is the
    order of the waves (default: as they first appear).
    """
    df = results[results["split"] == split]
    if target is not None:
        df = df[df["target"] == target]
    keys = KEYS
    wide = df.set_index([*keys, "mode", "metric"])["value"].unstack(["mode", "metric"])
    out = pd.DataFrame(index=wide.index)
    for mode, metric, name in COLUMNS:
        out[name] = wide[(mode, metric)] if (mode, metric) in wide.columns else np.nan
    notes = df.dropna(subset=["note"]).groupby(keys, dropna=False)["note"].first()
    out["note"] = notes.reindex(out.index).fillna("")
    order = {name: i for i, name in enumerate(waves or dict.fromkeys(df["wave"]))}
    out = out.reset_index()
    out["_w"] = out["wave"].map(order)
    return out.sort_values([*KEYS[:7], "_w", "table", "estimator"], kind="mergesort").drop(
        columns="_w"
    )


def _fmt(column: str):
    if column.endswith("dB rel"):  # an error relative to the signal: the report's scale
        return score_text  # exact at the floor, off scale above the bound, NaN
    if "dB" in column or "fit" in column:
        return lambda v: "NaN" if pd.isna(v) else f"{v:.1f}"
    if "corr" in column:
        return lambda v: "NaN" if pd.isna(v) else f"{v:.5f}"
    return lambda v: "NaN" if pd.isna(v) else f"{v:.4g}"


def formatted(df: pd.DataFrame) -> pd.DataFrame:
    """Numbers as text, with the precision each column deserves.

    An absolute error (``... dB abs``) whose relative twin (``... dB rel``) is
    at the round-off floor is round-off too: ``exact``, never a number below it.
    """
    out = df.copy()
    for c in out.columns:
        if out[c].dtype.kind == "f":
            out[c] = out[c].map(_fmt(c))
    for c in out.columns:
        twin = c.removesuffix("dB abs") + "dB rel"
        if c.endswith("dB abs") and twin in df.columns and df[twin].dtype.kind == "f":
            with np.errstate(invalid="ignore"):
                out.loc[(df[twin] <= EXACT_DB).to_numpy(), c] = "exact"
    return out


def _tex(text: object) -> str:
    s = str(text)
    for a, b in (
        ("\\", r"\textbackslash{}"),
        ("&", r"\&"),
        ("%", r"\%"),
        ("$", r"\$"),
        ("#", r"\#"),
        ("_", r"\_"),
        ("{", r"\{"),
        ("}", r"\}"),
        ("~", r"\textasciitilde{}"),
        ("^", r"\textasciicircum{}"),
        ("ŷ", r"$\hat{y}$"),
        ("−", "-"),
    ):
        s = s.replace(a, b)
    return s


def latex_table(df: pd.DataFrame, caption: str) -> str:
    """A LaTeX ``table`` (booktabs) of a formatted DataFrame."""
    cols = list(df.columns)
    lines = [
        r"\begin{table}[ht]",
        r"\centering",
        rf"\caption{{{_tex(caption)}}}",
        r"\begin{tabular}{" + "l" * 3 + "r" * (len(cols) - 3) + "}",
        r"\toprule",
        " & ".join(_tex(c) for c in cols) + r" \\",
        r"\midrule",
    ]
    for row in df.itertuples(index=False):
        lines.append(" & ".join(_tex(v) for v in row) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}", r"\end{table}"]
    return "\n".join(lines) + "\n"


def table_files(df: pd.DataFrame, caption: str) -> dict[str, str]:
    """The texts of a table's three files, by suffix: ``.md``, ``.csv`` and ``.tex``."""
    shown = formatted(df)
    return {
        ".md": f"{caption}\n\n{markdown.table(shown, index=False)}\n",
        ".csv": df.to_csv(index=False, float_format=FLOAT_FORMAT),
        ".tex": latex_table(shown, caption),
    }


def write_table(df: pd.DataFrame, stem: Path, caption: str) -> list[Path]:
    """Write ``stem``.md, .csv and .tex atomically; return the paths."""
    paths = []
    for suffix, text in table_files(df, caption).items():
        path = stem.with_name(stem.name + suffix)
        atomic_write_text(path, text)
        paths.append(path)
    return paths
