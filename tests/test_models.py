"""Fitted models as values: one model per linear estimator, predicting as the estimator does.

Every linear estimator's ``model_`` (:mod:`sysid.models`) predicts exactly what the
estimator predicts, is saved and loaded bit for bit, exports its plant and noise model
as python-control systems of one kind, and the array interface reads the same past of
the outputs as an :class:`~sysid.data.IOData`.
"""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import sklearn.exceptions
from sklearn.metrics import r2_score
from sklearn.model_selection import TimeSeriesSplit, cross_val_score

from estimators import ARMAX, ARX, BJ, IV, N4SID, OE, RLS, SSEST, KalmanTracker
from plants import coupled_pair
from sysid import IOData, registry
from sysid.exceptions import InitialConditionWarning
from sysid.models import ControlSystems, LinearModel, PolynomialModel, StateSpaceModel, load
from tests.conftest import white_inputs

LINEAR = [
    ARX(2, 2, 1),
    IV(2, 2, 1),
    RLS(2, 2, 1),
    KalmanTracker(2, 2, 1),
    OE(2, 2, 1),
    ARMAX(2, 2, 1, 1),
    BJ(2, 1, 1, 2, 1),
    N4SID(order=4, horizon=8),
    SSEST(order=4, horizon=8),
]


@pytest.fixture(scope="module")
def records() -> tuple[IOData, IOData]:
    system = coupled_pair()
    data = system.simulate(white_inputs(1600, 3), noise_std=0.02, seed=4)
    return data.split(0.5)


@pytest.fixture(scope="module")
def fitted(records: tuple[IOData, IOData]) -> dict[str, object]:
    train, _ = records
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return {repr(e): type(e)(**e.get_params()).fit(train) for e in LINEAR}


@pytest.mark.parametrize("est", LINEAR, ids=repr)
def test_the_model_predicts_what_the_estimator_predicts(est, fitted, records):
    _, test = records
    fit = fitted[repr(est)]
    model = fit.model_
    assert isinstance(model, (PolynomialModel, StateSpaceModel))
    assert model.n_initial == fit.n_initial_
    for horizon in (None, 1, 5):
        np.testing.assert_array_equal(model.predict(test, horizon), fit.predict(test, horizon))
    np.testing.assert_array_equal(model.poles(), fit.poles_)


@pytest.mark.parametrize("est", LINEAR, ids=repr)
def test_a_saved_model_loads_equal_and_predicts_bit_identically(est, fitted, records, tmp_path):
    _, test = records
    model = fitted[repr(est)].model_
    path = model.save(tmp_path / "model.npz")
    back = load(path)
    assert type(back) is type(model) and back == model
    for horizon in (None, 1, 3):
        assert np.array_equal(back.predict(test, horizon), model.predict(test, horizon))
    f = np.array([0.5, 3.0, 12.0])
    assert np.array_equal(back.frequency_response(f), model.frequency_response(f))


@pytest.mark.parametrize("est", LINEAR, ids=repr)
def test_to_control_gives_plant_and_noise_model_of_one_kind(est, fitted):
    fit = fitted[repr(est)]
    systems = fit.to_control()
    assert isinstance(systems, ControlSystems)
    plant, noise, cov = systems
    assert type(plant) is type(noise) is control.StateSpace
    assert plant.dt == noise.dt == fit.dt_
    assert plant.ninputs == 2 and noise.ninputs == 2 and noise.noutputs == plant.noutputs == 2
    np.testing.assert_array_equal(noise.D, np.eye(2))  # H is monic
    assert cov.shape == (2, 2) and np.all(np.diag(cov) > 0)
    f = np.array([0.7, 4.0, 9.0])
    G = np.moveaxis(plant.frequency_response(2 * np.pi * f).complex, -1, 0)
    np.testing.assert_allclose(G, fit.frequency_response(f), rtol=1e-8, atol=1e-12)
    H = np.moveaxis(noise.frequency_response(2 * np.pi * f).complex, -1, 0)
    np.testing.assert_allclose(H, fit.model_.noise_frequency_response(f), rtol=1e-8, atol=1e-12)


def test_a_model_is_immutable_and_compared_by_value(fitted):
    model = fitted[repr(LINEAR[0])].model_
    with pytest.raises(AttributeError):
        model.dt = 0.02
    with pytest.raises(ValueError):
        model.A[0][0][0] = 2.0  # read-only arrays
    assert model == load_copy(model)
    assert model != model.__class__(**{**vars_of(model), "dt": 0.02})


def load_copy(model: LinearModel) -> LinearModel:
    import dataclasses

    return dataclasses.replace(model)


def vars_of(model: LinearModel) -> dict[str, object]:
    import dataclasses

    return {f.name: getattr(model, f.name) for f in dataclasses.fields(model)}


