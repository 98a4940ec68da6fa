"""Writing the report of a study: its page, tables, tidy results and figures, under ``out``.

:func:`write_report` computes the report (:func:`~sysid.report.compute.compute_report`),
asks each section maker for its section, and writes

* ``<name>.md`` — the first screen, and ``<name>_setup.md``,
  ``<name>_conditions.md``, ``<name>_sections.md``, ``<name>_runs.md`` — the
  appendix pages it links (:mod:`sysid.report.pages`);
* ``<name>_results.csv.gz`` — the tidy results (gzip: every draw, wave,
  output, test condition, target, mode and metric, on the report's scale,
  :func:`sysid.report.scale.canonical`; no timings: the same bytes on any
  machine that computes the same scores);
* ``<name>_fit_times.csv`` — the fit times of the machine that ran the study
  (:func:`fit_times`);
* ``<name>_frequency_errors.csv`` — each model's per-path frequency-response
  error against the plant, every training condition;
* ``<name>_table.md/.csv/.tex`` — wave × output × estimator on the first test
  condition against the clean outputs, one-step and simulation side by side;
* ``<name>_<suffix>.md/.csv/.tex`` — each table a section adds;
* ``figures/<name>_*.png`` (or ``.svg``, ``.pdf``).

Every file name is built by the one checked path builder
(:func:`sysid._paths.inside`): nothing is written outside ``out``. Every file
is keyed by its content: a PNG drawn from the same data (its ``sysid-key``) is
not drawn again, and the tidy results are rewritten exactly when what they
hold changes (:func:`tidy_key`, kept as the file name in their gzip header).
"""

from __future__ import annotations

import gzip
import hashlib
import io
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from sysid._atomic import Stage, atomic_write_bytes, atomic_write_text, staged
from sysid._paths import inside
from sysid.report.compute import compute_report
from sysid.report.model import Section, SectionMaker, StudyReport
from sysid.report.pages import pages
from sysid.report.scale import DIGITS, FLOAT_FORMAT
from sysid.report.tables import table_files
from sysid.study.store import ResultsStore

__all__ = [
    "CONSTANT_COLUMNS", "TIMING_COLUMNS", "fit_times", "save_cached", "tidy_key", "write_report",
]  # fmt: skip

#: Columns the tidy CSV leaves out: the same in every row (the page states them).
CONSTANT_COLUMNS = ("study", "versions")
#: Columns the tidy CSV never holds: timings of the machine that ran the study (they are in the
#: results store, and the page links them as a file of their own).
TIMING_COLUMNS = ("fit_seconds", "predict_seconds")


def save_cached(
    build: Callable[[], Figure], path: Path, key: str, stage: Stage | None = None
) -> Path:
    """Draw and save ``build()`` as PNG unless ``path`` holds one drawn from the same data.

    Reports rerun from a results store redraw nothing that has not changed;
    drawing is most of a report's time. ``stage``: write it there first
    (:func:`sysid._atomic.staged`).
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
    plot.save(build(), path if stage is None else stage(path), dpi=110, key=key)
    return path


def _tidy_columns(df: pd.DataFrame) -> list[str]:
    """The tidy CSV's columns: none of :data:`TIMING_COLUMNS`, no constant
    :data:`CONSTANT_COLUMNS`."""
    return [
        c for c in df.columns
        if c not in TIMING_COLUMNS
        and (c not in CONSTANT_COLUMNS or df[c].nunique(dropna=False) > 1)
    ]  # fmt: skip


def tidy_key(df: pd.DataFrame) -> str:
    """A digest of what the tidy CSV of ``df`` holds: its columns, rows and values, the values
    rounded to the digits it writes (so the key, like the file, is the same on any machine)."""
    keep = _tidy_columns(df)
    shown = df[keep].copy()
    for c in shown.columns:
        if shown[c].dtype.kind == "f":
            shown[c] = _significant(shown[c].to_numpy())
    digest = hashlib.sha256(",".join(keep).encode())
    digest.update(pd.util.hash_pandas_object(shown, index=False).to_numpy().tobytes())
    return digest.hexdigest()[:32]


def _significant(v: np.ndarray) -> np.ndarray:
    """``v`` rounded to :data:`~sysid.report.scale.DIGITS` significant digits (inf, NaN kept)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        finite = np.isfinite(v) & (v != 0)
        scale = np.ones_like(v)
        scale[finite] = 10.0 ** (DIGITS - 1 - np.floor(np.log10(np.abs(v[finite]))))
        return np.where(finite, np.round(v * scale) / scale, v)


def _tidy_bytes(df: pd.DataFrame, key: str) -> bytes:
    """The tidy CSV (:func:`_tidy_columns`), its floats to :data:`~sysid.report.scale.DIGITS`
    digits, gzip-compressed with a fixed timestamp and ``key`` as the gzip header's file name:
    the same bytes from the same scores on any machine."""
    buf = io.BytesIO()
    with gzip.GzipFile(filename=key, mode="wb", fileobj=buf, mtime=0, compresslevel=6) as gz:
        gz.write(df[_tidy_columns(df)].to_csv(index=False, float_format=FLOAT_FORMAT).encode())
    return buf.getvalue()


