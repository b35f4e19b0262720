"""Gaussian process regression with the neural-network covariance function (ROS-free).

Rasmussen & Williams (2006), eq. 4.29, with the input augmented x~ = (1, x)::

    k(x, x') = s2 * (2/pi) * asin( 2 x~' S x~' / sqrt((1 + 2 x~' S x~)(1 + 2 x~'' S x~')) )

``S = diag(sigma_diag)`` (the first entry weighs the bias input 1), ``s2`` the signal
variance; observations carry i.i.d. Gaussian noise of variance ``noise_var``. The prior
mean is zero. Hyperparameters are fitted by maximising the log marginal likelihood
(R&W eq. 5.8) with L-BFGS-B on their logarithms, analytic gradient (eq. 5.9), from the
start point plus seeded random restarts. Several independent data sets may share one
set of hyperparameters (their log marginal likelihoods add), which is how the thermal
prognoser learns its prior from many training runs. Prediction is Cholesky-based
(R&W algorithm 2.1).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence, Tuple

import numpy as np
from scipy.linalg import cho_solve, solve_triangular
from scipy.optimize import minimize

_JITTER = 1e-10       # relative diagonal jitter: keeps the Cholesky defined when noise_var -> 0


def _as_inputs(X, name: str = 'X', d: Optional[int] = None) -> np.ndarray:
    arr = np.asarray(X, dtype=float)
    if arr.ndim == 1:
        arr = arr[:, None]
    if arr.ndim != 2 or arr.shape[0] == 0:
        raise ValueError(f'{name} must be a non-empty (n,) or (n, d) array, got shape '
                         f'{np.shape(X)}')
    if d is not None and arr.shape[1] != d:
        raise ValueError(f'{name} must have {d} input column(s), got {arr.shape[1]}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite')
    return arr


def _as_targets(y, n: int, name: str = 'y') -> np.ndarray:
    arr = np.asarray(y, dtype=float)
    if arr.shape != (n,):
        raise ValueError(f'{name} must have shape ({n},), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite')
    return arr


@dataclass(frozen=True)
class NNHyper:
    """Hyperparameters: ``sigma_diag`` (d+1,) the diagonal of S (bias first, then one per
    input dimension, in 1 / input-unit^2), ``signal_var`` (target-unit^2) and
    ``noise_var`` (target-unit^2, the observation noise)."""

    sigma_diag: Tuple[float, ...]
    signal_var: float = 1.0
    noise_var: float = 1e-2

    def __post_init__(self) -> None:
        sd = tuple(float(v) for v in np.atleast_1d(self.sigma_diag))
        if len(sd) < 2:
            raise ValueError('sigma_diag needs the bias entry and at least one input entry')
        if not all(math.isfinite(v) and v > 0 for v in sd):
            raise ValueError(f'sigma_diag entries must be finite and > 0, got {sd}')
        object.__setattr__(self, 'sigma_diag', sd)
        for name in ('signal_var', 'noise_var'):
            v = float(getattr(self, name))
            if not (math.isfinite(v) and v >= 0) or (name == 'signal_var' and v == 0):
                raise ValueError(f'{name} must be finite and > 0 (noise_var >= 0), got {v}')
            object.__setattr__(self, name, v)

    @property
    def dim(self) -> int:
        return len(self.sigma_diag) - 1

    def to_log(self) -> np.ndarray:
        """The optimiser's vector: log of every hyperparameter (noise floored at 1e-12)."""
        return np.log(np.r_[self.sigma_diag, self.signal_var, max(self.noise_var, 1e-12)])

    @classmethod
    def from_log(cls, theta) -> 'NNHyper':
        v = np.exp(np.asarray(theta, dtype=float))
        return cls(tuple(v[:-2]), float(v[-2]), float(v[-1]))


def _augment(X: np.ndarray) -> np.ndarray:
    return np.hstack([np.ones((X.shape[0], 1)), X])


def nn_kernel(X1, X2, sigma_diag, signal_var: float = 1.0) -> np.ndarray:
    """The NN covariance matrix k(X1[i], X2[j]) (R&W eq. 4.29, times ``signal_var``)."""
    sd = np.asarray(sigma_diag, dtype=float)
    A = _augment(_as_inputs(X1, 'X1', sd.size - 1))
    B = _augment(_as_inputs(X2, 'X2', sd.size - 1))
    num = 2.0 * (A * sd) @ B.T
    na = 1.0 + 2.0 * np.einsum('ij,j,ij->i', A, sd, A)
    nb = 1.0 + 2.0 * np.einsum('ij,j,ij->i', B, sd, B)
    z = np.clip(num / np.sqrt(np.outer(na, nb)), -1.0, 1.0)
    return signal_var * (2.0 / math.pi) * np.arcsin(z)


