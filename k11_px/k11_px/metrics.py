"""Prognostics metrics (Saxena et al. 2008, 2010) on plain arrays (ROS-free).

Inputs: prediction times ``times_s`` (n,), strictly increasing; the predicted RUL at
each (``rul_mean_s`` (n,)); optionally its spread, either a normal ``rul_std_s`` (n,) or
``rul_samples_s`` (n, m) samples (inf allowed: "no event"); the true end of life
``eol_s`` (time of event, s); ``t_p_s`` the time prognostics starts (default
``times_s[0]``). True RUL r*(t) = eol_s - t. Only predictions at t < eol_s count.

Definitions (and where progpy 1.9 differs):

* alpha-lambda: at t_lambda = t_P + lambda (EOL - t_P), the prediction is within
  (1 - alpha) r* <= r <= (1 + alpha) r*; with a distribution, at least ``beta`` of its
  mass is inside. progpy's ``alpha_lambda`` checks one lambda, given as an absolute
  time, at the first prediction at or after it: ``alpha_lambda_at``.
  ``alpha_lambda`` gives the per-time series from lambda_0 on and whether it holds at
  every prediction from lambda_0 on ("met from lambda on").
* relative accuracy RA = 1 - |r* - r| / r* (RUL, Saxena). CRA = mean RA over the
  predictions (uniform weights). progpy's ``cumulative_relative_accuracy`` applies RA
  to the time of event (1 - |EOL - ToE| / EOL): ``reference='toe'`` reproduces it.
* prognostic horizon PH = EOL - t_i, t_i the first prediction time whose prediction is
  within r* +- alpha (EOL - t_P) (at least ``beta`` of the mass with a distribution).
  progpy's ``prognostic_horizon`` takes the first time its criterion holds, even if
  later predictions leave the bounds: ``mode='first'`` (default). Saxena's stricter
  reading, the first time after which all predictions stay inside: ``mode='stay'``.
  NaN when never met.
* convergence of a metric curve M(t) (e.g. |relative error|) over [t_P, t_last]: the
  distance from (t_P, 0) to the centroid of the area under the curve (Saxena 2010,
  eqs. for x_c, y_c with trapezoid-free piecewise-constant segments).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from scipy.stats import norm


@dataclass(frozen=True)
class Profile:
    """Checked inputs (see the module docstring), arrays read-only."""

    times_s: np.ndarray
    rul_mean_s: np.ndarray
    eol_s: float
    t_p_s: float
    rul_std_s: Optional[np.ndarray] = None
    rul_samples_s: Optional[np.ndarray] = None

    @property
    def true_rul_s(self) -> np.ndarray:
        return self.eol_s - self.times_s

    @property
    def lambdas(self) -> np.ndarray:
        """lambda of each prediction time: (t - t_P) / (EOL - t_P)."""
        return (self.times_s - self.t_p_s) / (self.eol_s - self.t_p_s)

    def mass_within(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Fraction of each prediction's RUL distribution in [lo, hi] (1/0 for a point)."""
        if self.rul_samples_s is not None:
            s = self.rul_samples_s
            return np.mean((s >= lo[:, None]) & (s <= hi[:, None]), axis=1)
        m = self.rul_mean_s
        if self.rul_std_s is not None:
            sd = self.rul_std_s
            out = ((m >= lo) & (m <= hi)).astype(float)
            pos = sd > 0
            out[pos] = (norm.cdf((hi[pos] - m[pos]) / sd[pos])
                        - norm.cdf((lo[pos] - m[pos]) / sd[pos]))
            return out
        return ((m >= lo) & (m <= hi)).astype(float)


