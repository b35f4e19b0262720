"""The in-process engine: the cores of the project's own nodes stepped in one process, with
the graph's block semantics and without the middleware (``RunSpec(engine='inprocess')``,
``./k11 mission --engine inprocess``; ``k11_runner.run`` finds it at run time).

It reads the same graph as the graph engine (``runner.build_graph``: the launch file, the
run's arguments, the role replacements) and gives every node of it the parameters its
process would get (``k11_conversions.params``: the launch file's parameters, parameter
files and ``--ros-args``, resolved without ROS), builds each node's core with the
node's own factory (``sim_setup``, ``lc_from_parameters``, ``dx_from_parameters``,
``px_from_parameters``, ``dm_from_parameters``, ``OracleCore``), and steps them so that
each sees what its node sees at the sync point (``k11_core.sync``), in the same order:

* **before block 0**: each diagnoser's nominal diagnosis; the mission goals to the
  controller, the prognoser and the decision maker, whose first plan (or, without one,
  the runner's shortest tour) the controller follows from t = 0;
* **block k** (1 s, 20 samples): the simulator and the controller step, sample by
  sample (``k11_core.loop.ClosedLoop``, the controller's odometry and progress on their
  schedule, ``k11_core.lc.outputs``); then every participant handles block k: a
  diagnoser its samples; the prognoser its samples, the progress and pose, then the
  diagnoses and plans published while handling block k - 1, then its prediction
  schedule; the decision maker the energy drawn, the progress and pose, then the
  diagnoses and prognoses of block k - 1, then a re-plan when one is due; the recorder
  the truth, estimate, progress and the outputs of block k - 1, then the end rule;
* **what a participant publishes while handling block k** takes effect for the
  controller from the start of block k + 1 and for every other participant when it
  handles block k + 1 (the graph's one-block delay, whatever the machine's load). When
  the run ends at block k, what the others published while handling block k is
  recorded too (the graph's runner waits for it: ``Recorder.drained``).

Values cross between cores the way the messages carry them (``k11_core.wire``: stamps to
1 ns, the odometry's quaternion, the batch's bus power), and records are made with the
same rules (:func:`diagnosis_record_of`, :func:`prognosis_record_of`,
:func:`plan_record_of` equal ``k11_conversions.records`` of the node's message). So the
same seed gives the same records as the graph, bit for bit
(``k11_inprocess/test/test_inprocess_engine.py``). Where several diagnosers publish in one block,
the others take their messages in the graph's process order (on the graph that order is
the middleware's).

It runs only the project's own nodes: a third party's node, a bag recorder, ``attach``
and ``no_sync`` need the graph (one line, exit code 2). ``run_info.json``'s ``cpu_s``
gives the CPU time of each core (the CPU budget per node, ``k11_inprocess/README.md``).

Only the node modules import ROS; this module imports them for their parameter tables
and core factories and never calls rclpy.
"""
from __future__ import annotations

import dataclasses
import math
import os
import resource
import time
from dataclasses import dataclass, field
from typing import IO, Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from k11_core.diagnosis import Candidate, DiagnosisState
from k11_core.plan import Waypoint
from k11_core.records import (
    CandidateRecord,
    DiagnosisRecord,
    EventPrediction,
    PlanRecord,
    PrognosisRecord,
)
from k11_core.sync import block_end_s
from k11_core.timing import PeriodicGate
from k11_core.types import ARRAY_FIELDS
from k11_core.wire import (
    bus_power,
    recorder_yaw,
    through_stamp,
    time_or_nan,
    yaw_from_quaternion,
    yaw_quaternion,
)
from k11_runner.graph import Graph, ProcessSpec, command_line
from k11_runner.runlog import RECORDER, RecorderSettings, RunLog

ENGINE = 'inprocess'

# (package, executable) -> the kind of node the engine steps
NODES = {('k11_sim', 'sim_lc'): 'sim_lc', ('k11_dx', 'qed_node'): 'dx',
         ('k11_dx', 'mmae_node'): 'dx', ('k11_dx', 'oracle_node'): 'oracle',
         ('k11_px', 'px_node'): 'px', ('k11_dm', 'dm_node'): 'dm'}
DEFAULT_NODE_NAMES = {'dx': 'k11_dx', 'oracle': 'k11_dx_oracle', 'px': 'k11_px',
                      'dm': 'k11_dm'}


class EngineError(ValueError):
    """A graph the in-process engine cannot step (one line: which process, and why)."""


