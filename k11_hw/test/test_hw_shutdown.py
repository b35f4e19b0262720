"""The bridge_node process stops the rover on SIGINT and SIGTERM before closing the bus.

A real ``bridge_node`` process on python-can udp_multicast, driven over ROS to
non-zero set-points, gets the signal while commands still flow; the last
MC_Command frame of every wheel seen on the bus (decoded with K11Protocol) must
be a zero set-point. udp_multicast sends real multicast, so all of it runs in a
private network namespace (``unshare -n``, loopback up) -- see
xproc_shutdown_side.py. Needs the built workspace (./k11 setup); where the
namespace cannot be made the test fails with the reason: it never passes unrun.
"""
import json
import os
import subprocess
import sys

import pytest
from hw_helpers import NETNS_SETUP, require_private_netns

from k11_hw.protocol import MODE_ENABLE

HERE = os.path.dirname(os.path.abspath(__file__))
PKG_ROOT = os.path.dirname(HERE)
WS_ROOT = os.path.dirname(PKG_ROOT)
BRIDGE_NODE = os.path.join(WS_ROOT, 'install', 'k11_hw', 'lib', 'k11_hw', 'bridge_node')

pytestmark = pytest.mark.graph


def _run_side(signame):
    assert os.access(BRIDGE_NODE, os.X_OK), f'{BRIDGE_NODE} is not built: run ./k11 setup'
    require_private_netns()
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    paths = [PKG_ROOT, os.path.join(WS_ROOT, 'src', 'k11_core')]
    env['PYTHONPATH'] = os.pathsep.join(paths + [env.get('PYTHONPATH', '')])
    script = os.path.join(HERE, 'xproc_shutdown_side.py')
    proc = subprocess.run(
        ['unshare', '-n', 'sh', '-c',
         f'{NETNS_SETUP} && exec "{sys.executable}" "{script}" "{BRIDGE_NODE}" {signame}'],
        capture_output=True, text=True, timeout=150, env=env, cwd=PKG_ROOT)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith('RESULT ')]
    assert proc.returncode == 0 and lines, f'shutdown side failed: {proc.stdout[-2000:]}\n' \
        f'{proc.stderr[-4000:]}'
    out = json.loads(lines[-1][len('RESULT '):])
    print(json.dumps({k: v for k, v in out.items() if k != 'bridge_log_tail'}))
    print(out['bridge_log_tail'])
    return out


@pytest.mark.parametrize('signame', ['SIGINT', 'SIGTERM'])
def test_bridge_node_sends_zero_setpoints_on_signal_before_closing_the_bus(signame,
                                                                           ros_domain_id):
    out = _run_side(signame)
    log = out['bridge_log_tail']
    # Driven: every controller had its (different, non-zero) set-point before the signal.
    assert out['reached_nonzero'], out
    assert [x[0] for x in out['before_signal']] == pytest.approx(out['target'], abs=1e-3)
    assert out['returncode'] == 0, log
    # After the signal, every wheel got a frame, and the last one of each is zero (Enable:
    # the controllers hold 0 rad/s); nothing non-zero followed it.
    assert out['last_after_signal'] == [[0.0, MODE_ENABLE]] * 4, (out, log)
    assert out['last_overall'] == [[0.0, MODE_ENABLE]] * 4, (out, log)
    assert 'zero set-points sent to all 4 motor controllers, CAN bus closed' in log, log
