"""The ground station's ROS-free core: request validation, the deadman, decimation, the
state snapshot, the command mux (k11_core.command_mux) and the web app without ROS
(FastAPI's TestClient over a fake backend). Seeded generated inputs; no node, no network
beyond the in-process test client."""
import json
import math
import os
import random

import numpy as np
import pytest

from k11_core.command_mux import CommandMux, MuxInput, twist_to_wheel_speeds
from k11_core.faults import FAULT_MODES, all_fault_ids
from k11_core.records import CandidateRecord, DiagnosisRecord, PlanRecord
from k11_gs.controls import (
    MAX_DEADMAN_TIMEOUT_S,
    ControlError,
    Deadman,
    DriveLimits,
    DriveRequest,
    catalogue,
    new_token,
    token_ok,
    validate_clear,
    validate_drive,
    validate_inject,
    validate_pause,
)
from k11_gs.state import DecimatedSeries, GsState, RateMeter

WEB = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), 'web')


# -- validation -----------------------------------------------------------------------
def test_inject_validation_follows_the_catalogue_on_generated_requests():
    rng = random.Random(28)
    ids = list(all_fault_ids())
    for _ in range(400):
        fault_id = rng.choice(ids + ['no_such_mode', 'motor_friction:XX', ''])
        mode = FAULT_MODES.get(fault_id.partition(':')[0])
        lo, hi = mode.allowed_range if mode else (0.0, 1.0)
        top = hi if math.isfinite(hi) else 1e4
        magnitude = rng.choice([rng.uniform(lo, top), lo - 1.0 - rng.random(), top * 2 + 1,
                                math.nan])
        request = {'fault_id': fault_id, 'magnitude': magnitude}
        valid = (mode is not None and fault_id in ids and math.isfinite(magnitude)
                 and (not mode.has_magnitude or lo <= magnitude <= hi))
        if valid:
            got = validate_inject(request)
            assert got.fault_id == fault_id
        else:
            with pytest.raises(ControlError) as err:
                validate_inject(request)
            assert '\n' not in str(err.value) and str(err.value)


@pytest.mark.parametrize('request_, words', [
    ({'magnitude': 0.1}, "missing field 'fault_id'"),
    ({'fault_id': 'parasitic_load', 'magnitude': 'big'}, 'expected a number'),
    ({'fault_id': 'parasitic_load', 'magnitude': True}, 'expected a number'),
    ({'fault_id': 'parasitic_load', 'magnitude': 99.0}, 'outside the allowed range'),
    ({'fault_id': 'parasitic_load', 'magnitude': 0.1, 'progressive': 'yes'},
     'expected true or false'),
    ({'fault_id': 'parasitic_load', 'magnitude': 0.1, 'progressive': True},
     'growth_rate_per_s'),
    ([1, 2], 'expected a JSON object'),
])
def test_bad_inject_requests_say_why_in_one_line(request_, words):
    with pytest.raises(ControlError, match=words):
        validate_inject(request_)


def test_clear_pause_and_token():
    assert validate_clear({}) == ''
    assert validate_clear({'fault_id': 'parasitic_load'}) == 'parasitic_load'
    with pytest.raises(ControlError, match='not in the fault catalogue'):
        validate_clear({'fault_id': 'parasitic'})
    assert validate_pause({'paused': True}) is True
    with pytest.raises(ControlError):
        validate_pause({'paused': 1})
    token = new_token()
    assert len(token) >= 16 and token != new_token()
    assert token_ok(token, token)
    for bad in (None, '', token[:-1], 42, token + 'x'):
        assert not token_ok(token, bad)


def test_catalogue_lists_every_id_in_order():
    ids = [i for mode in catalogue() for i in mode['ids']]
    assert ids == list(all_fault_ids())
    json.dumps(catalogue(), allow_nan=False)   # no NaN or inf reaches the page


