"""The report model: what the report of a study shows, as typed values.

:func:`~sysid.report.compute.compute_report` fills a :class:`StudyReport`
from a results store; :mod:`sysid.report.pages` writes its pages and
:mod:`sysid.report.write` its files. A package that owns a plant or a study
may add sections of its own (:class:`Section`, made by a
:data:`SectionMaker` from the computed report): the framework's report knows
no plant, wave or paper by name.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import pandas as pd
from matplotlib.figure import Figure

from sysid.study.config import TestSpec
from sysid.study.results import StoredRun

__all__ = [
    "FigureSpec", "ReplicationSummary", "ReportTables", "Section", "SectionMaker", "StudyReport",
    "TableFile",
]  # fmt: skip


@dataclass(frozen=True)
class FigureSpec:
    """One figure of a report: how to draw it, a digest of its data, and what it shows.

    ``series`` names the runs drawn (estimators and references), in order.
    """

    draw: Callable[[], Figure]
    key: str
    series: tuple[str, ...] = ()


@dataclass(frozen=True)
class ReportTables:
    """The tables over training and test conditions (:mod:`sysid.report.conditions`).

    ``frequency``, ``plants`` and ``distortion`` (each plant's nonlinear
    distortion and noise per output and band) exist when a plant's reference has a frequency
    response; ``budget`` is each estimator's effort (:func:`~sysid.report.effort.budget_table`).
    """

    best: pd.DataFrame
    relation: pd.DataFrame
    noise: pd.DataFrame
    orders: pd.DataFrame
    frequency: pd.DataFrame | None = None
    plants: pd.DataFrame | None = None
    distortion: pd.DataFrame | None = None
    budget: pd.DataFrame | None = None


@dataclass(frozen=True)
class ReplicationSummary:
    """The section "Replicating a target" (:mod:`sysid.report.replicating`): its table, its
    sentences, ``rules``: each target's wave, budget and tolerance in words, and
    ``headline``: the sentences the first screen takes."""

    table: pd.DataFrame
    statements: tuple[str, ...]
    rules: str
    headline: tuple[str, ...] = ()


@dataclass(frozen=True)
class TableFile:
    """A table a section writes beside the page: ``<report>_<suffix>.md/.csv/.tex``.

    ``label`` heads it on the page; ``caption`` heads its files.
    """

    suffix: str
    frame: pd.DataFrame
    label: str
    caption: str


@dataclass(frozen=True)
class Section:
    """A section a package adds to a study's report.

    ``text`` (Markdown lines) follows the heading ``title``; ``setup`` lines
    join the page's set-up list; ``tables`` are written as files.
    """

    title: str
    text: tuple[str, ...] = ()
    setup: tuple[str, ...] = ()
    tables: tuple[TableFile, ...] = ()


@dataclass
class StudyReport:
    """Everything the report of one study shows (:func:`~sysid.report.compute.compute_report`).

    Attributes
    ----------
    study, name : str
        The study, and the report's name (the stem of its files).
    results : DataFrame
        The tidy results of the reported runs (``attrs["versions"]``: the
        package versions they recorded).
    runs : DataFrame
        One row per reported run: its training condition, model, flags,
        tags, orders and the :class:`~sysid.study.results.StoredRun` itself
        (column ``run``).
    comparison, shown : DataFrame
        Every (condition, test, wave, output, estimator) against the clean
        outputs; the first test condition's rows as the page's table shows them.
    main_plant, main_protocol, main_excitation : str
        The set-up of the per-wave figures: the first plant with an exact
        reference, the first wave protocol, the first excitation mode.
    main_snr : float or None
        Its noise level: None (no noise) when the study has noise-free runs,
        else its highest SNR.
    featured : tuple of str
        The estimators of the figures: the best linear one there and every
        nonlinear one.
    waves : tuple of str
        The study's waves, in order.
    units : tuple of (str, str)
        Each output and its unit, as the data say (empty where they do not).
    budgets : tuple of str
        One line per estimator that trains by epochs: its training budget in
        optimizer steps and how many of its fits converged by its own rule.
    training : DataFrame or None
        Per training condition and trained estimator: Adam steps, the gain of
        the last doubling of its budget (dB) and whether it converged.
    replication : ReplicationSummary or None
        The drive iterations on the study's targets (None: it declares none).
    statements, headline : list of str
        Every sentence of "What the numbers show"; the first screen's findings
        (:mod:`sysid.report.headline`), Markdown bullets.
    holdings : str
        What the store holds of the study: every run, or what it lacks
        (:func:`sysid.report.holdings.holdings`); the first screen's top.
    """

    study: str
    name: str
    results: pd.DataFrame
    runs: pd.DataFrame
    comparison: pd.DataFrame
    shown: pd.DataFrame
    tables: ReportTables
    tests: tuple[TestSpec, ...]
    waves: tuple[str, ...]
    main_plant: str
    main_protocol: str
    main_excitation: str
    main_snr: float | None
    dt: float
    featured: tuple[str, ...] = ()
    units: tuple[tuple[str, str], ...] = ()
    statements: list[str] = field(default_factory=list)
    headline: list[str] = field(default_factory=list)
    budgets: tuple[str, ...] = ()
    training: pd.DataFrame | None = None
    figures: dict[str, FigureSpec] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
    replication: ReplicationSummary | None = None
    holdings: str = ""

    @property
    def unit_text(self) -> str:
        """``y in m/s^2`` (one unit), ``y1 in V, y2 in m`` (several), or that they are not known."""
        known = {o: u for o, u in self.units if u}
        if known and len(set(known.values())) == 1 and len(known) == len(self.units):
            return f"y in {next(iter(known.values()))}"
        if known:
            return ", ".join(f"{o} in {u}" for o, u in known.items())
        return "y in the outputs' units (the data do not state them)"

    @property
    def primary_test(self) -> str:
        """The first test condition: the one the per-wave tables and figures show."""
        return self.tests[0].name

    def stored_runs(self) -> list[StoredRun]:
        """The reported runs, in the study's order."""
        return list(self.runs["run"])


#: What a package registers to add a section: the computed report in, a section (or None) out.
SectionMaker = Callable[[StudyReport], "Section | None"]
