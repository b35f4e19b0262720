#!/usr/bin/env python3
"""Run a K11 mission through the node graph and leave a run folder behind.

By default the whole PDM loop on the paper's parasitic-load scenario (8.2): the
processes of a graph file (default tools/graphs/reference.launch.yaml: the
simulator and the locomotion controller in one process, sync blocks of 1 s of
simulated time) plus QED (k11_dx qed_node), the prognoser (k11_px px_node) and
the decision maker (k11_dm dm_node), each a process of its own and each
replaceable (--dx/--px/--dm). The runner joins the graph itself as the sync
participant 'k11_recorder' (mission goals, the record of the run and of every
diagnosis, prognosis and plan), shows progress (fault onsets, each diagnoser's
status changes, prognoses, re-plans with their reason, waypoints), and stops at
mission end, at the first end-of-life event (eqs. 41-45: the rover cannot be
operated past it) of the kinds the scenario's stop_on names (any kind when it
names none), or at --max-sim-time. --no-loop runs only the graph file's
processes and the roles given; without a decision maker the runner plans: the
exact shortest open tour through every goal at the cruise speed.

The scenario file's duration_s, cruise_speed_m_s, locomotion and stop_on apply
when the file sets them: duration_s is the max simulated time unless
--max-sim-time is given, cruise_speed_m_s the speed unless --speed,
locomotion the control law unless --controller ('proportional' ->
proportional, 'friction_robust' -> auto: the robust law engages once a
friction fault is identified), stop_on the EOL events that end the run.
A decision maker given as PKG EXE gets the scenario's duration_s (else the max
simulated time) as its time_limit_mission_s: its plans must end before the
mission's time is up; a shorter --max-sim-time only cuts the run short and
leaves the decisions as in the full run. A law other than auto is given to a
PKG EXE prognoser and decision maker as control_law, so that they predict and
plan with the law the controller keeps.
Same seed and scenario, same record: run.npz is identical byte for byte.

The run folder gets:

    mission.png        traverse (truth vs estimate, waypoints, reward) and battery
                       voltage, SOC, currents, winding temperatures over time
    summary.txt        the one-screen summary (also printed)
    run.npz            the record (k11_core.report.RunRecord.load)
    diagnoses.jsonl    every /k11/diagnosis message, one JSON object a line, per
                       diagnoser in the order received (k11_dx.scorecard.records)
    prognoses.jsonl    every /k11/prognosis message, one JSON object a line, in the
                       order received (infinite RULs as null)
    timeline.png       when a diagnoser, prognoser or decision maker ran: the run's
                       timeline (fault injected, each diagnoser's status, prognoses,
                       plans, waypoints reached), like the paper's Figs. 10, 12, 13
    plans.jsonl        every /k11/plan message (the decision maker's plans and
                       re-plans, with the planner's reason), one JSON object a line
    prognosis_*.png    when a prognoser ran: per constraint (battery EOD, the first
                       winding over-temperature) the predicted RUL against the truth
                       with its alpha cone if the event happened (the metrics are in
                       the summary), else the predicted time of the event
    run_info.json      how it ran: command, wall time, exit code, graph, ROS domain,
                       CPU time and peak memory per process
    graph.launch.yaml  the exact graph of the run (substituted), to start it again
    bag/               with --record: the run as a rosbag2 MCAP bag (bags/README.md)
    logs/              each process's log

Exit codes: 0 the run ended as a mission does (complete, EOL event, max sim
time); 2 bad options or files, or a refused ROS domain (nothing started; or,
when Fast DDS shows the other rover late, stopped in the first seconds);
3 a node process died; 4 a node hung (no simulated-time progress for
--hang-timeout s of wall time); 5 --wall-timeout reached; 6 the results could
not be saved (the summary is still printed); 130 SIGINT or SIGHUP; 143 SIGTERM.
Results are saved in every case that started the graph.
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import resource
import shutil
import signal
import sys
import tempfile
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Dict, List, Optional, Sequence, Tuple, Union

# Generated messages check their fields (Jazzy skips it unless set); read at the
# import of each message module, so before any; the children get it too.
os.environ['ROS_PYTHON_CHECK_FIELDS'] = '1'

TOOLS = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(TOOLS)
sys.path.insert(0, TOOLS)

import numpy as np  # noqa: E402

from k11_core.procstat import process_cpu_s, process_peak_rss_mb  # noqa: E402
from k11_graph import (  # noqa: E402
    Graph,
    GraphError,
    ProcessSpec,
    check_executables,
    command_line,
    load_graph,
    process_env,
    replace_role,
    to_yaml,
)
from k11_supervise import ProcessSupervisor, ProgressWatch  # noqa: E402

if TYPE_CHECKING:
    from rclpy.node import Node

    from k11_core.mission import Mission
    from k11_core.rover import Scenario
    from k11_msgs.msg import GroundTruth

DEFAULT_GRAPH = os.path.join(TOOLS, 'graphs', 'reference.launch.yaml')
RECORD_PERIOD_S = 1.0  # simulated s between recorded samples (plots, summary)
RECORDER = 'k11_recorder'
ROLES = ('dx', 'px', 'dm')
ORACLE = 'k11_dx_oracle'  # the process and sync participant of --oracle-diagnosis
LOOP_NODES = {'dx': ('k11_dx', 'qed_node'), 'px': ('k11_px', 'px_node'),
              'dm': ('k11_dm', 'dm_node')}
LOOP_SCENARIO = 'parasitic_load'   # the default: shows the loop at work (paper 8.2)
NO_LOOP_SCENARIO = 'nominal'
BAG_RECORDER = 'k11_bag_recorder'  # the process and sync participant of --record
DIAGNOSES_FILE = 'diagnoses.jsonl'
PROGNOSES_FILE = 'prognoses.jsonl'
PLANS_FILE = 'plans.jsonl'
MAX_SPEED_M_S = 1.6  # the rover's wheel speed limit (8 rad/s) times the wheel radius (0.2 m)
DEFAULT_MAX_SIM_TIME_S = 30000.0
# A PKG EXE decision maker is told the mission's time limit (the scenario's duration_s,
# else the run's cap) under this parameter name.
DM_TIME_LIMIT_PARAMETER = 'time_limit_mission_s'
CONTROL_LAW_PARAMETER = 'control_law'   # of the prognoser and the decision maker
MAX_SIM_TIME_S = 1.0e7  # the simulator's duration_s limit (k11_core.faults.MAX_TIME_S)
CONTROLLER_OF_LOCOMOTION = {'proportional': 'proportional', 'friction_robust': 'auto'}
EXIT_OK, EXIT_USAGE, EXIT_NODE_DIED, EXIT_HUNG, EXIT_WALL_TIMEOUT, EXIT_SAVE_FAILED = \
    0, 2, 3, 4, 5, 6
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGHUP: 130, signal.SIGTERM: 143}
DISCOVERY_WAIT_S = 3.5  # wall time to see an existing rover: Fast DDS may take one 3 s
#                         participant-announcement period to show it
LATE_DISCOVERY_S = 15.0  # during the first wall seconds of a run, keep looking for one


class UsageError(Exception):
    """A bad option or file: one line, exit code 2, nothing started."""

    def __str__(self) -> str:
        # Parser messages (YAML) span lines: the runner's error is one line.
        return ' '.join(super().__str__().split())


def _file_error(what: str, path: str, exc: Exception) -> UsageError:
    text = str(exc)
    return UsageError(text if path in text else f'{what} {path}: {text}')


def parse_args(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(description=__doc__.split('\n\n')[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog='Exit codes: ' + __doc__.split('Exit codes: ')[1]
                                .split('\n\n')[0])
    p.add_argument('--scenario', default=None,
                   help='scenario YAML file, or the name of one in '
                        'src/k11_core/k11_core/data/scenarios (default: parasitic_load; with '
                        '--no-loop nominal)')
    p.add_argument('--loop', action=argparse.BooleanOptionalAction, default=True,
                   help='the whole PDM loop (the default): QED (--dx k11_dx qed_node), the '
                        'prognoser (--px k11_px px_node) and the decision maker (--dm k11_dm '
                        'dm_node) join the graph, each unless given otherwise. --no-loop: only '
                        "the graph file's processes and the roles given with --dx/--px/--dm; "
                        'without --dm the runner plans (the shortest tour through every goal '
                        'at the cruise speed)')
    p.add_argument('--mission', default=None, help='mission YAML file (default: the reference)')
    p.add_argument('--speed', type=float, default=None,
                   help="cruise speed, m/s (default: the scenario's cruise_speed_m_s, else "
                        "the mission file's)")
    p.add_argument('--controller', choices=('auto', 'proportional', 'friction_robust'),
                   default=None,
                   help='locomotion control law (auto = friction-robust when a friction '
                        "fault is identified; friction_robust = always eqs. 52-57; default: "
                        "from the scenario's locomotion, "
                        'proportional -> proportional, friction_robust -> auto; else auto)')
    p.add_argument('--max-sim-time', type=float, default=None,
                   help="stop after this much simulated time, s (default: the scenario's "
                        f'duration_s, else {DEFAULT_MAX_SIM_TIME_S:g})')
    p.add_argument('--out', default=None,
                   help='run folder (default runs/<time>_<scenario>, made unique); an '
                        'existing folder is refused unless --force')
    p.add_argument('--force', action='store_true',
                   help='replace an existing --out folder')
    p.add_argument('--domain-id', type=int,
                   default=int(os.environ.get('ROS_DOMAIN_ID', 1 + os.getpid() % 100)),
                   help='ROS_DOMAIN_ID of the run (default: $ROS_DOMAIN_ID, else one derived '
                        'from the process id, so concurrent runs do not meet)')
    p.add_argument('--wall-timeout', type=float, default=3600.0,
                   help='give up after this much wall time, s (exit 5)')
    p.add_argument('--hang-timeout', type=float, default=60.0,
                   help='a run whose simulated time does not advance for this much wall '
                        'time is stopped, naming the node it waits for, s (exit 4)')
    p.add_argument('--oracle-diagnosis', type=float, default=None, metavar='DELAY_S',
                   help="start the oracle diagnoser (k11_dx oracle_node, process and sync "
                        f"participant {ORACLE}): the simulator's true faults as a perfect "
                        'diagnosis (IDENTIFIED, diagnoser "oracle") DELAY_S after each onset, '
                        'effective at the next sync block; isolates LC/PX/DM evaluation from '
                        'diagnosis errors (default: off)')
    p.add_argument('--graph', default=DEFAULT_GRAPH,
                   help='graph file (ROS 2 YAML launch format; default '
                        'tools/graphs/reference.launch.yaml)')
    for role in ROLES:
        p.add_argument(f'--{role}', nargs='+', metavar='PKG EXE | CMD', default=None,
                       action='append' if role == 'dx' else 'store',
                       help=f'run this {role.upper()} node as process k11_{role} (added, or in '
                            f"place of the graph's): a package and executable, or one quoted "
                            f'command line; it joins the sync point as k11_{role} unless '
                            f'--no-sync {role}'
                            + ('; repeat --dx for several diagnosers side by side: the n-th '
                               'is k11_dx_<n> (a PKG EXE node gets that node name, a command '
                               'line gets "--ros-args -r __node:=k11_dx_<n>" appended; '
                               'a diagnoser joins the sync point under its node name)'
                               if role == 'dx' else ''))
    p.add_argument('--no-sync', action='append', default=[], choices=ROLES, metavar='ROLE',
                   help='do not wait for this role at the sync point (a node that does not '
                        'speak SyncAck; the run is then not reproducible)')
    p.add_argument('--record', nargs='?', const='', default=None, metavar='BAG_DIR',
                   help='record the run as a rosbag2 bag (k11_conversions bag_record, a sync '
                        'participant: nothing published is lost): into BAG_DIR (must not '
                        'exist), default <run folder>/bag; see bags/README.md')
    p.add_argument('--record-topics', default='', metavar='T1,T2',
                   help='topics to record (default: every topic of the topic map)')
    p.add_argument('--record-storage', choices=('mcap', 'sqlite3'), default='mcap',
                   help='bag storage (default mcap)')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    args = p.parse_args(argv)
    if args.scenario is None:
        args.scenario = LOOP_SCENARIO if args.loop else NO_LOOP_SCENARIO
    if args.loop:
        for role, node in LOOP_NODES.items():
            if getattr(args, role) is None:
                setattr(args, role, [list(node)] if role == 'dx' else list(node))
    return args


def scenario_path(name_or_path: str) -> str:
    from k11_core.rover.scenario import scenario_dir
    if os.path.isfile(name_or_path):
        return os.path.abspath(name_or_path)
    candidate = os.path.join(scenario_dir(), f'{name_or_path}.yaml')
    if os.path.isfile(candidate):
        return candidate
    known = sorted(f[:-5] for f in os.listdir(scenario_dir()) if f.endswith('.yaml'))
    raise UsageError(f"unknown scenario '{name_or_path}': not a file, and not one of {known}")


def _positive(name: str, value: float) -> None:
    if not (math.isfinite(value) and value > 0.0):
        raise UsageError(f'{name} must be a positive number of seconds, got {value:g}')


def validate(args: argparse.Namespace) -> Tuple[str, Scenario, str, Mission, float]:
    """Check every option and file before anything starts; returns the loaded inputs.

    Fills args.max_sim_time, args.speed and args.controller from the scenario
    where the options leave them open, and sets args.stop_on (None = any EOL
    event ends the run)."""
    from k11_core.mission import MAX_EXACT_TOUR_WAYPOINTS, REFERENCE_MISSION_PATH, load_mission
    from k11_core.rover import load_scenario
    if args.max_sim_time is not None:
        _positive('--max-sim-time', args.max_sim_time)
        if args.max_sim_time > MAX_SIM_TIME_S:
            raise UsageError(f'--max-sim-time must be at most {MAX_SIM_TIME_S:g} s, got '
                             f'{args.max_sim_time:g}')
    _positive('--wall-timeout', args.wall_timeout)
    _positive('--hang-timeout', args.hang_timeout)
    if args.speed is not None and not (math.isfinite(args.speed)
                                       and 0.0 < args.speed <= MAX_SPEED_M_S):
        raise UsageError(f'--speed must be in (0, {MAX_SPEED_M_S}] m/s, got {args.speed:g}')
    if args.oracle_diagnosis is not None and not (math.isfinite(args.oracle_diagnosis)
                                                  and args.oracle_diagnosis >= 0.0):
        raise UsageError(f'--oracle-diagnosis must be >= 0 s, got {args.oracle_diagnosis:g}')
    if not (0 <= args.domain_id <= 101 or 215 <= args.domain_id <= 232):
        raise UsageError(f'--domain-id must be in 0-101 or 215-232 (ROS 2 on Linux), got '
                         f'{args.domain_id}')
    scenario_file = scenario_path(args.scenario)
    try:
        scenario = load_scenario(scenario_file)
    except (OSError, ValueError) as exc:
        raise _file_error('scenario', scenario_file, exc) from None
    mission_file = os.path.abspath(args.mission or REFERENCE_MISSION_PATH)
    try:
        mission = load_mission(mission_file)
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise _file_error('mission', mission_file, exc) from None
    if len(mission.waypoints) > MAX_EXACT_TOUR_WAYPOINTS:
        raise UsageError(f"mission '{mission_file}': key 'waypoints': {len(mission.waypoints)} "
                         f"waypoints; the runner's plan (the exact shortest tour) takes at most "
                         f'{MAX_EXACT_TOUR_WAYPOINTS}')
    apply_scenario(args, scenario, scenario_file)
    speed = args.speed if args.speed is not None else mission.cruise_speed_m_s
    if args.out and os.path.exists(args.out) and not args.force:
        raise UsageError(f'run folder {args.out} exists: choose another --out, or --force to '
                         'replace it')
    for role in args.no_sync:
        if getattr(args, role) is None:
            raise UsageError(f'--no-sync {role} without --{role}')
    return scenario_file, scenario, mission_file, mission, speed


def apply_scenario(args: argparse.Namespace, scenario: Scenario, scenario_file: str) -> None:
    """The scenario's run settings, where the file sets them and no option overrides;
    args.mission_time_limit_s: the scenario's duration_s, else the max simulated time."""
    given = set(scenario.keys_given)
    where = f"scenario '{scenario_file}'"
    if args.max_sim_time is None:
        args.max_sim_time = (scenario.duration_s if 'duration_s' in given
                             else DEFAULT_MAX_SIM_TIME_S)
    args.mission_time_limit_s = (scenario.duration_s if 'duration_s' in given
                                 else args.max_sim_time)
    if args.speed is None and 'cruise_speed_m_s' in given:
        if not 0.0 < scenario.cruise_speed_m_s <= MAX_SPEED_M_S:
            raise UsageError(f"{where}: key 'cruise_speed_m_s': {scenario.cruise_speed_m_s:g} "
                             f"m/s cannot be a mission's cruise speed: expected (0, "
                             f'{MAX_SPEED_M_S}] m/s (or give --speed)')
        args.speed = scenario.cruise_speed_m_s
    if args.controller is None:
        args.controller = (CONTROLLER_OF_LOCOMOTION[scenario.locomotion]
                           if 'locomotion' in given else 'auto')
    args.stop_on = tuple(scenario.stop_on) if 'stop_on' in given else None


