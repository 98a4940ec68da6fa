"""A linear-bypass network: the best linear model, and an LSTM beside it on what it leaves.

The model is ``ŷ(t) = ŷ_L(t) + r̂(t)``: ``ŷ_L`` the free-run simulation of a
linear model (by default :class:`~estimators.n4sid.N4SID` with its own order
search on the training data), ``r̂`` an LSTM (:class:`~estimators.lstm.LSTM`)
that reads the inputs u(t) and the linear branch's output ŷ_L(t) and is
trained on the simulation error of the sum, ``y - ŷ_L - r̂`` (seed Eq. 17's
MSE). Its read-out starts at zero, so training starts from the linear model
itself: the structure the nonlinear system-identification literature
recommends over writing a linear model into a network's weights (SUBNET,
dynoNet; the linear branch of the 2024 nonlinear-benchmark baselines).

The network has to earn its place: the last ``held_out`` part of every
training record is kept from its training (and from the validation that picks
its weights), and the network is kept only when the sum's simulation error
is at least ``margin_db`` lower than the linear branch's alone in each half of
that part; otherwise the model *is* its linear branch
(``network_kept_`` False). When the linear branch reproduces the training
data to round-off (:data:`sysid.metrics.EXACT_DB`) there is nothing to learn and no network
is trained.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np
import pandas as pd

from estimators.lstm import LSTM, TrainingConvergence, training_convergence
from estimators.network_model import BypassModel, residual_data
from sysid import registry
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import ConvergenceWarning
from sysid.metrics import EXACT_DB
from sysid.model_selection import relative_error_db
from sysid.tags import EstimatorTags, get_tags

__all__ = ["LinearBypassLSTM"]


class _ResidualLSTM(LSTM):
    """The bypass network's LSTM: its read-out starts at zero, so the sum starts linear."""

    def _new_network(self, n_in: int, nu: int, ny: int) -> Any:
        import torch

        net = super()._new_network(n_in, nu, ny)
        with torch.no_grad():
            net.readout.weight.zero_()
            # zero in physical units: the output scaler adds its mean back
            mean = self.output_scaler_.mean_ / self.output_scaler_.scale_
            net.readout.bias.copy_(torch.as_tensor(-mean, dtype=net.readout.bias.dtype))
        return net