def _ro(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def profile(times_s, rul_mean_s, eol_s: float, rul_std_s=None, rul_samples_s=None,
            t_p_s: Optional[float] = None) -> Profile:
    """Check and bundle the inputs; ValueError naming the bad argument."""
    t = np.asarray(times_s, dtype=float)
    r = np.asarray(rul_mean_s, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(f'times_s must be a non-empty 1-D array, got shape {t.shape}')
    if r.shape != t.shape:
        raise ValueError(f'rul_mean_s must have the shape of times_s {t.shape}, got {r.shape}')
    if not np.all(np.isfinite(t)):
        raise ValueError('times_s must be finite (no NaN)')
    if np.any(np.isnan(r)):
        raise ValueError('rul_mean_s must not contain NaN')
    if np.any(np.diff(t) <= 0):
        raise ValueError('times_s must be strictly increasing')
    if not math.isfinite(eol_s):
        raise ValueError(f'eol_s must be finite, got {eol_s}')
    tp = float(t[0]) if t_p_s is None else float(t_p_s)
    if not math.isfinite(tp):
        raise ValueError(f't_p_s must be finite, got {t_p_s}')
    if eol_s <= tp:
        raise ValueError(f'eol_s ({eol_s}) must be after t_p_s ({tp})')
    if tp > t[0]:
        raise ValueError(f't_p_s ({tp}) must not be after the first prediction ({t[0]})')
    if rul_std_s is not None and rul_samples_s is not None:
        raise ValueError('give rul_std_s or rul_samples_s, not both')
    sd = smp = None
    if rul_std_s is not None:
        sd = np.asarray(rul_std_s, dtype=float)
        if sd.shape != t.shape:
            raise ValueError(f'rul_std_s must have the shape of times_s {t.shape}, got {sd.shape}')
        if not np.all(np.isfinite(sd)) or np.any(sd < 0):
            raise ValueError('rul_std_s must be finite and >= 0')
    if rul_samples_s is not None:
        smp = np.asarray(rul_samples_s, dtype=float)
        if smp.ndim != 2 or smp.shape[0] != t.size or smp.shape[1] == 0:
            raise ValueError(f'rul_samples_s must have shape ({t.size}, m >= 1), got '
                             f'{smp.shape}')
        if np.any(np.isnan(smp)):
            raise ValueError('rul_samples_s must not contain NaN')
    keep = t < eol_s                    # predictions after EOL have no true RUL
    if not np.any(keep):
        raise ValueError('no prediction time is before eol_s')
    return Profile(_ro(t[keep]), _ro(r[keep]), float(eol_s), tp,
                   None if sd is None else _ro(sd[keep]),
                   None if smp is None else _ro(smp[keep]))


def _check_alpha(alpha: float, beta: float) -> None:
    if not (math.isfinite(alpha) and alpha > 0):
        raise ValueError(f'alpha must be finite and > 0, got {alpha}')
    if not (math.isfinite(beta) and 0 < beta <= 1):
        raise ValueError(f'beta must be in (0, 1], got {beta}')


@dataclass(frozen=True)
class AlphaLambdaResult:
    """Per prediction from lambda_0 on: ``times_s``, ``lambdas``, ``in_bounds`` (mass
    inside (1 +- alpha) r* at least beta), ``mass_within``; ``met`` = all in bounds
    (False when no prediction is at or after lambda_0)."""

    alpha: float
    lambda0: float
    beta: float
    times_s: np.ndarray
    lambdas: np.ndarray
    in_bounds: np.ndarray
    mass_within: np.ndarray
    met: bool


def alpha_lambda(p: Profile, alpha: float, lambda0: float = 0.1,
                 beta: float = 0.5) -> AlphaLambdaResult:
    """alpha-lambda accuracy at every prediction with lambda >= lambda0."""
    _check_alpha(alpha, beta)
    if not (math.isfinite(lambda0) and 0 <= lambda0 < 1):
        raise ValueError(f'lambda0 must be in [0, 1), got {lambda0}')
    sel = p.lambdas >= lambda0 - 1e-12
    r = p.true_rul_s[sel]
    lo, hi = (1 - alpha) * r, (1 + alpha) * r
    sub = Profile(p.times_s[sel], p.rul_mean_s[sel], p.eol_s, p.t_p_s,
                  None if p.rul_std_s is None else p.rul_std_s[sel],
                  None if p.rul_samples_s is None else p.rul_samples_s[sel])
    mass = sub.mass_within(lo, hi) if sel.any() else np.zeros(0)
    ib = mass >= beta
    return AlphaLambdaResult(alpha, lambda0, beta, _ro(sub.times_s), _ro(p.lambdas[sel]),
                             np.array(ib), _ro(mass), bool(ib.size and ib.all()))


def alpha_lambda_at(p: Profile, alpha: float, t_lambda_s: float, beta: float = 0.5) -> bool:
    """progpy's form: in bounds at the first prediction at or after ``t_lambda_s``
    (absolute time); ValueError when there is none."""
    _check_alpha(alpha, beta)
    idx = np.nonzero(p.times_s >= t_lambda_s)[0]
    if idx.size == 0:
        raise ValueError(f'no prediction at or after t_lambda_s = {t_lambda_s}')
    k = idx[:1]
    r = p.true_rul_s[k]
    sub = Profile(p.times_s[k], p.rul_mean_s[k], p.eol_s, p.t_p_s,
                  None if p.rul_std_s is None else p.rul_std_s[k],
                  None if p.rul_samples_s is None else p.rul_samples_s[k])
    return bool(sub.mass_within((1 - alpha) * r, (1 + alpha) * r)[0] >= beta)


def relative_accuracy(p: Profile) -> np.ndarray:
    """RA(t) = 1 - |r*(t) - r(t)| / r*(t) at each prediction (of the mean RUL)."""
    r = p.true_rul_s
    return 1.0 - np.abs(r - p.rul_mean_s) / r


def cumulative_relative_accuracy(p: Profile, lambda0: float = 0.0,
                                 reference: str = 'rul') -> float:
    """Mean RA over the predictions with lambda >= lambda0. ``reference='toe'``: RA of the
    time of event, 1 - |EOL - (t + r)| / EOL, as progpy computes it."""
    sel = p.lambdas >= lambda0 - 1e-12
    if not sel.any():
        raise ValueError(f'no prediction at or after lambda0 = {lambda0}')
    if reference == 'rul':
        ra = relative_accuracy(p)[sel]
    elif reference == 'toe':
        toe = p.times_s[sel] + p.rul_mean_s[sel]
        ra = 1.0 - np.abs(p.eol_s - toe) / p.eol_s
    else:
        raise ValueError(f"reference must be 'rul' or 'toe', got {reference!r}")
    return float(np.mean(ra))


def prognostic_horizon(p: Profile, alpha: float, beta: float = 0.5,
                       mode: str = 'first') -> float:
    """EOL - t_i, t_i the first prediction inside r* +- alpha (EOL - t_P) (``mode='first'``,
    progpy) or the first after which all stay inside (``mode='stay'``); NaN if never."""
    _check_alpha(alpha, beta)
    if mode not in ('first', 'stay'):
        raise ValueError(f"mode must be 'first' or 'stay', got {mode!r}")
    half = alpha * (p.eol_s - p.t_p_s)
    r = p.true_rul_s
    ok = p.mass_within(r - half, r + half) >= beta
    if not ok.any():
        return math.nan
    if mode == 'first':
        k = int(np.argmax(ok))
    else:
        if not ok[-1]:
            return math.nan
        bad = np.nonzero(~ok)[0]
        k = 0 if bad.size == 0 else int(bad[-1]) + 1
    return float(p.eol_s - p.times_s[k])


def convergence(times_s, metric, t_p_s: Optional[float] = None) -> float:
    """Saxena's convergence of a metric curve M(t_i) (i = 1..n, M held from t_i to
    t_{i+1}): the distance sqrt((x_c - t_P)^2 + y_c^2) to the centroid
    x_c = sum (t_{i+1}^2 - t_i^2) M_i / (2 sum (t_{i+1} - t_i) M_i),
    y_c = sum (t_{i+1} - t_i) M_i^2 / (2 sum (t_{i+1} - t_i) M_i). Smaller = converges
    sooner. NaN when the metric is 0 throughout (a perfect curve has no centroid)."""
    t = np.asarray(times_s, dtype=float)
    m = np.asarray(metric, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ValueError(f'times_s must be 1-D with at least 2 entries, got shape {t.shape}')
    if m.shape != t.shape:
        raise ValueError(f'metric must have the shape of times_s {t.shape}, got {m.shape}')
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(m))):
        raise ValueError('times_s and metric must be finite (no NaN)')
    if np.any(np.diff(t) <= 0):
        raise ValueError('times_s must be strictly increasing')
    tp = float(t[0]) if t_p_s is None else float(t_p_s)
    if not math.isfinite(tp) or tp > t[0]:
        raise ValueError(f't_p_s must be finite and <= times_s[0], got {t_p_s}')
    dt = np.diff(t)
    mi = m[:-1]
    area = np.sum(dt * mi)
    if area == 0:
        return math.nan
    xc = np.sum((t[1:] ** 2 - t[:-1] ** 2) * mi) / (2.0 * area)
    yc = np.sum(dt * mi ** 2) / (2.0 * area)
    return float(math.hypot(xc - tp, yc))


@dataclass(frozen=True)
class MetricSummary:
    """The headline numbers of one run (see the functions for each)."""

    alpha_lambda_005: bool
    alpha_lambda_020: bool
    ra_at_lambda: float
    cra: float
    ph_005_s: float
    ph_020_s: float
    convergence_re: float
    n_predictions: int


def summarize(p: Profile, lambda0: float = 0.1, beta: float = 0.5) -> MetricSummary:
    """alpha-lambda (alpha 0.05 and 0.2 from lambda0), RA at the first prediction from
    lambda0, CRA from lambda0, PH (alpha 0.05, 0.2, progpy's 'first'), convergence of
    the relative error |r* - r| / r*."""
    al5 = alpha_lambda(p, 0.05, lambda0, beta)
    al20 = alpha_lambda(p, 0.2, lambda0, beta)
    ra = relative_accuracy(p)
    sel = p.lambdas >= lambda0 - 1e-12
    conv = convergence(p.times_s, 1.0 - ra, p.t_p_s) if p.times_s.size >= 2 else math.nan
    return MetricSummary(al5.met, al20.met, float(ra[sel][0]) if sel.any() else math.nan,
                         cumulative_relative_accuracy(p, lambda0) if sel.any() else math.nan,
                         prognostic_horizon(p, 0.05, beta), prognostic_horizon(p, 0.2, beta),
                         conv, int(p.times_s.size))


__all__ = ['Profile', 'profile', 'AlphaLambdaResult', 'alpha_lambda', 'alpha_lambda_at',
           'relative_accuracy', 'cumulative_relative_accuracy', 'prognostic_horizon',
           'convergence', 'MetricSummary', 'summarize']
