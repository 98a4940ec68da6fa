"""Initial estimates for the prediction-error polynomial models (OE, ARMAX, BJ).

The prediction-error criterion is not convex; Levenberg-Marquardt finds the
minimum near where it starts. These starts are consistent estimators in their
own right, computed by linear algebra, as MATLAB's ``oe``, ``armax`` and
``bj`` start from instrumental-variable and least-squares estimates:

* **G = B/F** (OE, BJ): least squares and IV4 (:func:`estimators.iv.iv4`)
  of the ARX model ``F y = Σ B_j u_j`` with a common denominator, whichever
  simulates the data better; each F_j starts from that F. (On lightly damped,
  oversampled data the IV4 model can be unstable, and the output-error
  criterion has local minima: the start matters.)
* **ARMAX**: Hannan and Rissanen's two stages — a long ARX model estimates
  the innovations ê, then ``A y = B u + (C - 1) ê + e`` is linear in all of
  A, B, C.
* **The noise model C/D** (BJ): the same two stages on what the G estimate
  leaves, ``v = y - Σ B_j/F_j u_j``: a long autoregression gives ê, then
  ``D v = (C - 1) ê + e`` is linear in C and D.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import scipy.signal

from estimators.iv import iv4
from estimators.pem import (
    PolynomialOrders,
    Polynomials,
    prediction_errors,
    reflect_unstable_roots,
)
from estimators.regressor import ARXStructure
from sysid.data import IOData

__all__ = ["armax_start", "bj_start", "oe_start"]

Data = Sequence[tuple[np.ndarray, np.ndarray]]


def _long_order(data: Data, n_params: int, nu: int) -> int:
    """Order of the long AR(X) model of the first stage: rich, but a tenth of the data at most."""
    n = min(y.size for y, _ in data)
    return int(max(1, min(max(20, 3 * n_params), n // (10 * (1 + nu)))))


def _lagged(x: np.ndarray, lags: Sequence[int], rows: slice) -> np.ndarray:
    n = x.size
    out = np.empty((rows.stop - rows.start, len(lags)))
    for c, lag in enumerate(lags):
        out[:, c] = x[rows.start - lag : n - lag]
    return out


def _lstsq(blocks: list[np.ndarray], targets: list[np.ndarray]) -> np.ndarray:
    X, t = np.vstack(blocks), np.concatenate(targets)
    if X.shape[1] == 0:
        return np.zeros(0)
    scale = np.linalg.norm(X, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    return np.linalg.lstsq(X / scale, t, rcond=None)[0] / scale


def _g_candidates(
    orders: PolynomialOrders, data: Data
) -> list[tuple[np.ndarray, tuple[np.ndarray, ...]]]:
    """``(F, B_j)`` of ``F y = Σ B_j u_j`` (common F, order max nf) by least squares and IV4."""
    nu = orders.n_inputs
    na = max(orders.nf, default=0)
    names = tuple(f"u{j + 1}" for j in range(nu))
    struct = ARXStructure.from_orders(
        na, np.array([orders.nb]), np.array([orders.nk]), input_names=names, output_names=("y",)
    )
    exps = [IOData(u=u, y=y[:, None], dt=1.0) for y, u in data]
    phi, Y, _ = struct.stacked_regressor(exps)
    thetas = [np.linalg.lstsq(phi, Y, rcond=None)[0]]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fit itself reports what the data cannot identify
        thetas.append(iv4(struct, exps).theta)
    out = []
    for theta in thetas:
        A, B = struct.polynomials(theta)
        out.append((reflect_unstable_roots(A[:, 0, 0]), tuple(B[:, 0, j] for j in range(nu))))
    return out


def _best_g(
    orders: PolynomialOrders, data: Data
) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
    """The candidate G = B/F (:func:`_g_candidates`) with the smaller simulation error."""
    oe = PolynomialOrders(0, orders.nb, 0, 0, orders.nf, orders.nk)
    best, best_loss = None, np.inf
    for F, Bs in _g_candidates(orders, data):
        Fs = tuple(_truncate(F, n) for n in orders.nf)
        theta = oe.pack(Polynomials(np.ones(1), Bs, np.ones(1), np.ones(1), Fs))
        with np.errstate(all="ignore"):
            e = prediction_errors(oe, theta, data, oe.k0)
        loss = float(e @ e) if np.all(np.isfinite(e)) else np.inf
        if best is None or loss < best_loss:
            best, best_loss = (Fs, Bs), loss
    assert best is not None
    return best


def _truncate(poly: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n + 1)
    out[0] = 1.0
    m = min(n, poly.size - 1)
    out[1 : m + 1] = poly[1 : m + 1]
    return reflect_unstable_roots(out)


def oe_start(orders: PolynomialOrders, data: Data) -> np.ndarray:
    """θ₀ of an OE model: the better of least squares and IV4 with a common denominator."""
    Fs, Bs = _best_g(orders, data)
    return orders.pack(Polynomials(np.ones(1), Bs, np.ones(1), np.ones(1), Fs))


def _innovations(data: Data, order: int, with_inputs: bool, nk: Sequence[int]) -> list[np.ndarray]:
    """ê of a long AR (or ARX, with the inputs) model of each experiment, zero before ``order``."""
    blocks, targets = [], []
    first = order + max(nk, default=0)
    for y, u in data:
        rows = slice(first, y.size)
        cols = [-_lagged(y, range(1, order + 1), rows)]
        if with_inputs:
            for j in range(u.shape[1]):
                cols.append(_lagged(u[:, j], range(nk[j], nk[j] + order), rows))
        blocks.append(np.hstack(cols))
        targets.append(y[first:])
    theta = _lstsq(blocks, targets)
    out = []
    for (y, _), X in zip(data, blocks, strict=True):
        e = np.zeros(y.size)
        e[first:] = y[first:] - X @ theta
        out.append(e)
    return out


def armax_start(orders: PolynomialOrders, data: Data) -> np.ndarray:
    """θ₀ of an ARMAX model by Hannan and Rissanen's two stages (module docstring)."""
    nu = orders.n_inputs
    L = _long_order(data, orders.n_params, nu)
    e_hat = _innovations(data, L, True, orders.nk)
    first = L + max(
        orders.na, orders.nc, *(k + b for k, b in zip(orders.nk, orders.nb, strict=True))
    )
    first += max(orders.nk, default=0)
    blocks, targets = [], []
    for (y, u), e in zip(data, e_hat, strict=True):
        rows = slice(first, y.size)
        cols = [-_lagged(y, range(1, orders.na + 1), rows)]
        for j in range(nu):
            cols.append(_lagged(u[:, j], range(orders.nk[j], orders.nk[j] + orders.nb[j]), rows))
        cols.append(_lagged(e, range(1, orders.nc + 1), rows))
        blocks.append(np.hstack(cols))
        targets.append(y[first:])
    theta = _lstsq(blocks, targets)
    return orders.stabilise(theta)


