"""The ground station changes nothing in a run it only watches: the loop on the
parasitic-load scenario for 120 s, without and with ``--gs`` (a page's WebSocket open for
the whole run, nothing pressed), gives the same records, byte for byte (run.npz,
diagnoses.jsonl, prognoses.jsonl, plans.jsonl). The ground station is no sync participant,
and the command mux in ``sim_lc`` hands on the controller's own command while no manual
command comes."""
import filecmp
import json
import os
import subprocess
import sys
import threading

import pytest
from gs_browser import wait_for_url

pytestmark = pytest.mark.graph
FILES = ('run.npz', 'diagnoses.jsonl', 'prognoses.jsonl', 'plans.jsonl')


def run(out, domain, gs):
    cmd = [sys.executable, '-m', 'k11_runner', '--quiet', '--max-sim-time', '120',
           '--out', str(out), '--domain-id', str(domain), '--wall-timeout', '400']
    if gs:
        cmd += ['--gs', '--gs-port', '0']
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    states = []
    watcher = None
    if gs:
        def watch():
            from websockets.sync.client import connect
            url = wait_for_url(str(out / 'gs_url.txt'), 200.0, proc)
            base, token = url.split('/?token=')
            try:
                with connect(base.replace('http://', 'ws://') + '/ws?token=' + token,
                             max_size=None) as ws:
                    while True:
                        states.append(json.loads(ws.recv(timeout=30.0)).get('t_s'))
            except Exception:   # noqa: BLE001 (the run ended: the server went)
                pass
        watcher = threading.Thread(target=watch, daemon=True)
        watcher.start()
    output, _ = proc.communicate(timeout=500)
    if watcher is not None:
        watcher.join(10.0)
    assert proc.returncode == 0, output[-3000:]
    return states


def test_watching_a_run_changes_none_of_its_records(tmp_path, ros_domain_id):
    run(tmp_path / 'plain', ros_domain_id, gs=False)
    states = run(tmp_path / 'watched', ros_domain_id, gs=True)
    assert len(states) > 20 and max(t for t in states if t is not None) > 60.0, \
        'the page saw the run'
    for name in FILES:
        a, b = tmp_path / 'plain' / name, tmp_path / 'watched' / name
        assert os.path.exists(a), name
        assert filecmp.cmp(a, b, shallow=False), f'{name} differs with the ground station'
