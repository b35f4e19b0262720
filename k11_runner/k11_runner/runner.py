"""``run(spec) -> RunResult``: one run of the graph, start to saved run folder.

The graph (a launch file of k11_bringup, by default ``loop``: the simulator and the
controller in one process plus QED, the prognoser and the decision maker) is started
process by process under a :class:`~k11_runner.supervise.ProcessSupervisor` (children
never outlive the runner), the runner joins it as the sync participant
``k11_recorder`` (:class:`~k11_runner.recorder_node.Recorder`), prints the progress
lines, and stops at the first end rule (:mod:`k11_runner.rules`), a dead or hung node,
a signal or the wall timeout. The results so far are saved in every case that started
the graph (the run folder's format: ``docs/RUN_FOLDER.md``).

Exit codes (``RunResult.exit_code``, the command's): 0 the run ended as a mission does
(complete, EOL event, max sim time); 2 bad options or files, or a refused ROS domain
(nothing started; or, when discovery shows the other rover late, stopped in the first
seconds); 3 a node process died; 4 a node hung (no simulated-time progress for
hang_timeout_s of wall time); 5 wall_timeout_s reached; 6 the results could not be
saved (the summary is still printed); 7 disturbed: a stranger published on a topic the
run reads (:mod:`k11_runner.watch`, looked for during the whole run); 130 SIGINT or SIGHUP;
143 SIGTERM.
"""
from __future__ import annotations

import datetime
import json
import math
import os
import resource
import signal
import sys
import time
from dataclasses import dataclass, replace
from typing import IO, TYPE_CHECKING, Any, Callable, Dict, List, Optional, Sequence, Tuple

# Generated messages check their fields (Jazzy skips it unless set); read at the
# import of each message module, so before any; the children get it too.
os.environ.setdefault('ROS_PYTHON_CHECK_FIELDS', '1')

import numpy as np  # noqa: E402

from k11_core.procstat import process_cpu_s, process_peak_rss_mb  # noqa: E402

from .folder import (  # noqa: E402
    atomic_write,
    create_run_folder,
    estimated_size_bytes,
    free_bytes,
    write_records,
)
from .graph import (  # noqa: E402
    Graph,
    GraphError,
    check_executables,
    command_line,
    find_graph,
    load_graph,
    process_env,
    replace_role,
    to_yaml,
)
from .join import ROLE_TOPICS, JoinWait  # noqa: E402
from .processes import (  # noqa: E402
    BAG_RECORDER,
    ORACLE,
    gs_process,
    oracle_process,
    recorder_process,
    with_process,
)
from .progress import status_line  # noqa: E402
from .rules import executed_plan  # noqa: E402
from .runlog import RECORDER  # noqa: E402
from .spec import ROLES, ResolvedRun, RunSpec, SpecError  # noqa: E402
from .supervise import ProcessSupervisor, ProgressWatch  # noqa: E402
from .watch import (  # noqa: E402
    EXIT_DISTURBED,
    PROBE_NODE,
    RUNNER_NODE,
    WATCH_PERIOD_S,
    DomainLock,
    GraphWatch,
    domain_use,
    graph_slots,
    observe,
    runner_node_name,
)

if TYPE_CHECKING:
    from .folder import RunFolder

EXIT_OK, EXIT_USAGE, EXIT_NODE_DIED, EXIT_HUNG, EXIT_WALL_TIMEOUT, EXIT_SAVE_FAILED = \
    0, 2, 3, 4, 5, 6
EXIT_SIGNAL = {signal.SIGINT: 130, signal.SIGHUP: 130, signal.SIGTERM: 143}
DRAIN_S = 40.0   # wall s the end waits for the others' last block (a re-plan: <= 30 s)
DISCOVERY_WAIT_S = 3.5  # wall time to see an existing rover: Fast DDS may take one 3 s
#                         participant-announcement period to show it
# A PKG EXE decision maker added to a graph that lacks one is told the mission's time
# limit, and a prognoser or decision maker the law the controller keeps, under these names
# (the loop's launch file sets the same parameters).
DM_TIME_LIMIT_PARAMETER = 'time_limit_mission_s'
CONTROL_LAW_PARAMETER = 'control_law'
DM_CRUISE_SPEED_PARAMETER = 'cruise_speed_m_s'   # the top speed a leg may take
PREFIX = 'run_mission'   # the runner's one-line messages on stderr start so


