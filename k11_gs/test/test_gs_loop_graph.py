"""The ground station on the whole PDM loop, in a real browser: ``python -m k11_runner
--gs`` (what ``./k11 gs`` runs) on the nominal scenario, paced at 4x real time; the page
injects a parasitic load, QED's detection and the decision maker's re-plan show on the
page, and the page's screenshot becomes the README's (``k11_gs/docs/screenshot.png``)."""
import os
import signal
import subprocess
import sys

import pytest
from gs_browser import Page, browser, state, wait_for_url, wait_state  # noqa: F401

pytestmark = pytest.mark.graph
HERE = os.path.dirname(os.path.abspath(__file__))
SCREENSHOT = os.path.join(os.path.dirname(HERE), 'docs', 'screenshot.png')


@pytest.fixture
def loop_run(tmp_path, ros_domain_id):
    out = tmp_path / 'run'
    cmd = [sys.executable, '-m', 'k11_runner', '--scenario', 'nominal', '--max-sim-time',
           '400', '--pace', '4', '--gs', '--gs-port', '0', '--out', str(out),
           '--domain-id', str(ros_domain_id)]
    log = open(tmp_path / 'runner.log', 'w+')
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))
    try:
        url = wait_for_url(str(out / 'gs_url.txt'), 120.0, proc)
        yield url, proc, log
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()


def test_injecting_a_parasitic_load_from_the_page_shows_qed_detecting_it(browser, loop_run):  # noqa: F811
    url, proc, log = loop_run
    page = Page(browser, url, viewport=(1500, 1180))
    snap = wait_state(url, lambda s: s['plan'] is not None and s['t_s'] and s['t_s'] > 20
                      and s['diagnoses'], 180.0, 'the first plan and diagnosis')
    assert snap['source'] == 'simulator'
    # the page updates at >= 5 Hz of wall time (the node pushes at 10 Hz)
    seen = page.page.evaluate('window.k11StatesSeen')
    page.page.wait_for_timeout(2000)
    rate = (page.page.evaluate('window.k11StatesSeen') - seen) / 2.0
    assert rate >= 5.0, f'the page got {rate:.1f} states per second'
    assert page.text('#mode') == 'control'
    assert 'qed' in page.text('#diagnoses') and 'NOMINAL' in page.text('#diagnoses')
    page.page.select_option('#fault-id', 'parasitic_load')
    page.page.fill('#magnitude', '0.1')
    injected_at = state(url)['t_s']
    page.page.click('#inject-btn')
    page.page.wait_for_function(
        "document.getElementById('control-msg').textContent.startsWith('inject_fault: ')",
        timeout=15000)
    assert 'parasitic_load' in page.text('#control-msg')
    page.page.wait_for_function(
        """() => { const s = document.querySelector('.dx[data-diagnoser="qed"] .status');
                   return s && s.textContent !== 'NOMINAL'; }""", timeout=60000)
    status = page.text('.dx[data-diagnoser="qed"] .status')
    assert status in ('DETECTED', 'ISOLATED', 'IDENTIFIED')
    # the decision maker re-plans on the diagnosis; the page shows the plan history
    page.page.wait_for_function(
        "document.querySelectorAll('#plans tr').length >= 3", timeout=90000)
    snap = wait_state(url, lambda s: (s['prognosis'].get('t_s') or 0.0) > injected_at
                      and len(s['prognosis'].get('events', [])) > 0, 90.0,
                      'a prognosis after the injection')
    assert 'parasitic_load' in page.text('#diagnoses')
    assert 'parasitic_load' in page.text('#events')
    page.page.wait_for_timeout(2500)   # the histories come once a second
    os.makedirs(os.path.dirname(SCREENSHOT), exist_ok=True)
    page.page.screenshot(path=SCREENSHOT, full_page=True)
    assert page.errors == [], page.errors
    page.close()
    assert proc.poll() is None, open(log.name).read()[-3000:]