def ends_the_run(event_name: str, stop_on: Optional[Sequence[str]]) -> bool:
    """Whether an EOL event (battery_eod, winding_overtemp:BL, bms_cutoff) is one the
    scenario's stop_on names (None: every event ends the run)."""
    if stop_on is None:
        return True
    return any(stop in ('any', event_name)
               or (stop == 'winding_overtemp' and event_name.startswith('winding_overtemp:'))
               for stop in stop_on)


def build_graph(args: argparse.Namespace, scenario_file: str) -> Tuple[Graph, List[str]]:
    """The run's graph: the file, the role replacements, the sync participants."""
    arg_values = {'scenario_file': scenario_file, 'max_sim_time': repr(float(args.max_sim_time)),
                  'controller': args.controller,
                  # The oracle needs truth often enough to honour its delay.
                  'truth_rate_hz': '4.0' if args.oracle_diagnosis is not None else '1.0',
                  'workspace': ROOT}
    try:
        graph = load_graph(args.graph, arg_values=arg_values)
    except (GraphError, OSError) as exc:
        raise UsageError(f'graph {args.graph}: {exc}') from None
    declared = graph.args.get('sync_participants', RECORDER)
    participants = [p.strip() for p in str(declared).split(',') if p.strip()]
    if RECORDER not in participants:
        participants.insert(0, RECORDER)
    replacements = {}
    node_roles = {}   # label -> role of each PKG EXE replacement (told the run's settings)
    for role in ROLES:
        given = getattr(args, role)
        if given is None:
            continue
        for n, replacement in enumerate(given if role == 'dx' else [given], 1):
            label = f'k11_{role}' if n == 1 else f'k11_{role}_{n}'
            if len(replacement) == 2 and not any(' ' in r for r in replacement):
                replacements[label] = tuple(replacement)
                node_roles[label] = role
            else:
                cmd = ' '.join(replacement)
                # The n-th diagnoser must not take the first one's name (and sync place).
                replacements[label] = cmd if n == 1 else f'{cmd} --ros-args -r __node:={label}'
            if role in args.no_sync:
                participants = [p for p in participants if p != label]
            elif label not in participants:
                participants.append(label)
    if args.oracle_diagnosis is not None and ORACLE not in participants:
        participants.append(ORACLE)
    if args.record is not None and BAG_RECORDER not in participants:
        participants.append(BAG_RECORDER)   # its process is added once the folder exists
    # Read again with the final participant list, so the simulator's parameter carries it.
    try:
        graph = load_graph(args.graph, arg_values={'sync_participants': ','.join(participants),
                                                   **arg_values})
        for label, replacement in replacements.items():
            graph = replace_role(graph, label, replacement)
        for label, role in node_roles.items():
            for name, value in role_parameters(args, role):
                graph = with_parameter(graph, label, name, value)
        if args.oracle_diagnosis is not None and ORACLE not in graph.labels:
            oracle = ProcessSpec(label=ORACLE, kind='node', package='k11_dx',
                                 executable='oracle_node', node_name=ORACLE,
                                 parameters=(('use_sim_time', True),
                                             ('delay_s', float(args.oracle_diagnosis))))
            graph = Graph(path=graph.path, args=dict(graph.args),
                          processes=graph.processes + (oracle,))
    except (GraphError, OSError) as exc:
        raise UsageError(f'graph {args.graph}: {exc}') from None
    problems = check_executables(graph)
    if problems:
        raise UsageError(f'graph {args.graph}: ' + '; '.join(problems))
    return graph, participants


