"""The plots as an API (sysid.plot): what they compute is right, what they draw says it."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators.arx import ARX
from plants.synthetic import coupled_pair
from sysid import metrics, plot


@pytest.fixture(scope="module")
def system():
    plant = coupled_pair()
    rng = np.random.default_rng(11)
    fit = plant.simulate(rng.standard_normal((3000, 2)), noise_std=0.05, seed=1)
    test = plant.simulate(rng.standard_normal((1500, 2)), noise_std=0.05, seed=2)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        good = ARX(na=2, nb=2, nk=1).fit(fit)
        poor = ARX(na=1, nb=1, nk=1).fit(fit)
    return plant, fit, test, good, poor


def _labels(fig):
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()] + [
        t.get_text() for ax in fig.axes if ax.get_legend() for t in ax.get_legend().get_texts()
    ]


def test_compare_puts_the_fit_in_the_legend_and_zooms(system):
    _, _, test, good, poor = system
    response = plot.compare_response(test, good, poor)
    yhat, fit = response[repr(good)]
    k0 = good.n_initial_
    np.testing.assert_allclose(fit, metrics.fit_percent(test.y[k0:], yhat[k0:]))
    assert fit.min() > response[repr(poor)][1].max()  # the true order fits better
    fig = plot.compare(test, good, poor, names=["ARX(2,2)", "ARX(1,1)"], window=(2.0, 4.0))
    labels = _labels(fig)
    assert f"ARX(2,2): fit {fit[0]:.1f} %" in labels
    xdata = fig.axes[0].lines[0].get_xdata()
    assert xdata.min() >= 2.0 and xdata.max() <= 4.0
    with pytest.raises(ValueError, match="holds no samples"):
        plot.compare(test, good, window=(1e6, 2e6))


def test_resid_is_white_for_the_true_order_and_not_for_a_wrong_one(system):
    _, _, test, good, poor = system
    r = plot.resid_response(good, test, max_lag=20)
    bound = float(r["bound"])
    np.testing.assert_allclose(r["auto"][0], 1.0)
    outside = np.mean(np.abs(r["auto"][1:]) > bound)
    assert outside < 0.1
    assert np.mean(np.abs(r["cross"]) > bound) < 0.1
    bad = plot.resid_response(poor, test, max_lag=20)
    assert np.abs(bad["auto"][1]).max() > 3 * bound or np.abs(bad["cross"]).max() > 3 * bound
    fig = plot.resid(good, test, max_lag=20)
    assert len(fig.axes) == 2 * 3


def test_step_is_the_running_sum_of_the_impulse_and_ends_at_the_dc_gain(system):
    _, _, _, good, _ = system
    t, S = plot.step_response(good, duration=10.0)
    _, H = plot.impulse_response(good, duration=10.0)
    np.testing.assert_allclose(np.cumsum(H, axis=0) * good.dt_, S, atol=1e-12)
    dc = good.frequency_response([0.0])[0].real
    np.testing.assert_allclose(S[-1], dc, rtol=1e-6)
    assert t[0] == 0.0 and t[1] == pytest.approx(good.dt_)


def test_bode_draws_every_path_with_the_covariance_band(system):
    plant, fit, _, good, _ = system
    freqs = np.linspace(0.5, 40, 60)
    lo, hi = good.frequency_response_band(freqs, level=0.95)
    true = np.abs(plant.true_frequency_response(freqs, plant.dt))
    # the band is from the data's noise: it holds the true response at nearly every frequency
    assert np.mean((true >= lo) & (true <= hi)) > 0.85
    assert np.all(hi >= lo)
    fig = plot.bode(good, names=["ARX"], freqs_hz=freqs, data=fit,
                    true=plant.true_frequency_response(freqs, plant.dt))  # fmt: skip
    assert len(fig.axes) == 2 * 2 * 2
    labels = _labels(fig)
    assert "ARX: 95% band (parameter covariance)" in labels
    assert "measured (H1) with its 95 % band" in labels


def test_pzmap_counts_the_poles(system):
    _, _, _, good, _ = system
    fig = plot.pzmap(good, names=["ARX"])
    n, m = len(good.poles_), len(plot.transmission_zeros(good))
    assert _labels(fig) == [f"ARX: {n} poles, 0 outside; {m} zeros, 0 outside"]


@pytest.mark.parametrize("suffix, magic", [(".png", b"\x89PNG"), (".svg", b"<?xml"),
                                           (".pdf", b"%PDF")])  # fmt: skip
def test_save_writes_png_svg_and_pdf(system, tmp_path, suffix, magic):
    _, _, _, good, _ = system
    path = plot.save(plot.step(good), tmp_path / f"step{suffix}")
    assert path.read_bytes().startswith(magic)


def test_save_refuses_other_formats(system, tmp_path):
    _, _, _, good, _ = system
    with pytest.raises(ValueError, match=r"must end in one of \['.png', '.svg', '.pdf'\]"):
        plot.save(plot.pzmap(good), tmp_path / "x.jpg")
    assert not list(tmp_path.iterdir())


def test_pzmap_draws_the_zeros_of_a_model_that_recovers_a_known_one():
    """y = q⁻¹(1 - 0.5 q⁻¹)/(1 - 0.9 q⁻¹) u, noise-free: ARX finds the zero at 0.5 exactly."""
    from sysid import IOData, lti

    rng = np.random.default_rng(3)
    u = rng.standard_normal((2000, 1))
    A = np.array([[[1.0]], [[-0.9]]])
    B = np.array([[[0.0]], [[1.0]], [[-0.5]]])
    y = lti.simulate(A, B, u)
    model = ARX(na=1, nb=2, nk=1).fit(IOData(u=u, y=y, dt=0.01))
    zeros = plot.transmission_zeros(model)
    assert zeros is not None and len(zeros) == 1
    assert zeros[0] == pytest.approx(0.5, abs=1e-9)
    fig = plot.pzmap(model, names=["ARX"])
    n = len(model.poles_)  # the realisation's pole at z = 0 (the input delay) among them
    assert _labels(fig) == [f"ARX: {n} poles, 0 outside; 1 zeros, 0 outside"]


def test_bode_unwraps_the_phase_as_matlab_does():
    """A pure delay of 5 samples: its phase falls linearly past -180 degrees, no jump back."""
    f = np.linspace(1.0, 40.0, 200)
    G = np.exp(-2j * np.pi * f * 5 * 0.01)
    phase = plot._phase_deg(G)
    np.testing.assert_allclose(phase, -360.0 * f * 5 * 0.01, atol=1e-9)
    # drawn: the model's line, the measured dots and the axis all follow the unwrapped phase
    G3, R = G[:, None, None], np.full((len(f), 1, 1), 0.01)
    fig = plot.bode_plot(f, {"delay": G3}, measured=(f, G3, R))
    ph = fig.axes[1]
    lines = [ln.get_ydata() for ln in ph.get_lines() if len(ln.get_ydata()) == len(f)]
    assert len(lines) == 2 and all(np.allclose(y, phase) for y in lines)  # line and dots
    low, high = ph.get_ylim()
    assert low <= phase.min() < -700.0 and high >= phase.max()  # the whole lag is on the panel
    assert all(t % 45 == 0 for t in ph.get_yticks())


def test_resid_names_the_model_with_its_orders_and_states_the_test(system):
    _, _, test, good, _ = system
    title = plot.resid(good, test, max_lag=20)._suptitle.get_text()
    assert "ARX(" in title and "at 99 %" in title and "inside the band" in title
    assert "white and uncorrelated inside the bands" not in title  # a test, not a verdict


def test_the_report_palette_is_readable_on_white():
    """Every estimator colour holds a WCAG contrast of at least 3:1 against white."""
    from matplotlib.colors import to_rgb

    from sysid.report.figures import PALETTE, color_of

    def luminance(color: str) -> float:
        c = np.array(to_rgb(color))
        c = np.where(c <= 0.03928, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
        return float(0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2])

    assert len(set(PALETTE)) == 10 and color_of(9) == PALETTE[9] and color_of(10) == PALETTE[0]
    assert min(1.05 / (luminance(c) + 0.05) for c in PALETTE) >= 3.0


def test_a_transfer_matrix_of_deficient_rank_has_no_zeros_to_draw():
    """Two outputs that are the same path of one input: the pencil is singular, no zeros."""
    from sysid import IOData, lti

    rng = np.random.default_rng(5)
    u = rng.standard_normal((1500, 2))
    A = np.array([np.eye(2), -0.5 * np.eye(2)])
    B = np.zeros((2, 2, 2))
    B[1] = [[1.0, 0.0], [1.0, 0.0]]  # both outputs from input 1 alone
    y = lti.simulate(A, B, u)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = ARX(na=1, nb=1, nk=1).fit(IOData(u=u, y=y, dt=0.01))
    assert plot.transmission_zeros(model) is None