@dataclass(frozen=True)
class RunResult:
    """How a run ended. ``folder``: its run folder (None when it did not start)."""
    exit_code: int
    end_reason: str
    folder: Optional[str]
    sim_time_s: float = 0.0
    wall_time_s: float = 0.0

    @property
    def ok(self) -> bool:
        return self.exit_code == EXIT_OK

    def run_folder(self) -> 'RunFolder':
        """The run folder, loaded (``k11_runner.RunFolder``)."""
        from .folder import RunFolder
        if self.folder is None:
            raise ValueError(f'the run did not start ({self.end_reason}): no run folder')
        return RunFolder.load(self.folder)


# -- the graph of a run ------------------------------------------------------------------
def role_labels(spec: RunSpec) -> Dict[str, List[Any]]:
    """The processes of each role the spec gives: [(label, choice), ...] per role."""
    out: Dict[str, List[Any]] = {}
    for role in ROLES:
        given = list(spec.dx) if role == 'dx' else ([getattr(spec, role)]
                                                     if getattr(spec, role) else [])
        out[role] = [(f'k11_{role}' if n == 1 else f'k11_{role}_{n}', choice)
                     for n, choice in enumerate(given, 1)]
    return out


def build_graph(resolved: ResolvedRun) -> Tuple[Graph, List[str]]:
    """The run's graph: the launch file with the run's args, the role replacements, the
    oracle; and the sync participants (the recorder first, then each role's processes,
    then the rest, the oracle and the bag recorder last)."""
    spec = resolved.spec
    try:
        path = find_graph(spec.graph_name)
    except GraphError as exc:
        raise SpecError(f'graph {spec.graph_name}: {exc}') from None
    arg_values = {'scenario_file': resolved.scenario_file,
                  'max_sim_time': repr(float(resolved.max_sim_time_s)),
                  'controller': resolved.controller,
                  'lc_diagnosers': spec.lc_diagnosers.strip() or 'all',
                  'time_limit_mission_s': repr(float(resolved.mission_time_limit_s)),
                  'cruise_speed_m_s': repr(float(resolved.speed_m_s)),
                  # The oracle needs truth often enough to honour its delay.
                  'truth_rate_hz': '4.0' if spec.oracle_delay_s is not None else '1.0'}
    try:
        graph = load_graph(path, arg_values=arg_values)
    except (GraphError, OSError) as exc:
        raise SpecError(f'graph {path}: {exc}') from None
    declared = graph.args.get('sync_participants', RECORDER)
    named = [p.strip() for p in str(declared).split(',') if p.strip()]
    given = role_labels(spec)
    roles_of = {}   # label -> role, for every role process of the run
    for label in graph.labels:
        for role in ROLES:
            if label == f'k11_{role}' or label.startswith(f'k11_{role}_') and label != ORACLE:
                roles_of[label] = role
    for role, pairs in given.items():
        for label, _ in pairs:
            roles_of[label] = role
    participants = [RECORDER]
    for role in ROLES:
        labels = [p for p in named if roles_of.get(p) == role]
        labels += [label for label, _ in given[role] if label not in labels]
        if role not in spec.no_sync:
            participants += labels
    participants += [p for p in named if p not in participants and p not in roles_of]
    if spec.oracle_delay_s is not None and ORACLE not in participants:
        participants.append(ORACLE)
    if spec.record is not None and BAG_RECORDER not in participants:
        participants.append(BAG_RECORDER)   # its process is added once the folder exists
    # Read again with the final participant list, so the simulator's parameter carries it.
    try:
        graph = load_graph(path, arg_values={'sync_participants': ','.join(participants),
                                             **arg_values})
        in_file = set(graph.labels)
        for role, pairs in given.items():
            for n, (label, choice) in enumerate(pairs, 1):
                if isinstance(choice, str) and n > 1:
                    # The n-th diagnoser must not take the first one's name (and sync place).
                    choice = f'{choice} --ros-args -r __node:={label}'
                graph = replace_role(graph, label, choice)
                if isinstance(choice, tuple) and label not in in_file:
                    for name, value in role_parameters(resolved, role):
                        graph = with_parameter(graph, label, name, value)
        if spec.oracle_delay_s is not None and ORACLE not in graph.labels:
            graph = with_process(graph, oracle_process(spec.oracle_delay_s))
    except (GraphError, OSError) as exc:
        raise SpecError(f'graph {path}: {exc}') from None
    problems = check_executables(graph)
    if problems:
        raise SpecError(f'graph {path}: ' + '; '.join(problems))
    return graph, participants


