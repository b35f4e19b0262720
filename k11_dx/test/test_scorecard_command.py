"""The scorecard's run command: the diagnosers under test on the bare graph (no prognoser
or decision maker changing the drive), each as the runner names it."""
import sys

from k11_dx.scorecard.runner import build_command, engine_for


def test_the_scorecard_runs_only_the_diagnosers_on_the_bare_graph():
    cmd = build_command('/tmp/s.yaml', '/tmp/out', [('k11_dx', 'qed_node'), 'my_dx --x 1'],
                        0.5, 42, max_sim_time_s=105.0)
    # the runner is the installed package, run as a module (no path into a checkout)
    assert cmd[:3] == [sys.executable, '-m', 'k11_runner']
    assert '--no-loop' in cmd
    assert cmd[cmd.index('--scenario') + 1] == '/tmp/s.yaml'
    first = cmd.index('--dx')
    assert cmd[first:first + 5] == ['--dx', 'k11_dx', 'qed_node', '--dx', 'my_dx --x 1']
    assert '--px' not in cmd and '--dm' not in cmd


def test_no_sync_and_pace_reach_the_runner_and_only_when_asked():
    plain = build_command('/tmp/s.yaml', '/tmp/out', ['python3 my_dx.py'], None, 42)
    assert '--no-sync' not in plain and '--pace' not in plain
    cmd = build_command('/tmp/s.yaml', '/tmp/out', ['python3 my_dx.py'], 0.5, 42,
                        no_sync=True, pace=4.0)
    assert cmd[cmd.index('--no-sync') + 1] == 'dx'
    assert cmd[cmd.index('--pace') + 1] == '4.0'
    # the oracle alone: nothing outside the sync point
    assert '--no-sync' not in build_command('/tmp/s.yaml', '/tmp/out', [], 0.5, 42,
                                            no_sync=True)


def test_the_engine_is_in_process_only_when_every_diagnoser_is_ours():
    ours = [('k11_dx', 'qed_node'), ['k11_dx', 'mmae_node']]
    assert engine_for(ours) == 'inprocess' and engine_for([]) == 'inprocess'   # the oracle
    assert engine_for(ours + ['python3 my_dx.py']) == 'graph'
    assert engine_for([('their_pkg', 'qed_node')]) == 'graph'
    assert engine_for(ours, no_sync=True) == 'graph' and engine_for(ours, pace=5.0) == 'graph'
    cmd = build_command('/tmp/s.yaml', '/tmp/out', ours, None, 42, engine='inprocess')
    assert cmd[cmd.index('--engine') + 1] == 'inprocess'
    assert '--engine' not in build_command('/tmp/s.yaml', '/tmp/out', ours, None, 42)


def test_dx_score_refuses_no_sync_with_bags_and_a_bad_pace(tmp_path):
    import os
    import subprocess
    tool = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'tools', 'dx_score.py')
    for extra, text in ((['--bags', str(tmp_path), '--no-sync'], 'are for scenario sets'),
                        (['--pace', '0'], '--pace must be > 0')):
        result = subprocess.run([sys.executable, tool, '--dx', 'python3 x.py', *extra,
                                 '--out', str(tmp_path / 'o')],
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2 and text in result.stderr, result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert not (tmp_path / 'o').exists()


def _dx_score(tmp_path, *extra):
    import os
    import subprocess
    tool = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(__file__)))), 'tools', 'dx_score.py')
    return subprocess.run([sys.executable, tool, '--dx', 'python3 x.py', *extra,
                           '--out', str(tmp_path / 'o')],
                          capture_output=True, text=True, timeout=60)


def test_dx_score_refuses_a_domain_id_outside_the_ros_ranges(tmp_path):
    for domain in ('150', '-1', '233', '102'):
        result = _dx_score(tmp_path, '--domain-id', domain)
        assert result.returncode == 2, result.stderr
        assert result.stderr.strip() == ('dx_score: --domain-id must be in 0-101 or 215-232 '
                                         f'(ROS 2 on Linux), got {domain}')
        assert not (tmp_path / 'o').exists()


def test_dx_score_refuses_a_bad_scenario_file_in_one_line(tmp_path):
    bad_key = tmp_path / 'bad_key.yaml'
    bad_key.write_text('name: b\nfaults: [{fault_id: parasitic_load, magnitude: 0.1, '
                       'onset: 5.0}]\n')
    bad_fault = tmp_path / 'bad_fault.yaml'
    bad_fault.write_text('name: c\nfaults: [{fault_id: motor_friction:XX, magnitude: 2}]\n')
    good = tmp_path / 'good.yaml'
    good.write_text('name: good\nduration_s: 20\n')
    for path, text in ((bad_key, 'faults[0].onset'), (bad_fault, 'XX'),
                       (tmp_path / 'absent.yaml', 'cannot read')):
        result = _dx_score(tmp_path, '--scenario', str(good), '--scenario', str(path))
        assert result.returncode == 2 and text in result.stderr, result.stderr
        assert str(path) in result.stderr
        assert len(result.stderr.strip().splitlines()) == 1
        assert not (tmp_path / 'o').exists()
    twice = _dx_score(tmp_path, '--scenario', str(good), '--scenario', str(good))
    assert twice.returncode == 2 and "'good' is already scored" in twice.stderr


def test_a_scenario_file_is_a_set_scenario(tmp_path):
    from k11_core.faults import Progression
    from k11_dx.scorecard import scenario_sets
    path = tmp_path / 'ramp.yaml'
    path.write_text('seed: 4\nduration_s: 90\nfaults:\n'
                    '  - {fault_id: "motor_friction:BL", magnitude: 4.0, onset_time_s: 30.0,\n'
                    '     progression: progressive, growth_rate_per_s: 0.1}\n')
    sc = scenario_sets.scenario_from_file(str(path))
    assert sc.name == 'ramp' and sc.duration_s == 90.0 and not sc.nominal
    assert sc.faults[0].progression is Progression.PROGRESSIVE
    written = scenario_sets.write_scenario(sc, str(tmp_path / 'out'))
    again = scenario_sets.scenario_from_file(written)
    assert again.faults == sc.faults and again.mapping['seed'] == 4
    # an installed scenario by name, as the runner takes it
    assert scenario_sets.scenario_from_file('parasitic_load').faults[0].fault_id \
        == 'parasitic_load'
