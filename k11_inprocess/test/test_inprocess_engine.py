"""The in-process engine gives the graph's records, bit for bit (k11_inprocess.engine).

* the kept records of two graph runs (``data/before_refactor``: the whole loop on the
  parasitic-load scenario, and three diagnosers side by side on a friction fault) come out
  of the engine byte for byte;
* on 600 s scenarios drawn here from a seed (a fault of a random mode, wheel, magnitude
  and onset), the graph and the engine give the same ``run.npz``, ``diagnoses.jsonl``,
  ``prognoses.jsonl`` and ``plans.jsonl`` (graph test);
* what the engine makes of the nodes' messages without them: each record, the stamps,
  the odometry's yaw and the batch's power equal the message path's on seeded values; the
  parameters it resolves equal what a real rclpy node declares with the same arguments;
* it refuses, in one line and before anything runs, what needs the graph.
"""
import filecmp
import io
import math
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from k11_runner import RunFolder, RunSpec, run
from k11_runner.spec import SpecError

HERE = os.path.dirname(os.path.abspath(__file__))
# the kept records of k11_runner's before/after test (test_records_before_after.py)
BEFORE = os.path.join(os.path.dirname(os.path.dirname(HERE)), 'k11_runner', 'test', 'data',
                      'before_refactor')
RECORDS = ('run.npz', 'diagnoses.jsonl', 'prognoses.jsonl', 'plans.jsonl')


def _engine(tmp_path, name, **spec):
    out = tmp_path / name
    result = run(RunSpec(engine='inprocess', out=str(out), quiet=True, **spec),
                 stdout=io.StringIO(), stderr=io.StringIO())
    assert result.exit_code == 0, result.end_reason
    return out


def _differ(a, b):
    return [f for f in RECORDS if not filecmp.cmp(os.path.join(a, f), os.path.join(b, f),
                                                  shallow=False)]


def test_the_engine_gives_the_kept_loop_records(tmp_path):
    out = _engine(tmp_path, 'loop', max_sim_time_s=120.0)
    assert not _differ(out, os.path.join(BEFORE, 'loop'))
    folder = RunFolder.load(str(out))
    assert folder.info['spec']['engine'] == 'inprocess'
    assert len(folder.plans()) == 2, 'the kept loop run re-plans after the diagnosis'
    cpu = folder.info['cpu_s']
    for core in ('k11_sim', 'k11_lc', 'k11_dx', 'k11_px/estimator', 'k11_px/predictor',
                 'k11_dm', 'k11_recorder'):
        assert cpu[core] > 0.0, f'no CPU time for {core}'


def test_the_engine_gives_the_kept_three_diagnoser_records(tmp_path):
    out = _engine(tmp_path, 'bare', loop=False,
                  scenario=os.path.join(BEFORE, 'friction.yaml'),
                  mission=os.path.join(BEFORE, 'turns.yaml'), oracle_delay_s=0.25,
                  dx=(('k11_dx', 'qed_node'), ('k11_dx', 'mmae_node')), max_sim_time_s=150.0)
    assert not _differ(out, os.path.join(BEFORE, 'bare'))
    assert set(RunFolder.load(str(out)).diagnoses_by_diagnoser()) == {'qed', 'mmae', 'oracle'}


def _scenario(tmp_path, seed):
    """A 600 s scenario of one fault drawn from ``seed``: parasitic load or a motor's
    friction, magnitude and onset uniform, the simulator's noise seed drawn too."""
    rng = np.random.default_rng(seed)
    if rng.random() < 0.5:
        fault = f'{{fault_id: parasitic_load, magnitude: {rng.uniform(0.05, 0.3):.3f}'
    else:
        wheel = ('FL', 'FR', 'BL', 'BR')[int(rng.integers(4))]
        fault = f'{{fault_id: "motor_friction:{wheel}", magnitude: {rng.uniform(3, 12):.2f}'
    path = tmp_path / f'drawn_{seed}.yaml'
    path.write_text(f'name: drawn_{seed}\nseed: {int(rng.integers(1, 2**31 - 1))}\n'
                    f'duration_s: 600\nfaults:\n  - {fault}, '
                    f'onset_time_s: {rng.uniform(20.0, 200.0):.1f}}}\n')
    return path


