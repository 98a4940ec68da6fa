"""Reports of studies: tables (Markdown, CSV, LaTeX), figures and a page in plain words.

Computing, plotting and writing are kept apart:

* :func:`compute_report` — everything a report shows, from a results store;
* :mod:`sysid.report.figures` — the ``*_plot`` functions that draw it;
* :func:`write_report` — compute, plot and write every file;
* :mod:`sysid.report.tables` — comparison tables and the seed's Table 2 layout;
* :mod:`sysid.report.conditions` — the tables over training and test
  conditions (best per condition, off the training relation, noise, the
  2x2 frequency-domain errors, orders chosen, the plants);
* :mod:`sysid.report.findings` — what the numbers show, in plain words, each
  sentence from a tested rule;
* :mod:`sysid.report.plotting`, :mod:`sysid.report.markdown` — the figure and
  table helpers the scenario reports use too.
"""

from sysid.report.page import StudyReport, compute_report, write_report
from sysid.report.tables import SEED_TABLE2, comparison_table, seed_table

__all__ = [
    "SEED_TABLE2",
    "StudyReport",
    "comparison_table",
    "compute_report",
    "seed_table",
    "write_report",
]
