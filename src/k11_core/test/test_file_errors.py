"""Scenario, mission and rover-parameter files fail with one clear line (issue 9).

Pure core: k11_core.yamlfile and the loaders built on it, the fault catalogue's
stacking rule and the simulator's fault bookkeeping. Every refusal is a
ValueError whose message is one line naming the file and the key.
"""
import math

import pytest

from k11_core.faults import (
    MAX_TIME_S,
    FaultInjection,
    FaultMagnitudeError,
    UnknownFaultError,
    check_stacking,
    combined_magnitude,
    parse_fault_id,
    validate_magnitude,
)
from k11_core.mission import (
    MAX_EXACT_TOUR_WAYPOINTS,
    Mission,
    MissionError,
    TourTooLargeError,
    Waypoint,
    load_mission,
    shortest_open_tour,
)
from k11_core.rover import Simulator, load_rover_parameters, load_scenario
from k11_core.yamlfile import YamlFileError, load_mapping, parse_yaml

MISSION = ('name: m\nstart: {id: 0, x_m: 0.0, y_m: 0.0}\n'
           'waypoints:\n  - {id: 1, x_m: 3.0, y_m: 4.0, reward: 5}\n')


def _one_line(exc_info, *needles):
    text = str(exc_info.value)
    assert '\n' not in text, text
    for needle in needles:
        assert needle in text, text
    return text


def _write(tmp_path, name, content):
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    return str(path)


# -- yamlfile ------------------------------------------------------------------
def test_yamlfile_reads_yaml12_float_notation_and_keeps_quoted_strings():
    data = parse_yaml('a: 1e4\nb: "1e4"\nc: 1.0e300\nd: -2E-3\ne: .5e1\nf: 12\ng: 1.5\n'
                      'h: 1e\n', 'x')
    assert data == {'a': 10000.0, 'b': '1e4', 'c': 1e300, 'd': -0.002, 'e': 5.0, 'f': 12,
                    'g': 1.5, 'h': '1e'}
    assert isinstance(data['a'], float)
    import yaml
    assert yaml.safe_load('a: 1e4') == {'a': '1e4'}  # PyYAML's own loader is untouched


@pytest.mark.parametrize('content, needle', [
    (b'\x89PNG\r\n\x1a\n\x00\x00', 'not a text file (byte 0 is not UTF-8)'),
    ('', 'the file is empty'),
    ('# only a comment\n', 'the file is empty'),
    ('a: 1\nb: 2\na: 3\n', "duplicate key 'a' (first at line 1)"),
    ('outer:\n  k: 1\n  k: 2\n', "duplicate key 'k'"),
    ('- 1\n- 2\n', 'expected a mapping at the top level, got list'),
    ('a: [unclosed\n', 'not valid YAML'),
])
def test_yamlfile_refuses_with_one_line(tmp_path, content, needle):
    path = _write(tmp_path, 'f.yaml', content)
    with pytest.raises(YamlFileError) as exc:
        load_mapping(path, 'thing')
    _one_line(exc, f"thing '{path}'", needle)


def test_yamlfile_missing_file(tmp_path):
    with pytest.raises(YamlFileError) as exc:
        load_mapping(str(tmp_path / 'nope.yaml'), 'scenario')
    _one_line(exc, 'nope.yaml', 'cannot read')


# -- scenario files ------------------------------------------------------------
@pytest.mark.parametrize('content, key, needle', [
    (b'\xff\xfe\x00binary', None, 'not a text file'),
    ('', None, 'the file is empty'),
    ('name: a\nseed: 1\nseed: 2\n', None, "duplicate key 'seed'"),
    ('duration_s: "1e4"\n', 'duration_s', "quoted string '1e4'"),
    ('faults:\n  - {fault_id: parasitic_load, magnitude: "0.1"}\n', 'faults[0].magnitude',
     "quoted string '0.1'"),
    ('faults:\n  - {fault_id: parasitic_load, magnitude: 0.1, onset_time_s: 1.0e300}\n',
     'faults[0].onset_time_s', 'out of range [0, 1e+07]'),
    ('faults:\n  - {fault_id: parasitic_load, magnitude: 0.1, onset_time_s: .inf}\n',
     'faults[0].onset_time_s', 'out of range'),
    ('faults:\n  - {fault_id: parasitic_load, magnitude: 0.1, onset_time_s: "50"}\n',
     'faults[0].onset_time_s', 'quoted string'),
    ('faults:\n  - {fault_id: parasitic_lod, magnitude: 0.1}\n', 'faults[0].fault_id',
     "unknown fault mode 'parasitic_lod'"),
    ('faults:\n  - {fault_id: parasitic_load, magnitude: 99}\n', 'faults[0].magnitude',
     'outside the allowed range'),
    ('faults:\n  - {fault_id: "motor_friction:BL", magnitude: 10}\n'
     '  - {fault_id: "motor_friction:BL", magnitude: 10, onset_time_s: 100}\n', 'faults[1]',
     'stacks with the 1 other injection(s) of this id (10) to 100'),
    ('duration_s: 2e7\n', 'duration_s', 'out of range (0, 1e+07]'),
    ('duration_s: .nan\n', 'duration_s', 'out of range'),
    ('cruise_speed_m_s: fast\n', 'cruise_speed_m_s', "expected a number, got 'fast'"),
    ('seed: 1.5\n', 'seed', 'integer'),
    ('locomotion: fast\n', 'locomotion', 'expected one of'),
    ('stop_on: [explode]\n', 'stop_on', "unknown event 'explode'"),
    ('colour: red\n', 'colour', 'unknown'),
])
def test_bad_scenario_files_fail_with_one_line_naming_file_and_key(tmp_path, content, key,
                                                                  needle):
    path = _write(tmp_path, 'bad.yaml', content)
    with pytest.raises(ValueError) as exc:
        load_scenario(path)
    _one_line(exc, f"scenario '{path}'", needle, *([f"key '{key}'"] if key else []))


