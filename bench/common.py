"""Shared helpers of the benchmark scripts: timing, machine facts, reports/benchmarks.md."""

from __future__ import annotations

import os
import platform
import re
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sysid._atomic import atomic_write_text  # noqa: E402

REPORT = ROOT / "reports" / "benchmarks.md"
HEADER = """# Benchmarks

Measured by the scripts in `bench/` on the machine named in each section, each
side by side with a peer implementation in the same run. Times are the best of
several repeats after a warm-up (compilation excluded); rerun a script to
refresh its section (`make bench` runs them all).
"""


def best_time(fn: Callable[[], object], repeats: int = 5, min_total: float = 0.2) -> float:
    """Best wall time of ``fn()`` in seconds over ``repeats`` runs (more for fast functions)."""
    fn()  # warm-up: JIT compilation, caches
    times = []
    start = time.perf_counter()
    while len(times) < repeats or (time.perf_counter() - start < min_total and len(times) < 200):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def machine() -> str:
    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import numpy

    return (
        f"{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, "
        f"numpy {numpy.__version__}, {platform.system()} {platform.release()}"
    )


def write_section(key: str, title: str, body: str) -> Path:
    """Replace (or add) the section ``key`` of reports/benchmarks.md atomically."""
    text = REPORT.read_text() if REPORT.exists() else HEADER
    start, end = f"<!-- bench:{key} start -->", f"<!-- bench:{key} end -->"
    section = f"{start}\n## {title}\n\n{body.strip()}\n{end}"
    pattern = re.compile(re.escape(start) + ".*?" + re.escape(end), re.S)
    text = (
        pattern.sub(lambda _: section, text)
        if pattern.search(text)
        else text.rstrip() + "\n\n" + section + "\n"
    )
    return atomic_write_text(REPORT, text)
