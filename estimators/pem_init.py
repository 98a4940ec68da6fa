"""Initial estimates for the prediction-error polynomial models (OE, ARMAX, BJ).

The prediction-error criterion is not convex; Levenberg-Marquardt finds the
minimum near where it starts. The model minimises from each of several
starts and keeps the lowest criterion (:mod:`estimators.pem_model`). The
starts are consistent estimators in their own right, computed by linear
algebra, as MATLAB's ``oe``, ``armax`` and ``bj`` start from
instrumental-variable and least-squares estimates:

* **G = B/F** (OE, BJ), three starts:

  - *least squares*: the ARX model ``F y = Σ B_j u_j`` with one common
    denominator (exact on noise-free data, biased under noise);
  - *IV4* (:func:`estimators.iv.iv4`) of the same model (consistent under
    output noise; on lightly damped, oversampled data it can be unstable);
  - *N4SID*: a subspace model of the output (:mod:`estimators.n4sid`) with
    ``max nf`` states, each path's ``B_j/F_j`` its transfer function
    (consistent, and not an equation-error fit).

  Each F_j starts from the start's common denominator: inputs that share
  their modes (the dual table) start where the truth is. A shared
  denominator (``denominator="shared"``) *is* that common denominator, so
  the least-squares start is exact on noise-free data of such a plant, and
  the N4SID start is its model's own transfer matrix (every path's
  denominator is ``det(zI - A)``).
* **ARMAX**: Hannan and Rissanen's two stages — a long ARX model estimates
  the innovations ê, then ``A y = B u + (C - 1) ê + e`` is linear in all of
  A, B, C — and plain least squares with ``C = 1``.
* **Box-Jenkins** starts from its plant part fitted as OE (from the G
  starts above), with ``C = D = 1`` and with the noise model of Hannan and
  Rissanen's two stages on what that fit leaves, ``v = y - Σ B_j/F_j u_j``:
  a long autoregression gives ê, then ``D v = (C - 1) ê + e`` is linear in
  C and D. (On data with little noise a noise model started anywhere else
  can trade plant accuracy for a lower prediction error.)
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np
import scipy.signal

from estimators.iv import iv4
from estimators.least_squares import solve_least_squares
from estimators.n4sid import N4SID
from estimators.pem import PolynomialOrders, Polynomials, reflect_unstable_roots
from estimators.regressor import ARXStructure
from sysid.data import IOData
from sysid.exceptions import IllConditionedWarning, RankDeficientWarning

__all__ = ["armax_starts", "bj_starts", "g_starts", "oe_starts"]

Data = Sequence[tuple[np.ndarray, np.ndarray]]
#: A named plant model ``(name, F_j, B_j)`` to start from.
GStart = tuple[str, tuple[np.ndarray, ...], tuple[np.ndarray, ...]]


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


def _solve(X: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Least squares as ARX solves it (:func:`~estimators.least_squares.solve_least_squares`).

    Minimum norm where X is rank-deficient (a start only: the fit reports
    what the data determine).
    """
    if X.shape[1] == 0:
        return np.zeros(0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RankDeficientWarning)
        warnings.simplefilter("ignore", IllConditionedWarning)
        return solve_least_squares(X, t[:, None]).theta[:, 0]


def _lstsq(blocks: list[np.ndarray], targets: list[np.ndarray]) -> np.ndarray:
    return _solve(np.vstack(blocks), np.concatenate(targets))


