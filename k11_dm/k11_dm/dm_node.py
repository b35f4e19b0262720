"""k11_dm: the decision maker on the graph (paper 7.3), a thin node over ``DecisionCore``.

It declares its parameters, converts messages and calls the core. A plan is made as
soon as the mission goals arrive (before the first sync block, so the controller starts
with it) and re-planned at a sync block boundary when the core says one is due (a
reached waypoint, a changed diagnosis, a prognosis that the plan violates a
constraint); a re-plan that the hysteresis rejects is logged and nothing is published.
The solver runs in the block handler, bounded by ``time_limit_s`` (the first plan also
calibrates the cost model; with the mission's time limit it takes 4-8 s of wall time on
a loaded 2-core machine): deterministic, since the graph waits for the ack, as long as
no solve reaches that bound (30 s by default; at 2 s the first plan was cut short under
load and two runs differed).

Inputs: /k11/mission_goals, /k11/diagnosis, /k11/prognosis, /k11/mission_progress,
/k11/std/odom (the estimated pose), /k11/sensors_batch (the battery energy drawn).
Outputs: /k11/plan (with plan_id, the predicted objectives, and in ``planner`` the
solver and the reason), /diagnostics.
"""
from __future__ import annotations

import math
from typing import Any, Dict, List, Optional, Tuple

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from nav_msgs.msg import Odometry
from rclpy.node import Node

from k11_conversions import topics
from k11_conversions.convert import (
    batch_bus_power,
    odometry_pose,
    seconds_to_time,
    time_to_seconds,
)
from k11_conversions.node_main import quiet_subscription, run_nodes
from k11_conversions.params import Param, ParameterError, declare_parameters
from k11_conversions.plans import msg_to_goals, plan_waypoints_to_msg
from k11_conversions.records import prognosis_record
from k11_conversions.sync import SyncParticipant
from k11_core.plan import Waypoint
from k11_core.rover import load_rover_parameters
from k11_dm.core import DecisionCore, DmConfig, speed_levels
from k11_dm.pareto import RULES
from k11_dm.planner import SOLVERS, Hysteresis
from k11_msgs.msg import Diagnosis, MissionProgress, Prognosis, SensorsBatch, WaypointList

PARAMETERS = (
    Param('sync_participant', '', "Name acknowledged at the sync point (one of the "
          "simulator's sync_participants); '' = the node's name (k11_dm)"),
    Param('rover_parameters_file', '', 'YAML of RoverParameters overrides (the cost '
          'model); empty = the calibrated defaults'),
    Param('solver', 'exact', 'Solver: exact (proven optimum), pc (Probability Collectives), '
          'cpsat, dp, exhaustive, routing', choices=SOLVERS),
    Param('rule', 'max_reward_min_energy', 'How the plan is chosen from the Pareto set',
          choices=tuple(sorted(RULES))),
    Param('time_limit_s', 30.0, 'Wall-clock bound of one plan (every solve in it and the '
          'Pareto sweep), s: a plan it stops is the best found with its reward bound, not '
          'the proven optimum, and depends on the load', (0.01, 600.0)),
    Param('seed', 0, 'Seed of the stochastic solvers', (0, 2 ** 31 - 1)),
    Param('speeds_m_s', [0.3, 0.4, 0.5], 'Speed levels a leg may take, m/s'),
    Param('cruise_speed_m_s', 0.0, "The mission's cruise speed, m/s: the top speed a leg "
          'may take: the top level, below it the levels of speeds_m_s slower than it; '
          '0 = the levels of speeds_m_s', (0.0, 1.6)),
    Param('energy_margin', 0.05, 'Share of the energy budget kept in reserve', (0.0, 0.9)),
    Param('temp_margin_degc', 5.0, 'The thermal life ends this far below 70 degC, K',
          (0.0, 50.0)),
    Param('time_limit_mission_s', 0.0, "Limit on the mission's duration from its start, s: "
          'each plan ends within what is left of it; 0 = none', (0.0, 1e7)),
    Param('time_margin', 0.02, 'Share of the time left kept in reserve', (0.0, 0.9)),
    Param('control_law', '', "Locomotion law the plans are costed with: '' or 'auto' = the "
          'one k11_lc will use given the diagnoses (friction-robust on a diagnosed friction); '
          'or fixed', choices=('', 'auto', 'proportional', 'friction_robust')),
    Param('initial_soc', 0.0, "Pack SOC at the mission start; 0 = the rover model's "
          'nominal one', (0.0, 1.0)),
    Param('prognosis_margin_s', 300.0, "A prognosis whose median end of life comes before "
          "the plan's end plus this triggers a re-plan, s", (0.0, 1e6)),
    Param('pareto_points', 4, 'Epsilon-constraint solves tracing the Pareto set', (0, 50)),
    Param('reward_margin_fraction', 0.02, 'Hysteresis: a new plan must gain this share of '
          "the current plan's reward", (0.0, 10.0)),
    Param('energy_margin_fraction', 0.05, 'Hysteresis: or keep the reward and save this '
          'share of its energy', (0.0, 1.0)),
    Param('diagnostics_period_s', 1.0, 'Period of /diagnostics (ROS time), s', (0.05, 60.0)),
)