def test_scenario_numbers_in_float_notation_are_numbers(tmp_path):
    path = _write(tmp_path, 's.yaml',
                  'duration_s: 1e4\nfaults:\n'
                  '  - {fault_id: parasitic_load, magnitude: 1e-1, onset_time_s: 5e1}\n')
    sc = load_scenario(path)
    assert sc.duration_s == 10000.0
    assert sc.faults[0].magnitude == pytest.approx(0.1)
    assert sc.faults[0].onset_time_s == 50.0


def test_scenario_records_the_keys_it_was_given(tmp_path):
    path = _write(tmp_path, 's.yaml', 'name: s\nduration_s: 600\nstop_on: [winding_overtemp]\n')
    sc = load_scenario(path)
    assert set(sc.keys_given) == {'name', 'duration_s', 'stop_on'}
    assert sc.locomotion == 'proportional'  # the default, but not given
    # The packaged scenarios leave the law to the runner (auto), but set the rest.
    given = set(load_scenario('nominal').keys_given)
    assert given >= {'duration_s', 'cruise_speed_m_s', 'stop_on'} and 'locomotion' not in given


def test_scenario_faults_within_range_together_stack(tmp_path):
    path = _write(tmp_path, 's.yaml',
                  'faults:\n  - {fault_id: parasitic_load, magnitude: 0.1, onset_time_s: 50}\n'
                  '  - {fault_id: parasitic_load, magnitude: 0.2, onset_time_s: 100}\n')
    sim = load_scenario(path).make_simulator()
    assert sorted(sim.injections) == [1, 2]


# -- mission files -------------------------------------------------------------
@pytest.mark.parametrize('content, needle', [
    (b'\x00\x01\x02\xff', 'not a text file'),
    ('', 'the file is empty'),
    (MISSION + 'name: again\n', "duplicate key 'name'"),
    (MISSION.replace('x_m: 3.0', 'x_m: "3.0"'), "waypoints[0] (id 1).x_m: expected a number, "
                                                 "got the quoted string '3.0'"),
    (MISSION.replace('reward: 5', 'reward: .inf'), 'reward: must be finite'),
    (MISSION + 'colour: red\n', "unknown key(s) ['colour']"),
])
def test_bad_mission_files_fail_with_one_line(tmp_path, content, needle):
    path = _write(tmp_path, 'm.yaml', content)
    with pytest.raises(MissionError) as exc:
        load_mission(path)
    _one_line(exc, f"mission '{path}'", needle)


def test_mission_numbers_in_float_notation_are_numbers(tmp_path):
    path = _write(tmp_path, 'm.yaml', MISSION.replace('x_m: 3.0', 'x_m: 3e2'))
    mission = load_mission(path)
    assert mission.waypoint(1).x_m == 300.0 and mission.name == 'm'


def test_more_waypoints_than_the_exact_tour_takes_are_refused_naming_the_limit():
    n = MAX_EXACT_TOUR_WAYPOINTS + 1
    mission = Mission('big', Waypoint(0, 0.0, 0.0),
                      tuple(Waypoint(i, float(i), 0.0, 1.0) for i in range(1, n + 1)))
    with pytest.raises(TourTooLargeError) as exc:
        shortest_open_tour(mission)
    _one_line(exc, f'{n} waypoints', f'at most {MAX_EXACT_TOUR_WAYPOINTS}')
    # A subset within the limit still has its exact tour.
    length, order = shortest_open_tour(mission, ids=range(1, 6))
    assert order == (1, 2, 3, 4, 5) and length == pytest.approx(5.0)


# -- rover parameter files -----------------------------------------------------
@pytest.mark.parametrize('content, needle', [
    (b'\xc3\x28 not utf-8', 'not a text file'),
    ('', 'the file is empty'),
    ('mass_kg: 120\nmass_kg: 130\n', "duplicate key 'mass_kg'"),
    ('mass_kgg: 120\n', "unknown rover parameter 'mass_kgg'"),
    ('mass_kg: "120"\n', "rover parameter 'mass_kg': expected a number"),
    ('mass_kg: -1\n', "rover parameter 'mass_kg': must be > 0"),
])
def test_bad_rover_parameter_files_fail_with_one_line(tmp_path, content, needle):
    path = _write(tmp_path, 'rover.yaml', content)
    with pytest.raises(ValueError) as exc:
        load_rover_parameters(path)
    _one_line(exc, f"rover_parameters_file '{path}'", needle)


