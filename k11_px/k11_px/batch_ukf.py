"""A bank of N independent unscented Kalman filters of the same size stepped at once
(numpy, no per-filter Python loop). ROS-free.

The algebra is filterpy's ``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints`` term
for term, so the two agree to rounding (``test_batch_ukf`` checks it filter by filter):

* sigma points: x, x + U[k], x - U[k] with U the upper Cholesky factor of
  (n + lambda) P (filterpy takes the rows of ``scipy.linalg.cholesky(.., lower=False)``);
* predict: the sigma points of (x, P) through fx, unscented mean and covariance plus Q;
  then the sigma points are redrawn from the predicted (x, P) (as filterpy does) and those
  go through hx in the update;
* update with a scalar measurement: zp, S = UT(h(sigmas)) + R, Pxz, K = Pxz / S,
  x += K y, P -= K S K^T; NIS = y^2 / S.

Why: the estimator's 24 cells (and 4 thermal nodes, 4 axles) are identical small filters;
filterpy steps each in Python (~0.7 ms per filter step), the bank steps all 24 in about
the time of one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class MerweWeights:
    """Merwe's scaled sigma-point weights for dimension n (filterpy's formulas)."""

    n: int
    lam: float
    wm: np.ndarray
    wc: np.ndarray

    @classmethod
    def of(cls, n: int, alpha: float, beta: float = 2.0, kappa: float = 0.0) -> 'MerweWeights':
        lam = alpha * alpha * (n + kappa) - n
        c = 0.5 / (n + lam)
        wm = np.full(2 * n + 1, c)
        wc = np.full(2 * n + 1, c)
        wm[0] = lam / (n + lam)
        wc[0] = lam / (n + lam) + (1.0 - alpha * alpha + beta)
        return cls(n, lam, wm, wc)


def sigma_points(x: np.ndarray, P: np.ndarray, w: MerweWeights) -> np.ndarray:
    """(N, 2n+1, n) sigma points of N means x (N, n) and covariances P (N, n, n).
    Raises ``np.linalg.LinAlgError`` when a (n + lambda) P is not positive definite."""
    L = np.linalg.cholesky((w.n + w.lam) * P)          # lower: columns = rows of upper
    U = np.swapaxes(L, 1, 2)
    xs = x[:, None, :]
    return np.concatenate([xs, xs + U, xs - U], axis=1)


def _moments(sig: np.ndarray, w: MerweWeights):
    mean = np.einsum('s,nsi->ni', w.wm, sig)
    dev = sig - mean[:, None, :]
    cov = np.einsum('s,nsi,nsj->nij', w.wc, dev, dev)
    return mean, dev, cov


def predict(x: np.ndarray, P: np.ndarray, Q: np.ndarray, fx: Callable[[np.ndarray], np.ndarray],
            w: MerweWeights):
    """Prior (x, P) and the redrawn sigma points (N, 2n+1, n). ``fx`` maps the
    (N, 2n+1, n) sigma points to propagated ones of the same shape (each filter's own
    inputs broadcast along axis 0)."""
    sf = fx(sigma_points(x, P, w))
    xp, _, Pp = _moments(sf, w)
    Pp = Pp + Q
    return xp, Pp, sigma_points(xp, Pp, w)


def update(x: np.ndarray, P: np.ndarray, sig: np.ndarray, h: np.ndarray, z: np.ndarray,
           R: np.ndarray, w: MerweWeights):
    """Posterior (x, P), innovation y and its variance S, each of the N filters updated
    with its scalar z given ``h`` (N, 2n+1), the measurement model at ``sig``. Rows
    where z is NaN are returned unchanged (y = NaN)."""
    zp = h @ w.wm
    dz = h - zp[:, None]
    S = (dz * dz) @ w.wc + R
    pxz = np.einsum('s,nsi,ns->ni', w.wc, sig - x[:, None, :], dz)
    K = pxz / S[:, None]
    y = z - zp
    use = np.isfinite(z)
    yu = np.where(use, y, 0.0)
    xn = x + K * yu[:, None]
    Pn = P - np.where(use[:, None, None], K[:, :, None] * K[:, None, :] * S[:, None, None], 0.0)
    return xn, Pn, y, S
