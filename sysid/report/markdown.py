"""Markdown tables from pandas DataFrames (no extra dependency)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

__all__ = ["table"]


def _cell(value: object, fmt: Callable[[float], str]) -> str:
    if isinstance(value, (float, np.floating)):
        return "NaN" if np.isnan(value) else fmt(float(value))
    return str(value).replace("|", "\\|")


def table(
    df: pd.DataFrame, fmt: Callable[[float], str] = "{:.4g}".format, index: bool = True
) -> str:
    """A GitHub-flavoured Markdown table of ``df`` (floats through ``fmt``)."""
    frame = df.reset_index() if index else df
    header = [str(c) for c in frame.columns]
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(["---"] * len(header)) + "|"]
    for row in frame.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v, fmt) for v in row) + " |")
    return "\n".join(lines)
