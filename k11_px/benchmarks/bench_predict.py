"""Prediction benchmark (issue 12 "Performance").

    ./k11 exec python k11_px/benchmarks/bench_predict.py [--repeat N]

(a) one prediction over a 4.5 h horizon from a nominal estimate (SOC 0.577 with a 1 %
    SOC std, friction BL x2 +- 0.2, parasitic 0.02 +- 0.01 A) under the held 0.5 m/s
    command, UT and MC with the Predictor's default sample counts (goal <= 0.5 s each);
(b) what-if of 256 candidate plans on the reference mission (random subsets and orders
    of its waypoints, leg speeds from {0.3, 0.4, 0.5}, seeded) from w0 (goal <= 2 s);
(c) battery only, side by side with progpy: one cell at a constant 0.95 A (Fig. 8's
    ~1.9 A total, half per string) from SOC 0.22 with a 1 % SOC std (q_b uncertain),
    to 3.0 V, 1 s steps. progpy: ``BatteryCircuit`` (no process noise) with
    ``UnscentedTransformPredictor`` and ``MonteCarlo`` (n = 40). Ours: the same cell
    model of ``k11_core.rover.cell.simulate_cell`` (the rover's compiled battery step,
    one cell) driven by this predictor's sampling and statistics: filterpy sigma points
    as ``Predictor`` makes them (alpha 1, beta 0, kappa 3 - n) and 40 MC samples.
    The predictor itself has no one-cell configuration; this is the honest like-for-like.
Numba compile (the first call) is timed separately; timed parts run warm.
"""
from __future__ import annotations

import argparse
import math
import time
import warnings

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints

from k11_core.mission import load_reference_mission
from k11_core.rover.cell import simulate_cell
from k11_core.rover.params import RoverParameters
from k11_core.rover.scenario import straight_command
from k11_px.estimate import RoverEstimate
from k11_px.future import held_future_use
from k11_px.predictor import Predictor

P = RoverParameters.default()
HORIZON_S = 4.5 * 3600.0
CELL_I_A, CELL_SOC0, CELL_SOC_STD, N_MC_CELL = 0.95, 0.22, 0.01, 40


def _estimate():
    return RoverEstimate.at_rest(P, soc=0.577, soc_std=0.01, pose=(0.0, 0.0, 0.0),
                                 parasitic_current_a=0.02, parasitic_current_std_a=0.01,
                                 friction_factor=np.array([1.0, 1.0, 2.0, 1.0]),
                                 friction_factor_std=np.array([0.0, 0.0, 0.2, 0.0]))


def _candidates(n=256, seed=7):
    m = load_reference_mission()
    pts = np.array([[w.x_m, w.y_m] for w in m.waypoints])
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        k = int(rng.integers(1, len(pts) + 1))
        idx = rng.permutation(len(pts))[:k]
        out.append((pts[idx], rng.choice([0.3, 0.4, 0.5], size=k)))
    return out


def _qb(soc):
    return P.cell_qmax_c - P.cell_cmax_c * (1.0 - soc)


def _ours_cell(method):
    def eod(soc0):
        r = simulate_cell(np.full(4000, CELL_I_A), 1.0, soc0=float(soc0), params=P)
        return float(r['eod_s'])
    if method == 'ut':
        sp = MerweScaledSigmaPoints(1, alpha=1.0, beta=0.0, kappa=2.0)
        pts = sp.sigma_points(np.array([CELL_SOC0]), np.array([[CELL_SOC_STD ** 2]]))[:, 0]
        t = np.array([eod(s) for s in pts])
        mean = float(np.sum(sp.Wm * t))
        return mean, float(math.sqrt(np.sum(sp.Wc * (t - mean) ** 2)))
    rng = np.random.default_rng(0)
    t = np.array([eod(s) for s in CELL_SOC0 + CELL_SOC_STD * rng.standard_normal(N_MC_CELL)])
    return float(np.mean(t)), float(np.std(t))


