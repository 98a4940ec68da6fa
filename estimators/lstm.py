"""The LSTM estimator of the seed (Sections 3.2 and 4), on the same contract as ARX.

A one-to-one LSTM maps the reference accelerations u(t) of the two tables to
their measured accelerations y(t), step by step (seed Fig. 5): one hidden
layer of 15 units, a linear read-out, MSE loss (Eq. 17), Adam. Prediction with
``horizon=None`` runs it over the whole input sequence: a free-run simulation,
as in the seed.

Beyond the seed, two things make the identified model usable on data that
do not start at rest (the seed's test half starts 20 s into a record):

* **initial state from the initial window.** A linear encoder maps the first
  ``init_window`` samples of measured (u, y) to the LSTM's initial hidden and
  cell state — the measured outputs are used there only, as MATLAB
  ``compare`` uses them to set initial conditions. Training windows start
  anywhere in the record and are initialised the same way, so the network
  learns to pick up a moving system. ``init_window=0`` starts from a zero
  state (the seed's set-up).
* **an autoregressive mode** (``autoregressive=True``) adds the past measured
  output y(t-1) to the inputs, for one-step prediction; its simulation feeds
  back its own predictions.

Inputs and outputs are standardised with scikit-learn ``StandardScaler`` s
fitted on the training data only. ``random_state`` seeds the weights and the
order of the training windows: the same seed gives identical predictions on
the CPU.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import math
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd
from sklearn.preprocessing import StandardScaler

from estimators.network_model import NetworkModel, network_inputs
from sysid import __version__, progress
from sysid import artifacts as art
from sysid._atomic import atomic_open
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import ConvergenceWarning, DataFormatError
from sysid.tags import EstimatorTags


class _LazyTorch:
    """``torch``, imported on first use: importing this module (or listing the estimators)
    does not load PyTorch, which takes seconds."""

    _module: Any = None

    @classmethod
    def import_module(cls) -> Any:
        if cls._module is None:
            try:
                import torch as module
            except ImportError as exc:  # pragma: no cover - the extra is installed by make test
                raise ImportError(
                    "the LSTM estimator needs PyTorch: pip install 'shaketable-sysid[lstm]'"
                ) from exc
            cls._module = module
        return cls._module

    def __getattr__(self, name: str) -> Any:
        return getattr(self.import_module(), name)


if TYPE_CHECKING:
    import torch

    from estimators.lstm_network import Network as _Network
else:
    torch = _LazyTorch()


def _network_type() -> type[_Network]:
    """The network class (its module imports PyTorch: only when a network is built)."""
    _LazyTorch.import_module()
    from estimators.lstm_network import Network

    return Network


__all__ = [
    "CONVERGENCE_DB",
    "LEARNED_DB",
    "LSTM",
    "TrainingConvergence",
    "TrainingDivergedError",
    "training_convergence",
]

FORMAT = "shaketable-sysid LSTM"
FORMAT_VERSION = 2  # 2: the weights carry a SHA-256 that load() verifies
SCHEDULES = ("cosine", "step", "constant")
DEVICES = ("auto", "cpu", "cuda")


#: A batch loss this many times the first one means training diverged (the loss is on
#: standardised data, about 1 at the start: a growth by a million is never learning).
DIVERGENCE_FACTOR = 1e6


#: A fit counts as converged when the last doubling of its training budget lowered its loss by
#: at most this many dB (:func:`training_convergence`).
CONVERGENCE_DB = 1.0
#: ... and when its loss has fallen at least this many dB below the first epoch's: a curve still
#: on its initial plateau gains little from a doubling without having converged.
LEARNED_DB = 3.0


@dataclasses.dataclass(frozen=True)
class TrainingConvergence:
    """Whether doubling an LSTM's training budget would still improve it.

    Made by :func:`training_convergence` from the training curve.

    Attributes
    ----------
    curve : str
        ``"validation"`` (the held-out loss, when there is a validation split)
        or ``"training"``.
    epochs, steps : int
        Epochs trained and Adam steps taken.
    gain_db : float
        What the last doubling of the budget (the second half of the epochs)
        gained: ``10·log10(loss at half the epochs / loss at the end)``, dB.
    threshold_db : float
        The largest gain that counts as converged (:data:`CONVERGENCE_DB`).
    total_db : float
        What the whole training gained: first epoch to the end, dB.
    stopped_early : bool
        Training ended by ``patience``: the validation loss had stopped improving.
    converged : bool
    """

    curve: str
    epochs: int
    steps: int
    gain_db: float
    threshold_db: float
    stopped_early: bool
    converged: bool
    total_db: float = math.nan

    def summary(self) -> str:
        """One line a reader can check against the training curve."""
        if self.stopped_early:
            return (f"converged: the validation loss stopped improving (early stop after "
                    f"{self.epochs} epochs, {self.steps} Adam steps)")  # fmt: skip
        if math.isnan(self.gain_db):
            return (f"not converged: {self.epochs} epochs ({self.steps} Adam steps) are too few "
                    "to judge (the rule needs four)")  # fmt: skip
        if self.gain_db <= self.threshold_db and not self.converged:
            return (
                f"not converged: the {self.curve} loss fell only {self.total_db:.2f} dB below "
                f"its first epoch's in {self.epochs} epochs ({self.steps} Adam steps; at least "
                f"{LEARNED_DB:g} dB shows learning has started)"
            )
        verdict = "converged" if self.converged else "not converged"
        return (
            f"{verdict}: the last doubling of the budget (epochs {self.epochs // 2} -> "
            f"{self.epochs}, {self.steps} Adam steps in all) lowered the {self.curve} loss by "
            f"{self.gain_db:.2f} dB ({'<=' if self.converged else '>'} {self.threshold_db:g} dB)"
        )


def training_convergence(
    history: pd.DataFrame, epochs: int, threshold_db: float = CONVERGENCE_DB
) -> TrainingConvergence:
    """The convergence record of a training curve (``LSTM.history_``) planned for ``epochs``.

    The rule: a loss that falls as a power of the number of steps gains the
    same number of dB from every doubling of the budget, so the gain of the
    last doubling — from half the epochs to the end — is what the next one
    is expected to gain. The fit counts as converged when that gain is at
    most ``threshold_db``. The rule reads the curve of one schedule: under a
    learning rate annealed over the budget (the default cosine) the curve
    flattens at its end because the rate does, and a run with twice the
    epochs, annealed over its own budget, can gain more than the last half
    showed (on the travelling-wave data, 60 epochs' last doubling gained 1.0-1.5 dB
    while 400 epochs gained 14 dB more). "Not converged" is therefore
    reliable; "converged" under a decaying rate is not a guarantee. The loss at a
    point is the mean training loss over the tenth of the epochs before it,
    or, with a validation split, the best validation loss up to it (the
    weights kept are the best ones). A training that ``patience`` ended
    early has converged by its own rule (the validation loss stopped
    improving). A curve whose loss has not fallen :data:`LEARNED_DB` below
    the first epoch's is still on its initial plateau: not converged. Fewer
    than four epochs: no rule applies (not converged).
    """
    n = len(history)
    steps = int(history["steps"].iloc[-1]) if n and "steps" in history else 0
    val = history["val_loss"].to_numpy(dtype=float) if n else np.zeros(0)
    has_val = bool(n and np.isfinite(val).any())
    curve = "validation" if has_val else "training"
    if has_val and n < epochs:
        return TrainingConvergence(curve, n, steps, math.nan, threshold_db, True, True)
    if n < 4:
        return TrainingConvergence(curve, n, steps, math.nan, threshold_db, False, False)
    half, width = n // 2, max(1, n // 10)
    if has_val:
        ok = np.where(np.isfinite(val), val, np.inf)
        before, end = float(np.min(ok[:half])), float(np.min(ok))
    else:
        train = history["train_loss"].to_numpy(dtype=float)
        before, end = float(np.mean(train[half - width : half])), float(np.mean(train[-width:]))
    first = float(val[0] if has_val and np.isfinite(val[0]) else history["train_loss"].iloc[0])
    gain = 10 * math.log10(before / end) if before > 0 and end > 0 else math.inf
    total = 10 * math.log10(first / end) if first > 0 and end > 0 else math.inf
    converged = gain <= threshold_db and total >= LEARNED_DB
    return TrainingConvergence(curve, n, steps, gain, threshold_db, False, converged, total)


def _weights_digest(state: Any) -> str:
    """SHA-256 of a state_dict: its names, shapes, dtypes and bytes, in order."""
    import hashlib

    h = hashlib.sha256()
    for name, tensor in state.items():
        arr = tensor.detach().cpu().contiguous().numpy()
        h.update(name.encode())
        h.update(str(arr.dtype).encode() + str(arr.shape).encode())
        h.update(arr.tobytes())
    return h.hexdigest()


class TrainingDivergedError(FloatingPointError):
    """The training loss became NaN or infinite (names the epoch)."""


@contextlib.contextmanager
def _threads(n: int) -> Iterator[None]:
    old = torch.get_num_threads()
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(old)


@dataclasses.dataclass
class _BestWeights:
    """The weights of the lowest validation loss so far, for early stopping."""

    loss: float = math.inf
    epoch: int = 0
    state: dict[str, torch.Tensor] | None = None
    #: Epochs since the last new lowest loss.
    waited: int = 0

    def offer(self, loss: float, epoch: int, net: _Network) -> None:
        """Keep the network's weights if ``loss`` is the lowest yet, else count one more wait."""
        if loss < self.loss:
            self.loss, self.epoch, self.waited = loss, epoch, 0
            self.state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        else:
            self.waited += 1


