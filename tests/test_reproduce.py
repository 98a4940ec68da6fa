"""The main job writes complete, reproducible reports."""

from __future__ import annotations

import pytest

from sysid import reproduce
from sysid.lstm_report import write_lstm_report

CHEAP = ("synthetic", "plant", "tracking")


def test_reproduce_writes_reports_and_is_deterministic(tmp_path):
    paths = reproduce.run(out=tmp_path / "a", parts=CHEAP)
    names = sorted(p.name for p in paths)
    assert names == [
        "damage_tracking.md",
        "damage_tracking.png",
        "dual_table.md",
        "dual_table_response.png",
        "synthetic_arx.md",
        "synthetic_arx_bode.png",
        "synthetic_arx_metrics.csv",
        "synthetic_arx_simulation.png",
    ]
    text = (tmp_path / "a" / "synthetic_arx.md").read_text()
    assert "BIC chooses **{'na': 2, 'nb': 2, 'nk': 1}**" in text
    assert "rmse_db_abs" in text and "one-step" in text and "simulation" in text
    plant = (tmp_path / "a" / "dual_table.md").read_text()
    assert "0.5-15 Hz" in plant and "gain margin" in plant and "oil-column" in plant
    tracking = (tmp_path / "a" / "damage_tracking.md").read_text()
    assert "batch ARX (whole record)" in tracking and "RLS (λ = 0.99)" in tracking
    reproduce.run(out=tmp_path / "b", parts=CHEAP)
    for name in (
        "synthetic_arx.md",
        "synthetic_arx_metrics.csv",
        "dual_table.md",
        "damage_tracking.md",
    ):
        assert (tmp_path / "a" / name).read_text() == (tmp_path / "b" / name).read_text()
    with pytest.raises(ValueError, match="unknown report parts"):
        reproduce.run(out=tmp_path, parts=("everything",))


def test_lstm_report_has_every_wave_and_table(tmp_path):
    paths = write_lstm_report(tmp_path, epochs=2, stride=20)
    text = (tmp_path / "lstm.md").read_text()
    for needle in (
        "El Centro",
        "stand-in for Wenchuan 2008",
        "stand-in for Taft 1952",
        "Artificial",
        "seed RMSE dB",
        "identity ŷ=u",
        "free-run simulation",
    ):
        assert needle in text
    assert text.count("| acc1 |") == 8 and text.count("| acc2 |") == 8
    assert len(paths) == 6