def join_waits(graph: Graph, spec: RunSpec, participants: Sequence[str],
               recorder_node: str = 'k11_mission_runner'
               ) -> Tuple[Tuple[JoinWait, ...], Tuple[str, ...]]:
    """The processes block 0 waits for outside the sync point (each of a ``--no-sync``
    role) and the node names the graph accounts for otherwise: the sync participants,
    the recorder's node and the node names of the graph's other processes
    (k11_runner.join)."""
    waits = []
    for label in graph.labels:
        for role in spec.no_sync:
            if label == f'k11_{role}' or (label.startswith(f'k11_{role}_')
                                          and label != ORACLE):
                waits.append(JoinWait(label, role, ROLE_TOPICS[role]))
    waiting = {w.label for w in waits}
    known = [recorder_node, *participants]
    known += [p.node_name for p in graph.processes
              if p.node_name and p.label not in waiting and p.node_name not in known]
    return tuple(waits), tuple(known)


def role_parameters(resolved: ResolvedRun, role: str) -> List[Tuple[str, Any]]:
    """What a PKG EXE node of ``role`` added to a graph without one is told of the run: the
    decision maker the mission's time limit; the prognoser and the decision maker a control
    law fixed by the controller option (auto: they follow the diagnoses as the controller
    does)."""
    out: List[Tuple[str, Any]] = []
    if role == 'dm':
        out.append((DM_TIME_LIMIT_PARAMETER, float(resolved.mission_time_limit_s)))
        out.append((DM_CRUISE_SPEED_PARAMETER, float(resolved.speed_m_s)))
    if role in ('px', 'dm') and resolved.controller != 'auto':
        out.append((CONTROL_LAW_PARAMETER, resolved.controller))
    return out


def with_parameter(graph: Graph, label: str, name: str, value: Any) -> Graph:
    """A new graph whose node process ``label`` also gets parameter ``name`` (replaced if set)."""
    processes = tuple(
        replace(spec, parameters=tuple(p for p in spec.parameters if p[0] != name)
                + ((name, value),)) if spec.label == label and spec.kind == 'node' else spec
        for spec in graph.processes)
    return Graph(path=graph.path, args=dict(graph.args), processes=processes)


def domain_is_busy(domain_id: int, probe_name: str = PROBE_NODE) -> str:
    """Why the domain is in use ('' = free): a publisher on a topic a run reads (another
    rover, simulator, run or a stale node) or an earlier runner's node (its domain probe
    or its recorder, whose names carry their start: ``k11_runner.watch.domain_use``).
    Looked for with a bare node (``probe_name``, publishing nothing a run reads) before the
    runner's own exists, so nothing of this run reaches the other graph."""
    import rclpy

    from k11_conversions.node_main import make_executor
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        probe = rclpy.create_node(probe_name, context=context)
        executor = make_executor(context=context)
        executor.add_node(probe)
        deadline = time.monotonic() + DISCOVERY_WAIT_S
        busy = ''
        while time.monotonic() < deadline and not busy:
            executor.spin_once(timeout_sec=0.1)
            busy = domain_use(*observe(probe), probe_name)
        executor.shutdown()
        probe.destroy_node()
        return busy
    finally:
        rclpy.try_shutdown(context=context)


