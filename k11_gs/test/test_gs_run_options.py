"""``./k11 mission --gs`` / ``RunSpec(gs=True)``: the options, their checks, and the ground
station in the run's graph (k11_runner's processes; nothing started here)."""
import pytest

from k11_runner.cli import spec_from_argv
from k11_runner.processes import gs_process
from k11_runner.spec import RunSpec, SpecError


def test_gs_options_parse_and_check():
    spec = spec_from_argv(['--gs', '--gs-port', '0', '--pace', '1'])
    assert spec.gs and spec.gs_port == 0 and spec.real_time_factor == 1.0
    assert not spec_from_argv([]).gs and spec_from_argv([]).gs_port == 8011
    for bad in (-1, 70000, True, '8011'):
        with pytest.raises(SpecError, match='gs_port'):
            RunSpec(gs=True, gs_port=bad)
    with pytest.raises(SpecError, match='gs'):
        RunSpec(gs=True, engine='inprocess')
    assert RunSpec.from_dict(RunSpec(gs=True).to_dict()).gs


def test_gs_process_is_the_node_on_loopback_writing_its_url(tmp_path):
    proc = gs_process(0, str(tmp_path / 'gs_url.txt'), sensor_stream=True)
    assert (proc.package, proc.executable, proc.node_name) == ('k11_gs', 'gs_node', 'k11_gs')
    params = dict(proc.parameters)
    assert params == {'port': 0, 'url_file': str(tmp_path / 'gs_url.txt'),
                      'sensor_stream': True}
    assert 'host' not in params   # the node's default: 127.0.0.1
