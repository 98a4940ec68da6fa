"""Names that reach file names: checked when a config is read, and again before a path is built."""

from __future__ import annotations

import dataclasses

import pytest

from sysid._paths import inside
from sysid.cli import main
from sysid.study import ConfigError, ResultsStore, execution, expand, load_config


@pytest.mark.parametrize("name", ["/tmp/owned", "../../../tmp/x", "a/b", "..", "x y", ""])
def test_a_study_name_that_is_a_path_is_refused_when_read(mini_study, name):
    with pytest.raises(ConfigError, match=r"study name|name must be a non-empty string"):
        load_config(mini_study(name))


def test_a_store_with_a_hostile_study_name_writes_nothing_outside_out(tmp_path, mini_study):
    spec = expand(load_config(mini_study("h")))[0]
    store = tmp_path / "s.sqlite"
    with ResultsStore(store) as db:  # a store written by another program, or edited by hand
        db.add_run(execution.execute(dataclasses.replace(spec, study="../../escaped")))
    out = tmp_path / "deep" / "out"
    code = main(["report", str(store), "--out", str(out)])
    assert code == 2
    assert not list(tmp_path.rglob("*escaped*"))


@pytest.mark.parametrize("table", ["plants", "protocols", "estimators"])
def test_every_name_that_reaches_a_file_name_is_checked(mini_study, table):
    old = {"plants": "[plants.linear]", "protocols": "[protocols.seed]",
           "estimators": "[estimators.arx]"}[table]  # fmt: skip
    path = mini_study("h")
    text = path.read_text().replace(old, old.replace(old.split(".")[1][:-1], '"../x"'), 1)
    path.write_text(text)
    with pytest.raises(ConfigError, match=rf"\[{table}\] name '../x' is not allowed"):
        load_config(path)


@pytest.mark.parametrize(
    "parts",
    [("..", "x"), ("a/b",), ("a\\b",), ("x\n",), ("",), (".",), ("a..b",), ("tab\there",)],
)
def test_the_path_builder_refuses_names_that_leave_the_folder(tmp_path, parts):
    with pytest.raises(ValueError, match="file name"):
        inside(tmp_path, *parts)


def test_the_path_builder_refuses_a_symlinked_folder_that_points_outside(tmp_path):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    out.mkdir()
    elsewhere.mkdir()
    (out / "figures").symlink_to(elsewhere, target_is_directory=True)
    with pytest.raises(ValueError, match="outside"):
        inside(out, "figures", "plot.png")
    assert inside(out, "report.md") == out / "report.md"


@pytest.mark.parametrize(
    "old, new",
    [('name = "h"', 'name = "h\\n"'), ("[plants.linear]", '[plants."linear\\n"]'),
     ("[estimators.arx]", '[estimators."arx\\n"]')],
)  # fmt: skip
def test_a_name_that_ends_in_a_newline_is_refused_when_read(mini_study, old, new):
    """A trailing newline passes a regular expression that ends in ``$``: names match whole."""
    with pytest.raises(ConfigError, match=r"is not allowed|not a plain"):
        load_config(mini_study("h", replace=[(old, new)]))


def test_a_store_with_a_hostile_estimator_name_writes_nothing_outside_out(
    tmp_path, mini_study, capsys
):
    """The seed tables are named from the estimators in the store: checked like every name."""
    from sysid.study.config import EstimatorSpec

    config = load_config(mini_study("paper"))  # the study the seed tables are written for
    spec = next(s for s in expand(config) if s.name == "arx")
    hostile = EstimatorSpec(name="../../../pwned", type="arx", params=spec.model.params)
    store = tmp_path / "s.sqlite"
    with ResultsStore(store) as db:
        runs = [dataclasses.replace(s, model=hostile) if s.name == "arx" else s
                for s in expand(config)]  # fmt: skip
        db.record_plan(config.name, [(run.hash, run.label) for run in runs])
        for run in runs:
            db.add_run(execution.execute(run))
    out = tmp_path / "a" / "b" / "out"
    code = main(["report", str(store), "--out", str(out), "--part", "paper"])
    assert code == 2
    assert "seed_table_../../../pwned.md' is not a plain file name" in capsys.readouterr().err
    assert not list(tmp_path.rglob("*pwned*"))
