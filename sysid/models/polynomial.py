"""A fitted linear model in polynomial form, as a value (MATLAB's ``idpoly``).

Output i of the general polynomial model (Ljung, *System Identification*,
2nd ed., Sec. 4.2) is

.. math::

    \\sum_k A_{ik}(q)\\, y_k(t) = \\sum_j \\frac{B_{ij}(q)}{F_{ij}(q)}\\, u_j(t)
        + \\frac{C_i(q)}{D_i(q)}\\, e_i(t),

polynomials in q⁻¹ with A_ii, C_i, D_i, F_ij monic (coefficient 1 of q⁰);
A_ik for k ≠ i couples the outputs (the matrix A of the CAR model, seed
Eqs. 14-16); B_ij leads with its delay's zeros (``delays[i][j]`` of them).
ARX is C = D = F = 1; OE is A = C = D = 1; ARMAX is F = D = 1; BJ is A = 1.
With ``shared_denominator`` the inputs of an output share one F_i.

Prediction follows the model's structure: an equation-error model (C = D =
F = 1: ARX, seed Eq. 16) predicts by its difference equation from the
measured initial window, at every horizon (:func:`sysid.lti.predict`); a
model without F simulates the same way; every other prediction runs the
model's innovations state-space realisation (:meth:`PolynomialModel.to_state_space`:
one MIMO observer form without F, one block per input path and one for the
noise model with F).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from sysid import lti
from sysid.data import IOData
from sysid.models.base import DERIVED, ControlSystems, LinearModel, derived_window
from sysid.models.statespace import StateSpaceModel

if TYPE_CHECKING:
    import control

__all__ = ["PolynomialModel"]

Row = tuple[np.ndarray, ...]


def _frozen_poly(value: ArrayLike) -> np.ndarray:
    out = np.array(value, dtype=np.float64).reshape(-1)
    out.flags.writeable = False
    return out


def _frozen_rows(value: Sequence[Sequence[ArrayLike]]) -> tuple[Row, ...]:
    return tuple(tuple(_frozen_poly(p) for p in row) for row in value)


def _matrix(rows: Sequence[Sequence[np.ndarray]]) -> np.ndarray:
    """The ragged polynomials ``rows[i][k]`` as one ``(length, n_rows, n_cols)`` array."""
    length = max((p.size for row in rows for p in row), default=1)
    out = np.zeros((length, len(rows), len(rows[0]) if rows else 0))
    for i, row in enumerate(rows):
        for k, p in enumerate(row):
            out[: p.size, i, k] = p
    return out


def _block(num: np.ndarray, den: np.ndarray) -> tuple[np.ndarray, ...]:
    """Observer-canonical ``(F, G, H, D)`` of ``den(q) y = num(q) u`` for SISO or [inputs, e]."""
    num = np.atleast_2d(num)  # (inputs, coefficients)
    size = max(den.size, num.shape[1])
    A = np.zeros((size, 1, 1))
    A[: den.size, 0, 0] = den
    B = np.zeros((size, 1, num.shape[0]))
    B[: num.shape[1], 0, :] = num.T
    return lti.state_space_matrices(A, B)


def _z_pair(num_q: np.ndarray, den_q: np.ndarray) -> tuple[list[float], list[float]]:
    """Coefficients in q⁻¹ as python-control's descending powers of z (equal lengths)."""
    n = max(num_q.size, den_q.size)
    num = np.zeros(n)
    num[: num_q.size] = num_q
    den = np.zeros(n)
    den[: den_q.size] = den_q
    nz = np.flatnonzero(num)
    if nz.size == 0:
        return [0.0], [1.0]
    return num.tolist(), den.tolist()


