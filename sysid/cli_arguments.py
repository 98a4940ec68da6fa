"""The command line's shared argument parsing: estimator parameters and record options.

``sysid fit``, ``sysid replicate`` and the wave commands take an estimator's
hyperparameters as ``--name value`` pairs after the known options, and a
record file's options (``--second``, ``--units``, ``--record-dt``); the
functions here turn them into the keyword arguments the API takes.
"""

from __future__ import annotations

import argparse
import ast
from collections.abc import Sequence
from typing import Any

__all__ = ["estimator_params", "literal", "record_arguments", "wave_options"]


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
    """The options of ``--wave`` / ``waves show`` that ``sysid.waves.resolve`` takes."""
    options: dict[str, Any] = {}
    if getattr(args, "second", None):
        options["second"] = args.second
    if args.units:
        options["units"] = args.units
    if args.record_dt is not None:
        options["dt"] = args.record_dt
    return options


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
