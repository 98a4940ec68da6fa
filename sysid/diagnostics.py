"""Residual diagnostics shared by the estimators: whiteness tests."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["ljung_box"]


def ljung_box(residuals: np.ndarray, names: Sequence[str], lags: int = 20) -> pd.DataFrame:
    """Ljung-Box test (statsmodels ``acorr_ljungbox``) of each column of ``residuals``.

    Returns a DataFrame indexed by ``names`` with ``lags``, ``lb_stat`` and
    ``lb_pvalue`` (degrees of freedom = ``lags``, statsmodels' default). A small
    p-value says the residuals are not white: the model has left structure.

    Parameters
    ----------
    residuals : ndarray, shape (N, n)
        Residuals, one column per output channel.
    names : sequence of str
        Name of each column (the index of the result).
    lags : int, default 20
        Number of lags tested, samples; >= 1 and below N.

    Returns
    -------
    pandas.DataFrame
        One row per name, columns ``lags``, ``lb_stat`` and ``lb_pvalue``.

    Raises
    ------
    ValueError
        ``lags`` not a positive integer, or not below the number of residuals.
    """
    import pandas as pd
    from statsmodels.stats.diagnostic import acorr_ljungbox

    residuals = np.asarray(residuals, dtype=float)
    if isinstance(lags, bool) or not isinstance(lags, (int, np.integer)) or lags < 1:
        raise ValueError(f"lags must be a positive integer; got {lags!r}")
    if lags >= residuals.shape[0]:
        raise ValueError(f"lags = {lags} must be below the {residuals.shape[0]} residuals")
    rows = []
    for i, name in enumerate(names):
        lb = acorr_ljungbox(residuals[:, i], lags=[int(lags)])
        rows.append(
            {
                "output": name,
                "lags": int(lags),
                "lb_stat": float(lb["lb_stat"].iloc[0]),
                "lb_pvalue": float(lb["lb_pvalue"].iloc[0]),
            }
        )
    return pd.DataFrame(rows).set_index("output")
