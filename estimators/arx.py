"""Least-squares CAR/ARX identification (seed Eqs. 14-16) for MIMO data.

The controlled auto-regressive (CAR) model of seed Eq. 14,
``A(z⁻¹) y(k) = z⁻ᵈ B(z⁻¹) u(k) + ξ(k)``, is linear in its parameters: written
as ``y(k) = φ(k)ᵀ θ + ξ(k)`` (Eq. 16), θ is the least-squares solution over all
measured rows k. With several outputs (the two tables) A is a matrix
polynomial: by default a full one, so each table's model contains the other
table's past motion, the coupling through the specimen of seed Eq. 2.

Example
-------
>>> from estimators import ARX
>>> model = ARX(na=4, nb=4, nk=1).fit(train)              # doctest: +SKIP
>>> print(model.summary())                                # doctest: +SKIP
>>> model.score_table(test, horizon=None)   # free-run simulation  # doctest: +SKIP
>>> model.score_table(test, horizon=1)      # one-step prediction  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from estimators.least_squares import SOLVERS, LeastSquaresSolution, solve_least_squares
from estimators.polynomial import ARXStructureMixin, polynomial_tags
from estimators.regressor import ARXStructure, check_rows, structure_size
from sysid import lti
from sysid.data import IOData
from sysid.diagnostics import ljung_box
from sysid.estimator import Estimator
from sysid.tags import EstimatorTags

if TYPE_CHECKING:  # pandas and scipy.stats are slow to import: only where used
    import pandas as pd

__all__ = ["ARX", "ARXResult"]


class ARX(Estimator, ARXStructureMixin):
    """MIMO ARX / CAR model identified by linear least squares (seed Eqs. 14-16).

    Parameters
    ----------
    na : int or array_like (ny, ny)
        Orders of A(q⁻¹): ``na[i][j]`` past values of output j in output i's
        equation. An int applies to every pair (``structure="full"``) or to the
        diagonal only (``structure="diagonal"``). Seed Eq. 14's ``p``.
    nb : int or array_like (ny, nu)
        Number of B(q⁻¹) coefficients per input-output pair (seed's ``q + 1``).
    nk : int or array_like (ny, nu)
        Input delay in samples (seed's ``d``); ``nk = 0`` means direct feedthrough.
    structure : {"full", "diagonal"}
        Full matrix polynomial A (cross-output terms) or MATLAB's per-output form.
    solver : {"auto", "cholesky", "qr", "lstsq", "ridge"}
        ``auto``: Cholesky on the normal equations unless the condition
        estimate exceeds ``qr_threshold``, then column-pivoted QR, and the
        minimum-norm solution (with a warning naming the rank and the
        dependent columns) when the regressor is rank-deficient — as a model
        of higher order than the plant has states is. ``lstsq``: always the
        minimum-norm SVD solution; ``ridge``: a Tikhonov penalty
        ``ridge_alpha`` on the scaled parameters (generalised
        cross-validation chooses it when None).
    qr_threshold : float
        Condition number of the column-scaled regressor above which ``auto``
        uses QR (the normal equations square the condition number).
    strict : bool
        Raise :class:`~sysid.exceptions.RankDeficientRegressorError` on a
        rank-deficient regressor instead of returning the minimum-norm solution.
    ridge_alpha : float, optional
        The ridge penalty of ``solver="ridge"`` (relative to regressor columns
        scaled to unit norm); None: generalised cross-validation.
    max_order : int
        With ``na="auto"`` and/or ``nb="auto"``: the orders tried, 1 to
        ``max_order`` (``na = nb = n`` when both are auto).
    validation_fraction : float
        With automatic orders: the share at the end of each training
        experiment on which candidates are compared by their simulation
        error (never the test data); the smallest order within 0.5 dB of the
        best is chosen and refitted on all of the training data.

    Attributes
    ----------
    theta_ : ndarray, shape (n_columns, ny)
        Column i is θ_i of seed Eq. 16 for output i; zero where a regressor
        column is not part of output i's model (see ``free_``).
    free_ : ndarray of bool, shape (n_columns, ny)
    regressor_names_ : list of str
        The name of each row of ``theta_``: ``-y1(k-1)``, ``u2(k-3)``, ...
    A_, B_ : ndarray
        Polynomial matrices, shapes ``(na+1, ny, ny)`` and ``(nb+nk, ny, nu)``,
        ``A_[0] = I`` (MATLAB's convention).
    noise_covariance_ : ndarray, shape (ny, ny)
        Covariance of the one-step residuals ξ(k) (maximum likelihood, /N).
    structure_ : ARXStructure
    result_ : ARXResult
        Statistics: standard errors, ``summary()``, AIC/BIC/FPE, whiteness tests.
    orders_ : dict
        The orders fitted, ``{"na": .., "nb": .., "nk": ..}`` (the chosen ones
        with automatic orders).
    order_search_ : DataFrame
        With automatic orders: every candidate and its simulation error on the
        validation slice (dB), with notes.
    excitation_ : ExcitationReport
        What the training inputs can identify (:mod:`sysid.excitation`).
    poles_, spectral_radius_ :
        The model's poles; it is stable when the largest |z| is below 1.
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"na": 1, "nb": 1, "nk": 0}

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    def __init__(
        self,
        na: Any = 4,
        nb: Any = 4,
        nk: Any = 1,
        structure: str = "full",
        solver: str = "auto",
        qr_threshold: float = 1e3,
        strict: bool = False,
        ridge_alpha: float | None = None,
        max_order: int = 12,
        validation_fraction: float = 0.25,
    ) -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.structure = structure
        self.solver = solver
        self.qr_threshold = qr_threshold
        self.strict = strict
        self.ridge_alpha = ridge_alpha
        self.max_order = max_order
        self.validation_fraction = validation_fraction

    def __sysid_tags__(self) -> EstimatorTags:
        """The polynomial model's tags; ``max_order`` counts samples too."""
        tags = polynomial_tags(super().__sysid_tags__())
        return dataclasses.replace(tags, order_params=(*tags.order_params, "max_order"))

    def _auto(self) -> tuple[str, ...]:
        return tuple(n for n in ("na", "nb") if isinstance(getattr(self, n), str))

    def _validate_params(self) -> None:
        self._check_structure_params(auto=("na", "nb"))
        if self.solver not in SOLVERS:
            raise ValueError(f"solver must be one of {list(SOLVERS)}; got {self.solver!r}")
        if (
            isinstance(self.qr_threshold, bool)
            or not isinstance(self.qr_threshold, (int, float))
            or not self.qr_threshold >= 1
        ):
            raise ValueError(f"qr_threshold must be a number >= 1; got {self.qr_threshold!r}")
        if not isinstance(self.strict, bool):
            raise TypeError(f"strict must be True or False; got {self.strict!r}")
        a = self.ridge_alpha
        if a is not None and (
            isinstance(a, bool) or not isinstance(a, (int, float)) or not np.isfinite(a) or a < 0
        ):
            raise ValueError(f"ridge_alpha must be None (cross-validated) or >= 0; got {a!r}")
        m = self.max_order
        if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
            raise ValueError(f"max_order must be an integer >= 1; got {m!r}")
        f = self.validation_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 < f < 1.0:
            raise ValueError(f"validation_fraction must lie in (0, 1); got {f!r}")
        if self._auto() and not isinstance(self.nk, (int, np.integer)):
            raise ValueError("automatic orders (na or nb = 'auto') need an integer nk")

    # ------------------------------------------------------------------ fit
    def _fit(self, experiments: list[IOData]) -> None:
        orders = (self.na, self.nb, self.nk)
        if self._auto():
            orders = self._choose_orders(experiments)
        self._fit_orders(experiments, orders)

    def _fit_orders(self, experiments: list[IOData], orders: tuple[Any, Any, Any]) -> None:
        first = experiments[0]
        size = structure_size(*orders, first.n_outputs, first.n_inputs, self.structure)
        check_rows(size, experiments)
        struct = self._make_structure(first, orders)
        phi, Y, offsets = struct.stacked_regressor(experiments)
        names = struct.names
        options: dict[str, Any] = {
            "solver": self.solver,
            "qr_threshold": self.qr_threshold,
            "strict": self.strict,
            "alpha": self.ridge_alpha,
        }
        theta = np.zeros((struct.n_columns, struct.ny))
        groups: list[tuple[list[int], np.ndarray, LeastSquaresSolution]] = []
        if struct.shared:
            sol = solve_least_squares(phi, Y, names, **options)
            theta[:] = sol.theta
            groups.append((list(range(struct.ny)), np.arange(struct.n_columns), sol))
        else:
            for i in range(struct.ny):
                cols = np.flatnonzero(struct.free[:, i])
                sol = solve_least_squares(
                    phi[:, cols], Y[:, [i]], [names[c] for c in cols], **options
                )
                theta[cols, i] = sol.theta[:, 0]
                groups.append(([i], cols, sol))
        residuals = Y - phi @ theta
        u_rows = np.vstack([e.u[struct.k0 :] for e in experiments])
        self._set_theta(struct, theta)
        self.orders_ = {"na": orders[0], "nb": orders[1], "nk": orders[2]}
        self.noise_covariance_ = residuals.T @ residuals / phi.shape[0]
        self.result_ = ARXResult(
            structure=struct,
            theta=theta,
            groups=groups,
            residuals=residuals,
            targets=Y,
            inputs=u_rows,
            offsets=offsets,
            orders=orders,
            structure_name=self.structure,
        )

    def _choose_orders(self, experiments: list[IOData]) -> tuple[Any, Any, Any]:
        """Automatic orders: the order search of :func:`estimators.order_search.search_orders`.

        Candidates n = 1 .. ``max_order`` (n for each automatic order), each
        fitted on the start of every training experiment and compared by its
        simulation error on the rest (``validation_fraction``).
        """
        from estimators.order_search import search_orders

        auto = self._auto()

        def orders(n: int) -> dict[str, Any]:
            na = n if "na" in auto else self.na
            nb = n if "nb" in auto else self.nb
            return {"na": na, "nb": nb, "nk": int(self.nk)}

        def make(n: int) -> ARX:
            o = orders(n)
            return ARX(o["na"], o["nb"], self.nk, self.structure, self.solver, self.qr_threshold,
                       False, self.ridge_alpha)  # fmt: skip

        best, table = search_orders(
            make, range(1, int(self.max_order) + 1), experiments, self.validation_fraction,
            params_of=orders, what=f"automatic orders up to max_order = {self.max_order}",
        )  # fmt: skip
        self.order_search_ = table
        chosen = orders(best)
        return chosen["na"], chosen["nb"], int(self.nk)

    # -------------------------------------------------------------- results
    def frequency_response_band(
        self, freqs_hz: Any, level: float = 0.95, n_samples: int = 400, seed: int = 0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Magnitude bounds of the frequency response from the parameter covariance.

        θ is drawn ``n_samples`` times from N(θ̂, σ² (ΦᵀΦ)⁻¹) per output (the
        covariance of :meth:`ARXResult.cov_params`), and the ``level``
        central interval of |G(e^{jωdt})| over the draws is returned as
        ``(lower, upper)``, each (F, ny, nu). Seeded: the same call, the same band.

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.
        level : float, default 0.95
            Probability of the central interval, in (0, 1).
        n_samples : int, default 400
            Number of parameter draws.
        seed : int, default 0
            Seed of the draws.

        Returns
        -------
        lower : ndarray, shape (F, ny, nu)
            Lower bound of the magnitude |G| (linear, not dB).
        upper : ndarray, shape (F, ny, nu)
            Upper bound of the magnitude |G|.

        Raises
        ------
        NotFittedError
            Before ``fit``.
        ValueError
            ``level`` outside (0, 1).
        """
        self._check_fitted()
        if not 0 < level < 1:
            raise ValueError(f"level must be in (0, 1); got {level!r}")
        freqs = np.atleast_1d(np.asarray(freqs_hz, dtype=float))
        rng = np.random.default_rng(seed)
        res = self.result_
        draws = np.repeat(self.theta_[None], n_samples, axis=0)
        for i in range(self.theta_.shape[1]):
            cols, sol = res._group_of(i)
            cov = res.sigma2[i] * sol.gram_inverse()
            draws[:, cols, i] = rng.multivariate_normal(
                self.theta_[cols, i], cov, size=n_samples, method="eigh"
            )
        mags = np.empty((n_samples, freqs.size, self.n_outputs_, self.n_inputs_))
        for k in range(n_samples):
            A, B = self.structure_.polynomials(draws[k])
            mags[k] = np.abs(lti.frequency_response(A, B, freqs, self.dt_))
        tail = 50 * (1 - level)
        return np.percentile(mags, tail, axis=0), np.percentile(mags, 100 - tail, axis=0)

    def summary(self) -> str:
        """A readable table of the estimates and fit statistics (see :class:`ARXResult`).

        Ends with what the training inputs can identify and whether the model
        is stable.

        Returns
        -------
        str
            The text of :meth:`ARXResult.summary`, with the excitation and stability
            notes.
        """
        self._check_fitted()
        return self.result_.summary(
            notes=[f"Excitation: {self.excitation_.summary()}.", self._stability_line()]
        )


def _orders_text(value: Any) -> str:
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    return str(np.asarray(value).tolist())


@dataclass(eq=False)
class ARXResult:
    """Statistics of a least-squares ARX fit, in the manner of statsmodels' results.

    All statistics are computed from what the fit left (factors, residuals) on
    first use and cached; nothing is refitted. ``nobs`` is the number of
    regressor rows (``N - k0`` per experiment, summed).

    Parameters
    ----------
    structure : ARXStructure
        The orders and the regressor's column layout.
    theta : ndarray, shape (n_columns, ny)
        The estimates, θ_i of seed Eq. 16 in column i.
    groups : list of (list of int, ndarray, LeastSquaresSolution)
        Each least-squares solve: the outputs it estimated, the regressor columns
        it used and its solution (factor, rank, condition).
    residuals : ndarray, shape (nobs, ny)
        One-step residuals ξ(k) of the training rows.
    targets : ndarray, shape (nobs, ny)
        The outputs y(k) the rows predicted.
    inputs : ndarray, shape (nobs, nu)
        The inputs u(k) of the same rows (for the residual-input correlation).
    offsets : ndarray of int
        Row offsets of the experiments: experiment e holds rows
        ``offsets[e]:offsets[e + 1]``.
    orders : tuple
        ``(na, nb, nk)`` as fitted (ints or matrices).
    structure_name : str
        ``"full"`` or ``"diagonal"``.
    """

    structure: ARXStructure
    theta: np.ndarray
    groups: list[tuple[list[int], np.ndarray, LeastSquaresSolution]]
    residuals: np.ndarray
    targets: np.ndarray
    inputs: np.ndarray
    offsets: np.ndarray
    orders: tuple[Any, Any, Any]
    structure_name: str

    # ------------------------------------------------------------ sizes
    @property
    def nobs(self) -> int:
        """Number of regressor rows N (over all experiments)."""
        return int(self.residuals.shape[0])

    @property
    def n_params(self) -> int:
        """Free parameters over all outputs (d in the criteria below)."""
        return self.structure.n_params

    @property
    def solvers(self) -> list[str]:
        """Factorisation used per solve: ``cholesky`` or ``qr``."""
        return [g[2].solver for g in self.groups]

    @property
    def condition_numbers(self) -> list[float]:
        """Condition number of the scaled regressor of each solved group of outputs."""
        return [g[2].condition_number for g in self.groups]

    def _group_of(self, i: int) -> tuple[np.ndarray, LeastSquaresSolution]:
        for outs, cols, sol in self.groups:
            if i in outs:
                return cols, sol
        raise IndexError(i)  # pragma: no cover

    def _output_index(self, output: int | str) -> int:
        names = self.structure.output_names
        if isinstance(output, str):
            if output not in names:
                raise ValueError(f"unknown output {output!r}; outputs: {list(names)}")
            return names.index(output)
        if not 0 <= int(output) < len(names):
            raise ValueError(f"output index {output} out of range 0..{len(names) - 1}")
        return int(output)

    # ------------------------------------------------------- per output
    @cached_property
    def ssr(self) -> np.ndarray:
        """Sum of squared one-step residuals per output."""
        return np.sum(self.residuals**2, axis=0)

    def df_resid(self, output: int | str) -> int:
        """Residual degrees of freedom of one output: rows minus its free parameters.

        Parameters
        ----------
        output : int or str
            The output, by index (from 0) or name.

        Returns
        -------
        int
            ``nobs - d_i``.
        """
        i = self._output_index(output)
        return self.nobs - int(self.structure.free[:, i].sum())

    @cached_property
    def sigma2(self) -> np.ndarray:
        """Unbiased residual variance per output, ``SSR / (nobs - d_i)`` (statsmodels' scale)."""
        d = self.structure.free.sum(axis=0)
        return self.ssr / (self.nobs - d)

    def cov_params(self, output: int | str) -> pd.DataFrame:
        """Covariance of output ``output``'s parameter estimates, ``σ² (ΦᵀΦ)⁻¹``.

        Parameters
        ----------
        output : int or str
            The output, by index (from 0) or name.

        Returns
        -------
        pandas.DataFrame
            Square, indexed both ways by the output's regressor names.
        """
        import pandas as pd

        i = self._output_index(output)
        cols, sol = self._group_of(i)
        names = [self.structure.names[c] for c in cols]
        return pd.DataFrame(self.sigma2[i] * sol.gram_inverse(), index=names, columns=names)

    def params(self, output: int | str) -> pd.Series:
        """θ_i (seed Eq. 16) of one output, indexed by regressor name.

        Parameters
        ----------
        output : int or str
            The output, by index (from 0) or name.

        Returns
        -------
        pandas.Series
            The output's free parameters, named ``coef``.
        """
        import pandas as pd

        i = self._output_index(output)
        cols, _ = self._group_of(i)
        return pd.Series(
            self.theta[cols, i], index=[self.structure.names[c] for c in cols], name="coef"
        )

    def bse(self, output: int | str) -> pd.Series:
        """Standard errors of the parameters of one output.

        Parameters
        ----------
        output : int or str
            The output, by index (from 0) or name.

        Returns
        -------
        pandas.Series
            ``sqrt(diag(cov_params(output)))``, named ``std err``.
        """
        import pandas as pd

        return pd.Series(
            np.sqrt(np.diag(self.cov_params(output).to_numpy())),
            index=self.params(output).index,
            name="std err",
        )

    def params_table(self, output: int | str, alpha: float = 0.05) -> pd.DataFrame:
        """Coefficients, standard errors, t, p-values and the (1 - alpha) interval.

        Parameters
        ----------
        output : int or str
            The output, by index (from 0) or name.
        alpha : float, default 0.05
            Significance level of the interval (Student's t with :meth:`df_resid`
            degrees of freedom).

        Returns
        -------
        pandas.DataFrame
            One row per parameter: ``coef``, ``std err``, ``t``, ``P>|t|`` and the
            interval's bounds.
        """
        import pandas as pd
        import scipy.stats

        coef = self.params(output)
        se = self.bse(output)
        df = self.df_resid(output)
        t = coef / se
        p = 2 * scipy.stats.t.sf(np.abs(t), df)
        q = scipy.stats.t.ppf(1 - alpha / 2, df)
        lo, hi = f"[{alpha / 2:g}", f"{1 - alpha / 2:g}]"
        return pd.DataFrame(
            {"coef": coef, "std err": se, "t": t, "P>|t|": p, lo: coef - q * se, hi: coef + q * se}
        )

    # --------------------------------------------------------- criteria
    @cached_property
    def noise_covariance(self) -> np.ndarray:
        """Maximum-likelihood residual covariance Λ = EᵀE / nobs."""
        return self.residuals.T @ self.residuals / self.nobs

    @cached_property
    def loss(self) -> float:
        """Loss function ``det(Λ)`` (MATLAB's ``LossFcn`` for multi-output models)."""
        return float(np.linalg.det(self.noise_covariance))

    @cached_property
    def llf(self) -> float:
        """Gaussian log-likelihood ``-N/2 (ny log 2π + log det Λ + ny)``."""
        ny = self.structure.ny
        _, logdet = np.linalg.slogdet(self.noise_covariance)
        return float(-0.5 * self.nobs * (ny * np.log(2 * np.pi) + logdet + ny))

    @property
    def aic(self) -> float:
        """Akaike's information criterion ``-2 llf + 2 d``."""
        return -2.0 * self.llf + 2.0 * self.n_params

    @property
    def bic(self) -> float:
        """Bayesian (Schwarz) information criterion ``-2 llf + d log N``."""
        return -2.0 * self.llf + self.n_params * np.log(self.nobs)

    @property
    def fpe(self) -> float:
        """Akaike's final prediction error ``det(Λ) (1 + d/N) / (1 - d/N)``."""
        r = self.n_params / self.nobs
        return self.loss * (1 + r) / (1 - r)

    @property
    def mdl(self) -> float:
        """Rissanen's minimum description length ``det(Λ) (1 + d log(N) / N)``, as ``selstruc``."""
        return self.loss * (1 + self.n_params * np.log(self.nobs) / self.nobs)

    @cached_property
    def r_squared(self) -> np.ndarray:
        """One-step coefficient of determination per output (centred)."""
        dev = self.targets - self.targets.mean(axis=0)
        return 1.0 - self.ssr / np.sum(dev**2, axis=0)

    # ------------------------------------------------------- residual tests
    def ljung_box(self, lags: int = 20) -> pd.DataFrame:
        """Ljung-Box test of residual whiteness per output (statsmodels ``acorr_ljungbox``).

        Residuals of several experiments are joined end to end; the
        boundaries contribute at most ``lags`` spurious products each.
        The degrees of freedom are ``lags`` (no correction for the ARX
        parameters), as in statsmodels' default.

        Parameters
        ----------
        lags : int, default 20
            Number of lags tested, samples.

        Returns
        -------
        pandas.DataFrame
            One row per output: ``lags``, ``lb_stat``, ``lb_pvalue``
            (:func:`sysid.diagnostics.ljung_box`).
        """
        return ljung_box(self.residuals, self.structure.output_names, lags)

    def cross_correlation(self, max_lag: int = 25) -> pd.DataFrame:
        """Normalised cross-correlation of residuals e_i(t) and inputs u_m(t - τ).

        A model that has captured the input dynamics leaves residuals
        uncorrelated with past inputs: values for τ >= 0 outside
        ``± attrs["confidence_99"] = 2.58 / sqrt(N)`` point to unmodelled
        dynamics (as MATLAB ``resid`` shows). Computed within each experiment.

        Parameters
        ----------
        max_lag : int, default 25
            Largest lag τ, samples, >= 0.

        Returns
        -------
        DataFrame
            Index ``lag`` τ = -max_lag .. max_lag; columns (output, input).
        """
        import pandas as pd

        if isinstance(max_lag, bool) or not isinstance(max_lag, (int, np.integer)) or max_lag < 0:
            raise ValueError(f"max_lag must be a non-negative integer; got {max_lag!r}")
        lags = np.arange(-max_lag, max_lag + 1)
        s = self.structure
        out = np.zeros((lags.size, s.ny, s.nu))
        see = np.zeros(s.ny)
        suu = np.zeros(s.nu)
        for a, b in zip(self.offsets[:-1], self.offsets[1:], strict=True):
            e = self.residuals[a:b] - self.residuals[a:b].mean(axis=0)
            u = self.inputs[a:b] - self.inputs[a:b].mean(axis=0)
            n = b - a
            see += np.sum(e**2, axis=0)
            suu += np.sum(u**2, axis=0)
            for k, tau in enumerate(lags):
                if abs(tau) >= n:
                    continue
                if tau >= 0:
                    out[k] += e[tau:].T @ u[: n - tau]
                else:
                    out[k] += e[: n + tau].T @ u[-tau:]
        with np.errstate(invalid="ignore", divide="ignore"):
            out /= np.sqrt(np.outer(see, suu))[None]
        cols = pd.MultiIndex.from_product(
            [s.output_names, s.input_names], names=["output", "input"]
        )
        df = pd.DataFrame(
            out.reshape(lags.size, -1), index=pd.Index(lags, name="lag"), columns=cols
        )
        df.attrs["confidence_99"] = 2.576 / np.sqrt(self.nobs)
        return df

    # ------------------------------------------------------------- summary
    def _output_lines(
        self, i: int, name: str, row: pd.Series, xc: pd.Series, conf: float
    ) -> list[str]:
        """Output i's part of :meth:`summary`: its parameters and residual tests."""
        tab = self.params_table(i)
        verdict = (
            "white at the 5 % level" if row["lb_pvalue"] > 0.05 else ("NOT white at the 5 % level")
        )
        worst = max(xc.items(), key=lambda kv: kv[1])
        flag = "inside" if worst[1] <= conf else "OUTSIDE"
        return [
            f"Output {name}: residual std {np.sqrt(self.sigma2[i]):.5g}, "
            f"one-step R² {self.r_squared[i]:.6f}, df_resid {self.df_resid(i)}",
            textwrap.indent(tab.to_string(float_format=lambda v: f"{v: .5g}"), "  "),
            f"  Ljung-Box Q({int(row['lags'])}) = {row['lb_stat']:.4g}, "
            f"p = {row['lb_pvalue']:.3g}: residuals {verdict}",
            f"  max |corr(e, u(t-τ))|, τ >= 0: {worst[1]:.3g} for {worst[0]} "
            f"({flag} the 99 % band ±{conf:.3g})",
        ]

    def summary(self, ljung_box_lags: int = 20, notes: Sequence[str] = ()) -> str:
        """A statsmodels-style text summary a student can read (``notes`` are added at the end).

        Parameters
        ----------
        ljung_box_lags : int, default 20
            Lags of the Ljung-Box whiteness test shown (at most ``nobs - 1``).
        notes : sequence of str, optional
            Lines added at the end.

        Returns
        -------
        str
            The data, the fit statistics (information criteria, R²), the parameter
            table of each output and the residual tests.
        """
        s = self.structure
        width = 86
        na, nb, nk = (_orders_text(v) for v in self.orders)
        lb = self.ljung_box(min(ljung_box_lags, self.nobs - 1))
        xc = self.cross_correlation(min(25, self.nobs - 1))
        conf = xc.attrs["confidence_99"]
        xc_pos = xc.loc[xc.index >= 0].abs().max()
        solver = ", ".join(sorted(set(self.solvers)))
        deficient = [g[2] for g in self.groups if g[2].rank_deficient]
        if deficient:
            worst = min(deficient, key=lambda sol: sol.rank)
            solver += f" (rank {worst.rank} of {worst.theta.shape[0]})"
        cond = max(self.condition_numbers)

        def pair(lk: str, lv: str, rk: str, rv: str) -> str:
            return f"{lk:<18}{lv:<25}{rk:<23}{rv:>20}"

        lines = [
            "ARX (CAR) model, least squares — seed Eqs. 14-16".center(width),
            "=" * width,
            pair("Outputs:", ", ".join(s.output_names), "Regressor rows N:", str(self.nobs)),
            pair("Inputs:", ", ".join(s.input_names), "Experiments:", str(len(self.offsets) - 1)),
            pair("Structure:", self.structure_name, "Parameters d:", str(self.n_params)),
            pair("na / nb / nk:", f"{na} / {nb} / {nk}", "First row k0:", str(s.k0)),
            pair("Solver:", solver, "Condition number:", f"{cond:.4g}"),
            pair("Loss det(Λ):", f"{self.loss:.5g}", "FPE:", f"{self.fpe:.5g}"),
            pair("Log-likelihood:", f"{self.llf:.6g}", "AIC:", f"{self.aic:.6g}"),
            pair("MDL:", f"{self.mdl:.5g}", "BIC:", f"{self.bic:.6g}"),
            "=" * width,
        ]
        for i, name in enumerate(s.output_names):
            lines += self._output_lines(i, name, lb.loc[name], xc_pos[name], conf)
            lines.append("-" * width)
        lines.append(
            "Parameters θ_i follow seed Eq. 16: rows '-yj(k-l)' hold a-coefficients, "
            "'um(k-l)' b-coefficients."
        )
        if deficient:
            lines.append(
                "The regressor is rank-deficient: the minimum-norm solution; single parameters "
                "and their standard errors are not determined."
            )
        lines += [textwrap.fill(n, width) for n in notes]
        return "\n".join(lines)