def role_parameters(args: argparse.Namespace, role: str) -> List[Tuple[str, Any]]:
    """What a PKG EXE node of ``role`` is told of the run: the decision maker the mission's
    time limit; the prognoser and the decision maker a control law fixed by --controller
    (auto: they follow the diagnoses as the controller does)."""
    out = []
    if role == 'dm':
        out.append((DM_TIME_LIMIT_PARAMETER, float(args.mission_time_limit_s)))
    if role in ('px', 'dm') and args.controller != 'auto':
        out.append((CONTROL_LAW_PARAMETER, args.controller))
    return out


def with_parameter(graph: Graph, label: str, name: str, value: Any) -> Graph:
    """A new graph whose node process ``label`` also gets parameter ``name`` (replaced if set)."""
    processes = tuple(
        replace(spec, parameters=tuple(p for p in spec.parameters if p[0] != name)
                + ((name, value),)) if spec.label == label and spec.kind == 'node' else spec
        for spec in graph.processes)
    return Graph(path=graph.path, args=dict(graph.args), processes=processes)


def make_run_folder(args: argparse.Namespace, scenario_name: str) -> str:
    """A folder of this run's own: never an existing one (unless --force)."""
    if args.out:
        out = os.path.abspath(args.out)
        if os.path.exists(out):
            shutil.rmtree(out)  # validate() refused it without --force
        os.makedirs(out)
        return out
    stamp = datetime.datetime.now().strftime('%Y%m%d-%H%M%S')
    base = os.path.join(ROOT, 'runs', f'{stamp}_{scenario_name}')
    os.makedirs(os.path.dirname(base), exist_ok=True)
    for n in range(1, 10000):
        out = base if n == 1 else f'{base}-{n}'
        try:
            os.mkdir(out)  # atomic: two runs started in the same second get two folders
            return out
        except FileExistsError:
            continue
    raise UsageError(f'no free run folder name under {base}')


