"""LSTM model files: bad weights and configurations refused, divergence caught."""

from __future__ import annotations

import pytest

from sysid.exceptions import DataFormatError


@pytest.fixture(scope="module")
def lstm_file(tmp_path_factory):
    torch = pytest.importorskip("torch")
    from estimators.lstm import LSTM
    from sysid.testing import conformance_data

    est = LSTM(epochs=2, window=40, stride=20, hidden_size=6, init_window=5, verbose=False)
    path = est.fit(conformance_data()).save(tmp_path_factory.mktemp("lstm") / "m.pt")
    return torch, LSTM, path


def _rewrite(torch, src, dst, change):
    payload = torch.load(src, weights_only=True)
    change(payload)
    torch.save(payload, dst)
    return dst


def test_lstm_files_with_bad_weights_or_configs_are_refused(lstm_file, tmp_path):
    import json as _json

    torch, LSTM, good = lstm_file
    LSTM.load(good)  # the file as saved loads

    def nan_weight(p):
        key = next(iter(p["state_dict"]))
        p["state_dict"][key] = p["state_dict"][key].clone().fill_(float("nan"))

    def flipped(p):
        key = next(iter(p["state_dict"]))
        w = p["state_dict"][key].clone()
        w.view(-1)[0] += 1e-3  # a small change: a bit flip's kind
        p["state_dict"][key] = w

    def nan_scaler(p):
        c = _json.loads(p["config"])
        c["input_scaler"]["scale"][0] = float("nan")
        p["config"] = _json.dumps(c)

    def extra_key(p):
        c = _json.loads(p["config"])
        c["surprise"] = 1
        p["config"] = _json.dumps(c)

    def wrong_type(p):
        c = _json.loads(p["config"])
        c["input_names"] = 7
        p["config"] = _json.dumps(c)

    for change, match in (
        (nan_weight, "checksum"),
        (flipped, "checksum differs from the one saved"),
        (nan_scaler, "input_scaler holds values that are not finite"),
        (extra_key, r"unexpected keys \['surprise'\]"),
        (wrong_type, "configuration is not what shaketable-sysid writes"),
    ):
        bad = _rewrite(torch, good, tmp_path / f"{change.__name__}.pt", change)
        with pytest.raises(DataFormatError, match=match):
            LSTM.load(bad)


def test_lstm_divergence_is_caught_before_the_loss_is_infinite():
    pytest.importorskip("torch")
    from estimators.lstm import LSTM, TrainingDivergedError
    from sysid.testing import conformance_data

    est = LSTM(epochs=20, lr=1e6, grad_clip=None, window=40, stride=20, hidden_size=6,
               init_window=5, verbose=False)  # fmt: skip
    with pytest.raises(TrainingDivergedError, match=r"times its first value"):
        est.fit(conformance_data())


def test_a_malformed_or_oversized_configuration_is_refused_before_any_network_exists(
    lstm_file, tmp_path
):
    """A config that is no object, or that asks for a network far larger than its weights."""
    import json
    import time

    torch, LSTM, good = lstm_file
    listed = tmp_path / "listed.pt"
    torch.save({"config": "[1, 2]", "state_dict": {}}, listed)
    with pytest.raises(DataFormatError, match="configuration is a JSON list, not an object"):
        LSTM.load(listed)
    torch.save({"config": '{"params": 5}', "state_dict": {}}, listed)
    with pytest.raises(DataFormatError, match=r"names no format \(keys \['params'\]\)"):
        LSTM.load(listed)
    payload = torch.load(good, weights_only=True)
    config = json.loads(payload["config"])
    config["params"]["hidden_size"] = 1_000_000  # 4e12 weights: terabytes, were it allocated
    payload["config"] = json.dumps(config)
    torch.save(payload, tmp_path / "huge.pt")
    start = time.perf_counter()
    with pytest.raises(DataFormatError, match=r"asks for a network of [\d,]+ weights, the file"):
        LSTM.load(tmp_path / "huge.pt")
    assert time.perf_counter() - start < 5