class LinearBypassLSTM(Estimator):
    """A linear model plus an LSTM on its residual, kept only when held-out data say so.

    Parameters
    ----------
    linear : str
        The linear branch: a registered estimator tagged ``linear`` (default
        ``"n4sid"``: :class:`~estimators.n4sid.N4SID`, its order and weighting
        from its own held-out search), fitted on all of the training data;
        its free-run simulation is the branch's output.
    linear_params : dict or None
        Its hyperparameters (None: its defaults).
    hidden_size, window, stride, batch_size, lr, lr_min, init_window, grad_clip
        The LSTM's (:class:`~estimators.lstm.LSTM`): 15 units as in the seed.
    epochs : int
        The LSTM's most epochs (the defaults: at most 1 200 Adam steps on the
        seed's 2 000 training samples, 4 per epoch, under a seventh of the plain
        LSTM's default 20 160; ``patience`` usually stops it far sooner).
    held_out : float
        The fraction at the end of every training record that the network
        never sees: the test of whether it is kept.
    validation_fraction : float
        The fraction at the end of the rest that the network's training
        validates on (its best weights kept, ``patience``).
    patience : int
        Epochs without a lower validation loss before training stops.
    margin_db : float
        How much lower (dB) the sum's simulation error must be than the
        linear branch's, in each half of the held-out part, for the network
        to be kept (3 dB: half the error power; a gain in one half alone is
        not one that holds).
    random_state : int
        Seed of the network's weights and of the order of its windows.
    device, n_threads, verbose
        As the LSTM's.

    Attributes
    ----------
    linear_ : Estimator
        The fitted linear branch.
    network_ : LSTM or None
        The fitted residual network (None when none was trained).
    network_kept_ : bool
        Whether the model uses the network (else it is ``linear_``).
    held_out_gain_db_ : float
        The linear branch's held-out simulation error over the sum's, dB
        (positive: the network helps; NaN when no network was trained).
    held_out_gains_db_ : tuple of float
        The same in each half of the held-out part (the rule reads both).
    linear_error_db_ : float
        The linear branch's simulation error on the training data, dB of the output.
    history_ : DataFrame
        The network's training curve (empty when none was trained).
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {
            "linear": "arx",
            "linear_params": {"na": 1, "nb": 1, "nk": 0},
            "epochs": 2,
            "hidden_size": 4,
            "window": 3,
            "stride": 2,
            "init_window": 1,
            "held_out": 0.3,
            "validation_fraction": 0.0,
            "margin_db": 0.0,
        }

    uses_measured_outputs = False

    def __init__(
        self,
        linear: str = "n4sid",
        linear_params: dict[str, Any] | None = None,
        hidden_size: int = 15,
        epochs: int = 300,
        window: int = 200,
        stride: int = 8,
        batch_size: int = 32,
        lr: float = 5e-3,
        lr_min: float = 1e-4,
        init_window: int = 10,
        grad_clip: float | None = 1.0,
        held_out: float = 0.25,
        validation_fraction: float = 0.2,
        patience: int = 30,
        margin_db: float = 3.0,
        random_state: int = 0,
        device: str = "auto",
        n_threads: int | None = None,
        verbose: bool = False,
    ) -> None:
        self.linear = linear
        self.linear_params = linear_params
        self.hidden_size = hidden_size
        self.epochs = epochs
        self.window = window
        self.stride = stride
        self.batch_size = batch_size
        self.lr = lr
        self.lr_min = lr_min
        self.init_window = init_window
        self.grad_clip = grad_clip
        self.held_out = held_out
        self.validation_fraction = validation_fraction
        self.patience = patience
        self.margin_db = margin_db
        self.random_state = random_state
        self.device = device
        self.n_threads = n_threads
        self.verbose = verbose

    def __sysid_tags__(self) -> EstimatorTags:
        """Nonlinear, trained on the simulation error; random starts; needs PyTorch."""
        return dataclasses.replace(
            super().__sysid_tags__(),
            linear=False,
            error_criterion="output error",
            uses_measured_outputs=False,
            training_curve=True,
            stochastic=True,
            requires=("torch",),
        )

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        """A quick linear branch and a tiny network (always trained: a zero margin)."""
        return [
            {
                "linear": "arx", "linear_params": {"na": 2, "nb": 2}, "epochs": 2,
                "hidden_size": 6, "window": 20, "stride": 5, "init_window": 5, "held_out": 0.3,
                "margin_db": 0.0,
            }
        ]  # fmt: skip

    def kernel_classes(self) -> list[type[Estimator]]:
        """The linear branch's kernels as well.

        Returns
        -------
        list of type
            This class and its linear branch's.
        """
        inner = [registry.get(self.linear)] if self.linear in registry.available() else []
        return [type(self), *inner]

    # --------------------------------------------------------------- checks
    def _linear(self) -> Estimator:
        """The unfitted linear branch."""
        if not isinstance(self.linear, str) or self.linear not in registry.available():
            raise ValueError(
                f"linear must be a registered estimator name; got {self.linear!r}; available: "
                f"{registry.available()}"
            )
        return registry.create(self.linear, **(self.linear_params or {}))

    def _validate_params(self) -> None:
        linear = self._linear()
        if not get_tags(linear).linear:
            raise ValueError(
                f"linear = {self.linear!r} is not tagged linear; a linear branch is ARX, N4SID, "
                "OE, ... (the registry's estimators tagged linear)"
            )
        v = self.held_out
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not 0 < v <= 0.5:
            raise ValueError(f"held_out must be a fraction in (0, 0.5]; got {v!r}")
        v = self.margin_db
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise ValueError(f"margin_db must be a number >= 0 (dB); got {v!r}")
        self._network()._validate_params()

    def _network(self) -> _ResidualLSTM:
        return _ResidualLSTM(
            hidden_size=self.hidden_size, epochs=self.epochs, window=self.window,
            stride=self.stride, batch_size=self.batch_size, lr=self.lr, lr_min=self.lr_min,
            init_window=self.init_window, grad_clip=self.grad_clip,
            validation_fraction=self.validation_fraction, patience=self.patience,
            random_state=self.random_state, device=self.device, n_threads=self.n_threads,
            verbose=self.verbose,
        )  # fmt: skip

    # ------------------------------------------------------------------ fit
    def _fit(self, experiments: list[IOData]) -> None:
        # the branch's own warnings (out-of-band poles, orders) are the sum's too
        self.linear_ = self._linear().fit(experiments)
        y_linear = [self.linear_.predict(e, horizon=None) for e in experiments]
        k0 = self.linear_.n_initial_
        self.linear_error_db_ = relative_error_db(
            (e.y[k0:], y[k0:]) for e, y in zip(experiments, y_linear, strict=True)
        )
        self.network_, self.network_kept_ = None, False
        self.held_out_gain_db_ = math.nan
        self.held_out_gains_db_: tuple[float, ...] = (math.nan, math.nan)
        self.history_ = pd.DataFrame(columns=["train_loss", "val_loss", "lr", "steps"])
        if self.linear_error_db_ <= EXACT_DB:
            return  # the linear branch is the system to round-off: nothing to learn
        residual = [residual_data(e, y) for e, y in zip(experiments, y_linear, strict=True)]
        starts = [e.n_samples - round(self.held_out * e.n_samples) for e in experiments]
        with warnings.catch_warnings():
            # the network's data are derived (u and the branch's output): their diagnostics are
            # not the user's; its convergence is judged below, by held-out data
            warnings.simplefilter("ignore")
            net = self._network().fit([r[:k] for r, k in zip(residual, starts, strict=True)])
        self.network_, self.history_ = net, net.history_
        # the residual is the linear branch's error: the sum's error relative to it, negated,
        # is how much the network gains (dB), over the held-out part and in each of its halves
        halves: list[list[tuple[np.ndarray, np.ndarray]]] = [[], []]
        for r, k in zip(residual, starts, strict=True):
            r_hat = net.predict(r, horizon=None)  # a free run over the whole record
            middle = (k + r.n_samples) // 2
            for half, part in zip(halves, (slice(k, middle), slice(middle, None)), strict=True):
                half.append((r.y[part], r_hat[part]))
        self.held_out_gain_db_ = -relative_error_db(halves[0] + halves[1])
        self.held_out_gains_db_ = tuple(-relative_error_db(half) for half in halves)
        gains = self.held_out_gains_db_
        self.network_kept_ = bool(min(gains) >= float(self.margin_db))
        record = training_convergence(net.history_, int(self.epochs))
        if not record.converged:
            warnings.warn(
                f"LinearBypassLSTM: its network: {record.summary()}; raise epochs or patience",
                ConvergenceWarning,
                stacklevel=3,
            )

    @property
    def convergence_(self) -> TrainingConvergence:
        """The network's convergence record (its validation loss; an early stop converges)."""
        self._check_fitted()
        return training_convergence(self.history_, int(self.epochs))

    @property
    def n_steps_(self) -> int:
        """Adam steps the network took (0 when none was trained)."""
        self._check_fitted()
        return int(self.history_["steps"].iloc[-1]) if len(self.history_) else 0

    # -------------------------------------------------------------- predict
    def _initial_window(self) -> int:
        k0 = self.linear_.n_initial_
        return max(k0, int(self.init_window)) if self.network_kept_ else k0

    def _input_memory(self) -> int:
        return max(self.linear_._input_memory(), self._initial_window())

    @property
    def model_(self) -> BypassModel:
        """The fitted sum as a value (:class:`~estimators.network_model.BypassModel`)."""
        self._check_fitted()
        kept = self.network_kept_ and self.network_ is not None
        network = self.network_.model_ if kept and self.network_ is not None else None
        linear = self.linear_.model_  # type: ignore[attr-defined]  # a linear estimator's
        return BypassModel(linear, network, self._initial_window())

    def artifacts(self, freqs_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The network's training curve and convergence record, when one was trained.

        Parameters
        ----------
        freqs_hz : ndarray, optional
            Frequencies (Hz) of the stored response, as for any estimator.

        Returns
        -------
        dict of str to ndarray
            The arrays, by :mod:`sysid.artifacts` key.
        """
        out = super().artifacts(freqs_hz)
        if self.network_ is not None:
            out.update(
                {k: v for k, v in self.network_.artifacts(None).items() if k.startswith("train")}
            )
        return out

    def summary(self) -> str:
        """What the model is: its linear branch, and whether the network earned its place.

        Returns
        -------
        str
            The linear branch's summary and the network's verdict.
        """
        self._check_fitted()
        head = (
            f"Linear-bypass network: linear branch {type(self.linear_).__name__} "
            f"(training simulation error {self.linear_error_db_:.1f} dB)"
        )
        if self.network_ is None:
            return head + "; no network trained (the linear branch is exact to round-off)."
        verdict = "kept" if self.network_kept_ else "not kept: the model is its linear branch"
        return (
            f"{head}; LSTM of {self.hidden_size} units on its residual, {self.n_steps_} Adam "
            f"steps, {self.convergence_.summary()}; held-out gain "
            f"{self.held_out_gain_db_:+.2f} dB (margin {self.margin_db:g} dB): {verdict}."
        )
