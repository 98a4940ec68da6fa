"""The CAR/ARX regressor φ(k) and parameter layout θ of seed Eq. 16, for MIMO data.

For one output ``y_i`` of a system with ny outputs and nu inputs, seed Eq. 16
reads ``y_i(k) = φ_i(k)ᵀ θ_i + ξ_i(k)`` with

.. code-block:: text

    φ_i(k) = [ -y_1(k-1) ... -y_1(k-na_i1),  -y_2(k-1) ... -y_2(k-na_i2), ...,
                u_1(k-nk_i1) ... u_1(k-nk_i1-nb_i1+1),  u_2(k-nk_i2) ..., ... ]
    θ_i    = [ a_i1,1 ... a_i1,na,  a_i2,1 ...,  b_i1,nk ..., b_i2,nk ..., ... ]

so ``a_ij,l`` is entry (i, j) of the matrix coefficient ``A_l`` of
``A(q⁻¹) = I + A_1 q⁻¹ + ...`` and ``b_im,l`` entry (i, m) of ``B_l`` in
``B(q⁻¹) = B_0 + B_1 q⁻¹ + ...``. Off-diagonal ``a_ij`` are the cross-output
terms by which one table's past motion enters the other's model (the coupling
of seed Eq. 2).

Rows start at ``k0 = max(na, nk + nb - 1)`` (maxima over all channel pairs): no
zero padding, so every row holds only measured samples, and with several
experiments rows are built inside each one and never straddle two.

:class:`ARXStructure` holds the orders, builds Φ, names its columns and maps a
θ matrix to the polynomial matrices of :mod:`sysid.lti`. ARX, RLS and the
Kalman tracker share it, so they share the θ layout.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.data import IOData
from sysid.exceptions import OrderLimitError

__all__ = ["ARXStructure", "StructureSize", "check_rows", "resolve_orders", "structure_size"]

STRUCTURES = ("full", "diagonal")


def _order_matrix(arg: str, value: Any, shape: tuple[int, int]) -> np.ndarray:
    """An order argument (int or matrix) as a validated int matrix of ``shape``."""
    what = f"{arg} must be a non-negative integer or an integer matrix of shape {shape}"
    if isinstance(value, bool):
        raise TypeError(f"{what}; got bool {value!r}")
    if isinstance(value, (int, np.integer)):
        mat = np.full(shape, int(value), dtype=np.int64)
    else:
        try:
            arr = np.asarray(value)
        except Exception:
            raise TypeError(f"{what}; got {type(value).__name__}") from None
        if arr.dtype.kind == "b" or arr.dtype.kind not in "iuf":
            raise TypeError(f"{what}; got {value!r}")
        if arr.shape != shape:
            raise ValueError(f"{what}; got shape {arr.shape}")
        if arr.dtype.kind == "f" and not np.all(arr == np.round(arr)):
            raise TypeError(f"{what}; got non-integer values {arr.tolist()}")
        mat = arr.astype(np.int64)
    if (mat < 0).any():
        raise ValueError(f"{what}; got negative values {mat.tolist()}")
    return mat


def resolve_orders(
    na: Any, nb: Any, nk: Any, ny: int, nu: int, structure: str = "full"
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Expand ``na``, ``nb``, ``nk`` to matrices of shapes (ny, ny), (ny, nu), (ny, nu).

    With ``structure="full"`` an integer ``na`` gives every output all ny
    outputs' pasts (a full matrix polynomial A); ``"diagonal"`` keeps only each
    output's own past (MATLAB's per-output form).
    """
    if structure not in STRUCTURES:
        raise ValueError(f"structure must be one of {list(STRUCTURES)}; got {structure!r}")
    na_m = _order_matrix("na", na, (ny, ny))
    nb_m = _order_matrix("nb", nb, (ny, nu))
    nk_m = _order_matrix("nk", nk, (ny, nu))
    if structure == "diagonal":
        if not isinstance(na, (int, np.integer)) and (na_m - np.diag(np.diag(na_m))).any():
            raise ValueError(
                f"structure='diagonal' takes na with zero off-diagonal entries; got {na_m.tolist()}"
            )
        na_m = np.diag(np.diag(na_m))
    for i in range(ny):
        if na_m[i].sum() + nb_m[i].sum() == 0:
            raise ValueError(f"output {i} has no parameters: na[{i}] and nb[{i}] are all zero")
    return na_m, nb_m, nk_m


