"""A run is a typed value: written as JSON by one codec, read back into the same types.

The configuration's tables are read by their dataclasses (the schema is the
dataclass), a run's hash is the hash of its JSON text, and the store gives
back what it was given.
"""

from __future__ import annotations

import dataclasses
import json
import math
import sqlite3

import numpy as np
import pytest

from sysid.experiments import DatasetConfig
from sysid.study import (
    EstimatorSpec,
    PlantSpec,
    ResultsStore,
    ResultsStoreError,
    RunSpec,
    execute,
    expand,
    load_config,
)
from sysid.study.codec import CodecError, Params, decode, dumps, encode, loads
from sysid.study.config import _DataTable
from sysid.study.schema import table_keys
from sysid.tags import EstimatorTags


@pytest.fixture(scope="module")
def paper_runs():
    from plants.paper import config_path

    return expand(load_config(config_path()))


def test_every_run_of_the_paper_study_reads_back_as_itself(paper_runs):
    assert len({r.hash for r in paper_runs}) == len(paper_runs)
    for run in paper_runs:
        back = loads(RunSpec, dumps(run))
        assert back == run and back.hash == run.hash
        assert type(back.model) is type(run.model)


def test_an_int_in_a_float_field_is_written_as_a_float():
    """A value and the value read back have one text, one hash: SNR 40 is 40.0."""
    spec = EstimatorSpec("arx", "arx", Params(na=2))
    data = DatasetConfig(dt=1, duration=40)
    assert encode(data)["dt"] == 1.0 and isinstance(encode(data)["dt"], float)
    assert isinstance(encode(data)["split"], float)
    assert decode(DatasetConfig, encode(DatasetConfig(split=2000))).split == 2000  # int | float
    assert loads(EstimatorSpec, dumps(spec)) == spec


def test_toml_values_are_read_by_the_same_decoder_none_written_none():
    """The configuration's tables are read by decode too: None is "none" in TOML, null in JSON."""
    tp = tuple[float | None, ...] | None
    assert decode(tp, [1, "NONE"], toml=True) == (1.0, None)
    assert decode(tp, [1, None]) == (1.0, None)
    assert decode(str | None, "none") == "none" and decode(str | None, "none", toml=True) is None
    with pytest.raises(CodecError, match="is none of"):
        decode(tp, [None], toml=True)


def test_values_json_cannot_hold_are_refused_both_ways():
    with pytest.raises(CodecError, match="not a finite number"):
        dumps(DatasetConfig(delay=math.inf))
    with pytest.raises(CodecError, match="not a finite number"):
        Params(gain=float("nan"))
    with pytest.raises(CodecError, match="expected float"):
        decode(DatasetConfig, {**encode(DatasetConfig()), "dt": "fast"})
    with pytest.raises(CodecError, match="has no fields"):
        decode(PlantSpec, {"name": "p", "kind": "linear", "options": {}, "surprise": 1})
    with pytest.raises(CodecError, match="not JSON"):
        loads(PlantSpec, "{")


def test_params_are_an_immutable_mapping_compared_by_value():
    p = Params({"orders": [2, 4], "params": {"nk": 1}})
    assert p == {"orders": [2, 4], "params": {"nk": 1}} and hash(p) == hash(Params(dict(p)))
    copy = p.to_dict()
    copy["orders"].append(6)
    assert p["orders"] == [2, 4]  # nothing reaches back into it
    with pytest.raises(TypeError):
        p["orders"] = [1]  # type: ignore[index]


def test_the_data_table_takes_exactly_the_dataset_settings_a_study_sets():
    """[data] is declared once: the DatasetConfig fields a study sets, and the three lists."""
    per_run = {f.name for f in dataclasses.fields(DatasetConfig) if not f.metadata.get("toml", 1)}
    assert per_run == {"mode", "snr_db", "seed", "artificial"}
    settings = {f.name for f in dataclasses.fields(DatasetConfig)} - per_run
    assert table_keys(_DataTable) == sorted(settings | {"waves", "modes", "snr_db"})


def test_the_store_gives_back_the_record_it_was_given(tmp_path, mini_study):
    spec = expand(load_config(mini_study()))[2]  # the ARX run
    result = execute(spec)
    with ResultsStore(tmp_path / "s.sqlite") as db:
        db.add_run(result)
        (stored,) = db.runs()
        assert stored.record == result.record
        assert isinstance(stored.record.tags, EstimatorTags) and stored.record.tags.linear
        assert stored.record.orders == {"na": 2, "nb": 2, "nk": 1}
        assert stored.config_hash == spec.hash and stored.warnings == result.warnings
        arrays = db.artifacts(spec.hash)
        np.testing.assert_array_equal(arrays["G_real"], result.artifacts["G_real"])


def test_a_record_edited_into_another_shape_is_named(tmp_path, mini_study):
    """An edited record is refused by its digest (named by its hash) before it is decoded."""
    spec = expand(load_config(mini_study()))[0]
    path = tmp_path / "s.sqlite"
    with ResultsStore(path) as db:
        db.add_run(execute(spec))
    with sqlite3.connect(path) as con:
        text = json.loads(con.execute("SELECT spec FROM runs").fetchone()[0])
        text["spec"]["seed"] = "zero"
        con.execute("UPDATE runs SET spec = ?", (json.dumps(text),))
    with ResultsStore(path) as db, pytest.raises(ResultsStoreError, match=f"{spec.hash[:12]}"):
        db.runs()