def _truncate(poly: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros(n + 1)
    out[0] = 1.0
    m = min(n, poly.size - 1)
    out[1 : m + 1] = poly[1 : m + 1]
    return reflect_unstable_roots(out)


def _arx_starts(orders: PolynomialOrders, data: Data) -> list[GStart]:
    """``F y = Σ B_j u_j`` (common F of order max nf) by least squares and by IV4.

    Each F_j (or the one shared F) starts from that common F.
    """
    nu = orders.n_inputs
    na = max(orders.nf, default=0)
    names = tuple(f"u{j + 1}" for j in range(nu))
    struct = ARXStructure.from_orders(
        na, np.array([orders.nb]), np.array([orders.nk]), input_names=names, output_names=("y",)
    )
    exps = [IOData(u=u, y=y[:, None], dt=1.0) for y, u in data]
    phi, Y, _ = struct.stacked_regressor(exps)
    thetas = [("least squares", _solve(phi, np.ravel(Y)).reshape(-1, 1))]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the fit itself reports what the data cannot identify
        thetas.append(("IV4", iv4(struct, exps).theta))
    out: list[GStart] = []
    for name, theta in thetas:
        A, B = struct.polynomials(theta)
        F = A[:, 0, 0]
        out.append(
            (name, tuple(_truncate(F, n) for n in orders.nf), tuple(B[:, 0, j] for j in range(nu)))
        )
    return out


def _subspace_start(orders: PolynomialOrders, data: Data) -> list[GStart]:
    """Each path's transfer function of an N4SID model with ``max nf`` states (none if it fails)."""
    n = max(orders.nf, default=0)
    if n == 0:
        return []
    horizon = max(10, n + 2)
    if any(y.size <= 2 * horizon + 10 * n for y, _ in data):
        return []
    exps = [IOData(u=u, y=y[:, None], dt=1.0) for y, u in data]
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")  # a start only: the criterion judges it
            model = N4SID(
                order=n, horizon=horizon, weighting="moesp",
                feedthrough=min(orders.nk, default=1) == 0, noise_model=False,
            ).fit(exps)  # fmt: skip
    except (ValueError, np.linalg.LinAlgError):
        return []
    Bs = []
    for j in range(orders.n_inputs):
        num, _ = scipy.signal.ss2tf(model.A_, model.B_, model.C_, model.D_, input=j)
        Bs.append(np.real(num[0]))
    if not all(np.all(np.isfinite(b)) for b in Bs):
        return []
    den = np.real(np.poly(model.A_))  # det(zI - A): every path's denominator
    return [("N4SID", tuple(_truncate(den, n) for n in orders.nf), tuple(Bs))]


def g_starts(orders: PolynomialOrders, data: Data) -> list[GStart]:
    """The plant models to start from: least squares, IV4 and N4SID (module docstring)."""
    return _arx_starts(orders, data) + _subspace_start(orders, data)


def _oe_theta(orders: PolynomialOrders, Fs: tuple[np.ndarray, ...], Bs: tuple[np.ndarray, ...],
              C: np.ndarray | None = None, D: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
    one = np.ones(1)
    return orders.pack(Polynomials(one, Bs, one if C is None else C, one if D is None else D, Fs))


def oe_starts(orders: PolynomialOrders, data: Data) -> list[tuple[str, np.ndarray]]:
    """θ₀ of an OE model from each of :func:`g_starts`."""
    return [(name, _oe_theta(orders, Fs, Bs)) for name, Fs, Bs in g_starts(orders, data)]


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


def _armax_regression(
    orders: PolynomialOrders, data: Data, e_hat: list[np.ndarray] | None, first: int
) -> np.ndarray:
    nu = orders.n_inputs
    blocks, targets = [], []
    for k, (y, u) in enumerate(data):
        rows = slice(first, y.size)
        cols = [-_lagged(y, range(1, orders.na + 1), rows)]
        for j in range(nu):
            cols.append(_lagged(u[:, j], range(orders.nk[j], orders.nk[j] + orders.nb[j]), rows))
        if e_hat is not None:
            cols.append(_lagged(e_hat[k], range(1, orders.nc + 1), rows))
        blocks.append(np.hstack(cols))
        targets.append(y[first:])
    return _lstsq(blocks, targets)


def armax_starts(orders: PolynomialOrders, data: Data) -> list[tuple[str, np.ndarray]]:
    """θ₀ of an ARMAX model: Hannan and Rissanen's two stages, and least squares with C = 1."""
    nu = orders.n_inputs
    L = _long_order(data, orders.n_params, nu)
    e_hat = _innovations(data, L, True, orders.nk)
    first = L + max(
        orders.na, orders.nc, *(k + b for k, b in zip(orders.nk, orders.nb, strict=True))
    )
    first += max(orders.nk, default=0)
    hr = orders.stabilise(_armax_regression(orders, data, e_hat, first))
    arx_first = max(orders.na, *(k + b for k, b in zip(orders.nk, orders.nb, strict=True)))
    ab = _armax_regression(orders, data, None, arx_first)
    arx = orders.stabilise(np.concatenate([ab, np.zeros(orders.nc)]))
    return [("Hannan-Rissanen", hr), ("least squares (C = 1)", arx)]


def _noise_model(orders: PolynomialOrders, resid: Data) -> tuple[np.ndarray, np.ndarray]:
    """``(C, D)`` of ``D v = C e`` by Hannan and Rissanen's two stages on the residuals v."""
    if not (orders.nc or orders.nd):
        return np.ones(1), np.ones(1)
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
    return C, D


PlantPart = tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...]]


def bj_starts(
    orders: PolynomialOrders, data: Data, plant: PlantPart
) -> list[tuple[str, np.ndarray]]:
    """θ₀ of a Box-Jenkins model from a fitted plant model ``(F_j, B_j)`` (module docstring).

    Two starts: the plant model with ``C = D = 1`` (its OE fit), and with
    Hannan and Rissanen's C/D from what it leaves.
    """
    Fs, Bs = plant
    out = [("OE", _oe_theta(orders, Fs, Bs))]
    if orders.nc or orders.nd:
        resid = []
        for y, u in data:
            v = y.copy()
            for j in range(orders.n_inputs):
                if orders.nb[j]:
                    v -= scipy.signal.lfilter(Bs[j], Fs[orders.denominator_of(j)], u[:, j])
            resid.append((v, u))
        C, D = _noise_model(orders, resid)
        out.append(("OE + Hannan-Rissanen", _oe_theta(orders, Fs, Bs, C, D)))
    return out