@dataclass(frozen=True)
class StructureSize:
    """How large a structure is, computed from the orders alone (nothing allocated).

    Attributes
    ----------
    n_columns : int
        Regressor columns (union over outputs).
    k0 : int
        First regressor row.
    params : tuple of int
        Free parameters of each output.
    shared : bool
        One regressor serves every output.
    """

    n_columns: int
    k0: int
    params: tuple[int, ...]
    shared: bool


def structure_size(
    na: Any, nb: Any, nk: Any, ny: int, nu: int, structure: str = "full"
) -> StructureSize:
    """The size of the ARX structure of these orders, before building it.

    Lets an estimator check rows against parameters, and memory, before it
    allocates a regressor or a covariance.
    """
    na_m, nb_m, nk_m = resolve_orders(na, nb, nk, ny, nu, structure)
    cols_y = int(sum(int(na_m[:, j].max(initial=0)) for j in range(ny)))
    cols_u = 0
    lags_max = int(na_m.max(initial=0))
    for m in range(nu):
        spans = sorted(
            (int(nk_m[i, m]), int(nk_m[i, m] + nb_m[i, m])) for i in range(ny) if nb_m[i, m]
        )
        end = -1
        for lo, hi in spans:  # the length of the union of the lag intervals
            cols_u += max(0, hi - max(lo, end))
            end = max(end, hi)
            lags_max = max(lags_max, hi - 1)
    params = tuple(int(na_m[i].sum() + nb_m[i].sum()) for i in range(ny))
    n_columns = cols_y + cols_u
    return StructureSize(n_columns, max(0, lags_max), params, all(p == n_columns for p in params))


def check_rows(size: StructureSize, experiments: Sequence[IOData], hint: str = "") -> int:
    """The regressor rows of ``experiments``; raise if they cannot estimate every output.

    Raises :class:`~sysid.exceptions.OrderLimitError` when an output has as
    many parameters as rows or more, before anything is allocated.
    """
    n = sum(max(0, e.n_samples - size.k0) for e in experiments)
    for i, name in enumerate(experiments[0].output_names):
        if n <= size.params[i]:
            raise OrderLimitError(
                f"the orders leave {n} regressor rows (N - k0 over {len(experiments)} "
                f"experiment(s) of n_samples = {sum(e.n_samples for e in experiments)} in all, "
                f"k0 = {size.k0}) for {size.params[i]} parameters of output "
                f"{name!r}; use more data or lower orders{hint}"
            )
    return n


