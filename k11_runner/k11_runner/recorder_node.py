"""The run's recorder: the runner's own node in the graph, and a sync participant.

It publishes the mission goals (and, without a decision maker, the runner's plan)
before block 0; records the ground truth at 1 Hz with the controller's estimate beside
it, every diagnosis, prognosis and plan (typed records, ``k11_core.records``) and the
waypoints reached; queues the progress lines of events in simulated-time order; and
decides at every sync block whether the run ends (``k11_runner.rules``). It holds its
acknowledgement once the run ends, so the graph stops there.

Two more holds, only in a run with a role outside the sync point (``--no-sync``): its
acknowledgement of block 0 waits until each such process has a node on the graph
(:mod:`k11_runner.join`: the join gate, so simulated time starts once that node is
there), and with a pace (``max_real_time_factor`` X) its acknowledgement of block k
waits until wall time >= w_1 + (t_k - t_1) / X (w_1: when block 1 came), so the whole
graph runs at most X times faster than real time and such a node keeps up. A synced run
has neither: it acknowledges each block as soon as the block is handled.
"""
from __future__ import annotations

import math
import time
from typing import Callable, Dict, List, Optional, Sequence, Tuple

from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.node import Node, NodeNameNonExistentError
from rclpy.qos import QoSCompatibility, QoSProfile, qos_check_compatible
from rclpy.timer import Timer

from k11_conversions import topics
from k11_conversions.convert import time_to_seconds
from k11_conversions.node_main import quiet_subscription
from k11_conversions.plans import goals_to_msg, plan_to_msg
from k11_conversions.records import diagnosis_record, plan_record, prognosis_record
from k11_conversions.sync import SyncParticipant
from k11_core.wire import recorder_yaw
from k11_msgs.msg import (
    Diagnosis,
    GroundTruth,
    MissionProgress,
    Prognosis,
    SyncAck,
    WaypointList,
)

from .join import Endpoint, ack_topics
from .runlog import RECORD_PERIOD_S, RECORDER, RecorderSettings, RunLog, truth_row


