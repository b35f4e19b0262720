#!/usr/bin/env python3
"""The prognoser on the paper's figures (§8, Fig. 8): predictions against the truth of
the very run, with the prognostics metrics and plots.

    ./k11 exec python tools/px_paper.py [--out k11_px/docs/paper] [--jobs 2]
        [--cases fig8,parasitic_mission,...] [--method ut|mc]

Each case is simulated at 20 Hz with sensor noise, in process (no ROS): the prognoser
core takes every sample as the node does, the oracle's diagnosis (true fault, 5 %
1-sigma on its magnitude) arrives 1 s after each onset, and a prediction is made on a
fixed schedule until the event (k11_px/k11_px/evaluation.py). Writes report.md,
predictions.csv, results.json (the tables' figures, no wall times) and one RUL plot per
case to --out. Seeded: two runs give the same tables.
"""
from __future__ import annotations

import argparse
import csv
import math
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from typing import List, Optional

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def cases():
    from k11_core.faults import FaultInjection
    from k11_px.evaluation import PrognosisCase

    def friction(onset):
        return (FaultInjection.checked('motor_friction:BL', 10.0, onset),)
    parasitic = (FaultInjection.checked('parasitic_load', 0.1, 50.0),)
    out = [
        PrognosisCase('fig8', 'one cell from 22 % SOC: BL friction x10, friction-robust law, '
                      'straight at 0.45 m/s (1.8 A total, 0.9 A per cell)', 'battery_eod',
                      friction(0.0), 0.45, 'straight', 'friction_robust', initial_soc=0.22,
                      first_prediction_s=30.0, prediction_every_s=60.0,
                      paper='3.0 V at about 1800 s; accurate early with known inputs'),
        PrognosisCase('nominal_straight', 'nominal, straight at 0.5 m/s', 'battery_eod', (),
                      0.5, first_prediction_s=100.0, prediction_every_s=600.0,
                      paper='EOD 4.54 h (16 344 s)'),
        PrognosisCase('parasitic_straight', 'parasitic load 0.1 A at 50 s, straight at 0.5 m/s',
                      'battery_eod', parasitic, 0.5, first_prediction_s=100.0,
                      prediction_every_s=600.0, paper='EOD 3.83 h (13 788 s)'),
        PrognosisCase('parasitic_mission', 'parasitic load 0.1 A at 50 s, the reference '
                      'mission at 0.5 m/s (future use = the rest of the plan)', 'battery_eod',
                      parasitic, 0.5, 'mission', first_prediction_s=100.0,
                      prediction_every_s=600.0, paper='EOD 3.83 h, short of waypoints 10 and 7'),
    ]
    for speed, target, paper in ((0.5, 'winding_overtemp:BL', 'over-temperature 1423 s'),
                                 (0.4, 'winding_overtemp:BL', 'over-temperature 4084 s'),
                                 (0.3, 'battery_eod', 'no over-temperature; EOD 6313 s')):
        out.append(PrognosisCase(
            f'friction_proportional_{speed:.1f}', f'BL friction x10 at 50 s, proportional '
            f'law, straight at {speed} m/s', target, friction(50.0), speed,
            first_prediction_s=60.0, prediction_every_s=100.0 if speed > 0.45 else 300.0,
            paper=paper))
    for speed, paper in ((0.5, 'EOD 4283 s'), (0.4, 'EOD 6004 s'), (0.3, 'EOD 8897 s')):
        out.append(PrognosisCase(
            f'friction_robust_{speed:.1f}', f'BL friction x10 at 50 s, friction-robust law, '
            f'straight at {speed} m/s', 'battery_eod', friction(50.0), speed,
            controller='friction_robust', first_prediction_s=60.0, prediction_every_s=300.0,
            paper=f'{paper}, no over-temperature'))
    return out


def _run(args):
    case, method = args
    from dataclasses import replace

    from k11_px.evaluation import run_case
    return run_case(replace(case, method=method))