def test_drive_validation_on_generated_speeds():
    limits = DriveLimits(0.3, 0.5)
    rng = random.Random(7)
    for _ in range(300):
        v, w = rng.uniform(-0.6, 0.6), rng.uniform(-1.0, 1.0)
        if abs(v) <= 0.3 and abs(w) <= 0.5:
            assert validate_drive({'v_m_s': v, 'omega_rad_s': w}, limits) == DriveRequest(v, w)
        else:
            with pytest.raises(ControlError, match='outside'):
                validate_drive({'v_m_s': v, 'omega_rad_s': w}, limits)
    for bad in ({'v_m_s': math.inf, 'omega_rad_s': 0}, {'v_m_s': 0.1},
                {'v_m_s': '0.1', 'omega_rad_s': 0}):
        with pytest.raises(ControlError):
            validate_drive(bad, limits)


# -- deadman --------------------------------------------------------------------------
def test_deadman_commands_only_while_held_and_stops_on_every_end():
    rng = random.Random(3)
    for _ in range(50):
        timeout = rng.uniform(0.05, MAX_DEADMAN_TIMEOUT_S)
        dm = Deadman(timeout, stop_s=0.2)
        t = rng.uniform(0, 100)
        assert dm.command(t) is None and not dm.active(t)
        drive = DriveRequest(0.2, 0.1)
        # held with refreshes closer than the timeout: the command flows
        for _ in range(rng.randint(1, 20)):
            dm.hold(drive, t, 'a')
            t += rng.uniform(0.0, timeout * 0.9)
            assert dm.command(t) == drive
        end = rng.choice(['release', 'disconnect', 'timeout'])
        if end == 'release':
            assert dm.release(t)
            stop_at = t
        elif end == 'disconnect':
            assert dm.disconnect('a', t)
            stop_at = t
        else:
            last = t - 0.0
            dm.hold(drive, last, 'a')
            t = last + timeout + 1e-6
            stop_at = last + timeout
        # zero at once, for stop_s, then nothing (the mux hands back)
        assert dm.command(t) == DriveRequest(0.0, 0.0)
        assert not dm.active(t)
        assert dm.command(stop_at + 0.2 + 1e-6) is None


def test_deadman_refuses_a_second_driver_and_a_long_timeout():
    dm = Deadman(0.3)
    dm.hold(DriveRequest(0.1, 0.0), 0.0, 'a')
    with pytest.raises(ControlError, match='another page'):
        dm.hold(DriveRequest(0.1, 0.0), 0.1, 'b')
    assert not dm.disconnect('b', 0.1)            # not b's to end
    assert dm.active(0.1)
    dm.hold(DriveRequest(0.1, 0.0), 0.5, 'b')      # a's hold expired at 0.3: b may drive
    with pytest.raises(ValueError):
        Deadman(0.6)


# -- mux ------------------------------------------------------------------------------
def test_mux_priority_and_timeout_on_generated_traffic():
    rng = random.Random(11)
    mux = CommandMux((MuxInput('lc', 10), MuxInput('manual', 100, 0.5)))
    manual_at = None
    for k in range(2000):
        now = k * 0.05
        lc_cmd = np.array([rng.random()] * 4)
        mux.offer('lc', lc_cmd, now)
        if rng.random() < 0.1:
            manual_cmd = np.array([-1.0] * 4)
            mux.offer('manual', manual_cmd, now)
            manual_at = now
        name, chosen = mux.select(now)
        if manual_at is not None and now - manual_at <= 0.5:
            assert name == 'manual' and chosen is manual_cmd
        else:
            assert name == 'lc' and chosen is lc_cmd   # the very object: bit for bit


def test_mux_inputs_and_twist():
    with pytest.raises(ValueError):
        CommandMux((MuxInput('a', 1), MuxInput('b', 1)))
    with pytest.raises(ValueError):
        MuxInput('a', 1, 0.0)
    mux = CommandMux((MuxInput('a', 1, 1.0),))
    assert mux.select(0.0) == (None, None)
    with pytest.raises(KeyError):
        mux.offer('z', 1, 0.0)
    wheels = twist_to_wheel_speeds(0.2, 0.0, 1.1, 0.2)
    assert np.allclose(wheels, 1.0)
    turn = twist_to_wheel_speeds(0.0, 0.5, 1.1, 0.2)   # CCW: right side forward
    assert turn[0] < 0 < turn[1] and turn[2] < 0 < turn[3]


