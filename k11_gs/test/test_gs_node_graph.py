"""gs_node's start: a non-loopback host is refused unless allowed, a port in use is one
line and exit code 2; the URL it logs carries the token."""
import time

import pytest
from gs_browser import wait_for_url

pytestmark = pytest.mark.graph


def wait_exit(proc, timeout_s=30.0):
    proc.proc.wait(timeout=timeout_s)
    return proc.proc.returncode, proc.output()


def test_a_remote_host_is_refused_unless_allowed(start_node):
    """Refused before anything is bound (the tests serve on loopback only, so the allowed
    case is not started here: ``is_loopback`` is what decides)."""
    from k11_gs.gs_node import is_loopback
    refused = start_node('k11_gs', 'gs_node', {'host': '0.0.0.0', 'port': 0})
    code, log = wait_exit(refused)
    assert code == 2 and 'is not a loopback address: set allow_remote:=true' in log, log
    for host in ('127.0.0.1', '127.0.0.2', '::1', 'localhost'):
        assert is_loopback(host)
    for host in ('0.0.0.0', '::', '10.0.0.1', '192.168.1.2', 'example.org', ''):
        assert not is_loopback(host)


def test_a_port_in_use_is_one_line_and_exit_2(start_node, tmp_path):
    url_file = tmp_path / 'url'
    first = start_node('k11_gs', 'gs_node', {'port': 0, 'url_file': str(url_file)})
    url = wait_for_url(str(url_file), 30.0, first.proc)
    assert url.startswith('http://127.0.0.1:') and '/?token=' in url
    token = url.split('?token=')[1]
    deadline = time.monotonic() + 10.0
    while token not in first.output() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert f'ground station: {url}' in first.output()   # the logged URL carries the token
    port = int(url.split(':')[2].split('/')[0])
    second = start_node('k11_gs', 'gs_node', {'port': port})
    code, log = wait_exit(second)
    assert code == 2 and f'cannot serve on 127.0.0.1:{port}' in log, log
    assert first.proc.poll() is None
