#!/usr/bin/env python3
"""The decision maker on the paper's Fig. 11 scenarios: the chosen plan and the
reward-energy Pareto set of each, with a plot per scenario.

    ./k11 exec python tools/dm_paper.py [--out k11_dm/docs/fig11] [--points 8]

Each scenario is the reference mission from w0 with the rover cost model under the
scenario's fault (as the decision maker has it once the diagnosis is IDENTIFIED) and the
control law: ``k11_dm.problem.reference_problem``; plans with ``planner.plan`` (exact
solver, epsilon-constraint sweep of the energy budget). Writes report.md and
pareto_<scenario>.png. Deterministic: two runs give the same tables.
"""
from __future__ import annotations

import argparse
import os
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

SCENARIOS = (
    ('nominal', (), 'proportional', 'every waypoint'),
    ('parasitic_load', (('parasitic_load', 0.1),), 'proportional',
     'drop 9 and 4: {1, 6, 3, 5, 2, 8, 10, 7}'),
    ('friction_proportional', (('motor_friction:BL', 10.0),), 'proportional',
     '0.5 m/s nothing; 0.4 m/s {3, 6}; 0.3 m/s {7}: 0.3 m/s chosen'),
    ('friction_robust', (('motor_friction:BL', 10.0),), 'friction_robust',
     'longer plans at each speed; 0.3 m/s chosen (time not constrained)'),
)


def _plot(path, name, result, per_speed):
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4.2), dpi=100)
    try:
        pts = sorted(result.pareto, key=lambda p: p.energy_j)
        ax.plot([p.energy_j / 3600 for p in pts], [p.reward for p in pts], 'o-',
                color='tab:blue', label='Pareto set (reward vs energy)')
        for speed, r in per_speed:
            if r.goal_ids:
                ax.plot(r.energy_j / 3600, r.reward, 's', ms=7, mfc='none',
                        label=f'best at {speed:g} m/s only')
        ax.plot(result.energy_j / 3600, result.reward, '*', ms=14, color='tab:red',
                label=f'chosen: {list(result.goal_ids)}')
        ax.set_xlabel('predicted battery energy (Wh)')
        ax.set_ylabel('reward')
        ax.set_title(f'{name}: plans on the reference mission')
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(path)
    finally:
        plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--out', default=os.path.join(ROOT, 'k11_dm', 'docs', 'fig11'))
    ap.add_argument('--points', type=int, default=8, help='epsilon-sweep solves')
    a = ap.parse_args(argv)
    if a.points < 0:
        ap.error('--points must be >= 0')
    from k11_dm.planner import plan
    from k11_dm.problem import reference_problem

    os.makedirs(a.out, exist_ok=True)
    lines = ["# The decision maker on the paper's Fig. 11 scenarios", '',
             f'`./k11 exec python tools/dm_paper.py --points {a.points}`: the reference '
             'mission from w0, the rover cost model under the diagnosed fault and the '
             'control law, 5 % energy margin, 5 K thermal margin, no time limit; exact '
             'solver. "Best at v only": every leg at that speed. Energy in Wh.', '',
             '| scenario | best at 0.5 m/s only | 0.4 m/s only | 0.3 m/s only | chosen '
             '(most reward, then least energy) | Pareto set (reward @ Wh) | paper | solve s |',
             '|---|---|---|---|---|---|---|---|']
    for name, faults, law, paper in SCENARIOS:
        t0 = time.perf_counter()
        full = plan(reference_problem(faults=faults, control_law=law), 'exact',
                    pareto_points=a.points)
        wall = time.perf_counter() - t0
        per = []
        for v in (0.5, 0.4, 0.3):
            per.append((v, plan(reference_problem(faults=faults, control_law=law,
                                                  speeds_m_s=(v,)), 'exact', pareto_points=0)))

        def cell(r):
            return (f'{list(r.goal_ids)}, {r.reward:g}' if r.goal_ids else 'nothing')
        front = ', '.join(f'{p.reward:g} @ {p.energy_j / 3600:.1f}'
                          for p in sorted(full.pareto, key=lambda p: p.energy_j))
        lines.append(f'| {name} | ' + ' | '.join(cell(r) for _, r in per)
                     + f' | {list(full.goal_ids)} at {sorted(set(full.leg_speeds_m_s))} m/s, '
                       f'{full.reward:g}, {full.energy_j / 3600:.1f} Wh | {front} | {paper} | '
                       f'{wall:.2f} |')
        _plot(os.path.join(a.out, f'pareto_{name}.png'), name, full, per)
    lines += ['', 'The cell-1 voltage-bias scenario is a sensor fault: the cost model is '
              'unchanged and the decision maker keeps its plan (`test_decision_core.py::'
              'test_a_sensor_fault_does_not_replan`).', '']
    lines += [f'![{n}](pareto_{n}.png)' for n, *_ in SCENARIOS]
    with open(os.path.join(a.out, 'report.md'), 'w', encoding='utf-8') as fh:
        fh.write('\n'.join(lines) + '\n')
    print('\n'.join(lines[:len(SCENARIOS) + 8]))
    print(f'dm_paper: wrote {a.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
