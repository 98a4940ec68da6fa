"""Shared fixtures: data from the known 2x2 system of plants.synthetic."""

from __future__ import annotations

import numpy as np
import pytest

from plants import coupled_pair
from sysid import IOData


@pytest.fixture(scope="session")
def system():
    return coupled_pair(dt=0.01)


def white_inputs(n: int, seed: int) -> np.ndarray:
    return np.random.default_rng(seed).standard_normal((n, 2))


@pytest.fixture(scope="session")
def clean_data(system) -> IOData:
    return system.simulate(white_inputs(3000, 1))


@pytest.fixture(scope="session")
def noisy_data(system) -> IOData:
    return system.simulate(white_inputs(3000, 2), noise_std=0.02, seed=3)


@pytest.fixture(scope="session")
def noisy_validation(system) -> IOData:
    return system.simulate(white_inputs(2000, 4), noise_std=0.02, seed=5)
