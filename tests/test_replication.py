"""Drive-signal iteration: making the dual table replicate a target with an identified model."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from estimators import ARX
from sysid import registry
from sysid.experiments import DatasetConfig, identification_experiment, wave_references
from sysid.frequency import frequency_response_estimate
from sysid.replication import (
    NOISE_MARGIN_DB,
    ModelResponse,
    regularised_inverse,
    replicate,
    replication_metrics,
    replication_plot,
)

DT = 0.01


@pytest.fixture(scope="module")
def targets() -> np.ndarray:
    """El Centro's two horizontal components, 40 s: one target per table."""
    u, _ = wave_references("elcentro", DatasetConfig(mode="components", duration=40.0))
    return u


def _measured_frf(plant, snr_db=40.0):
    """The H1 estimate from two minutes of white noise over the waves' band (0.1-25 Hz)."""
    ident = identification_experiment(plant, "noise", dt=DT, duration=120.0, snr_db=snr_db,
                                      seed=1, band=(0.1, 25.0))  # fmt: skip
    return ModelResponse.from_estimate(frequency_response_estimate(ident))


def test_the_true_model_reaches_a_reachable_target_within_minus_60_db_in_three_iterations(
    targets,
):
    plant = registry.create_plant("linear")
    reachable = plant.simulate(targets, DT).y  # what the table does with some drive
    result = replicate(
        plant, reachable, DT, ModelResponse.from_plant(plant, DT), iterations=3, tolerance_db=-60
    )
    assert result.converged and result.outcome == "converged"
    assert result.iterations_to(-60.0) is not None and result.iterations_to(-60.0) <= 3
    assert np.all(result.errors_db[-1] <= -60.0)
    # each iteration lowers the error: the true inverse contracts it
    assert np.all(result.errors_db[-1] < result.errors_db[0])


@pytest.mark.parametrize(("kind", "bound"), [("linear", -30.0), ("realistic", -30.0)])
@pytest.mark.parametrize("wave", ["elcentro", "kobe", "artificial"])
def test_the_measured_frf_replicates_the_waves_after_five_iterations(kind, bound, wave):
    plant = registry.create_plant(kind)
    targets, _ = wave_references(wave, DatasetConfig(mode="components", duration=40.0))
    result = replicate(plant, targets, DT, _measured_frf(plant), iterations=5, snr_db=40.0,
                       tolerance_db=-60.0, stop_early=False)  # fmt: skip
    assert len(result.iterations) == 6
    assert np.all(result.errors_db[-1] < bound), result.summary()
    assert np.all(result.clean_errors_db[-1] < bound)
    assert np.all(result.iterations[-1].scores.correlation > 0.99)
    # the iterations improve on the model's plain inverse (iteration 0), unless that one already
    # sits at the measured noise floor (-SNR, plus the margin of a perfect drive's noise)
    first, last = np.max(result.errors_db[0]), np.max(result.errors_db[-1])
    assert last < first or first < -40.0 + NOISE_MARGIN_DB > last


def test_a_wave_the_table_cannot_run_is_refused_by_its_stroke_and_runs_high_passed():
    """Chi-Chi TCU045 (near-fault): the exact model's drive takes table 2 past its ± 0.25 m (the
    record's long-period content, which a table's displacement loop does not follow)."""
    plant = registry.create_plant("linear")
    targets, _ = wave_references("chichi", DatasetConfig(mode="components", duration=40.0))
    exact = ModelResponse.from_plant(plant, DT)
    with pytest.raises(ValueError, match=r"iteration 0: table 2 left its stroke of ± 0\.25 m"):
        replicate(plant, targets, DT, exact)
    drive = replicate(plant, targets, DT, exact, iterations=0, limits=False).iterations[0].drive
    x = plant.response(drive, DT, ("x2",), antialias=False)
    assert np.max(np.abs(x)) > 0.25  # the table's own motion on the exact drive
    # high-passed at 0.2 Hz, as a lab filters such a record, the measured FRF replicates it
    filtered, _ = wave_references("chichi", DatasetConfig(mode="components", duration=40.0,
                                                          highpass_hz=0.2))  # fmt: skip
    result = replicate(plant, filtered, DT, _measured_frf(plant), iterations=5, snr_db=40.0,
                       tolerance_db=-30.0, stop_early=False)  # fmt: skip
    assert result.outcome == "converged" and np.all(result.errors_db[-1] < -30.0)


