"""Orders chosen from the training data: any estimator, a grid of orders, a validation slice.

A fixed low order is a choice, not a fact. :class:`OrderSearch` makes the
choice from data, as MATLAB's ``arxstruc``/``selstruc`` do for ARX and as
``GridSearchCV`` does for a scikit-learn model, but with a split that
respects time: every candidate order is fitted on the first
``1 - validation_fraction`` of each training experiment and scored by its
**simulation** error on the rest (never on test data); the smallest order
within ``parsimony_db`` of the best is chosen and refitted on all of the
training data. What the search saw is kept in ``search_`` (one row per
candidate, with the warnings its fit raised), the choice in ``best_params_``.

Example — output-error models with ``nb = nf = n`` for n in 2..10::

    search = OrderSearch("oe", orders=[2, 4, 6, 8, 10], order_params=["nb", "nf"],
                         params={"nk": 1}).fit(train)
    search.best_params_          # {'nk': 1, 'nb': 6, 'nf': 6}
    search.predict(test)         # the refitted best model's simulation

Several model forms are searched beside each other with ``alternatives``,
hyperparameter sets that are not orders — OE with one denominator per input
and with one shared by the inputs::

    search = OrderSearch("oe", orders=[4, 6, 8, 10], order_params=["nb", "nf"],
                         params={"nk": 1},
                         alternatives=[{"denominator": "per_input"},
                                       {"denominator": "shared"}]).fit(train)
    search.alternative_          # {'denominator': 'shared'}
    search.search_               # a row per order and form, a column "denominator"

The rule is the same over all of them: the smallest order within
``parsimony_db`` of the best candidate of any form, and at that order the
form with the lower validation error (the first listed on a tie).

Everything else — prediction, tags, artifacts, the learned attributes of the
chosen model (``poles_``, ``summary()``, ...) — is the chosen model's.

:func:`search_orders` is the search itself, the one of the toolkit: ARX's
automatic orders (``ARX(na="auto")``) run it too.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from sysid import registry
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import IdentifiabilityWarning, OrderLimitError, UnstableModelWarning
from sysid.model_selection import simulation_loss_db
from sysid.tags import EstimatorTags

__all__ = ["PARSIMONY_DB", "ROUND_OFF_DB", "OrderSearch", "search_orders"]

#: The smallest order whose validation error is this close (dB) to the best is chosen.
PARSIMONY_DB = 0.5
#: Validation errors below this (dB) are round-off: candidates there count as equally good.
ROUND_OFF_DB = -200.0


def search_orders(
    make: Callable[[int], Estimator],
    orders: Sequence[int],
    experiments: Sequence[IOData],
    validation_fraction: float,
    parsimony_db: float = PARSIMONY_DB,
    params_of: Callable[[int], Mapping[str, Any]] | None = None,
    what: str = "orders",
) -> tuple[int, pd.DataFrame]:
    """Choose an order n from ``orders``: the chosen n and the table of every candidate.

    Every candidate ``make(n)`` is fitted on the first ``1 - validation_fraction``
    of each experiment and scored by its simulation error on the rest
    (:func:`sysid.model_selection.simulation_loss_db`, never on test data);
    errors below :data:`ROUND_OFF_DB` count as equal, and the smallest n within
    ``parsimony_db`` of the best is chosen. The table has a row per candidate:
    ``n``, the columns ``params_of(n)`` gives, ``validation_db``, a ``note``
    (why a candidate could not be fitted, the warnings its fit raised) and
    ``chosen``, and ``stable`` (whether an LTI candidate's poles are all
    inside the unit circle; None for a model without poles): an unstable
    candidate, whose simulation diverges on a long enough record whatever
    its score on the validation slice, ranks below every stable one.
    :class:`~sysid.exceptions.OrderLimitError` when no candidate could be
    fitted and simulated.
    """
    ranked, table = _search(
        lambda n, _: make(n), orders, 1, lambda n, _: params_of(n) if params_of else {},
        experiments, validation_fraction, parsimony_db, what,
    )  # fmt: skip
    return int(table.loc[ranked[0], "n"]), table


def _search(
    make: Callable[[int, int], Estimator],
    orders: Sequence[int],
    n_alternatives: int,
    columns_of: Callable[[int, int], Mapping[str, Any]],
    experiments: Sequence[IOData],
    validation_fraction: float,
    parsimony_db: float,
    what: str,
) -> tuple[list[int], pd.DataFrame]:
    """:func:`search_orders` over every order n and alternative a: the ranked rows and the table.

    ``make(n, a)`` is the candidate, ``columns_of(n, a)`` its columns in the
    table; the rows run by order, then alternative. The smallest n within
    ``parsimony_db`` of the best of all is chosen, and at that n the
    alternative with the lowest validation error (the first on a tie).
    """
    fits, vals = [], []
    for e in experiments:
        cut = e.n_samples - max(1, round(validation_fraction * e.n_samples))
        fits.append(e[:cut])
        vals.append(e[cut:])
    rows = []
    for n in sorted(int(v) for v in orders):
        for a in range(n_alternatives):
            row: dict[str, Any] = {"n": n, **dict(columns_of(n, a))}
            row.update(validation_db=np.inf, note="", stable=None)
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                try:
                    candidate = make(n, a).fit(fits)
                    row["stable"] = _stable(candidate)
                    row["validation_db"] = simulation_loss_db(candidate, vals)
                except (ValueError, np.linalg.LinAlgError) as exc:
                    row["note"] = str(exc).split(";")[0]
            notes = sorted({type(w.message).__name__ for w in caught})
            if notes and not row["note"]:
                row["note"] = ", ".join(notes)
            rows.append(row)
    table = pd.DataFrame(rows)
    finite = table[np.isfinite(table["validation_db"])]
    if finite.empty:
        raise OrderLimitError(
            f"{what}: no candidate of orders {sorted(int(v) for v in orders)} could be fitted "
            f"and simulated; notes: {sorted(set(table['note']) - {''})}"
        )
    ranked = _ranked_rows(finite, parsimony_db)
    table["chosen"] = table.index == ranked[0]
    return ranked, table


def _radius(candidate: Estimator) -> float | None:
    """An LTI candidate's largest pole magnitude (None: a model without poles)."""
    radius = getattr(candidate, "spectral_radius_", None)
    return None if radius is None else float(radius)


