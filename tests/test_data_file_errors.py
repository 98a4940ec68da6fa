"""Data files that are corrupt, cut or mislabelled fail with an error naming the file."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest

from sysid.data import IOData
from sysid.exceptions import DataFormatError


def _data(n=50):
    rng = np.random.default_rng(0)
    return IOData(u=rng.standard_normal((n, 2)), y=rng.standard_normal((n, 2)), dt=0.01)


def test_corrupt_npz_files_are_data_format_errors(tmp_path):
    good = _data().save(tmp_path / "good.npz")
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good.read_bytes()[:200])
    empty = tmp_path / "empty.npz"
    empty.write_bytes(b"")
    renamed = tmp_path / "array.npz"
    with open(renamed, "wb") as fh:
        np.save(fh, np.zeros(3))
    for path in (truncated, empty, renamed):
        with pytest.raises(DataFormatError, match=str(path.name)):
            IOData.load(path)
    bad_dt = tmp_path / "dt.npz"
    with zipfile.ZipFile(good) as z:
        arrays = {n[:-4]: np.load(z.open(n), allow_pickle=False) for n in z.namelist()}
    arrays["dt"] = np.array([0.01, 0.02])
    np.savez(bad_dt, **arrays)
    with pytest.raises(DataFormatError, match=r"dt.npz: dt must be one number"):
        IOData.load(bad_dt)
    arrays["dt"] = np.array(0.01)
    arrays["units"] = np.array('["m", "s"]')
    np.savez(bad_dt, **arrays)
    with pytest.raises(DataFormatError, match=r"dt.npz: units must be a JSON object"):
        IOData.load(bad_dt)


def test_bad_csv_tags_name_the_file(tmp_path):
    data = _data()
    path = data.save(tmp_path / "run.csv")
    text = path.read_text()
    for old, new, match in (
        ("# dt = 0.01", "# dt = fast", r"run.csv: the '# dt' tag 'fast' is not a number"),
        ("# meta = {", "# meta = {oops", r"run.csv: the '# meta' tag is not valid JSON"),
    ):
        path.write_text(text.replace(old, new, 1))
        with pytest.raises(DataFormatError, match=match):
            IOData.load(path)


def test_a_csv_cut_at_a_row_boundary_or_with_a_repeated_column_is_refused(tmp_path):
    path = _data(50).save(tmp_path / "run.csv")
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join(lines[:-10]))
    with pytest.raises(DataFormatError, match=r"run.csv: 40 rows where the header says 50"):
        IOData.load(path)
    dup = tmp_path / "dup.csv"
    dup.write_text("time,a,a,y\n0,1,2,3\n0.1,1,2,3\n")
    with pytest.raises(DataFormatError, match=r"dup.csv: repeated column names \['a'\]"):
        IOData.load(dup, inputs=["a"], outputs=["y"])


def test_a_csv_dt_tag_that_disagrees_with_its_time_column_is_refused(tmp_path):
    path = _data().save(tmp_path / "run.csv")
    path.write_text(path.read_text().replace("# dt = 0.01", "# dt = 0.02", 1))
    with pytest.raises(DataFormatError, match=r"differs from dt = 0.02"):
        IOData.load(path)


def test_complex_data_are_refused():
    with pytest.raises(ValueError, match=r"u is complex"):
        IOData(u=np.ones((5, 1)) * (1 + 1j), y=np.ones((5, 1)), dt=0.1)


def test_predict_refuses_swapped_channels():
    from estimators.arx import ARX

    data = _data(400)
    named = data.replace(input_names=("ref1", "ref2"), output_names=("acc1", "acc2"))
    model = ARX(na=1, nb=1).fit(named)
    swapped = named.replace(u=named.u[:, ::-1], input_names=("ref2", "ref1"))
    with pytest.raises(
        ValueError, match=r"inputs \('ref2', 'ref1'\) .* fitted on \('ref1', 'ref2'\)"
    ):
        model.predict(swapped)
    model.predict(named)  # the same names: fine


def test_bad_mat_notes_and_tstart_name_the_file(tmp_path):
    import scipy.io

    path = tmp_path / "bad.mat"
    scipy.io.savemat(path, {"u": np.zeros((5, 1)), "y": np.zeros((5, 1)), "Ts": 0.1,
                            "Notes": "not json"})  # fmt: skip
    with pytest.raises(DataFormatError, match=r"bad.mat: Notes is not valid JSON"):
        IOData.load(path)
    scipy.io.savemat(path, {"u": np.zeros((5, 1)), "y": np.zeros((5, 1)), "Ts": 0.1,
                            "Tstart": [1.0, 2.0]})  # fmt: skip
    with pytest.raises(DataFormatError, match=r"bad.mat: Tstart must be one number"):
        IOData.load(path)


hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

FUZZ = settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)


@FUZZ
@given(blob=st.binary(max_size=600), suffix=st.sampled_from([".npz", ".csv", ".mat"]))
def test_any_bytes_load_or_fail_with_a_data_format_error(tmp_path, blob, suffix):
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(blob)
    try:
        IOData.load(path)
    except DataFormatError as exc:
        assert str(path) in str(exc)


SPELLINGS = ["/s^2", "/s2", "/sec/sec", "/s/s"]


@FUZZ
@given(
    # below 10 g in m/s^2: a larger PGA is refused (sysid.waves.units.MAX_PGA_G)
    body=st.lists(st.floats(-90.0, 90.0, allow_nan=False), min_size=2, max_size=30),
    prefix=st.sampled_from(["cm", "mm", "m"]),
    spelling=st.sampled_from(SPELLINGS),
)
def test_the_unit_of_a_column_label_is_read_exactly(tmp_path, body, prefix, spelling):
    from sysid import waves

    path = tmp_path / "rec.csv"
    rows = "\n".join(f"{0.01 * i:.2f},{v!r}" for i, v in enumerate(body))
    path.write_text(f"time,acc ({prefix}{spelling})\n{rows}\n")
    factor = {"cm": 0.01, "mm": 0.001, "m": 1.0}[prefix]
    np.testing.assert_allclose(waves.read(path).acc, np.array(body) * factor)