def _report_epoch(
    bar: Any, epoch: int, epochs: int, train_loss: float, val_loss: float, validated: bool
) -> None:
    """Report an epoch's losses to the progress listeners and on the progress bar."""
    progress.report(
        progress.ProgressEvent(
            "LSTM epoch", epoch + 1, epochs, (("loss", train_loss), ("val", val_loss))
        )
    )
    if validated:
        bar.set_postfix(train=f"{train_loss:.2e}", val=f"{val_loss:.2e}")
    else:  # no validation split: no val= to show
        bar.set_postfix(train=f"{train_loss:.2e}")


class LSTM(Estimator):
    """LSTM identification of the dual table (seed Sections 3.2 and 4).

    Parameters
    ----------
    hidden_size : int
        Units per LSTM layer (seed: 15).
    num_layers : int
        LSTM layers (seed: 1).
    lr : float
        Adam's initial learning rate.
    lr_schedule : {"cosine", "step", "constant"}
        Cosine decay to ``lr_min`` over the epochs; ``step`` halves the rate
        every quarter of the epochs; ``constant``.
    lr_min : float
        Final learning rate of the cosine schedule.
    epochs : int
        Passes over the training windows (the defaults make 20 160 Adam
        steps on the seed's 2 000 training samples: the seed's 20 000 iterations).
    window : int
        Samples per training window (after the initial window).
    stride : int
        Samples between the starts of consecutive training windows.
    batch_size : int
        Windows per Adam step.
    init_window : int
        Samples of measured (u, y) from which the initial state is encoded;
        0 starts from a zero state. The model's ``n_initial_``.
    burn_in : int
        Samples after the initial window left out of the loss.
    weight_decay : float
        Adam's L2 penalty.
    grad_clip : float or None
        Largest gradient norm (None: no clipping).
    validation_fraction : float
        Fraction at the end of each training record held out for the
        validation loss (0: none).
    patience : int or None
        Stop when the validation loss has not improved for this many epochs
        and restore the best weights (None: train all epochs; the best
        validation weights are still restored when validating).
    autoregressive : bool
        Add the past measured output y(t-1) to the inputs.
    random_state : int
        Seed of the weights and of the order of the training windows.
    device : {"auto", "cpu", "cuda"}
        ``auto``: CUDA when available, else the CPU.
    n_threads : int or None
        CPU threads for torch during fit and predict (None: 1 — for a network
        this small more threads only add overhead on this machine's 2 cores).
    verbose : bool
        Show a tqdm progress bar with the training and validation loss.

    Attributes
    ----------
    history_ : DataFrame
        Per epoch: ``train_loss``, ``val_loss`` (standardised MSE, Eq. 17), ``lr`` and
        ``steps`` (Adam steps taken by the end of the epoch): the training and
        validation curves.
    convergence_ : TrainingConvergence
        Whether doubling the budget would still improve the fit, by the rule of
        :func:`training_convergence` (the last doubling gained at most
        :data:`CONVERGENCE_DB` dB); a fit that did not converge warns
        (:class:`~sysid.exceptions.ConvergenceWarning`, saying by how much).
    converged_ : bool
        ``convergence_.converged``.
    n_steps_ : int
        Adam steps taken (the seed ran 20 000 iterations).
    input_scaler_, output_scaler_ : StandardScaler
    network_ : torch.nn.Module
    best_epoch_ : int
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {
            "epochs": 40,
            "hidden_size": 6,
            "window": 8,
            "stride": 4,
            "init_window": 2,
            "verbose": False,
        }

    def __init__(
        self,
        hidden_size: int = 15,
        num_layers: int = 1,
        lr: float = 5e-3,
        lr_schedule: str = "cosine",
        lr_min: float = 1e-4,
        epochs: int = 720,
        window: int = 200,
        stride: int = 2,
        batch_size: int = 32,
        init_window: int = 10,
        burn_in: int = 0,
        weight_decay: float = 0.0,
        grad_clip: float | None = 1.0,
        validation_fraction: float = 0.0,
        patience: int | None = None,
        autoregressive: bool = False,
        random_state: int = 0,
        device: str = "auto",
        n_threads: int | None = None,
        verbose: bool = True,
    ) -> None:
        self.hidden_size = hidden_size
        self.num_layers = num_layers
        self.lr = lr
        self.lr_schedule = lr_schedule
        self.lr_min = lr_min
        self.epochs = epochs
        self.window = window
        self.stride = stride
        self.batch_size = batch_size
        self.init_window = init_window
        self.burn_in = burn_in
        self.weight_decay = weight_decay
        self.grad_clip = grad_clip
        self.validation_fraction = validation_fraction
        self.patience = patience
        self.autoregressive = autoregressive
        self.random_state = random_state
        self.device = device
        self.n_threads = n_threads
        self.verbose = verbose

    @property
    def uses_measured_outputs(self) -> bool:  # type: ignore[override]
        """One-step prediction reads past measured outputs only in autoregressive mode."""
        return bool(self.autoregressive)

    def __sysid_tags__(self) -> EstimatorTags:
        """Nonlinear, trained on the simulation error (one-step error when autoregressive)."""
        return dataclasses.replace(
            super().__sysid_tags__(),
            linear=False,
            error_criterion="equation error" if self.autoregressive else "output error",
            training_curve=True,
            stochastic=True,
            requires=("torch",),
            order_params=("window", "init_window"),
        )

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        """Tiny, quick networks: one per mode (output-error and autoregressive)."""
        quick: dict[str, Any] = {
            "epochs": 2, "hidden_size": 6, "window": 40, "stride": 20, "init_window": 5,
            "verbose": False,
        }  # fmt: skip
        return [quick, {**quick, "autoregressive": True}]

    def artifacts(self, freqs_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The training loss per epoch, Adam steps by then, and the convergence record's verdict.

        Parameters
        ----------
        freqs_hz : ndarray, optional
            Unused by the network (it has no frequency response of its own).

        Returns
        -------
        dict of str to ndarray
            The training curve and the iterations, by :mod:`sysid.artifacts` key.
        """
        out = super().artifacts(freqs_hz)
        out[art.TRAIN_LOSS] = self.history_["train_loss"].to_numpy()
        out[art.TRAIN_STEPS] = self.history_["steps"].to_numpy(dtype=np.int64)
        record = self.convergence_
        out[art.TRAIN_GAIN_DB] = np.array([record.gain_db])
        out[art.TRAIN_CONVERGED] = np.array([int(record.converged)], dtype=np.int64)
        return out

    # --------------------------------------------------------------- checks
    def _validate_params(self) -> None:
        def integer(name: str, low: int) -> None:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}; got {v!r}")

        def number(name: str, low: float, high: float = math.inf, closed: bool = False) -> None:
            v = getattr(self, name)
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            ok = ok and (low <= v if closed else low < v) and v <= high
            if not ok:
                raise ValueError(
                    f"{name} must be a number in {'[' if closed else '('}{low}, {high}]; got {v!r}"
                )

        for name, low in (
            ("hidden_size", 1),
            ("num_layers", 1),
            ("epochs", 1),
            ("window", 2),
            ("stride", 1),
            ("batch_size", 1),
            ("init_window", 0),
            ("burn_in", 0),
        ):
            integer(name, low)
        number("lr", 0.0)
        number("lr_min", 0.0, closed=True)
        number("weight_decay", 0.0, closed=True)
        number("validation_fraction", 0.0, 0.5, closed=True)
        if self.burn_in >= self.window:
            raise ValueError(
                f"burn_in = {self.burn_in} leaves nothing of window = {self.window} for the loss"
            )
        if self.grad_clip is not None:
            number("grad_clip", 0.0)
        if self.patience is not None:
            integer("patience", 1)
        if self.lr_schedule not in SCHEDULES:
            raise ValueError(
                f"lr_schedule must be one of {list(SCHEDULES)}; got {self.lr_schedule!r}"
            )
        if self.device not in DEVICES:
            raise ValueError(f"device must be one of {list(DEVICES)}; got {self.device!r}")
        if self.device == "cuda" and not torch.cuda.is_available():
            raise ValueError("device='cuda' but no CUDA device is available; use 'auto' or 'cpu'")
        if self.n_threads is not None:
            integer("n_threads", 1)
        for name in ("autoregressive", "verbose"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be True or False; got {getattr(self, name)!r}")
        if isinstance(self.random_state, bool) or not isinstance(
            self.random_state, (int, np.integer)
        ):
            raise TypeError(f"random_state must be an integer seed; got {self.random_state!r}")

    def _device(self) -> torch.device:
        if self.device == "auto":
            return torch.device("cuda" if torch.cuda.is_available() else "cpu")
        return torch.device(self.device)

    def _n_threads(self) -> int:
        return int(self.n_threads) if self.n_threads is not None else 1

    # ------------------------------------------------------------- features
    def _windows(self, experiments: list[IOData]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Training and validation windows (never straddling experiments); returns X, Y, is_val."""
        m, w = int(self.init_window), int(self.window)
        length = m + w
        xs, ys, val = [], [], []
        for i, e in enumerate(experiments):
            if e.n_samples < length:
                raise ValueError(
                    f"training experiment {i} has {e.n_samples} samples, fewer than init_window + "
                    f"window = {length}; use a shorter window"
                )
            x = network_inputs(e.u, e.y, self.input_scaler_, self.output_scaler_,
                               bool(self.autoregressive))  # fmt: skip
            yt = self.output_scaler_.transform(e.y)
            n_val = round(self.validation_fraction * e.n_samples)
            split = e.n_samples - n_val
            held_out = 0
            for start in range(0, e.n_samples - length + 1, int(self.stride)):
                end = start + length
                if end <= split or start >= split:
                    xs.append(x[start:end])
                    ys.append(yt[start:end])
                    val.append(start >= split)
                    held_out += start >= split
            if n_val and not held_out:
                raise ValueError(
                    f"validation_fraction = {self.validation_fraction} holds {n_val} samples of "
                    f"experiment {i}, fewer than one window of {length}; lower it or the window"
                )
        return np.array(xs), np.array(ys), np.array(val)

    # ------------------------------------------------------------------ fit
    def _fit(self, experiments: list[IOData]) -> None:
        first = experiments[0]
        nu, ny = first.n_inputs, first.n_outputs
        self.input_scaler_ = StandardScaler().fit(np.vstack([e.u for e in experiments]))
        self.output_scaler_ = StandardScaler().fit(np.vstack([e.y for e in experiments]))
        X, Y, is_val = self._windows(experiments)
        dev = self._device()
        m = int(self.init_window)
        with _threads(self._n_threads()), torch.random.fork_rng(devices=[]):
            torch.manual_seed(int(self.random_state))
            net = self._new_network(X.shape[2], nu, ny).to(dev)
            gen = torch.Generator().manual_seed(int(self.random_state))
            Xt = torch.tensor(X[~is_val], dtype=torch.float32, device=dev)
            Yt = torch.tensor(Y[~is_val], dtype=torch.float32, device=dev)
            Xv = torch.tensor(X[is_val], dtype=torch.float32, device=dev)
            Yv = torch.tensor(Y[is_val], dtype=torch.float32, device=dev)
            history = self._train(net, Xt, Yt, Xv, Yv, gen, nu, m)
        self.network_ = net.cpu().eval()
        self.history_ = history
        self.n_parameters_ = int(sum(p.numel() for p in net.parameters()))
        record = training_convergence(history, int(self.epochs))
        if not record.converged:
            warnings.warn(
                f"LSTM: {record.summary()}; doubling the budget (epochs) is expected to improve it",
                ConvergenceWarning,
                stacklevel=3,
            )

    def _new_network(self, n_in: int, nu: int, ny: int) -> _Network:
        """The network a fit starts from (random weights; seeded by the caller)."""
        return _network_type()(
            n_in, nu, ny, int(self.hidden_size), int(self.num_layers), int(self.init_window)
        )

    @property
    def convergence_(self) -> TrainingConvergence:
        """The convergence record of the training curve (class docstring)."""
        self._check_fitted()
        return training_convergence(self.history_, int(self.epochs))

    @property
    def converged_(self) -> bool:
        """Whether doubling the budget would gain at most :data:`CONVERGENCE_DB` dB."""
        return self.convergence_.converged

    @property
    def n_steps_(self) -> int:
        """Adam steps taken."""
        return self.convergence_.steps

    def _loss(
        self, net: _Network, X: torch.Tensor, Y: torch.Tensor, nu: int, m: int
    ) -> torch.Tensor:
        state = net.initial_state(
            X[:, :m, :nu] if m else None, Y[:, :m] if m else None, X.shape[0], X.device
        )
        out, _ = net(X[:, m:], state)
        b = int(self.burn_in)
        return torch.mean((out[:, b:] - Y[:, m + b :]) ** 2)

    def _train(
        self,
        net: _Network,
        Xt: torch.Tensor,
        Yt: torch.Tensor,
        Xv: torch.Tensor,
        Yv: torch.Tensor,
        gen: torch.Generator,
        nu: int,
        m: int,
    ) -> pd.DataFrame:
        """Adam over the training windows, epoch by epoch; the history of the losses.

        With validation windows the weights of the lowest validation loss are
        kept, and training stops after ``patience`` epochs without a new one.
        """
        from tqdm.auto import tqdm

        opt = torch.optim.Adam(
            net.parameters(), lr=float(self.lr), weight_decay=float(self.weight_decay)
        )
        epochs = int(self.epochs)
        sched = self._scheduler(opt, epochs)
        rows = []
        steps = 0
        best = _BestWeights()
        bar = tqdm(range(epochs), desc="LSTM", disable=not self.verbose, leave=False)
        first_loss: float | None = None
        for epoch in bar:
            train_loss, first_loss = self._train_epoch(
                net, opt, Xt, Yt, gen, nu, m, epoch, first_loss
            )
            lr_now = opt.param_groups[0]["lr"]
            if sched is not None:
                sched.step()
            steps += math.ceil(len(Xt) / int(self.batch_size))
            val_loss = math.nan
            if len(Xv):
                net.eval()
                with torch.no_grad():
                    val_loss = self._loss(net, Xv, Yv, nu, m).item()
                best.offer(val_loss, epoch, net)
            rows.append(
                {
                    "epoch": epoch,
                    "train_loss": train_loss,
                    "val_loss": val_loss,
                    "lr": lr_now,
                    "steps": steps,
                }
            )
            _report_epoch(bar, epoch, epochs, train_loss, val_loss, bool(len(Xv)))
            if self.patience is not None and len(Xv) and best.waited >= int(self.patience):
                break
        bar.close()
        if best.state is not None:
            net.load_state_dict(best.state)
        self.best_epoch_ = best.epoch if best.state is not None else len(rows) - 1
        return pd.DataFrame(rows).set_index("epoch")

    def _scheduler(
        self, opt: torch.optim.Optimizer, epochs: int
    ) -> torch.optim.lr_scheduler.LRScheduler | None:
        """The learning-rate schedule ``lr_schedule`` over ``epochs`` (None: a constant rate)."""
        if self.lr_schedule == "cosine":
            return torch.optim.lr_scheduler.CosineAnnealingLR(
                opt, epochs, eta_min=float(self.lr_min)
            )
        if self.lr_schedule == "step":
            return torch.optim.lr_scheduler.StepLR(opt, step_size=max(1, epochs // 4), gamma=0.5)
        return None

    def _train_epoch(
        self,
        net: _Network,
        opt: torch.optim.Optimizer,
        Xt: torch.Tensor,
        Yt: torch.Tensor,
        gen: torch.Generator,
        nu: int,
        m: int,
        epoch: int,
        first_loss: float | None,
    ) -> tuple[float, float | None]:
        """One Adam step per batch of the training windows, in a random order.

        Returns the epoch's mean batch loss (Eq. 17) and the loss of the very
        first batch, against which a diverging loss is measured: a loss that
        is not finite, or :data:`DIVERGENCE_FACTOR` times the first, raises
        :class:`TrainingDivergedError`.
        """
        net.train()
        perm = torch.randperm(len(Xt), generator=gen)
        total, count = 0.0, 0
        bs = int(self.batch_size)
        for start in range(0, len(Xt), bs):
            idx = perm[start : start + bs].to(Xt.device)
            opt.zero_grad()
            loss = self._loss(net, Xt[idx], Yt[idx], nu, m)
            if not torch.isfinite(loss):
                raise self._diverged(f"the loss became {loss.item()}", epoch)
            loss.backward()
            if self.grad_clip is not None:
                torch.nn.utils.clip_grad_norm_(net.parameters(), float(self.grad_clip))
            opt.step()
            total += loss.item() * len(idx)
            if first_loss is None:
                first_loss = max(loss.item(), 1e-12)
            elif loss.item() > DIVERGENCE_FACTOR * first_loss:
                raise self._diverged(
                    f"the loss grew to {loss.item():.3g}, "
                    f"{loss.item() / first_loss:.3g} times its first value,",
                    epoch,
                )
            count += len(idx)
        return total / count, first_loss

    def _diverged(self, what: str, epoch: int) -> TrainingDivergedError:
        """The error that names how and in which epoch the training diverged."""
        return TrainingDivergedError(
            f"LSTM training diverged: {what} at epoch {epoch} (of {int(self.epochs)}); lower the "
            f"learning rate (lr = {self.lr:g}) or keep grad_clip"
        )

    # -------------------------------------------------------------- predict
    def _initial_window(self) -> int:
        return int(self.init_window)

    @property
    def model_(self) -> NetworkModel:
        """The trained network as a value (:class:`~estimators.network_model.NetworkModel`)."""
        self._check_fitted()
        cached = vars(self).get("_model_cache")
        if cached is not None and cached[0] is self.network_:
            return cached[1]
        model = NetworkModel(
            network=self.network_, input_scaler=self.input_scaler_,
            output_scaler=self.output_scaler_, init_window=int(self.init_window),
            autoregressive=bool(self.autoregressive), dt=self.dt_,
            input_names=self.input_names_, output_names=self.output_names_,
            n_threads=self._n_threads(),
        )  # fmt: skip
        self._model_cache = (self.network_, model)
        return model

    # ------------------------------------------------------------ save/load
    def _config(self) -> dict[str, Any]:
        return {
            "format": FORMAT, "format_version": FORMAT_VERSION, "package_version": __version__,
            "params": self.get_params(deep=False),
            "input_scaler": {"mean": self.input_scaler_.mean_.tolist(),
                             "scale": self.input_scaler_.scale_.tolist()},
            "output_scaler": {"mean": self.output_scaler_.mean_.tolist(),
                              "scale": self.output_scaler_.scale_.tolist()},
            "input_names": list(self.input_names_), "output_names": list(self.output_names_),
            "dt": self.dt_, "n_inputs_network": int(self.network_.lstm.input_size),
            "history": self.history_.reset_index().to_dict(orient="list"),
            "best_epoch": int(self.best_epoch_),
        }  # fmt: skip

    def save(self, path: str | Path) -> Path:
        """Write the weights (state_dict) and a JSON config (scalers, names, version) atomically.

        Parameters
        ----------
        path : str or Path
            The file to write.

        Returns
        -------
        Path
            The file written.
        """
        self._check_fitted()
        state = self.network_.state_dict()
        config = self._config()
        config["weights_sha256"] = _weights_digest(state)
        payload = {"config": json.dumps(config), "state_dict": state}
        with atomic_open(path, "wb") as fh:
            torch.save(payload, fh)
        return Path(path)

    @classmethod
    def load(cls, path: str | Path) -> LSTM:
        """Read a file written by :meth:`save`.

            ``torch.load(weights_only=True)`` is used: no code is ever unpickled.

        Parameters
        ----------
        path : str or Path
            A file :meth:`save` wrote.

        Returns
        -------
        LSTM
            The fitted estimator, predicting as the one saved.
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no such LSTM file: {str(path)!r}")
        try:
            payload = torch.load(path, map_location="cpu", weights_only=True)
            config = json.loads(payload["config"])
            state = payload["state_dict"]
        except Exception as exc:
            raise DataFormatError(
                f"{path} is not an LSTM model saved by shaketable-sysid "
                f"({type(exc).__name__}: {exc})"
            ) from None
        if not isinstance(config, dict):
            raise DataFormatError(
                f"{path}: the model's configuration is a JSON {type(config).__name__}, not an "
                "object: not an LSTM model saved by shaketable-sysid"
            )
        if "format" not in config:
            raise DataFormatError(
                f"{path}: the model's configuration names no format (keys "
                f"{sorted(map(str, config))}): not an LSTM model saved by shaketable-sysid"
            )
        if config["format"] != FORMAT:
            raise DataFormatError(f"{path} holds {config['format']!r}, not a {FORMAT!r} model")
        if config.get("format_version") != FORMAT_VERSION:
            raise DataFormatError(
                f"{path} was saved in format version {config.get('format_version')} by "
                f"shaketable-sysid {config.get('package_version')}; this version "
                f"({__version__}) reads format version {FORMAT_VERSION}"
            )
        try:
            return cls._from_payload(path, config, state)
        except DataFormatError:
            raise
        except (KeyError, TypeError, AttributeError, ValueError) as exc:
            raise DataFormatError(
                f"{path}: the model's configuration is not what shaketable-sysid writes "
                f"({type(exc).__name__}: {exc})"
            ) from None

    @classmethod
    def _from_payload(cls, path: Path, config: dict[str, Any], state: Any) -> LSTM:
        """The estimator from a loaded file's config and weights, every piece checked."""
        if not isinstance(config, dict):
            raise DataFormatError(f"{path}: the configuration is not a JSON object")
        expected = {"format", "format_version", "package_version", "params", "input_scaler",
                    "output_scaler", "input_names", "output_names", "dt", "n_inputs_network",
                    "history", "best_epoch", "weights_sha256"}  # fmt: skip
        missing, extra = sorted(expected - set(config)), sorted(set(config) - expected)
        if missing or extra:
            raise DataFormatError(
                f"{path}: the configuration lacks {missing} and has unexpected keys {extra}"
            )
        digest = _weights_digest(state)
        if digest != config["weights_sha256"]:
            raise DataFormatError(
                f"{path}: the weights' checksum differs from the one saved with them "
                "(the file is damaged or was altered)"
            )
        est = cls(**config["params"])
        est._validate_params()
        nu, ny = len(config["input_names"]), len(config["output_names"])
        for attr, key in (("input_scaler_", "input_scaler"), ("output_scaler_", "output_scaler")):
            sc = StandardScaler()
            sc.mean_ = np.array(config[key]["mean"], dtype=np.float64)
            sc.scale_ = np.array(config[key]["scale"], dtype=np.float64)
            if not (np.all(np.isfinite(sc.mean_)) and np.all(np.isfinite(sc.scale_))):
                raise DataFormatError(f"{path}: the {key} holds values that are not finite")
            if np.any(sc.scale_ <= 0):
                raise DataFormatError(f"{path}: the {key} has a scale that is not positive")
            sc.var_ = sc.scale_**2
            sc.n_features_in_ = sc.mean_.size
            setattr(est, attr, sc)
        sizes = (
            int(config["n_inputs_network"]), nu, ny, int(est.hidden_size), int(est.num_layers),
            int(est.init_window),
        )  # fmt: skip
        from estimators.lstm_network import weight_count

        stored = sum(int(t.numel()) for t in state.values()) if isinstance(state, dict) else -1
        if weight_count(*sizes) != stored:  # checked before the network is allocated
            raise DataFormatError(
                f"{path}: the configuration asks for a network of {weight_count(*sizes):,} "
                f"weights, the file holds {stored:,}: the file is damaged or was altered"
            )
        net = _network_type()(*sizes)
        try:
            net.load_state_dict(state)
        except RuntimeError as exc:
            raise DataFormatError(
                f"{path}: the weights do not fit the saved configuration ({exc})"
            ) from None
        if not all(bool(torch.isfinite(p).all()) for p in net.parameters()):
            raise DataFormatError(f"{path}: the weights hold values that are not finite")
        est.network_ = net.eval()
        est.history_ = pd.DataFrame(config["history"]).set_index("epoch")
        est.best_epoch_ = int(config["best_epoch"])
        est.n_parameters_ = int(sum(p.numel() for p in net.parameters()))
        est.n_inputs_, est.n_outputs_ = nu, ny
        est.input_names_ = tuple(config["input_names"])
        est.output_names_ = tuple(config["output_names"])
        est.dt_ = float(config["dt"])
        return est
