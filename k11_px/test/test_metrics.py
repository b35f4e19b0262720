"""Prognostics metrics (k11_px.metrics): hand examples and progpy on the same arrays."""
import math

import numpy as np
import pytest
from progpy.metrics import alpha_lambda as pp_alpha_lambda
from progpy.metrics import cumulative_relative_accuracy as pp_cra
from progpy.metrics import prognostic_horizon as pp_ph
from progpy.predictors import ToEPredictionProfile
from progpy.uncertain_data import ScalarData, UnweightedSamples

from k11_px import metrics as M

# EOL 100 s, predictions every 10 s from t_P = 0: true RUL 100, 90, ..., 10
T = np.arange(0.0, 100.0, 10.0)
R_TRUE = 100.0 - T
# errors chosen by hand: 30 %, 15 %, then 4 %, 3 %, ... inside 5 % from t = 20 on
R_PRED = R_TRUE * np.array([1.30, 0.85, 1.04, 0.97, 1.03, 1.02, 0.98, 1.01, 1.0, 1.0])


def test_alpha_lambda_hand_example():
    p = M.profile(T, R_PRED, 100.0)
    al = M.alpha_lambda(p, 0.05, 0.1)
    assert al.times_s[0] == 10.0                 # lambda 0.1 -> t = 10 s
    assert list(al.in_bounds) == [False] + [True] * 8
    assert not al.met
    assert M.alpha_lambda(p, 0.05, 0.2).met      # from t = 20 s on
    assert M.alpha_lambda(p, 0.2, 0.1).met       # 15 % is inside 20 %


def test_relative_accuracy_and_cra_hand_example():
    p = M.profile(T, R_PRED, 100.0)
    ra = M.relative_accuracy(p)
    assert ra[0] == pytest.approx(0.70) and ra[1] == pytest.approx(0.85)
    assert ra[2] == pytest.approx(0.96)
    assert M.cumulative_relative_accuracy(p, 0.0) == pytest.approx(np.mean(ra))
    assert M.cumulative_relative_accuracy(p, 0.1) == pytest.approx(np.mean(ra[1:]))


def test_prognostic_horizon_first_and_stay():
    # in the 10 %-of-EOL band (+-10 s): t=0 err 30 no, t=10 err 13.5 no, t=20 err 3.2 yes
    p = M.profile(T, R_PRED, 100.0)
    assert M.prognostic_horizon(p, 0.1) == pytest.approx(80.0)
    # one that leaves the band after first entering: 'first' and 'stay' differ
    r = R_TRUE + np.array([20, 5, 30, 2, 1, 0, 0, 0, 0, 0.0])
    q = M.profile(T, r, 100.0)
    assert M.prognostic_horizon(q, 0.1, mode='first') == pytest.approx(90.0)
    assert M.prognostic_horizon(q, 0.1, mode='stay') == pytest.approx(70.0)
    assert math.isnan(M.prognostic_horizon(M.profile(T, R_TRUE + 50, 100.0), 0.1))


def test_convergence_hand_example():
    # M = 1 on [0, 10], 0 after: centroid (5, 0.5)
    c = M.convergence([0.0, 10.0, 20.0], [1.0, 0.0, 0.0])
    assert c == pytest.approx(math.hypot(5.0, 0.5))
    # a curve that falls sooner converges better (smaller distance)
    t = np.linspace(0, 100, 11)
    assert M.convergence(t, np.exp(-t / 10)) < M.convergence(t, np.exp(-t / 50))


def _profile_pp(times, rul_rows):
    prof = ToEPredictionProfile()
    for t, row in zip(times, rul_rows):
        if np.ndim(row) == 0:
            prof.add_prediction(t, ScalarData({'e': t + float(row)}))
        else:
            prof.add_prediction(t, UnweightedSamples([{'e': t + float(v)} for v in row]))
    return prof


def test_against_progpy_on_the_same_arrays():
    rng = np.random.default_rng(11)
    eol = 1000.0
    t = np.sort(rng.uniform(0, 950, 25))
    t[0] = 0.0
    rul = (eol - t) * (1 + rng.normal(0, 0.08, t.size))
    smp = (eol - t)[:, None] * (1 + rng.normal(0, 0.06, (t.size, 300))) + 0.3
    pp_point = _profile_pp(t, rul)
    pp_smp = _profile_pp(t, smp)
    ours_point = M.profile(t, rul, eol)
    ours_smp = M.profile(t, smp.mean(axis=1), eol, rul_samples_s=smp)
    for alpha in (0.05, 0.2):
        for lam in (0.1, 0.3, 0.6):
            t_lam = lam * eol
            for ours, pp in ((ours_point, pp_point), (ours_smp, pp_smp)):
                for beta in (0.5, 0.8):
                    expect = pp_alpha_lambda(pp, {'e': eol}, t_lam, alpha, beta)['e']
                    assert M.alpha_lambda_at(ours, alpha, t_lam, beta) == bool(expect)
                    # the series form agrees at that prediction
                    al = M.alpha_lambda(ours, alpha, lam, beta)
                    assert bool(al.in_bounds[0]) == bool(expect)
    # CRA: progpy's is of the time of event
    assert M.cumulative_relative_accuracy(ours_point, reference='toe') == pytest.approx(
        pp_cra(pp_point, {'e': eol})['e'], rel=1e-12)
    # per-point RA on RUL: progpy's RA with the true RUL as ground truth
    ra = M.relative_accuracy(ours_point)
    for k in (0, 7, 24):
        assert ra[k] == pytest.approx(
            ScalarData({'e': rul[k]}).relative_accuracy({'e': eol - t[k]})['e'])
    # prognostic horizon with the alpha * (EOL - t_P) band as progpy's criterion
    for alpha in (0.02, 0.05, 0.2):
        half = alpha * eol

        def crit(tte, gt, half=half):
            return {k: abs(tte.mean[k] - gt[k]) <= half for k in gt}
        expect = pp_ph(pp_point, crit, {'e': eol})['e']
        got = M.prognostic_horizon(ours_point, alpha)
        assert (math.isnan(got) and expect is None) or got == pytest.approx(expect)


def test_bad_input_raises():
    with pytest.raises(ValueError, match='rul_mean_s'):
        M.profile(T, np.r_[R_PRED[:-1], np.nan], 100.0)
    with pytest.raises(ValueError, match='rul_mean_s'):
        M.profile(T, R_PRED[:-1], 100.0)
    with pytest.raises(ValueError, match='eol_s'):
        M.profile(T, R_PRED, 0.0)
    with pytest.raises(ValueError, match='times_s'):
        M.profile(np.r_[np.nan, T[1:]], R_PRED, 100.0)
    with pytest.raises(ValueError, match='rul_std_s'):
        M.profile(T, R_PRED, 100.0, rul_std_s=-np.ones(T.size))
    with pytest.raises(ValueError, match='metric'):
        M.convergence([0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match='alpha'):
        M.alpha_lambda(M.profile(T, R_PRED, 100.0), 0.0)
