"""Manual drive on the rover's path: the controller as its own process (``k11_lc lc_node``,
as ``k11_bringup/launch/hardware.launch.yaml`` starts it, publishing /k11/wheel_cmd to the
CAN bridge) takes /k11/manual_cmd through the same mux. The test stands in for the bridge's
sensor stream (the simulator core's readings, stamped now) and reads /k11/wheel_cmd: no
plan, so the controller commands zero; a manual Twist takes over within a sample and the
controller has it back 0.5 s after the last one."""
import time

import numpy as np
import pytest
from geometry_msgs.msg import Twist

from k11_conversions import topics
from k11_conversions.convert import sensors_to_msg
from k11_core.command_mux import twist_to_wheel_speeds
from k11_core.rover import RoverParameters, Simulator
from k11_msgs.msg import Sensors, WheelCommand

pytestmark = pytest.mark.graph


def test_manual_commands_take_over_from_the_standalone_controller_and_hand_back(start_node,
                                                                                  probe):
    lc = start_node('k11_lc', 'lc_node', {'use_sim_time': False, 'stale_timeout_s': 2.0})
    commands = []
    probe.node.create_subscription(
        WheelCommand, topics.WHEEL_CMD,
        lambda m: commands.append((time.monotonic(), np.asarray(m.wheel_speed_rad_s))),
        topics.COMMAND_QOS)
    sensors = probe.node.create_publisher(Sensors, topics.SENSORS, topics.STREAM_QOS)
    manual = probe.node.create_publisher(Twist, topics.MANUAL_CMD, topics.COMMAND_QOS)
    assert probe.spin_until(lambda: sensors.get_subscription_count() > 0
                            and manual.get_subscription_count() > 0, 30.0), lc.output()
    rover = RoverParameters.default()
    sim = Simulator(rover, seed=5, initial_soc=0.6)
    expected = twist_to_wheel_speeds(0.2, 0.1, rover.rover_width_m, rover.wheel_radius_m)
    marks = {}

    def samples(seconds, twist=None):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            reading = sim.sensors()
            reading.stamp_s = time.time()
            if twist is not None:
                msg = Twist()
                msg.linear.x, msg.angular.z = twist
                manual.publish(msg)
            sensors.publish(sensors_to_msg(reading))
            sim.step(np.zeros(4), 0.05)
            probe.spin_for(0.05)

    samples(1.0)
    marks['manual'] = time.monotonic()
    samples(1.5, (0.2, 0.1))
    marks['released'] = time.monotonic()
    samples(1.5)
    before = [c for t, c in commands if t < marks['manual']]
    during = [c for t, c in commands if marks['manual'] + 0.2 < t < marks['released']]
    after = [c for t, c in commands if t > marks['released'] + MANUAL_S + 0.2]
    assert before and all(np.all(c == 0.0) for c in before), 'idle controller: zero'
    assert during and all(np.allclose(c, expected) for c in during), during[:3]
    assert after and all(np.all(c == 0.0) for c in after), 'handed back to the controller'
    log = lc.output()
    assert 'command mux: manual in force' in log and 'handed back' in log, log[-2000:]


MANUAL_S = 0.5
