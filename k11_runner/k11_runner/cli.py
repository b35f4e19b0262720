"""``./k11 mission`` / ``python -m k11_runner``: parse -> run -> exit code.

Run a K11 mission through the node graph and leave a run folder behind. By default the
whole PDM loop (k11_bringup's ``loop.launch.yaml``: the simulator and the locomotion
controller in one process, QED, the prognoser and the decision maker) on the paper's
parasitic-load scenario (8.2); ``--no-loop`` runs the bare graph (``bare.launch.yaml``)
plus the roles given. Every option is a field of :class:`k11_runner.RunSpec`;
``--spec FILE`` reads them from YAML (options given on the command line win).
"""
from __future__ import annotations

import argparse
import sys
from typing import Any, Dict, Optional, Sequence

from .processes import ORACLE
from .runner import EXIT_USAGE, PREFIX, run
from .runner import __doc__ as RUN_DOC
from .spec import (
    CONTROLLERS,
    DEFAULT_MAX_SIM_TIME_S,
    ENGINES,
    NO_SYNC_PACE,
    ROLES,
    STORAGES,
    RunSpec,
    SpecError,
)

# option dest -> RunSpec field
FIELDS = {'scenario': 'scenario', 'loop': 'loop', 'mission': 'mission', 'speed': 'speed_m_s',
          'controller': 'controller', 'lc_diagnosers': 'lc_diagnosers',
          'max_sim_time': 'max_sim_time_s', 'out': 'out',
          'force': 'force', 'runs_dir': 'runs_dir', 'domain_id': 'domain_id',
          'wall_timeout': 'wall_timeout_s', 'hang_timeout': 'hang_timeout_s',
          'startup_timeout': 'startup_timeout_s',
          'oracle_diagnosis': 'oracle_delay_s', 'graph': 'graph', 'dx': 'dx', 'px': 'px',
          'dm': 'dm', 'no_sync': 'no_sync', 'pace': 'max_real_time_factor', 'record': 'record',
          'record_topics': 'record_topics', 'record_storage': 'record_storage',
          'quiet': 'quiet', 'attach': 'attach', 'engine': 'engine',
          'gs': 'gs', 'gs_port': 'gs_port'}