def test_rover_parameter_file_float_notation(tmp_path):
    assert load_rover_parameters(_write(tmp_path, 'r.yaml', 'mass_kg: 1.2e2\n')).mass_kg == 120.0


# -- faults: stacking, onsets, injection ids, clearing ---------------------------
@pytest.mark.parametrize('fault_id, magnitudes, combined', [
    ('motor_friction:BL', [10.0, 4.0], 40.0),
    ('motor_driver_degradation:FL', [0.5, 0.5], 0.25),
    ('parasitic_load', [0.1, 0.2], 0.3),
    ('parasitic_resistance', [20.0, 20.0], 10.0),
    ('capacity_fade:cell_01', [0.5, 0.5], 0.75),
    ('sensor_bias:bus_current', [0.5, -0.2], 0.3),
    ('sensor_scale:bus_current', [2.0, 0.5], 1.0),
    ('charge_depletion', [0.3, 0.5], None),
    ('motor_controller_disabled:FL', [0.0, 0.0], None),
])
def test_combined_magnitude_is_how_the_simulator_stacks(fault_id, magnitudes, combined):
    result = combined_magnitude(parse_fault_id(fault_id).mode, magnitudes)
    assert result == (pytest.approx(combined) if combined is not None else None)


@pytest.mark.parametrize('fault_id, first, second', [
    ('motor_friction:BL', 10.0, 10.0),            # x100 > 50
    ('motor_driver_degradation:FL', 0.3, 0.3),    # 0.09 < 0.1
    ('parasitic_load', 8.0, 8.0),                 # 16 A > 12 A
    ('parasitic_resistance', 6.0, 6.0),           # 3 ohm < 4 ohm
    ('capacity_fade:cell_01', 0.8, 0.8),          # 0.96 > 0.9
])
def test_stacking_past_the_allowed_range_is_refused_and_nothing_changes(fault_id, first,
                                                                         second):
    sim = Simulator(seed=0)
    assert sim.inject(FaultInjection.checked(fault_id, first, 10.0)) == 1
    with pytest.raises(FaultMagnitudeError) as exc:
        sim.inject(FaultInjection.checked(fault_id, second, 20.0))
    _one_line(exc, fault_id, 'outside the allowed range', 'clear it first')
    assert [f.magnitude for f in sim.faults] == [first]
    # Cleared, the second one is accepted (replace = clear + inject); a refused
    # injection takes no id.
    assert sim.clear_faults(fault_id) == 1
    assert sim.inject(FaultInjection.checked(fault_id, second, 20.0)) == 2


def test_stacking_within_range_is_accepted():
    held = [FaultInjection.checked('motor_friction:BL', 5.0, 0.0)]
    check_stacking(FaultInjection.checked('motor_friction:BL', 10.0, 0.0), held)   # x50
    check_stacking(FaultInjection.checked('motor_friction:FL', 50.0, 0.0), held)   # other id


def test_injection_ids_are_monotonic_and_never_reused_after_clear():
    sim = Simulator(seed=0, faults=[FaultInjection.checked('parasitic_load', 0.1, 5.0)])
    assert sorted(sim.injections) == [1]
    assert sim.inject(FaultInjection.checked('sensor_bias:bus_current', 0.1, 0.0)) == 2
    assert sim.clear_faults() == 2 and sim.injections == {}
    assert sim.inject(FaultInjection.checked('parasitic_load', 0.1, 0.0)) == 3
    assert sim.inject(FaultInjection.checked('motor_friction:BR', 2.0, 0.0)) == 4
    assert sim.clear_faults('parasitic_load') == 1
    assert sorted(sim.injections) == [4]


def test_clearing_an_unknown_fault_id_raises_with_the_reason():
    sim = Simulator(seed=0)
    with pytest.raises(UnknownFaultError, match="unknown fault mode 'no_such'"):
        sim.clear_faults('no_such')
    assert sim.clear_faults('parasitic_load') == 0   # valid id, nothing held


def test_simulator_refuses_an_onset_beyond_its_time_limit():
    sim = Simulator(seed=0)
    with pytest.raises(ValueError, match='beyond the simulator'):
        sim.inject(FaultInjection.checked('parasitic_load', 0.1, 1e300))
    assert sim.inject(FaultInjection.checked('parasitic_load', 0.1, MAX_TIME_S)) == 1


@pytest.mark.parametrize('value', ['0.1', b'0.1', True, None])
def test_magnitudes_and_times_must_be_numbers_not_strings(value):
    with pytest.raises(ValueError, match='not a number'):
        validate_magnitude(parse_fault_id('parasitic_load'), value)
    with pytest.raises(ValueError, match='not a number'):
        FaultInjection.checked('parasitic_load', 0.1, onset_time_s=value)
    assert math.isclose(validate_magnitude(parse_fault_id('parasitic_load'), 1), 1.0)
