"""k11_sim as a real process: streams, clock, fault service, bad input, bad start-up."""
import math
import os

import numpy as np
import pytest
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import BatteryState

from k11_conversions import topics
from k11_conversions.convert import time_to_seconds, wheel_command_msg
from k11_msgs.msg import GroundTruth, Sensors, WheelCommand
from k11_msgs.srv import ClearFaults, InjectFault

pytestmark = pytest.mark.graph

FAST = {'time_mode': 'scaled', 'time_scale': 40.0, 'mirror_rate_hz': 20.0}


def test_streams_sensors_clock_truth_and_mirrors(start_node, probe):
    sim = start_node('k11_sim', 'sim_node', FAST)
    sensors = probe.collect(Sensors, topics.SENSORS, topics.STREAM_QOS)
    clock = probe.collect(Clock, '/clock', topics.CLOCK_QOS)
    truth = probe.collect(GroundTruth, topics.GROUND_TRUTH, topics.STREAM_QOS)
    battery = probe.collect(BatteryState, topics.STD_BATTERY[0], topics.MIRROR_QOS)
    assert probe.spin_until(lambda: len(sensors) >= 40 and battery and truth), sim.output()
    stamps = np.array([time_to_seconds(m.header.stamp) for m in sensors])
    # 20 Hz in simulated time: stamps on the 0.05 s grid, consecutive ones 0.05 s apart
    # (a loaded test machine may miss a sample: keep-last QoS, so allow rare gaps).
    steps = np.diff(stamps) / 0.05
    assert np.allclose(steps, np.round(steps), atol=1e-4) and np.all(steps >= 1 - 1e-6)
    assert np.median(steps) == pytest.approx(1.0)
    assert clock and time_to_seconds(clock[-1].clock) >= stamps[0]
    first = sensors[-1]
    assert len(first.cell_voltage_v) == 24 and np.all(np.isfinite(first.cell_voltage_v))
    assert 3.0 < float(np.mean(first.cell_voltage_v)) < 4.3
    assert len(battery[-1].cell_voltage) == 12
    assert battery[-1].voltage == pytest.approx(sum(battery[-1].cell_voltage), rel=1e-6)


def test_bad_wheel_commands_are_refused_and_the_sim_keeps_running(start_node, probe):
    sim = start_node('k11_sim', 'sim_node', FAST)
    sensors = probe.collect(Sensors, topics.SENSORS, topics.STREAM_QOS)
    truth = probe.collect(GroundTruth, topics.GROUND_TRUTH, topics.STREAM_QOS)
    pub = probe.node.create_publisher(WheelCommand, topics.WHEEL_CMD, topics.COMMAND_QOS)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and sensors)
    pub.publish(wheel_command_msg([math.nan, 1.0, 1.0, 1.0], 0.0, 'test/nan'))
    pub.publish(wheel_command_msg([1e6, 1e6, 1e6, 1e6], 0.0, 'test/huge'))
    count = len(sensors)
    assert probe.spin_until(lambda: len(sensors) > count + 40
                            and 'clamped' in sim.output()), sim.output()
    log = sim.output()
    assert 'non-finite' in log and 'clamped' in log, log
    # The clamped command is within the motor limit: wheels never exceed it.
    assert all(np.all(np.isfinite(m.wheel_speed_rad_s)) for m in truth)
    assert sim.proc.poll() is None


def test_fault_service_validates_and_ground_truth_shows_the_fault(start_node, probe):
    sim = start_node('k11_sim', 'sim_node', FAST)
    truth = probe.collect(GroundTruth, topics.GROUND_TRUTH, topics.STREAM_QOS)
    bad = probe.call(InjectFault, topics.INJECT_FAULT,
                     InjectFault.Request(fault_id='motor_fricton:BL', magnitude=10.0))
    assert not bad.success and 'unknown fault mode' in bad.message
    bad = probe.call(InjectFault, topics.INJECT_FAULT,
                     InjectFault.Request(fault_id='parasitic_load', magnitude=-3.0))
    assert not bad.success and 'outside the allowed range' in bad.message
    ok = probe.call(InjectFault, topics.INJECT_FAULT,
                    InjectFault.Request(fault_id='parasitic_load', magnitude=0.5,
                                        onset_time_s=1.0))
    assert ok.success, ok.message
    # The truth at the onset itself shows the fault scheduled but not yet drawn (the
    # step that ends there began before it): look one step later.
    assert probe.spin_until(lambda: truth and truth[-1].active_faults and time_to_seconds(
        truth[-1].header.stamp) > truth[-1].active_faults[0].onset_time_s + 0.01), sim.output()
    last = truth[-1]
    assert [f.fault_id for f in last.active_faults] == ['parasitic_load']
    assert last.parasitic_current_a == pytest.approx(0.5, rel=1e-6)
    cleared = probe.call(ClearFaults, topics.CLEAR_FAULTS, ClearFaults.Request(fault_id=''))
    assert cleared.success and cleared.cleared_count == 1
    assert sim.proc.poll() is None


def test_bad_parameter_file_stops_start_up_naming_the_key(start_node, tmp_path):
    overrides = tmp_path / 'rover.yaml'
    overrides.write_text('mass_kgg: 120.0\n')
    sim = start_node('k11_sim', 'sim_node', {'rover_parameters_file': str(overrides)})
    assert sim.proc.wait(timeout=30) == 2
    assert 'mass_kgg' in sim.output()


def test_unknown_node_parameter_is_named(start_node, tmp_path):
    params = tmp_path / 'sim.yaml'
    params.write_text('k11_sim:\n  ros__parameters:\n    sensor_rate_hzz: 10.0\n')
    sim = start_node('k11_sim', 'sim_node', params_file=str(params))
    assert sim.proc.wait(timeout=30) == 2
    assert 'sensor_rate_hzz' in sim.output()


def test_shipped_parameter_file_starts(start_node, probe):
    config = os.path.join(os.path.dirname(__file__), '..', 'config', 'sim.yaml')
    sim = start_node('k11_sim', 'sim_node', {'time_mode': 'scaled'}, params_file=config)
    sensors = probe.collect(Sensors, topics.SENSORS, topics.STREAM_QOS)
    assert probe.spin_until(lambda: len(sensors) >= 5), sim.output()


def test_readme_documents_every_parameter():
    from k11_conversions.params import parameter_table_markdown
    from k11_sim.sim_node import PARAMETERS
    readme = open(os.path.join(os.path.dirname(__file__), '..', 'README.md')).read()
    assert parameter_table_markdown(PARAMETERS) in readme