def plan_waypoints(core: DecisionCore, decision) -> Tuple[List[Waypoint], str]:
    """The waypoints of ``decision``'s plan and its ``planner`` text; an empty plan (nothing
    reachable) is one waypoint where the rover is, reward 0: the controller reaches it and
    stops."""
    r = decision.result
    goals = {g.id: g for g in core.goals}
    if r.goal_ids:
        wps = [Waypoint(i, goals[i].x_m, goals[i].y_m, goals[i].reward, float(v))
               for i, v in zip(r.goal_ids, r.leg_speeds_m_s)]
    else:
        wps = [Waypoint(0, core.pose.x_m, core.pose.y_m, 0.0, min(core.config.speeds_m_s))]
    return wps, f'k11_dm/{r.solver}: {decision.trigger}'[:200]


def plan_msg(core: DecisionCore, decision) -> WaypointList:
    """The plan of ``decision`` as a WaypointList (:func:`plan_waypoints`), stamped when it
    was planned (sensor clock)."""
    r = decision.result
    wps, planner = plan_waypoints(core, decision)
    msg = plan_waypoints_to_msg(wps, decision.plan_id, planner, r.reward, r.energy_j,
                                r.duration_s, math.nan)
    msg.header.stamp = seconds_to_time(decision.t_s)   # when it was planned (sensor clock)
    return msg


def dm_from_parameters(cfg: Dict[str, Any]) -> DecisionCore:
    """The decision core of the node's parameters ``cfg``; ParameterError naming the
    parameter or file."""
    try:
        rover = load_rover_parameters(cfg['rover_parameters_file'])
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    try:
        dcfg = DmConfig(
            solver=cfg['solver'], rule=cfg['rule'], time_limit_s=cfg['time_limit_s'],
            seed=cfg['seed'],
            speeds_m_s=speed_levels(cfg['speeds_m_s'], cfg['cruise_speed_m_s'] or math.inf),
            energy_margin=cfg['energy_margin'], temp_margin_degc=cfg['temp_margin_degc'],
            time_limit_mission_s=cfg['time_limit_mission_s'] or math.inf,
            time_margin=cfg['time_margin'],
            control_law='' if cfg['control_law'] == 'auto' else cfg['control_law'],
            initial_soc=cfg['initial_soc'] or None,
            prognosis_margin_s=cfg['prognosis_margin_s'],
            pareto_points=cfg['pareto_points'],
            hysteresis=Hysteresis(reward_margin_fraction=cfg['reward_margin_fraction'],
                                  energy_margin_fraction=cfg['energy_margin_fraction']))
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    return DecisionCore(dcfg, None if cfg['rover_parameters_file'] == '' else rover)


