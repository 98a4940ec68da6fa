"""Reports of studies: tables (Markdown, CSV, LaTeX), figures and a page in plain words.

* :func:`write_report` — everything from a results store;
* :mod:`sysid.report.tables` — comparison tables and the seed's Table 2 layout;
* :mod:`sysid.report.figures` — overlays, spectra, Bode, trajectories, loss curves.
"""

from sysid.report.page import write_report
from sysid.report.tables import SEED_TABLE2, comparison_table, seed_table

__all__ = ["SEED_TABLE2", "comparison_table", "seed_table", "write_report"]