# -- records, as the graph's recorder makes them of the nodes' messages -----------------
def _wire_candidates(candidates: Sequence[Any]) -> Tuple[Candidate, ...]:
    """Candidates as a FaultCandidate message carries them (float64 fields)."""
    return tuple(Candidate(fault_id=str(c.fault_id), magnitude=float(c.magnitude),
                           weight=float(c.weight), magnitude_std=float(c.magnitude_std))
                 for c in candidates)


def diagnosis_record_of(state: DiagnosisState, diagnoser: str) -> DiagnosisRecord:
    """The record of the Diagnosis message ``dx_node.diagnosis_msg(state, diagnoser)``."""
    return DiagnosisRecord(
        diagnoser=str(diagnoser), stamp_s=through_stamp(state.stamp_s),
        status=int(state.status), detection_time_s=time_or_nan(state.detection_time_s),
        isolation_time_s=time_or_nan(state.isolation_time_s),
        candidates=tuple(CandidateRecord(str(c.fault_id), float(c.weight), float(c.magnitude),
                                         float(c.magnitude_std)) for c in state.candidates))


def prognosis_record_of(result: Any, prognoser: str) -> PrognosisRecord:
    """The record of the Prognosis message ``px_node.prognosis_msg(result, prognoser)``."""
    job, pred = result.job, result.prediction
    t_s = through_stamp(job.t_s)
    return PrognosisRecord(
        prognoser=str(prognoser), stamp_s=t_s, prediction_time_s=t_s,
        horizon_s=float(pred.horizon_s), plan_id=int(job.plan_id),
        conditioned_speed_m_s=float(job.conditioned_speed_m_s),
        events=tuple(EventPrediction(
            event=str(e.event), time_of_event_s=float(e.time_of_event_mean_s),
            rul_mean_s=float(e.rul_mean_s), rul_std_s=float(e.rul_std_s),
            percentiles=tuple(float(p) for p in e.percentiles),
            rul_percentiles_s=tuple(float(r) for r in e.rul_percentiles_s),
            probability_within_horizon=float(e.probability_within_horizon))
            for e in pred.events))


def plan_record_of(waypoints: Sequence[Waypoint], plan_id: int, planner: str, stamp_s: float,
                   predicted_reward: Optional[float] = None,
                   predicted_energy_j: float = math.nan,
                   predicted_duration_s: float = math.nan) -> PlanRecord:
    """The record of ``k11_conversions.plans.plan_waypoints_to_msg(waypoints, ...)`` stamped
    ``stamp_s`` (``predicted_reward`` None: the sum of the plan's rewards)."""
    stamp = through_stamp(stamp_s)
    reward = (float(sum(w.reward for w in waypoints)) if predicted_reward is None
              else float(predicted_reward))
    return PlanRecord(plan_id=int(plan_id), planner=str(planner),
                      stamp_s=stamp if math.isfinite(stamp) else 0.0,
                      ids=tuple(int(w.id) for w in waypoints),
                      leg_speed_m_s=tuple(float(w.speed_m_s) for w in waypoints),
                      predicted_reward=reward, predicted_energy_j=float(predicted_energy_j),
                      predicted_duration_s=float(predicted_duration_s))


def _wire_waypoints(waypoints: Sequence[Waypoint]) -> List[Waypoint]:
    """A plan as ``msg_to_plan`` gives it back (float64 fields)."""
    return [Waypoint(int(w.id), float(w.x_m), float(w.y_m), float(w.reward),
                     float(w.speed_m_s)) for w in waypoints]


def _wire_goals(waypoints: Sequence[Waypoint]) -> List[Waypoint]:
    """Goals as ``msg_to_goals`` gives them back (no leg speed)."""
    return [Waypoint(int(w.id), float(w.x_m), float(w.y_m), float(w.reward))
            for w in waypoints]


# -- what passes between the cores ------------------------------------------------------
@dataclass(frozen=True)
class DiagnosisOut:
    diagnoser: str
    status: int
    candidates: Tuple[Candidate, ...]
    stamp_s: float
    record: DiagnosisRecord


@dataclass(frozen=True)
class PlanOut:
    plan_id: int
    waypoints: Tuple[Waypoint, ...]
    record: PlanRecord


@dataclass(frozen=True)
class PrognosisOut:
    record: PrognosisRecord