def test_the_step_response_settles_at_the_dc_gain_and_zeros_are_the_plants():
    # y(t) - 0.5 y(t-1) = u(t-1) - 0.8 u(t-2): a zero at 0.8, a pole at 0.5, DC gain 0.4
    m = PolynomialModel(A=[[[1.0, -0.5]]], B=[[[0.0, 1.0, -0.8]]], dt=0.01, n_initial=2)
    step = m.step(200)
    assert step.shape == (200, 1, 1)
    np.testing.assert_allclose(step[-1, 0, 0], 0.2 / 0.5, rtol=1e-12)
    np.testing.assert_allclose(m.frequency_response([0.0])[0, 0, 0].real, 0.4, rtol=1e-12)
    poles = m.poles()  # the observer form's realisation of the delay adds a pole at 0
    np.testing.assert_allclose(poles[np.abs(poles) > 1e-9].real, [0.5], atol=1e-12)
    np.testing.assert_allclose(m.zeros().real, [0.8], atol=1e-12)
    assert m.delays == ((1,),) and m.structure == "ARX"


def test_simulate_states_its_initial_condition():
    m = StateSpaceModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], K=[[0.2]], dt=0.01)
    u = np.ones((4, 1))
    with pytest.warns(InitialConditionWarning, match="from rest"):
        quiet = m.simulate(u)
    np.testing.assert_array_equal(quiet, m.simulate(u, initial="zero"))
    np.testing.assert_allclose(m.simulate(u, initial=[2.0]).ravel(), [2.0, 2.0, 2.0, 2.0])
    with pytest.raises(ValueError, match="1 entries"):
        m.simulate(u, initial=[1.0, 2.0])


def test_a_model_file_that_is_not_one_is_refused(tmp_path):
    bad = tmp_path / "bad.npz"
    np.savez(bad, x=np.zeros(3))
    with pytest.raises(ValueError, match="not a model file"):
        load(bad)
    with pytest.raises(ValueError, match=r"\.npz"):
        StateSpaceModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], K=[[0.0]], dt=1).save(
            tmp_path / "m.txt"
        )


def test_an_unfitted_model_raises_scikit_learns_not_fitted_error():
    for est in LINEAR:
        with pytest.raises(sklearn.exceptions.NotFittedError):
            est.predict(np.zeros((50, 2)))
        with pytest.raises(sklearn.exceptions.NotFittedError):
            _ = type(est)().model_


# ------------------------------------------------------------------ the array interface
@pytest.mark.slow
@pytest.mark.parametrize("est", [ARX(4, 4, 1), OE(2, 2, 1), N4SID(), SSEST()], ids=repr)
def test_r2_through_arrays_is_r2_through_iodata(est, elcentro):
    train, test = elcentro
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        by_data = type(est)(**est.get_params()).fit(train)
        by_arrays = type(est)(**est.get_params()).fit(train.u, train.y)
    r2_data = r2_score(test.y, by_data.predict(test))
    r2_arrays = r2_score(test.y, by_arrays.predict(np.column_stack([test.u, test.y])))
    assert r2_data > 0.99
    assert abs(r2_arrays - r2_data) < 1e-9


def test_the_readme_cross_validation_gives_every_fold_above_0_9(elcentro):
    train, test = elcentro
    u, y = np.vstack([train.u, test.u]), np.vstack([train.y, test.y])
    scores = cross_val_score(ARX(), np.column_stack([u, y]), y, cv=TimeSeriesSplit(3),
                             scoring="r2")  # fmt: skip
    assert np.all(scores > 0.9), scores


def test_inputs_alone_simulate_from_rest_and_say_so(elcentro):
    train, test = elcentro
    model = ARX(4, 4, 1).fit(train.u, train.y)
    with pytest.warns(InitialConditionWarning, match="from rest"):
        alone = model.predict(test.u)
    from_rest = model.predict(test.replace(y=np.zeros_like(test.y), dt=1.0))
    np.testing.assert_array_equal(alone, from_rest)
    with pytest.raises(TypeError, match="record"):
        model.predict(test.u, horizon=1)
    with pytest.raises(ValueError, match="columns"):
        model.predict(np.zeros((100, 3)))


@pytest.fixture(scope="module")
def elcentro() -> tuple[IOData, IOData]:
    from plants import paper_datasets

    return paper_datasets()["elcentro"]