@dataclass(frozen=True, eq=False)
class PolynomialModel(LinearModel):
    """A general discrete-time polynomial model (module docstring), immutable.

    Parameters
    ----------
    A : sequence of sequences of array_like
        ``A[i][k]``: the coefficients (of q⁰, q⁻¹, ...) of A_ik; ``A[i][i]``
        monic, ``A[i][k]`` (k ≠ i) leading with 0.
    B : sequence of sequences of array_like
        ``B[i][j]``: of B_ij, leading with ``delays[i][j]`` zeros.
    C, D : sequence of array_like, optional
        ``C[i]``, ``D[i]``: the noise model's numerator and denominator (1 by default).
    F : sequence of sequences of array_like, optional
        ``F[i][j]`` the denominator of path (i, j), or ``F[i][0]`` output
        i's one F when ``shared_denominator`` (1 by default).
    dt : float
        The sample time in seconds.
    delays : sequence of sequences of int, optional
        ``delays[i][j]``: the samples of pure delay of path (i, j) (the
        leading zeros of ``B[i][j]`` by default).
    noise_covariance : array_like, optional
        Covariance of the innovations e(t), (ny, ny).
    input_names, output_names : tuple of str, optional
    n_initial : int, optional
        The initial window (samples whose measured outputs set a prediction's
        state); by default the lags of the difference equation, and for a model
        with a noise model or F at least ``max(10, 2 ⌈n / ny⌉)`` of its realisation
        (:func:`~sysid.models.base.derived_window`).
    shared_denominator : bool
        The inputs of each output share one F.
    state_covariance, residual_variance : array_like, optional
        What the initial-state estimate of the realisation weighs
        (:class:`~sysid.models.StateSpaceModel`).
    parameter_covariance : sequence of array_like, optional
        Each output's asymptotic parameter covariance, when the fit kept it.

    Examples
    --------
    >>> m = PolynomialModel(A=[[[1.0, -0.5]]], B=[[[0.0, 1.0]]], dt=0.01, n_initial=1)
    >>> m.delays, m.structure
    (((1,),), 'ARX')
    """

    KIND: ClassVar[str] = "polynomial"

    A: Sequence[Sequence[np.ndarray]]
    B: Sequence[Sequence[np.ndarray]]
    C: Sequence[np.ndarray] = ()
    D: Sequence[np.ndarray] = ()
    F: Sequence[Sequence[np.ndarray]] = ()
    dt: float = 1.0
    delays: Sequence[Sequence[int]] = ()
    noise_covariance: np.ndarray | None = None
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    n_initial: int = DERIVED
    shared_denominator: bool = False
    state_covariance: np.ndarray | None = None
    residual_variance: np.ndarray | None = None
    parameter_covariance: Sequence[np.ndarray] | None = None

    def __post_init__(self) -> None:
        A, B = _frozen_rows(self.A), _frozen_rows(self.B)
        ny = len(A)
        if ny == 0 or any(len(row) != ny for row in A) or len(B) != ny:
            raise ValueError(
                "PolynomialModel: A must hold ny rows of ny polynomials and B ny rows; got "
                f"{[len(r) for r in A]} and {len(B)} rows"
            )
        nu = len(B[0])
        one = _frozen_poly([1.0])
        C = tuple(_frozen_poly(c) for c in self.C) or (one,) * ny
        D = tuple(_frozen_poly(d) for d in self.D) or (one,) * ny
        F = _frozen_rows(self.F) or tuple((one,) * (1 if self.shared_denominator else nu)
                                          for _ in range(ny))  # fmt: skip
        self._check(A, B, C, D, F, nu)
        delays = self.delays or tuple(
            tuple(int(np.argmax(b != 0)) if np.any(b) else b.size for b in row) for row in B
        )
        for name, value in {"A": A, "B": B, "C": C, "D": D, "F": F}.items():
            object.__setattr__(self, name, value)
        object.__setattr__(self, "delays", tuple(tuple(int(k) for k in row) for row in delays))
        cov = np.zeros((ny, ny)) if self.noise_covariance is None else self.noise_covariance
        for name, given in {"noise_covariance": cov, "state_covariance": self.state_covariance,
                            "residual_variance": self.residual_variance}.items():  # fmt: skip
            frozen = None if given is None else np.array(given, dtype=np.float64)
            if frozen is not None:
                frozen.flags.writeable = False
            object.__setattr__(self, name, frozen)
        if self.parameter_covariance is not None:
            covs = tuple(np.array(c, dtype=np.float64) for c in self.parameter_covariance)
            for c in covs:
                c.flags.writeable = False
            object.__setattr__(self, "parameter_covariance", covs)
        self._set_names(nu, ny)
        object.__setattr__(self, "dt", float(self.dt))
        object.__setattr__(self, "n_initial", self._window())
        object.__setattr__(self, "shared_denominator", bool(self.shared_denominator))

    def _window(self) -> int:
        """The initial window given, or :func:`~sysid.models.base.derived_window`'s."""
        if self.n_initial != DERIVED:
            if int(self.n_initial) < 0:
                raise ValueError(f"PolynomialModel: n_initial must be >= 0; got {self.n_initial}")
            return int(self.n_initial)
        return self._derived_window()

    def _derived_window(self) -> int:
        A, B = self.A_matrix, self.B_matrix
        memory = max(A.shape[0] - 1, B.shape[0] - 1)
        if self.equation_error:
            return memory
        return derived_window(self._realisation_matrices()[0].shape[0], self.n_outputs, memory)

    def _check(self, A: tuple[Row, ...], B: tuple[Row, ...], C: Row, D: Row,
               F: tuple[Row, ...], nu: int) -> None:  # fmt: skip
        ny = len(A)
        if any(len(row) != nu for row in B):
            raise ValueError(f"PolynomialModel: every row of B needs {nu} polynomials (inputs)")
        width = 1 if self.shared_denominator else nu
        if len(C) != ny or len(D) != ny or len(F) != ny or any(len(r) != width for r in F):
            raise ValueError(
                f"PolynomialModel: C and D need {ny} polynomials and F {ny} rows of {width}"
            )
        monic = [("A", i, A[i][i]) for i in range(ny)] + [("C", i, C[i]) for i in range(ny)]
        monic += [("D", i, D[i]) for i in range(ny)] + [
            ("F", i, f) for i in range(ny) for f in F[i]
        ]
        for name, i, p in monic:
            if p.size == 0 or p[0] != 1.0:
                raise ValueError(f"PolynomialModel: {name} of output {i + 1} must be monic "
                                 f"(coefficient 1 of q^0); got {p.tolist()}")  # fmt: skip

    # ------------------------------------------------------------ sizes
    @property
    def n_inputs(self) -> int:
        """The number of inputs nu."""
        return len(self.B[0])

    @property
    def n_outputs(self) -> int:
        """The number of outputs ny."""
        return len(self.A)

    @property
    def structure(self) -> str:
        """``ARX``, ``ARMAX``, ``OE``, ``BJ`` or ``general``: which polynomials are not 1."""

        def unit(ps: Sequence[np.ndarray]) -> bool:
            return all(p.size == 1 for p in ps)

        a = unit([self.A[i][i] for i in range(self.n_outputs)]) and not self.coupled
        c, d = unit(self.C), unit(self.D)
        f = unit([p for row in self.F for p in row])
        table = {(False, True, True, True): "ARX", (False, False, True, True): "ARMAX",
                 (True, True, True, False): "OE", (True, False, False, False): "BJ",
                 (True, True, False, False): "BJ", (True, False, True, False): "BJ"}  # fmt: skip
        return table.get((a, c, d, f), "ARX" if (a and c and d and f) else "general")

    @property
    def coupled(self) -> bool:
        """True when an output's equation reads another output (an A_ik ≠ 0, k ≠ i)."""
        ny = self.n_outputs
        return any(np.any(self.A[i][k]) for i in range(ny) for k in range(ny) if k != i)

    @property
    def equation_error(self) -> bool:
        """True for the ARX form (C = D = F = 1): predicted by its difference equation."""
        return all(p.size == 1 for p in (*self.C, *self.D, *(f for r in self.F for f in r)))

    @property
    def A_matrix(self) -> np.ndarray:
        """A(q⁻¹) as ``(na + 1, ny, ny)`` matrices (:mod:`sysid.lti`'s convention)."""
        return _matrix(self.A)

    @property
    def B_matrix(self) -> np.ndarray:
        """B(q⁻¹) as ``(nk + nb, ny, nu)`` matrices (:mod:`sysid.lti`'s convention)."""
        return _matrix(self.B)

    @property
    def input_memory(self) -> int:
        """The span of the input lags an output reads (``nb`` of an ARX(na, nb, nk))."""
        if self.equation_error:
            spans = [b.size - k for row, ks in zip(self.B, self.delays, strict=True)
                     for b, k in zip(row, ks, strict=True) if b.size > k]  # fmt: skip
            return max(1, max(spans, default=1))
        spans = []
        for i in range(self.n_outputs):
            na = self.A[i][i].size - 1
            for j in range(self.n_inputs):
                nb = self.B[i][j].size - self.delays[i][j]
                if nb:
                    f = self.F[i][0 if self.shared_denominator else j]
                    spans.append(na + nb + f.size - 1)
        return max(1, *spans) if spans else 1

    # ------------------------------------------------------- realisation
    @functools.cached_property
    def _no_f_polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Ā, [B̄, C̄])`` of ``Ā(q) y = B̄(q) u + C̄(q) e`` for a model without F.

        Row i is output i's equation times D_i: ``Ā_ik = D_i A_ik``,
        ``B̄_ij = D_i B_ij``, ``C̄`` diagonal.
        """
        ny, nu = self.n_outputs, self.n_inputs
        rows = []
        for i in range(ny):
            a = {k: self.A[i][k] for k in range(ny) if k == i or np.any(self.A[i][k])}
            b = [*self.B[i], *(self.C[i] if k == i else np.zeros(1) for k in range(ny))]
            Di = self.D[i]
            rows.append(({k: np.convolve(Di, v) for k, v in a.items()},
                         [np.convolve(Di, v) for v in b]))  # fmt: skip
        size = max(max(v.size for a, b in rows for v in [*a.values(), *b]), 2)
        A = np.zeros((size, ny, ny))
        B = np.zeros((size, ny, nu + ny))
        for i, (a, b) in enumerate(rows):
            for k, v in a.items():
                A[: v.size, i, k] = v
            for j, v in enumerate(b):
                B[: v.size, i, j] = v
        B[:, :, nu:] = B[:, :, nu:] * np.eye(ny)  # C̄ diagonal: e_i enters output i only
        return A, B

    def _output_blocks(self, i: int) -> list[tuple[tuple[np.ndarray, ...], tuple[int, ...]]]:
        """Output i's blocks of a model with F: ``(block, inputs)``, the inputs that drive it.

        One block per input with its own F, one driven by every input with a B
        when they share F; ``inputs = ()`` is the noise model's block.
        """
        Ai, Ci, Di = self.A[i][i], self.C[i], self.D[i]
        AD = np.convolve(Ai, Di)
        paths = [j for j in range(self.n_inputs) if self.B[i][j].size > self.delays[i][j]]
        out: list[tuple[tuple[np.ndarray, ...], tuple[int, ...]]] = []
        if self.shared_denominator:
            if paths:
                width = max(self.B[i][j].size for j in paths)
                num = np.zeros((len(paths), width))
                for row, j in enumerate(paths):
                    num[row, : self.B[i][j].size] = self.B[i][j]
                out.append((_block(num, np.convolve(Ai, self.F[i][0])), tuple(paths)))
        else:
            for j in paths:
                out.append((_block(self.B[i][j], np.convolve(Ai, self.F[i][j])), (j,)))
        if Ai.size > 1 or Ci.size > 1 or Di.size > 1:
            width = max(AD.size, Ci.size)
            c = np.zeros(width)
            c[: Ci.size] = Ci
            c[: AD.size] -= AD  # (C - A D) / (A D): the noise model less its direct term
            out.append((_block(c, AD), ()))
        return out

    def _with_f_matrices(self) -> tuple[np.ndarray, ...]:
        """``(A, B, C, D, K)`` of a model with F: the blocks of every output side by side."""
        ny, nu = self.n_outputs, self.n_inputs
        blocks = [(blk, i, inputs) for i in range(ny) for blk, inputs in self._output_blocks(i)]
        sizes = [blk[0].shape[0] for blk, _, _ in blocks]
        n = sum(sizes)
        A = scipy.linalg.block_diag(*[blk[0] for blk, _, _ in blocks]) if n else np.zeros((0, 0))
        B, K = np.zeros((n, nu)), np.zeros((n, ny))
        C, D = np.zeros((ny, n)), np.zeros((ny, nu))
        pos = 0
        for ((_F, G, H, Dm), i, inputs), m in zip(blocks, sizes, strict=True):
            C[i, pos : pos + m] = H[0]
            if not inputs:
                K[pos : pos + m, i] = G[:, 0]
            for col, j in enumerate(inputs):
                B[pos : pos + m, j] = G[:, col]
                D[i, j] += Dm[0, col]
            pos += m
        return A, B, C, D, K

    def _realisation_matrices(self) -> tuple[np.ndarray, ...]:
        """``(A, B, C, D, K)`` of the realisation (module docstring)."""
        nu = self.n_inputs
        if all(f.size == 1 for row in self.F for f in row):
            Abar, Bbar = self._no_f_polynomials
            F, G, H, Dm = lti.state_space_matrices(Abar, Bbar)
            return F, G[:, :nu], H, Dm[:, :nu], G[:, nu:]
        return self._with_f_matrices()

    @functools.cached_property
    def _realisation(self) -> StateSpaceModel:
        A, B, C, D, K = self._realisation_matrices()
        return StateSpaceModel(
            A=A, B=B, C=C, D=D, K=K, dt=self.dt, noise_covariance=self.noise_covariance,
            input_names=self.input_names, output_names=self.output_names,
            n_initial=self.n_initial, state_covariance=self.state_covariance,
            residual_variance=self.residual_variance,
        )  # fmt: skip

    def to_state_space(self) -> StateSpaceModel:
        """The innovations state-space realisation (module docstring).

        Returns
        -------
        StateSpaceModel
            The realisation, computed once (the same object on every call).
        """
        return self._realisation

    # ------------------------------------------------------- prediction
    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        """The difference equation from the measured window where the structure allows.

        An equation-error model at every horizon, a model without F in
        simulation: the state at the end of the initial window follows from
        the window's measured outputs and inputs exactly. Otherwise the
        realisation's Kalman predictor (:meth:`to_state_space`).
        """
        k0 = self.n_initial
        if self.equation_error:
            return lti.predict(self.A_matrix, self.B_matrix, data.u, data.y, horizon, k0=k0)
        simulation = horizon is None or horizon >= data.n_samples - k0
        if simulation and all(f.size == 1 for row in self.F for f in row):
            A, B = self._no_f_polynomials
            return lti.predict(A, B[:, :, : self.n_inputs], data.u, data.y, None, k0=k0)
        return self._realisation._predict(data, horizon)

    # ------------------------------------------------------ the systems
    def poles(self) -> np.ndarray:
        """The poles: the eigenvalues of the realisation's A.

        Returns
        -------
        ndarray of complex
            The poles (discrete time: |z| < 1 is stable).
        """
        if self.equation_error:
            return lti.poles(self.A_matrix, self.B_matrix)
        return self._realisation.poles()

    def frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """``G(e^{jωdt})`` at ``freqs_hz`` (Hz), shape (len, ny, nu).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (F, ny, nu)
            The plant's response from the inputs to the outputs.
        """
        if self.equation_error:
            f = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
            return lti.frequency_response(self.A_matrix, self.B_matrix, f, self.dt)
        return self._realisation.frequency_response(freqs_hz)

    def noise_frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """``H(e^{jωdt})`` at ``freqs_hz`` (Hz), shape (len, ny, ny).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (F, ny, ny)
            The noise model's response from the innovations to the outputs.
        """
        return self._realisation.noise_frequency_response(freqs_hz)

    def to_control(self) -> ControlSystems:
        """The plant G and noise model H as python-control state-space systems (one kind).

        Returns
        -------
        ControlSystems
            Both of the realisation (:meth:`to_state_space`), ``dt`` set.
        """
        return self._realisation.to_control()

    def to_transfer_functions(self) -> tuple[control.TransferFunction, control.TransferFunction]:
        """G(z) and H(z) as python-control transfer matrices, for inspection.

        Uncoupled, entry (i, j) of G is ``B_ij / (A_i F_ij)`` and H is diagonal
        ``C_i / (A_i D_i)``, in the model's own polynomials; coupled, both are
        computed from the realisation (:meth:`LinearModel.to_transfer_functions`).
        To simulate, use :meth:`to_control` (state space needs no slycot).

        Returns
        -------
        G : control.TransferFunction
            The plant, from the inputs to the outputs (discrete time, ``dt`` set).
        H : control.TransferFunction
            The noise model, from the innovations to the outputs.
        """
        if self.coupled:
            return super().to_transfer_functions()
        import control

        nums, dens = [], []
        for i in range(self.n_outputs):
            pairs = [_z_pair(self.B[i][j], np.convolve(self.A[i][i],
                     self.F[i][0 if self.shared_denominator else j]))
                     for j in range(self.n_inputs)]  # fmt: skip
            nums.append([n for n, _ in pairs])
            dens.append([d for _, d in pairs])
        ny = self.n_outputs
        hn = [[[0.0] for _ in range(ny)] for _ in range(ny)]
        hd = [[[1.0] for _ in range(ny)] for _ in range(ny)]
        for i in range(ny):
            hn[i][i], hd[i][i] = _z_pair(self.C[i], np.convolve(self.A[i][i], self.D[i]))
        outputs = list(self.output_names)
        G = control.tf(nums, dens, self.dt, inputs=list(self.input_names), outputs=outputs)
        H = control.tf(hn, hd, self.dt, inputs=self.noise_names(), outputs=outputs)
        return G, H

    # ------------------------------------------------------------ files
    def _arrays(self) -> dict[str, np.ndarray]:
        out: dict[str, np.ndarray] = {}
        for name in ("A", "B", "F"):
            for i, row in enumerate(getattr(self, name)):
                for k, p in enumerate(row):
                    out[f"{name}/{i}/{k}"] = p
        for name in ("C", "D"):
            for i, p in enumerate(getattr(self, name)):
                out[f"{name}/{i}"] = p
        out["delays"] = np.array(self.delays, dtype=np.int64)
        for name in ("noise_covariance", "state_covariance", "residual_variance"):
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        for i, c in enumerate(self.parameter_covariance or ()):
            out[f"parameter_covariance/{i}"] = c
        return out

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> PolynomialModel:
        def rows(name: str) -> list[list[np.ndarray]]:
            keys = sorted((tuple(int(x) for x in k.split("/")[1:]), k) for k in arrays
                          if k.startswith(name + "/"))  # fmt: skip
            out: list[list[np.ndarray]] = []
            for (i, _k), key in keys:
                while len(out) <= i:
                    out.append([])
                out[i].append(arrays[key])
            return out

        def flat(name: str) -> list[np.ndarray]:
            return [arrays[f"{name}/{i}"] for i in range(len(meta["output_names"]))
                    if f"{name}/{i}" in arrays]  # fmt: skip

        covs = flat("parameter_covariance")
        kept = ("noise_covariance", "state_covariance", "residual_variance")
        fields: dict[str, Any] = {name: arrays[name] for name in kept if name in arrays}
        return cls(
            A=rows("A"), B=rows("B"), C=flat("C"), D=flat("D"), F=rows("F"),
            delays=arrays["delays"].tolist(), parameter_covariance=covs or None,
            **fields, **meta,
        )  # fmt: skip