def atomic_write(path: str, data: Union[str, bytes], mode: str = 'w') -> None:
    """Write a file completely or not at all (tmp file + rename)."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix='.tmp-', dir=directory)
    try:
        with os.fdopen(fd, mode, **({'encoding': 'utf-8'} if 'b' not in mode else {})) as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; results are for everyone
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


_UMASK = os.umask(0)
os.umask(_UMASK)


# ----------------------------------------------------------------------------
# The runner's node: recorder (of the run and of every diagnosis), goals and plan;
# a sync participant.
# ----------------------------------------------------------------------------
def make_runner_node(args: argparse.Namespace, mission: Mission, order: Sequence[int],
                     speed: float) -> Tuple[Node, Any]:
    import rclpy
    from nav_msgs.msg import Odometry

    from k11_conversions import topics
    from k11_conversions.convert import time_to_seconds
    from k11_conversions.node_main import quiet_subscription
    from k11_conversions.plans import goals_to_msg, plan_to_msg
    from k11_conversions.sync import SyncParticipant
    from k11_core.report import COLUMN, samples_row
    from k11_core.timing import PeriodicGate
    from k11_core.types import per_string_mean
    from k11_msgs.msg import (
        Diagnosis,
        GroundTruth,
        MissionProgress,
        Prognosis,
        SyncAck,
        SyncBlock,
        WaypointList,
    )

    rewards = {w.id: w.reward for w in mission.waypoints}

    class Runner:
        """Collects what the run did from the graph; decides at block boundaries when it ends."""

        INPUTS = (topics.GROUND_TRUTH, topics.STD_ODOM_ESTIMATE, topics.MISSION_PROGRESS,
                  topics.DIAGNOSIS, topics.PROGNOSIS, topics.PLAN)

        def __init__(self, node: Node) -> None:
            self.node = node
            self.rows = []
            self.row_gate = PeriodicGate(RECORD_PERIOD_S)
            self.reached = []
            self.eol_events = []
            self.faults = {}
            self.progress = None
            self.estimates = {}
            self.truth = None
            self.end_reason = ''
            self.block_index = -1
            self.block_end_s = 0.0
            self.acks = {}
            self.diagnoses = {}  # diagnoser -> [record dict], each in the order received
            self.diagnosis_status = {}
            self.prognoses = []  # [record dict] in the order received
            self.plans = []      # every /k11/plan received: [record dict], in order
            self.events = []     # (t_s, n, progress line) not printed yet
            self.sync = SyncParticipant(node, RECORDER, self.INPUTS, self.on_block,
                                        ready=self.matched)
            quiet = quiet_subscription()
            self.subs = [
                node.create_subscription(GroundTruth, topics.GROUND_TRUTH, self.on_truth,
                                         topics.STREAM_QOS, event_callbacks=quiet),
                # The estimate from the controller's decimated odometry mirror (reliable
                # from k11_lc), not the 20 Hz VehicleState: the record needs it at 1 Hz.
                node.create_subscription(Odometry, topics.STD_ODOM_ESTIMATE, self.on_state,
                                         topics.MIRROR_RELIABLE_QOS, event_callbacks=quiet),
                node.create_subscription(MissionProgress, topics.MISSION_PROGRESS,
                                         self.on_progress, topics.LATCHED_READER_QOS),
                node.create_subscription(Diagnosis, topics.DIAGNOSIS, self.on_diagnosis,
                                         topics.LATCHED_READER_QOS),
                node.create_subscription(Prognosis, topics.PROGNOSIS, self.on_prognosis,
                                         topics.LATCHED_READER_QOS),
                node.create_subscription(WaypointList, topics.PLAN, self.on_plan,
                                         topics.LATCHED_READER_QOS)]
            node.create_subscription(SyncBlock, topics.SYNC_BLOCK, self.on_sync_block,
                                     topics.SYNC_READER_QOS)
            node.create_subscription(SyncAck, topics.SYNC_ACK, self.on_ack,
                                     topics.SYNC_READER_QOS)
            self.pub_plan = node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
            self.pub_goals = node.create_publisher(WaypointList, topics.MISSION_GOALS,
                                                   topics.LATCHED_QOS)
            # Goals and plan before anything starts: block 0 waits until the
            # controller holds them (the record then starts at t = 0 with a plan).
            self.sync.publish(self.pub_goals, goals_to_msg(mission), topics.MISSION_GOALS)
            if args.dm is None:    # else the decision maker owns /k11/plan
                self.sync.publish(self.pub_plan, plan_to_msg(mission, order, speed,
                                                             plan_id=1), topics.PLAN)

        def other_rover_seen(self) -> bool:
            """More than our one simulator publishing sensors or sync blocks."""
            return (node.count_publishers(topics.SENSORS) > 1
                    or node.count_publishers(topics.SYNC_BLOCK) > 1)

        def matched(self) -> bool:
            return all(sub.get_publisher_count() > 0 for sub in self.subs[:2])

        # -- streams ------------------------------------------------------------
        def on_state(self, msg: Odometry) -> None:
            q = msg.pose.pose.orientation
            # Keyed by the sensor stamp it answers: joined to truth rows by stamp.
            self.estimates[round(time_to_seconds(msg.header.stamp), 3)] = (
                msg.pose.pose.position.x, msg.pose.pose.position.y,
                2.0 * math.atan2(q.z, q.w))
            self.sync.received(topics.STD_ODOM_ESTIMATE)

        def on_progress(self, msg: MissionProgress) -> None:
            self.progress = msg
            reached = list(zip((int(i) for i in msg.reached_ids),
                               (float(t) for t in msg.reached_times_s)))
            if not args.quiet:
                for wp_id, t_s in reached[len(self.reached):]:
                    self.event(t_s, waypoint_line(wp_id, t_s, rewards.get(wp_id), len(reached),
                                                  int(msg.plan_id)))
            self.reached = reached
            self.sync.received(topics.MISSION_PROGRESS)

        def on_diagnosis(self, msg: Diagnosis) -> None:
            try:
                record = diagnosis_record(msg)
                self.diagnoses.setdefault(record['diagnoser'], []).append(record)
                previous = self.diagnosis_status.get(record['diagnoser'])
                self.diagnosis_status[record['diagnoser']] = record['status']
                if not args.quiet and record['status'] != previous and (
                        previous is not None or record['status'] != Diagnosis.STATUS_NOMINAL):
                    self.event(record['stamp_s'], diagnosis_line(record))
            finally:
                self.sync.received(topics.DIAGNOSIS)

        def on_prognosis(self, msg: Prognosis) -> None:
            try:
                record = prognosis_record(msg)
                self.prognoses.append(record)
                if not args.quiet:
                    self.event(record['prediction_time_s'], prognosis_line(record))
            finally:
                self.sync.received(topics.PROGNOSIS)

        def on_plan(self, msg: WaypointList) -> None:
            try:
                def number(x: float) -> Optional[float]:
                    return float(x) if math.isfinite(x) else None
                stamp = time_to_seconds(msg.header.stamp)
                # when it was planned (the planner's stamp; the runner's own plan: 0);
                # the block at which it arrived is not fixed by the sync point
                record = {'plan_id': int(msg.plan_id), 'planner': str(msg.planner),
                          'stamp_s': stamp if math.isfinite(stamp) else 0.0,
                          'ids': [int(w.id) for w in msg.waypoints],
                          'leg_speed_m_s': [float(v) for v in msg.leg_speed_m_s],
                          'predicted_reward': number(msg.predicted_reward),
                          'predicted_energy_j': number(msg.predicted_energy_j),
                          'predicted_duration_s': number(msg.predicted_duration_s)}
                self.plans.append(record)
                if not args.quiet and args.dm is not None:
                    self.event(record['stamp_s'], plan_line(record))
            finally:
                self.sync.received(topics.PLAN)

        def on_truth(self, msg: GroundTruth) -> None:
            self.truth = msg
            self.eol_events = [(e.event, e.time_s, e.detail) for e in msg.eol_events]
            for f in msg.active_faults:
                if f.fault_id not in self.faults and not args.quiet:
                    self.event(f.onset_time_s, fault_line(f.fault_id, f.final_magnitude,
                                                          f.onset_time_s))
                self.faults[f.fault_id] = (f.fault_id, f.final_magnitude, f.onset_time_s)
            t_s = time_to_seconds(msg.header.stamp)
            if self.row_gate.due(t_s):
                self.rows.append(truth_row(msg, t_s))
            self.sync.received(topics.GROUND_TRUTH)

        def on_sync_block(self, msg: SyncBlock) -> None:
            self.block_index = int(msg.index)
            self.block_end_s = time_to_seconds(msg.header.stamp)

        def on_ack(self, msg: SyncAck) -> None:
            self.acks[msg.participant] = int(msg.index)

        # -- the sync point -----------------------------------------------------
        def event(self, t_s: float, line: str) -> None:
            """A progress line of an event at t_s; printed in time order once every message
            that could come before it is in (they arrive in any order)."""
            self.events.append((t_s if math.isfinite(t_s) else 0.0, len(self.events), line))

        def flush_events(self, until_s: float = math.inf) -> None:
            due = sorted(e for e in self.events if e[0] <= until_s + 1e-9)
            self.events = [e for e in self.events if e[0] > until_s + 1e-9]
            for _, _, line in due:
                print(line, flush=True)

        def on_block(self, index: int, end_s: float) -> bool:
            """Every message of blocks <= index is in: decide whether the run ends."""
            # A peer's output made from block k (stamped up to its end) is counted in block
            # k + 1: every event up to the previous block's end is in now.
            self.flush_events(end_s - (self.sync.period_s or RECORD_PERIOD_S))
            # The sync glue may hand the block over before on_sync_block has run for it.
            self.block_index = max(self.block_index, index)
            self.block_end_s = max(self.block_end_s, end_s)
            progress = self.progress
            if progress is not None and progress.state == MissionProgress.STATE_COMPLETE:
                self.end_reason = 'mission complete: every planned waypoint reached'
            elif any(ends_the_run(e[0], args.stop_on) for e in self.eol_events):
                e = next(e for e in self.eol_events if ends_the_run(e[0], args.stop_on))
                self.end_reason = f'end of life: {e[0]} at {e[1]:.1f} s ({e[2]})'
            elif end_s >= args.max_sim_time - 1e-9:
                self.end_reason = f'max simulated time {args.max_sim_time:g} s reached'
            return not self.end_reason  # no ack once ended: the graph holds there

        def samples(self) -> np.ndarray:
            """The recorded rows with the controller's estimate of the same instant."""
            rows = np.array(self.rows)
            cols = [COLUMN['est_x_m'], COLUMN['est_y_m'], COLUMN['est_theta_rad']]
            for row in rows:
                row[cols] = self.estimates.get(round(row[COLUMN['t_s']], 3), (math.nan,) * 3)
            return rows

        def waiting_for(self) -> str:
            """Who the graph waits for now (for a hang report)."""
            lacking = self.sync.gate.lacking()
            if self.sync.gate.pending_index is not None and lacking:
                topics_short = ', '.join(f'{t} ({have} of {need})'
                                         for t, (have, need) in lacking.items())
                return f'the publishers of {topics_short} (block {self.sync.gate.pending_index})'
            # Only the participants the simulator names hold it back.
            missing = [p for p in self.sync.last_block_participants
                       if self.acks.get(p, -1) < self.block_index]
            if missing:
                return (f"participant(s) {', '.join(sorted(missing))} "
                        f'(no ack of block {self.block_index})')
            return f'the simulator (every participant acknowledged block {self.block_index})'

    def diagnosis_record(msg: Diagnosis) -> Dict[str, Any]:
        """A Diagnosis as plain JSON data (k11_dx.scorecard.records reads it); zero or
        NaN times and NaN magnitudes as null, whatever a third-party node sent."""
        def time_or_none(stamp: Any) -> Optional[float]:
            t_s = time_to_seconds(stamp)
            return t_s if math.isfinite(t_s) and t_s > 0.0 else None

        def number(x: float) -> Optional[float]:
            return float(x) if math.isfinite(x) else None
        return {'diagnoser': str(msg.diagnoser),
                'stamp_s': time_to_seconds(msg.header.stamp), 'status': int(msg.status),
                'detection_time_s': time_or_none(msg.detection_time),
                'isolation_time_s': time_or_none(msg.isolation_time),
                'candidates': [{'fault_id': str(c.fault_id), 'weight': number(c.weight),
                                'magnitude': number(c.magnitude),
                                'magnitude_std': number(c.magnitude_std)}
                               for c in msg.candidates]}

    def prognosis_record(msg: Prognosis) -> Dict[str, Any]:
        """A Prognosis as plain JSON data; infinite times (event not within the
        horizon) and NaN as null."""
        def number(x: float) -> Optional[float]:
            return float(x) if math.isfinite(x) else None
        return {'prognoser': str(msg.prognoser),
                'stamp_s': time_to_seconds(msg.header.stamp),
                'prediction_time_s': time_to_seconds(msg.prediction_time),
                'horizon_s': number(msg.horizon_s), 'plan_id': int(msg.plan_id),
                'conditioned_speed_m_s': number(msg.conditioned_speed_m_s),
                'events': [{'event': str(e.event), 'time_of_event_s': number(e.time_of_event_s),
                            'rul_mean_s': number(e.rul_mean_s), 'rul_std_s': number(e.rul_std_s),
                            'percentiles': [float(v) for v in e.percentiles],
                            'rul_percentiles_s': [number(v) for v in e.rul_percentiles_s],
                            'probability_within_horizon': number(e.probability_within_horizon)}
                           for e in msg.events]}

    def truth_row(msg: GroundTruth, t_s: float) -> np.ndarray:
        soc_a, soc_b = per_string_mean(msg.cell_soc)
        values = {
            't_s': t_s, 'x_m': msg.x_m, 'y_m': msg.y_m,
            'theta_rad': msg.theta_rad, 'v_m_s': msg.v_m_s,
            'est_x_m': math.nan, 'est_y_m': math.nan, 'est_theta_rad': math.nan,  # joined later
            'bus_voltage_v': msg.bus_voltage_v,
            'min_cell_voltage_v': float(np.min(msg.cell_voltage_v)),
            'soc_a': soc_a, 'soc_b': soc_b,
            'bus_current_a': msg.bus_current_a, 'parasitic_current_a': msg.parasitic_current_a,
        }
        for k, w in enumerate(('FL', 'FR', 'BL', 'BR')):
            values[f'motor_current_{w}_a'] = msg.battery_side_current_a[k]
            values[f'winding_temp_{w}_degc'] = msg.winding_temp_degc[k]
            values[f'surface_temp_{w}_degc'] = msg.surface_temp_degc[k]
        return samples_row(values)

    node = rclpy.create_node('k11_mission_runner')
    return node, Runner(node)