def bj_start(orders: PolynomialOrders, data: Data) -> np.ndarray:
    """θ₀ of a Box-Jenkins model: IV4 for B/F, then Hannan-Rissanen for C/D (module docstring)."""
    Fs, Bs = _best_g(orders, data)
    resid = []
    for y, u in data:
        v = y.copy()
        for j in range(orders.n_inputs):
            if orders.nb[j]:
                v -= scipy.signal.lfilter(Bs[j], Fs[j], u[:, j])
        resid.append((v, u))
    C, D = np.ones(1), np.ones(1)
    if orders.nc or orders.nd:
        L = _long_order(resid, orders.nc + orders.nd, 0)
        e_hat = _innovations(resid, L, False, ())
        first = L + max(orders.nc, orders.nd)
        blocks, targets = [], []
        for (v, _), e in zip(resid, e_hat, strict=True):
            rows = slice(first, v.size)
            blocks.append(
                np.hstack(
                    [
                        _lagged(e, range(1, orders.nc + 1), rows),
                        -_lagged(v, range(1, orders.nd + 1), rows),
                    ]
                )
            )
            targets.append(v[first:])
        cd = _lstsq(blocks, targets)
        C = reflect_unstable_roots(np.concatenate([[1.0], cd[: orders.nc]]))
        D = reflect_unstable_roots(np.concatenate([[1.0], cd[orders.nc :]]))
    return orders.pack(Polynomials(np.ones(1), Bs, C, D, Fs))
