"""k11_px's prognoser node as a real process: batches, a plan and a diagnosis in,
Prognosis and /diagnostics out, the what-if service, bad input refused with a log line,
a bad parameter named."""
import os

import pytest
from diagnostic_msgs.msg import DiagnosticArray

from k11_conversions import topics
from k11_conversions.convert import sensors_batch_msg
from k11_conversions.plans import plan_to_msg
from k11_core.faults import FaultInjection
from k11_core.mission import load_reference_mission, shortest_open_tour
from k11_core.rover import straight_command
from k11_core.rover.params import RoverParameters
from k11_core.rover.simulator import Simulator
from k11_msgs.msg import Diagnosis, FaultCandidate, Prognosis, SensorsBatch, WaypointList
from k11_msgs.srv import PredictPlans

pytestmark = pytest.mark.graph

ONSET_S = 20.0


def batches(faults, duration_s, seed=3):
    """1 s batches of a straight drive at 0.5 m/s (20 Hz samples)."""
    p = RoverParameters.default()
    sim = Simulator(p, seed=seed, faults=faults)
    command = straight_command(p, 0.5)
    block, commands = [], []
    while sim.t_s < duration_s - 1e-9:
        sim.step(command, 0.05)
        block.append(sim.sensors())
        commands.append(command)
        if len(block) == 20:
            yield sensors_batch_msg(block, commands)
            block, commands = [], []


def _values(status):
    return {kv.key: kv.value for kv in status[-1].status[0].values} if status else {}


def test_the_node_predicts_and_answers_what_if(start_node, probe):
    node = start_node('k11_px', 'px_node', {'use_sim_time': False, 'prediction_period_s': 30.0,
                                            'diagnostics_period_s': 0.2})
    prognoses = probe.collect(Prognosis, topics.PROGNOSIS, topics.LATCHED_READER_QOS)
    status = probe.collect(DiagnosticArray, '/diagnostics', 10)
    pub = probe.node.create_publisher(SensorsBatch, topics.SENSORS_BATCH, topics.BATCH_QOS)
    pub_plan = probe.node.create_publisher(WaypointList, topics.PLAN, topics.LATCHED_QOS)
    pub_dx = probe.node.create_publisher(Diagnosis, topics.DIAGNOSIS, topics.LATCHED_QOS)
    assert probe.spin_until(lambda: pub.get_subscription_count() > 0 and status,
                            timeout_s=30.0), node.output()
    mission = load_reference_mission()
    _, order = shortest_open_tour(mission)
    pub_plan.publish(plan_to_msg(mission, order, 0.5, plan_id=1))
    bad = plan_to_msg(mission, order, 0.5, plan_id=2)
    bad.leg_speed_m_s = [0.5]                     # one speed for ten waypoints
    pub_plan.publish(bad)
    fault = FaultInjection.checked('parasitic_load', 0.1, ONSET_S)
    sent = 0
    for msg in batches([fault], 90.0):
        pub.publish(msg)
        sent += 1
        if sent == int(ONSET_S) + 2:
            d = Diagnosis(diagnoser='qed', status=Diagnosis.STATUS_IDENTIFIED)
            d.candidates = [FaultCandidate(fault_id='parasitic_load', magnitude=0.1,
                                           magnitude_std=0.01, weight=1.0)]
            pub_dx.publish(d)
        probe.spin_until(lambda n=sent: int(_values(status).get('samples', 0)) >= 20 * (n - 5),
                         timeout_s=30.0)
        probe.spin_until(lambda: False, timeout_s=0.02)
    assert probe.spin_until(lambda: len(prognoses) >= 2, timeout_s=60.0), node.output()
    assert 'plan refused' in node.output()
    last = prognoses[-1]
    assert last.plan_id == 1 and last.prognoser == 'k11_px/ukf'
    eod = next(e for e in last.events if e.event == 'battery_eod')
    # The reference tour is ~7.6 km: at 0.5 m/s the rover dies before its end with a
    # 0.1 A parasitic load (paper: 3.83 h against 4.54 h nominal). A sample that
    # finishes the tour parks and never reaches EOD, so the mean may be +inf; the
    # median is the figure.
    assert list(eod.percentiles) == [5.0, 50.0, 95.0]
    assert eod.probability_within_horizon > 0.5
    assert 8000.0 < eod.rul_percentiles_s[1] < 16000.0

    client = probe.node.create_client(PredictPlans, '/k11/predict_plans')
    assert client.wait_for_service(timeout_sec=10.0)
    short = plan_to_msg(mission, order[:2], 0.5, plan_id=0)
    long = plan_to_msg(mission, order, 0.5, plan_id=0)
    broken = plan_to_msg(mission, order[:3], 0.5, plan_id=0)
    broken.leg_speed_m_s = [0.5, -1.0, 0.5]
    future = client.call_async(PredictPlans.Request(candidates=[short, long, broken]))
    assert probe.spin_until(future.done, timeout_s=60.0), node.output()
    answer = future.result()
    assert answer.success, answer.message
    a, b, c = answer.outcomes
    assert a.valid and b.valid and not c.valid and 'leg_speed_m_s[1]' in c.message
    assert a.completes and a.predicted_energy_j < b.predicted_energy_j
    assert not b.completes                        # the whole tour is beyond the battery
    assert node.proc.poll() is None
    assert _values(status)['control_law'] == 'proportional'


def test_a_bad_parameter_stops_the_node_naming_it(start_node):
    node = start_node('k11_px', 'px_node', {'method': 'tarot'})
    assert node.proc.wait(timeout=30) == 2
    assert 'method' in node.output()


def test_the_readme_parameter_table_is_current():
    from k11_conversions.params import parameter_table_markdown
    from k11_px.px_node import PARAMETERS
    readme = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                          'README.md')
    with open(readme, encoding='utf-8') as handle:
        assert parameter_table_markdown(PARAMETERS) in handle.read()
