"""Prognosis figures (matplotlib, Agg backend): pure functions, arrays in, one PNG out.

``rul_figure``: predicted RUL (mean, 5-95 % band) against the true RUL and its alpha
cone (1 +- alpha) r*, lambda = 0.1 marked. ``time_to_limit_figure``: predicted time of
the winding reaching the limit (mean and band) at each prediction time against the true
time. Each writes the PNG at ``path`` (its folder must exist) and returns the path.
"""
from __future__ import annotations

import math
import os
from typing import Optional, Sequence

import matplotlib

matplotlib.use('Agg')   # no display: these run in tests, benchmarks and the node

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _arr(a, name: str, n: Optional[int] = None, allow_inf: bool = False) -> np.ndarray:
    arr = np.asarray(a, dtype=float)
    if arr.ndim != 1 or (n is not None and arr.size != n) or arr.size == 0:
        raise ValueError(f'{name} must be a non-empty 1-D array'
                         + (f' of length {n}' if n is not None else '') + f', got {arr.shape}')
    bad = np.isnan(arr) if allow_inf else ~np.isfinite(arr)
    if np.any(bad):
        raise ValueError(f'{name} must be ' + ('free of NaN' if allow_inf else 'finite'))
    return arr


def _path(path: str) -> str:
    if not isinstance(path, str) or not path.endswith('.png'):
        raise ValueError(f'path must be a .png file name, got {path!r}')
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise ValueError(f'folder of path does not exist: {folder}')
    return path


def rul_figure(path: str, times_s, rul_mean_s, eol_s: float, rul_p05_s=None, rul_p95_s=None,
               alphas: Sequence[float] = (0.05, 0.2), t_p_s: Optional[float] = None,
               lambda0: float = 0.1, title: str = 'RUL prediction') -> str:
    """Mean RUL (and the 5-95 % band when given) against r*(t) = eol_s - t."""
    path = _path(path)
    t = _arr(times_s, 'times_s')
    m = _arr(rul_mean_s, 'rul_mean_s', t.size, allow_inf=True)
    if not math.isfinite(eol_s):
        raise ValueError(f'eol_s must be finite, got {eol_s}')
    tp = float(t[0]) if t_p_s is None else float(t_p_s)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    try:
        tt = np.linspace(tp, eol_s, 200)
        r = eol_s - tt
        ax.plot(tt, r, 'k-', lw=1.5, label='true RUL')
        for a, c in zip(alphas, ('tab:green', 'tab:olive', 'tab:gray')):
            ax.fill_between(tt, (1 - a) * r, (1 + a) * r, color=c, alpha=0.15,
                            label=f'alpha = {a:g} cone')
        if rul_p05_s is not None and rul_p95_s is not None:
            lo = _arr(rul_p05_s, 'rul_p05_s', t.size, allow_inf=True)
            hi = _arr(rul_p95_s, 'rul_p95_s', t.size, allow_inf=True)
            cap = 2.0 * (eol_s - tp)           # an "inf" bound is drawn at the top edge
            ax.fill_between(t, np.minimum(lo, cap), np.minimum(hi, cap), color='tab:blue',
                            alpha=0.25, label='prediction 5-95 %')
        ax.plot(t, np.where(np.isfinite(m), m, np.nan), 'o-', color='tab:blue', ms=3,
                label='prediction mean')
        ax.axvline(tp + lambda0 * (eol_s - tp), color='tab:red', ls=':', lw=1,
                   label=f'lambda = {lambda0:g}')
        ax.set_xlabel('prediction time (s)')
        ax.set_ylabel('RUL (s)')
        ax.set_ylim(0, 1.6 * (eol_s - tp))
        ax.set_title(title)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path


def time_to_limit_figure(path: str, times_s, t_mean_s, t_true_s: float, t_early_s=None,
                         t_late_s=None, t_model_s=None,
                         title: str = 'Time of winding reaching 70 degC',
                         predictor: str = 'GPR') -> str:
    """Predicted event time (mean, band from t_early to t_late; optional model-based
    prediction) at each prediction time against the true event time (NaN: none; the
    axis then spans the finite predictions). ``predictor`` names the series."""
    path = _path(path)
    t = _arr(times_s, 'times_s')
    m = _arr(t_mean_s, 't_mean_s', t.size, allow_inf=True)
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=100)
    try:
        if math.isfinite(t_true_s):
            top = t_true_s * 1.8
        else:
            seen = np.concatenate([t, m[np.isfinite(m)]])
            top = float(np.max(seen)) * 1.15
        clip = lambda v: np.minimum(v, top)          # noqa: E731 (inf drawn at the top)
        if t_early_s is not None and t_late_s is not None:
            lo = _arr(t_early_s, 't_early_s', t.size, allow_inf=True)
            hi = _arr(t_late_s, 't_late_s', t.size, allow_inf=True)
            ax.fill_between(t, clip(lo), clip(hi), color='tab:orange', alpha=0.3,
                            label=f'{predictor} band')
        ax.plot(t, clip(m), 'o-', color='tab:orange', ms=3, label=f'{predictor} median'
                if predictor != 'GPR' else 'GPR mean')
        if t_model_s is not None:
            mm = _arr(t_model_s, 't_model_s', t.size, allow_inf=True)
            ax.plot(t, clip(mm), 's--', color='tab:purple', ms=3, label='model-based')
        if math.isfinite(t_true_s):
            ax.axhline(t_true_s, color='k', lw=1.5, label='true time')
        ax.plot(t, t, ':', color='gray', lw=1, label='now')
        ax.set_xlabel('prediction time (s)')
        ax.set_ylabel('predicted event time (s)')
        ax.set_ylim(0, top)
        ax.set_title(title)
        ax.legend(fontsize=8)
        ax.grid(alpha=0.3)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)
    return path


__all__ = ['rul_figure', 'time_to_limit_figure']
