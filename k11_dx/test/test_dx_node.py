"""k11_dx's diagnoser node as a real process: batches and the stream in, Diagnosis
and /diagnostics out, bad input refused with a log line, a bad parameter named."""
import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray

from k11_conversions import topics
from k11_conversions.convert import sensors_batch_msg, sensors_to_msg, wheel_command_msg
from k11_core.faults import FaultInjection
from k11_core.stream import mission_stream
from k11_msgs.msg import Diagnosis, SensorsBatch

pytestmark = pytest.mark.graph

ONSET_S = 20.0


def batches(faults, duration_s, seed=3):
    block, commands = [], []
    for sample in mission_stream(faults, seed=seed, duration_s=duration_s):
        block.append(sample.reading)
        commands.append(sample.command_rad_s)
        if len(block) == 20:
            yield sensors_batch_msg(block, commands)
            block, commands = [], []


@pytest.mark.parametrize('executable,name', [('qed_node', 'qed'), ('mmae_node', 'mmae')])
def test_the_node_diagnoses_a_parasitic_load_from_the_batches(start_node, probe, executable,
                                                              name):
    node = start_node('k11_dx', executable, {'use_sim_time': False,
                                             'diagnostics_period_s': 0.2})
    diagnoses = probe.collect(Diagnosis, topics.DIAGNOSIS, topics.LATCHED_READER_QOS)
    status = probe.collect(DiagnosticArray, '/diagnostics', 10)
    pub = probe.node.create_publisher(SensorsBatch, topics.SENSORS_BATCH, topics.BATCH_QOS)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and diagnoses,
                            timeout_s=30.0), node.output()
    assert diagnoses[0].status == Diagnosis.STATUS_NOMINAL and diagnoses[0].diagnoser == name
    fault = FaultInjection.checked('parasitic_load', 0.1, ONSET_S)
    def samples_seen():
        values = {kv.key: kv.value for kv in status[-1].status[0].values} if status else {}
        return int(values.get('samples', 0))

    sent = 0
    for msg in batches([fault], 90.0):
        pub.publish(msg)
        sent += 1
        # Pace the batches as the sync point does: the node's queue holds 10 of them, so
        # never run more than 5 ahead of what it reports having taken (a loaded machine).
        probe.spin_until(lambda n=sent: samples_seen() >= 20 * (n - 5), timeout_s=30.0)
        probe.spin_until(lambda: False, timeout_s=0.02)

    def identified():
        return any(d.status == Diagnosis.STATUS_IDENTIFIED and any(
            c.fault_id == 'parasitic_load' for c in d.candidates) for d in diagnoses)

    assert probe.spin_until(identified, timeout_s=30.0), (
        [(d.status, [c.fault_id for c in d.candidates]) for d in diagnoses], node.output())
    last = diagnoses[-1]
    top = max(last.candidates, key=lambda c: c.weight)
    assert top.fault_id == 'parasitic_load'
    assert top.magnitude == pytest.approx(0.1, rel=0.1)
    assert math.isclose(sum(c.weight for c in last.candidates), 1.0, abs_tol=1e-9)
    detection = last.detection_time.sec + 1e-9 * last.detection_time.nanosec
    assert ONSET_S <= detection <= ONSET_S + 30.0
    assert probe.spin_until(lambda: status, timeout_s=5.0)
    assert status[-1].status[0].name == f'k11_dx/{name}'


def test_bad_input_is_refused_with_a_log_line_and_the_node_keeps_going(start_node, probe):
    node = start_node('k11_dx', 'qed_node', {'use_sim_time': False})
    diagnoses = probe.collect(Diagnosis, topics.DIAGNOSIS, topics.LATCHED_READER_QOS)
    pub = probe.node.create_publisher(SensorsBatch, topics.SENSORS_BATCH, topics.BATCH_QOS)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and diagnoses,
                            timeout_s=30.0), node.output()
    good = list(batches([], 3.0))
    bad = good[0]
    bad.count = 7                   # arrays of 20 samples: refused whole
    pub.publish(bad)
    assert probe.spin_until(lambda: 'sensors batch refused' in node.output(),
                            timeout_s=10.0), node.output()
    for msg in good[1:]:
        pub.publish(msg)
    probe.spin_until(lambda: False, timeout_s=1.0)
    assert node.proc.poll() is None, node.output()
    assert all(d.status == Diagnosis.STATUS_NOMINAL for d in diagnoses)


def test_stream_input_pairs_each_sample_with_its_command(start_node, probe):
    from k11_msgs.msg import Sensors, WheelCommand
    node = start_node('k11_dx', 'qed_node', {'use_sim_time': False, 'input': 'stream'})
    diagnoses = probe.collect(Diagnosis, topics.DIAGNOSIS, topics.LATCHED_READER_QOS)
    status = probe.collect(DiagnosticArray, '/diagnostics', 10)
    pub_s = probe.node.create_publisher(Sensors, topics.SENSORS, topics.STREAM_QOS)
    pub_c = probe.node.create_publisher(WheelCommand, topics.WHEEL_CMD, topics.COMMAND_QOS)
    assert probe.spin_until(lambda: pub_s.get_subscription_count() > 0
                            and pub_c.get_subscription_count() > 0, timeout_s=30.0)
    n = 0
    for sample in mission_stream([], seed=5, duration_s=5.0):
        pub_s.publish(sensors_to_msg(sample.reading))
        pub_c.publish(wheel_command_msg(sample.command_rad_s, sample.t_s, 'test'))
        probe.spin_until(lambda: False, timeout_s=0.005)
        n += 1
    pub_c.publish(wheel_command_msg([math.nan] * 4, n * 0.05, 'test'))
    assert probe.spin_until(lambda: 'wheel command refused' in node.output(), timeout_s=10.0)

    def samples_seen():
        values = {kv.key: kv.value for kv in status[-1].status[0].values} if status else {}
        return int(values.get('samples', 0))

    assert probe.spin_until(lambda: samples_seen() >= n - 2, timeout_s=10.0), node.output()
    assert node.proc.poll() is None
    assert diagnoses and all(d.status == Diagnosis.STATUS_NOMINAL for d in diagnoses)
    assert np.isfinite(samples_seen())


def test_an_unknown_algorithm_stops_the_node_naming_the_parameter(start_node):
    node = start_node('k11_dx', 'qed_node', {'algorithm': 'oracle_of_delphi'})
    assert node.proc.wait(timeout=30) == 2
    assert 'algorithm' in node.output()


def test_the_readme_parameter_table_is_current():
    import os

    from k11_conversions.params import parameter_table_markdown
    from k11_dx.dx_node import PARAMETERS
    readme = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                          'README.md')
    with open(readme, encoding='utf-8') as handle:
        assert parameter_table_markdown(PARAMETERS) in handle.read()