def test_a_model_identified_from_delayed_copies_replicates_worse_than_one_from_noise(targets):
    """Travelling-wave data cannot separate the paths: along the direction it cannot tell apart
    the model's gain is spurious and large, so its regularised inverse drives the table little
    and wrongly."""
    plant = registry.create_plant("linear")
    noise = identification_experiment(plant, "noise", dt=DT, duration=60.0, snr_db=40.0, seed=1)
    copies, _ = wave_references("elcentro", DatasetConfig(mode="delayed", duration=40.0))
    travelling = plant.simulate(copies, DT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the travelling fit warns that it is not identifiable
        good = ARX(na=4, nb=4, nk=1).fit(noise)
        bad = ARX(na=4, nb=4, nk=1).fit(travelling)
    runs = {}
    for name, m in (("noise", good), ("travelling", bad)):
        model = ModelResponse.from_estimator(m, DT, name=name)
        runs[name] = replicate(plant, targets, DT, model, iterations=3, snr_db=40.0)
    best_good = np.max(runs["noise"].best.scores.rms_db)
    best_bad = np.max(runs["travelling"].best.scores.rms_db)
    assert best_good < -20.0
    assert best_bad > best_good + 20.0  # worse by more than 20 dB


def test_the_regularised_inverse_is_the_inverse_where_the_gain_is_large_and_damps_elsewhere():
    rng = np.random.default_rng(0)
    G = rng.standard_normal((50, 2, 2)) + 1j * rng.standard_normal((50, 2, 2))
    G += 3 * np.eye(2)  # well conditioned
    np.testing.assert_allclose(
        regularised_inverse(G, 1e-14), np.linalg.inv(G), rtol=1e-9, atol=1e-12
    )
    # a direction with a gain of 1e-3 of the others is barely corrected: σ/(σ² + λ) ≈ σ/λ
    weak = np.tile(np.diag([1.0, 1e-3]).astype(complex), (50, 1, 1))
    inv = regularised_inverse(weak, 1e-3)
    assert inv[0, 0, 0] == pytest.approx(1 / (1 + 1e-3))
    assert abs(inv[0, 1, 1]) == pytest.approx(1e-3 / (1e-6 + 1e-3))
    # where the model is unknown (NaN) nothing is corrected
    G[3, 0, 1] = np.nan
    assert np.all(regularised_inverse(G)[3] == 0)


def test_replication_metrics_of_a_scaled_copy_are_known():
    rng = np.random.default_rng(1)
    t = np.cumsum(rng.standard_normal((2000, 2)), axis=0) * 0.01
    t -= t.mean(axis=0)
    same = replication_metrics(t, t, DT)
    assert np.all(same.rms_db == -np.inf) and np.allclose(same.correlation, 1.0)
    assert np.allclose(same.peak_error_pct, 0.0) and np.all(same.spectrum_error_db == -np.inf)
    scaled = replication_metrics(0.9 * t, t, DT)
    np.testing.assert_allclose(scaled.rms_db, -20.0)  # an error of a tenth
    np.testing.assert_allclose(scaled.peak_error_pct, -10.0)
    np.testing.assert_allclose(scaled.spectrum_error_db, -20.0)  # spectra scale with the record


def test_a_drive_past_the_valve_or_the_stroke_is_refused_and_said(targets):
    plant = registry.create_plant("nonlinear")
    huge = 50.0 * targets  # five g and more: past the valve first, then the stroke
    model = ModelResponse.from_plant(plant, DT)
    valve = r"iteration 0: table \d saturated its servo-valve: the command passed its limit of"
    with pytest.raises(ValueError, match=valve):
        replicate(plant, huge, DT, model)
    # without the limits the valve saturates, as a real one does, and the stroke refuses
    with pytest.raises(ValueError, match=r"iteration 0: table \d (left its stroke|exceeded its)"):
        replicate(plant, huge, DT, model, limits=False)


def test_a_linear_table_runs_every_drive_only_without_its_limits(targets):
    """A model with a sixth of the table's gain asks six times the drive: 1.2 m of stroke."""
    plant = registry.create_plant("realistic")
    true = ModelResponse.from_plant(plant, DT)
    weak = dataclasses.replace(true, name="weak", G=true.G / 6.0)
    with pytest.raises(ValueError, match=r"refused the drive of iteration 0: table \d"):
        replicate(plant, targets, DT, weak, iterations=1)
    free = replicate(plant, targets, DT, weak, iterations=1, limits=False)
    assert free.outcome != "refused" and len(free.iterations) == 2
    # every drive the limited table admits is within its limits by its own signals
    result = replicate(plant, targets, DT, true, iterations=2, tolerance_db=-99.0)
    for it in result.iterations:
        peaks = np.max(np.abs(plant.response(it.drive, DT, ("x1", "x2", "cmd1", "cmd2"),
                                             antialias=False)), axis=0)  # fmt: skip
        assert np.all(peaks[:2] <= plant.table1.stroke) and np.all(peaks[2:] <= 10.0)


def test_same_seed_same_numbers_and_the_noise_is_drawn_per_iteration(targets):
    plant = registry.create_plant("linear")
    model = ModelResponse.from_plant(plant, DT)
    one = replicate(plant, targets, DT, model, iterations=2, snr_db=30.0, seed=4, tolerance_db=-99)
    two = replicate(plant, targets, DT, model, iterations=2, snr_db=30.0, seed=4, tolerance_db=-99)
    np.testing.assert_array_equal(one.errors_db, two.errors_db)
    noise = [it.measured - it.clean for it in one.iterations]
    assert not np.allclose(noise[0], noise[1])
    # against the measured outputs the error cannot go far below -SNR
    assert np.all(one.errors_db[-1] > -31.0)
    # with gain 1 each correction copies the last measurement's noise into the drive: the
    # table's own motion is off by the noise (-30 dB); a gain of 0.3 averages the draws
    assert np.all(np.abs(one.clean_errors_db[-1] + 30.0) < 1.5)
    calm = replicate(
        plant, targets, DT, model, iterations=6, gain=0.3, snr_db=30.0, tolerance_db=-99
    )
    assert np.all(calm.clean_errors_db[-1] < one.clean_errors_db[-1] - 3.0)


def test_a_non_lti_estimator_is_inverted_through_its_linearisation():
    plant = registry.create_plant("linear")
    data = identification_experiment(plant, "noise", dt=DT, duration=60.0, snr_db=40.0, seed=2)
    arx = ARX(na=4, nb=4, nk=1).fit(data)

    class Opaque(ARX):  # the same model, seen as a black box
        def __sysid_tags__(self):
            return dataclasses.replace(super().__sysid_tags__(), lti_model=False)

    opaque = Opaque(na=4, nb=4, nk=1).fit(data)
    exact = ModelResponse.from_estimator(arx, DT)
    empirical = ModelResponse.from_estimator(opaque, DT, duration=300.0)
    assert "H1 estimate" in empirical.source and "frequency response" in exact.source
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an unstable fit says so when fitted and simulated
        clean = identification_experiment(plant, "noise", dt=DT, duration=60.0, seed=2)
        unstable = Opaque(na=4, nb=4, nk=1).fit(clean)
        with pytest.raises(ValueError, match=r"not finite \(an unstable model\)"):
            ModelResponse.from_estimator(unstable, DT)
    f = np.linspace(0.5, 15.0, 30)
    err = np.abs(empirical.at(f) - exact.at(f)) / np.abs(exact.at(f)).max(axis=0)
    assert np.max(err) < 0.05


def test_bad_arguments_are_named(targets):
    plant = registry.create_plant("linear")
    model = ModelResponse.from_plant(plant, DT)
    with pytest.raises(ValueError, match="gain must lie in"):
        replicate(plant, targets, DT, model, gain=0.0)
    with pytest.raises(TypeError, match="unexpected keyword arguments \\['itertions'\\]"):
        replicate(plant, targets, DT, model, itertions=3)
    bad = targets.copy()
    bad[5, 1] = np.nan
    with pytest.raises(ValueError, match="NaN or infinite"):
        replicate(plant, bad, DT, model)
    with pytest.raises(ValueError, match="has 2 outputs; the target has 1 tables"):
        replicate(plant, targets[:, :1], DT, model)
    with pytest.raises(ValueError, match="G must be"):
        ModelResponse("m", np.arange(3.0), np.zeros((4, 2, 2)), "test")


def test_the_summary_and_the_figure_say_what_happened(targets):
    plant = registry.create_plant("linear")
    result = replicate(plant, targets, DT, ModelResponse.from_plant(plant, DT), iterations=1,
                       snr_db=40.0, tolerance_db=-99.0)  # fmt: skip
    text = result.summary()
    assert "Drive iteration with true model" in text and "not converged" in text
    assert "cross-talk on acc1" in text
    assert result.crosstalk_db.shape == (2, 2) and np.isnan(result.crosstalk_db[0, 0])
    fig = replication_plot([result])
    assert fig.axes[0].get_ylabel().startswith("replication error")


def test_the_command_identifies_iterates_and_writes_the_best_drive(tmp_path, capsys):
    from sysid.cli import main
    from sysid.data import IOData

    out = tmp_path / "drive.npz"
    args = ["replicate", "--plant", "linear", "--model", "arx", "--na", "6", "--nb", "6",
            "--nk", "1", "--iterations", "2", "--identify-duration", "60",
            "--out", str(out), "--plot", str(tmp_path / "errors.png")]  # fmt: skip
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "Drive iteration with ARX" in text and "wrote" in text
    drive = IOData.load(out)
    assert drive.u.shape == (4000, 2) and drive.input_names == ("ref1", "ref2")
    assert (tmp_path / "errors.png").stat().st_size > 0
    # El Centro cut at 20 s ends at 0.37 m/s: its own displacement runs past the stroke
    short = ["replicate", "--plant", "linear", "--model", "true", "--iterations", "0",
             "--duration", "20"]  # fmt: skip
    assert main(short) == 2
    assert "left its stroke of ± 0.25 m" in capsys.readouterr().err
    assert main([*short, "--no-limits"]) == 0
    chichi = ["replicate", "--plant", "linear", "--wave", "chichi", "--model", "true",
              "--iterations", "0"]  # fmt: skip
    assert main(chichi) == 2 and "left its stroke" in capsys.readouterr().err
    assert main([*chichi, "--highpass", "0.2"]) == 0  # filtered as a lab would: it runs
    assert main(["replicate", "--model", "nonsense"]) == 2
    assert "neither measured nor true nor a registered estimator" in capsys.readouterr().err
    assert main(["replicate", "--model", "true", "--na", "2"]) == 2


def test_a_refused_correction_is_applied_again_at_half_the_gain():
    """A table that refuses drives above a peak; a model whose gain is 25 % too high."""
    from sysid.data import IOData
    from sysid.exceptions import PlantLimitError
    from sysid.plant import Plant

    class Limited(Plant):
        input_names = ("u1", "u2")
        output_names = ("y1", "y2")
        limit = 1.8

        def simulate(self, u, dt):
            u = np.asarray(u)
            if np.max(np.abs(u)) > self.limit:
                raise PlantLimitError(f"the drive's peak {np.max(np.abs(u)):.2f} is past 1.8")
            return IOData(u=u, y=0.5 * u, dt=dt)

        def describe(self):
            return {"plant": "limited"}

    t = np.sin(np.linspace(0, 20 * np.pi, 2000))[:, None] * np.array([[1.0, 0.5]])
    freqs = np.array([0.0, 50.0])
    model = ModelResponse("high", freqs, np.tile(0.625 * np.eye(2, dtype=complex), (2, 1, 1)), "")
    result = replicate(Limited(), t, DT, model, iterations=2, tolerance_db=-99.0)
    peaks = [float(np.max(np.abs(it.drive))) for it in result.iterations]
    assert peaks[0] == pytest.approx(1.6, rel=1e-2)  # the inverse: 1/0.625 of the target
    assert peaks[1] <= 1.8 < 1.6 + 0.32  # the full correction (to 1.92) was refused
    assert len(result.iterations) == 3 and result.outcome != "refused"
    with pytest.raises(ValueError, match="refused the drive of iteration 0"):
        replicate(Limited(), 2 * t, DT, model)


def test_a_measured_response_is_corrected_only_where_its_coherence_holds(targets):
    """Noise over 0.1-25 Hz leaks a little power above 25 Hz, not enough to measure there."""
    plant = registry.create_plant("realistic")
    ident = identification_experiment(plant, "noise", dt=DT, duration=120.0, snr_db=40.0, seed=1,
                                      band=(0.1, 25.0))  # fmt: skip
    estimate = frequency_response_estimate(ident)
    model = ModelResponse.from_estimate(estimate)
    weak = np.min(estimate.multiple_coherence, axis=1) < 0.5
    assert (
        weak[estimate.freqs > 30.0].all()
        and not weak[(estimate.freqs > 1.0) & (estimate.freqs < 20.0)].any()
    )
    assert np.isnan(model.G[weak]).all() and "multiple coherence is at least 0.5" in model.source
    # on the fine grid of the iteration, a frequency next to an unknown one is unknown too
    grid = np.fft.rfftfreq(8000, DT)
    edge = estimate.freqs[np.flatnonzero(~weak)[-1]]
    assert np.isnan(model.at(grid)[grid > edge]).all()
    careless = ModelResponse.from_estimate(estimate, min_coherence=0.0)
    runs = [replicate(plant, targets, DT, m, iterations=5, snr_db=40.0, tolerance_db=-99.0,
                      stop_early=False) for m in (model, careless)]  # fmt: skip
    kept, grown = (np.max(r.errors_db[-1]) for r in runs)
    assert kept < -35.0 and grown > kept + 6.0  # corrected from noise, the error grows there


def test_an_identified_model_is_inverted_only_where_its_training_data_excited_the_table(targets):
    """ARX from white noise over 0.1-25 Hz extrapolates above 25 Hz: corrected there, it walks
    the table past its limits; corrected where it was trained, the error falls every time."""
    plant = registry.create_plant("realistic")
    ident = identification_experiment(plant, "noise", dt=DT, duration=60.0, snr_db=40.0, seed=0,
                                      band=(0.1, 25.0))  # fmt: skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        arx = registry.create("arx").fit(ident)
    rms = float(np.sqrt(np.mean(targets**2)))
    model = ModelResponse.from_estimator(arx, DT, amplitude=rms, trained_on=ident)
    unknown = np.isnan(model.G[:, 0, 0])
    assert (
        unknown[model.freqs > 27.0].all()
        and not unknown[(model.freqs > 0.2) & (model.freqs < 24.0)].any()
    )
    assert "where its training inputs held at least 0.001 of their peak power" in model.source
    kept = replicate(plant, targets, DT, model, iterations=5, snr_db=40.0, seed=1,
                     tolerance_db=-99.0, stop_early=False)  # fmt: skip
    worst = np.max(kept.errors_db, axis=1)
    assert kept.outcome != "refused" and np.all(np.diff(worst) < 0) and worst[-1] < -24.0
    everywhere = ModelResponse.from_estimator(arx, DT, amplitude=rms)
    blind = replicate(plant, targets, DT, everywhere, iterations=5, snr_db=40.0, seed=1,
                      tolerance_db=-99.0, stop_early=False)  # fmt: skip
    assert blind.outcome == "refused" or np.max(blind.errors_db[-1]) > worst[-1] + 10.0
