#!/usr/bin/env python3
"""Benchmark: one run through the graph and in process, the CPU budget per node, in one run.

Runs the same spec (default: the whole loop on the parasitic-load scenario for
--sim-time simulated seconds; --no-loop: the bare graph, the simulator and the
controller) with both engines, --repeat times in turn (the order alternating), and prints

* per engine: wall time, real-time factor (simulated s per wall s), and the graph's wall
  over the in-process engine's for the same round (the like-for-like figure on a shared
  machine);
* with --bare, the bare graph (simulator + controller + recorder) in the same rounds, and
  the loop's wall over the bare graph's (the issue's loop-to-bare ratio, goal <= 1.5);
* whether the two gave the same records (run.npz and the three .jsonl files, byte for
  byte);
* **the CPU budget per node**: for each process of the graph, CPU ms per simulated second,
  split into the algorithm (the node's cores on the same data, measured in process:
  ``run_info.json`` ``cpu_s`` of the in-process run) and the rest (the process's CPU
  through the graph minus its algorithm: deserialisation, executor, conversions, sync,
  logging, start-up), and rest/algorithm (the goal: <= 1 for every node).

    ./k11 exec python k11_inprocess/benchmarks/bench_engines.py --sim-time 1800 --repeat 2
    ./k11 exec python k11_inprocess/benchmarks/bench_engines.py --sim-time 0   # whole mission

Figures and their ranges over several runs: docs/BENCHMARKS.md.
"""
import argparse
import filecmp
import json
import os
import statistics
import subprocess
import sys
import tempfile

RECORDS = ('run.npz', 'diagnoses.jsonl', 'prognoses.jsonl', 'plans.jsonl')
# graph process label -> the in-process cores that are its algorithm
CORES = {'sim_lc': ('k11_sim', 'k11_lc'), 'k11_dx': ('k11_dx',),
         'k11_px': ('k11_px/estimator', 'k11_px/predictor'), 'k11_dm': ('k11_dm',),
         'k11_recorder': ('k11_recorder',)}


def one_run(engine, args, domain_id, where, bare=False):
    out = os.path.join(where, f'{engine}' + ('_bare' if bare else ''))
    cmd = [sys.executable, '-m', 'k11_runner', '--engine', engine, '--out', out, '--quiet',
           '--scenario', args.scenario, '--domain-id', str(domain_id),
           '--wall-timeout', '7200']
    if args.sim_time > 0:
        cmd += ['--max-sim-time', str(args.sim_time)]
    if args.no_loop or bare:
        cmd.append('--no-loop')
    result = subprocess.run(cmd, capture_output=True, text=True)
    if result.returncode != 0:
        sys.exit(f'{engine} run failed ({result.returncode}): {result.stderr.strip()[-400:]}')
    with open(os.path.join(out, 'run_info.json')) as f:
        info = json.load(f)
    return out, info


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--sim-time', type=float, default=1800.0,
                    help='simulated seconds (0 = the whole scenario)')
    ap.add_argument('--scenario', default='parasitic_load')
    ap.add_argument('--no-loop', action='store_true', help='the bare graph')
    ap.add_argument('--repeat', type=int, default=1)
    ap.add_argument('--bare', action='store_true',
                    help='also the bare graph each round: the loop / bare wall ratio')
    ap.add_argument('--domain-id', type=int, default=1 + os.getpid() % 100)
    args = ap.parse_args()
    rows = {'graph': [], 'inprocess': []}
    ratios, same, budgets, bare_ratios = [], [], [], []
    for k in range(args.repeat):
        order = ('graph', 'inprocess') if k % 2 == 0 else ('inprocess', 'graph')
        with tempfile.TemporaryDirectory(prefix='k11-bench-engines-') as where:
            done = {}
            for engine in order:
                done[engine] = one_run(engine, args, args.domain_id, where)
            if args.bare and not args.no_loop:
                _, b = one_run('graph', args, args.domain_id, where, bare=True)
                bare_ratios.append(done['graph'][1]['wall_time_s'] / b['wall_time_s'])
            (g_out, g), (p_out, p) = done['graph'], done['inprocess']
            same.append(all(filecmp.cmp(os.path.join(g_out, f), os.path.join(p_out, f),
                                        shallow=False) for f in RECORDS))
        for engine, info in (('graph', g), ('inprocess', p)):
            rows[engine].append((info['wall_time_s'], info['sim_time_s']))
        ratios.append(g['wall_time_s'] / p['wall_time_s'])
        sim_s = p['sim_time_s']
        budget = {}
        for label, cores in CORES.items():
            graph_cpu = g['cpu_s'].get(label)
            if graph_cpu is None:
                continue
            algorithm = sum(p['cpu_s'].get(c, 0.0) for c in cores)
            budget[label] = (1e3 * graph_cpu / sim_s, 1e3 * algorithm / sim_s)
        budgets.append(budget)
    what = 'bare graph' if args.no_loop else 'whole loop'
    print(f'{what}, scenario {args.scenario}, {rows["inprocess"][0][1]:.0f} s simulated, '
          f'{args.repeat} round(s)')
    for engine, values in rows.items():
        walls = [w for w, _ in values]
        rtf = [s / w for w, s in values]
        print(f'  {engine:<10} wall {min(walls):8.1f}-{max(walls):8.1f} s   real-time factor '
              f'{min(rtf):7.0f}-{max(rtf):7.0f}x')
    print(f'  graph / in-process wall, per round: {", ".join(f"{r:.1f}" for r in ratios)} '
          f'(median {statistics.median(ratios):.1f})')
    if bare_ratios:
        print(f'  loop / bare graph wall, per round: '
              f'{", ".join(f"{r:.2f}" for r in bare_ratios)} (goal <= 1.5)')
    print(f'  same records (run.npz, diagnoses, prognoses, plans): '
          f'{", ".join("yes" if s else "NO" for s in same)}')
    print('  CPU budget per node, ms per simulated s (last round): graph process = algorithm '
          '+ rest')
    for label, (graph_ms, algorithm_ms) in budgets[-1].items():
        rest = graph_ms - algorithm_ms
        ratio = rest / algorithm_ms if algorithm_ms > 0 else float('inf')
        print(f'    {label:<13} {graph_ms:7.2f} = {algorithm_ms:7.2f} + {rest:7.2f}   rest/'
              f'algorithm {ratio:6.1f}' + ('' if ratio <= 1.0 else '   (goal <= 1: not met)'))
    total_g = sum(v[0] for v in budgets[-1].values())
    total_a = sum(v[1] for v in budgets[-1].values())
    print(f'    {"all":<13} {total_g:7.2f} = {total_a:7.2f} + {total_g - total_a:7.2f}')
    if not all(same):
        sys.exit('the engines gave different records')


if __name__ == '__main__':
    main()
