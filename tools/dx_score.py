#!/usr/bin/env python3
"""Score diagnosers with the DXC metrics on a scenario set, through the node graph.

Runs every scenario of the set through the mission runner (``python -m k11_runner``)
with the diagnosers side by side (each --dx is a package and executable, or one quoted
command line: a stranger's node runs unchanged; --oracle adds the ground-truth oracle), reads
their Diagnosis messages back, checks each stream against the Diagnosis contract,
and prints and saves (in --out) scorecard.md, scorecard.csv, one timing diagram
per scenario (timing_<scenario>.png), and the run folders (runs/<scenario>/).

    ./k11 dx-score --oracle --set paper
    ./k11 dx-score --dx k11_dx qed_node --dx "python3 my_dx.py" --set broad --jobs 2
    ./k11 dx-score --bags k11_bags/bags --dx k11_dx qed_node   # recorded runs, in lockstep
    ./k11 dx-score --dx "python3 k11_msgs/examples/minimal_dx.py" --no-sync --set paper
    ./k11 dx-score --dx k11_dx qed_node --scenario my_fault.yaml --scenario nominal

--scenario FILE (repeatable) scores scenario files (or the names of the installed
scenarios) directly, each validated as the mission runner validates it; with --set as
well, the set's scenarios and the files are scored together.

With --no-sync the diagnosers under test need not speak the sync point (plain rclpy
nodes on /k11/sensors, k11_msgs/README.md "Writing a diagnoser that plugs in"): each run
starts once every one of them has joined, and runs paced (--pace X, default 10x real
time) so they keep up; such runs are not bit-reproducible. The oracle stays synced.

With --bags DIR every bag folder of DIR is replayed in lockstep (bag_replay) into the
diagnosers instead of running the simulator, and scored against the ground truth the
bag carries (the faults of /k11/ground_truth active_faults): the same metrics, contract
checks and report (k11_dx/docs/SCORECARD.md, "On bags").

Exit codes: 0 scored (problems of a diagnoser are lines of the scorecard, not an
exit code); 1 a run could not be scored at all (see the problems); 2 bad options
or set file.
"""
from __future__ import annotations

import argparse
import datetime
import math
import os
import sys
from concurrent.futures import ThreadPoolExecutor
from typing import Optional, Sequence

TOOLS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(TOOLS)


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog='\n\n'.join(__doc__.split('\n\n')[1:]))
    p.add_argument('--dx', nargs='+', action='append', default=[], metavar='PKG EXE | CMD',
                   help='a diagnoser to score (repeatable): a package and executable, or one '
                        'quoted command line')
    p.add_argument('--oracle', nargs='?', type=float, const=0.0, default=None,
                   metavar='DELAY_S', help='also score the ground-truth oracle (k11_dx '
                                           'oracle_node), DELAY_S after onset (default 0)')
    p.add_argument('--set', default=None, help='paper | broad | double_fault | a set FILE '
                                               '(default: paper, unless --scenario is given)')
    p.add_argument('--scenario', action='append', default=[], metavar='FILE',
                   help='a scenario file (or the name of an installed scenario) to score '
                        '(repeatable; beside --set or instead of it)')
    p.add_argument('--bags', default=None, metavar='DIR',
                   help='score on the bags in DIR (each replayed in lockstep, truth from its '
                        '/k11/ground_truth) instead of a scenario set')
    p.add_argument('--out', default=None, help='output folder (default runs/dx-score_<set>_'
                                               '<time>); an existing one is refused unless '
                                               '--force')
    p.add_argument('--force', action='store_true', help='write into an existing --out')
    p.add_argument('--jobs', type=int, default=1, help='scenarios run at once (default 1)')
    p.add_argument('--max-sim-time', type=float, default=None,
                   help="cap every scenario's simulated time, s (default: the set's)")
    p.add_argument('--only', action='append', default=[], metavar='SCENARIO',
                   help='score only this scenario of the set (with --bags: this bag folder '
                        'name; repeatable)')
    p.add_argument('--domain-id', type=int, default=None,
                   help='first ROS domain id, 0-101 or 215-232 (scenario k uses the k-th '
                        'block of four valid ids after it; default derived from the process '
                        'id)')
    p.add_argument('--wall-timeout', type=float, default=1800.0,
                   help='wall time limit per scenario run, s')
    p.add_argument('--no-sync', action='store_true',
                   help='the diagnosers under test do not speak the sync point (no SyncAck): '
                        'each run waits until they have joined and is paced (--pace); not '
                        'bit-reproducible')
    p.add_argument('--lc-diagnosers', default='none', metavar='none|NAMES|all',
                   help='the diagnosers the locomotion controller acts on during the scored '
                        'runs: none (default: no diagnoser changes the plant, so no score '
                        'depends on who else is in the graph), one name (e.g. qed: its '
                        'diagnoses drive the controller for every diagnoser scored), or all')
    p.add_argument('--engine', choices=('auto', 'graph', 'inprocess'), default='auto',
                   help='how each scenario runs: auto (default) = in process when every '
                        'diagnoser is ours (QED, MMAE, the oracle) and neither --no-sync nor '
                        '--pace is given, else through the graph; the same records either '
                        'way (k11_inprocess/README.md)')
    p.add_argument('--pace', type=float, default=None, metavar='X',
                   help='simulated time at most X times real time (default: unlimited; with '
                        "--no-sync the runner's 10x)")
    return p.parse_args(argv)


