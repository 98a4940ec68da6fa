"""Writing the report of a study: its page, tables, tidy results and figures, under ``out``.

:func:`write_report` computes the report (:func:`~sysid.report.compute.compute_report`),
asks each section maker for its section, and writes

* ``<name>.md`` — the page (:mod:`sysid.report.text`);
* ``<name>_results.csv.gz`` — the tidy results (gzip: every wave, output,
  test condition, target, mode and metric);
* ``<name>_frequency_errors.csv`` — each model's per-path frequency-response
  error against the plant, every training condition;
* ``<name>_table.md/.csv/.tex`` — wave × output × estimator on the first test
  condition against the clean outputs, one-step and simulation side by side;
* ``<name>_<suffix>.md/.csv/.tex`` — each table a section adds;
* ``figures/<name>_*.png`` (or ``.svg``, ``.pdf``).

Every file name is built by the one checked path builder
(:func:`sysid._paths.inside`): nothing is written outside ``out``. Every file
is keyed by its content: a PNG drawn from the same data (its ``sysid-key``) is
not drawn again, and the tidy results are rewritten exactly when their bytes
change.
"""

from __future__ import annotations

import gzip
import io
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from sysid._atomic import atomic_write_bytes, atomic_write_text
from sysid._paths import inside
from sysid.report.compute import compute_report
from sysid.report.model import Section, SectionMaker, StudyReport
from sysid.report.tables import table_files
from sysid.report.text import page
from sysid.study.store import ResultsStore

__all__ = ["CONSTANT_COLUMNS", "save_cached", "write_report"]

#: Columns the tidy CSV leaves out: the same in every row (the page states them).
CONSTANT_COLUMNS = ("study", "versions")


def save_cached(build: Callable[[], Figure], path: Path, key: str) -> Path:
    """Draw and save ``build()`` as PNG unless ``path`` holds one drawn from the same data.

    Reports rerun from a results store redraw nothing that has not changed;
    drawing is most of a report's time.
    """
    from sysid import plot

    if path.is_file():
        try:
            from PIL import Image

            with Image.open(path) as img:
                if img.text.get("sysid-key") == key:
                    return path
        except Exception:  # an unreadable file is simply redrawn
            pass
    return plot.save(build(), path, dpi=110, key=key)


def _tidy_bytes(df: pd.DataFrame) -> bytes:
    """The tidy CSV without :data:`CONSTANT_COLUMNS`, gzip-compressed with a fixed timestamp."""
    keep = [c for c in df.columns if c not in CONSTANT_COLUMNS or df[c].nunique(dropna=False) > 1]
    buf = io.BytesIO()
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, mtime=0, compresslevel=6) as gz:
        gz.write(df[keep].to_csv(index=False).encode())
    return buf.getvalue()


def _write_if_changed(path: Path, data: bytes) -> Path:
    try:
        same = path.read_bytes() == data
    except OSError:
        same = False
    if not same:
        atomic_write_bytes(path, data)
    return path


def _file(key: str) -> str:
    """The figure file's suffix: ``overlay_kobe`` → ``kobe_overlay``."""
    kind, _, wave = key.partition("_")
    return f"{wave}_{kind}" if kind in ("overlay", "spectrum") else key


def _tables(report: StudyReport, out: Path, sections: Sequence[Section]) -> list[Path]:
    name = report.name
    paths = [_write_if_changed(inside(out, f"{name}_results.csv.gz"), _tidy_bytes(report.results))]
    if report.tables.frequency is not None:
        freq = inside(out, f"{name}_frequency_errors.csv")
        atomic_write_text(freq, report.tables.frequency.to_csv(index=False))
        paths.append(freq)
    caption = (
        f"Study '{report.study}': test parts, free-run simulation (sim) and one-step prediction "
        "(1-step). RMSE dB rel = 20 log10(rms(e)/rms(y)); RMSE dB abs = 20 log10(rms(e)), "
        f"{report.unit_text}."
    )
    files = [(f"{name}_table", report.shown, caption)]
    files += [(f"{name}_{t.suffix}", t.frame, t.caption) for s in sections for t in s.tables]
    for stem, frame, text in files:
        for suffix, body in table_files(frame, text).items():
            path = inside(out, stem + suffix, what="table file")
            atomic_write_text(path, body)
            paths.append(path)
    return paths


def _figures(report: StudyReport, out: Path, figure_format: str) -> dict[str, Path]:
    from sysid import plot

    written = {}
    for key, spec in report.figures.items():
        path = inside(out, "figures", f"{report.name}_{_file(key)}.{figure_format}",
                      what="figure file")  # fmt: skip
        if figure_format == "png":
            written[key] = save_cached(spec.draw, path, spec.key)
        else:
            written[key] = plot.save(spec.draw(), path)
    return written


def write_report(
    store: str | Path | ResultsStore,
    out: str | Path = "reports",
    *,
    study: str | None = None,
    name: str | None = None,
    runs: Iterable[str] | None = None,
    figure_format: str = "png",
    sections: Sequence[SectionMaker] = (),
) -> list[Path]:
    """Write the report of ``study`` from ``store`` under ``out``; return the paths written.

    ``name`` is the report's (the stem of its files; default the study's);
    ``runs``: as for :func:`~sysid.report.compute.compute_report`;
    ``figure_format``: ``png`` (the default; a figure drawn from unchanged data
    is not redrawn), ``svg`` or ``pdf`` (vector figures for a paper, drawn
    every time); ``sections``: makers of the sections a package adds
    (:data:`~sysid.report.model.SectionMaker`).
    """
    from sysid import plot

    if figure_format not in plot.FORMATS:
        raise ValueError(
            f"figure_format must be one of {list(plot.FORMATS)}; got {figure_format!r}"
        )
    report = compute_report(store, study, name, runs)
    out = Path(out)
    inside(out, report.name, what="report name (the study's name)")  # before anything is written
    made = [s for s in (maker(report) for maker in sections) if s is not None]
    paths = _tables(report, out, made)
    fig_paths = _figures(report, out, figure_format)
    paths += list(fig_paths.values())
    path = inside(out, f"{report.name}.md")
    atomic_write_text(path, page(report, fig_paths, out, made))
    paths.append(path)
    return paths
