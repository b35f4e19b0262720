"""Manual drive and the token, in a real browser against a real graph: the simulator and
the controller (``k11_sim sim_lc``, real-time mode, no plan: the controller holds the
rover still) and the ground station (``k11_gs gs_node``), each its own process on the
test's ROS domain; the test's probe node reads what the simulator applied.

Stopping is judged on the wheel set-point the simulator applied after the mux and the
command safety (``/k11/sensors_batch``'s ``wheel_cmd_rad_s``, per sample), against the
simulated time of the last sample seen before the key was released or the tab closed
(real-time mode: one simulated second per wall second)."""
import time

import numpy as np
import pytest
from gs_browser import Page, browser, state, wait_for_url, wait_state  # noqa: F401

from k11_conversions import topics
from k11_conversions.convert import time_to_seconds
from k11_msgs.msg import Sensors, SensorsBatch

pytestmark = pytest.mark.graph
STOP_WITHIN_S = 0.5


@pytest.fixture
def drive_graph(start_node, tmp_path, probe):
    url_file = tmp_path / 'gs_url.txt'
    sim = start_node('k11_sim', 'sim_lc', {'k11_sim:time_mode': 'realtime',
                                           'k11_sim:truth_rate_hz': 20.0})
    gs = start_node('k11_gs', 'gs_node', {'port': 0, 'url_file': str(url_file),
                                          'sensor_stream': True})
    url = wait_for_url(str(url_file), 60.0, gs.proc)
    wait_state(url, lambda s: s['t_s'] is not None and s['t_s'] > 1.0 and s['truth'],
               60.0, 'telemetry from the simulator')
    samples = []   # (stamp, 4 applied wheel set-points) of every sample, from the batches

    def on_batch(msg):
        cmds = np.asarray(msg.wheel_cmd_rad_s, dtype=float).reshape(-1, 4)
        samples.extend(zip(msg.stamp_s, cmds))
    marks = []     # (wall when the probe got it, stamp) of /k11/sensors
    probe.node.create_subscription(SensorsBatch, topics.SENSORS_BATCH, on_batch,
                                   topics.BATCH_QOS)
    probe.node.create_subscription(
        Sensors, topics.SENSORS,
        lambda m: marks.append((time.monotonic(), time_to_seconds(m.header.stamp))),
        topics.STREAM_QOS)
    assert probe.spin_until(lambda: len(samples) > 0 and len(marks) > 0, 20.0)
    yield {'url': url, 'samples': samples, 'marks': marks, 'sim': sim, 'gs': gs}
    assert sim.proc.poll() is None, sim.output()[-3000:]
    assert gs.proc.poll() is None, gs.output()[-3000:]


def sim_time_at(marks, wall):
    return max(stamp for w, stamp in marks if w <= wall)


def stop_delay(samples, t_end):
    """Simulated seconds from t_end to the first sample whose applied set-point is zero on
    every wheel (and stays zero); the largest set-point before t_end."""
    after = [(t, c) for t, c in samples if t >= t_end]
    before = [float(np.max(np.abs(c))) for t, c in samples if t < t_end]
    assert after, 'no sample after the release yet'
    zero = [t for t, c in after if np.all(np.abs(c) < 1e-9)]
    assert zero, f'the wheels were never commanded to zero after t={t_end:.2f} s'
    first = zero[0]
    assert all(np.all(np.abs(c) < 1e-9) for t, c in after if t >= first), 'moved again'
    return first - t_end, max(before or [0.0])


def drive(page, probe, seconds):
    page.page.focus('body')
    page.page.keyboard.down('ArrowUp')
    probe.spin_for(seconds)


def test_page_loads_telemetry_updates_and_a_held_key_drives(browser, drive_graph, probe):  # noqa: F811
    url = drive_graph['url']
    page = Page(browser, url)
    t1 = float(page.text('#simtime').split('=')[1].split()[0])
    probe.spin_for(1.5)
    t2 = float(page.text('#simtime').split('=')[1].split()[0])
    assert t2 > t1, 'the page shows no new telemetry'
    assert 'simulator' in page.text('#source')
    assert page.text('#mode') == 'control'
    x0 = state(url)['truth']['x_m']
    drive(page, probe, 3.0)
    assert page.text('#manual-state').startswith('MANUAL')
    moved = state(url)['truth']['x_m'] - x0
    page.page.keyboard.up('ArrowUp')
    released = time.monotonic()
    assert moved > 0.3, f'the rover moved {moved:.2f} m in 3 s of manual drive'
    probe.spin_for(2.5)
    delay, peak = stop_delay(drive_graph['samples'],
                             sim_time_at(drive_graph['marks'], released))
    assert peak > 1.0, f'the wheels were commanded at most {peak:.2f} rad/s'
    assert delay <= STOP_WITHIN_S, f'the wheels stopped {delay:.2f} s after the release'
    page.page.wait_for_function(
        "document.getElementById('manual-state').textContent === 'controller in charge'",
        timeout=5000)
    assert page.errors == [], page.errors
    page.close()
    assert 'manual drive released' in drive_graph['gs'].output()


def test_closing_the_tab_mid_drive_stops_the_rover(browser, drive_graph, probe):  # noqa: F811
    page = Page(browser, drive_graph['url'])
    drive(page, probe, 2.5)
    assert page.text('#manual-state').startswith('MANUAL')
    page.page.close()          # the key is still down: the tab goes, not the key
    closed = time.monotonic()
    probe.spin_for(2.5)
    delay, peak = stop_delay(drive_graph['samples'], sim_time_at(drive_graph['marks'], closed))
    assert peak > 1.0
    assert delay <= STOP_WITHIN_S, f'the wheels stopped {delay:.2f} s after the tab closed'
    page.context.close()
    # The page says release as it goes (pagehide); had it not, the socket's close would.
    log = drive_graph['gs'].output()
    assert 'released by' in log or 'connection closed' in log


