"""The command line's shared argument parsing: estimator parameters and record options.

``sysid fit``, ``sysid replicate`` and the wave commands take an estimator's
hyperparameters as ``--name value`` pairs after the known options, and a
record file's options (``--second``, ``--units``, ``--record-dt``); the
functions here turn them into the keyword arguments the API takes. The
argument types here (:func:`n_jobs`, :func:`positive_float`) refuse a bad
value as it is parsed, naming the option.
"""

from __future__ import annotations

import argparse
import ast
import math
from collections.abc import Sequence
from typing import Any

__all__ = [
    "check_finite",
    "check_second",
    "estimator_params",
    "literal",
    "n_jobs",
    "positive_float",
    "record_arguments",
    "wave_options",
]


def n_jobs(text: str) -> int:
    """``--n-jobs``: a positive number of worker processes, or -1 (one per core)."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1 and value != -1:
        raise argparse.ArgumentTypeError(
            f"a positive number of worker processes, or -1 (one per core); got {text!r}"
        )
    return value


def positive_float(text: str) -> float:
    """A positive, finite number (a sample interval in seconds: ``fit --dt``)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"a positive number of seconds; got {text!r}")
    return value


def check_finite(**options: float | Sequence[float] | None) -> None:
    """Refuse an option given as nan or inf, naming it (the keyword ``identify_band`` names
    ``--identify-band``); None is an option left out."""
    for key, value in options.items():
        values: list[float | None] = list(value) if isinstance(value, Sequence) else [value]
        for v in values:
            if v is not None and not math.isfinite(v):
                raise ValueError(f"--{key.replace('_', '-')} must be a finite number; got {v}")


def literal(text: str) -> Any:
    """A Python literal (``4``, ``[1, 2]``) or, failing that, the text itself (``auto``)."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def estimator_params(extra: Sequence[str]) -> dict[str, Any]:
    """Turn ``--name value`` pairs (and ``--name=value``) into a parameter dict."""
    params: dict[str, Any] = {}
    i = 0
    while i < len(extra):
        tok = extra[i]
        if not tok.startswith("--") or len(tok) <= 2:
            raise ValueError(f"unexpected argument {tok!r}; estimator parameters are --name value")
        key, eq, val = tok[2:].partition("=")
        if not eq:
            if i + 1 >= len(extra) or extra[i + 1].startswith("--"):
                raise ValueError(f"parameter --{key} needs a value (--{key} VALUE)")
            val = extra[i + 1]
            i += 1
        params[key.replace("-", "_")] = literal(val)
        i += 1
    return params


def wave_options(args: argparse.Namespace) -> dict[str, Any]:
    """The options of ``--wave`` / ``waves show`` that ``sysid.waves.resolve`` takes.

    A command with ``--mode`` uses ``--second`` only in ``components`` mode; in
    another mode it would be ignored, so it is refused."""
    check_second(args)
    options: dict[str, Any] = {}
    if getattr(args, "second", None):
        options["second"] = args.second
    if args.units:
        options["units"] = args.units
    if args.record_dt is not None:
        options["dt"] = args.record_dt
    return options


def check_second(args: argparse.Namespace) -> None:
    """Refuse ``--second`` with a ``--mode`` other than ``components`` (where it is unused)."""
    mode = getattr(args, "mode", None)
    if getattr(args, "second", None) and mode is not None and mode != "components":
        raise ValueError(
            f"--second {args.second}: the second record is used only with --mode components (a "
            f"component per input); --mode {mode} makes every input from --wave {args.wave} "
            "alone: add --mode components, or drop --second"
        )


def record_arguments(parser: argparse.ArgumentParser, *, second: bool) -> None:
    """Add a record file's options (``--second``, ``--units``, ``--record-dt``) to ``parser``."""
    if second:
        parser.add_argument(
            "--second", default=None, help="record file of the second horizontal component"
        )
    parser.add_argument(
        "--units",
        default=None,
        help="units of a text record that does not state them: g, m/s^2, cm/s^2, gal, mm/s^2",
    )
    parser.add_argument(
        "--record-dt",
        type=float,
        default=None,
        help="sample interval (s) of a record file that has no time column or DT",
    )