def _diagnosis_out(state: DiagnosisState, diagnoser: str) -> DiagnosisOut:
    return DiagnosisOut(diagnoser, int(state.status), _wire_candidates(state.candidates),
                        through_stamp(state.stamp_s), diagnosis_record_of(state, diagnoser))


@dataclass
class Block:
    """What the simulator's process published in one block."""
    readings: List[Any] = field(default_factory=list)
    commands: List[np.ndarray] = field(default_factory=list)
    truths: List[Tuple[float, Any, list, list]] = field(default_factory=list)
    """(stamp as read, TruthState, active faults (id, magnitude, onset, final), EOL events)."""
    odometry: List[Tuple[float, float, float, float, float]] = field(default_factory=list)
    """(stamp as read, x, y, heading as the reasoners read it, heading as the recorder
    reads it)."""
    progress: List[Tuple[int, List[Tuple[int, float]], bool]] = field(default_factory=list)
    """(plan id, reached (id, t), complete)."""

    def power(self) -> Tuple[np.ndarray, np.ndarray]:
        """(stamps, battery power W) as the decision maker takes them from the batch."""
        n = len(self.readings)
        stamps = np.fromiter((r.stamp_s for r in self.readings), dtype=float, count=n)
        current = np.fromiter((r.bus_current_a for r in self.readings), dtype=float, count=n)
        cells = np.concatenate([np.asarray(r.cell_voltage_v, dtype=float)
                                for r in self.readings])
        return stamps, bus_power(current, cells.reshape(n, ARRAY_FIELDS['cell_voltage_v']))


class Clock:
    """CPU seconds per core (the budget per node)."""

    def __init__(self) -> None:
        self.cpu_s: Dict[str, float] = {}

    def add(self, name: str, since: float) -> float:
        now = time.thread_time()
        self.cpu_s[name] = self.cpu_s.get(name, 0.0) + (now - since)
        return now


# -- the members ----------------------------------------------------------------------
class SimLc:
    """The simulator and the controller of ``k11_sim sim_lc``."""

    def __init__(self, sim_cfg: Dict[str, Any], lc_cfg: Dict[str, Any], clock: Clock,
                 log: Callable[[str], None]) -> None:
        from k11_core.lc.outputs import OutputSchedule
        from k11_core.loop import ClosedLoop
        from k11_lc.lc_node import lc_from_parameters
        from k11_sim.sim_node import sim_setup
        self.setup = sim_setup(sim_cfg)
        self.sim = self.setup.simulator
        self.lc, self.book = lc_from_parameters(lc_cfg)
        self.schedule = OutputSchedule(lc_cfg['odometry_period_s'],
                                       lc_cfg['progress_period_s'])
        self.loop = ClosedLoop(self.sim, self._control, self.setup.safety(), self.setup.dt_s)
        self.period_s = float(sim_cfg['block_period_s'])
        self.truth_gate = PeriodicGate(1.0 / sim_cfg['truth_rate_hz'])
        self.clock = clock
        self.log = log
        self.block = Block()
        self.status = None
        """The controller's status at the last sample (``lc.LcStatus``)."""
        self.finished = False

    def _control(self, reading: Any) -> np.ndarray:
        command, status = self.lc.step(reading, reading.stamp_s)
        self.status = status
        stamp = reading.stamp_s
        pose = status.pose
        if self.schedule.odometry_due(status, stamp):
            z, w = yaw_quaternion(pose.theta_rad)
            self.block.odometry.append((through_stamp(stamp), float(pose.x_m),
                                        float(pose.y_m), yaw_from_quaternion(0.0, 0.0, z, w),
                                        recorder_yaw(z, w)))
        if self.schedule.progress_due(status, stamp):
            progress = status.progress
            self.block.progress.append((int(self.lc.plan_id or 0),
                                        [(int(i), float(t)) for i, t in progress.reached],
                                        status.state == 'finished'))
        return command

    # inputs, as k11_lc's callbacks take them
    def take_goals(self, goals: Sequence[Waypoint]) -> None:
        accepted, reason = self.lc.set_goals(_wire_goals(goals))
        if not accepted:
            self.log(f'k11_lc: mission goals refused: {reason}')

    def take(self, out: Any) -> None:
        t0 = time.thread_time()
        if isinstance(out, PlanOut):
            accepted, reason = self.lc.set_plan(list(out.waypoints), plan_id=out.plan_id)
            if not accepted:
                self.log(f'k11_lc: plan {out.plan_id} rejected: {reason}')
        elif isinstance(out, DiagnosisOut):
            from k11_core.lc.outputs import apply_book
            update = self.book.update(out.diagnoser, out.status, out.candidates, out.stamp_s)
            if update.accepted and not update.ignored and update.changed:
                for level, line in apply_book(self.lc, self.book):
                    if level != 'info':
                        self.log(f'k11_lc: {line}')
        self.clock.add('k11_lc', t0)

    def run_block(self, index: int) -> Block:
        """Simulate block ``index`` (samples in [end(index - 1), end(index)))."""
        self.block = block = Block()
        end_s = block_end_s(index, self.period_s)
        sim, loop, clock = self.sim, self.loop, self.clock
        duration = self.setup.duration_s
        while sim.t_s < end_s - 1e-9 and not self.finished:
            t0 = time.thread_time()
            t_s = sim.t_s
            reading = loop.sense()
            if self.truth_gate.due(t_s):
                truth = sim.truth()
                active = []
                for injection in sim.faults:
                    magnitude = injection.value_at(truth.t_s)
                    if magnitude is not None:
                        active.append((injection.fault_id, float(magnitude),
                                       injection.onset_time_s, float(injection.magnitude)))
                block.truths.append((through_stamp(truth.t_s), truth, active,
                                     [(e.name, float(e.t_s), e.detail)
                                      for e in truth.eol_events]))
            t1 = clock.add('k11_sim', t0)
            sample = loop.respond(reading)
            t2 = clock.add('k11_lc', t1)
            block.readings.append(reading)
            block.commands.append(sample.command_rad_s)
            loop.advance()
            clock.add('k11_sim', t2)
            if duration and sim.t_s >= duration - 1e-9:
                self.finished = True
        return block