def look_for_strangers(strangers: GraphWatch, node: Any, domain: int,
                       started: bool) -> Tuple[str, int]:
    """One look of the watch (k11_runner.watch) through the runner's node: ('', 0), or why
    the run stops and its exit code: 2 when an earlier run is on the domain (this run is
    the newcomer) or a stranger was there before simulated time started; 7 when a stranger
    published on a topic the run reads after it had started."""
    verdict = strangers.look(*observe(node), started=started)
    if verdict.older_run:
        return (f"ROS domain {domain} is in use by an earlier run (node "
                f"'{verdict.older_run}'): this run, the newcomer, stops; choose another "
                '--domain-id'), EXIT_USAGE
    if not verdict.strangers:
        return '', EXIT_OK
    first = verdict.strangers[0]
    more = len(verdict.strangers) - 1
    tail = f' and {more} more' if more else ''
    if not started:
        return (f'ROS domain {domain} is in use: {first.line()}{tail}, before simulated time '
                'started: refusing to mix two runs; choose another --domain-id'), EXIT_USAGE
    return f'disturbed: {first.line()}{tail}', EXIT_DISTURBED


def start_hold_text(strangers: GraphWatch) -> str:
    """What holds the run at t = 0 before its recorder may start it (for a hang report)."""
    if strangers.unseen:
        return ("the domain watch to see this graph's node(s) "
                f"{', '.join(strangers.unseen)} (the run starts once discovery shows them)")
    return 'the domain watch (it starts the run once the domain has been seen clear)'


# -- the run -----------------------------------------------------------------------------
def printers(stdout: Optional[IO[str]] = None, stderr: Optional[IO[str]] = None
             ) -> Tuple[Callable[[str], None], Callable[[str], None]]:
    """(emit, problem) of a run: lines to ``stdout`` (default sys.stdout), one-line
    problems prefixed with PREFIX to ``stderr`` (default sys.stderr), each flushed."""
    out_stream = stdout if stdout is not None else sys.stdout
    err_stream = stderr if stderr is not None else sys.stderr

    def emit(line: str) -> None:
        print(line, file=out_stream, flush=True)

    def problem(text: str) -> None:
        print(f'{PREFIX}: {text}', file=err_stream, flush=True)

    return emit, problem


def _in_process_engine() -> Callable[..., RunResult]:
    """``k11_inprocess.run_in_process``, found at run time (k11_inprocess depends on this
    package and on the nodes' packages: importing it here at build time would be a cycle);
    SpecError when it is not installed."""
    import importlib
    try:
        return importlib.import_module('k11_inprocess.engine').run_in_process
    except ImportError as exc:
        raise SpecError(f"engine 'inprocess': the package k11_inprocess is not installed "
                        f'({exc})') from None