STATUS_NAMES = ('NOMINAL', 'DETECTED', 'ISOLATED', 'IDENTIFIED')


def diagnosis_line(record: Dict[str, Any]) -> str:
    """A progress line for a diagnoser's change of status."""
    status = record['status']
    name = STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f'status {status}'
    parts = []
    for c in record['candidates'][:4]:
        size = '' if c['magnitude'] is None else f" {c['magnitude']:.4g}"
        weight = '?' if c['weight'] is None else f"{c['weight']:.2f}"
        parts.append(f"{c['fault_id']}{size} (w {weight})")
    more = len(record['candidates']) - len(parts)
    return (f"  t={record['stamp_s']:8.2f} s  dx {record['diagnoser'] or '(unnamed)'}: {name}"
            + (f"  {', '.join(parts)}" if parts else '')
            + (f' and {more} more' if more > 0 else ''))


def executed_plan(last_plan_ids: Sequence[int], reached: Sequence[Tuple[int, float]]
                  ) -> List[int]:
    """The plan the run executed: the waypoints reached before the last plan (a decision
    maker plans the goals left), then the last plan's."""
    last = [int(i) for i in last_plan_ids]
    return [int(i) for i, _ in reached if int(i) not in last] + last


def fault_line(fault_id: str, magnitude: float, onset_s: float) -> str:
    """A progress line for a fault the simulator has injected (its onset time)."""
    return f'  t={onset_s:8.2f} s  fault injected: {fault_id} {magnitude:g}'


