"""What a report's store holds of its study: the runs it reports, said at the report's top.

A report is of the runs the store vouches for (their digests match:
:mod:`sysid.study.integrity`). Reported from the store alone, the study's
latest plan says which runs it should have; asked for the runs of a
configuration, those runs do. A study the store holds only in part — runs
missing, still running elsewhere, or refused — is reported only when asked
(``partial=True``, ``sysid report --partial``), and the report says at its
top what it holds and what it lacks (:func:`holdings`). Reported from the store
alone, the runs are those of the study's latest plan (runs of an earlier
configuration are counted, not reported); a store that holds no plan of the
study (its runs stored one by one, ``ResultsStore.add_run``, without
``record_plan``) cannot say what it lacks, so it is reported only when asked
(partial).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from sysid.study.results import StoredRun
from sysid.study.store import ResultsStore

__all__ = ["IncompleteStudyError", "holdings", "pick_study", "refuse_two_configurations"]


class IncompleteStudyError(ValueError):
    """The store holds a study only in part, and a partial report was not asked for."""


def pick_study(db: ResultsStore, study: str | None) -> str:
    """``study``, or the store's only one; a one-line error naming the store's studies."""
    studies = db.studies()
    if study is None:
        if len(studies) != 1:
            raise ValueError(f"{db.path} holds studies {studies}; name one (--study NAME)")
        return studies[0]
    if study not in studies:
        raise ValueError(f"{db.path} holds no study {study!r}; studies: {studies} (--study)")
    return study


def holdings(
    db: ResultsStore,
    study: str,
    keep: set[str] | None,
    stored: Sequence[StoredRun],
    partial: bool,
    earlier: int = 0,
) -> str:
    """The report's sentence on what the store holds of ``study`` (of the runs ``keep``, when
    given; else of its latest plan, ``earlier`` runs of earlier plans left out); raise
    :class:`IncompleteStudyError` when that is not everything and not ``partial``.
    """
    how = "finish the study (`sysid study run CONFIG --store " + f"{db.path}`)"
    others = _failures(stored) + _others(db, study)
    if earlier:
        others += (
            f" The store also holds {earlier} runs of earlier configurations of the study, not "
            "reported here (the report is of its latest plan; `sysid report --config FILE` "
            "reports another)."
        )
    if keep is None:
        c = db.completeness(study)
        if c.complete:
            return (f"The store holds every one of the study's {c.planned} planned runs, each "
                    "checked against its digest (its rows, arrays, record and code version)."
                    + others)  # fmt: skip
        if not partial:
            raise IncompleteStudyError(
                f"{db.path}: {c.text()}; {how}, or report what it holds with --partial"
            )
        said = c.text()
        return (f"**A partial study.** {said[0].upper()}{said[1:]}; the numbers are of the runs "
                "it holds." + others)  # fmt: skip
    held = {r.config_hash for r in stored}
    lacking = sorted(keep - held)
    refused = [r for r in db.refused(study) if r.config_hash in keep]
    if not lacking:
        return (f"The store holds every one of the configuration's {len(keep)} runs, each "
                "checked against its digest (its rows, arrays, record and code version)."
                + others)  # fmt: skip
    text = (
        f"the store holds {len(keep) - len(lacking)} of the {len(keep)} runs asked for of study "
        f"{study!r}" + (f" ({len(refused)} refused: their rows do not match their digest)"
                        if refused else "")
    )  # fmt: skip
    if not partial:
        raise IncompleteStudyError(f"{db.path}: {text}; {how}, or report it with --partial")
    return (f"**A partial study.** {text[0].upper()}{text[1:]}; the numbers are of those it "
            "holds." + others)  # fmt: skip


def _others(db: ResultsStore, study: str) -> str:
    """A sentence naming the store's other studies and how many runs each has ("" if none)."""
    counts = [(s, db.completeness(s).held) for s in db.studies() if s != study]
    if not counts:
        return ""
    return (
        " The store also holds "
        + ", ".join(f"study {s!r} ({n} runs)" for s, n in counts)
        + " (not reported here)."
    )


def no_fits(db: ResultsStore, study: str, stored: Sequence[StoredRun]) -> str:
    """The error of a study with no successful fit to report (none stored, or every one failed)."""
    failed = [r for r in stored if r.failed and not r.spec.is_reference]
    if not failed:
        return f"{db.path} holds no fitted runs of study {study!r} to report"
    first = failed[0]
    return (
        f"{db.path}: every fit of study {study!r} failed ({len(failed)} runs; the first, "
        f"{first.spec.label}: {first.record.error or 'no error text'}): nothing to compare; "
        f"`sysid results list --store {db.path}` lists them"
    )


def _failures(stored: Sequence[StoredRun]) -> str:
    """A sentence on the stored runs that failed ("" when none did)."""
    failed = [r for r in stored if r.failed]
    if not failed:
        return ""
    names = list(dict.fromkeys(r.spec.protocol.name for r in failed))
    where = ("the protocol " if len(names) == 1 else "the protocols ") + ", ".join(
        f"`{p}`" for p in names
    )
    return (
        f" {len(failed)} of them failed (no scores: the tables lack those models; the errors "
        f"are on the runs page), in {where}."
    )


def refuse_two_configurations(runs: Iterable[StoredRun], where: str) -> None:
    """Raise when two runs are the same model on the same training condition (two configs)."""
    seen: dict[str, str] = {}
    for r in runs:
        label = r.spec.label
        if label in seen and seen[label] != r.config_hash:
            raise ValueError(
                f"{where} holds two runs of {label} (config hashes {seen[label]} and "
                f"{r.config_hash}): the study was run again after its configuration changed; "
                "report the current one with `sysid report --config FILE` (runs= in Python)"
            )
        seen[label] = r.config_hash
