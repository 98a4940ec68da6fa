"""The main job, ``sysid reproduce`` / ``make reproduce``.

It runs the paper study (``configs/paper.toml``: four waves; the idealised,
the realistic and the nonlinear dual table; three training protocols and
three noise levels; four test conditions; every estimator, with orders chosen
on the training data, and the baselines) through a results store and writes
its report, ``paper_reproduction.md``; then the
scenario reports found through the entry-point group
``shaketable_sysid.reports`` (:data:`sysid.registry.REPORTS`): the toolkit's
own are ``synthetic`` (a known system identified end to end,
``synthetic_arx.md``), ``plant`` (the dual table and its tuning,
``dual_table.md``) and ``tracking`` (batch ARX, RLS and the Kalman tracker on
a cracking specimen, ``damage_tracking.md``); an installed package may add
its own. Everything is seeded; the same run gives the same numbers.

**Reruns.** A part whose inputs have not changed since it was last written
under ``out`` is not written again: the study part's inputs are the runs of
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
from collections.abc import Callable
from importlib import resources
from pathlib import Path

from sysid import __version__
from sysid._atomic import atomic_write_text
from sysid.registry import ESTIMATORS, PLANTS, REPORTS

__all__ = ["PARTS", "available_parts", "paper_config", "run"]

#: The study part of the main job; the other parts are the registered scenario reports.
STUDY_PART = "paper"
#: The parts of the toolkit itself, in the order they are written.
PARTS = (STUDY_PART, "synthetic", "plant", "tracking")


def available_parts() -> tuple[str, ...]:
    """Every part ``run`` can write: the study, then each registered scenario report."""
    extra = sorted(set(REPORTS.available()) - set(PARTS))
    return (*[p for p in PARTS if p == STUDY_PART or p in REPORTS.available()], *extra)


def paper_config() -> Path:
    """The shipped configuration of the paper study (``configs/paper.toml``)."""
    return Path(str(resources.files("sysid") / "configs" / "paper.toml"))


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

    ``parts`` selects among :func:`available_parts` (default: all): ``paper`` runs the
    study of ``config`` (default :func:`paper_config`) through the results
    ``store`` — running again reuses the runs already there — and writes
    ``paper_reproduction.md``; every other part is a registered scenario
    report. A part whose inputs are unchanged since it was written under
    ``out`` is skipped (module docstring) unless ``force``. ``on_part(part,
    paths, skipped)`` is called after each part.
    """
    from sysid.report import write_report
    from sysid.study import ResultsStore, expand, load_config, run_study

    known = available_parts()
    wanted = known if parts is None else tuple(parts)
    unknown = sorted(set(wanted) - set(known))
    if unknown:
        raise ValueError(f"unknown report parts {unknown}; valid: {list(known)}")
    out = Path(out)
    record = _read_record(out)
    code = _code_digest()
    written: list[Path] = []
    for part in known:
        if part not in wanted:
            continue
        if part == STUDY_PART:
            cfg = load_config(config or paper_config())
            run_study(cfg, store, n_jobs=n_jobs, progress=progress, collect=False)
            with ResultsStore(store) as db:
                done = db.finished()
            hashes = sorted(s.hash for s in expand(cfg))
            key = _key(part, code, hashes if set(hashes) <= done else None)
        else:
            key = _key(part, code, None)
        paths = _unchanged(out, record, part, key, force)
        reused = paths is not None
        if paths is None:
            paths = (
                write_report(store, out, study=cfg.name, runs=hashes)
                if part == STUDY_PART
                else REPORTS.get(part)(out)
            )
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
    packages = {"sysid"}
    for registry in (ESTIMATORS, PLANTS, REPORTS):
        for name in registry.available():
            provider = registry.provider(name)
            if provider != "runtime":
                packages.add(provider.split(":", 1)[0].split(".", 1)[0])
    entries: list[str] = []
    for package in sorted(packages):
        spec = importlib.util.find_spec(package)
        roots = list(spec.submodule_search_locations or []) if spec else []
        if spec is not None and not roots and spec.origin:
            roots = [spec.origin]
        for root in roots:
            for folder, _, files in sorted(os.walk(root)):
                if "__pycache__" in folder:
                    continue
                for f in sorted(files):
                    st = os.stat(os.path.join(folder, f))
                    rel = os.path.relpath(os.path.join(folder, f), root)
                    entries.append(f"{package}/{rel}:{st.st_size}:{st.st_mtime_ns}")
    for dist in ("numpy", "scipy", "pandas", "matplotlib", "control", "numba", "torch"):
        try:
            entries.append(f"{dist}=={importlib.metadata.version(dist)}")
        except importlib.metadata.PackageNotFoundError:
            entries.append(f"{dist} missing")
    entries.append(f"shaketable-sysid=={__version__}")
    return hashlib.sha256("\n".join(entries).encode()).hexdigest()
