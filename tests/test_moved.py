"""Old import paths keep working for one release, with a DeprecationWarning naming the new one."""

from __future__ import annotations

import importlib
import sys

import pytest

from sysid import registry, reproduce


@pytest.mark.parametrize(
    "old, new, name",
    [
        ("sysid.plotting", "sysid.report.plotting", "save_figure"),
        ("sysid.markdown", "sysid.report.markdown", "table"),
    ],
)
def test_moved_modules_still_import(old, new, name):
    sys.modules.pop(old, None)
    with pytest.warns(DeprecationWarning, match=f"{old} moved to {new}"):
        module = importlib.import_module(old)
    assert getattr(module, name) is getattr(importlib.import_module(new), name)


@pytest.mark.parametrize(
    "old, function, part",
    [
        ("sysid.plant_report", "write_plant_report", "plant"),
        ("sysid.tracking_report", "write_tracking_report", "tracking"),
    ],
)
def test_moved_report_writers_run_the_registered_reports(old, function, part, monkeypatch):
    called = []

    def fake(out):
        called.append(out)
        return []

    real_get = registry.REPORTS.get
    monkeypatch.setattr(registry.REPORTS, "get", lambda n: fake if n == part else real_get(n))
    module = importlib.import_module(old)
    with pytest.warns(DeprecationWarning, match="moved to"):
        assert getattr(module, function)("somewhere") == []
    assert called == ["somewhere"]


def test_reproduce_finds_its_parts_through_the_entry_points(monkeypatch, tmp_path):
    assert reproduce.available_parts() == ("paper", "synthetic", "plant", "tracking")
    monkeypatch.setattr(registry.REPORTS, "_runtime", {})
    written = tmp_path / "extra.md"
    registry.REPORTS.register("extra", lambda out: [written])
    assert reproduce.available_parts()[-1] == "extra"
    assert reproduce.run(out=tmp_path, parts=("extra",)) == [written]
    with pytest.raises(ValueError, match=r"unknown report parts \['everything'\]"):
        reproduce.run(out=tmp_path, parts=("everything",))