@pytest.mark.parametrize('end', ['lost connection', 'no refresh'])
def test_a_lost_connection_or_missing_refresh_stops_the_rover(drive_graph, probe, end):
    """The deadman without the page's help: a client that holds, then drops the socket
    without a release, or keeps it open and stops refreshing."""
    import json

    from websockets.sync.client import connect
    url = drive_graph['url']
    base, token = url.split('/?token=')
    with connect(base.replace('http://', 'ws://') + '/ws?token=' + token) as ws:
        assert json.loads(ws.recv())['control'] is True
        t0 = time.monotonic()
        while time.monotonic() - t0 < 2.0:
            ws.send(json.dumps({'type': 'hold', 'v_m_s': 0.25, 'omega_rad_s': 0.0}))
            probe.spin_for(0.1)
        stopped = time.monotonic()
        if end == 'no refresh':
            probe.spin_for(2.5)
    if end == 'lost connection':
        probe.spin_for(2.5)
    delay, peak = stop_delay(drive_graph['samples'], sim_time_at(drive_graph['marks'], stopped))
    assert peak > 1.0
    # the deadman's 0.3 s without a refresh comes before the stop when nothing is said
    limit = STOP_WITHIN_S + (0.3 if end == 'no refresh' else 0.0)
    assert delay <= limit, f'the wheels stopped {delay:.2f} s after the {end}'
    log = drive_graph['gs'].output()
    assert ('connection closed' if end == 'lost connection' else '(deadman)') in log


def test_controls_without_the_token_are_refused(browser, drive_graph, probe):  # noqa: F811
    url = drive_graph['url']
    page = Page(browser, url.split('?token=')[0])
    assert page.text('#mode') == 'read-only'
    assert page.page.is_disabled('#inject-btn')
    status = page.page.evaluate("""async () => {
        const r = await fetch('/api/inject', {method: 'POST', headers:
          {'Content-Type': 'application/json'}, body: JSON.stringify(
          {fault_id: 'parasitic_load', magnitude: 0.1})});
        return r.status; }""")
    assert status == 403
    wrong = page.page.evaluate("""async () => {
        const r = await fetch('/api/inject', {method: 'POST', headers:
          {'Content-Type': 'application/json', 'X-K11-Token': 'guess'}, body: JSON.stringify(
          {fault_id: 'parasitic_load', magnitude: 0.1})});
        return r.status; }""")
    assert wrong == 403
    start = len(drive_graph['samples'])
    drive(page, probe, 1.5)
    page.page.keyboard.up('ArrowUp')
    page.page.wait_for_function(
        "document.getElementById('control-msg').textContent.includes('refused')", timeout=5000)
    probe.spin_for(1.5)
    moved = [c for _, c in drive_graph['samples'][start:] if np.any(np.abs(c) > 1e-9)]
    assert moved == [], 'the rover was driven without the token'
    snap = state(url)
    assert snap['truth']['active_faults'] == [] and not snap['manual']['active']
    assert 'refused' in drive_graph['gs'].output()
    # the browser logs the two refused fetches above (403) as console errors; nothing else
    assert [e for e in page.errors if '403 (Forbidden)' not in e] == [], page.errors
    page.close()


def test_pause_and_resume_from_the_page(browser, drive_graph, probe):  # noqa: F811
    url = drive_graph['url']
    page = Page(browser, url)
    page.page.wait_for_function("!document.getElementById('pause-btn').closest('fieldset')"
                                '.disabled', timeout=10000)
    page.page.click('#pause-btn')
    page.page.wait_for_function(
        "!document.getElementById('paused-pill').hidden", timeout=10000)
    assert 'paused at' in page.text('#control-msg')
    t1 = state(url)['t_s']
    probe.spin_for(1.5)
    t2 = state(url)['t_s']
    assert t2 - t1 <= 0.1, f'simulated time went on while paused: {t1} -> {t2}'
    # a stream that stops is shown stale (stale_after_s: 3 s of wall time)
    page.page.wait_for_function(
        "!document.getElementById('stale').hidden && "
        "document.getElementById('stale').textContent.includes('sensors')", timeout=10000)
    page.page.click('#pause-btn')
    page.page.wait_for_function(
        "document.getElementById('paused-pill').hidden", timeout=10000)
    probe.spin_for(1.5)
    assert state(url)['t_s'] > t2 + 0.5, 'simulated time did not resume'
    assert page.errors == [], page.errors
    page.close()
    assert 'pause: paused at' in drive_graph['sim'].output()


def test_a_malformed_message_is_refused_and_the_node_keeps_serving(drive_graph, probe):
    """A third party's SensorsBatch whose arrays do not match its count: one log line, the
    node goes on (the page's state still advances)."""
    pub = probe.node.create_publisher(SensorsBatch, topics.SENSORS_BATCH, topics.BATCH_QOS)
    probe.spin_for(1.0)
    bad = SensorsBatch(count=3)
    for _ in range(3):
        pub.publish(bad)
        probe.spin_for(0.3)
    t1 = state(drive_graph['url'])['t_s']
    probe.spin_for(1.5)
    assert state(drive_graph['url'])['t_s'] > t1
    log = drive_graph['gs'].output()
    assert '/k11/sensors_batch message refused' in log, log[-2000:]
    assert drive_graph['gs'].proc.poll() is None
