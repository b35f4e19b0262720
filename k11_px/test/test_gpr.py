"""GPR with the neural-network covariance (k11_px.gpr)."""
import math

import numpy as np
import pytest

from k11_px.gpr import (
    GaussianProcess,
    NNHyper,
    fit_hyperparameters,
    log_marginal_likelihood,
    nn_kernel,
    nn_kernel_diag,
)


def _direct(x, xp, sd, s2):
    """R&W eq. 4.29 written out for one pair."""
    a = np.r_[1.0, x]
    b = np.r_[1.0, xp]
    S = np.diag(sd)
    num = 2 * a @ S @ b
    den = math.sqrt((1 + 2 * a @ S @ a) * (1 + 2 * b @ S @ b))
    return s2 * 2 / math.pi * math.asin(num / den)


def test_kernel_matches_formula_and_is_psd():
    rng = np.random.default_rng(3)
    X = rng.normal(0, 2, (40, 2))
    sd, s2 = (0.3, 1.7, 0.4), 2.5
    K = nn_kernel(X, X, sd, s2)
    for i, j in ((0, 0), (3, 7), (12, 39), (20, 5)):
        assert K[i, j] == pytest.approx(_direct(X[i], X[j], sd, s2), rel=1e-12)
    assert np.allclose(K, K.T)
    assert np.linalg.eigvalsh(K).min() > -1e-9 * np.abs(K).max()
    assert np.allclose(np.diag(K), nn_kernel_diag(X, sd, s2))


def test_gp_interpolates_a_noiseless_function_and_variance_shrinks_near_data():
    x = np.linspace(-2, 2, 15)
    y = np.tanh(2 * x)
    gp = GaussianProcess.condition(NNHyper((0.5, 4.0), 1.0, 1e-10), x, y)
    mean, var = gp.predict(x)
    assert np.max(np.abs(mean - y)) < 1e-4
    xm = np.array([0.1, 1.3])
    assert np.max(np.abs(gp.predict(xm)[0] - np.tanh(2 * xm))) < 0.05
    _, v_near = gp.predict(np.array([0.02]))
    _, v_far = gp.predict(np.array([6.0]))
    assert v_near[0] < 1e-3 * v_far[0]
    prior = nn_kernel_diag(np.array([0.02]), (0.5, 4.0))
    assert v_near[0] < 1e-3 * prior[0]
    # full covariance agrees with the variance
    _, cov = gp.predict(np.array([0.5, 3.0]), full_cov=True)
    assert np.allclose(np.diag(cov), gp.predict(np.array([0.5, 3.0]))[1], atol=1e-12)


def test_marginal_likelihood_optimum_improves_on_start_and_gradient_is_right():
    rng = np.random.default_rng(5)
    x = rng.uniform(-3, 3, 40)
    y = np.sin(1.5 * x) + 0.05 * rng.standard_normal(40)
    start = NNHyper((1.0, 1.0), 1.0, 0.5)
    fit = fit_hyperparameters((x, y), start, n_restarts=2, seed=1)
    assert fit.lml > fit.lml_start + 10
    assert fit.lml == pytest.approx(log_marginal_likelihood(fit.hyper, (x, y)))
    assert fit.hyper.noise_var < 0.05            # close to the 0.05^2 it was made with
    # the analytic gradient the optimiser uses against a central difference
    from k11_px.gpr import _groups, _lml_and_grad
    th = fit.hyper.to_log() + 0.3
    f, g = _lml_and_grad(th, _groups((x, y)))
    num = [(_lml_and_grad(th + e, _groups((x, y)))[0]
            - _lml_and_grad(th - e, _groups((x, y)))[0]) / 2e-6 for e in np.eye(th.size) * 1e-6]
    assert np.allclose(g, num, rtol=1e-4, atol=1e-4)


def test_shared_hyperparameters_sum_the_likelihoods():
    rng = np.random.default_rng(2)
    a = (rng.uniform(0, 1, 10), rng.normal(size=10))
    b = (rng.uniform(0, 1, 12), rng.normal(size=12))
    h = NNHyper((0.2, 1.0), 1.0, 0.1)
    both = log_marginal_likelihood(h, [a, b])
    assert both == pytest.approx(log_marginal_likelihood(h, a) + log_marginal_likelihood(h, b))


def test_bad_input_raises():
    h = NNHyper((0.2, 1.0))
    with pytest.raises(ValueError, match='X'):
        GaussianProcess.condition(h, np.array([0.0, np.nan]), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match='y'):
        GaussianProcess.condition(h, np.array([0.0, 1.0]), np.array([0.0]))
    with pytest.raises(ValueError, match='sigma_diag'):
        NNHyper((0.2, -1.0))
    with pytest.raises(ValueError, match='input column'):
        GaussianProcess.condition(h, np.zeros((3, 2)), np.zeros(3))
