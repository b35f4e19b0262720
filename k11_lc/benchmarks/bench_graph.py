#!/usr/bin/env python3
"""Benchmark: the reference mission through the node graph vs the same loop in one process.

Runs the first --sim-time simulated seconds of the reference mission (nominal
scenario) twice:

1. in-process: k11_core Simulator + LocomotionController in one Python loop
   (20 Hz sensors, the same plan), no ROS — "the simulator alone";
2. through the graph: tools/run_mission.py (k11_sim lockstep + k11_lc + the
   recorder, three processes, DDS on loopback).

and prints both real-time factors and their ratio. Use --sim-time 0 for the
whole mission (about 4.3 h simulated).

    ./k11 exec python k11_lc/benchmarks/bench_graph.py --sim-time 1200
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

from k11_core.lc import LocomotionController, plan_from_mission
from k11_core.mission import load_reference_mission, shortest_open_tour
from k11_core.rover import RoverParameters, Simulator

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def in_process(sim_time_s):
    p = RoverParameters.default()
    mission = load_reference_mission()
    _, order = shortest_open_tour(mission)
    sim = Simulator(p, seed=1)
    lc = LocomotionController.from_rover_parameters(p)
    lc.set_plan(plan_from_mission(mission, order, mission.cruise_speed_m_s))
    start = time.perf_counter()
    while sim_time_s <= 0 or sim.t_s < sim_time_s:
        command, status = lc.step(sim.sensors(), sim.t_s)
        if status.state == 'finished' or sim.eol_events:
            break
        sim.step(command, 0.05)
    return sim.t_s, time.perf_counter() - start


def through_graph(sim_time_s):
    out = tempfile.mkdtemp(prefix='k11-bench-graph-')
    cmd = [sys.executable, os.path.join(ROOT, 'tools', 'run_mission.py'), '--out', out,
           '--quiet', '--domain-id', str(60 + os.getpid() % 30)]
    if sim_time_s > 0:
        cmd += ['--max-sim-time', str(sim_time_s)]
    start = time.perf_counter()
    result = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(result.stdout + result.stderr)
    simulated = float(re.search(r'sim time:\s+([\d.]+) s', result.stdout).group(1))
    return simulated, wall


def main():
    ap = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    ap.add_argument('--sim-time', type=float, default=1200.0,
                    help='simulated seconds to run (0 = the whole mission)')
    args = ap.parse_args()
    t_in, wall_in = in_process(args.sim_time)
    t_graph, wall_graph = through_graph(args.sim_time)
    rtf_in, rtf_graph = t_in / wall_in, t_graph / wall_graph
    print(f'in-process (Simulator + LocomotionController): {t_in:.0f} s simulated in '
          f'{wall_in:.1f} s wall = {rtf_in:.0f}x real time')
    print(f'through the graph (k11_sim + k11_lc + recorder): {t_graph:.0f} s simulated in '
          f'{wall_graph:.1f} s wall (process start-up included) = {rtf_graph:.0f}x real time')
    print(f'graph / in-process wall time per simulated second: {rtf_in / rtf_graph:.1f}x slower')


if __name__ == '__main__':
    main()
