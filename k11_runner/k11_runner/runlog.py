"""What a run did, as its recorder keeps it: ROS-free bookkeeping under both engines.

:class:`RunLog` holds the record of a run while it goes: the ground truth at 1 Hz with the
controller's estimate beside it, every diagnosis, prognosis and plan (typed records,
``k11_core.records``), the waypoints reached, the faults and end-of-life events seen,
the progress lines of events in simulated-time order, and at every sync block whether
the run ends (``k11_runner.rules``). The graph's recorder node
(``k11_runner.recorder_node.Recorder``) is a RunLog fed from messages; the in-process
engine (``k11_inprocess.engine``) feeds one from the cores directly. Either is what
``k11_runner.runner.save_results`` writes into the run folder (its one writer).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Dict, Iterable, List, Optional, Tuple

import numpy as np

from k11_core.diagnosis import DiagnosisStatus
from k11_core.mission import Mission
from k11_core.records import DiagnosisRecord, PlanRecord, PrognosisRecord
from k11_core.report import COLUMN, samples_row
from k11_core.timing import PeriodicGate
from k11_core.types import per_string_mean

from . import progress as lines
from .join import JoinGate, JoinWait
from .rules import end_reason

RECORDER = 'k11_recorder'   # the recorder's sync participant name
RECORD_PERIOD_S = 1.0       # simulated s between recorded samples (plots, summary)


@dataclass(frozen=True)
class RecorderSettings:
    """What the recorder is told of the run."""
    mission: Mission
    order: Tuple[int, ...]           # the runner's plan (the shortest tour), without a DM
    speed_m_s: float
    decision_maker: bool             # a DM owns /k11/plan (else the recorder publishes one)
    max_sim_time_s: float
    stop_on: Optional[Tuple[str, ...]]   # EOL events that end the run; None = any
    progress_lines: bool = True      # queue the event lines (False: --quiet)
    join: Tuple[JoinWait, ...] = ()  # processes outside the sync point block 0 waits for
    known_nodes: Tuple[str, ...] = ()    # nodes the graph accounts for (k11_runner.join)
    max_real_time_factor: float = math.inf   # the pace: at most this x real time


class RunLog:
    """The record of one run as it goes (see the module). ``emit(line)`` prints a
    progress line; ``own_names``: the node names the join gate counts as the run's own."""

    sync_intrusions = 0
    """SyncBlocks of another publisher refused (the graph's recorder counts them)."""

    def __init__(self, settings: RecorderSettings, emit: Callable[[str], None] = print,
                 own_names: Tuple[str, ...] = (RECORDER,)) -> None:
        self.settings = settings
        self._emit = emit
        self._rewards = {w.id: w.reward for w in settings.mission.waypoints}
        self.rows: List[np.ndarray] = []
        self.row_gate = PeriodicGate(RECORD_PERIOD_S)
        self.reached: List[Tuple[int, float]] = []
        self.eol_events: List[Tuple[str, float, str]] = []
        self.faults: Dict[str, Tuple[str, float, float]] = {}
        self.estimates: Dict[float, Tuple[float, float, float]] = {}
        self.complete = False             # the controller reported the mission complete
        self.end_reason = ''
        self.block_index = -1
        self.block_end_s = 0.0
        self.diagnoses: Dict[str, List[DiagnosisRecord]] = {}  # per diagnoser, as received
        self.diagnosis_status: Dict[str, int] = {}
        self.prognoses: List[PrognosisRecord] = []   # in the order received
        self.plans: List[PlanRecord] = []            # every plan received, in order
        self.events: List[Tuple[float, int, str]] = []   # (t_s, n, line) not printed yet
        self.strangers: List[str] = []   # set by the runner's watch (k11_runner.watch)
        self.join = JoinGate(settings.join, settings.known_nodes + own_names)
        self.join_ack_topics: Tuple[str, ...] = ()   # what the block-0 ack added for them

    # -- what the run shows ----------------------------------------------------------
    def take_truth(self, t_s: float, truth: object,
                   active_faults: Iterable[Tuple[str, float, float]],
                   eol_events: Iterable[Tuple[str, float, str]]) -> None:
        """Ground truth of time ``t_s`` (as its stamp reads): ``truth`` has the fields of
        ``k11_core.rover.TruthState`` (a GroundTruth message has the same);
        ``active_faults``: (fault id, final magnitude, onset s) of each fault in force;
        ``eol_events``: (name, t s, detail) of every event so far."""
        self.eol_events = list(eol_events)
        for fault_id, final, onset_s in active_faults:
            if fault_id not in self.faults and self.settings.progress_lines:
                self.event(onset_s, lines.fault_line(fault_id, final, onset_s))
            self.faults[fault_id] = (fault_id, final, onset_s)
        if self.row_gate.due(t_s):
            self.rows.append(truth_row(truth, t_s))

    def take_estimate(self, stamp_s: float, x_m: float, y_m: float, theta_rad: float) -> None:
        """The controller's estimate of the sample stamped ``stamp_s`` (joined to the truth
        rows by stamp)."""
        self.estimates[round(stamp_s, 3)] = (x_m, y_m, theta_rad)

    def take_progress(self, plan_id: int, reached: List[Tuple[int, float]],
                      complete: bool) -> None:
        """The controller's mission progress: (waypoint id, time) of each reached so far."""
        self.complete = bool(complete)
        if self.settings.progress_lines:
            for wp_id, t_s in reached[len(self.reached):]:
                self.event(t_s, lines.waypoint_line(wp_id, t_s, self._rewards.get(wp_id),
                                                    len(reached), int(plan_id)))
        self.reached = reached

    def take_diagnosis(self, record: DiagnosisRecord) -> None:
        self.diagnoses.setdefault(record.diagnoser, []).append(record)
        previous = self.diagnosis_status.get(record.diagnoser)
        self.diagnosis_status[record.diagnoser] = record.status
        if self.settings.progress_lines and record.status != previous and (
                previous is not None or record.status != DiagnosisStatus.NOMINAL):
            self.event(record.stamp_s, lines.diagnosis_line(record))

    def take_prognosis(self, record: PrognosisRecord) -> None:
        self.prognoses.append(record)
        if self.settings.progress_lines:
            self.event(record.prediction_time_s, lines.prognosis_line(record))

    def take_plan(self, record: PlanRecord) -> None:
        # stamped when it was planned (the planner's stamp; the runner's own plan: 0)
        self.plans.append(record)
        if self.settings.progress_lines and self.settings.decision_maker:
            self.event(record.stamp_s, lines.plan_line(record))

    # -- progress lines and the end --------------------------------------------------
    def event(self, t_s: float, line: str) -> None:
        """A progress line of an event at t_s; printed in time order once every message
        that could come before it is in (they arrive in any order)."""
        self.events.append((t_s if math.isfinite(t_s) else 0.0, len(self.events), line))

    def flush_events(self, until_s: float = math.inf) -> None:
        due = sorted(e for e in self.events if e[0] <= until_s + 1e-9)
        self.events = [e for e in self.events if e[0] > until_s + 1e-9]
        for _, _, line in due:
            self._emit(line)

    def end_at(self, index: int, end_s: float, period_s: float = RECORD_PERIOD_S) -> str:
        """Every message of blocks <= ``index`` is in: print the lines they make final and
        say whether the run ends here ('' = it goes on; also kept in ``end_reason``)."""
        # A peer's output made from block k (stamped up to its end) is counted in block
        # k + 1: every event up to the previous block's end is in now.
        self.flush_events(end_s - period_s)
        self.block_index = max(self.block_index, index)
        self.block_end_s = max(self.block_end_s, end_s)
        self.end_reason = end_reason(self.complete, self.eol_events, end_s,
                                     self.settings.max_sim_time_s, self.settings.stop_on)
        return self.end_reason

    # -- results ---------------------------------------------------------------------
    def samples(self) -> np.ndarray:
        """The recorded rows with the controller's estimate of the same instant."""
        rows = np.array(self.rows)
        cols = [COLUMN['est_x_m'], COLUMN['est_y_m'], COLUMN['est_theta_rad']]
        for row in rows:
            row[cols] = self.estimates.get(round(row[COLUMN['t_s']], 3), (math.nan,) * 3)
        return rows

    def all_diagnoses(self) -> List[DiagnosisRecord]:
        """Every diagnosis, grouped by diagnoser name (sorted), each in arrival order."""
        return [r for name in sorted(self.diagnoses) for r in self.diagnoses[name]]