# -- decimation and state -------------------------------------------------------------
def test_decimated_series_stays_bounded_and_spans_the_run():
    rng = random.Random(5)
    series = DecimatedSeries(capacity=100)
    t = 0.0
    for _ in range(100000):
        t += rng.uniform(0.0, 0.1)
        series.add(t, rng.random())
    assert len(series) < 100
    assert series.points[0][0] < 20.0 and series.points[-1][0] > t - 200.0
    times = [p[0] for p in series.points]
    assert times == sorted(times)
    series.add(1.0, 0.5)   # time went back: a new run
    assert len(series) == 1


def test_rate_meter():
    meter = RateMeter(window_s=3.0)
    for k in range(100):
        meter.add(k * 0.1, k * 6.5)   # 65x
    assert meter.rate(9.9) == pytest.approx(65.0, rel=1e-6)
    assert meter.rate(20.0) == 0.0    # nothing new for longer than the window


def fill(state, n, seed=1, wall0=0.0):
    rng = random.Random(seed)
    for k in range(n):
        t = k * 0.05
        wall = wall0 + k * 0.05 / 65.0
        state.on_sensors(wall, t, [3.8 + 0.01 * rng.random() for _ in range(24)],
                         1.0, [0.5] * 4, [20.0] * 4, [2.0] * 4, [19.0] * 24, [2.0] * 4)
        if k % 20 == 0:
            state.on_truth(wall, t, t * 0.5, 0.0, 0.0, 0.5, [0.9] * 24, [20.0] * 4,
                           [0.5, 0.5], ['parasitic_load'] if t > 50 else [])
            state.on_estimate(wall, t, t * 0.5 + 0.1, 0.1, 0.0)
    return wall


def test_snapshot_is_bounded_json_whatever_the_run_length():
    state = GsState(path_capacity=500, series_capacity=300)
    wall = fill(state, 20 * 3000)   # 3000 s of a run at 65x
    state.on_plan(wall, PlanRecord(1, 'k11_dm/exact: new mission goals', 0.0, (1, 2, 3),
                                   (0.5,) * 3, 480.0, 3.6e5, 1.0e4))
    state.on_plan(wall, PlanRecord(2, 'k11_dm/exact: diagnosis changed', 52.0, (1, 3),
                                   (0.4,) * 2, 430.0, 3.5e5, 1.0e4))
    state.on_diagnosis(wall, DiagnosisRecord('qed', 50.75, 3, 50.2, 50.5, (
        CandidateRecord('parasitic_load', 0.5, 0.097, 0.01),
        CandidateRecord('parasitic_resistance', 0.5, 524.0, math.nan))))
    snap = state.snapshot(wall)
    text = json.dumps(snap, allow_nan=False)
    assert len(text) < 200_000
    assert len(snap['true_path']) < 500 and len(snap['battery_series']) < 300
    assert snap['diagnoses'][0]['status'] == 'IDENTIFIED'
    assert snap['plan']['plan_id'] == 2 and len(snap['plans']) == 2
    kinds = [e['kind'] for e in snap['events']]
    assert 'fault' in kinds and 'plan' in kinds and 'diagnosis' in kinds
    assert snap['rate'] == pytest.approx(65.0, rel=0.05)
    assert state.snapshot(wall + 10.0)['stale']['sensors'] == 10.0
    assert state.snapshot(wall + 1.0)['stale']['sensors'] is None


def test_goals_reached_and_dropped():
    from k11_core.plan import Waypoint
    state = GsState()
    state.on_goals(0.0, [Waypoint(1, 0, 0, 40), Waypoint(2, 1, 1, 50), Waypoint(3, 2, 2, 60)])
    state.on_plan(0.0, PlanRecord(1, 'dm', 0.0, (1, 2, 3)))
    state.on_plan(0.0, PlanRecord(2, 'dm', 1.0, (1, 3)))
    state.on_progress(0.0, 5.0, 1, 'DRIVING', 2, 3, [1], [4.0], 40.0, 10.0, '')
    goals = {g['id']: g for g in state.snapshot(0.0)['goals']}
    assert goals[1]['reached'] and not goals[1]['dropped']
    assert goals[2]['dropped'] and not goals[3]['dropped']


