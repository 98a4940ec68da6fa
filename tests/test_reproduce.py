"""The main job writes complete, reproducible reports."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from sysid import registry, reproduce

# writes every report of the main job
pytestmark = pytest.mark.slow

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


def test_reproduce_runs_the_study_from_a_config_and_reuses_the_store(tmp_path):
    from tests.test_report import CONFIG

    cfg = tmp_path / "mini.toml"
    cfg.write_text(CONFIG.replace('name = "mini"', 'name = "paper"'))
    store = tmp_path / "paper.sqlite"
    paths = reproduce.run(
        out=tmp_path / "out", parts=("paper",), config=cfg, store=store, progress=False
    )
    assert (tmp_path / "out" / "paper_reproduction.md") in paths
    assert (tmp_path / "out" / "paper_reproduction_results.csv.gz").exists()
    again = reproduce.run(
        out=tmp_path / "out2", parts=("paper",), config=cfg, store=store, progress=False
    )
    assert len(again) == len(paths)
    assert (tmp_path / "out" / "paper_reproduction_table.csv").read_text() == (
        tmp_path / "out2" / "paper_reproduction_table.csv"
    ).read_text()


def test_the_shipped_paper_config_is_valid():
    from plants.paper import STUDY, config_path
    from sysid.study import expand, load_config

    assert STUDY.config == config_path() and STUDY.name == "paper_reproduction"
    cfg = load_config(config_path())
    assert cfg.name == "paper" and set(cfg.waves) == {"elcentro", "chichi", "kobe", "artificial"}
    names = {e.name for e in cfg.estimators}
    classical = {"arx", "iv", "oe", "armax", "bj", "n4sid", "ssest", "rls", "kalman"}
    assert names == classical | {"lstm", "lstm-420-steps", "lstm-bypass"}
    # every registered estimator of the toolkit is in the main job
    from sysid import registry

    searched = {e.params.get("estimator", e.type) for e in cfg.estimators}
    assert searched | {"order-search"} == set(registry.ESTIMATORS.builtin())
    # orders are chosen, never fixed: ARX by its own search, SSEST by N4SID's held-out
    # validation, the others by OrderSearch (the bypass network's linear branch by N4SID's)
    networks = ("lstm", "lstm-bypass")
    fixed = [e.name for e in cfg.estimators if e.type not in ("order-search", *networks)]
    assert fixed == ["arx", "ssest"] and cfg.estimators[0].params["na"] == "auto"
    assert "order" not in next(e for e in cfg.estimators if e.name == "ssest").params
    assert {p.kind for p in cfg.plants} == {"linear", "realistic", "nonlinear"}
    assert cfg.snr_db == (None, 30) and cfg.seeds == tuple(range(6))  # six draws of each noisy
    assert [t.name for t in cfg.tests] == [
        "travelling-50ms",
        "components",
        "same",
        "delay-200ms",
        "designed",
    ]
    assert [p.name for p in cfg.protocols] == [
        "travelling-50ms",
        "elcentro-components",
        "identification",
    ]
    # the LSTM compared with the classical models trains the seed's budget (its default,
    # >= 20,000 Adam steps), on the seed's protocol, every plant, noise-free and at 30 dB
    from estimators import LSTM
    from sysid import registry as reg

    lstm = next(e for e in cfg.estimators if e.name == "lstm")
    assert reg.create("lstm", **lstm.params.to_dict()).epochs * 28 >= 20_000
    runs = expand(cfg)
    seed_budget = {(r.plant.name, r.snr_db, r.seed) for r in runs if r.name == "lstm"}
    assert seed_budget == {(p, n, s) for p in ("idealised", "realistic", "nonlinear")
                           for n in (None, 30) for s in (0, 1)}  # fmt: skip
    assert {r.protocol.name for r in runs if r.name in networks} == {"travelling-50ms"}
    assert LSTM().epochs == lstm.params.to_dict().get("epochs", LSTM().epochs)
    # 3 plants x (2 protocols x (noise-free + 6 draws at 30 dB) + the noise-free components
    # protocol) x (2 references + 9 classical estimators); the networks on the seed protocol,
    # 3 plants x 2 noise levels: the seed's budget on 2 draws, the others on 6 (new starts
    # without noise too)
    assert len(expand(cfg)) == 3 * (2 * (1 + 6) + 1) * (2 + 9) + 3 * 2 * (2 + 6 + 6)


def test_an_unchanged_part_is_not_written_again(tmp_path, monkeypatch):
    """Rerun from the store: nothing whose inputs (runs, code) are unchanged is rewritten."""
    from tests.test_report import CONFIG

    cfg = tmp_path / "mini.toml"
    cfg.write_text(CONFIG.replace('name = "mini"', 'name = "paper"'))
    store, out = tmp_path / "paper.sqlite", tmp_path / "out"
    seen: list[tuple[str, bool]] = []

    def go(**kw):
        return reproduce.run(
            out=out, parts=("paper", "plant"), config=cfg, store=store, progress=False,
            on_part=lambda part, paths, reused: seen.append((part, reused)), **kw,
        )  # fmt: skip

    first = go()
    page = out / "paper_reproduction.md"
    stamp = page.stat().st_mtime_ns
    again = go()
    assert again == first and page.stat().st_mtime_ns == stamp
    assert seen == [("paper", False), ("plant", False), ("paper", True), ("plant", True)]
    # a deleted output, a change of code, or force: written again
    (out / "dual_table.md").unlink()
    go()
    assert seen[-2:] == [("paper", True), ("plant", False)]
    monkeypatch.setattr(reproduce, "_code_digest", lambda: "changed")
    go()
    assert seen[-2:] == [("paper", False), ("plant", False)]
    go(force=True)
    assert seen[-2:] == [("paper", False), ("plant", False)]
    assert page.stat().st_mtime_ns != stamp
    # more runs in the configuration: the study part is written again
    cfg.write_text(CONFIG.replace('name = "mini"', 'name = "paper"').replace("na = 4", "na = 3"))
    go()
    assert seen[-2] == ("paper", False)


def test_a_file_a_part_no_longer_writes_is_removed_when_it_is_written_again(tmp_path):
    """Nothing goes stale: the record's files of a part that are not written now are removed;
    a file the record does not list, or one outside the folder, is never touched."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "dual_table_old_table.md").write_text("an old table")
    (out / "notes.md").write_text("the user's own")
    (tmp_path / "outside.md").write_text("outside")
    record = {"plant": {"key": "old", "paths": ["dual_table_old_table.md", "../outside.md"]}}
    (out / reproduce.RECORD).write_text(json.dumps(record))
    written = reproduce.run(out=out, parts=("plant",), progress=False)
    assert not (out / "dual_table_old_table.md").exists()
    assert (out / "notes.md").exists() and (tmp_path / "outside.md").exists()
    assert all(p.exists() for p in written)