class DmNode(Node):

    def __init__(self) -> None:
        super().__init__('k11_dm')
        cfg = declare_parameters(self, PARAMETERS)
        self.core = dm_from_parameters(cfg)
        dcfg = self.core.config
        top = (f"the cruise speed {cfg['cruise_speed_m_s']:g} m/s is the top"
               if cfg['cruise_speed_m_s'] else 'no cruise speed: every level')
        levels = [round(v, 6) for v in dcfg.speeds_m_s]
        self.get_logger().info(f'k11_dm up: solver {dcfg.solver}, rule {dcfg.rule}, speed '
                               f'levels {levels} m/s ({top})')
        self.refused = 0
        self.published = 0
        self.kept = 0
        self._pub = self.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', 10)
        quiet = quiet_subscription()
        self.create_subscription(WaypointList, topics.MISSION_GOALS, self._on_goals,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(Diagnosis, topics.DIAGNOSIS, self._on_diagnosis,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(Prognosis, topics.PROGNOSIS, self._on_prognosis,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(MissionProgress, topics.MISSION_PROGRESS, self._on_progress,
                                 topics.LATCHED_READER_QOS, event_callbacks=quiet)
        self.create_subscription(Odometry, topics.STD_ODOM_ESTIMATE, self._on_odom,
                                 topics.MIRROR_RELIABLE_QOS, event_callbacks=quiet)
        self.create_subscription(SensorsBatch, topics.SENSORS_BATCH, self._on_batch,
                                 topics.BATCH_QOS, event_callbacks=quiet)
        inputs = [topics.MISSION_GOALS, topics.DIAGNOSIS, topics.PROGNOSIS,
                  topics.MISSION_PROGRESS, topics.STD_ODOM_ESTIMATE, topics.SENSORS_BATCH]
        self.sync = SyncParticipant(self, cfg['sync_participant'] or self.get_name(), inputs,
                                    self._on_block, ready=lambda: self.core.plan_id > 0)
        self.create_timer(cfg['diagnostics_period_s'], self._publish_diagnostics)

    # -- inputs -----------------------------------------------------------------
    def _on_goals(self, msg: WaypointList) -> None:
        try:
            line = self.core.set_goals(msg_to_goals(msg))
            self.get_logger().info(f'mission goals: {line}')
        except ValueError as exc:
            self.refused += 1
            self.get_logger().error(f'mission goals refused, no plan made: {exc}')
        else:
            if line != 'unchanged':
                self._replan(0.0)   # the first plan, before the first sync block
        self.sync.received(topics.MISSION_GOALS)

    # The peers' messages (diagnoses, prognoses) are held until the block they belong to
    # is handled (SyncParticipant.received): a peer may publish the next block's before
    # this node has planned on the current one.
    def _on_diagnosis(self, msg: Diagnosis) -> None:
        self.sync.received(topics.DIAGNOSIS, lambda: self._apply_diagnosis(msg))

    def _apply_diagnosis(self, msg: Diagnosis) -> None:
        line = self.core.on_diagnosis(msg.diagnoser, int(msg.status), list(msg.candidates),
                                      time_to_seconds(msg.header.stamp))
        if 'no change' not in line:
            self.get_logger().info(line)

    def _on_prognosis(self, msg: Prognosis) -> None:
        self.sync.received(topics.PROGNOSIS, lambda: self._apply_prognosis(msg))

    def _apply_prognosis(self, msg: Prognosis) -> None:
        # each constraint's median time of the event: the one median-RUL rule
        record = prognosis_record(msg)
        t_s = record.prediction_time_s
        self.core.on_prognosis(t_s, record.plan_id,
                               [t_s + e.rul_median_s for e in record.events])

    def _on_progress(self, msg: MissionProgress) -> None:
        self.core.on_progress(msg.plan_id, list(msg.reached_ids))
        self.sync.received(topics.MISSION_PROGRESS)

    def _on_odom(self, msg: Odometry) -> None:
        self.core.on_pose(*odometry_pose(msg))
        self.sync.received(topics.STD_ODOM_ESTIMATE)

    def _on_batch(self, msg: SensorsBatch) -> None:
        try:
            stamps_s, power_w = batch_bus_power(msg)
        except ValueError as exc:
            self.refused += 1
            self.get_logger().error(f'sensors batch refused: {exc}')
        else:
            self.core.on_power(stamps_s, power_w)
        self.sync.received(topics.SENSORS_BATCH)

    # -- planning -----------------------------------------------------------------
    def _replan(self, t_s: float) -> None:
        try:
            decision = self.core.replan(t_s)
        except ValueError as exc:    # a problem the core cannot plan: say why, keep going
            self.refused += 1
            self.get_logger().error(f're-plan at {t_s:.1f} s failed: {exc}')
            return
        r = decision.result
        if r is None:
            self.get_logger().info(f're-plan at {t_s:.1f} s: {decision.reason}')
            return
        text = (f'plan {decision.plan_id} at {t_s:.1f} s ({decision.trigger}): '
                f'{list(r.goal_ids)} at {sorted(set(r.leg_speeds_m_s))} m/s, reward '
                f'{r.reward:g}, energy {r.energy_j / 3600:.1f} Wh, {r.duration_s:.0f} s; '
                f'{decision.reason}; {r.wall_s:.2f} s')
        if decision.publish:
            self.sync.publish(self._pub, plan_msg(self.core, decision), topics.PLAN)
            self.published += 1
            self.get_logger().info(text)
        else:
            self.kept += 1
            self.get_logger().info(f'kept plan {self.core.plan_id}: {text}')

    def _on_block(self, index: int, end_s: float) -> bool:
        if self.core.due():
            self._replan(end_s)
        return True

    # -- /diagnostics -----------------------------------------------------------
    def _publish_diagnostics(self) -> None:
        level = DiagnosticStatus.OK if self.core.plan_id else DiagnosticStatus.WARN
        text = (f'plan {self.core.plan_id}' if self.core.plan_id
                else 'no plan yet (waiting for /k11/mission_goals)')
        status = DiagnosticStatus(level=level, name='k11_dm', hardware_id='k11', message=text)
        status.values = [
            KeyValue(key='plans_published', value=str(self.published)),
            KeyValue(key='replans_kept_current', value=str(self.kept)),
            KeyValue(key='refused_messages', value=str(self.refused)),
            KeyValue(key='faults', value=str(list(self.core.fault_set()))),
            KeyValue(key='control_law', value=self.core.control_law),
            KeyValue(key='energy_used_wh', value=f'{self.core.energy_used_j / 3600:.2f}')]
        out = DiagnosticArray(status=[status])
        out.header.stamp = self.get_clock().now().to_msg()
        self._pub_diag.publish(out)


def main(args: Optional[List[str]] = None) -> None:
    run_nodes([DmNode], 'k11_dm', args)


if __name__ == '__main__':
    main()

