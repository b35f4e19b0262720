"""Symbol generation by a Z-test, vectorised over all residuals and window lengths.

For each residual: the mean of each short window (the last n samples) is compared with
the mean of a long, delayed window (its nominal level), in units of the long window's
spread over sqrt(n) (floored by the sensor-noise sigma). |z| > z_threshold on any window
is a deviation; its magnitude symbol is the sign of the shift. At detection the
baselines freeze, so a fault never teaches the test its own level. The slope symbol is
the sign of a significant least-squares slope of the residual since its deviation."""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

import numpy as np

from .config import QedConfig


class ZTest:
    """Ring buffer of residual vectors and running window sums (no per-residual loop)."""

    def __init__(self, n_res: int, sigma_floor: np.ndarray, corr_len: np.ndarray,
                 cfg: QedConfig, colored: np.ndarray = None) -> None:
        self.cfg = cfg
        self.n_res = n_res
        self.windows = np.asarray(cfg.short_windows, dtype=int)
        self.depth = int(cfg.long_window + cfg.long_gap + 1)
        assert self.depth > self.windows.max()
        self.buf = np.zeros((self.depth, n_res))
        self.ok_f = np.zeros((self.depth, n_res))
        self.k = 0
        nw = len(self.windows)
        self.s_sum = np.zeros((nw, n_res))
        self.s_cnt = np.zeros((nw, n_res))
        self.l_sum = np.zeros(n_res)
        self.l_sq = np.zeros(n_res)
        self.l_cnt = np.zeros(n_res)
        self.frozen = False
        self._refresh = 0
        self._cached_frozen = False
        self.f_mean = np.zeros(n_res)
        self.f_sigma = np.zeros(n_res)
        self.floor = np.asarray(sigma_floor, dtype=float) * cfg.sigma_floor_factor
        # the mean of n samples with correlation length c spreads like c/n, not 1/n
        c = np.asarray(corr_len, dtype=float)
        # slow (coloured) noise that averaging does not remove, added in quadrature
        self.colored2 = np.zeros(n_res) if colored is None else np.asarray(colored) ** 2
        self.win_n = np.repeat(self.windows[:, None].astype(float), n_res, axis=1)
        self.win_len = np.repeat(self.windows[:, None].astype(float), n_res, axis=1) - 0.5
        self.win_scale = 1.0 / np.sqrt(np.maximum(self.windows[:, None] / c[None, :], 1.0))

    def invalidate(self, mask: np.ndarray) -> None:
        """Forget residuals in mask (their observer restarts): windows refill."""
        self._refresh = 0
        self.buf[:, mask] = 0.0
        self.ok_f[:, mask] = 0.0
        self.s_sum[:, mask] = 0.0
        self.s_cnt[:, mask] = 0.0
        if not self.frozen:
            self.l_sum[mask] = 0.0
            self.l_sq[mask] = 0.0
            self.l_cnt[mask] = 0.0

    def baseline(self) -> Tuple[np.ndarray, np.ndarray]:
        """(nominal mean, spread) per residual."""
        if self.frozen:
            return self.f_mean, self.f_sigma
        n = np.maximum(self.l_cnt, 1.0)
        mean = self.l_sum / n
        var = np.maximum(self.l_sq / n - mean * mean, 0.0)
        return mean, np.maximum(np.sqrt(var), self.floor)

    def freeze(self) -> None:
        self.f_mean, self.f_sigma = self.baseline()
        self.f_mean = self.f_mean.copy()
        self.f_sigma = self.f_sigma.copy()
        self.frozen = True

    def push(self, r: np.ndarray) -> np.ndarray:
        """Add one residual vector; return z (n_windows x n_res), 0 where untestable."""
        d = self.depth
        ok = np.isfinite(r)
        v = np.where(ok, r, 0.0)
        k = self.k
        okf = ok.astype(float)
        old = (k - self.windows) % d
        self.s_sum += v - self.buf[old]
        self.s_cnt += okf - self.ok_f[old]
        if not self.frozen:
            enter = (k - self.cfg.long_gap) % d       # sample entering the long window
            leave = (k - self.cfg.long_gap - self.cfg.long_window) % d
            ve, vl = self.buf[enter], self.buf[leave]
            self.l_sum += ve - vl
            self.l_sq += ve * ve - vl * vl
            self.l_cnt += self.ok_f[enter] - self.ok_f[leave]
        # overwrite slot k last: a window of n samples ends at k
        self.buf[k] = v
        self.ok_f[k] = okf
        self.k = (k + 1) % d
        if self._refresh <= 0 or self.frozen != self._cached_frozen:
            # the long window moves by 1/400 per sample: refresh its statistics rarely
            mean, sigma = self.baseline()
            self._mean = mean
            self._spread = np.sqrt((sigma * self.win_scale) ** 2 + self.colored2)
            self._ready = self.l_cnt >= self.cfg.min_long_valid
            self._cached_frozen = self.frozen
            self._refresh = self.cfg.baseline_refresh_samples
        self._refresh -= 1
        testable = self.s_cnt >= self.win_len
        if not self.frozen:
            testable &= self._ready
        z = (self.s_sum / self.win_n - self._mean) / self._spread
        return np.where(testable, z, 0.0)


_EMPTY = np.zeros(0, dtype=int)


def deviations(z: np.ndarray, threshold: float) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(residual indices over threshold, their signs, the window index that fired)."""
    az = np.abs(z)
    if az.max() <= threshold:       # the nominal fast path
        return _EMPTY, _EMPTY, _EMPTY
    best = az.argmax(axis=0)
    peak = az[best, np.arange(z.shape[1])]
    idx = np.nonzero(peak > threshold)[0]
    signs = np.sign(z[best[idx], idx]).astype(int)
    return idx, signs, best[idx]


class Trend:
    """Least-squares line through (t, r) of one residual since its deviation."""

    def __init__(self, t0: float) -> None:
        self.t0 = t0
        self.n = 0
        self.st = self.sr = self.stt = self.str_ = self.srr = 0.0

    def add(self, t: float, r: float) -> None:
        if not math.isfinite(r):
            return
        x = t - self.t0
        self.n += 1
        self.st += x
        self.sr += r
        self.stt += x * x
        self.str_ += x * r
        self.srr += r * r

    def fit(self, sigma: float) -> Optional[Tuple[float, float, float]]:
        """(level at the end, slope, slope's standard error) or None."""
        if self.n < 3:
            return None
        n = self.n
        sxx = self.stt - self.st * self.st / n
        if sxx <= 0.0:
            return None
        b = (self.str_ - self.st * self.sr / n) / sxx
        a = self.sr / n - b * self.st / n
        t_end = self.st / n + math.sqrt(sxx / n) * math.sqrt(3.0)
        return a + b * t_end, b, sigma / math.sqrt(sxx)


def slope_symbol(fit: Optional[Tuple[float, float, float]], z_slope: float) -> int:
    if fit is None:
        return 0
    _, b, se = fit
    return int(np.sign(b)) if abs(b) > z_slope * se else 0


def window_names(cfg: QedConfig) -> List[str]:
    return [f'{n} samples' for n in cfg.short_windows]
