"""The LSTM estimator's network (imports PyTorch; :mod:`estimators.lstm` loads it on use)."""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

__all__ = ["Network", "weight_count"]


def weight_count(
    n_in: int, n_u: int, n_out: int, hidden: int, layers: int, init_window: int
) -> int:
    """How many weights :class:`Network` of these sizes holds (computed, nothing allocated)."""
    lstm = sum(4 * hidden * ((n_in if k == 0 else hidden) + hidden + 2) for k in range(layers))
    readout = hidden * n_out + n_out
    size = init_window * (n_u + n_out)
    encoder = (size + 1) * 2 * hidden * layers if init_window else 0
    return lstm + readout + encoder


class Network(nn.Module):
    """LSTM + linear read-out, with a linear encoder of the initial window's (u, y)."""

    def __init__(
        self, n_in: int, n_u: int, n_out: int, hidden: int, layers: int, init_window: int
    ) -> None:
        super().__init__()
        self.hidden, self.layers, self.init_window = hidden, layers, init_window
        self.lstm = nn.LSTM(n_in, hidden, layers, batch_first=True)
        self.readout = nn.Linear(hidden, n_out)
        # the encoder reads the initial window's measured inputs and outputs
        size = init_window * (n_u + n_out)
        self.encoder = nn.Linear(size, 2 * hidden * layers) if init_window else None

    def initial_state(self, u0: torch.Tensor | None, y0: torch.Tensor | None, batch: int, dev: Any):
        if self.encoder is None:
            z = torch.zeros(self.layers, batch, self.hidden, device=dev)
            return z, z.clone()
        if u0 is None or y0 is None:
            raise ValueError("an initial-state encoder needs the initial window's u and y")
        code = self.encoder(torch.cat([u0.flatten(1), y0.flatten(1)], dim=1))
        code = code.view(batch, 2, self.layers, self.hidden).permute(1, 2, 0, 3)
        return torch.tanh(code[0]).contiguous(), code[1].contiguous()

    def forward(self, x: torch.Tensor, state: tuple[torch.Tensor, torch.Tensor]):
        h, state = self.lstm(x, state)
        return self.readout(h), state