class Diagnoser:
    """A ``k11_dx`` qed_node or mmae_node."""

    def __init__(self, name: str, cfg: Dict[str, Any], clock: Clock) -> None:
        from k11_dx.dx_node import dx_from_parameters
        self.name = name
        self.core, self.diagnoser = dx_from_parameters(cfg)
        self.clock = clock

    def start(self) -> List[Any]:
        return [_diagnosis_out(self.core.state(), self.diagnoser)]

    def handle(self, index: int, end_s: float, block: Block, held: List[Any]) -> List[Any]:
        t0 = time.thread_time()
        out = []
        update = self.core.update
        for reading, command in zip(block.readings, block.commands):
            state = update(reading, command)
            if state is not None:
                out.append(_diagnosis_out(state, self.diagnoser))
        self.clock.add(self.name, t0)
        return out


class Oracle:
    """``k11_dx oracle_node`` (synced): the truth's faults as a diagnosis."""

    def __init__(self, name: str, cfg: Dict[str, Any], clock: Clock) -> None:
        from k11_dx.oracle import OracleCore
        self.name = name
        self.core = OracleCore(cfg['delay_s'])
        self.clock = clock

    def start(self) -> List[Any]:
        return [_diagnosis_out(self.core.state(), self.core.name)]

    def handle(self, index: int, end_s: float, block: Block, held: List[Any]) -> List[Any]:
        from k11_dx.oracle import TrueFault
        t0 = time.thread_time()
        out = []
        for t_s, _, active, _ in block.truths:
            faults = [TrueFault(fid, magnitude, float(onset), final)
                      for fid, magnitude, onset, final in active if math.isfinite(onset)]
            state = self.core.update_truth(t_s, faults)
            if state is not None:
                out.append(_diagnosis_out(state, self.core.name))
        self.clock.add(self.name, t0)
        return out


