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
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

from sysid.registry import REPORTS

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
) -> list[Path]:
    """The main job: write the reports under ``out``; return the paths written.

    ``parts`` selects among :func:`available_parts` (default: all): ``paper`` runs the
    study of ``config`` (default :func:`paper_config`) through the results
    ``store`` — running again reuses the runs already there — and writes
    ``paper_reproduction.md``; every other part is a registered scenario
    report.
    """
    from sysid.report import write_report
    from sysid.study import load_config, run_study

    known = available_parts()
    wanted = known if parts is None else tuple(parts)
    unknown = sorted(set(wanted) - set(known))
    if unknown:
        raise ValueError(f"unknown report parts {unknown}; valid: {list(known)}")
    written: list[Path] = []
    for part in known:
        if part not in wanted:
            continue
        if part == STUDY_PART:
            cfg = load_config(config or paper_config())
            run_study(cfg, store, n_jobs=n_jobs, progress=progress, collect=False)
            written += write_report(store, out, study=cfg.name)
        else:
            written += REPORTS.get(part)(Path(out))
    return written
