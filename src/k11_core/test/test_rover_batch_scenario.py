"""BatchSimulator against single-rover runs; scenario files."""
import glob
import os

import numpy as np
import pytest
import yaml

from k11_core.faults import FaultInjection
from k11_core.rover import BatchSimulator, RoverModel, RoverParameters, load_scenario
from k11_core.rover import layout as LY
from k11_core.rover.scenario import scenario_dir, scenario_from_mapping


def test_batch_equals_single_rovers():
    p = RoverParameters.default()
    masses = np.array([110.0, 130.0, 150.0])
    faults = [[], [FaultInjection.checked('motor_friction:BL', 5.0, 10.0)],
              [FaultInjection.checked('parasitic_load', 0.3, 0.0)]]
    b = BatchSimulator(p, 3, overrides={'mass_kg': masses}, faults=faults,
                       initial_soc=[0.5, 0.6, 0.7], step_s=0.5, mech_substep_s=0.1)
    cmd = np.array([[2.5] * 4, [2.0, 2.0, 2.5, 2.5], [3.0, 1.0, 3.0, 1.0]])
    b.step(cmd, 100.0)
    for j in range(3):
        m = RoverModel(p.with_overrides({'mass_kg': masses[j]}), faults[j], battery_step_s=0.5,
                       mech_substep_s=0.1)
        x = m.initialize([0.5, 0.6, 0.7][j])
        x = m.next_state(x, cmd[j], 100.0)
        np.testing.assert_allclose(b.X[j], x, rtol=1e-12, atol=1e-12)


def test_batch_run_until_eod_and_coarse_accuracy():
    p = RoverParameters.default()
    socs = np.array([0.1, 0.15, 0.2, 0.25])
    b = BatchSimulator(p, 4, initial_soc=socs)
    ev = b.run_until([2.5] * 4, 20000.0)
    assert np.all(np.diff(ev['battery_eod']) > 0)
    # coarse batch steps (1 s / 0.25 s) against the simulator's 0.05 s / 0.01 s
    m = RoverModel(p)
    t_fine, _ = m.simulate_to_threshold(m.initialize(0.2), [2.5] * 4, 20000.0)
    assert abs(ev['battery_eod'][2] - t_fine['battery_eod']) / t_fine['battery_eod'] < 2e-3


def test_batch_validation():
    with pytest.raises(ValueError, match='mass_kg'):
        BatchSimulator(n=2, overrides={'mass_kg': [1.0, -1.0]})
    with pytest.raises(ValueError, match='bogus'):
        BatchSimulator(n=2, overrides={'bogus': 1.0})
    with pytest.raises(ValueError):
        BatchSimulator(n=2, faults=[[], [], []])
    b = BatchSimulator(n=2)
    with pytest.raises(ValueError):
        b.step(np.zeros((3, 4)), 1.0)


def test_shipped_scenarios_load():
    files = sorted(glob.glob(os.path.join(scenario_dir(), '*.yaml')))
    names = {os.path.basename(f)[:-5] for f in files}
    assert {'nominal', 'parasitic_load', 'motor_friction_bl', 'cell_voltage_bias'} <= names
    for f in files:
        sc = load_scenario(f)
        assert sc.name and sc.duration_s > 0
    sc = load_scenario('parasitic_load')
    assert sc.faults[0].fault_id == 'parasitic_load' and sc.faults[0].magnitude == 0.1
    assert sc.faults[0].onset_time_s == 50.0
    assert load_scenario('motor_friction_bl').faults[0].magnitude == 10.0
    cvb = load_scenario('cell_voltage_bias').faults[0]
    assert cvb.fault_id == 'sensor_bias:cell_voltage_01' and cvb.magnitude == 0.5
    sim = load_scenario('nominal').make_simulator()
    assert sim.initial_soc == RoverParameters.default().nominal_initial_soc


@pytest.mark.parametrize('data,key', [
    ({'name': 'x', 'durration_s': 5}, 'durration_s'),
    ({'name': 'x', 'duration_s': -5}, 'duration_s'),
    ({'name': 'x', 'initial_soc': 1.5}, 'initial_soc'),
    ({'name': 'x', 'seed': 'one'}, 'seed'),
    ({'name': 'x', 'parameters': {'mass_kg': -3}}, 'mass_kg'),
    ({'name': 'x', 'parameters': {'nope': 3}}, 'nope'),
    ({'name': 'x', 'faults': [{'fault_id': 'motor_friction:BL', 'magnitud': 3}]}, 'magnitud'),
    ({'name': 'x', 'faults': [{'fault_id': 'motor_friction:QQ', 'magnitude': 3}]}, 'faults'),
    ({'name': 'x', 'faults': [{'fault_id': 'motor_friction:BL', 'magnitude': 999}]}, 'faults'),
    ({'name': 'x', 'locomotion': 'fast'}, 'locomotion'),
    ({'name': 'x', 'stop_on': ['explode']}, 'stop_on'),
])
def test_bad_scenarios_name_the_key(data, key):
    with pytest.raises(ValueError, match=key):
        scenario_from_mapping(data)


def test_load_scenario_file_errors(tmp_path):
    f = tmp_path / 'bad.yaml'
    f.write_text(yaml.safe_dump({'name': 'bad', 'cruise_speed_m_s': 'fast'}))
    with pytest.raises(ValueError, match='cruise_speed_m_s'):
        load_scenario(str(f))
    f.write_text('name: [unclosed')
    with pytest.raises(ValueError):
        load_scenario(str(f))


def test_state_names_cover_vector():
    assert len(LY.STATE_NAMES) == LY.NX == len(set(LY.STATE_NAMES))
    m = RoverModel()
    assert m.states == LY.STATE_NAMES and len(m.inputs) == 4
    assert m.events[0] == 'battery_eod'
    x = m.initialize()
    es = m.event_state(x)
    assert set(es) == set(m.events) and all(0.0 <= v <= 1.0 for v in es.values())
    assert not any(m.threshold_met(x).values())