def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    from k11_core.rover.scenario import scenario_from_mapping
    from k11_dx.scorecard import floor, metrics, records, report, runner, scenario_sets, validator
    from k11_runner.spec import valid_domain_id

    if not args.dx and args.oracle is None:
        print('dx_score: nothing to score: give --dx (repeatable) and/or --oracle',
              file=sys.stderr)
        return 2
    if args.jobs < 1 or (args.oracle is not None and not (math.isfinite(args.oracle)
                                                          and args.oracle >= 0.0)):
        print('dx_score: --jobs must be >= 1 and --oracle DELAY_S >= 0', file=sys.stderr)
        return 2
    if args.pace is not None and not args.pace > 0.0:
        print('dx_score: --pace must be > 0 (inf: unlimited)', file=sys.stderr)
        return 2
    if args.domain_id is not None and not valid_domain_id(args.domain_id):
        print(f'dx_score: --domain-id must be in 0-101 or 215-232 (ROS 2 on Linux), got '
              f'{args.domain_id}', file=sys.stderr)
        return 2
    if args.bags is not None and (args.set is not None or args.scenario):
        print('dx_score: --bags scores the bags of DIR: give it without --set or --scenario',
              file=sys.stderr)
        return 2
    if args.bags is not None and (args.no_sync or args.pace is not None):
        print('dx_score: --no-sync and --pace are for scenario sets: a bag is replayed in '
              'lockstep, which every diagnoser must acknowledge', file=sys.stderr)
        return 2
    if args.bags is not None:
        from k11_bags import runs
        from k11_dx.scorecard import bags as bag_score
        try:
            found = runs.find_bags(args.bags)
            pool_of = [bag_score.truth_from_bag(b) for b in found
                       if not args.only or b.name in args.only]
        except ValueError as exc:   # BagError is a ValueError: names the file
            print(f'dx_score: {exc}', file=sys.stderr)
            return 2
        set_name = f'bags_{os.path.basename(os.path.abspath(args.bags))}'
        set_description = (f'The recorded runs in {args.bags}, each replayed in lockstep into '
                           "the diagnosers; truth from the bags' /k11/ground_truth.")
        chosen = pool_of
        if args.max_sim_time is not None:   # replay only the first max_sim_time s of each
            for sc in chosen:
                sc.duration_s = min(sc.duration_s, sc.start_s + args.max_sim_time)
        missing = sorted(set(args.only) - {s.name for s in chosen})
        if missing or not chosen:
            print(f'dx_score: no bag {missing} in {args.bags} (it has '
                  f'{[b.name for b in found]})', file=sys.stderr)
            return 2
    else:
        try:
            sset = (scenario_sets.load_set(args.set or 'paper')
                    if args.set is not None or not args.scenario else None)
            files = [scenario_sets.scenario_from_file(path) for path in args.scenario]
        except ValueError as exc:
            print(f'dx_score: {exc}', file=sys.stderr)
            return 2
        pool_of = list(sset.scenarios) if sset is not None else []
        for path, sc in zip(args.scenario, files):
            if sc.name in {s.name for s in pool_of}:
                print(f"dx_score: --scenario {path}: scenario name '{sc.name}' is already "
                      'scored (another --scenario or the set has it)', file=sys.stderr)
                return 2
            pool_of.append(sc)
        if sset is not None and not files:
            set_name, set_description = sset.name, sset.description
        elif sset is None:
            set_name = 'files' if len(files) > 1 else files[0].name
            set_description = 'Scenario files: ' + ', '.join(args.scenario) + '.'
        else:
            set_name = f'{sset.name}+files'
            set_description = (sset.description + ' Also the scenario files: '
                               + ', '.join(args.scenario) + '.').strip()
        chosen = [s for s in pool_of if not args.only or s.name in args.only]
        missing = sorted(set(args.only) - {s.name for s in pool_of})
        if missing or not chosen:
            print(f"dx_score: no scenario {missing} in '{set_name}' (it has "
                  f"{[s.name for s in pool_of]})", file=sys.stderr)
            return 2
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    out = os.path.abspath(args.out or os.path.join(ROOT, 'runs', f'dx-score_{set_name}_{stamp}'))
    if os.path.exists(out) and not args.force:
        print(f'dx_score: {out} exists: choose another --out, or --force', file=sys.stderr)
        return 2
    os.makedirs(os.path.join(out, 'runs'), exist_ok=True)
    diagnosers = [d[0] if len(d) == 1 else d for d in args.dx]
    labels = runner.process_labels(diagnosers, args.oracle is not None)
    commands = [' '.join(d) if not isinstance(d, str) else d for d in diagnosers]
    commands += (['k11_dx oracle_node'] if args.oracle is not None else [])
    base_domain = args.domain_id if args.domain_id is not None else 1 + os.getpid() % 60
    domains = [d for d in range(233) if valid_domain_id(d)]

    def job_domain(k: int) -> int:
        """Scenario k's first domain: k blocks of four valid ids after the first (a retry
        on a busy one never meets another job's), wrapping over the valid ids."""
        return domains[(domains.index(base_domain) + 4 * k) % len(domains)]

    engine = args.engine
    if engine == 'auto':
        engine = runner.engine_for(diagnosers, args.no_sync, args.pace)
    if engine == 'inprocess' and args.bags is None and (args.no_sync or args.pace is not None):
        print('dx_score: --engine inprocess: --no-sync and --pace need the graph',
              file=sys.stderr)
        return 2
    print(f"dx-score: set '{set_name}' ({len(chosen)} scenario(s)), diagnosers "
          f"{', '.join(f'{lb} = {c}' for lb, c in zip(labels, commands))}; "
          f"{'bags' if args.bags is not None else 'engine ' + engine}; out {out}", flush=True)

    def one(k_sc):
        k, sc = k_sc
        if args.bags is not None:
            res = bag_score.replay_bag(sc, diagnosers, args.oracle,
                                       os.path.join(out, 'runs', sc.name),
                                       job_domain(k), args.wall_timeout,
                                       args.max_sim_time)
            print(f'  {sc.name}: replay exit {res.exit_code}, {len(res.records)} diagnoses, '
                  f'{res.wall_s:.0f} s wall', flush=True)
            return sc, res
        path = scenario_sets.write_scenario(sc, os.path.join(out, 'scenarios'))
        # Domains spaced so a retry on a busy one never meets another job's.
        res = runner.run_scenario(sc.name, path, os.path.join(out, 'runs', sc.name),
                                  diagnosers, args.oracle, job_domain(k),
                                  args.max_sim_time, args.wall_timeout,
                                  no_sync=args.no_sync, pace=args.pace,
                                  lc_diagnosers=args.lc_diagnosers, engine=engine)
        print(f'  {sc.name}: exit {res.exit_code}, {len(res.records)} diagnoses, '
              f'{res.wall_s:.0f} s wall', flush=True)
        return sc, res

    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        results = list(pool.map(one, enumerate(chosen)))

    scores, pngs, failed = [], {}, 0
    costs = {lb: report.ProcessCost(lb, c) for lb, c in zip(labels, commands)}
    for sc, res in results:
        by_name = records.by_diagnoser(res.records)
        if args.bags is not None:   # the bag's own end (its times need not start at 0)
            end_s = sc.duration_s
        else:
            end_s = res.sim_time_s if res.sim_time_s is not None else sc.duration_s
        expected = ['oracle'] if args.oracle is not None else []
        ms = metrics.score_all(by_name, sc.name, sc.faults, expected, end_s)
        contract = {name: validator.validate(recs, sc.sensor_rate_hz, end_s)
                    for name, recs in by_name.items()}
        problems = list(res.problems)
        dx_processes = len(labels) - (1 if args.oracle is not None else 0)
        others = [n for n in by_name if n != 'oracle' or args.oracle is None]
        if len(others) < dx_processes:
            problems.append(f'{dx_processes} diagnoser process(es) but only {len(others)} '
                            f'diagnoser name(s) published ({", ".join(others) or "none"})')
        if res.exit_code != 0 and not res.records:
            failed += 1
        try:
            fl = floor.cusum_floor(scenario_from_mapping(sc.mapping))
        except (ValueError, ArithmeticError) as exc:  # the floor is a yardstick: never fatal
            fl = None
            problems.append(f'CUSUM floor not computed: {exc}')
        scores.append(report.ScenarioScore(sc.name, sc.faults, ms, contract, problems, end_s,
                                           fl))
        for lb in labels:
            cost = costs[lb]
            cpu = (res.info.get('cpu_s') or {}).get(lb)
            mem = (res.info.get('peak_rss_mb') or {}).get(lb)
            if isinstance(cpu, (int, float)):
                cost.runs += 1
                cost.cpu_s.append(float(cpu))
                cost.sim_s.append(float(res.info.get('sim_time_s') or 0.0))
            if isinstance(mem, (int, float)):
                cost.peak_mb.append(float(mem))
        png = f'timing_{sc.name}.png'
        try:
            report.timing_diagram(os.path.join(out, png), sc.name, sc.faults, by_name, end_s)
            pngs[sc.name] = png
        except Exception as exc:  # noqa: BLE001 - a plot never costs the scorecard
            problems.append(f'timing diagram not drawn: {exc}')
    follows = None if args.bags is not None else args.lc_diagnosers
    text = report.markdown(set_name, set_description, scores, list(costs.values()), pngs,
                           controller_follows=follows,
                           engine='graph' if args.bags is not None else engine)
    with open(os.path.join(out, 'scorecard.md'), 'w', encoding='utf-8') as handle:
        handle.write(text)
    with open(os.path.join(out, 'scorecard.csv'), 'w', encoding='utf-8') as handle:
        handle.write(report.csv_text(scores))
    print(text)
    print(f'dx-score: {out}/scorecard.md, scorecard.csv, {len(pngs)} timing diagram(s), runs/')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