@pytest.mark.parametrize('seed', [3, 8])
def test_the_engine_gives_the_same_records_twice(tmp_path, seed):
    scenario = _scenario(tmp_path, seed)
    a = _engine(tmp_path, 'a', scenario=str(scenario), max_sim_time_s=150.0)
    b = _engine(tmp_path, 'b', scenario=str(scenario), max_sim_time_s=150.0)
    assert not _differ(a, b)


@pytest.mark.graph
@pytest.mark.parametrize('seed', [11])
def test_the_graph_and_the_engine_give_the_same_records(tmp_path, ros_domain_id, seed):
    """The whole loop (QED, the prognoser, the decision maker) on a drawn 600 s scenario
    through the graph and in process: every record the same, bit for bit."""
    scenario = _scenario(tmp_path, seed)
    graph = tmp_path / 'graph'
    result = subprocess.run(
        [sys.executable, '-m', 'k11_runner', '--scenario', str(scenario), '--out', str(graph),
         '--domain-id', str(ros_domain_id), '--quiet', '--wall-timeout', '500'],
        capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    engine = _engine(tmp_path, 'engine', scenario=str(scenario))
    assert not _differ(graph, engine), _differ(graph, engine)
    folder = RunFolder.load(str(engine))
    assert folder.record().column('t_s')[-1] >= 599.0, 'the run must cover the scenario'
    assert any(d.status > 0 for d in folder.diagnoses()), 'QED must have seen the fault'
    assert len(folder.prognoses()) >= 2


# -- the message path, without messages ---------------------------------------------------
def _rng_time(rng):
    return float(rng.choice([math.nan, 0.0, -1.0, rng.uniform(0, 1e5), round(rng.uniform(0, 100),
                                                                          2)]))


def test_records_and_wire_values_equal_the_message_path():
    from k11_conversions.convert import (
        batch_bus_power,
        odometry_pose,
        seconds_to_time,
        sensors_batch_msg,
        time_to_seconds,
    )
    from k11_conversions.mirrors import odometry_msg
    from k11_conversions.plans import plan_waypoints_to_msg
    from k11_conversions.records import diagnosis_record, plan_record, prognosis_record
    from k11_core.diagnosis import Candidate, DiagnosisState, DiagnosisStatus
    from k11_core.plan import Waypoint
    from k11_core.rover import RoverParameters, Simulator
    from k11_core.wire import recorder_yaw, through_stamp, yaw_from_quaternion, yaw_quaternion
    from k11_dx.dx_node import diagnosis_msg
    from k11_inprocess.engine import (
        Block,
        diagnosis_record_of,
        plan_record_of,
        prognosis_record_of,
    )
    from k11_px.px_node import prognosis_msg
    rng = np.random.default_rng(20261222)
    for _ in range(200):
        t = _rng_time(rng)
        assert through_stamp(t) == time_to_seconds(seconds_to_time(t))
        state = DiagnosisState(
            stamp_s=_rng_time(rng), status=DiagnosisStatus(int(rng.integers(4))),
            detection_time_s=_rng_time(rng), isolation_time_s=_rng_time(rng),
            candidates=tuple(Candidate(f'motor_friction:{w}', float(rng.uniform(1, 9)),
                                       float(rng.random()), _rng_time(rng))
                             for w in ('FL', 'BR')[:int(rng.integers(3))]))
        assert diagnosis_record_of(state, 'qed') == diagnosis_record(diagnosis_msg(state, 'qed'))
        events = [SimpleNamespace(event='battery_eod', time_of_event_mean_s=_rng_time(rng),
                                  rul_mean_s=float(rng.choice([math.inf, rng.uniform(0, 9e3)])),
                                  rul_std_s=float(rng.uniform(0, 50)), percentiles=[5.0, 50, 95],
                                  rul_percentiles_s=list(rng.uniform(0, 9e3, 3)),
                                  probability_within_horizon=float(rng.random()))]
        result = SimpleNamespace(
            job=SimpleNamespace(t_s=_rng_time(rng), plan_id=int(rng.integers(5)),
                                conditioned_speed_m_s=float(rng.uniform(0.3, 0.5))),
            prediction=SimpleNamespace(horizon_s=20000.0, events=events))
        assert prognosis_record_of(result, 'k11_px/ukf') == prognosis_record(
            prognosis_msg(result, 'k11_px/ukf'))
        plan = [Waypoint(int(i), float(rng.uniform(-99, 99)), float(rng.uniform(-99, 99)),
                         float(rng.integers(50)), float(rng.uniform(0.3, 0.5)))
                for i in rng.permutation(6)[:int(rng.integers(1, 6))]]
        stamp = _rng_time(rng)
        msg = plan_waypoints_to_msg(plan, 3, 'k11_dm/exact: x', 40.0, 1e5, 900.0, math.nan)
        msg.header.stamp = seconds_to_time(stamp)
        assert plan_record_of(plan, 3, 'k11_dm/exact: x', stamp, 40.0, 1e5, 900.0) == \
            plan_record(msg)
        theta = float(rng.uniform(-math.pi, math.pi))
        odom = odometry_msg(1.0, 2.0, 3.0, theta, 0.0, 0.0)
        z, w = yaw_quaternion(theta)
        assert odometry_pose(odom)[2] == yaw_from_quaternion(0.0, 0.0, z, w)
        q = odom.pose.pose.orientation
        assert recorder_yaw(q.z, q.w) == 2.0 * math.atan2(z, w)
    sim = Simulator(RoverParameters.default(), seed=5)
    block = Block()
    for _ in range(20):
        block.readings.append(sim.sensors())
        block.commands.append(np.full(4, 2.0))
        sim.step(np.full(4, 2.0), 0.05)
    stamps, power = block.power()
    want = batch_bus_power(sensors_batch_msg(block.readings, block.commands))
    assert np.array_equal(stamps, want[0]) and np.array_equal(power, want[1])


def test_resolved_parameters_equal_what_a_node_declares():
    """Seeded sets of -p / params-file arguments: resolve_parameters gives what
    declare_parameters gives on a real rclpy node, and refuses what it refuses."""
    import rclpy

    from k11_conversions.params import (
        ParameterError,
        declare_parameters,
        parameter_overrides,
        resolve_parameters,
    )
    from k11_dm.dm_node import PARAMETERS
    rng = np.random.default_rng(7)
    choices = [('time_limit_s', ['5.0', '12.5', '5']), ('seed', ['3', '0', '2.0']),
               ('solver', ['pc', 'exact', 'nope']), ('speeds_m_s', ['[0.3, 0.5]', '[0.4]']),
               ('pareto_points', ['0', '9', '99']), ('cruise_speed_m_s', ['0.45', '0.0'])]
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=0)
    try:
        for _ in range(12):
            words = []
            for name, values in choices:
                if rng.random() < 0.5:
                    target = 'k11_dm:' if rng.random() < 0.5 else ''
                    words += ['-p', f'{target}{name}:={values[int(rng.integers(len(values)))]}']
            try:
                want = ('ok', declare_parameters(rclpy.create_node(
                    'k11_dm', context=context, cli_args=['--ros-args', *words],
                    start_parameter_services=False), PARAMETERS))
            except ParameterError:
                want = ('refused', None)
            try:
                got = ('ok', resolve_parameters(PARAMETERS, parameter_overrides(words, 'k11_dm'),
                                                'k11_dm'))
            except ParameterError:
                got = ('refused', None)
            assert got[0] == want[0], words
            if got[1] is not None:
                assert {n: list(v) if isinstance(v, (list, tuple)) else v
                        for n, v in got[1].items()} == \
                       {n: list(v) if isinstance(v, (list, tuple)) else v
                        for n, v in want[1].items()}, words
    finally:
        rclpy.try_shutdown(context=context)


def test_what_needs_the_graph_is_refused_in_one_line(tmp_path):
    with pytest.raises(SpecError, match='needs the graph'):
        RunSpec(engine='inprocess', record=str(tmp_path / 'bag'))
    with pytest.raises(SpecError, match='engine must be one of'):
        RunSpec(engine='fast')
    err = io.StringIO()
    result = run(RunSpec(engine='inprocess', loop=False, dx=('python3 -c pass',),
                         out=str(tmp_path / 'x'), quiet=True), stdout=io.StringIO(), stderr=err)
    assert result.exit_code == 2
    assert "not one of the project's own nodes" in err.getvalue()
    assert len(err.getvalue().strip().splitlines()) == 1
    assert not (tmp_path / 'x').exists(), 'nothing may start'