def truth_row(truth: object, t_s: float) -> np.ndarray:
    """One row of the record (k11_core.report's columns) from ground truth (a
    ``TruthState`` or a GroundTruth message: the same fields); the estimate columns are
    joined later (:meth:`RunLog.samples`)."""
    soc_a, soc_b = per_string_mean(truth.cell_soc)
    values = {
        't_s': t_s, 'x_m': truth.x_m, 'y_m': truth.y_m,
        'theta_rad': truth.theta_rad, 'v_m_s': truth.v_m_s,
        'est_x_m': math.nan, 'est_y_m': math.nan, 'est_theta_rad': math.nan,  # joined later
        'bus_voltage_v': truth.bus_voltage_v,
        'min_cell_voltage_v': float(np.min(truth.cell_voltage_v)),
        'soc_a': soc_a, 'soc_b': soc_b,
        'bus_current_a': truth.bus_current_a, 'parasitic_current_a': truth.parasitic_current_a,
    }
    for k, w in enumerate(('FL', 'FR', 'BL', 'BR')):
        values[f'motor_current_{w}_a'] = truth.battery_side_current_a[k]
        values[f'winding_temp_{w}_degc'] = truth.winding_temp_degc[k]
        values[f'surface_temp_{w}_degc'] = truth.surface_temp_degc[k]
    return samples_row(values)