class Recorder(RunLog):
    """Collects what the run did from the graph; decides at block boundaries when it ends.

    ``emit(line)`` prints a progress line (the runner's output)."""

    INPUTS = (topics.GROUND_TRUTH, topics.STD_ODOM_ESTIMATE, topics.MISSION_PROGRESS,
              topics.DIAGNOSIS, topics.PROGNOSIS, topics.PLAN)

    def __init__(self, node: Node, settings: RecorderSettings,
                 emit: Callable[[str], None] = print, hold_start: bool = False) -> None:
        super().__init__(settings, emit, (node.get_name(), RECORDER))
        self.node = node
        self.hold_start = True   # until release_start(): no goals, no plan, no ack of block 0
        self.progress: Optional[MissionProgress] = None
        self.truth: Optional[GroundTruth] = None
        self.acks: Dict[str, int] = {}
        self.ack_counts: Dict[str, Dict[str, int]] = {}   # each participant's last SyncAck
        self._pace_origin: Optional[Tuple[float, float]] = None   # (wall, t) of block 1
        # Only the simulator's sequence of blocks (from 0, one after another) is taken;
        # another publisher's SyncBlock is logged, ignored and counted (sync_intrusions).
        self.sync = SyncParticipant(node, RECORDER, self.INPUTS, self.on_block,
                                    ready=self.matched, strict_start=True,
                                    on_accepted=self.on_sync_block)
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
        node.create_subscription(SyncAck, topics.SYNC_ACK, self.on_ack, topics.SYNC_READER_QOS)
        self.pub_plan = node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
        self.pub_goals = node.create_publisher(WaypointList, topics.MISSION_GOALS,
                                               topics.LATCHED_QOS)
        if not hold_start:
            self.release_start()

    def release_start(self) -> None:
        """Publish the goals and (without a decision maker) the runner's plan, before
        anything starts: block 0 waits until the controller holds them (the record then
        starts at t = 0 with a plan). With ``hold_start`` the runner calls it once its watch
        has found the domain to itself (k11_runner.watch): until then this run publishes
        nothing another run on the domain could take, and acknowledges no block 0."""
        if not self.hold_start:
            return
        self.hold_start = False
        settings = self.settings
        self.sync.publish(self.pub_goals, goals_to_msg(settings.mission), topics.MISSION_GOALS)
        if not settings.decision_maker:    # else the decision maker owns /k11/plan
            self.sync.publish(self.pub_plan, plan_to_msg(settings.mission, settings.order,
                                                         settings.speed_m_s, plan_id=1),
                              topics.PLAN)

    def matched(self) -> bool:
        """Block 0's gate: the start released, the truth and estimate streams matched, every
        node outside the sync point joined."""
        return (not self.hold_start and self.joined()
                and all(sub.get_publisher_count() > 0 for sub in self.subs[:2]))

    def joined(self) -> bool:
        """One look at the ROS graph for the join gate (k11_runner.join); True once open."""
        if self.join.is_open:
            return True
        node = self.node
        endpoints = []
        for topic in sorted({t for w in self.settings.join for t in w.topics}):
            offered = [p.qos_profile for p in node.get_publishers_info_by_topic(topic)]
            endpoints += [Endpoint(s.node_name, s.node_namespace, topic,
                                   qos_problem(offered, s.qos_profile))
                          for s in node.get_subscriptions_info_by_topic(topic)]
        acking = [p.node_name for p in node.get_publishers_info_by_topic(topics.SYNC_ACK)]
        return self.join.update(endpoints, acking)

    # -- streams ------------------------------------------------------------------
    def on_state(self, msg: Odometry) -> None:
        q = msg.pose.pose.orientation
        # Keyed by the sensor stamp it answers: joined to truth rows by stamp.
        self.take_estimate(time_to_seconds(msg.header.stamp), msg.pose.pose.position.x,
                           msg.pose.pose.position.y, recorder_yaw(q.z, q.w))
        self.sync.received(topics.STD_ODOM_ESTIMATE)

    def on_progress(self, msg: MissionProgress) -> None:
        self.progress = msg
        self.take_progress(int(msg.plan_id),
                           list(zip((int(i) for i in msg.reached_ids),
                                    (float(t) for t in msg.reached_times_s))),
                           msg.state == MissionProgress.STATE_COMPLETE)
        self.sync.received(topics.MISSION_PROGRESS)

    def on_diagnosis(self, msg: Diagnosis) -> None:
        try:
            self.take_diagnosis(diagnosis_record(msg))
        finally:
            self.sync.received(topics.DIAGNOSIS)

    def on_prognosis(self, msg: Prognosis) -> None:
        try:
            self.take_prognosis(prognosis_record(msg))
        finally:
            self.sync.received(topics.PROGNOSIS)

    def on_plan(self, msg: WaypointList) -> None:
        try:
            # the block at which it arrived is not fixed by the sync point
            self.take_plan(plan_record(msg))
        finally:
            self.sync.received(topics.PLAN)

    def on_truth(self, msg: GroundTruth) -> None:
        self.truth = msg
        self.take_truth(time_to_seconds(msg.header.stamp), msg,
                        [(f.fault_id, f.final_magnitude, f.onset_time_s)
                         for f in msg.active_faults],
                        [(e.event, e.time_s, e.detail) for e in msg.eol_events])
        self.sync.received(topics.GROUND_TRUTH)

    def on_sync_block(self, index: int, end_s: float) -> None:
        """A block of the simulator's sequence arrived (the sync glue took it)."""
        self.block_index = int(index)
        self.block_end_s = float(end_s)

    @property
    def sync_intrusions(self) -> int:
        """SyncBlocks refused as not the simulator's sequence (another publisher's)."""
        return self.sync.intrusions

    def foreign_block_before_start(self) -> str:
        """Why the domain holds another graph's simulator ('' = no sign of one): a SyncBlock
        that is not this run's simulator's sequence arrived while the start is held (this
        run's simulator publishes only its block 0 until then). Its data path is there
        before discovery names the earlier run's nodes on a loaded machine."""
        if not self.hold_start or not self.sync.intrusions:
            return ''
        return self.sync.last_refusal

    def on_ack(self, msg: SyncAck) -> None:
        if int(msg.index) >= self.acks.get(msg.participant, -1):
            self.acks[msg.participant] = int(msg.index)
            self.ack_counts[msg.participant] = dict(zip(msg.topics, (int(n) for n in
                                                                     msg.published_counts)))

    RECORDED = (topics.DIAGNOSIS, topics.PROGNOSIS, topics.PLAN)

    def drained(self) -> bool:
        """Once the run ended at block k: every other participant has acknowledged block k
        and every diagnosis, prognosis and plan its acknowledgement counts is in. What the
        others published while handling the last block is then in the record on every run
        (the in-process engine records it too, k11_inprocess.engine)."""
        k = self.block_index
        others = [p for p in self.sync.last_block_participants if p != RECORDER]
        if any(self.acks.get(p, -1) < k for p in others):
            return False
        own = self.sync.counter.counts()
        received = self.sync.gate.received
        return all(received.get(t, 0) >= own.get(t, 0) + sum(
            self.ack_counts.get(p, {}).get(t, 0) for p in others) for t in self.RECORDED)

    # -- the sync point -----------------------------------------------------------
    def on_block(self, index: int, end_s: float) -> bool:
        """Every message of blocks <= index is in: decide whether the run ends."""
        if self.end_at(index, end_s, self.sync.period_s or RECORD_PERIOD_S):
            return False   # no ack once ended: the graph holds there
        return self.ack_now(index, end_s)

    def ack_now(self, index: int, end_s: float) -> bool:
        """True: the sync glue acknowledges the block now (every block of a synced run).
        Else this recorder acknowledges it itself: block 0 with the joined nodes' topics
        among its input topics (the simulator then holds t = 0 until its writers have
        matched their readers), block k >= 2 once the pace allows."""
        if index == 0:
            self.join_ack_topics = self._joined_topics()
            if not self.join_ack_topics:
                return True
            saved = self.sync.input_topics
            self.sync.input_topics = tuple(saved) + self.join_ack_topics
            try:
                self.sync.ack(index, end_s)
            finally:
                self.sync.input_topics = saved
            return False
        pace = self.settings.max_real_time_factor
        if not math.isfinite(pace):
            return True
        now = time.monotonic()
        if self._pace_origin is None:
            self._pace_origin = (now, end_s)
        wall_1, t_1 = self._pace_origin
        delay_s = wall_1 + (end_s - t_1) / pace - now
        if delay_s <= 0.0:
            return True
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        held: List[Timer] = []

        def release() -> None:
            timer = held.pop()
            timer.cancel()
            self.node.destroy_timer(timer)
            self.sync.ack(index, end_s)

        held.append(self.node.create_timer(delay_s, release, clock=steady))
        return False

    def _joined_topics(self) -> Tuple[str, ...]:
        """Every topic each joined node subscribes to, once per node; not for a node that
        publishes SyncAck itself (its acks declare its inputs: listing them again would
        make the simulator wait for a second reader)."""
        joined = self.join.joined_nodes()
        if not joined:
            return ()     # a synced run: nothing to add
        acking = {p.node_name for p in self.node.get_publishers_info_by_topic(topics.SYNC_ACK)}
        subscribed = []
        for _, name, namespace in joined:
            if name in acking:
                continue
            try:
                found = self.node.get_subscriber_names_and_types_by_node(name, namespace)
            except NodeNameNonExistentError:
                found = []
            subscribed.append([topic for topic, _ in found])
        return ack_topics(subscribed)

    def waiting_for(self) -> str:
        """Who the graph waits for now (for a hang report)."""
        if self.sync.gate.pending_index == 0 and not self.join.is_open:
            return self.join.waiting_for()
        lacking = self.sync.gate.lacking()
        if self.sync.gate.pending_index is not None and lacking:
            topics_short = ', '.join(f'{t} ({have} of {need})'
                                     for t, (have, need) in lacking.items())
            return f'the publishers of {topics_short} (block {self.sync.gate.pending_index})'
        # Only the participants the simulator names hold it back.
        missing = [p for p in self.sync.last_block_participants
                   if self.acks.get(p, -1) < self.block_index]
        if missing:
            hint = ('; a node that does not speak the sync point runs with --no-sync ROLE'
                    if self.block_index == 0 else '')
            return (f"participant(s) {', '.join(sorted(missing))} "
                    f'(no ack of block {self.block_index}{hint})')
        if self.block_index == 0 and self.join_ack_topics:
            nodes = ', '.join(f"'{node}' ({label})" for label, node, _ in
                              self.join.joined_nodes())
            return (f"the simulator's writers to match the readers of {nodes} "
                    f"({', '.join(sorted(set(self.join_ack_topics)))})")
        return f'the simulator (every participant acknowledged block {self.block_index})'


def qos_problem(offered: Sequence[QoSProfile], requested: QoSProfile) -> str:
    """Why no publisher of ``offered`` can serve a reader of ``requested`` ('' = one can, or
    there is no publisher to judge by)."""
    reasons = []
    for qos in offered:
        compatibility, reason = qos_check_compatible(qos, requested)
        if compatibility != QoSCompatibility.ERROR:
            return ''
        reasons.append(' '.join(reason.replace('ERROR:', '').split()).rstrip(';'))
    return reasons[0] if reasons else ''


def make_recorder_node(settings: RecorderSettings, context: Optional[Context] = None,
                       emit: Callable[[str], None] = print,
                       name: str = 'k11_mission_runner',
                       hold_start: bool = False) -> Tuple[Node, Recorder]:
    """The runner's node (``name``; the runner's carries its start time,
    ``k11_runner.watch.runner_node_name``) in ``context`` and its recorder (``hold_start``:
    see ``Recorder.release_start``)."""
    import rclpy
    node = rclpy.create_node(name, context=context)
    return node, Recorder(node, settings, emit, hold_start=hold_start)


__all__: Sequence[str] = ('RECORDER', 'Recorder', 'RecorderSettings', 'make_recorder_node',
                          'truth_row')