def run(spec: RunSpec, stdout: Optional[IO[str]] = None,
        stderr: Optional[IO[str]] = None) -> RunResult:
    """Run ``spec`` through the graph; the header, progress lines and summary go to
    ``stdout`` (default sys.stdout), one-line problems to ``stderr`` (default sys.stderr).
    A bad spec or file, a busy domain or a run folder that cannot be made returns exit
    code 2 with nothing started. Call from the main thread (signal handlers)."""
    if spec.engine == 'inprocess':
        return _in_process_engine()(spec, stdout, stderr)
    emit, problem = printers(stdout, stderr)
    try:
        resolved = spec.resolve()
        graph, participants = build_graph(resolved)
    except SpecError as exc:
        problem(str(exc))
        return RunResult(EXIT_USAGE, str(exc), None)

    from k11_core.mission import shortest_open_tour
    mission, scenario = resolved.mission, resolved.scenario
    tour_m, order = shortest_open_tour(mission)
    domain = resolved.domain_id
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_PYTHON_CHECK_FIELDS='1')

    target = spec.out or spec.runs_dir
    needed = estimated_size_bytes(resolved.max_sim_time_s, bag=spec.record == '')
    try:
        free = free_bytes(target)
    except OSError as exc:
        free, needed = 0, 1
        problem(f'cannot check the free space at {target}: {exc}')
    if free < needed:
        text = (f'not enough free space for the run folder at {os.path.abspath(target)}: '
                f'{free / 1e6:.1f} MB free, the run needs about {needed / 1e6:.1f} MB '
                f'({resolved.max_sim_time_s:g} s simulated)')
        problem(text)
        return RunResult(EXIT_USAGE, text, None)
    if spec.record:
        bag_free = free_bytes(spec.record)
        bag_needed = estimated_size_bytes(resolved.max_sim_time_s, bag=True) - needed
        if bag_free < bag_needed:
            text = (f'not enough free space for the bag at {os.path.abspath(spec.record)}: '
                    f'{bag_free / 1e6:.1f} MB free, it needs about {bag_needed / 1e6:.1f} MB')
            problem(text)
            return RunResult(EXIT_USAGE, text, None)
    # Of two runs on one domain the earlier goes on and the newcomer refuses: at once by
    # the domain's lock on this machine; by what the probe sees of any other graph; and
    # the run's nodes carry its start (k11_runner.watch), so its watch can tell.
    domain_lock = DomainLock(domain)
    busy = domain_lock.acquire()
    started_ms = int(time.time() * 1000)
    if not busy and not spec.attach:
        busy = domain_is_busy(domain, runner_node_name(PROBE_NODE, started_ms, os.getpid()))
    if busy:
        domain_lock.release()
        text = (f'ROS domain {domain} is in use: {busy} (another rover, simulator or run): '
                'refusing to mix two runs; choose another --domain-id')
        problem(text)
        return RunResult(EXIT_USAGE, text, None)
    try:
        out = create_run_folder(spec.out, spec.force, spec.runs_dir, scenario.name)
        log_dir = os.path.join(out, 'logs')
        os.makedirs(log_dir)
    except (OSError, ValueError) as exc:
        domain_lock.release()
        problem(f'cannot create the run folder: {exc}')
        return RunResult(EXIT_USAGE, f'cannot create the run folder: {exc}', None)
    if spec.record is not None:   # a folder of its own was checked new by resolve()
        bag_dir = os.path.abspath(spec.record or os.path.join(out, 'bag'))
        graph = with_process(graph, recorder_process(
            bag_dir, topics=spec.record_topics, storage=spec.record_storage, sync=True,
            custom_data={'scenario': scenario.name, 'seed': scenario.seed,
                         'source': 'simulator'}, name=BAG_RECORDER))

    gs_url_file = os.path.join(out, 'gs_url.txt')
    if spec.gs and not spec.attach:   # the ground station (issue 28): not a participant
        graph = with_process(graph, gs_process(spec.gs_port, gs_url_file,
                                               sensor_stream=spec.real_time_factor <= 2.0))
    gs_url_shown = not spec.gs

    import rclpy

    from k11_conversions.convert import time_to_seconds
    from k11_conversions.node_main import make_executor

    from .recorder_node import RecorderSettings, make_recorder_node

    has_dm = spec.has_role('dm')
    waits, known_nodes = join_waits(graph, spec, participants)
    settings = RecorderSettings(mission=mission, order=tuple(order), speed_m_s=resolved.speed_m_s,
                                decision_maker=has_dm, max_sim_time_s=resolved.max_sim_time_s,
                                stop_on=resolved.stop_on, progress_lines=not spec.quiet,
                                join=waits, known_nodes=known_nodes,
                                max_real_time_factor=spec.real_time_factor)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node_name = runner_node_name(RUNNER_NODE, started_ms, os.getpid())
    node, recorder = make_recorder_node(settings, context=context, emit=emit, name=node_name,
                                        hold_start=True)
    strangers = GraphWatch(graph_slots(graph, node_name), node_name)
    executor = make_executor(context=context)
    executor.add_node(node)

    stop_on = resolved.stop_on
    emit(f"K11 mission '{mission.name}' ({len(mission.waypoints)} goals, tour {tour_m:.0f} m), "
         f"scenario '{scenario.name}', {resolved.speed_m_s:g} m/s"
         + (" (the decision maker's top speed level)" if has_dm else '')
         + f', controller {resolved.controller}'
         + ('' if (spec.lc_diagnosers.strip() or 'all') == 'all'
            else f' (acting on the diagnoses of: {spec.lc_diagnosers.strip()})')
         + f', until {resolved.max_sim_time_s:g} s or EOL '
         f"{'(any)' if stop_on is None else ', '.join(stop_on) or '(none)'}; "
         f"graph {spec.graph_name} ({', '.join(graph.labels)}; sync "
         f"{', '.join(participants)}"
         + (f"; not synced, waited for at t = 0: {', '.join(w.label for w in waits)}"
            if waits else '')
         + (f'; paced to at most {spec.real_time_factor:g}x real time'
            if math.isfinite(spec.real_time_factor) else '')
         + f'); ROS domain {domain}; run folder {out}')

    supervisor = ProcessSupervisor()
    stop_signal: List[int] = []
    supervisor.install_signal_handlers(lambda signum: stop_signal.append(signum))
    wall_start = time.monotonic()
    watch = ProgressWatch(spec.hang_timeout_s, startup_timeout_s=spec.startup_timeout_s)
    end_reason, exit_code = '', EXIT_OK
    try:
        for process in () if spec.attach else graph.processes:
            supervisor.start(process.label, command_line(process),
                             os.path.join(log_dir, f'{process.label}.log'),
                             process_env(process, env))
        last_print = last_look = -math.inf
        drain_from: Optional[float] = None
        while not end_reason:
            executor.spin_once(timeout_sec=0.05)
            if not gs_url_shown and os.path.exists(gs_url_file):
                gs_url_shown = True
                with open(gs_url_file, encoding='utf-8') as handle:
                    emit(f'  ground station: {handle.read().strip()}')
            truth, progress = recorder.truth, recorder.progress
            t_s = recorder.block_end_s
            wall = time.monotonic() - wall_start
            watch.update(t_s)
            if wall - last_look >= WATCH_PERIOD_S or recorder.end_reason:
                last_look = wall
                end_reason, exit_code = look_for_strangers(strangers, node, domain,
                                                           recorder.block_index >= 1)
                if end_reason:
                    break
                foreign = recorder.foreign_block_before_start()
                if foreign:
                    end_reason, exit_code = (
                        f'ROS domain {domain} is in use by an earlier run (a SyncBlock of '
                        f'another simulator arrived before this run started: {foreign}): '
                        'this run, the newcomer, stops; choose another --domain-id'), EXIT_USAGE
                    break
                if recorder.hold_start:
                    strangers.see_own_graph(node.get_node_names_and_namespaces())
                if recorder.hold_start and strangers.start_clear():
                    recorder.release_start()     # the domain is this run's: t = 0 may pass
            if recorder.end_reason and drain_from is None:
                drain_from = wall
            if recorder.end_reason and (recorder.drained() or wall - drain_from > DRAIN_S):
                end_reason = recorder.end_reason
                if not recorder.drained():
                    problem(f'the run ended at t={recorder.block_end_s:g} s, but after '
                            f'{DRAIN_S:g} s not every participant had acknowledged that block '
                            '(the record may lack what they published while handling it)')
            elif stop_signal:
                end_reason = f'interrupted ({signal.Signals(stop_signal[0]).name})'
                exit_code = EXIT_SIGNAL.get(stop_signal[0], 130)
            else:
                for label, code in supervisor.poll():
                    end_reason = f"node process '{label}' exited with code {code}"
                    exit_code = EXIT_NODE_DIED
                if not end_reason and watch.stalled():
                    end_reason = (f'hung: no simulated-time progress for '
                                  f'{watch.limit_s:g} s at t={t_s:.1f} s'
                                  + ('' if watch.started else ' (the start-up limit)')
                                  + ', waiting for '
                                  + (start_hold_text(strangers) if recorder.hold_start
                                     else recorder.waiting_for()))
                    exit_code = EXIT_HUNG
                elif not end_reason and wall > spec.wall_timeout_s:
                    end_reason = f'wall timeout {spec.wall_timeout_s:g} s'
                    exit_code = EXIT_WALL_TIMEOUT
            if not spec.quiet and (wall - last_print >= 5.0 or end_reason) and truth:
                last_print = wall
                soc = 100 * float(np.mean(truth.cell_soc))
                tt = time_to_seconds(truth.header.stamp)
                planned = (len(executed_plan(recorder.plans[-1].ids, recorder.reached))
                           if has_dm and recorder.plans else len(order))
                emit(status_line(tt, wall, truth.x_m, truth.y_m, soc, len(recorder.reached),
                                 planned, progress.current_waypoint_id if progress else '?'))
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
        rclpy.try_shutdown(context=context)
    wall_time_s = time.monotonic() - wall_start
    if exit_code != EXIT_OK:
        problem(f'{end_reason}; logs in {log_dir}')
    recorder.flush_events()
    recorder.strangers = [s.line() for s in strangers.reported]
    domain_lock.release()    # the graph is down: the domain is free for the next run
    code = save_results(resolved, out, order, recorder, graph, participants, end_reason,
                        exit_code, wall_time_s, cpu, peak_mb, emit, problem)
    return RunResult(code, end_reason, out, recorder.block_end_s, wall_time_s)