# -- the web app without ROS ----------------------------------------------------------
class FakeBackend:
    def __init__(self):
        self.calls = []

    def inject(self, request):
        self.calls.append(('inject', request))
        return True, f'{request.fault_id} scheduled'

    def clear(self, fault_id):
        self.calls.append(('clear', fault_id))
        return False, f"no injected fault '{fault_id}' to clear"

    def pause(self, paused):
        self.calls.append(('pause', paused))
        return True, 'paused'

    def drive_hold(self, v, w, client):
        self.calls.append(('hold', v, w))

    def drive_release(self, client, why):
        self.calls.append(('release', why))


def test_app_refuses_controls_without_the_token_and_validates_with_it():
    from fastapi.testclient import TestClient

    from k11_gs.server import TOKEN_HEADER, create_app
    state, backend, token = GsState(), FakeBackend(), new_token()
    logged = []
    app = create_app(state, backend, token, WEB, log=lambda lvl, text: logged.append(text))
    client = TestClient(app)
    assert client.get('/').status_code == 200
    assert client.get('/static/gs.js').status_code == 200
    assert client.get('/api/state').json()['source'] == 'unknown'
    body = {'fault_id': 'parasitic_load', 'magnitude': 0.1}
    r = client.post('/api/inject', json=body)
    assert r.status_code == 403 and 'token' in r.json()['message']
    r = client.post('/api/inject', json=body, headers={TOKEN_HEADER: 'wrong'})
    assert r.status_code == 403
    assert backend.calls == []                         # nothing done
    r = client.post('/api/inject', json={'fault_id': 'parasitic_load', 'magnitude': 50},
                    headers={TOKEN_HEADER: token})
    assert r.status_code == 400 and 'allowed range' in r.json()['message']
    assert backend.calls == []
    r = client.post('/api/inject', json=body, headers={TOKEN_HEADER: token})
    assert r.status_code == 200 and r.json()['ok']
    r = client.post('/api/clear', json={'fault_id': 'parasitic_load'},
                    headers={TOKEN_HEADER: token})
    assert r.status_code == 502 and not r.json()['ok']   # the graph said no: shown
    r = client.post('/api/inject', content=b'not json', headers={TOKEN_HEADER: token})
    assert r.status_code == 400
    assert [c[0] for c in backend.calls] == ['inject', 'clear']
    assert len(logged) == 6
    texts = [e['text'] for e in state.snapshot(0.0)['events']]
    assert any('refused' in t for t in texts)


def test_websocket_drive_needs_the_token_and_closing_releases():
    from fastapi.testclient import TestClient

    from k11_gs.server import create_app
    state, backend, token = GsState(), FakeBackend(), new_token()
    client = TestClient(create_app(state, backend, token, WEB))
    hold = {'type': 'hold', 'v_m_s': 0.2, 'omega_rad_s': 0.0}
    with client.websocket_connect('/ws') as ws:
        hello = ws.receive_json()
        assert hello['control'] is False
        ws.send_json(hold)
        while True:
            msg = ws.receive_json()
            if msg['type'] == 'error':
                break
        assert 'refused' in msg['message']
    assert backend.calls == []
    with client.websocket_connect(f'/ws?token={token}') as ws:
        assert ws.receive_json()['control'] is True
        assert ws.receive_json()['type'] == 'state'
        ws.send_json(hold)
        ws.send_json({'type': 'hold', 'v_m_s': 5.0, 'omega_rad_s': 0.0})   # beyond limits
        while True:
            msg = ws.receive_json()
            if msg['type'] == 'error':
                break
        assert 'outside' in msg['message']
    kinds = [c[0] for c in backend.calls]
    assert kinds[0] == 'hold' and kinds[-1] == 'release'
    assert backend.calls[-1] == ('release', 'connection closed')
