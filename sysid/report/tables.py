"""Report tables from the tidy study results: comparison tables and the seed's Table 2 layout.

Every table says which RMSE in dB it prints: ``RMSE dB rel`` is
20·log10(rms(e)/rms(y)) and ``RMSE dB abs`` is 20·log10(rms(e)) with y in
m/s². One-step prediction and free-run simulation sit side by side.
Written as Markdown, CSV and LaTeX.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from sysid._atomic import atomic_write_text
from sysid.report import markdown
from sysid.waves.paper import PAPER_WAVES, wave_label

__all__ = [
    "SEED_TABLE2",
    "comparison_table",
    "latex_table",
    "seed_table",
    "wave_label",
    "write_table",
]

#: The seed's Supplementary Table 2 (test halves): (RMSE "dB", correlation) per wave and table.
SEED_TABLE2 = {
    ("elcentro", "acc1"): (-60.4, 0.9998), ("elcentro", "acc2"): (-60.9, 0.9998),
    ("chichi", "acc1"): (-42.3, 0.9996), ("chichi", "acc2"): (-56.2, 0.9997),
    ("kobe", "acc1"): (-51.74, 0.9988), ("kobe", "acc2"): (-51.20, 0.9986),
    ("artificial", "acc1"): (-49.62, 0.9996), ("artificial", "acc2"): (-49.43, 0.9996),
}  # fmt: skip
SEED_WAVE = {
    "elcentro": "El Centro",
    "chichi": "Wenchuan",
    "kobe": "Taft",
    "artificial": "artificial",
}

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
    results: pd.DataFrame, split: str = "test", target: str | None = None
) -> pd.DataFrame:
    """One row per (plant, ..., protocol, test, target, wave, table, estimator).

    Metrics per mode (simulation and one-step side by side) and the fit time;
    ``target`` keeps the scores against the ``measured`` or the ``clean``
    outputs only (default: both, in the ``target`` column).
    """
    df = results[results["split"] == split]
    if target is not None:
        df = df[df["target"] == target]
    keys = KEYS
    wide = df.set_index([*keys, "mode", "metric"])["value"].unstack(["mode", "metric"])
    out = pd.DataFrame(index=wide.index)
    for mode, metric, name in COLUMNS:
        out[name] = wide[(mode, metric)] if (mode, metric) in wide.columns else np.nan
    out["fit s"] = df.groupby(keys, dropna=False)["fit_seconds"].first()
    notes = df.dropna(subset=["note"]).groupby(keys, dropna=False)["note"].first()
    out["note"] = notes.reindex(out.index).fillna("")
    order = {name: i for i, name in enumerate(PAPER_WAVES)}
    out = out.reset_index()
    out["_w"] = out["wave"].map(order)
    return out.sort_values([*KEYS[:7], "_w", "table", "estimator"], kind="mergesort").drop(
        columns="_w"
    )


def seed_table(
    results: pd.DataFrame, estimator: str, plant: str, protocol: str, test: str | None = None
) -> pd.DataFrame:
    """The seed's Supplementary Table 2 layout for one estimator, with the seed's numbers beside.

    Scored against the measured outputs on ``test`` (default: the first test
    condition of the results), as the seed scores its simulations.
    """
    table = comparison_table(results, target="measured")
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
            "wave": wave_label(r["wave"]), "table": r["table"],
            "RMSE dB rel": r["sim RMSE dB rel"], "RMSE dB abs": r["sim RMSE dB abs"],
            "corr": r["sim corr"], "seed's wave": SEED_WAVE.get(r["wave"], ""),
            "seed RMSE dB": seed_rmse, "seed corr": seed_corr,
        })  # fmt: skip
    return pd.DataFrame(rows)


def _fmt(column: str):
    if "dB" in column or "fit" in column:
        return lambda v: "NaN" if pd.isna(v) else f"{v:.1f}"
    if "corr" in column:
        return lambda v: "NaN" if pd.isna(v) else f"{v:.5f}"
    return lambda v: "NaN" if pd.isna(v) else f"{v:.4g}"


def formatted(df: pd.DataFrame) -> pd.DataFrame:
    """Numbers as text, with the precision each column deserves."""
    out = df.copy()
    for c in out.columns:
        if out[c].dtype.kind == "f":
            out[c] = out[c].map(_fmt(c))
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


def write_table(df: pd.DataFrame, stem: Path, caption: str) -> list[Path]:
    """Write ``stem``.md, .csv and .tex atomically; return the paths."""
    shown = formatted(df)
    md = stem.with_suffix(".md")
    csv = stem.with_suffix(".csv")
    tex = stem.with_suffix(".tex")
    atomic_write_text(md, f"{caption}\n\n{markdown.table(shown, index=False)}\n")
    atomic_write_text(csv, df.to_csv(index=False))
    atomic_write_text(tex, latex_table(shown, caption))
    return [md, csv, tex]