class Prognoser:
    """``k11_px px_node`` (batch input)."""

    def __init__(self, name: str, cfg: Dict[str, Any], clock: Clock,
                 log: Callable[[str], None]) -> None:
        from k11_px.px_node import px_from_parameters
        self.name = name
        self.core, _ = px_from_parameters(cfg)
        self.prognoser = cfg['prognoser_name']
        self.capacity_file = cfg['capacity_file']
        self.clock = clock
        self.log = log
        self._result = None

    def take_goals(self, goals: Sequence[Waypoint]) -> None:
        line = self.core.on_goals(_wire_goals(goals))
        if 'refused' in line:
            self.log(f'k11_px: {line}')

    def _apply(self, out: Any) -> None:
        core = self.core
        if isinstance(out, DiagnosisOut):
            core.on_diagnosis(out.diagnoser, out.status, list(out.candidates), out.stamp_s)
        elif isinstance(out, PlanOut):
            plan = out.waypoints
            line = core.on_plan(out.plan_id, [w.id for w in plan],
                                [(w.x_m, w.y_m) for w in plan], [w.speed_m_s for w in plan])
            if 'refused' in line:
                self.log(f'k11_px: {line}')

    def start(self) -> List[Any]:
        return []

    def handle(self, index: int, end_s: float, block: Block, held: List[Any]) -> List[Any]:
        t0 = time.thread_time()
        core = self.core
        update = core.update
        for reading, command in zip(block.readings, block.commands):
            update(reading, command)
        for plan_id, reached, _ in block.progress:
            core.on_progress(plan_id, [i for i, _ in reached])
        for _, x_m, y_m, heading, _ in block.odometry:
            core.on_pose(x_m, y_m, heading)
        t1 = self.clock.add(f'{self.name}/estimator', t0)
        # held messages apply topic by topic, sorted: /k11/diagnosis before /k11/plan
        for kind in (DiagnosisOut, PlanOut):
            for out in held:
                if isinstance(out, kind):
                    self._apply(out)
        out = []
        scheduler = core.scheduler
        if scheduler.publish_due(end_s):
            result, self._result = self._result, None
            scheduler.finished()
            if result is not None:
                out.append(PrognosisOut(prognosis_record_of(result, self.prognoser)))
        job = core.start_prediction(end_s)
        t2 = self.clock.add(f'{self.name}/estimator', t1)
        if job is not None:
            try:
                self._result = core.run(job)
            except Exception as exc:   # noqa: BLE001 - as the node: a failed prediction is logged
                self.log(f'k11_px: prediction at {job.t_s:.1f} s failed: {exc!r}')
                self._result = None
        self.clock.add(f'{self.name}/predictor', t2)
        return out

    def close(self) -> None:
        if self.capacity_file and self.core.samples:
            from k11_px.capacity_store import save_capacity
            save_capacity(self.capacity_file, self.core.current_estimate())


class DecisionMaker:
    """``k11_dm dm_node``."""

    def __init__(self, name: str, cfg: Dict[str, Any], clock: Clock,
                 log: Callable[[str], None]) -> None:
        from k11_dm.dm_node import dm_from_parameters
        self.name = name
        self.core = dm_from_parameters(cfg)
        self.clock = clock
        self.log = log

    def take_goals(self, goals: Sequence[Waypoint]) -> List[Any]:
        """The goals before block 0: the first plan."""
        t0 = time.thread_time()
        try:
            line = self.core.set_goals(_wire_goals(goals))
        except ValueError as exc:
            self.log(f'k11_dm: mission goals refused, no plan made: {exc}')
            return []
        out = self._replan(0.0) if line != 'unchanged' else []
        self.clock.add(self.name, t0)
        return out

    def _replan(self, t_s: float) -> List[Any]:
        from k11_dm.dm_node import plan_waypoints
        try:
            decision = self.core.replan(t_s)
        except ValueError as exc:
            self.log(f'k11_dm: re-plan at {t_s:.1f} s failed: {exc}')
            return []
        r = decision.result
        if r is None or not decision.publish:
            return []
        waypoints, planner = plan_waypoints(self.core, decision)
        wire = _wire_waypoints(waypoints)
        return [PlanOut(int(decision.plan_id), tuple(wire), plan_record_of(
            wire, decision.plan_id, planner, decision.t_s, r.reward, r.energy_j, r.duration_s))]

    def start(self) -> List[Any]:
        return []

    def handle(self, index: int, end_s: float, block: Block, held: List[Any]) -> List[Any]:
        t0 = time.thread_time()
        core = self.core
        if block.readings:
            core.on_power(*block.power())
        for plan_id, reached, _ in block.progress:
            core.on_progress(plan_id, [i for i, _ in reached])
        for _, x_m, y_m, heading, _ in block.odometry:
            core.on_pose(x_m, y_m, heading)
        # held messages apply topic by topic, sorted: /k11/diagnosis before /k11/prognosis
        for out in held:
            if isinstance(out, DiagnosisOut):
                core.on_diagnosis(out.diagnoser, out.status, list(out.candidates), out.stamp_s)
        for out in held:
            if isinstance(out, PrognosisOut):
                record = out.record
                t_s = record.prediction_time_s
                core.on_prognosis(t_s, record.plan_id,
                                  [t_s + e.rul_median_s for e in record.events])
        result = self._replan(end_s) if core.due() else []
        self.clock.add(self.name, t0)
        return result