def waypoint_line(wp_id: int, t_s: float, reward: Optional[float], n_reached: int,
                  plan_id: int) -> str:
    """A progress line for a waypoint reached."""
    return (f'  t={t_s:8.2f} s  waypoint {wp_id} reached'
            + (f' (reward {reward:g})' if reward is not None else '')
            + f', {n_reached} so far, plan {plan_id}')


def plan_line(record: Dict[str, Any]) -> str:
    """A progress line for a new plan from the decision maker."""
    speeds = sorted(set(record['leg_speed_m_s']))
    energy = record['predicted_energy_j']
    return (f"  t={record['stamp_s']:8.2f} s  plan {record['plan_id']} "
            f"({record['planner']}): {record['ids']} at {speeds} m/s"
            + (f", predicted reward {record['predicted_reward']:g}"
               if record['predicted_reward'] is not None else '')
            + (f', {energy / 3600:.1f} Wh' if energy is not None else ''))


def prognosis_line(record: Dict[str, Any]) -> str:
    """A progress line for a prognosis: each constraint's median RUL (or none within the
    horizon) and its probability within the horizon."""
    parts = []
    for e in record['events']:
        pct = dict(zip(e['percentiles'], e['rul_percentiles_s']))
        median = pct.get(50.0)
        if median is None and e['rul_mean_s'] is None:
            parts.append(f"{e['event']} none within {record['horizon_s'] or 0:.0f} s")
        else:
            rul = median if median is not None else e['rul_mean_s']
            p = e['probability_within_horizon']
            parts.append(f"{e['event']} RUL p50 {rul:.0f} s"
                         + (f' (P {p:.2f})' if p is not None and p < 0.995 else ''))
    return (f"  t={record['prediction_time_s']:8.2f} s  px {record['prognoser'] or '(unnamed)'}"
            f" (plan {record['plan_id']}): " + ('; '.join(parts) if parts else 'no events'))