def _stable(candidate: Estimator) -> bool | None:
    """Whether an LTI candidate's poles are all inside the unit circle (None: it has none)."""
    radius = _radius(candidate)
    return None if radius is None else radius < 1.0


def _unstable(stable: object) -> bool:
    """A ``stable`` entry of the search table that says unstable (not None, not True)."""
    return stable is not None and not pd.isna(stable) and not bool(stable)


def _ranked_rows(finite: pd.DataFrame, parsimony_db: float) -> list[int]:
    """The rows of the fitted candidates, best first; unstable ones after every stable one.

    The best is the smallest n within ``parsimony_db`` of the lowest loss
    among the stable candidates (those without poles count as stable; all
    candidates when none is), and at that n the lowest loss (the first
    alternative on a tie); the rest follow by loss, stable before unstable.
    """
    unstable = finite["stable"].map(_unstable).astype(bool)
    pool = finite[~unstable] if (~unstable).any() else finite
    loss = np.maximum(pool["validation_db"], ROUND_OFF_DB)  # round-off counts as equal
    good = loss[loss <= loss.min() + parsimony_db]
    at_n = good[pool.loc[good.index, "n"] == pool.loc[good.index, "n"].min()]
    best = int(at_n.idxmin())  # the first of the lowest: the first alternative on a tie
    order = finite.assign(_unstable=unstable, _loss=np.maximum(finite["validation_db"],
                                                               ROUND_OFF_DB))  # fmt: skip
    rest = order.drop(index=best).sort_values(["_unstable", "_loss", "n"], kind="stable")
    return [best, *(int(k) for k in rest.index)]


