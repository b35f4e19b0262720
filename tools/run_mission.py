#!/usr/bin/env python3
"""Run a K11 mission through the node graph and leave a run folder behind.

Starts the simulator (k11_sim, lockstep: as fast as the controller allows, on
/clock) and the locomotion controller (k11_lc, use_sim_time) as real
processes, publishes the mission goals and the plan, records ground truth and
the controller's estimate, shows progress, and stops at mission end, at the
first end-of-life event (eqs. 41-45: the rover cannot be operated past it), or
at --max-sim-time. The run folder gets:

    mission.png   traverse (truth vs estimate, waypoints, reward) and battery
                  voltage, SOC, currents, winding temperatures over time
    summary.txt   the one-screen summary (also printed)
    run.npz       the record (k11_core.report.RunRecord.load)
    logs/         each node's log

Until the decision maker exists, the plan is the exact shortest open tour
through every goal at the cruise speed.
"""
import argparse
import datetime
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import rclpy
from k11_conversions import topics
from k11_conversions.convert import seconds_to_time, time_to_seconds
from k11_core.mission import load_mission, shortest_open_tour, REFERENCE_MISSION_PATH
from k11_core.report import COLUMN, RunRecord, plot_run, samples_row, summary_text
from k11_core.rover import load_scenario
from k11_core.rover.scenario import scenario_dir
from k11_core.timing import PeriodicGate
from k11_msgs.msg import (Diagnosis, FaultCandidate, GroundTruth, MissionProgress, Waypoint,
                          WaypointList)
from nav_msgs.msg import Odometry
from rclpy.executors import ExternalShutdownException

RECORD_PERIOD_S = 1.0  # simulated s between recorded samples (plots, summary)
ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--scenario', default='nominal',
                   help='scenario YAML file, or the name of one in '
                        'src/k11_core/k11_core/data/scenarios (default: nominal)')
    p.add_argument('--mission', default=REFERENCE_MISSION_PATH, help='mission YAML file')
    p.add_argument('--speed', type=float, default=None,
                   help='cruise speed, m/s (default: the mission file\'s)')
    p.add_argument('--controller', choices=('auto', 'proportional'), default='auto',
                   help='locomotion control law (auto = friction-robust when a friction '
                        'fault is identified)')
    p.add_argument('--max-sim-time', type=float, default=30000.0,
                   help='stop after this much simulated time, s')
    p.add_argument('--out', default=None, help='run folder (default runs/<time>_<scenario>)')
    p.add_argument('--domain-id', type=int,
                   default=int(os.environ.get('ROS_DOMAIN_ID', 1 + os.getpid() % 100)),
                   help='ROS_DOMAIN_ID of the run (default: $ROS_DOMAIN_ID, else one derived '
                        'from the process id, so concurrent runs do not meet)')
    p.add_argument('--wall-timeout', type=float, default=3600.0,
                   help='give up after this much wall time, s')
    p.add_argument('--oracle-diagnosis', type=float, default=None, metavar='DELAY_S',
                   help='publish a perfect diagnosis (the simulator\'s true faults, status '
                        'IDENTIFIED, diagnoser "oracle") DELAY_S after each onset; isolates '
                        'LC/PX/DM evaluation from diagnosis errors (default: off)')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    return p.parse_args(argv)


def scenario_path(name_or_path):
    if os.path.isfile(name_or_path):
        return os.path.abspath(name_or_path)
    candidate = os.path.join(scenario_dir(), f'{name_or_path}.yaml')
    if os.path.isfile(candidate):
        return candidate
    known = sorted(f[:-5] for f in os.listdir(scenario_dir()) if f.endswith('.yaml'))
    raise SystemExit(f"unknown scenario '{name_or_path}': not a file, and not one of {known}")


def start_process(package, executable, parameters, log_dir, env):
    cmd = [os.path.join(ROOT, 'install', package, 'lib', package, executable), '--ros-args']
    for name, value in parameters.items():
        value = ('true' if value else 'false') if isinstance(value, bool) else value
        cmd += ['-p', f'{name}:={value}']
    log = open(os.path.join(log_dir, f'{package}.log'), 'w', encoding='utf-8')
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env)


def stop_process(proc):
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class OracleDiagnoser:
    """A perfect diagnoser from ground truth, for evaluating the rest of the graph."""

    def __init__(self, node, delay_s):
        self.delay_s = delay_s
        self.published = ()
        self.pub = node.create_publisher(Diagnosis, topics.DIAGNOSIS, topics.LATCHED_QOS)

    def update(self, truth_msg):
        t_s = time_to_seconds(truth_msg.header.stamp)
        known = tuple(sorted((f.fault_id, f.final_magnitude, f.onset_time_s)
                             for f in truth_msg.active_faults
                             if f.onset_time_s + self.delay_s <= t_s))
        if known == self.published:
            return
        self.published = known
        msg = Diagnosis(diagnoser='oracle', status=Diagnosis.STATUS_IDENTIFIED if known
                        else Diagnosis.STATUS_NOMINAL)
        msg.header.stamp = truth_msg.header.stamp
        if known:
            first = min(onset for _, _, onset in known) + self.delay_s
            msg.detection_time = seconds_to_time(first)
            msg.isolation_time = seconds_to_time(first)
        for fault_id, magnitude, _ in known:
            msg.candidates.append(FaultCandidate(fault_id=fault_id, magnitude=magnitude,
                                                 magnitude_std=0.0, weight=1.0 / len(known)))
        self.pub.publish(msg)