def _stored_key(path: Path) -> str | None:
    """The key in the gzip header of a tidy file written by :func:`_tidy_bytes` (None: none)."""
    try:
        with path.open("rb") as f:
            head = f.read(64)
    except OSError:
        return None
    if len(head) < 10 or head[:2] != b"\x1f\x8b" or not head[3] & 0x08:  # no FNAME field
        return None
    name, _, _ = head[10:].partition(b"\0")
    return name.decode("latin-1")


def _write_tidy(path: Path, df: pd.DataFrame, stage: Stage) -> Path:
    """Write the tidy results unless ``path`` already holds these (their key, in its header)."""
    key = tidy_key(df)
    if _stored_key(path) != key:
        atomic_write_bytes(stage(path), _tidy_bytes(df, key))
    return path


def fit_times(runs: pd.DataFrame) -> pd.DataFrame:
    """Fit times of the machine that ran the study, per estimator (s): runs, median, total.

    They are timings, not results: another machine measures others, so they
    are a file of their own and never in the page's text. ``compilation`` is
    the time the compiled kernels took to compile or load before the first
    timed fit of each process (no fit time includes it).
    """
    grouped = runs.groupby("estimator", sort=False)["fit_seconds"]
    out = pd.DataFrame(
        {"runs": grouped.count(), "median fit s": grouped.median(), "total fit s": grouped.sum()}
    ).reset_index()
    compile_s = float(sum(r.record.compile_seconds for r in runs["run"]))
    row = {"estimator": "compilation", "runs": len(runs), "median fit s": np.nan,
           "total fit s": compile_s}  # fmt: skip
    return pd.concat([out, pd.DataFrame([row])], ignore_index=True)


def _file(key: str) -> str:
    """The figure file's suffix: ``overlay_kobe`` → ``kobe_overlay``."""
    kind, _, wave = key.partition("_")
    return f"{wave}_{kind}" if kind in ("overlay", "spectrum") else key


def _tables(report: StudyReport, stage: Stage, sections: Sequence[Section]) -> list[Path]:
    name, out = report.name, stage.out
    paths = [_write_tidy(inside(out, f"{name}_results.csv.gz"), report.results, stage)]
    if report.tables.frequency is not None:
        freq = inside(out, f"{name}_frequency_errors.csv")
        atomic_write_text(
            stage(freq), report.tables.frequency.to_csv(index=False, float_format=FLOAT_FORMAT)
        )
        paths.append(freq)
    times = inside(out, f"{name}_fit_times.csv")
    atomic_write_text(stage(times),
                      fit_times(report.runs).to_csv(index=False, float_format="%.4g"))  # fmt: skip
    paths.append(times)
    caption = (
        f"Study '{report.study}': test parts, free-run simulation (sim) and one-step prediction "
        "(1-step). RMSE dB rel = 20 log10(rms(e)/rms(y)); RMSE dB abs = 20 log10(rms(e)), "
        f"{report.unit_text}."
    )
    files = [(f"{name}_table", report.shown, caption)]
    if report.replication is not None:
        what = f"Study '{report.study}': drive-signal iteration, {report.replication.rules}"
        files.append((f"{name}_replication", report.replication.table, what))
    files += [(f"{name}_{t.suffix}", t.frame, t.caption) for s in sections for t in s.tables]
    for stem, frame, text in files:
        for suffix, body in table_files(frame, text).items():
            path = inside(out, stem + suffix, what="table file")
            atomic_write_text(stage(path), body)
            paths.append(path)
    return paths


def _figures(report: StudyReport, stage: Stage, figure_format: str) -> dict[str, Path]:
    from sysid import plot

    written = {}
    for key, spec in report.figures.items():
        path = inside(stage.out, "figures", f"{report.name}_{_file(key)}.{figure_format}",
                      what="figure file")  # fmt: skip
        if figure_format == "png":
            written[key] = save_cached(spec.draw, path, spec.key, stage)
        else:
            plot.save(spec.draw(), stage(path))
            written[key] = path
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
    partial: bool = False,
) -> list[Path]:
    """Write the report of ``study`` from ``store`` under ``out``; return the paths written.

    ``name`` is the report's (the stem of its files; default the study's);
    ``runs``: as for :func:`~sysid.report.compute.compute_report`;
    ``figure_format``: ``png`` (the default; a figure drawn from unchanged data
    is not redrawn), ``svg`` or ``pdf`` (vector figures for a paper, drawn
    every time); ``sections``: makers of the sections a package adds
    (:data:`~sysid.report.model.SectionMaker`); ``partial``: report a study the
    store holds only in part (:func:`~sysid.report.holdings.holdings`).
    """
    from sysid import plot

    if figure_format not in plot.FORMATS:
        raise ValueError(
            f"figure_format must be one of {list(plot.FORMATS)}; got {figure_format!r}"
        )
    out = Path(out)
    source = store.path if isinstance(store, ResultsStore) else Path(store)
    with staged(out, protect=(source,)) as stage:  # folder checked first; files move in at end
        report = compute_report(store, study, name, runs, partial=partial)
        inside(out, report.name, what="report name (the study's name)")
        made = [s for s in (maker(report) for maker in sections) if s is not None]
        paths = _tables(report, stage, made)
        fig_paths = _figures(report, stage, figure_format)
        paths += list(fig_paths.values())
        for file, body in pages(report, fig_paths, out, made).items():
            path = inside(out, file, what="report page")
            atomic_write_text(stage(path), body)
            paths.append(path)
    return paths
