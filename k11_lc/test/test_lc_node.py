"""k11_lc as a real process: closed loop with k11_sim, plan validation, stale sensors."""
import math
import time

import numpy as np
import pytest

from k11_conversions import topics
from k11_conversions.convert import sensors_to_msg
from k11_core.rover import RoverParameters, Simulator
from k11_msgs.msg import MissionProgress, Sensors, Waypoint, WaypointList, WheelCommand

pytestmark = pytest.mark.graph


def plan_msg(points, speed=0.5, plan_id=1):
    msg = WaypointList(ordered=True, plan_id=plan_id, planner='test')
    for wid, x, y in points:
        msg.waypoints.append(Waypoint(id=wid, x_m=float(x), y_m=float(y), reward=10.0))
    msg.leg_speed_m_s = [float(speed)] * len(points)
    return msg


def test_closed_loop_with_the_simulator_reaches_the_plan(start_node, probe):
    lc = start_node('k11_lc', 'lc_node', {'use_sim_time': True})
    sim = start_node('k11_sim', 'sim_node', {'time_mode': 'lockstep', 'truth_rate_hz': 2.0})
    progress = probe.collect(MissionProgress, topics.MISSION_PROGRESS, topics.LATCHED_QOS)
    commands = probe.collect(WheelCommand, topics.WHEEL_CMD, topics.COMMAND_QOS)
    pub = probe.node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
    pub.publish(plan_msg([(1, 12.0, 4.0), (2, 20.0, -6.0)]))
    done = probe.spin_until(lambda: progress and progress[-1].state
                            == MissionProgress.STATE_COMPLETE, timeout_s=120.0)
    assert done, lc.output()[-3000:] + sim.output()[-2000:]
    assert list(progress[-1].reached_ids) == [1, 2]
    assert progress[-1].reward_collected == 20.0
    speeds = np.array([c.wheel_speed_rad_s for c in commands])
    assert np.all(np.isfinite(speeds))
    limit = RoverParameters.default().max_wheel_speed_rad_s
    assert np.max(np.abs(speeds)) <= limit + 1e-9


def test_invalid_plan_is_rejected_and_the_last_valid_plan_kept(start_node, probe):
    lc = start_node('k11_lc', 'lc_node', {'use_sim_time': True})
    sim = start_node('k11_sim', 'sim_node', {'time_mode': 'lockstep', 'truth_rate_hz': 2.0})
    progress = probe.collect(MissionProgress, topics.MISSION_PROGRESS, topics.LATCHED_QOS)
    pub = probe.node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
    pub.publish(plan_msg([(1, 200.0, 0.0)], plan_id=1))
    assert probe.spin_until(lambda: progress and progress[-1].plan_id == 1), lc.output()
    bad_plans = [plan_msg([(3, 5.0, 0.0), (3, 9.0, 0.0)], plan_id=2),     # duplicate id
                 plan_msg([(4, math.nan, 0.0)], plan_id=3),                # NaN coordinate
                 plan_msg([(5, 5.0, 0.0)], speed=-0.2, plan_id=4)]         # negative speed
    for bad in bad_plans:  # one at a time: the plan topic keeps only the latest
        pub.publish(bad)
        assert probe.spin_until(lambda: f'plan {bad.plan_id} rejected' in lc.output(),
                                timeout_s=10.0), lc.output()
    log = lc.output()
    assert 'plan 2 rejected' in log and 'duplicate waypoint id 3' in log, log
    assert 'plan 3 rejected' in log and 'plan 4 rejected' in log, log
    assert progress[-1].plan_id == 1 and progress[-1].current_waypoint_id == 1
    assert sim.proc.poll() is None and lc.proc.poll() is None


def test_stale_or_nan_sensors_command_zero_and_say_so(start_node, probe):
    lc = start_node('k11_lc', 'lc_node', {'use_sim_time': False, 'stale_timeout_s': 0.5})
    commands = probe.collect(WheelCommand, topics.WHEEL_CMD, topics.COMMAND_QOS)
    progress = probe.collect(MissionProgress, topics.MISSION_PROGRESS, topics.LATCHED_QOS)
    plan = probe.node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
    plan.publish(plan_msg([(1, 50.0, 0.0)]))
    pub = probe.node.create_publisher(Sensors, topics.SENSORS, topics.STREAM_QOS)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0)
    sim = Simulator(RoverParameters.default(), seed=3, initial_soc=0.6)
    for k in range(40):
        reading = sim.sensors()
        reading.stamp_s = time.time()
        if k % 7 == 3:  # every field NaN now and then: "no reading"
            reading = type(reading)(stamp_s=reading.stamp_s)
        pub.publish(sensors_to_msg(reading))
        sim.step(np.zeros(4), 0.05)
        probe.spin_for(0.05)
    assert probe.spin_until(lambda: commands and any(np.any(c.wheel_speed_rad_s != 0)
                                                     for c in commands)), lc.output()
    assert all(np.all(np.isfinite(c.wheel_speed_rad_s)) for c in commands)
    # Now the sensors stop: zero command and a STALE progress within the timeout.
    assert probe.spin_until(lambda: progress and progress[-1].state
                            == MissionProgress.STATE_STALE, timeout_s=5.0), lc.output()
    assert np.all(np.asarray(commands[-1].wheel_speed_rad_s) == 0.0)
    assert 'commanding 0' in progress[-1].message


def test_readme_documents_every_parameter():
    import os
    from k11_conversions.params import parameter_table_markdown
    from k11_lc.lc_node import PARAMETERS
    readme = open(os.path.join(os.path.dirname(__file__), '..', 'README.md')).read()
    assert parameter_table_markdown(PARAMETERS) in readme