class Recorder:
    """Collects what the run did from the graph (runs in this process)."""

    def __init__(self, node, oracle=None):
        self.oracle = oracle
        self.rows = []
        self.row_gate = PeriodicGate(RECORD_PERIOD_S)
        self.reached = []
        self.eol_events = []
        self.faults = {}
        self.progress = None
        self.estimates = {}
        self.truth = None
        node.create_subscription(GroundTruth, topics.GROUND_TRUTH, self.on_truth,
                                 topics.STREAM_QOS)
        # The estimate from the controller's decimated odometry mirror, not the
        # 20 Hz VehicleState stream: the recorder only needs it at the truth rate.
        node.create_subscription(Odometry, topics.STD_ODOM_ESTIMATE, self.on_state,
                                 topics.MIRROR_QOS)
        node.create_subscription(MissionProgress, topics.MISSION_PROGRESS, self.on_progress,
                                 topics.LATCHED_QOS)

    def on_state(self, msg):
        q = msg.pose.pose.orientation
        # Keyed by the sensor stamp it answers: the estimate of time t arrives after
        # the truth of time t, so rows are joined by stamp when the run ends.
        self.estimates[round(time_to_seconds(msg.header.stamp), 3)] = (
            msg.pose.pose.position.x, msg.pose.pose.position.y, 2.0 * math.atan2(q.z, q.w))

    def samples(self):
        """The recorded rows with the controller's estimate of the same instant."""
        rows = np.array(self.rows)
        cols = [COLUMN['est_x_m'], COLUMN['est_y_m'], COLUMN['est_theta_rad']]
        for row in rows:
            row[cols] = self.estimates.get(round(row[COLUMN['t_s']], 3), (math.nan,) * 3)
        return rows

    def on_progress(self, msg):
        self.progress = msg
        self.reached = list(zip((int(i) for i in msg.reached_ids),
                                (float(t) for t in msg.reached_times_s)))

    def on_truth(self, msg):
        self.truth = msg
        if self.oracle is not None:
            self.oracle.update(msg)
        self.eol_events = [(e.event, e.time_s, e.detail) for e in msg.eol_events]
        for f in msg.active_faults:
            self.faults[f.fault_id] = (f.fault_id, f.final_magnitude, f.onset_time_s)
        t_s = time_to_seconds(msg.header.stamp)
        if not self.row_gate.due(t_s):
            return
        half = len(msg.cell_soc) // 2
        values = {
            't_s': t_s, 'x_m': msg.x_m, 'y_m': msg.y_m,
            'theta_rad': msg.theta_rad, 'v_m_s': msg.v_m_s,
            'est_x_m': math.nan, 'est_y_m': math.nan, 'est_theta_rad': math.nan,  # joined later
            'bus_voltage_v': msg.bus_voltage_v,
            'min_cell_voltage_v': float(np.min(msg.cell_voltage_v)),
            'soc_a': float(np.mean(msg.cell_soc[:half])),
            'soc_b': float(np.mean(msg.cell_soc[half:])),
            'bus_current_a': msg.bus_current_a, 'parasitic_current_a': msg.parasitic_current_a,
        }
        for k, w in enumerate(('FL', 'FR', 'BL', 'BR')):
            values[f'motor_current_{w}_a'] = msg.battery_side_current_a[k]
            values[f'winding_temp_{w}_degc'] = msg.winding_temp_degc[k]
            values[f'surface_temp_{w}_degc'] = msg.surface_temp_degc[k]
        self.rows.append(samples_row(values))


def plan_message(mission, order, speed, plan_id):
    msg = WaypointList(ordered=True, plan_id=plan_id, planner='mission_runner/shortest_tour')
    msg.header.frame_id = 'map'
    for wid in order:
        w = mission.waypoint(wid)
        msg.waypoints.append(Waypoint(id=w.id, x_m=w.x_m, y_m=w.y_m, reward=float(w.reward)))
    msg.leg_speed_m_s = [float(speed)] * len(order)
    msg.predicted_reward = float(sum(mission.waypoint(i).reward for i in order))
    for name in ('predicted_energy_j', 'predicted_duration_s', 'predicted_health_margin_s'):
        setattr(msg, name, math.nan)
    return msg


def goals_message(mission):
    msg = WaypointList(ordered=False, plan_id=0, planner='mission_file')
    msg.header.frame_id = 'map'
    for w in mission.waypoints:
        msg.waypoints.append(Waypoint(id=w.id, x_m=w.x_m, y_m=w.y_m, reward=float(w.reward)))
    for name in ('predicted_reward', 'predicted_energy_j', 'predicted_duration_s',
                 'predicted_health_margin_s'):
        setattr(msg, name, math.nan)
    return msg


