"""A trained recurrent network as a value: the model an :class:`~estimators.lstm.LSTM` fits.

The network (seed: the LSTM set-up) maps standardised inputs — u(t), and in
autoregressive mode y(t-1) — to standardised outputs. :class:`NetworkModel`
holds the trained network (in evaluation mode), the two standardisations and
what its predictions need (the initial window, the mode), and predicts exactly
as the estimator does:

* **output-error mode**: the network's response to the inputs, its state
  started from the measured initial window;
* **autoregressive mode**: simulation feeds back its own outputs after the
  initial window; a k-step prediction ``ŷ(t | t-k)`` starts from the measured
  output k samples back.

It is not linear: it has no poles, frequency response or python-control
export (a linearisation is :meth:`sysid.replication.ModelResponse.from_estimator`'s).
Its file is the estimator's (:meth:`estimators.lstm.LSTM.save`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid.data import IOData

__all__ = ["BypassModel", "NetworkModel", "network_inputs", "residual_data"]


@dataclass(frozen=True, eq=False)
class NetworkModel:
    """A trained network and its standardisations (module docstring).

    Parameters
    ----------
    network : torch.nn.Module
        The trained network, in evaluation mode on the CPU.
    input_scaler, output_scaler : sklearn.preprocessing.StandardScaler
        The fitted standardisations of the inputs and of the outputs.
    init_window : int
        The initial window, samples: its measured inputs and outputs set the state.
    autoregressive : bool
        Whether the network reads y(t-1) besides u(t).
    dt : float
        The sample time, s.
    input_names, output_names : tuple of str
        The channels' names.
    n_threads : int
        Torch threads a prediction uses.
    """

    network: Any
    input_scaler: Any
    output_scaler: Any
    init_window: int
    autoregressive: bool
    dt: float
    input_names: tuple[str, ...]
    output_names: tuple[str, ...]
    n_threads: int = 1

    @property
    def n_initial(self) -> int:
        """The initial window: samples whose measured outputs set a prediction's state."""
        return int(self.init_window)

    def predict(self, data: IOData, horizon: int | None = None) -> np.ndarray:
        """Predict the outputs of ``data``: simulation (None) or k steps ahead (k).

        Parameters
        ----------
        data : IOData
            The record; a simulation reads its measured outputs in the initial window only.
        horizon : int or None
            None: free-run simulation; k: ``ŷ(t | t-k)`` (autoregressive mode;
            an output-error network's prediction is its simulation).

        Returns
        -------
        ndarray, shape (N, ny)
            The first ``n_initial`` rows are the measured outputs.
        """
        import torch

        from estimators.lstm import _threads

        m = int(self.init_window)
        nu = data.n_inputs
        x = network_inputs(data.u, data.y, self.input_scaler, self.output_scaler,
                           self.autoregressive)  # fmt: skip
        ys = self.output_scaler.transform(data.y)
        net = self.network
        with _threads(int(self.n_threads)), torch.no_grad():
            X = torch.tensor(x, dtype=torch.float32)[None]
            Y = torch.tensor(ys, dtype=torch.float32)[None]
            state = net.initial_state(
                X[:, :m, :nu] if m else None, Y[:, :m] if m else None, 1, X.device
            )
            if not self.autoregressive:
                pred = net(X[:, m:], state)[0][0].numpy()
            elif horizon is None or horizon >= data.n_samples - m:
                pred = _free_run(net, X[:, m:], state, nu)
            else:
                pred = _k_step(net, X[:, m:], state, int(horizon), nu)
        yhat = self.output_scaler.inverse_transform(pred.astype(np.float64))
        return np.vstack([data.y[:m], yhat])


def network_inputs(
    u: np.ndarray, y: np.ndarray, input_scaler: Any, output_scaler: Any, autoregressive: bool
) -> np.ndarray:
    """Standardised network inputs: u(t), and y(t-1) in autoregressive mode.

    Parameters
    ----------
    u, y : ndarray
        The record's inputs (N, nu) and outputs (N, ny).
    input_scaler, output_scaler : sklearn.preprocessing.StandardScaler
        The fitted standardisations.
    autoregressive : bool
        Append the standardised outputs one sample back (zeros at t = 0).

    Returns
    -------
    ndarray, shape (N, nu) or (N, nu + ny)
    """
    x = input_scaler.transform(u)
    if autoregressive:
        ys = output_scaler.transform(y)
        x = np.hstack([x, np.vstack([np.zeros((1, ys.shape[1])), ys[:-1]])])
    return np.asarray(x)


