"""Per-sample cost of QedDiagnoser.update, in process (goal: median <= 200 us).

The stream is generated first (simulator + controller are not timed), then each
sample's update is timed with perf_counter_ns. Usage:
    ./k11 exec python k11_dx/benchmarks/bench_qed.py [--duration-s 300] [--seed 1]
        [--fault motor_friction:BL,10,50]
"""
from __future__ import annotations

import argparse

import numpy as np

from k11_core.faults import FaultInjection
from k11_dx.qed import QedDiagnoser
from k11_dx.stream import mission_stream, per_sample_cost_us


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration-s', type=float, default=300.0)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--fault', default='', help='id,magnitude,onset_s (optional)')
    a = ap.parse_args()
    faults = []
    if a.fault:
        fid, mag, onset = a.fault.split(',')
        faults = [FaultInjection.checked(fid, float(mag), float(onset))]
    samples = list(mission_stream(faults=faults, seed=a.seed, duration_s=a.duration_s))
    dx = QedDiagnoser()
    dt = per_sample_cost_us(dx, samples)
    warm = dt[200:] if dt.size > 400 else dt
    print(f'QED update: {warm.size} samples ({a.duration_s:.0f} s, seed {a.seed}'
          f'{", " + a.fault if a.fault else ""}): median {np.median(warm):.1f} us, '
          f'p99 {np.percentile(warm, 99):.1f} us, max {warm.max():.0f} us; '
          f'final status {dx.state().status_name}')


if __name__ == '__main__':
    main()