def prognosis_summary(prognoses: List[Dict[str, Any]], eol_events: Sequence[Tuple],
                      out: str) -> str:
    """Summary lines of the run's prognoses, scored against the run's EOL events where
    they happened (k11_px.run_report); writes prognosis_*.png into the run folder."""
    try:
        from k11_px.run_report import score_run
        scores = score_run(prognoses, [(e[0], e[1]) for e in eol_events], out)
    except (ImportError, ValueError) as exc:
        return f'  prognosis:    not scored ({exc})'
    return '\n'.join(f"  {'prognosis:' if k == 0 else '':<13} {s.line()} ({s.figure})"
                     for k, s in enumerate(scores))


def records_jsonl(records: List[Dict[str, Any]]) -> str:
    """One JSON object a line, in the order received (prognoses.jsonl, plans.jsonl)."""
    return ''.join(json.dumps(rec, sort_keys=True, allow_nan=False) + '\n' for rec in records)


def diagnoses_jsonl(diagnoses: Dict[str, List[Dict[str, Any]]]) -> str:
    """One JSON object a line, grouped by diagnoser name (sorted), each diagnoser's in
    the order received: the same run gives the same file."""
    return ''.join(json.dumps(rec, sort_keys=True, allow_nan=False) + '\n'
                   for name in sorted(diagnoses) for rec in diagnoses[name])


def domain_is_busy(domain_id: int) -> bool:
    """True when another rover or simulator (a /k11/sensors or sync publisher) is on the
    domain. Looked for with a bare node before the runner's own exists, so nothing of
    this run reaches the other graph."""
    import rclpy

    from k11_conversions import topics
    from k11_conversions.node_main import make_executor
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        probe = rclpy.create_node('k11_domain_probe', context=context)
        executor = make_executor(context=context)
        executor.add_node(probe)
        deadline = time.monotonic() + DISCOVERY_WAIT_S
        busy = False
        while time.monotonic() < deadline and not busy:
            executor.spin_once(timeout_sec=0.1)
            busy = (probe.count_publishers(topics.SENSORS) > 0
                    or probe.count_publishers(topics.SYNC_BLOCK) > 0)
        executor.shutdown()
        probe.destroy_node()
        return busy
    finally:
        rclpy.try_shutdown(context=context)