def nn_kernel_diag(X, sigma_diag, signal_var: float = 1.0) -> np.ndarray:
    """diag k(X, X) without forming the matrix."""
    sd = np.asarray(sigma_diag, dtype=float)
    A = _augment(_as_inputs(X, 'X', sd.size - 1))
    s = 2.0 * np.einsum('ij,j,ij->i', A, sd, A)
    return signal_var * (2.0 / math.pi) * np.arcsin(s / (1.0 + s))


def _kernel_and_grads(A: np.ndarray, sd: np.ndarray, s2: float):
    """K (n, n) of augmented inputs A and dK/dlog(sigma_diag_j) for each j."""
    num = 2.0 * (A * sd) @ A.T
    nd = 1.0 + 2.0 * np.einsum('ij,j,ij->i', A, sd, A)
    den = np.sqrt(np.outer(nd, nd))
    z = np.clip(num / den, -1.0 + 1e-15, 1.0 - 1e-15)
    K = s2 * (2.0 / math.pi) * np.arcsin(z)
    dk_dz = s2 * (2.0 / math.pi) / np.sqrt(1.0 - z * z)
    grads = []
    for j in range(sd.size):
        # d/dlog S_jj = S_jj d/dS_jj; num, nd are linear in S_jj
        dnum = 2.0 * sd[j] * np.outer(A[:, j], A[:, j])
        dnd = 2.0 * sd[j] * A[:, j] ** 2 / nd
        dz = dnum / den - 0.5 * z * (dnd[:, None] + dnd[None, :])
        grads.append(dk_dz * dz)
    return K, grads


def _lml_and_grad(theta: np.ndarray, groups) -> Tuple[float, np.ndarray]:
    """Sum over data sets of the log marginal likelihood and its gradient in log-params."""
    sd = np.exp(theta[:-2])
    s2, sn2 = math.exp(theta[-2]), math.exp(theta[-1])
    total, grad = 0.0, np.zeros_like(theta)
    for A, y in groups:
        n = y.size
        Kf, dKs = _kernel_and_grads(A, sd, s2)
        Ky = Kf + (sn2 + _JITTER * s2) * np.eye(n)
        try:
            L = np.linalg.cholesky(Ky)
        except np.linalg.LinAlgError:
            return -math.inf, np.zeros_like(theta)
        alpha = cho_solve((L, True), y)
        total += -0.5 * y @ alpha - np.log(np.diag(L)).sum() - 0.5 * n * math.log(2 * math.pi)
        W = np.outer(alpha, alpha) - cho_solve((L, True), np.eye(n))     # eq. 5.9
        for j, dK in enumerate(dKs):
            grad[j] += 0.5 * np.sum(W * dK)
        grad[-2] += 0.5 * np.sum(W * Kf)                                 # dK/dlog s2 = Kf
        grad[-1] += 0.5 * sn2 * np.trace(W)                              # dK/dlog sn2 = sn2 I
    return total, grad


def _groups(data) -> list:
    """[(X, y)] or one (X, y) -> [(augmented X, y)], checked."""
    if isinstance(data, tuple) and len(data) == 2 and not isinstance(data[0], tuple):
        data = [data]
    out, d = [], None
    for k, item in enumerate(data):
        if len(item) != 2:
            raise ValueError(f'data[{k}] must be an (X, y) pair')
        X = _as_inputs(item[0], f'data[{k}] X', d)
        d = X.shape[1]
        out.append((_augment(X), _as_targets(item[1], X.shape[0], f'data[{k}] y')))
    if not out:
        raise ValueError('data must hold at least one (X, y) pair')
    return out


def log_marginal_likelihood(hyper: NNHyper, data) -> float:
    """log p(y | X, hyper), summed over the data sets in ``data`` ((X, y) or a list)."""
    groups = _groups(data)
    if groups[0][0].shape[1] - 1 != hyper.dim:
        raise ValueError(f'hyper has {hyper.dim} input dimension(s), data has '
                         f'{groups[0][0].shape[1] - 1}')
    return _lml_and_grad(hyper.to_log(), groups)[0]


@dataclass(frozen=True)
class FitResult:
    """``hyper`` the best hyperparameters found, ``lml`` their log marginal likelihood,
    ``lml_start`` that of the start point, ``n_starts`` optimiser runs made."""

    hyper: NNHyper
    lml: float
    lml_start: float
    n_starts: int