class OrderSearch(Estimator):
    """An estimator whose orders are chosen on a validation slice of the training data.

    Parameters
    ----------
    estimator : str
        Registry name of the estimator searched (``"arx"``, ``"oe"``,
        ``"n4sid"``, a plugin's name; :func:`sysid.registry.available`).
    orders : sequence of int
        The candidate orders n, tried in increasing order.
    order_params : sequence of str
        The hyperparameters set to n for a candidate (``["nb", "nf"]`` for an
        OE model, ``["order"]`` for N4SID).
    params : dict, optional
        The other hyperparameters of every candidate.
    alternatives : sequence of dict, optional
        Hyperparameter sets searched beside each other, each with every
        order (module docstring): ``[{"denominator": "per_input"},
        {"denominator": "shared"}]`` compares OE's or BJ's two forms. Their
        keys are hyperparameters of the estimator that are neither searched
        orders nor in ``params``; each becomes a column of ``search_``. The
        smallest order within ``parsimony_db`` of the best of all is chosen,
        and at that order the alternative with the lower validation error
        (the first listed on a tie).
    validation_fraction : float
        Share at the end of each training experiment on which the
        candidates are compared (0 < f < 1).
    parsimony_db : float
        The smallest order whose validation error is within this many dB of
        the best is chosen: no order that buys nothing.

    Attributes
    ----------
    best_params_ : dict
        The chosen candidate's hyperparameters (``params`` with the orders,
        and the chosen alternative's).
    alternative_ : dict
        The chosen alternative (``{}`` without ``alternatives``).
    best_estimator_ : Estimator
        That candidate refitted on all of the training data.
    search_ : DataFrame
        One row per candidate: n (and the alternative's hyperparameters), its
        validation simulation error (dB), the warnings of its fit and whether
        it was chosen.
    orders_ : dict
        The chosen orders, ``{param: n}``.
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
        "check_regressors_no_decision_function",
        "check_estimators_nan_inf",
        "check_fit2d_1feature",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {}

    def __init__(
        self,
        estimator: str = "arx",
        orders: Sequence[int] = (1, 2, 3, 4),
        order_params: Sequence[str] = ("na", "nb"),
        params: dict[str, Any] | None = None,
        validation_fraction: float = 0.25,
        parsimony_db: float = 0.5,
        alternatives: Sequence[dict[str, Any]] | None = None,
    ) -> None:
        self.estimator = estimator
        self.orders = orders
        self.order_params = order_params
        self.params = params
        self.validation_fraction = validation_fraction
        self.parsimony_db = parsimony_db
        self.alternatives = alternatives

    # ------------------------------------------------------------ parameters

    def kernel_classes(self) -> list[type[Estimator]]:
        """This class and the estimator it searches (whose kernels its fit runs).

        Returns
        -------
        list of type
            ``OrderSearch`` and, when ``estimator`` is a registered name, its class.
        """
        inner = [registry.get(self.estimator)] if self.estimator in registry.available() else []
        return [type(self), *inner]

    def _validate_params(self) -> None:
        if not isinstance(self.estimator, str) or self.estimator not in registry.available():
            raise ValueError(
                f"estimator must be a registered estimator name; got {self.estimator!r}; "
                f"available: {registry.available()}"
            )
        if self.estimator == "order-search":
            raise ValueError("estimator: an OrderSearch cannot search another OrderSearch")
        orders = list(self.orders) if not isinstance(self.orders, (str, bytes)) else [self.orders]
        if not orders or any(
            isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 0 for n in orders
        ):
            raise ValueError(
                f"orders must be a non-empty list of integers >= 0; got {self.orders!r}"
            )
        names = [self.order_params] if isinstance(self.order_params, str) else self.order_params
        valid = registry.get(self.estimator)._get_param_names()
        unknown = sorted(set(names) - set(valid)) if names else ["(none given)"]
        if unknown:
            raise ValueError(
                f"order_params {unknown} are not hyperparameters of {self.estimator!r}; "
                f"valid: {valid}"
            )
        if self.params is not None and not isinstance(self.params, dict):
            raise TypeError(f"params must be a dict of hyperparameters; got {self.params!r}")
        clash = sorted(set(self.params or {}) & set(names))
        if clash:
            raise ValueError(f"params {clash} are searched (order_params); leave them out")
        self._check_alternatives(names, valid)
        f = self.validation_fraction
        if isinstance(f, bool) or not isinstance(f, (int, float)) or not 0.0 < f < 1.0:
            raise ValueError(f"validation_fraction must lie in (0, 1); got {f!r}")
        p = self.parsimony_db
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not p >= 0:
            raise ValueError(f"parsimony_db must be a number >= 0 (dB); got {p!r}")
        for a in range(len(self._alternatives())):
            registry.create(self.estimator, **self._candidate_params(int(orders[0]), a))

    def _check_alternatives(self, names: Sequence[str], valid: Sequence[str]) -> None:
        alts = self.alternatives
        if alts is None:
            return
        if (
            isinstance(alts, (str, bytes, dict))
            or not isinstance(alts, Sequence)
            or not alts
            or not all(isinstance(a, dict) for a in alts)
        ):
            raise TypeError(
                "alternatives must be a non-empty list of dicts of hyperparameters (e.g. "
                f"[{{'denominator': 'per_input'}}, {{'denominator': 'shared'}}]); got {alts!r}"
            )
        keys = {k for a in alts for k in a}
        unknown = sorted(keys - set(valid))
        if unknown:
            raise ValueError(
                f"alternatives {unknown} are not hyperparameters of {self.estimator!r}; "
                f"valid: {valid}"
            )
        for what, clash in (
            ("searched (order_params)", keys & set(names)),
            ("in params too", keys & set(self.params or {})),
        ):
            if clash:
                raise ValueError(f"alternatives {sorted(clash)} are {what}; leave them out")

    def _order_names(self) -> list[str]:
        return (
            [self.order_params] if isinstance(self.order_params, str) else list(self.order_params)
        )

    def _alternatives(self) -> list[dict[str, Any]]:
        return [dict(a) for a in self.alternatives] if self.alternatives else [{}]

    def _candidate_params(self, n: int, alternative: int = 0) -> dict[str, Any]:
        return {
            **dict(self.params or {}),
            **self._alternatives()[alternative],
            **{name: n for name in self._order_names()},
        }

    # ------------------------------------------------------------------ tags
    def __sysid_tags__(self) -> EstimatorTags:
        """The searched estimator's tags; the orders it tries are its own sample counts.

        Before the fit: the tags of a candidate, made without validating it
        (``fit`` validates); the base tags when the estimator is not a
        registered name or the candidate cannot be made.
        """
        own = dataclasses.replace(super().__sysid_tags__(), order_params=("orders",))
        inner = vars(self).get("best_estimator_")
        if inner is None:
            if not isinstance(self.estimator, str) or self.estimator not in registry.available():
                return own
            try:
                first = int(sorted(int(n) for n in self.orders)[0])
                inner = registry.get(self.estimator)(**self._candidate_params(first))
            except (TypeError, ValueError, IndexError, KeyError):
                return own
        tags: EstimatorTags = inner.__sysid_tags__()
        return dataclasses.replace(tags, order_params=("orders",))

    # ------------------------------------------------------------------- fit
    def _fit(self, experiments: list[IOData]) -> None:
        alternatives = self._alternatives()
        ranked, table = _search(
            lambda n, a: registry.get(self.estimator)(**self._candidate_params(n, a)),  # validates
            self.orders, len(alternatives), lambda n, a: alternatives[a], experiments,
            self.validation_fraction, self.parsimony_db, f"OrderSearch({self.estimator!r})",
        )  # fmt: skip
        # The best refitted on all the data; if it is unstable there, the next candidate
        # stable on the validation slice, until one is stable (or the first refit is kept).
        fits: list[tuple[int, Estimator, list[warnings.WarningMessage]]] = []
        for row in [r for r in ranked if not _unstable(table.loc[r, "stable"])] or ranked[:1]:
            with warnings.catch_warnings(record=True) as caught:
                # the refit's identifiability warning is the search's own (raised by _diagnose)
                warnings.simplefilter("always")
                model = registry.get(self.estimator)(**self._row_params(table, row))
                fits.append((row, model.fit(experiments), caught))
            if not _unstable(_stable(model)):
                break
        row, best, caught = fits[-1] if not _unstable(_stable(fits[-1][1])) else fits[0]
        refused = [(r, float(_radius(m) or 0.0)) for r, m, _ in fits if r != row]
        for w in caught:
            if not issubclass(w.category, IdentifiabilityWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        table["chosen"] = table.index == row
        if refused:
            table.loc[[r for r, _ in refused], "note"] += "; unstable refitted on all the data"
            self._say_refused(table, refused, row, best)
        self.search_ = table
        self.alternative_ = alternatives[row % len(alternatives)]  # rows: by order, then form
        self.best_params_ = self._row_params(table, row)
        self.orders_ = {name: int(table.loc[row, "n"]) for name in self._order_names()}
        self.best_estimator_ = best

    def _row_params(self, table: pd.DataFrame, row: int) -> dict[str, Any]:
        """The hyperparameters of the search table's row ``row``."""
        return self._candidate_params(int(table.loc[row, "n"]), row % len(self._alternatives()))

    def _say_refused(
        self, table: pd.DataFrame, refused: list[tuple[int, float]], used: int, model: Estimator
    ) -> None:
        """Warn that the best candidates refitted on all the data are unstable; say what is used."""
        names = ", ".join(f"n = {table.loc[r, 'n']} (|z| = {radius:.4g})" for r, radius in refused)
        verb = "is" if len(refused) == 1 else "are"
        used_text = (
            f"n = {table.loc[used, 'n']}, the next candidate stable on all the data, is used"
            if not _unstable(_stable(model))
            else f"none is stable refitted, so the best, n = {table.loc[used, 'n']}, is used"
        )
        warnings.warn(
            f"OrderSearch({self.estimator!r}): the best validated candidate"
            f"{'s' * (len(refused) > 1)} {names} {verb} unstable refitted on all the data; "
            + used_text,
            UnstableModelWarning,
            stacklevel=4,
        )

    def _diagnose(self, experiments: list[IOData]) -> None:
        self.excitation_ = self.best_estimator_.excitation_
        if not self.excitation_.identifiable:
            warnings.warn(
                f"{type(self.best_estimator_).__name__}: " + "; ".join(self.excitation_.problems()),
                IdentifiabilityWarning,
                stacklevel=3,
            )

    def _initial_window(self) -> int:
        return int(self.best_estimator_.n_initial_)

    def _input_memory(self) -> int:
        return int(self.best_estimator_._input_memory())

    # ------------------------------------------------------------ prediction
    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the outer predict warns once for this call
            return self.best_estimator_.predict(data, horizon)

    def artifacts(self, freqs_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The chosen model's artifacts.

        Parameters
        ----------
        freqs_hz : ndarray, optional
            Frequencies (Hz) of the frequency response stored; None for none.

        Returns
        -------
        dict of str to ndarray
            ``best_estimator_.artifacts(freqs_hz)``.
        """
        self._check_fitted()
        out: dict[str, np.ndarray] = self.best_estimator_.artifacts(freqs_hz)
        return out

    def frequency_response(self, freqs_hz: Any) -> np.ndarray:
        """The chosen model's frequency response (when it has one).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (F, ny, nu)
            ``best_estimator_.frequency_response(freqs_hz)``.

        Raises
        ------
        AttributeError
            The searched estimator has no frequency response.
        """
        self._check_fitted()
        response = getattr(self.best_estimator_, "frequency_response", None)
        if response is None:
            raise AttributeError(f"{self.estimator!r} models have no frequency response")
        out: np.ndarray = response(freqs_hz)
        return out

    def summary(self) -> str:
        """The search table and the chosen model's summary (when it has one).

        Returns
        -------
        str
            The settings, every candidate's validation error, the chosen parameters
            and the chosen estimator's own summary.
        """
        self._check_fitted()
        forms = ""
        if self.alternatives:
            shown = (", ".join(f"{k}={v!r}" for k, v in a.items()) for a in self._alternatives())
            forms = f", each with {' | '.join(shown)}"
        lines = [
            f"OrderSearch over {self.estimator!r}: {', '.join(self._order_names())} = n{forms}, "
            f"validation simulation error on the last {self.validation_fraction:.0%} of the "
            "training data",
            self.search_.to_string(index=False),
            f"chosen: {self.best_params_}",
        ]
        inner = getattr(self.best_estimator_, "summary", None)
        if callable(inner):
            lines += ["", str(inner())]
        return "\n".join(lines)

    # ------------------------------------------------------- the chosen model
    @property
    def model_(self) -> Any:
        """The chosen estimator's fitted model (``best_estimator_.model_``)."""
        self._check_fitted()
        return self.best_estimator_.model_  # type: ignore[attr-defined]

    @property
    def poles_(self) -> np.ndarray:
        """The chosen estimator's poles."""
        self._check_fitted()
        return np.asarray(self.best_estimator_.poles_)

    @property
    def spectral_radius_(self) -> float:
        """The chosen estimator's largest pole magnitude."""
        self._check_fitted()
        return float(self.best_estimator_.spectral_radius_)

    def to_control(self) -> Any:
        """The chosen estimator's plant and noise model (python-control).

        Returns
        -------
        ControlSystems
            ``best_estimator_.to_control()``.
        """
        self._check_fitted()
        return self.best_estimator_.to_control()

    def __getattr__(self, name: str) -> Any:
        # learned attributes of the chosen model (poles_, spectral_radius_, ...)
        if name.endswith("_") and not name.startswith("__"):
            inner = vars(self).get("best_estimator_")
            if inner is not None:
                return getattr(inner, name)
            from sysid import exceptions

            raise exceptions.NotFittedError(
                f"this {type(self).__name__} is not fitted yet: it has no {name}; call "
                "fit(data) first"
            )
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")
