"""The main job, ``sysid reproduce`` / ``make reproduce``: every registered report part.

The parts are what installed packages register under the entry-point group
``shaketable_sysid.reports`` (:data:`sysid.registry.REPORTS`). A part is
either

* a :class:`StudyPart` — a study configuration and how to report it: the
  study is run through a results store (runs already there are reused) and
  its report written (:func:`sysid.report.write_report`, with the part's own
  sections); the toolkit's ``paper`` part is the seed paper's study on the
  dual table (``plants.paper``); or
* a scenario report, any callable ``write(out) -> list[Path]``: the
  toolkit's own are ``synthetic`` (a known system identified end to end),
  ``plant`` (the dual table and its tuning) and ``tracking`` (batch ARX,
  RLS and the Kalman tracker on a cracking specimen).

Study parts are written first, then the scenario reports, each group in
alphabetical order. Everything is seeded; the same run gives the same numbers.

**Reruns.** A part whose inputs have not changed since it was last written
under ``out`` is not written again: a study part's inputs are the runs of
its configuration (their config hashes, every one in the store) and the code;
a scenario report's are the code. "The code" is a digest of the files of
``sysid`` and of every package that provides a registered estimator, plant or
report (found through the entry points), with the versions of the numerical
libraries. The record is ``out/.sysid-reproduce.json``; ``force=True``
(``sysid reproduce --force``) writes everything again.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import importlib.util
import json
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sysid import __version__
from sysid._atomic import atomic_write_text
from sysid._paths import check_writable
from sysid._sources import code_packages, source_files
from sysid.registry import REPORTS

if TYPE_CHECKING:
    from sysid.report.model import SectionMaker

__all__ = ["StudyPart", "available_parts", "run"]


@dataclass(frozen=True)
class StudyPart:
    """A report part that runs a study and writes its report (module docstring).

    Attributes
    ----------
    config : Path
        The study's TOML configuration (shipped with the package that registers it).
    name : str, optional
        The report's name, the stem of its files (default: the study's).
    sections : sequence of callables
        Section makers of the report (:data:`sysid.report.model.SectionMaker`):
        what the package adds to the framework's report.
    """

    config: Path
    name: str | None = None
    sections: Sequence[SectionMaker] = ()

    def write(
        self, store: str | Path, out: str | Path, *, runs: Sequence[str] | None = None,
        config: str | Path | None = None, study: str | None = None, figure_format: str = "png",
        partial: bool = False,
    ) -> list[Path]:  # fmt: skip
        """Write the report of the study from ``store`` under ``out``, with the part's sections.

        ``runs``: only these runs (default: every run of the study in the store);
        ``study``: the study's name in the store (default: ``config``'s, else the store's
        only study);
        ``partial``: as for :func:`sysid.report.write_report`.
        """
        from sysid.report import write_report
        from sysid.study import load_config

        # the study: named, its configuration's, or (neither given) the store's only one
        name = study if study is not None else load_config(config).name if config else None
        return write_report(
            store, out, study=name, name=self.name or name, runs=runs,
            sections=tuple(self.sections), figure_format=figure_format, partial=partial,
        )  # fmt: skip

    def __call__(self, out: str | Path) -> list[Path]:
        """Run the study into ``results/<study>.sqlite`` and write its report under ``out``."""
        from sysid.study import expand, load_config, run_study

        cfg = load_config(self.config)
        store = Path("results") / f"{cfg.name}.sqlite"
        run_study(cfg, store, collect=False)
        return self.write(store, out, runs=[s.hash for s in expand(cfg)], study=cfg.name)


def _study_parts() -> dict[str, StudyPart]:
    return {n: p for n in REPORTS.available() if isinstance(p := REPORTS.get(n), StudyPart)}


def available_parts() -> tuple[str, ...]:
    """Every part ``run`` can write: the study parts, then the scenario reports."""
    studies = sorted(_study_parts())
    return (*studies, *sorted(set(REPORTS.available()) - set(studies)))


def run(
    out: str | Path = "reports",
    parts: tuple[str, ...] | None = None,
    *,
    config: str | Path | None = None,
    store: str | Path = "results/paper.sqlite",
    n_jobs: int | None = None,
    progress: bool = True,
    force: bool = False,
    on_part: Callable[[str, list[Path], bool], None] | None = None,
) -> list[Path]:
    """The main job: write the reports under ``out``; return the paths written.

    ``parts`` selects among :func:`available_parts` (default: all). A study
    part runs its study (``config`` replaces its configuration when one study
    part is written) through the results ``store`` — running again reuses the
    runs already there — and writes its report. A part whose inputs are
    unchanged since it was written under ``out`` is skipped (module docstring)
    unless ``force``. ``on_part(part, paths, skipped)`` is called after each part.
    """
    from sysid.study import ResultsStore, expand, load_config, run_study

    known = available_parts()
    wanted = known if parts is None else tuple(parts)
    unknown = sorted(set(wanted) - set(known))
    if unknown:
        raise ValueError(f"unknown report parts {unknown}; valid: {list(known)}")
    studies = _study_parts()
    chosen = [p for p in known if p in wanted]
    if config is not None and len([p for p in chosen if p in studies]) != 1:
        raise ValueError("config= replaces the configuration of one study part; choose one")
    out = check_writable(out)  # before any study runs
    record = _read_record(out)
    code = _code_digest()
    written: list[Path] = []
    for part in chosen:
        hashes: list[str] | None = None
        if part in studies:
            cfg = load_config(config or studies[part].config)
            with ResultsStore(store) as db:  # opened (and checked) once
                run_study(cfg, db, n_jobs=n_jobs, progress=progress, collect=False)
                done = db.finished()
            hashes = sorted(s.hash for s in expand(cfg))
            key = _key(part, code, hashes if set(hashes) <= done else None)
        else:
            key = _key(part, code, None)
        paths = _unchanged(out, record, part, key, force)
        reused = paths is not None
        if paths is None:
            paths = (
                studies[part].write(store, out, runs=hashes, config=config, study=cfg.name)
                if part in studies
                else REPORTS.get(part)(out)
            )
            _remove_stale(out, record.get(part), paths)
        record[part] = {"key": key, "paths": [_relative(p, out) for p in paths]}
        _write_record(out, record)
        written += paths
        if on_part is not None:
            on_part(part, list(paths), reused)
    return written


RECORD = ".sysid-reproduce.json"


def _key(part: str, code: str, runs: list[str] | None) -> str:
    text = json.dumps({"part": part, "code": code, "runs": runs}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _read_record(out: Path) -> dict[str, dict[str, object]]:
    try:
        data = json.loads((out / RECORD).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def _write_record(out: Path, record: dict[str, dict[str, object]]) -> None:
    atomic_write_text(out / RECORD, json.dumps(record, indent=1, sort_keys=True) + "\n")


def _relative(path: Path, out: Path) -> str:
    try:
        return str(Path(path).resolve().relative_to(out.resolve()))
    except ValueError:
        return str(Path(path).resolve())


def _remove_stale(out: Path, entry: object, paths: list[Path]) -> None:
    """Remove the files a part wrote last time (its record ``entry``) and did not write now.

    Only names the record holds relative to ``out``, and only inside it: a
    file a report no longer writes (a seed table of a model no longer
    featured) must not stay beside the page as if it were current.
    """
    if not isinstance(entry, dict) or not isinstance(entry.get("paths"), list):
        return
    now = {Path(p).resolve() for p in paths}
    root = out.resolve()
    for name in entry["paths"]:
        old = (out / str(name)).resolve()
        if Path(str(name)).is_absolute() or old in now or root not in old.parents:
            continue
        if old.is_file():
            old.unlink()


def _unchanged(
    out: Path, record: dict[str, dict[str, object]], part: str, key: str, force: bool
) -> list[Path] | None:
    """The paths a part wrote last time, when its key is the same and they all exist."""
    entry = record.get(part)
    if force or not isinstance(entry, dict) or entry.get("key") != key:
        return None
    names = entry.get("paths")
    if not isinstance(names, list) or not names:
        return None
    paths = [out / str(n) for n in names]
    return paths if all(p.is_file() for p in paths) else None


def _code_digest() -> str:
    """A digest of the toolkit's code and of the libraries' versions (module docstring).

    Files are identified by name, size and modification time, so a change to
    any file of a package that provides an estimator, plant or report — the
    toolkit's or a plugin's — makes every part be written again.
    """
    entries: list[str] = []
    for name, path in source_files(code_packages()):
        st = os.stat(path)
        entries.append(f"{name}:{st.st_size}:{st.st_mtime_ns}")
    for dist in ("numpy", "scipy", "pandas", "matplotlib", "control", "numba", "torch"):
        try:
            entries.append(f"{dist}=={importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            entries.append(f"{dist} missing")
    entries.append(f"shaketable-sysid=={__version__}")
    return hashlib.sha256("\n".join(entries).encode()).hexdigest()