def parser() -> argparse.ArgumentParser:
    exit_codes = RUN_DOC.split('Exit codes (')[1].split('\n\n')[0]
    p = argparse.ArgumentParser(
        prog='run_mission', description=__doc__.split('\n\n')[1],
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog='Exit codes (' + exit_codes, argument_default=argparse.SUPPRESS)
    p.add_argument('--spec', metavar='FILE',
                   help='a YAML file of RunSpec fields (docs: k11_runner/README.md); the '
                        'options below override it')
    p.add_argument('--scenario',
                   help='scenario YAML file, or the name of one in '
                        'src/k11_core/k11_core/data/scenarios (default: parasitic_load; with '
                        '--no-loop nominal)')
    p.add_argument('--loop', action=argparse.BooleanOptionalAction,
                   help='the whole PDM loop (the default): graph "loop" (QED, the prognoser, '
                        'the decision maker: each replaceable with --dx/--px/--dm). --no-loop: '
                        'graph "bare" (the simulator and the controller) and the roles given '
                        'with --dx/--px/--dm; without --dm the runner plans (the shortest tour '
                        'through every goal at the cruise speed)')
    p.add_argument('--mission', help='mission YAML file (default: the reference)')
    p.add_argument('--speed', type=float,
                   help="cruise speed, m/s (default: the scenario's cruise_speed_m_s, else "
                        "the mission file's)")
    p.add_argument('--controller', choices=CONTROLLERS,
                   help='locomotion control law (auto = friction-robust when a friction '
                        "fault is identified; friction_robust = always eqs. 52-57; default: "
                        "from the scenario's locomotion, "
                        'proportional -> proportional, friction_robust -> auto; else auto)')
    p.add_argument('--lc-diagnosers', metavar='all|none|NAMES',
                   help='the diagnosers the locomotion controller acts on: all (default), '
                        'none (the plant depends on no diagnoser, as dx-score runs it), or '
                        'comma-separated names (qed, mmae, oracle, ...)')
    p.add_argument('--max-sim-time', type=float,
                   help="stop after this much simulated time, s (default: the scenario's "
                        f'duration_s, else {DEFAULT_MAX_SIM_TIME_S:g})')
    p.add_argument('--out', help='run folder (default RUNS_DIR/<time>_<scenario>, made '
                                 'unique); an existing folder is refused unless --force')
    p.add_argument('--force', action='store_true', help='replace an existing --out folder')
    p.add_argument('--runs-dir', help='where default run folders go (default: runs/ of the '
                                      "working directory; ./k11 mission: the checkout's)")
    p.add_argument('--domain-id', type=int,
                   help='ROS_DOMAIN_ID of the run (default: $ROS_DOMAIN_ID, else one derived '
                        'from the process id, so concurrent runs do not meet)')
    p.add_argument('--wall-timeout', type=float,
                   help='give up after this much wall time, s (default 3600; exit 5)')
    p.add_argument('--hang-timeout', type=float,
                   help='a run whose simulated time does not advance for this much wall '
                        'time is stopped, naming the node it waits for, s (default 60; exit 4)')
    p.add_argument('--startup-timeout', type=float,
                   help='the same limit before simulated time first advances, s (default 300: '
                        'the start-up imports, compiles kernels on a cold cache, calibrates '
                        'and solves the first plan; exit 4)')
    p.add_argument('--oracle-diagnosis', type=float, metavar='DELAY_S',
                   help="start the oracle diagnoser (k11_dx oracle_node, process and sync "
                        f"participant {ORACLE}): the simulator's true faults as a perfect "
                        'diagnosis (IDENTIFIED, diagnoser "oracle") DELAY_S after each onset, '
                        'effective at the next sync block; isolates LC/PX/DM evaluation from '
                        'diagnosis errors (default: off)')
    p.add_argument('--graph',
                   help='graph: a launch file of k11_bringup by name (loop, bare, standins) '
                        'or PKG/NAME, or a path (ROS 2 YAML launch format; default loop, '
                        'with --no-loop bare)')
    for role in ROLES:
        p.add_argument(f'--{role}', nargs='+', metavar='PKG EXE | CMD',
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
    p.add_argument('--no-sync', action='append', choices=ROLES, metavar='ROLE',
                   help='do not wait for this role at the sync point (a node that does not '
                        'speak SyncAck; the run is then not reproducible); simulated time '
                        'starts once a node of each such process has joined (subscribed to '
                        "the role's inputs), and the run is paced (--pace)")
    p.add_argument('--pace', type=float, metavar='X',
                   help='run simulated time at most X times faster than real time (the '
                        'recorder holds its sync ack of block k until start + t_k / X), so a '
                        'node outside the sync point keeps up; inf = unlimited (default: '
                        f'unlimited, with --no-sync {NO_SYNC_PACE:g})')
    p.add_argument('--record', nargs='?', const='', metavar='BAG_DIR',
                   help='record the run as a rosbag2 bag (k11_bags bag_record, a sync '
                        'participant: nothing published is lost): into BAG_DIR (must not '
                        'exist), default <run folder>/bag; see k11_bags/README.md')
    p.add_argument('--record-topics', metavar='T1,T2',
                   help='topics to record (default: every topic of the topic map)')
    p.add_argument('--record-storage', choices=STORAGES, help='bag storage (default mcap)')
    p.add_argument('--quiet', action='store_true', help='no progress lines')
    p.add_argument('--engine', choices=ENGINES,
                   help="graph (default): every role a process, through the middleware; "
                        "inprocess: the project's own nodes' cores stepped in this process "
                        'with the same block semantics and the same records, bit for bit '
                        "(k11_runner/README.md); a third party's node, --record, --attach and "
                        '--no-sync need the graph')
    p.add_argument('--gs', action='store_true',
                   help='also start the ground station (k11_gs gs_node): a web page of the '
                        'run on 127.0.0.1, its URL (with the session token) printed; manual '
                        'drive wants real-time pacing (--pace 1)')
    p.add_argument('--gs-port', type=int, metavar='PORT',
                   help="the ground station's port (default 8011; 0: any free one)")
    p.add_argument('--attach', action='store_true',
                   help='start no process: join the graph already running on --domain-id '
                        '(e.g. from ros2 launch k11_bringup loop.launch.yaml) as its recorder '
                        '(k11_recorder: the launch files list it among the sync participants), '
                        'publish the mission goals, record and end the run as usual; give the '
                        'same scenario, mission and --loop/--no-loop as the graph was given')
    return p


def spec_from_argv(argv: Sequence[str]) -> RunSpec:
    """The RunSpec of a command line (SpecError on a bad value; argparse exits 2 on a bad
    option)."""
    args = vars(parser().parse_args(list(argv)))
    values: Dict[str, Any] = {}
    spec_file = args.pop('spec', None)
    if spec_file is not None:
        values = RunSpec.from_yaml(spec_file).to_dict()
    for dest, value in args.items():
        name = FIELDS[dest]
        if dest == 'dx':
            value = tuple(tuple(v) if len(v) > 1 else v[0] for v in value)
        elif dest in ('px', 'dm'):
            value = tuple(value) if len(value) > 1 else value[0]
        elif dest == 'record_topics':
            value = tuple(t for t in value.split(','))
        elif dest == 'no_sync':
            value = tuple(value)
        values[name] = value
    values['command'] = tuple(sys.argv[:1]) + tuple(argv)
    try:
        return RunSpec(**values)
    except SpecError as exc:
        text = str(exc)
        for dest, name in FIELDS.items():   # the option's name where the field is named
            if text.startswith(f'{name} '):
                text = f"--{dest.replace('_', '-')}{text[len(name):]}"
        raise SpecError(text) from None


def main(argv: Optional[Sequence[str]] = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        spec = spec_from_argv(argv)
    except SpecError as exc:
        print(f'{PREFIX}: {exc}', file=sys.stderr)
        return EXIT_USAGE
    return run(spec).exit_code


if __name__ == '__main__':
    sys.exit(main())
