"""The tidy results on the report's scale: round-off is exact, divergence off scale, anywhere."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sysid.report.conditions import EXACT_DB
from sysid.report.scale import canonical
from sysid.report.tables import formatted


def _scored(rel: float, level: float = -11.0) -> pd.DataFrame:
    """The six metrics of one simulated output whose relative error is ``rel`` dB."""
    metrics = {
        "rmse_db": rel, "rmse_db_abs": rel + level, "rmse": 10 ** ((rel + level) / 20),
        "correlation": 1 - 10 ** (rel / 10) / 2, "spectral_correlation": 0.999,
        "fit_percent": 100 * (1 - 10 ** (rel / 20)),
    }  # fmt: skip
    return pd.DataFrame(
        [{"config_hash": "a", "test": "t", "wave": "w", "table": "acc1", "mode": "simulation",
          "split": "test", "target": "clean", "metric": m, "value": v, "note": ""}
         for m, v in metrics.items()]
    )  # fmt: skip


def _values(df: pd.DataFrame) -> dict[str, float]:
    return dict(zip(df["metric"], df["value"], strict=True))


def test_two_round_off_errors_become_the_same_exact_score():
    """-197 and -205 dB (one fit on two BLAS kernels) write the same numbers."""
    a, b = _values(canonical(_scored(-197.0))), _values(canonical(_scored(-205.5)))
    assert a == b
    assert a["rmse_db"] == EXACT_DB and a["rmse_db_abs"] == pytest.approx(EXACT_DB - 11.0)
    assert a["rmse"] == pytest.approx(10 ** ((EXACT_DB - 11.0) / 20))
    assert a["correlation"] == 1.0 and a["fit_percent"] == 100.0


def test_an_off_scale_score_keeps_no_machine_dependent_number():
    v = _values(canonical(_scored(1933.1)))
    assert v["rmse_db"] == v["rmse_db_abs"] == v["rmse"] == np.inf
    assert np.isnan(v["correlation"]) and v["fit_percent"] == -np.inf


def test_a_score_on_the_scale_is_kept_as_computed():
    raw = _scored(-31.6443)
    assert _values(canonical(raw)) == _values(raw)
    both = pd.concat([_scored(-31.6), _scored(-300.0).assign(table="acc2")], ignore_index=True)
    out = canonical(both)
    assert (
        out[out["table"] == "acc1"]["value"].tolist()
        == both[both["table"] == "acc1"]["value"].tolist()
    )  # each output is judged by its own relative error


def test_an_absolute_error_beside_an_exact_relative_one_prints_exact():
    table = pd.DataFrame({"sim RMSE dB rel": [-250.0, -31.6], "sim RMSE dB abs": [-261.0, -42.6]})
    assert formatted(table)["sim RMSE dB abs"].tolist() == ["exact", "-42.6"]


def test_the_tidy_key_follows_what_the_file_holds_not_the_round_off():
    from sysid.report.write import tidy_key

    df = canonical(pd.concat([_scored(-31.6443), _scored(-42.1).assign(wave="v")]))
    jitter = df.assign(value=df["value"] * (1 + 1e-13))
    assert tidy_key(df) == tidy_key(jitter)
    assert tidy_key(df) != tidy_key(df.assign(value=df["value"] + 0.01))
    assert tidy_key(df) == tidy_key(df.assign(fit_seconds=1.0))  # timings are not in the file


def test_the_tidy_file_is_written_once_for_the_same_results(tmp_path):
    import gzip

    from sysid._atomic import staged
    from sysid.report import write

    df = canonical(_scored(-31.6))

    def tidy(frame):
        with staged(tmp_path) as stage:
            return write._write_tidy(tmp_path / "r.csv.gz", frame, stage)

    path = tidy(df)
    first = path.stat().st_mtime_ns, path.read_bytes()
    tidy(df.assign(fit_seconds=2.0))
    assert (path.stat().st_mtime_ns, path.read_bytes()) == first  # same content: not rewritten
    tidy(df.assign(value=df["value"] - 1.0))
    assert path.read_bytes() != first[1]
    assert pd.read_csv(gzip.open(path))["value"].iloc[0] == pytest.approx(-32.6)


def test_the_page_lists_each_kind_of_warning_without_the_machines_digits():
    from sysid.report.text import warning_kinds

    raised = [
        "UnstableModelWarning: N4SID: largest pole |z| = 1.007: grows",
        "UnstableModelWarning: N4SID: largest pole |z| = 1.0071: grows",
        "RankDeficientWarning: rank 27 of 32 columns; dependent: ['-acc1(k-6)', 'ref2(k-1)']",
        "ConvergenceWarning: BJ, output 'acc1': stopped",
    ]
    assert warning_kinds(raised) == [
        ("ConvergenceWarning: BJ, output 'acc1': stopped", 1),
        ("RankDeficientWarning: rank # of # columns; dependent: [...]", 1),
        ("UnstableModelWarning: N4SID: largest pole |z| = #: grows", 2),
    ]
