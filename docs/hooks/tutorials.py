"""MkDocs hook: run the tutorials' code while the site is built, and show what it made.

Every ``python`` code block of a tutorial page is executed, in order, in one
namespace, in a scratch working directory; the blocks save their figures under
``figures/`` there and the hook adds them to the site beside the page. What a
block prints, and any warning it raises, is shown under it on the built page,
so the numbers a reader sees are the numbers the code gives. A failing block
fails the build (and the same function runs in the test suite:
``tests/test_docs.py``).
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import tempfile
import warnings
from pathlib import Path

TUTORIALS = [
    "tutorial/car_identification.md",
    "tutorial/model_structures.md",
    "tutorial/drive_signals.md",
    "tutorial/modal_analysis.md",
]
BLOCK = re.compile(r"```python\n(.*?)```", re.S)

#: printed output of every block, per tutorial page, from the last build
OUTPUTS: dict[str, list[str]] = {}


def run_page(page: Path, workdir: Path | None = None) -> dict:
    """Execute the python blocks of ``page`` in ``workdir`` (default: the page's folder).

    Returns the namespace the blocks ran in; what each block printed is in its
    ``"__outputs__"`` entry, one string per block.
    """
    workdir = Path(workdir or page.parent)
    workdir.mkdir(parents=True, exist_ok=True)
    namespace: dict = {"__name__": "__tutorial__"}
    outputs: list[str] = []
    old = Path.cwd()
    os.chdir(workdir)
    try:
        for i, code in enumerate(BLOCK.findall(page.read_text(encoding="utf-8")), start=1):
            buffer = io.StringIO()
            with contextlib.redirect_stdout(buffer), warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("default")
                exec(compile(code, f"{page}:block{i}", "exec"), namespace)
            shown = [f"{w.category.__name__}: {w.message}" for w in caught]
            outputs.append(buffer.getvalue() + "".join(f"{m}\n" for m in dict.fromkeys(shown)))
    finally:
        os.chdir(old)
    namespace["__outputs__"] = outputs
    return namespace


def with_outputs(markdown: str, outputs: list[str]) -> str:
    """``markdown`` with each python block followed by what it printed."""
    it = iter(outputs)

    def add(match: re.Match) -> str:
        out = next(it, "")
        if not out.strip():
            return match.group(0)
        return f"{match.group(0)}\n\n```text\n{out.rstrip()}\n```"

    return BLOCK.sub(add, markdown)


def on_files(files, config, **kwargs):  # pragma: no cover - called by mkdocs
    """Run every tutorial in a scratch folder and add the figures it made to the site.

    Nothing is written into ``docs/``, so ``mkdocs serve`` does not see its own
    output as an edit and rebuild forever.
    """
    import matplotlib
    from mkdocs.structure.files import File

    matplotlib.use("Agg")
    docs = Path(config["docs_dir"])
    for rel in TUTORIALS:
        with tempfile.TemporaryDirectory() as scratch:
            OUTPUTS[rel] = run_page(docs / rel, Path(scratch))["__outputs__"]
            for made in sorted(Path(scratch).rglob("*")):
                if made.is_file():
                    uri = (Path(rel).parent / made.relative_to(scratch)).as_posix()
                    files.append(File.generated(config, uri, content=made.read_bytes()))
    return files


def on_page_markdown(markdown: str, page, **kwargs) -> str:  # pragma: no cover - mkdocs
    outputs = OUTPUTS.get(page.file.src_uri)
    return markdown if outputs is None else with_outputs(markdown, outputs)