def test_the_code_digest_follows_the_files(tmp_path, monkeypatch):
    before = reproduce._code_digest()
    assert before == reproduce._code_digest()
    import sysid

    target = Path(sysid.__file__).parent / "py.typed"
    st = target.stat()
    try:
        os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
        assert reproduce._code_digest() != before
    finally:
        os.utime(target, ns=(st.st_atime_ns, st.st_mtime_ns))
    assert reproduce._code_digest() == before


def test_reproduce_finds_its_parts_through_the_entry_points(monkeypatch, tmp_path):
    """Study parts first, then the scenario reports; a runtime registration joins them."""
    assert reproduce.available_parts() == ("paper", "modal", "plant", "synthetic", "tracking")
    monkeypatch.setattr(registry.REPORTS, "_runtime", {})
    written = tmp_path / "extra.md"
    registry.REPORTS.register("extra", lambda out: [written])
    assert reproduce.available_parts() == (
        "paper", "extra", "modal", "plant", "synthetic", "tracking"
    )  # fmt: skip
    assert reproduce.run(out=tmp_path, parts=("extra",)) == [written]
    with pytest.raises(ValueError, match=r"unknown report parts \['everything'\]"):
        reproduce.run(out=tmp_path, parts=("everything",))
    with pytest.raises(ValueError, match="replaces the configuration of one study part"):
        reproduce.run(out=tmp_path, parts=("extra",), config=tmp_path / "x.toml")
