"""Reports of studies: a page in plain words, tables (Markdown, CSV, LaTeX) and figures.

Computing, drawing and writing are kept apart, each a module:

* :mod:`~sysid.report.model` — the report as typed values
  (:class:`StudyReport`), and the :class:`Section` a package may add;
* :mod:`~sysid.report.compute` — :func:`compute_report`: everything a report
  shows, from a results store;
* :mod:`~sysid.report.conditions` — the tables over training and test
  conditions (best per condition, off the training relation, noise, the
  per-path frequency-domain errors, orders chosen, the plants);
* :mod:`~sysid.report.findings` — what the numbers show, in plain words, each
  sentence from a tested rule;
* :mod:`~sysid.report.figure_plan` and :mod:`~sysid.report.figures` — the
  data of each figure, and the ``*_plot`` functions that draw it (the Bode
  drawing is :func:`sysid.plot.bode_plot`);
* :mod:`~sysid.report.headline`, :mod:`~sysid.report.pages` and
  :mod:`~sysid.report.text` — the first screen (its findings and figure) and
  the appendix pages it links;
* :mod:`~sysid.report.write` — :func:`write_report`: compute, draw and write
  every file;
* :mod:`~sysid.report.tables`, :mod:`~sysid.report.markdown` — the
  comparison table and the table formats.

The report knows no plant, wave or paper by name: it works for any
registered plant, with any number of inputs and outputs.
"""

from sysid.report.compute import compute_report
from sysid.report.model import FigureSpec, ReportTables, Section, StudyReport, TableFile
from sysid.report.tables import comparison_table
from sysid.report.write import write_report

__all__ = [
    "FigureSpec",
    "ReportTables",
    "Section",
    "StudyReport",
    "TableFile",
    "comparison_table",
    "compute_report",
    "write_report",
]