# ----------------------------------------------------------------------------
def main(argv: Optional[Sequence[str]] = None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        scenario_file, scenario, mission_file, mission, speed = validate(args)
        graph, participants = build_graph(args, scenario_file)
    except UsageError as exc:
        print(f'run_mission: {exc}', file=sys.stderr)
        return EXIT_USAGE

    from k11_core.mission import shortest_open_tour
    tour_m, order = shortest_open_tour(mission)
    env = dict(os.environ, ROS_DOMAIN_ID=str(args.domain_id),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_PYTHON_CHECK_FIELDS='1')
    os.environ.update(env)

    if domain_is_busy(args.domain_id):
        print(f'run_mission: ROS domain {args.domain_id} already carries a /k11/sensors '
              "publisher (another rover or simulator): refusing to mix two rovers' data; "
              'choose another --domain-id', file=sys.stderr)
        return EXIT_USAGE
    try:
        out = make_run_folder(args, scenario.name)
        log_dir = os.path.join(out, 'logs')
        os.makedirs(log_dir)
    except (OSError, UsageError) as exc:
        print(f'run_mission: cannot create the run folder: {exc}', file=sys.stderr)
        return EXIT_USAGE
    if args.record is not None:
        from bag import recorder_process
        bag_dir = os.path.abspath(args.record or os.path.join(out, 'bag'))
        if os.path.exists(bag_dir):
            print(f'run_mission: --record: {bag_dir} exists (a bag folder must be new)',
                  file=sys.stderr)
            return EXIT_USAGE
        topics_wanted = [t.strip() for t in args.record_topics.split(',') if t.strip()]
        spec = recorder_process(
            bag_dir, topics=topics_wanted, storage=args.record_storage, sync=True,
            custom_data={'scenario': scenario.name, 'seed': scenario.seed,
                         'source': 'simulator'}, name=BAG_RECORDER)
        graph = Graph(path=graph.path, args=dict(graph.args), processes=graph.processes + (spec,))

    import rclpy

    from k11_conversions.node_main import make_executor
    rclpy.init(domain_id=args.domain_id)
    node, runner = make_runner_node(args, mission, order, speed)
    executor = make_executor()
    executor.add_node(node)

    print(f"K11 mission '{mission.name}' ({len(mission.waypoints)} goals, tour {tour_m:.0f} m), "
          f"scenario '{scenario.name}', {speed:g} m/s, controller {args.controller}, until "
          f"{args.max_sim_time:g} s or EOL "
          f"{'(any)' if args.stop_on is None else ', '.join(args.stop_on) or '(none)'}; "
          f"graph {os.path.relpath(args.graph, ROOT)} ({', '.join(graph.labels)}; sync "
          f"{', '.join(participants)}); ROS domain {args.domain_id}; run folder {out}",
          flush=True)

    supervisor = ProcessSupervisor()
    stop_signal = []
    supervisor.install_signal_handlers(lambda signum: stop_signal.append(signum))
    wall_start = time.monotonic()
    watch = ProgressWatch(args.hang_timeout)
    end_reason, exit_code = '', EXIT_OK
    try:
        for spec in graph.processes:
            supervisor.start(spec.label, command_line(spec),
                             os.path.join(log_dir, f'{spec.label}.log'), process_env(spec, env))
        last_print = last_domain_check = -math.inf
        while not end_reason:
            executor.spin_once(timeout_sec=0.05)
            truth, progress = runner.truth, runner.progress
            t_s = runner.block_end_s
            wall = time.monotonic() - wall_start
            watch.update(t_s)
            if wall < LATE_DISCOVERY_S and wall - last_domain_check >= 1.0:
                last_domain_check = wall
                if runner.other_rover_seen():
                    end_reason = (f'ROS domain {args.domain_id} carries another /k11/sensors '
                                  'or sync publisher (another rover or simulator): stopped so '
                                  "two rovers' data do not mix; choose another --domain-id")
                    exit_code = EXIT_USAGE
                    break
            if runner.end_reason:
                end_reason = runner.end_reason
            elif stop_signal:
                end_reason = f'interrupted ({signal.Signals(stop_signal[0]).name})'
                exit_code = EXIT_SIGNAL.get(stop_signal[0], 130)
            else:
                for label, code in supervisor.poll():
                    end_reason = f"node process '{label}' exited with code {code}"
                    exit_code = EXIT_NODE_DIED
                if not end_reason and watch.stalled():
                    end_reason = (f'hung: no simulated-time progress for {args.hang_timeout:g} s '
                                  f'at t={t_s:.1f} s, waiting for {runner.waiting_for()}')
                    exit_code = EXIT_HUNG
                elif not end_reason and wall > args.wall_timeout:
                    end_reason = f'wall timeout {args.wall_timeout:g} s'
                    exit_code = EXIT_WALL_TIMEOUT
            if not args.quiet and (wall - last_print >= 5.0 or end_reason) and truth:
                last_print = wall
                soc = 100 * float(np.mean(truth.cell_soc))
                tt = time_of(truth)
                planned = (len(executed_plan(runner.plans[-1]['ids'], runner.reached))
                           if args.dm is not None and runner.plans else len(order))
                print(f'  t={tt:8.0f} s ({tt / max(wall, 1e-9):5.0f}x)  pos=({truth.x_m:7.1f},'
                      f'{truth.y_m:7.1f}) m  SOC {soc:5.1f} %  reached {len(runner.reached)}/'
                      f'{planned}  next w{progress.current_waypoint_id if progress else "?"}',
                      flush=True)
    except KeyboardInterrupt:
        end_reason, exit_code = 'interrupted (SIGINT)', 130
    finally:
        # CPU per process before they stop (the benchmark reads it from run_info.json).
        cpu = {label: process_cpu_s(pid) for label, pid in supervisor.pids.items()}
        cpu[RECORDER] = time.process_time()
        peak_mb = {label: process_peak_rss_mb(pid) for label, pid in supervisor.pids.items()}
        peak_mb[RECORDER] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
        supervisor.stop_all(first_signal=signal.SIGTERM)
        supervisor.restore_signal_handlers()
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    wall_time_s = time.monotonic() - wall_start
    if exit_code != EXIT_OK:
        print(f'run_mission: {end_reason}; logs in {log_dir}', file=sys.stderr)
    runner.flush_events()
    return save_results(args, out, scenario, mission, order, speed, runner, graph, participants,
                        end_reason, exit_code, wall_time_s, cpu, peak_mb)


def time_of(truth: GroundTruth) -> float:
    return truth.header.stamp.sec + truth.header.stamp.nanosec * 1e-9


def save_results(args: argparse.Namespace, out: str, scenario: Scenario, mission: Mission,
                 order: Sequence[int], speed: float, runner: Any, graph: Graph,
                 participants: List[str], end_reason: str, exit_code: int, wall_time_s: float,
                 cpu: Dict[str, Optional[float]],
                 peak_mb: Optional[Dict[str, Optional[float]]] = None) -> int:
    from k11_core.report import RunRecord, plot_run, summary_text
    info = {'command': sys.argv, 'exit_code': exit_code, 'end_reason': end_reason,
            'wall_time_s': round(wall_time_s, 3), 'ros_domain_id': args.domain_id,
            'sim_time_s': runner.block_end_s, 'cpu_s': cpu, 'peak_rss_mb': peak_mb or {},
            'graph_file': os.path.abspath(args.graph), 'sync_participants': participants,
            'started': datetime.datetime.now().isoformat(timespec='seconds')}
    if not runner.rows:
        print(f'no ground truth was recorded ({end_reason}); see {out}/logs', file=sys.stderr)
        try:
            atomic_write(os.path.join(out, 'run_info.json'), json.dumps(info, indent=2) + '\n')
        except OSError:
            pass
        return exit_code or EXIT_NODE_DIED
    record = RunRecord(
        scenario=scenario.name, controller=args.controller,
        waypoints=[(w.id, w.x_m, w.y_m, float(w.reward)) for w in mission.waypoints],
        plan=executed_plan(runner.plans[-1]['ids'], runner.reached)
        if args.dm is not None and runner.plans else list(order), cruise_speed_m_s=speed,
        samples=runner.samples(),
        reached=runner.reached, eol_events=runner.eol_events,
        faults=list(runner.faults.values()), end_reason=end_reason,
        wall_time_s=wall_time_s)
    text = summary_text(record)
    try:
        record.save(os.path.join(out, 'run.npz'))
        atomic_write(os.path.join(out, DIAGNOSES_FILE), diagnoses_jsonl(runner.diagnoses))
        atomic_write(os.path.join(out, PROGNOSES_FILE), records_jsonl(runner.prognoses))
        atomic_write(os.path.join(out, PLANS_FILE), records_jsonl(runner.plans))
        if runner.diagnoses or runner.prognoses or (args.dm is not None and runner.plans):
            from k11_core.timeline import events, timeline_figure
            rows = events(list(runner.faults.values()),
                          [r for name in sorted(runner.diagnoses) for r in runner.diagnoses[name]],
                          runner.prognoses, runner.plans if args.dm is not None else [],
                          runner.reached)
            tmp = os.path.join(out, '.timeline.tmp.png')
            try:
                timeline_figure(tmp, f'{scenario.name}: the run of the loop', rows,
                                runner.block_end_s)
                os.replace(tmp, os.path.join(out, 'timeline.png'))
            finally:
                if os.path.exists(tmp):
                    os.unlink(tmp)
        if args.dm is not None and runner.plans:
            text += '\n' + '\n'.join(f"  {'plans:' if k == 0 else '':<13} {plan_line(r).strip()}"
                                     for k, r in enumerate(runner.plans))
        if runner.prognoses:
            text += '\n' + prognosis_summary(runner.prognoses, runner.eol_events, out)
        atomic_write(os.path.join(out, 'summary.txt'), text + '\n')
        atomic_write(os.path.join(out, 'graph.launch.yaml'), to_yaml(graph))
        atomic_write(os.path.join(out, 'run_info.json'), json.dumps(info, indent=2) + '\n')
        png = os.path.join(out, '.mission.tmp.png')
        try:
            plot_run(record, png)
            os.replace(png, os.path.join(out, 'mission.png'))
        finally:
            if os.path.exists(png):
                os.unlink(png)
    except OSError as exc:
        print(text)
        print(f'run_mission: could not save the results in {out}: {exc}', file=sys.stderr)
        return exit_code or EXIT_SAVE_FAILED
    print(text)
    print(f'run folder: {out} (mission.png, summary.txt, run.npz, {DIAGNOSES_FILE}, '
          f'{PROGNOSES_FILE}, ' + ('bag/, ' if args.record == '' else '')
          +
          'run_info.json, graph.launch.yaml, logs/)')
    return exit_code


if __name__ == '__main__':
    sys.exit(main())
