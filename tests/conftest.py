"""Shared fixtures: data from the known 2x2 system of plants.synthetic, and the mini study."""

from __future__ import annotations

import textwrap
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pytest

from plants import coupled_pair, identification_data, paper_datasets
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


#: The smallest useful study: one wave of 10 s, the linear dual table, its seed protocol, ARX(2, 2).
MINI_STUDY = textwrap.dedent("""
    [study]
    name = "{name}"
    [data]
    waves = ["elcentro"]
    duration = 10.0
    [plants.linear]
    kind = "linear"
    [protocols.seed]
    train = "elcentro"
    [estimators.arx]
    type = "arx"
    na = 2
    nb = 2
""")


def mini_study_text(
    name: str = "mini", extra: str = "", replace: Sequence[tuple[str, str]] = ()
) -> str:
    """The mini study's TOML: ``extra`` tables added, each ``(old, new)`` of ``replace`` made."""
    text = MINI_STUDY.format(name=name) + textwrap.dedent(extra)
    for old, new in replace:
        assert old in text, f"the mini study has no {old!r}"
        text = text.replace(old, new, 1)
    return text


@pytest.fixture()
def mini_study(tmp_path: Path) -> Callable[..., Path]:
    """Write the mini study as ``<name>.toml``; the arguments are :func:`mini_study_text`'s."""

    def write(name: str = "mini", extra: str = "", replace: Sequence[tuple[str, str]] = ()) -> Path:
        path = tmp_path / f"{name.replace('/', '_') or 'unnamed'}.toml"
        path.write_text(mini_study_text(name, extra, replace))
        return path

    return write


@pytest.fixture(scope="session")
def delayed():
    """Wave data in the travelling-wave relation: table 2 gets table 1's reference 0.05 s later."""
    return paper_datasets(include=["elcentro", "kobe"])


@pytest.fixture(scope="session")
def components():
    return paper_datasets(mode="components", include=["elcentro"])["elcentro"][0]


@pytest.fixture(scope="session")
def designed():
    kw = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}
    return identification_data("noise", **kw), identification_data("noise", seed=1, **kw)


@pytest.fixture(scope="session")
def record_files(tmp_path_factory):
    """A user's own record files (AT2, CSV in cm/s², plain text) of Kobe NIS000."""
    from tests.test_own_records import write_record_files

    return write_record_files(tmp_path_factory.mktemp("records"))