def test_the_plots_take_models_as_they_take_estimators(fitted, records):
    from sysid import plot

    _, test = records
    fit = fitted[repr(LINEAR[5])]  # ARMAX: a polynomial model with a noise model
    model = fit.model_
    by_model = plot.compare_response(test, model)
    by_estimator = plot.compare_response(test, fit)
    (yhat_m, fit_m), (yhat_e, fit_e) = (
        next(iter(by_model.values())),
        next(iter(by_estimator.values())),
    )
    np.testing.assert_array_equal(yhat_m, yhat_e)
    np.testing.assert_array_equal(fit_m, fit_e)
    t_m, step_m = plot.step_response(model, duration=1.0)
    assert t_m.size == step_m.shape[0]
    _, step_e = plot.step_response(fit, duration=1.0)
    np.testing.assert_array_equal(step_m, step_e)
    np.testing.assert_array_equal(plot.transmission_zeros(model), plot.transmission_zeros(fit))
    np.testing.assert_array_equal(model.zeros(), plot.transmission_zeros(fit))
    assert plot.resid_response(model, test)["bound"] == plot.resid_response(fit, test)["bound"]
    for figure in (plot.pzmap(model, fit), plot.bode(model), plot.step(model)):
        assert figure.axes


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.slow) if n.startswith("lstm") else n
     for n in registry.available()],
)  # fmt: skip
def test_every_estimator_sets_model_and_predicts_through_it(name, records):
    train, test = records
    cls = registry.get(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        est = cls(**cls._conformance_params()[0]).fit(train)
        model = est.model_
        assert model.n_initial == est.n_initial_
        for horizon in (None, 1):
            np.testing.assert_array_equal(model.predict(test, horizon), est.predict(test, horizon))
    assert isinstance(model, LinearModel) == est.__sysid_tags__().linear


def test_a_record_is_its_outputs_to_round_off_and_transformed_outputs_are_refused(elcentro):
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    train, test = elcentro
    record = np.column_stack([train.u, train.y])
    as_float32 = ARX(4, 4, 1).fit(record.astype(np.float32), train.y)
    assert as_float32.n_inputs_ == train.n_inputs  # the record, not 4 inputs
    with pytest.raises(ValueError, match="outputs y transformed"):
        make_pipeline(StandardScaler(), ARX(4, 4, 1)).fit(record, train.y)
    model = ARX(4, 4, 1).fit(train.u, train.y)
    with pytest.raises(ValueError, match="not the outputs y"):
        model.score(np.column_stack([test.u, 2 * test.y]), test.y)


def test_a_one_dimensional_y_is_predicted_one_dimensional():
    rng = np.random.default_rng(3)
    u = rng.standard_normal((300, 2))
    y = np.convolve(u[:, 0], [0.0, 1.0, 0.5])[:300] + 0.01 * rng.standard_normal(300)
    model = ARX(2, 2, 1).fit(u, y)
    assert model.predict(np.column_stack([u, y])).shape == (300,)
    assert model.predict(IOData(u=u, y=y[:, None], dt=1.0)).shape == (300, 1)


def test_a_model_without_a_window_gets_the_one_its_structure_needs():
    ss = StateSpaceModel(A=np.diag([0.5, 0.2]), B=np.ones((2, 1)), C=np.ones((1, 2)),
                         D=[[0.0]], K=np.zeros((2, 1)), dt=0.01)  # fmt: skip
    assert ss.n_initial == 10
    arx = PolynomialModel(A=[[[1.0, -0.5, 0.1]]], B=[[[0.0, 1.0]]], dt=0.01)
    assert arx.n_initial == 2
    oe = PolynomialModel(A=[[[1.0]]], B=[[[0.0, 1.0]]], F=[[[1.0, -0.9]]], dt=0.01)
    assert oe.n_initial == 10
    with pytest.raises(ValueError, match="n_initial"):
        ss.replace(n_initial=-3)


def test_a_changed_record_is_refused_and_a_short_chunk_of_inputs_is_not(elcentro):
    train, _ = elcentro
    u, y = train.u, train.y
    for changed, why in (
        (np.round(y, 3), "rounded"),
        (y[:, ::-1], "another order"),
    ):
        with pytest.raises(ValueError, match=why):
            ARX(4, 4, 1).fit(np.column_stack([u, changed]), y)
    rls = RLS(1, 1, 1).partial_fit(u[:2, :1].repeat(2, axis=1) * [1.0, 2.0], y[:2, :1])
    assert rls.n_inputs_ == 2  # two rows always fit a line: no verdict from them


def test_a_later_fit_on_iodata_predicts_two_dimensional():
    rng = np.random.default_rng(5)
    u = rng.standard_normal((300, 2))
    y = np.convolve(u[:, 0], [0.0, 1.0])[:300]
    model = ARX(1, 1, 1).fit(u, y).fit(IOData(u=u, y=y[:, None], dt=1.0))
    assert model.predict(np.column_stack([u, y])).shape == (300, 1)


def test_replace_derives_a_derived_window_again_and_a_pem_realisation_is_read_only(fitted):
    small = StateSpaceModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], K=[[0.0]], dt=0.01)
    big = small.replace(A=np.eye(30) * 0.5, B=np.ones((30, 1)), C=np.ones((1, 30)),
                        K=np.zeros((30, 1)))  # fmt: skip
    assert small.n_initial == 10 and big.n_initial == 60
    armax = fitted[repr(LINEAR[5])]
    with pytest.raises(ValueError):
        armax.A_[0, 0] = 1.0  # the realisation of its polynomials