def _free_run(net: Any, X: Any, state: Any, nu: int) -> np.ndarray:
    """Autoregressive simulation: after the first step, feed back the network's own output.

    The first step's past output is the last measured one of the initial
    window (``X[:, 0, nu:]``); no later measured output is read.
    """
    import torch

    prev = X[:, :1, nu:]
    outs = []
    for t in range(X.shape[1]):
        out, state = net(torch.cat([X[:, t : t + 1, :nu], prev], dim=2), state)
        outs.append(out[0, 0])
        prev = out
    return np.asarray(torch.stack(outs).numpy())


def _k_step(net: Any, X: Any, state: Any, k: int, nu: int) -> np.ndarray:
    """ŷ(t | t-k) for every t, autoregressive mode.

    A teacher-forced pass (measured y(t-1) as input) gives the state before
    every step; then, from every origin o at once (a batch), k steps are run
    whose first input is the measured y(o-1) and the others the network's own
    outputs: the last one is ŷ(o+k-1 | o-1). Steps whose origin would lie
    before the first sample are the simulation's.
    """
    import torch

    n = X.shape[1]
    h, c = state
    hs, cs, one_step = [], [], []
    for t in range(n):
        hs.append(h)
        cs.append(c)
        out, (h, c) = net(X[:, t : t + 1], (h, c))
        one_step.append(out[0, 0])
    if k == 1:
        return np.asarray(torch.stack(one_step).numpy())
    result = torch.as_tensor(_free_run(net, X, state, nu))
    origins = torch.arange(0, n - k + 1)
    if origins.numel():
        H = torch.cat([hs[o] for o in origins.tolist()], dim=1)
        C = torch.cat([cs[o] for o in origins.tolist()], dim=1)
        prev = X[0, origins, nu:].unsqueeze(1)
        for j in range(k):
            u = X[0, origins + j, :nu].unsqueeze(1)
            out, (H, C) = net(torch.cat([u, prev], dim=2), (H, C))
            prev = out
        result[origins + k - 1] = out[:, 0]
    return np.asarray(result.numpy())


def residual_data(e: IOData, y_linear: np.ndarray) -> IOData:
    """The residual network's data: inputs ``(u, ŷ_L)``, output ``y - ŷ_L``.

    Parameters
    ----------
    e : IOData
        The record.
    y_linear : ndarray, shape (N, ny)
        The linear model's simulation of it.

    Returns
    -------
    IOData
    """
    names = tuple(f"{n} (linear)" for n in e.output_names)
    return IOData(
        u=np.hstack([e.u, y_linear]), y=e.y - y_linear, dt=e.dt,
        input_names=(*e.input_names, *names), output_names=e.output_names,
    )  # fmt: skip


@dataclass(frozen=True, eq=False)
class BypassModel:
    """A linear model plus a network of its residual: the model of a linear-bypass LSTM.

    ``ŷ = ŷ_L + r̂``: the linear model's simulation ŷ_L, and — when the network
    was kept — the network's simulation of the residual ``y - ŷ_L`` from the
    inputs ``(u, ŷ_L)``.

    Parameters
    ----------
    linear : sysid.models.LinearModel
        The linear branch's model.
    network : NetworkModel or None
        The residual network's model; None when the network was not kept.
    n_initial : int
        The initial window of the sum.
    """

    linear: Any
    network: NetworkModel | None
    n_initial: int

    def predict(self, data: IOData, horizon: int | None = None) -> np.ndarray:
        """The simulation of the sum (the bypass predicts by simulation at every horizon).

        Parameters
        ----------
        data : IOData
            The record; its measured outputs are read in the initial window only.
        horizon : int or None
            Accepted for the Estimator contract; the sum is simulated.

        Returns
        -------
        ndarray, shape (N, ny)
        """
        y_linear = np.asarray(self.linear.predict(data, None))
        if self.network is None:
            return y_linear
        out = y_linear + self.network.predict(residual_data(data, y_linear), None)
        out[: self.n_initial] = data.y[: self.n_initial]
        return out
