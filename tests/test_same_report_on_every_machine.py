"""The same report on every machine: a reduced study on two BLAS kernels and thread counts.

Another machine runs the same code on its own BLAS kernel (OpenBLAS picks
``Haswell`` on AMD Zen, ``SkylakeX`` on Intel's AVX-512 Xeons), and natively
the kernel's round-off moves the scores of iterative fits by up to tens of dB.
The study's commands pin the code paths (:mod:`sysid.numerics`). The study
(with every kind of fit whose scores moved natively: ARX, N4SID, OE, BJ, IV,
SSEST and the LSTM) runs here twice in fresh processes: once as a machine
whose OpenBLAS picks its Haswell kernels (FMA), with one thread, and once as
one that picks Sandy Bridge's (no FMA), with two. Pinned, both compute on the
same code paths, and the page and tidy results must come out the same,
saying which numerics made them; a second test shows that unpinned they do
not.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from sysid import numerics
from tests.report_pages import read_report

STUDY = """
[study]
name = "threads"
seeds = [0, 1]
n_jobs = 2

[data]
waves = ["elcentro", "kobe"]
duration = 20.0
snr_db = ["none", 30]

[plants.realistic]
kind = "realistic"

[protocols.travelling]
train = "elcentro"

[protocols.identification]
input = "noise"
duration = 10.0

[estimators.arx]
type = "arx"
na = "auto"
nb = "auto"
nk = 1
max_order = 8

[estimators.n4sid]
type = "order-search"
estimator = "n4sid"
orders = [4, 8, 12]
order_params = ["order"]
params = { horizon = 12 }

[estimators.oe]
type = "order-search"
estimator = "oe"
orders = [2, 4]
order_params = ["nb", "nf"]
params = { nk = 1 }

[estimators.bj]
type = "bj"
nb = 2
nc = 2
nd = 2
nf = 2
nk = 1

[estimators.iv]
type = "iv"
na = 4
nb = 4
nk = 1

[estimators.ssest]
type = "ssest"
order = 4

[estimators.lstm]
type = "lstm"
epochs = 3
stride = 20
device = "cpu"

[tests.travelling]
[tests.components]
mode = "components"
"""

THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def _report(tmp: Path, kernel: str, threads: int, *flags: str) -> tuple[str, bytes]:
    """Run the study and its report in fresh processes on ``kernel`` with ``threads`` threads."""
    where = tmp / f"{kernel}{threads}{''.join(flags)}"
    where.mkdir()
    config = where / "threads.toml"
    config.write_text(STUDY)
    env = {k: v for k, v in os.environ.items() if k != numerics.MARKER}  # a fresh machine's
    env.update({k: str(threads) for k in THREADS}, OPENBLAS_CORETYPE=kernel)
    for args in (
        ["study", "run", str(config), "--store", str(where / "s.sqlite"), "--no-progress", *flags],
        ["report", str(where / "s.sqlite"), "--out", str(where / "out"), *flags],
    ):
        done = subprocess.run(
            [sys.executable, "-m", "sysid.cli", *args], env=env, capture_output=True, text=True
        )
        assert done.returncode == 0, done.stderr
    out = where / "out"
    return read_report(out, "threads"), (out / "threads_results.csv.gz").read_bytes()


@pytest.mark.slow
@pytest.mark.skipif(
    numerics.unsupported() is not None, reason=f"numerics not pinnable: {numerics.unsupported()}"
)
def test_the_report_text_and_tidy_results_do_not_depend_on_the_kernel_or_threads(tmp_path):
    one_text, one_tidy = _report(tmp_path, "Haswell", 1)
    two_text, two_tidy = _report(tmp_path, "Sandybridge", 2)
    assert "tied" in one_text or "exact" in one_text  # the rankings are on the page
    assert '"numerics": "pinned: x86-64-v3' in one_text
    assert one_text == two_text
    assert one_tidy == two_tidy


@pytest.mark.slow
@pytest.mark.skipif(numerics.unsupported() is not None, reason="numerics not pinnable")
def test_the_kernels_differ_when_not_pinned(tmp_path):
    """The test above is not blind: natively the two kernels give other numbers."""
    one_text, one_tidy = _report(tmp_path, "Haswell", 1, "--native-numerics")
    _, two_tidy = _report(tmp_path, "Sandybridge", 2, "--native-numerics")
    assert '"numerics": "native"' in one_text
    assert one_tidy != two_tidy