@dataclass(frozen=True, eq=False)
class ARXStructure:
    """Orders and column layout of a MIMO ARX model (see module docstring).

    Build with :meth:`from_orders`. The regressor columns are the union over
    outputs; ``free[c, i]`` says whether column ``c`` enters output ``i``'s
    model. θ is stored as a ``(n_columns, ny)`` matrix, zero where not free.

    Parameters
    ----------
    na : ndarray of int, shape (ny, ny)
        Orders of A(q⁻¹) (seed Eq. 14's ``p``), per output pair.
    nb : ndarray of int, shape (ny, nu)
        Numbers of B(q⁻¹) coefficients per input-output pair.
    nk : ndarray of int, shape (ny, nu)
        Input delays, samples (seed Eq. 14's ``d``).
    input_names, output_names : tuple of str
        The channels' names (the regressor names are built from them).
    columns : tuple of (str, int, int)
        Each regressor column as ``(kind, channel, lag)``: kind ``"y"`` (the column
        holds ``-y_channel(k - lag)``) or ``"u"`` (``u_channel(k - lag)``).
    free : ndarray of bool, shape (n_columns, ny)
        Whether each column enters each output's model.
    """

    na: np.ndarray
    nb: np.ndarray
    nk: np.ndarray
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    columns: tuple[tuple[str, int, int], ...]
    free: np.ndarray

    @classmethod
    def from_orders(
        cls,
        na: Any,
        nb: Any,
        nk: Any,
        *,
        input_names: Sequence[str],
        output_names: Sequence[str],
        structure: str = "full",
    ) -> ARXStructure:
        """The structure of these orders for the named channels (module docstring).

        Parameters
        ----------
        na : int or array_like, shape (ny, ny)
            Orders of A(q⁻¹): past values of output j in output i's equation (seed's ``p``).
        nb : int or array_like, shape (ny, nu)
            Number of B(q⁻¹) coefficients per input-output pair (seed's ``q + 1``).
        nk : int or array_like, shape (ny, nu)
            Input delay, samples (seed's ``d``).
        input_names, output_names : sequence of str
            The channels; their numbers give nu and ny.
        structure : {"full", "diagonal"}, default "full"
            An int ``na`` gives every output all outputs' pasts, or (``"diagonal"``)
            only its own.

        Returns
        -------
        ARXStructure
            The structure, its arrays read-only.

        Raises
        ------
        ValueError
            Negative orders, matrices of the wrong shape, an output without
            parameters, or a ``"diagonal"`` ``na`` with off-diagonal orders.
        TypeError
            Orders that are not integers.
        """
        ny, nu = len(output_names), len(input_names)
        na_m, nb_m, nk_m = resolve_orders(na, nb, nk, ny, nu, structure)
        columns: list[tuple[str, int, int]] = []
        for j in range(ny):
            for lag in range(1, int(na_m[:, j].max(initial=0)) + 1):
                columns.append(("y", j, lag))
        for m in range(nu):
            lags = sorted(
                {lag for i in range(ny) for lag in range(nk_m[i, m], nk_m[i, m] + nb_m[i, m])}
            )
            columns.extend(("u", m, lag) for lag in lags)
        free = np.zeros((len(columns), ny), dtype=bool)
        for c, (kind, ch, lag) in enumerate(columns):
            for i in range(ny):
                if kind == "y":
                    free[c, i] = lag <= na_m[i, ch]
                else:
                    free[c, i] = nk_m[i, ch] <= lag < nk_m[i, ch] + nb_m[i, ch]
        free.setflags(write=False)
        for arr in (na_m, nb_m, nk_m):
            arr.setflags(write=False)
        return cls(na_m, nb_m, nk_m, tuple(input_names), tuple(output_names), tuple(columns), free)

    # ----------------------------------------------------------------- shape
    @property
    def ny(self) -> int:
        """Number of outputs."""
        return len(self.output_names)

    @property
    def nu(self) -> int:
        """Number of inputs."""
        return len(self.input_names)

    @property
    def n_columns(self) -> int:
        """Number of distinct regressor columns (union over outputs)."""
        return len(self.columns)

    @property
    def n_params(self) -> int:
        """Total number of free parameters over all outputs."""
        return int(self.free.sum())

    @property
    def shared(self) -> bool:
        """True when every output uses every column: one regressor serves all outputs."""
        return bool(self.free.all())

    @property
    def k0(self) -> int:
        """First regressor row, ``max(na, nk + nb - 1)`` over all channel pairs."""
        lags = [lag for _, _, lag in self.columns]
        return max([0, *lags])

    @property
    def names(self) -> list[str]:
        """Readable name of each regressor column, e.g. ``-y1(k-1)`` or ``u2(k-3)``."""
        out = []
        for kind, ch, lag in self.columns:
            sig = self.output_names[ch] if kind == "y" else self.input_names[ch]
            t = "k" if lag == 0 else f"k-{lag}"
            out.append(f"-{sig}({t})" if kind == "y" else f"{sig}({t})")
        return out

    def check_data(self, data: IOData, where: str = "data") -> None:
        """Raise if ``data`` has other channel counts or too few samples for this structure.

        Parameters
        ----------
        data : IOData
            The experiment.
        where : str, default "data"
            The data's name in the message.

        Raises
        ------
        ValueError
            Other numbers of inputs or outputs, or at most ``k0`` samples.
        """
        if (data.n_inputs, data.n_outputs) != (self.nu, self.ny):
            raise ValueError(
                f"{where} has {data.n_inputs} inputs and {data.n_outputs} outputs; "
                f"the model structure has {self.nu} and {self.ny}"
            )
        if data.n_samples <= self.k0:
            raise ValueError(
                f"{where} has {data.n_samples} samples; the orders need at least {self.k0 + 1} "
                f"(k0 = max(na, nk + nb - 1) = {self.k0})"
            )

    # ------------------------------------------------------------- regressor
    def regressor(self, data: IOData) -> tuple[np.ndarray, np.ndarray]:
        """Φ (rows k = k0 .. N-1, one column per entry of :attr:`names`) and the targets y(k).

        Φ is column-major (Fortran order): each column is one lagged signal.

        Parameters
        ----------
        data : IOData
            One experiment, more than ``k0`` samples.

        Returns
        -------
        phi : ndarray, shape (N - k0, n_columns)
            The regressor rows φ(k)ᵀ of seed Eq. 16.
        y : ndarray, shape (N - k0, ny)
            The outputs y(k) of the same rows.
        """
        self.check_data(data)
        n, k0 = data.n_samples, self.k0
        phi = np.empty((n - k0, self.n_columns), order="F")
        for c, (kind, ch, lag) in enumerate(self.columns):
            if kind == "y":
                np.negative(data.y[k0 - lag : n - lag, ch], out=phi[:, c])
            else:
                phi[:, c] = data.u[k0 - lag : n - lag, ch]
        return phi, np.array(data.y[k0:])

    def stacked_regressor(
        self, experiments: Sequence[IOData]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Φ and targets of several experiments stacked; also the row offsets of each.

        Parameters
        ----------
        experiments : sequence of IOData
            The experiments; rows are built inside each one.

        Returns
        -------
        phi : ndarray, shape (rows, n_columns)
            The stacked regressor (Fortran order).
        y : ndarray, shape (rows, ny)
            The stacked targets.
        offsets : ndarray of int, shape (len(experiments) + 1,)
            Experiment e holds rows ``offsets[e]:offsets[e + 1]``.
        """
        for i, e in enumerate(experiments):
            self.check_data(e, where=f"experiment {i}")
        if len(experiments) == 1:
            phi, y = self.regressor(experiments[0])
            return phi, y, np.array([0, phi.shape[0]])
        parts = [self.regressor(e) for e in experiments]
        offsets = np.cumsum([0] + [p[0].shape[0] for p in parts])
        phi = np.asfortranarray(np.vstack([p[0] for p in parts]))
        return phi, np.vstack([p[1] for p in parts]), offsets

    # ------------------------------------------------------------ polynomials
    def polynomials(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Polynomial matrices ``(A, B)`` (:mod:`sysid.lti` convention) of a θ matrix.

        Parameters
        ----------
        theta : array_like, shape (n_columns, ny)
            Parameters; entries that are not free are taken as zero.

        Returns
        -------
        A : ndarray, shape (na + 1, ny, ny)
            ``A[0] = I``.
        B : ndarray, shape (nk + nb, ny, nu)
            ``B[l]`` multiplies ``u(k - l)``.

        Raises
        ------
        ValueError
            ``theta`` of another shape.
        """
        theta = np.asarray(theta, dtype=np.float64)
        if theta.shape != (self.n_columns, self.ny):
            raise ValueError(
                f"theta must have shape {(self.n_columns, self.ny)}; got {theta.shape}"
            )
        theta = np.where(self.free, theta, 0.0)
        pa = max([lag for kind, _, lag in self.columns if kind == "y"], default=0)
        pb = max([lag for kind, _, lag in self.columns if kind == "u"], default=0)
        A = np.zeros((pa + 1, self.ny, self.ny))
        A[0] = np.eye(self.ny)
        B = np.zeros((pb + 1, self.ny, self.nu))
        for c, (kind, ch, lag) in enumerate(self.columns):
            if kind == "y":
                A[lag, :, ch] = theta[c]
            else:
                B[lag, :, ch] = theta[c]
        return A, B

    def theta_from_polynomials(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """The θ matrix of polynomial matrices ``(A, B)`` (inverse of :meth:`polynomials`).

        Coefficients outside the structure must be zero; a known system's true
        θ for comparison with an estimate is obtained this way.

        Parameters
        ----------
        A : array_like, shape (pa + 1, ny, ny)
            Output polynomial matrix, ``A[0] = I``.
        B : array_like, shape (pb + 1, ny, nu)
            Input polynomial matrix.

        Returns
        -------
        ndarray, shape (n_columns, ny)
            The θ matrix.

        Raises
        ------
        ValueError
            Nonzero coefficients outside this structure.
        """
        A = np.asarray(A, dtype=np.float64)
        B = np.asarray(B, dtype=np.float64)
        theta = np.zeros((self.n_columns, self.ny))
        for c, (kind, ch, lag) in enumerate(self.columns):
            src = A if kind == "y" else B
            if lag < src.shape[0]:
                theta[c] = src[lag, :, ch]
        A2, B2 = self.polynomials(theta)
        pa, pb = max(A.shape[0], A2.shape[0]), max(B.shape[0], B2.shape[0])
        if not (
            np.array_equal(_pad(A, pa), _pad(A2, pa)) and np.array_equal(_pad(B, pb), _pad(B2, pb))
        ):
            raise ValueError("the polynomials have coefficients outside this ARX structure")
        return theta


def _pad(P: np.ndarray, n: int) -> np.ndarray:
    out = np.zeros((n, *P.shape[1:]))
    out[: P.shape[0]] = P
    return out