def _progpy_cell(method):
    from progpy.models import BatteryCircuit
    from progpy.predictors import MonteCarlo, UnscentedTransformPredictor
    from progpy.uncertain_data import MultivariateNormalDist
    # progpy warns at every step once q_b is clipped at 0 past EOD (not an error)
    warnings.filterwarnings('ignore', message='State qb limited')
    m = BatteryCircuit(process_noise=0, measurement_noise=0)
    labels = ['tb', 'qb', 'qcp', 'qcs']
    mean = [P.ambient_temp_degc + 273.15, _qb(CELL_SOC0), 0.0, 0.0]
    cov = np.diag([1e-10, (CELL_SOC_STD * P.cell_cmax_c) ** 2, 1e-10, 1e-10])
    x0 = MultivariateNormalDist(labels, mean, cov)

    def load(t, x=None):
        return m.InputContainer({'i': CELL_I_A})
    if method == 'ut':
        res = UnscentedTransformPredictor(m).predict(x0, load, dt=1.0, horizon=4000.0)
        toe = res.time_of_event
        return float(toe.mean['EOD']), float(math.sqrt(toe.cov[0][0]))
    np.random.seed(0)       # progpy's MonteCarlo samples with numpy's global generator
    res = MonteCarlo(m).predict(x0, load, dt=1.0, horizon=4000.0, n_samples=N_MC_CELL)
    t = np.array([s['EOD'] for s in res.time_of_event if s is not None and 'EOD' in s])
    return float(np.mean(t)), float(np.std(t))


_LAST_CPU = [0.0]


def _timed(fn, *a, **k):
    """Wall time and the result; the process CPU time of the call goes to _LAST_CPU (on
    this shared machine the wall time includes waiting for a core, the CPU time does
    not: the goals are per core)."""
    t, c = time.perf_counter(), time.process_time()
    out = fn(*a, **k)
    _LAST_CPU[0] = time.process_time() - c
    return time.perf_counter() - t, out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=1)
    args = ap.parse_args()
    pred = Predictor(P)
    est = _estimate()
    fu = held_future_use(straight_command(P, 0.5))
    cands = _candidates()
    t_compile, _ = _timed(lambda: (pred.predict(est, fu, 600.0, 'ut'),
                                   pred.what_if(est, cands[:1]),
                                   simulate_cell(np.full(10, 1.0), 1.0, 0.5)))
    rows = {}

    def add(key, v):
        rows.setdefault(key, []).append(v)
    for _ in range(max(1, args.repeat)):
        for method in ('ut', 'mc'):
            w, pr = _timed(pred.predict, est, fu, HORIZON_S, method)
            e = pr.event('battery_eod')
            add(f'(a) predict {method} ({pr.n_samples} samples) wall s', w)
            add(f'(a) predict {method} ({pr.n_samples} samples) CPU s', _LAST_CPU[0])
            add(f'(a) predict {method} EOD RUL mean s', e.rul_mean_s)
            add(f'(a) predict {method} EOD RUL std s', e.rul_std_s)
        w, out = _timed(pred.what_if, est, cands)
        add('(b) what-if 256 plans (x3 samples) wall s', w)
        add('(b) what-if 256 plans (x3 samples) CPU s', _LAST_CPU[0])
        add('(b) what-if plans completed', sum(o.completed for o in out))
        for method in ('ut', 'mc'):
            w_o, (m_o, s_o) = _timed(_ours_cell, method)
            w_p, (m_p, s_p) = _timed(_progpy_cell, method)
            add(f'(c) cell {method} ours wall s', w_o)
            add(f'(c) cell {method} progpy wall s', w_p)
            add(f'(c) cell {method} wall ratio progpy/ours', w_p / w_o)
            add(f'(c) cell {method} EOD mean ours s', m_o)
            add(f'(c) cell {method} EOD mean progpy s', m_p)
            add(f'(c) cell {method} EOD std ours s', s_o)
            add(f'(c) cell {method} EOD std progpy s', s_p)
    print(f'numba compile + first calls (not in the timed parts): {t_compile:.2f} s')
    width = max(len(k) for k in rows)
    for key, vals in rows.items():
        lo, hi = min(vals), max(vals)
        fmt = (lambda v: f'{v:.3f}') if abs(hi) < 100 else (lambda v: f'{v:.0f}')
        text = fmt(lo) if len(vals) == 1 else f'{fmt(lo)} - {fmt(hi)}'
        print(f'{key:<{width}}  {text}')


if __name__ == '__main__':
    main()
