"""The README's Python example runs as written."""

from __future__ import annotations

import importlib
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


def _resolve(name: str, package: str) -> object:
    """``name`` as the README writes it: a dotted path, or a name in ``package``."""
    parts = name.split(".") if "." in name else [package, name]
    for cut in range(len(parts), 0, -1):
        try:
            obj: object = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attr in parts[cut:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(name)


def test_every_name_the_readme_lists_under_a_package_imports_from_it():
    """The 'What is here' table: each name in backticks is the package's (or a dotted path)."""
    rows = re.findall(r"^\| `(sysid|estimators|plants)` \| (.*) \|$", README.read_text(), re.M)
    assert {package for package, _ in rows} == {"sysid", "estimators", "plants"}
    for package, text in rows:
        names = [n for n in re.findall(r"`([A-Za-z_][\w.]*)`", text) if n != package]
        assert names, package
        for name in names:  # (the package's own name is the `sysid` command)
            try:
                _resolve(name, package)
            except (AttributeError, ModuleNotFoundError) as exc:
                raise AssertionError(f"README lists {name!r} under {package!r}: {exc}") from exc