# -- the engine -----------------------------------------------------------------------
def _ros_words(process: ProcessSpec) -> List[str]:
    """The ``--ros-args`` words of the process's command line (``graph.command_line``)."""
    argv = command_line(process, lambda package: os.sep)
    words: List[str] = []
    inside = False
    for word in argv[1:]:
        if word == '--ros-args':
            inside = True
        elif word == '--':
            inside = False
        elif inside:
            words.append(word)
    return words


def _node_name(words: Sequence[str], default: str) -> str:
    name = default
    for k, word in enumerate(words[:-1]):
        if word in ('-r', '--remap') and words[k + 1].startswith('__node:='):
            name = words[k + 1].split(':=', 1)[1]
    return name


def node_parameters(process: ProcessSpec, node_name: str, table: Sequence[Any]) -> Dict[str, Any]:
    """The parameters node ``node_name`` of ``process`` would declare (ParameterError)."""
    from k11_conversions.params import parameter_overrides, resolve_parameters
    return resolve_parameters(table, parameter_overrides(_ros_words(process), node_name),
                              node_name)


class Engine:
    """The members of ``graph`` (``participants``: the simulator's sync participants,
    the recorder first) stepped block by block into ``log`` (see the module)."""

    def __init__(self, graph: Graph, participants: Sequence[str], settings: RecorderSettings,
                 log: RunLog, problem: Callable[[str], None]) -> None:
        from k11_conversions.params import ParameterError
        from k11_dm.dm_node import PARAMETERS as DM_PARAMETERS
        from k11_dx.dx_node import PARAMETERS as DX_PARAMETERS
        from k11_dx.oracle_node import PARAMETERS as ORACLE_PARAMETERS
        from k11_lc.lc_node import PARAMETERS as LC_PARAMETERS
        from k11_px.px_node import PARAMETERS as PX_PARAMETERS
        from k11_sim.sim_node import PARAMETERS as SIM_PARAMETERS
        self.settings = settings
        self.log = log
        self.clock = Clock()
        self.problem = problem
        self.sim: Optional[SimLc] = None
        members: Dict[str, Any] = {}
        try:
            for process in graph.processes:
                kind = NODES.get((process.package, process.executable))
                if process.kind != 'node' or kind is None:
                    what = (f'{process.package} {process.executable}' if process.kind == 'node'
                            else ' '.join(process.cmd))
                    raise EngineError(f"process '{process.label}' ({what}) is not one of the "
                                      "project's own nodes: it needs the graph (engine "
                                      "'graph')")
                if kind == 'sim_lc':
                    if self.sim is not None:
                        raise EngineError(f"process '{process.label}': a second simulator")
                    self.sim = SimLc(node_parameters(process, 'k11_sim', SIM_PARAMETERS),
                                     node_parameters(process, 'k11_lc', LC_PARAMETERS),
                                     self.clock, problem)
                    self._check_blocks(process)
                    continue
                words = _ros_words(process)
                name = _node_name(words, process.node_name or DEFAULT_NODE_NAMES[kind])
                if kind == 'dx':
                    table = DX_PARAMETERS
                    if process.executable == 'mmae_node':   # dx_node.mmae_main's default
                        table = tuple(dataclasses.replace(p, default='mmae')
                                      if p.name == 'algorithm' else p for p in DX_PARAMETERS)
                    cfg = node_parameters(process, name, table)
                    if cfg['input'] != 'batch':
                        raise EngineError(f"process '{process.label}': input "
                                          f"'{cfg['input']}' needs the graph")
                    member = Diagnoser(cfg['sync_participant'] or name, cfg, self.clock)
                elif kind == 'oracle':
                    cfg = node_parameters(process, name, ORACLE_PARAMETERS)
                    if not cfg['sync']:
                        raise EngineError(f"process '{process.label}': an unsynced oracle "
                                          'needs the graph')
                    member = Oracle(name, cfg, self.clock)
                elif kind == 'px':
                    cfg = node_parameters(process, name, PX_PARAMETERS)
                    if cfg['input'] != 'batch':
                        raise EngineError(f"process '{process.label}': input "
                                          f"'{cfg['input']}' needs the graph")
                    member = Prognoser(cfg['sync_participant'] or name, cfg, self.clock,
                                       problem)
                else:
                    cfg = node_parameters(process, name, DM_PARAMETERS)
                    member = DecisionMaker(cfg['sync_participant'] or name, cfg, self.clock,
                                           problem)
                if member.name in members:
                    raise EngineError(f"process '{process.label}': participant name "
                                      f"'{member.name}' taken twice")
                members[member.name] = member
        except ParameterError as exc:
            raise EngineError(str(exc)) from None
        if self.sim is None:
            raise EngineError('the graph has no simulator (k11_sim sim_lc)')
        named = [p for p in participants if p != RECORDER]
        strangers = sorted(set(named) - set(members))
        if strangers:
            raise EngineError(f"sync participant(s) {', '.join(strangers)} are not nodes the "
                              "engine steps: they need the graph")
        unsynced = sorted(set(members) - set(named))
        if unsynced:
            raise EngineError(f"node(s) {', '.join(unsynced)} outside the sync point need the "
                              'graph')
        # the graph's process order (its order of handling a block does not matter; the
        # order in which others take several diagnosers' messages of one block does)
        self.members = [members[name] for name in members]
        self.pending: List[Any] = []     # outputs of the last block handled, in order

    @staticmethod
    def _check_blocks(process: ProcessSpec) -> None:
        from k11_sim.sim_node import PARAMETERS
        cfg = node_parameters(process, 'k11_sim', PARAMETERS)
        if cfg['time_mode'] != 'blocks':
            raise EngineError(f"process '{process.label}': time_mode '{cfg['time_mode']}'; "
                              "the engine steps sync blocks (time_mode 'blocks')")

    # -- the run ----------------------------------------------------------------------
    def _record(self, outs: Sequence[Any]) -> None:
        log = self.log
        for out in outs:
            if isinstance(out, DiagnosisOut):
                log.take_diagnosis(out.record)
            elif isinstance(out, PrognosisOut):
                log.take_prognosis(out.record)
            else:
                log.take_plan(out.record)

    def start(self) -> None:
        """Before block 0: the nominal diagnoses, the goals, the first plan; block 0."""
        settings, sim = self.settings, self.sim
        goals = list(settings.mission.waypoints)
        outs: List[Any] = []
        for member in self.members:
            outs += member.start()
        sim.take_goals(goals)   # the recorder publishes the goals first
        for member in self.members:
            if isinstance(member, Prognoser):
                member.take_goals(goals)
        planned = False
        for member in self.members:
            if isinstance(member, DecisionMaker):
                outs += member.take_goals(goals)
                planned = True
        if not planned and not settings.decision_maker:
            from k11_conversions.plans import RUNNER_PLANNER
            from k11_core.plan import plan_from_mission
            plan = _wire_waypoints(plan_from_mission(settings.mission, list(settings.order),
                                                     settings.speed_m_s))
            outs.append(PlanOut(1, tuple(plan), plan_record_of(plan, 1, RUNNER_PLANNER, 0.0)))
        for out in outs:   # the controller holds them before t = 0 (block 0's handshake)
            if isinstance(out, (PlanOut, DiagnosisOut)):
                sim.take(out)
        self._handle(0, 0.0, Block(), outs)

    def _handle(self, index: int, end_s: float, block: Block, held: List[Any]) -> str:
        """Every participant handles block ``index``; the recorder decides whether the run
        ends (its reason, '' = it goes on)."""
        t0 = time.thread_time()
        log = self.log
        for t_s, truth, active, eol in block.truths:
            log.take_truth(t_s, truth, [(fid, final, onset) for fid, _, onset, final in active],
                           eol)
        for stamp_s, x_m, y_m, _, theta in block.odometry:
            log.take_estimate(stamp_s, x_m, y_m, theta)
        for plan_id, reached, complete in block.progress:
            log.take_progress(plan_id, reached, complete)
        self._record(held)
        self.clock.add(RECORDER, t0)
        outs: List[Any] = []
        for member in self.members:
            outs += member.handle(index, end_s, block, held)
        t1 = time.thread_time()
        reason = log.end_at(index, end_s, self.sim.period_s)
        if reason:
            self._record(outs)   # what the others published while handling the last block
        self.clock.add(RECORDER, t1)
        for out in outs:
            if isinstance(out, (PlanOut, DiagnosisOut)):
                self.sim.take(out)
        self.pending = outs
        return reason

    def step(self, index: int) -> str:
        """Simulate block ``index`` (>= 1) and have it handled; the end reason or ''."""
        block = self.sim.run_block(index)
        return self._handle(index, block_end_s(index, self.sim.period_s), block, self.pending)

    def close(self) -> None:
        for member in self.members:
            if isinstance(member, Prognoser):
                try:
                    member.close()
                except (OSError, ValueError) as exc:
                    self.problem(f'capacity file not written: {exc}')


