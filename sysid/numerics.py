"""Pinned numerics: the same bits from a study on every x86-64 machine with AVX2 and FMA.

The numerical libraries choose their code for the processor they run on:
OpenBLAS picks a kernel per CPU model (``Haswell`` on AMD Zen, ``SkylakeX`` on
Intel's AVX-512 Xeons), NumPy dispatches its ``exp`` and ``log`` loops to
AVX-512 where it exists, torch and oneDNN to their widest instruction set.
Each choice is correct; each rounds differently. Most of a study is immune
(least squares, the recursive filters and the LSTM here gave the same scores
to 1e-4 dB on two OpenBLAS kernels), but an iterative fit on a flat criterion
amplifies round-off: on the paper study, 7 % of the scores of OE, BJ, ARMAX,
IV, SSEST and N4SID moved by more than 0.05 dB (up to 26 dB) between the
Haswell and Sandy Bridge kernels, and rankings among tied models changed.

So a study's commands (``sysid study run``, ``sysid report``, ``sysid
reproduce``) run with the code paths pinned to the x86-64-v3 level (AVX2 and
FMA, every x86 server since about 2015) by the environment of
:data:`PINNED`: the same instructions on every such machine, hence the same
numbers, given the same package versions. The command starts itself again
with that environment before NumPy loads (:func:`ensure_pinned`); each run
records what it ran with (:func:`describe`), and the report prints it. A
machine without AVX2 and FMA, or not x86-64, runs natively and says so; its
numbers may differ from the committed reports in round-off and in what
round-off moves. ``--native-numerics`` opts out.

Scripts that call :func:`sysid.study.run_study` directly run with whatever
environment they were started in: start them with :func:`pinned_environment`
(``env`` of a subprocess) for the same guarantee.

One exception, for time: torch's recurrent kernels (oneDNN) run at AVX-512
(x86-64-v4) where the processor has it — the LSTM's training, most of the
main study's time, is twice as fast there as at AVX2. A machine without
AVX-512 computes the LSTM's scores at AVX2, and they may differ in round-off;
:func:`describe` says which the runs had.
"""

from __future__ import annotations

import os
import platform
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path

__all__ = ["MARKER", "PINNED", "describe", "ensure_pinned", "pinned_environment", "unsupported"]

#: The environment that pins every numerical library's code path to AVX2 + FMA.
PINNED: dict[str, str] = {
    "OPENBLAS_CORETYPE": "Haswell",  # NumPy's and SciPy's OpenBLAS: the AVX2 + FMA kernels
    # NumPy's dispatched loops: none above x86-64-v3 (the names of NumPy 1.x and 2.x)
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512F AVX512CD AVX512_KNL AVX512_KNM AVX512_SKX "
    "AVX512_CLX AVX512_CNL AVX512_ICL AVX512_SPR AVX512FP16",
    "ATEN_CPU_CAPABILITY": "avx2",  # torch's CPU kernels
    "MKL_CBWR": "AVX2",  # MKL (torch's BLAS): conditional numerical reproducibility
    # oneDNN (torch's recurrent kernels): AVX-512 where the processor has it, twice as fast
    # as AVX2 for the LSTM's training (the study's longest fits); AVX2 on one without it
    "ONEDNN_MAX_CPU_ISA": "AVX512_CORE",
    "NUMBA_CPU_NAME": "haswell",  # numba's compiled loops: code for an AVX2 + FMA CPU
}
#: Set in the environment of a process started with :data:`PINNED`.
MARKER = "SYSID_NUMERICS"


def unsupported(machine: str | None = None, cpuinfo: Path = Path("/proc/cpuinfo")) -> str | None:
    """Why this machine cannot run the pinned code paths, or None when it can.

    ``machine`` (default :func:`platform.machine`) and ``cpuinfo`` (the Linux
    file that lists the processor's flags) describe the machine.
    """
    machine = platform.machine() if machine is None else machine
    if machine.lower() not in ("x86_64", "amd64"):
        return f"the processor is {machine or 'unknown'}, not x86-64"
    if cpuinfo.is_file():
        flags: set[str] = set()
        for line in cpuinfo.read_text(errors="replace").splitlines():
            if line.startswith("flags"):
                flags = set(line.partition(":")[2].split())
                break
        missing = [f for f in ("avx2", "fma") if f not in flags]
        if missing:
            return f"the processor lacks {' and '.join(m.upper() for m in missing)}"
        return None
    return "its instruction sets cannot be read on this system (no /proc/cpuinfo)"


def pinned_environment(base: Mapping[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this process's environment) with :data:`PINNED` and :data:`MARKER`."""
    env = dict(os.environ if base is None else base)
    env.update(PINNED)
    env[MARKER] = "pinned"
    return env


def _is_pinned(env: Mapping[str, str]) -> bool:
    return env.get(MARKER) == "pinned" and all(env.get(k) == v for k, v in PINNED.items())


def _has_avx512(cpuinfo: Path = Path("/proc/cpuinfo")) -> bool:
    """Whether the processor has AVX-512 (F, and BW/VL/DQ: oneDNN's ``AVX512_CORE``)."""
    if not cpuinfo.is_file():
        return False
    for line in cpuinfo.read_text(errors="replace").splitlines():
        if line.startswith("flags"):
            flags = set(line.partition(":")[2].split())
            return {"avx512f", "avx512bw", "avx512vl", "avx512dq"} <= flags
    return False


def describe() -> str:
    """What this process computes with: ``pinned: x86-64-v3 ...`` or ``native: <why>``."""
    if _is_pinned(os.environ):
        onednn = "AVX-512" if _has_avx512() else "AVX2 (no AVX-512 here)"
        return (
            "pinned: x86-64-v3 (AVX2, FMA) code paths, OpenBLAS Haswell kernels; torch's "
            f"recurrent kernels (oneDNN) at {onednn}"
        )
    why = os.environ.get(MARKER, "")
    return "native" + (f": {why}" if why and why != "pinned" else "")


def ensure_pinned(argv: Sequence[str]) -> None:
    """Start this command again as ``python -m sysid.cli argv`` with :data:`PINNED`.

    Returns (and the command runs natively) when the environment is already
    pinned, or when the machine cannot run the pinned code paths — then the
    reason goes to standard error and into :data:`MARKER`, which the runs
    record. Never returns otherwise.
    """
    if _is_pinned(os.environ):
        return
    why = unsupported()
    if why is not None:
        os.environ[MARKER] = f"{why}; numbers may differ in round-off from other machines"
        print(f"sysid: numerics: native ({why})", file=sys.stderr)
        return
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable, "-m", "sysid.cli", *argv], pinned_environment())