def _in_bounds(result, alpha: float) -> str:
    """' (k of n; out at lambda ...)' for the median RULs of the predictions before the
    event, from lambda = 0.1 on."""
    import numpy as np

    from k11_px.metrics import alpha_lambda, profile
    pts = [p for p in result.points if p.t_s < result.true_event_s]
    if not pts:
        return ''
    al = alpha_lambda(profile(np.array([p.t_s for p in pts]),
                              np.array([p.rul_p50_s for p in pts]), result.true_event_s,
                              t_p_s=pts[0].t_s), alpha, 0.1)
    n, k = int(al.in_bounds.size), int(np.sum(al.in_bounds))
    out = ', '.join(f'{lam:.2f}' for lam, ok in zip(al.lambdas, al.in_bounds) if not ok)
    return f' ({k} of {n}' + (f'; out at λ {out})' if out else ')')


def _met(ok: bool) -> str:
    return 'met' if ok else 'not met'


def _fmt(x: float, digits: int = 0) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return '—'
    if math.isinf(x):
        return 'none' if x > 0 else '−inf'
    return f'{x:.{digits}f}'


def _write_results(path: str, results: list) -> None:
    """Each case's truth, first prediction and metrics as JSON (tools/paper.py reads it);
    no wall times, so that the same seed gives the same file."""
    import json

    def number(x: Optional[float]) -> Optional[float]:
        return float(x) if x is not None and math.isfinite(x) else None
    out = []
    for r in results:
        first = r.points[0] if r.points else None
        s = r.summary
        out.append({
            'case': r.case.name, 'description': r.case.description, 'event': r.case.event,
            'paper': r.case.paper, 'true_event_s': number(r.true_event_s),
            'true_events_s': {k: number(v) for k, v in sorted(r.true_events.items())},
            'first_prediction': None if first is None else {
                't_s': number(first.t_s), 'rul_p05_s': number(first.rul_p05_s),
                'rul_p50_s': number(first.rul_p50_s), 'rul_p95_s': number(first.rul_p95_s)},
            'predictions': len(r.points),
            'max_overtemp_probability': max(
                (v for p in r.points for k, v in p.probabilities
                 if k.startswith('winding_overtemp')), default=None),
            'metrics': None if s is None else {
                'alpha_lambda_005': bool(s.alpha_lambda_005),
                'alpha_lambda_020': bool(s.alpha_lambda_020),
                'ra_at_lambda': number(s.ra_at_lambda), 'cra': number(s.cra),
                'ph_005_s': number(s.ph_005_s)},
            'notes': list(r.notes)})
    with open(path, 'w', encoding='utf-8') as fh:
        json.dump(out, fh, indent=1, sort_keys=True)
        fh.write('\n')


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=os.path.join(ROOT, 'k11_px', 'docs', 'paper'))
    ap.add_argument('--jobs', type=int, default=2)
    ap.add_argument('--cases', default='', help='comma-separated case names; empty = all')
    ap.add_argument('--method', choices=('ut', 'mc'), default='ut')
    a = ap.parse_args(argv)
    from k11_px import plots

    chosen = cases()
    if a.cases:
        names = a.cases.split(',')
        unknown = sorted(set(names) - {c.name for c in chosen})
        if unknown:
            print(f'px_paper: unknown case(s) {unknown}; known: '
                  f'{", ".join(c.name for c in chosen)}', file=sys.stderr)
            return 2
        chosen = [c for c in chosen if c.name in names]
    os.makedirs(a.out, exist_ok=True)
    t0 = time.time()
    with ProcessPoolExecutor(max_workers=max(1, a.jobs)) as pool:
        results = list(pool.map(_run, [(c, a.method) for c in chosen]))
    wall = time.time() - t0
    rows: List[str] = []
    with open(os.path.join(a.out, 'predictions.csv'), 'w', newline='', encoding='utf-8') as fh:
        w = csv.writer(fh)
        w.writerow(['case', 'event', 'true_event_s', 't_s', 'rul_true_s', 'rul_p05_s',
                    'rul_p50_s', 'rul_p95_s', 'rul_mean_s', 'rul_std_s',
                    'probability_within_horizon', 'prediction_wall_s'])
        for r in results:
            for p in r.points:
                w.writerow([r.case.name, r.case.event, repr(r.true_event_s), repr(p.t_s),
                            repr(r.true_event_s - p.t_s), repr(p.rul_p05_s), repr(p.rul_p50_s),
                            repr(p.rul_p95_s), repr(p.rul_mean_s), repr(p.rul_std_s),
                            repr(p.probability_within_horizon), repr(p.wall_s)])
    _write_results(os.path.join(a.out, 'results.json'), results)
    lines = ["# The prognoser on the paper's figures", '',
             f'`./k11 exec python tools/px_paper.py --method {a.method}` '
             f'({len(results)} cases, {wall:.0f} s wall on this 2-core machine, '
             f'--jobs {a.jobs}). Each run is simulated with sensor noise (seed 1); the '
             'prognoser takes every 20 Hz sample; the oracle diagnosis (true fault, 5 % '
             '1-sigma) comes 1 s after the onset; predictions are scored on their median '
             'RUL against the true RUL of the same run (metrics: α-λ from λ = 0.1 with '
             'β = 0.5 of the mass, RA at λ = 0.1, CRA from λ = 0.1, prognostic horizon at '
             'α = 0.05, progpy\'s "first" rule). Times in s.', '',
             'The α-λ 0.05 column also gives how many predictions from λ = 0.1 on are in '
             'the ±5 % bounds, and the λ of those that are not: close to the event the '
             'bound shrinks to seconds (5 % of a 13 s RUL is 0.65 s), below what the '
             'estimate of an unmeasured winding temperature can give.', '',
             '| case | target | paper | truth (this run) | first prediction p50 [p5, p95] '
             '(true RUL) | α-λ 0.05 | α-λ 0.2 | RA(λ=0.1) | CRA | PH(0.05) | predictions, '
             'wall per prediction |', '|' + '---|' * 11]
    for r in results:
        pts = r.points
        first = pts[0] if pts else None
        s = r.summary
        mean_wall = sum(p.wall_s for p in pts) / len(pts) if pts else math.nan
        firsttext = (f'{_fmt(first.rul_p50_s)} [{_fmt(first.rul_p05_s)}, '
                     f'{_fmt(first.rul_p95_s)}] ({_fmt(r.true_event_s - first.t_s)}) '
                     f'at {first.t_s:.0f} s' if first else '—')
        truth = (f'{r.case.event} at {_fmt(r.true_event_s)}' if math.isfinite(r.true_event_s)
                 else f'no {r.case.event}')
        others = [f'{k} {_fmt(v)}' for k, v in sorted(r.true_events.items())
                  if k != r.case.event]
        if others:
            truth += ' (also ' + ', '.join(others) + ')'
        lines.append(
            f'| {r.case.name}: {r.case.description} | {r.case.event} | {r.case.paper} | '
            f'{truth} | {firsttext} | '
            + (f'{_met(s.alpha_lambda_005)}{_in_bounds(r, 0.05)} | '
               f'{_met(s.alpha_lambda_020)}{_in_bounds(r, 0.2)} | '
               f'{s.ra_at_lambda:.3f} | {s.cra:.3f} | {_fmt(s.ph_005_s)} | '
               if s is not None else '— | — | — | — | — | ')
            + f'{len(pts)}, {mean_wall:.2f} s |')
        if r.notes:
            rows.append(f'- {r.case.name}: ' + '; '.join(r.notes))
        # Over-temperature probability where the paper says "none" (0.3 m/s, robust law).
        ot = [max((v for k, v in p.probabilities if k.startswith('winding_overtemp')),
                  default=0.0) for p in pts]
        if 'no over-temperature' in r.case.paper and ot:
            rows.append(f'- {r.case.name}: highest predicted probability of a winding '
                        f'over-temperature within the horizon over its {len(ot)} '
                        f'predictions: {max(ot):.3f}')
        if pts and math.isfinite(r.true_event_s):
            before = [p for p in pts if p.t_s < r.true_event_s]
            if before:
                plots.rul_figure(os.path.join(a.out, f'rul_{r.case.name}.png'),
                                 [p.t_s for p in before], [p.rul_p50_s for p in before],
                                 r.true_event_s, [p.rul_p05_s for p in before],
                                 [p.rul_p95_s for p in before],
                                 title=f'{r.case.name}: {r.case.event} RUL (median, 5-95 %)')
    if rows:
        lines += ['', '## Notes', ''] + rows
    lines += ['', '## RUL plots', '']
    lines += [f'![{r.case.name}](rul_{r.case.name}.png)' for r in results
              if os.path.exists(os.path.join(a.out, f'rul_{r.case.name}.png'))]
    with open(os.path.join(a.out, 'report.md'), 'w', encoding='utf-8') as fh:
        fh.write('\n'.join(lines) + '\n')
    print('\n'.join(lines[:len(results) + 8]))
    print(f'px_paper: wrote {a.out} in {wall:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