def fit_hyperparameters(data, start: NNHyper, n_restarts: int = 3, seed: int = 0,
                        log_bounds: Optional[Sequence[Tuple[float, float]]] = None,
                        min_noise_var: float = 1e-8, maxiter: int = 200) -> FitResult:
    """Maximise the log marginal likelihood (L-BFGS-B on log-parameters, analytic gradient).

    ``start`` is the first start point; ``n_restarts`` more start from it perturbed by
    N(0, 1) in log space (``numpy.random.default_rng(seed)``). ``log_bounds`` bounds each
    log-parameter (default +-12 around 0, the noise at least ``min_noise_var``)."""
    groups = _groups(data)
    if groups[0][0].shape[1] - 1 != start.dim:
        raise ValueError(f'start has {start.dim} input dimension(s), data has '
                         f'{groups[0][0].shape[1] - 1}')
    if int(n_restarts) < 0:
        raise ValueError(f'n_restarts must be >= 0, got {n_restarts}')
    if not (math.isfinite(min_noise_var) and min_noise_var > 0):
        raise ValueError(f'min_noise_var must be finite and > 0, got {min_noise_var}')
    theta0 = start.to_log()
    npar = theta0.size
    if log_bounds is None:
        log_bounds = [(-12.0, 12.0)] * (npar - 1) + [(math.log(min_noise_var), 12.0)]
    if len(log_bounds) != npar:
        raise ValueError(f'log_bounds needs {npar} pairs, got {len(log_bounds)}')
    lo = np.array([b[0] for b in log_bounds])
    hi = np.array([b[1] for b in log_bounds])
    theta0 = np.clip(theta0, lo, hi)
    lml_start = _lml_and_grad(theta0, groups)[0]

    def neg(theta):
        f, g = _lml_and_grad(theta, groups)
        if not math.isfinite(f):
            return 1e300, np.zeros_like(theta)
        return -f, -g

    rng = np.random.default_rng(seed)
    starts = [theta0] + [np.clip(theta0 + rng.standard_normal(npar), lo, hi)
                         for _ in range(int(n_restarts))]
    best_theta, best = theta0, lml_start
    for th in starts:
        res = minimize(neg, th, jac=True, method='L-BFGS-B', bounds=list(zip(lo, hi)),
                       options={'maxiter': int(maxiter)})
        if math.isfinite(res.fun) and -res.fun > best:
            best_theta, best = res.x, -float(res.fun)
    return FitResult(NNHyper.from_log(best_theta), best, lml_start, len(starts))


@dataclass(frozen=True)
class GaussianProcess:
    """A GP conditioned on (X, y) with fixed hyperparameters; ``predict`` gives the
    posterior of the latent function (add ``hyper.noise_var`` for a new observation)."""

    hyper: NNHyper
    X: np.ndarray
    y: np.ndarray
    chol: np.ndarray
    alpha: np.ndarray

    @classmethod
    def condition(cls, hyper: NNHyper, X, y) -> 'GaussianProcess':
        Xa = _as_inputs(X, 'X', hyper.dim)
        ya = _as_targets(y, Xa.shape[0])
        K = nn_kernel(Xa, Xa, hyper.sigma_diag, hyper.signal_var)
        K[np.diag_indices_from(K)] += hyper.noise_var + _JITTER * hyper.signal_var
        L = np.linalg.cholesky(K)
        alpha = cho_solve((L, True), ya)
        for a in (Xa, ya, L, alpha):
            a.setflags(write=False)
        return cls(hyper, Xa, ya, L, alpha)

    def predict(self, Xs, full_cov: bool = False):
        """(mean (m,), variance (m,)) of f at Xs, or (mean, covariance (m, m))."""
        Xs = _as_inputs(Xs, 'Xs', self.hyper.dim)
        h = self.hyper
        Ks = nn_kernel(self.X, Xs, h.sigma_diag, h.signal_var)
        mean = Ks.T @ self.alpha
        V = solve_triangular(self.chol, Ks, lower=True)
        if full_cov:
            cov = nn_kernel(Xs, Xs, h.sigma_diag, h.signal_var) - V.T @ V
            return mean, 0.5 * (cov + cov.T)
        var = nn_kernel_diag(Xs, h.sigma_diag, h.signal_var) - np.einsum('ij,ij->j', V, V)
        return mean, np.maximum(var, 0.0)

    def log_marginal_likelihood(self) -> float:
        n = self.y.size
        return float(-0.5 * self.y @ self.alpha - np.log(np.diag(self.chol)).sum()
                     - 0.5 * n * math.log(2 * math.pi))


__all__ = ['NNHyper', 'nn_kernel', 'nn_kernel_diag', 'log_marginal_likelihood',
           'fit_hyperparameters', 'FitResult', 'GaussianProcess']
