"""A study report as one text: its first screen and every appendix page it links, in order."""

from __future__ import annotations

from pathlib import Path

from sysid.report.pages import APPENDICES


def read_report(folder: Path, name: str) -> str:
    """The pages of report ``name`` under ``folder`` joined: the first screen, then each
    appendix the report wrote (:data:`sysid.report.pages.APPENDICES`)."""
    files = [folder / f"{name}.md", *(folder / f"{name}_{s}.md" for s in APPENDICES)]
    return "\n".join(f.read_text() for f in files if f.exists())
