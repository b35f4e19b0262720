"""Per-sample cost of the MMAE diagnoser in process: median and p99 in us.

    ./k11 exec python k11_dx/benchmarks/bench_mmae.py [--duration 300] [--fault parasitic_load]

The stream is generated first (not timed), then each update() is timed alone.
"""
from __future__ import annotations

import argparse

import numpy as np

from k11_core.faults import FaultInjection
from k11_core.stream import mission_stream, per_sample_cost_us
from k11_dx.mmae import MmaeDiagnoser


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--duration', type=float, default=300.0, help='simulated s')
    ap.add_argument('--fault', default='', help='fault id injected at 50 s (default none)')
    ap.add_argument('--magnitude', type=float, default=0.1)
    ap.add_argument('--seed', type=int, default=1)
    a = ap.parse_args()
    faults = [FaultInjection.checked(a.fault, a.magnitude, 50.0)] if a.fault else []
    samples = list(mission_stream(faults=faults, seed=a.seed, duration_s=a.duration))
    dx = MmaeDiagnoser()
    us = per_sample_cost_us(dx, samples)
    print(f'mmae: {len(samples)} samples, per sample median {np.median(us):.0f} us, '
          f'p99 {np.percentile(us, 99):.0f} us, max {us.max():.0f} us; '
          f'final status {dx.state().status_name}')


if __name__ == '__main__':
    main()
