"""Data-driven over-temperature prognoser (k11_px.thermal_gpr) on held-out runs."""
import math

import numpy as np
import pytest

from k11_px.thermal_gpr import (
    TEST_CASES,
    TRAIN_CASES,
    fit_thermal_gpr,
    generate_runs,
    predict_time_to_limit,
)

HORIZON_S = 4500.0


@pytest.fixture(scope='module')
def trained():
    # coarse: 10 s battery steps, training points every 120 s (every 480 s without event)
    train = generate_runs(TRAIN_CASES, HORIZON_S, seed=7, step_s=10.0)
    test = generate_runs(TEST_CASES, HORIZON_S, seed=8, step_s=10.0)
    model = fit_thermal_gpr(train, seed=0, n_restarts=0, every_s=120.0,
                            every_no_event_s=480.0)
    return train, test, model


def test_train_and_test_cases_are_disjoint():
    tr = {(c.wheel, c.magnitude, c.speed_m_s) for c in TRAIN_CASES}
    te = {(c.wheel, c.magnitude, c.speed_m_s) for c in TEST_CASES}
    assert not tr & te
    assert not {c.wheel for c in TRAIN_CASES} & {c.wheel for c in TEST_CASES}
    assert not {c.magnitude for c in TRAIN_CASES} & {c.magnitude for c in TEST_CASES}


def test_time_to_limit_once_half_the_heating_is_seen(trained):
    """From lambda = 0.5 of [onset + 200 s, true crossing] on, the predicted time is within
    10 % of the true time of event (the alpha = 0.1 band of the prognostic horizon):
    the rate feature carries ~3 % noise (0.8 K/ks of ~25 K/ks) and two test speeds lie
    below the training speeds, so tighter is not earned."""
    _, test, model = trained
    checked = 0
    for run in test:
        if not math.isfinite(run.t_limit_s):
            continue
        t0 = run.case.onset_s + 200.0
        for lam in (0.5, 0.7, 0.9):
            tn = t0 + lam * (run.t_limit_s - t0)
            pr = predict_time_to_limit(model, run.times_s, run.surface_meas_degc, tn)
            assert abs(pr.t_mean_s - run.t_limit_s) <= 0.10 * run.t_limit_s, (run.case, tn)
            checked += 1
    assert checked >= 9


def test_bounds_contain_the_truth_in_most_cases(trained):
    _, test, model = trained
    inside = total = 0
    for run in test:
        if not math.isfinite(run.t_limit_s):
            continue
        t0 = run.case.onset_s + 200.0
        for lam in np.arange(0.3, 0.95, 0.1):
            tn = t0 + lam * (run.t_limit_s - t0)
            pr = predict_time_to_limit(model, run.times_s, run.surface_meas_degc, tn)
            assert pr.t_early_s <= pr.t_mean_s <= pr.t_late_s
            inside += pr.t_early_s <= run.t_limit_s <= pr.t_late_s
            total += 1
    assert inside >= 0.7 * total, (inside, total)


def test_no_crossing_predicted_for_a_cool_run(trained):
    _, test, model = trained
    cool = [r for r in test if r.case.magnitude == 9.0][0]
    assert not math.isfinite(cool.t_limit_s)
    pr = predict_time_to_limit(model, cool.times_s, cool.surface_meas_degc, 800.0)
    assert not pr.crossing_predicted or pr.t_mean_s > HORIZON_S
    # the present winding estimate follows the truth within 3 K
    assert abs(pr.winding_now_degc - np.interp(800.0, cool.times_s, cool.winding_true_degc)) < 3


def test_winding_map_recovers_the_surface_balance(trained):
    _, _, model = trained
    from k11_core.rover.params import RoverParameters
    p = RoverParameters.default()
    assert model.winding_map.a_s == pytest.approx(
        p.surface_heat_capacity_j_k / p.winding_to_surface_w_k, rel=0.02)
    assert model.winding_map.b == pytest.approx(
        p.surface_to_ambient_w_k / p.winding_to_surface_w_k, rel=0.02)


def test_deterministic_with_seeds_and_nan_samples_skipped(trained):
    _, test, model = trained
    a = generate_runs(TEST_CASES[:1], 1000.0, seed=3, step_s=10.0)[0]
    b = generate_runs(TEST_CASES[:1], 1000.0, seed=3, step_s=10.0)[0]
    c = generate_runs(TEST_CASES[:1], 1000.0, seed=4, step_s=10.0)[0]
    assert np.array_equal(a.surface_meas_degc, b.surface_meas_degc)
    assert not np.array_equal(a.surface_meas_degc, c.surface_meas_degc)
    run = test[0]
    p1 = predict_time_to_limit(model, run.times_s, run.surface_meas_degc, 700.0)
    p2 = predict_time_to_limit(model, run.times_s, run.surface_meas_degc, 700.0)
    assert p1 == p2
    s = np.array(run.surface_meas_degc)
    s[60] = np.nan                         # t = 610 s, inside the 200 s window
    p3 = predict_time_to_limit(model, run.times_s, s, 700.0)
    assert math.isfinite(p3.t_mean_s) and p3.t_mean_s != p1.t_mean_s
    assert np.array_equal(p1.rul_samples_s(50, seed=2), p1.rul_samples_s(50, seed=2))


def test_bad_input(trained):
    _, test, model = trained
    run = test[0]
    with pytest.raises(ValueError, match='equal length'):
        predict_time_to_limit(model, run.times_s[:-1], run.surface_meas_degc, 700.0)
    with pytest.raises(ValueError, match='at least 3'):
        predict_time_to_limit(model, run.times_s, run.surface_meas_degc, 5.0)
    with pytest.raises(ValueError, match='band_sigma'):
        predict_time_to_limit(model, run.times_s, run.surface_meas_degc, 700.0, band_sigma=0)