def main(argv=None):
    args = parse_args(sys.argv[1:] if argv is None else argv)
    scenario_file = scenario_path(args.scenario)
    scenario = load_scenario(scenario_file)
    mission = load_mission(args.mission)
    speed = args.speed if args.speed is not None else mission.cruise_speed_m_s
    tour_m, order = shortest_open_tour(mission)
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    out = args.out or os.path.join(ROOT, 'runs', f'{stamp}_{scenario.name}')
    log_dir = os.path.join(out, 'logs')
    os.makedirs(log_dir, exist_ok=True)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    os.environ.update(env)
    print(f"K11 mission '{mission.name}' ({len(mission.waypoints)} goals, tour {tour_m:.0f} m), "
          f"scenario '{scenario.name}', {speed:g} m/s, controller {args.controller}; "
          f'ROS domain {args.domain_id}; run folder {out}', flush=True)

    rclpy.init(domain_id=args.domain_id)
    node = rclpy.create_node('k11_mission_runner')
    oracle = (OracleDiagnoser(node, args.oracle_diagnosis)
              if args.oracle_diagnosis is not None else None)
    recorder = Recorder(node, oracle)
    pub_plan = node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
    pub_goals = node.create_publisher(WaypointList, topics.MISSION_GOALS, topics.LATCHED_QOS)
    pub_goals.publish(goals_message(mission))
    pub_plan.publish(plan_message(mission, order, speed, plan_id=1))

    processes = {
        'lc': start_process('k11_lc', 'lc_node', {
            'use_sim_time': True, 'controller': args.controller,
            'odometry_period_s': 1.0}, log_dir, env),
        'sim': start_process('k11_sim', 'sim_node', {
            'scenario_file': scenario_file, 'time_mode': 'lockstep',
            # The oracle needs truth often enough to honour its delay.
            'truth_rate_hz': 4.0 if oracle is not None else 1.0, 'mirror_rate_hz': 1.0,
            'clock_rate_hz': 4.0,  # the LC steps on sensor stamps; /clock drives its timers
            'duration_s': args.max_sim_time}, log_dir, env),
    }
    wall_start = time.monotonic()
    last_print = 0.0
    end_reason = ''
    try:
        while not end_reason:
            rclpy.spin_once(node, timeout_sec=0.1)
            truth, progress = recorder.truth, recorder.progress
            t_s = time_to_seconds(truth.header.stamp) if truth else 0.0
            wall = time.monotonic() - wall_start
            for name, proc in processes.items():
                if proc.poll() is not None:
                    end_reason = f'{name} process exited with code {proc.returncode}'
            if progress is not None and progress.state == MissionProgress.STATE_COMPLETE:
                end_reason = 'mission complete: every planned waypoint reached'
            elif recorder.eol_events:
                e = recorder.eol_events[0]
                end_reason = f'end of life: {e[0]} at {e[1]:.1f} s ({e[2]})'
            elif t_s >= args.max_sim_time - 1.0:
                end_reason = f'max simulated time {args.max_sim_time:g} s reached'
            elif wall > args.wall_timeout:
                end_reason = f'wall timeout {args.wall_timeout:g} s'
            if not args.quiet and (wall - last_print >= 5.0 or end_reason) and truth:
                last_print = wall
                soc = 100 * float(np.mean(truth.cell_soc))
                n_reached = len(recorder.reached)
                print(f'  t={t_s:8.0f} s ({t_s / max(wall, 1e-9):5.0f}x)  pos=({truth.x_m:7.1f},'
                      f'{truth.y_m:7.1f}) m  SOC {soc:5.1f} %  reached {n_reached}/{len(order)}'
                      f'  next w{progress.current_waypoint_id if progress else "?"}', flush=True)
    except (KeyboardInterrupt, ExternalShutdownException):
        end_reason = 'interrupted'
    finally:
        for proc in processes.values():
            stop_process(proc)
        node.destroy_node()
        rclpy.try_shutdown()

    if not recorder.rows:
        print(f'no ground truth was recorded ({end_reason}); see {log_dir}', file=sys.stderr)
        return 1
    record = RunRecord(
        scenario=scenario.name, controller=args.controller,
        waypoints=[(w.id, w.x_m, w.y_m, float(w.reward)) for w in mission.waypoints],
        plan=list(order), cruise_speed_m_s=speed,
        samples=recorder.samples(),
        reached=recorder.reached, eol_events=recorder.eol_events,
        faults=list(recorder.faults.values()), end_reason=end_reason,
        wall_time_s=time.monotonic() - wall_start)
    record.save(os.path.join(out, 'run.npz'))
    text = summary_text(record)
    with open(os.path.join(out, 'summary.txt'), 'w', encoding='utf-8') as handle:
        handle.write(text + '\n')
    plot_run(record, os.path.join(out, 'mission.png'))
    print(text)
    print(f'run folder: {out} (mission.png, summary.txt, run.npz, logs/)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
