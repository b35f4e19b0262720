"""Per-sample cost of QedDiagnoser.update, in process (goal: median <= 200 us).

The stream is generated first (simulator + controller are not timed), then each
sample's update is timed with perf_counter_ns, the first 200 samples (start-up: the
compiled kernels load, the windows fill) left out. Beside each update the same loop
times a fixed reference workload on the same sample (``SensorReading.copy()``: a dozen
small numpy copies, the kind of work a Python diagnoser does per sample): on this
shared machine both slow down together, so the ratio QED / reference is the steadier
figure. ``--repeat N`` runs N fresh diagnosers over the same stream and prints the range.
Usage:
    ./k11 exec python k11_dx/benchmarks/bench_qed.py [--duration-s 300] [--seed 1]
        [--fault motor_friction:BL,10,50] [--repeat 5]
"""
from __future__ import annotations

import argparse
import time
from typing import List, Sequence, Tuple

import numpy as np

from k11_core.faults import FaultInjection
from k11_core.stream import Sample, mission_stream
from k11_dx.qed import QedDiagnoser

GOAL_MEDIAN_US = 200.0
WARM_UP = 200


def timed_run(samples: Sequence[Sample]) -> Tuple[np.ndarray, np.ndarray, QedDiagnoser]:
    """(QED update us, reference us) per sample, interleaved, and the diagnoser."""
    dx = QedDiagnoser()
    cost = np.empty(len(samples))
    ref = np.empty(len(samples))
    clock = time.perf_counter_ns
    for k, s in enumerate(samples):
        t0 = clock()
        dx.update(s.reading, s.command_rad_s)
        t1 = clock()
        s.reading.copy()
        t2 = clock()
        cost[k] = (t1 - t0) * 1e-3
        ref[k] = (t2 - t1) * 1e-3
    return cost, ref, dx


def _range(values: List[float]) -> str:
    return f'{min(values):.1f}-{max(values):.1f}' if len(values) > 1 else f'{values[0]:.1f}'


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration-s', type=float, default=300.0)
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--fault', default='', help='id,magnitude,onset_s (optional)')
    ap.add_argument('--repeat', type=int, default=1, help='runs over the same stream')
    a = ap.parse_args()
    if a.repeat < 1:
        ap.error('--repeat must be >= 1')
    faults = []
    if a.fault:
        fid, mag, onset = a.fault.split(',')
        faults = [FaultInjection.checked(fid, float(mag), float(onset))]
    samples = list(mission_stream(faults=faults, seed=a.seed, duration_s=a.duration_s))
    if len(samples) <= 2 * WARM_UP:
        ap.error(f'--duration-s too short: {len(samples)} samples, need > {2 * WARM_UP}')
    label = f'{a.duration_s:.0f} s, seed {a.seed}{", " + a.fault if a.fault else ""}'
    medians, p99s, ratios = [], [], []
    for run in range(a.repeat):
        cost, ref, dx = timed_run(samples)
        warm, warm_ref = cost[WARM_UP:], ref[WARM_UP:]
        med, p99 = float(np.median(warm)), float(np.percentile(warm, 99))
        ratio = med / float(np.median(warm_ref))
        medians.append(med)
        p99s.append(p99)
        ratios.append(ratio)
        print(f'run {run + 1}: QED update over {warm.size} samples ({label}): median '
              f'{med:.1f} us, p99 {p99:.1f} us, max {warm.max():.0f} us; reference '
              f'median {np.median(warm_ref):.1f} us (QED = {ratio:.2f} x reference); '
              f'final status {dx.state().status_name}')
    verdict = 'meets' if max(medians) <= GOAL_MEDIAN_US else 'MISSES'
    print(f'QED over {a.repeat} run(s): median {_range(medians)} us, p99 {_range(p99s)} us, '
          f'{_range(ratios)} x reference; {verdict} the {GOAL_MEDIAN_US:.0f} us median goal')


if __name__ == '__main__':
    main()