def run_in_process(spec: Any, stdout: Optional[IO[str]] = None,
                   stderr: Optional[IO[str]] = None) -> Any:
    """``runner.run`` with ``spec.engine == 'inprocess'``: the same run folder (records,
    summary, figures, ``run_info.json`` with ``engine`` and the CPU time per core)."""
    from k11_core.mission import shortest_open_tour
    from k11_runner import progress as lines
    from k11_runner.folder import create_run_folder
    from k11_runner.rules import executed_plan
    from k11_runner.runner import (
        EXIT_OK,
        EXIT_USAGE,
        RunResult,
        build_graph,
        printers,
        save_results,
    )
    from k11_runner.spec import SpecError
    emit, problem = printers(stdout, stderr)

    try:
        resolved = spec.resolve()
        graph, participants = build_graph(resolved)
    except SpecError as exc:
        problem(str(exc))
        return RunResult(EXIT_USAGE, str(exc), None)
    mission, scenario = resolved.mission, resolved.scenario
    tour_m, order = shortest_open_tour(mission)
    has_dm = spec.has_role('dm')
    settings = RecorderSettings(mission=mission, order=tuple(order), speed_m_s=resolved.speed_m_s,
                                decision_maker=has_dm, max_sim_time_s=resolved.max_sim_time_s,
                                stop_on=resolved.stop_on, progress_lines=not spec.quiet)
    log = RunLog(settings, emit)
    try:
        engine = Engine(graph, participants, settings, log, problem)
    except EngineError as exc:
        problem(str(exc))
        return RunResult(EXIT_USAGE, str(exc), None)
    try:
        out = create_run_folder(spec.out, spec.force, spec.runs_dir, scenario.name)
        os.makedirs(os.path.join(out, 'logs'))
    except (OSError, ValueError) as exc:
        problem(f'cannot create the run folder: {exc}')
        return RunResult(EXIT_USAGE, f'cannot create the run folder: {exc}', None)
    emit(f"K11 mission '{mission.name}' ({len(mission.waypoints)} goals, tour {tour_m:.0f} m), "
         f"scenario '{scenario.name}', {resolved.speed_m_s:g} m/s, controller "
         f'{resolved.controller}, until {resolved.max_sim_time_s:g} s; engine inprocess '
         f"(graph {spec.graph_name}: {', '.join(graph.labels)}); run folder {out}")
    wall_start = time.monotonic()
    end_reason, exit_code = '', EXIT_OK
    last_print = -math.inf
    try:
        engine.start()
        index = 0
        while not end_reason:
            index += 1
            end_reason = engine.step(index)
            wall = time.monotonic() - wall_start
            if end_reason == '' and wall > spec.wall_timeout_s:
                end_reason, exit_code = f'wall timeout {spec.wall_timeout_s:g} s', 5
            if not spec.quiet and (wall - last_print >= 5.0 or end_reason):
                last_print = wall
                truths = engine.sim.block.truths
                truth = truths[-1][1] if truths else engine.sim.sim.truth()
                status = engine.sim.status
                planned = (len(executed_plan(log.plans[-1].ids, log.reached))
                           if has_dm and log.plans else len(order))
                emit(lines.status_line(log.block_end_s, wall, truth.x_m, truth.y_m,
                                       100 * float(np.mean(truth.cell_soc)), len(log.reached),
                                       planned, '?' if status is None else
                                       status.progress.current_waypoint_id))
    except KeyboardInterrupt:
        end_reason, exit_code = 'interrupted (SIGINT)', 130
    finally:
        engine.close()
    wall_time_s = time.monotonic() - wall_start
    if exit_code != EXIT_OK:
        problem(end_reason)
    log.flush_events()
    cpu = {name: round(s, 6) for name, s in sorted(engine.clock.cpu_s.items())}
    cpu['total'] = time.process_time()
    peak = {'total': resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    code = save_results(resolved, out, order, log, graph, participants, end_reason, exit_code,
                        wall_time_s, cpu, peak, emit, problem)
    return RunResult(code, end_reason, out, log.block_end_s, wall_time_s)