def _prognosis_summary(recorder: Any, out: str) -> str:
    """Summary lines of the run's prognoses, scored against the run's EOL events where
    they happened (k11_px.run_report); writes prognosis_*.png into the run folder."""
    try:
        from k11_px.run_report import score_run
        scores = score_run(recorder.prognoses, [(e[0], e[1]) for e in recorder.eol_events],
                           out)
    except (ImportError, ValueError) as exc:
        return f'  prognosis:    not scored ({exc})'
    return '\n'.join(f"  {'prognosis:' if k == 0 else '':<13} {s.line()} ({s.figure})"
                     for k, s in enumerate(scores))


def _replace_figure(out: str, name: str, draw: Callable[[str], Any]) -> None:
    """Draw a figure into a temporary file and move it into place (whole or not at all)."""
    tmp = os.path.join(out, f'.{name}.tmp.png')
    try:
        draw(tmp)
        os.replace(tmp, os.path.join(out, f'{name}.png'))
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save_results(resolved: ResolvedRun, out: str, order: Sequence[int], recorder: Any,
                 graph: Graph, participants: List[str], end_reason: str, exit_code: int,
                 wall_time_s: float, cpu: Dict[str, Optional[float]],
                 peak_mb: Dict[str, Optional[float]], emit: Callable[[str], None],
                 problem: Callable[[str], None]) -> int:
    """Write the run folder (docs/RUN_FOLDER.md); the exit code of the run.

    Each file is its own step, written whole or not at all: one that fails (a full disk,
    a value a plot cannot draw) is named on stderr and the others are still written, the
    records first; any failure makes the exit code 6 (unless the run had failed before)."""
    from k11_core.report import RunRecord, plot_run, summary_text
    spec = resolved.spec
    has_dm = spec.has_role('dm')
    info = {'command': list(spec.command) or list(sys.argv), 'exit_code': exit_code,
            'end_reason': end_reason, 'wall_time_s': round(wall_time_s, 3),
            'ros_domain_id': resolved.domain_id, 'sim_time_s': recorder.block_end_s,
            'cpu_s': cpu, 'peak_rss_mb': peak_mb or {}, 'graph_file': graph.path,
            'sync_participants': participants, 'spec': spec.to_dict(),
            'started': datetime.datetime.now().isoformat(timespec='seconds')}
    # Another publisher's SyncBlocks refused (k11_core.sync.BlockSequence) and the
    # strangers the watch reported (k11_runner.watch).
    info['sync_intrusions'] = int(getattr(recorder, 'sync_intrusions', 0))
    info['strangers'] = list(getattr(recorder, 'strangers', ()))
    if recorder.join.waits:   # processes outside the sync point: the node taken for each
        info['joined'] = {label: node for label, node, _ in recorder.join.joined_nodes()}
        info['joined_ack_topics'] = list(recorder.join_ack_topics)
        info['real_time_factor'] = spec.real_time_factor
    failed: List[str] = []

    def step(what: str, action: Callable[[], Any]) -> Any:
        try:
            return action()
        except Exception as exc:   # noqa: BLE001 - every failure of a step is reported
            failed.append(what)
            problem(f'could not save {what} in {out}: {type(exc).__name__}: '
                    + ' '.join(str(exc).split()))
            return None

    def write_info() -> None:
        atomic_write(os.path.join(out, 'run_info.json'),
                     json.dumps(info, indent=2, default=str) + '\n')

    if not recorder.rows:
        problem(f'no ground truth was recorded ({end_reason}); see {out}/logs')
        step('the diagnoses, prognoses and plans', lambda: write_records(
            out, recorder.diagnoses, recorder.prognoses, recorder.plans))
        step('run_info.json', write_info)
        return exit_code or EXIT_NODE_DIED
    mission = resolved.mission

    def make_record() -> Any:
        return RunRecord(
            scenario=resolved.scenario.name, controller=resolved.controller,
            waypoints=[(w.id, w.x_m, w.y_m, float(w.reward)) for w in mission.waypoints],
            plan=executed_plan(recorder.plans[-1].ids, recorder.reached)
            if has_dm and recorder.plans else list(order),
            cruise_speed_m_s=resolved.speed_m_s, samples=recorder.samples(),
            reached=recorder.reached, eol_events=recorder.eol_events,
            faults=list(recorder.faults.values()), end_reason=end_reason,
            wall_time_s=wall_time_s)

    record = step('the record', make_record)
    if record is not None:
        step('run.npz', lambda: record.save(os.path.join(out, 'run.npz')))
    step('the diagnoses, prognoses and plans', lambda: write_records(
        out, recorder.diagnoses, recorder.prognoses, recorder.plans))
    text = (step('the summary', lambda: summary_text(record)) if record is not None
            else None) or f'K11 mission run — {end_reason}'
    plans = recorder.plans if has_dm else []
    from .progress import plan_line
    if plans:
        text += '\n' + '\n'.join(f"  {'plans:' if k == 0 else '':<13} {plan_line(r).strip()}"
                                  for k, r in enumerate(plans))
    if recorder.prognoses:
        text += '\n' + (step('the prognosis report', lambda: _prognosis_summary(recorder, out))
                        or '  prognosis:    not scored (see the message above)')
    step('summary.txt', lambda: atomic_write(os.path.join(out, 'summary.txt'), text + '\n'))
    step('graph.launch.yaml', lambda: atomic_write(os.path.join(out, 'graph.launch.yaml'),
                                                   to_yaml(graph)))
    if recorder.diagnoses or recorder.prognoses or plans:
        def timeline() -> None:
            from k11_core.timeline import events, timeline_figure
            rows = events(list(recorder.faults.values()), recorder.all_diagnoses(),
                          recorder.prognoses, plans, recorder.reached)
            _replace_figure(out, 'timeline', lambda path: timeline_figure(
                path, f'{resolved.scenario.name}: the run of the loop', rows,
                recorder.block_end_s))
        step('timeline.png', timeline)
    if record is not None:
        step('mission.png', lambda: _replace_figure(out, 'mission',
                                                    lambda path: plot_run(record, path)))
    if failed:
        info['save_failed'] = failed
    step('run_info.json', write_info)
    emit(text)
    if failed:
        return exit_code or EXIT_SAVE_FAILED
    emit(f'run folder: {out} (mission.png, summary.txt, run.npz, diagnoses.jsonl, '
         'prognoses.jsonl, plans.jsonl, ' + ('bag/, ' if spec.record == '' else '')
         + 'run_info.json, graph.launch.yaml, logs/)')
    return exit_code
