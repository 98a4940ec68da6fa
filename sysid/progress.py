"""Progress inside a fit: typed events an estimator reports and whoever listens receives.

A long fit (an LSTM's epochs) reports its progress with :func:`report`; a
study (:func:`sysid.study.run_study`), the command line or a user's script
receives the events by :func:`listening`. Nobody listening costs one empty
loop. In a study's worker processes the events travel to the study's
process through a queue (:mod:`sysid.study.backends`), so its progress bar
moves whether the runs execute here or in workers.

Example
-------
>>> from sysid import progress
>>> seen = []
>>> with progress.listening(seen.append):
...     progress.report(progress.ProgressEvent("LSTM epoch", 1, 10, (("loss", 0.5),)))
>>> seen[0].text()
'LSTM epoch 1/10, loss 0.5'
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator
from dataclasses import dataclass

__all__ = ["ProgressEvent", "listening", "report"]


@dataclass(frozen=True)
class ProgressEvent:
    """``done`` of ``total`` units of ``what`` finished, with the values at that point.

    Attributes
    ----------
    what : str
        What is counted (``"LSTM epoch"``).
    done, total : int
    values : tuple of (name, value)
        What the fit shows at this point (``("loss", 1.2e-3)``); NaN values are left out
        of :meth:`text`.
    """

    what: str
    done: int
    total: int
    values: tuple[tuple[str, float], ...] = ()

    def text(self) -> str:
        """``"LSTM epoch 12/60, loss 1.2e-03, val 3.4e-03"``."""
        shown = [f"{k} {v:.3g}" for k, v in self.values if not math.isnan(v)]
        return ", ".join([f"{self.what} {self.done}/{self.total}", *shown])


_LISTENERS: list[Callable[[ProgressEvent], None]] = []


def report(event: ProgressEvent) -> None:
    """Give ``event`` to every listener (none: nothing happens)."""
    for listener in tuple(_LISTENERS):
        listener(event)


@contextlib.contextmanager
def listening(listener: Callable[[ProgressEvent], None]) -> Iterator[None]:
    """Call ``listener(event)`` for every event reported inside the ``with`` block."""
    _LISTENERS.append(listener)
    try:
        yield
    finally:
        _LISTENERS.remove(listener)
