"""The README's Python example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_readme_first_python_example_runs(capsys):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    example = blocks[0]
    assert len(example.strip().splitlines()) == 5
    exec(compile(example, str(README), "exec"), {})
    out = capsys.readouterr().out
    assert "simulation" in out and "rmse_db" in out and "acc1" in out


def test_readme_shows_the_two_commands():
    text = README.read_text()
    assert "make test" in text and "make reproduce" in text
