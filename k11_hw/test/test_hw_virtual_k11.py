"""Virtual K11 <-> bus (python-can 'virtual') <-> bridge, against the real k11_core Simulator."""
import time

import can
import numpy as np
import pytest
from hw_helpers import unique_channel

from k11_core.faults import FaultInjection
from k11_core.rover import RoverParameters, Simulator
from k11_hw.bridge import BridgeConfig, BridgeCore
from k11_hw.phone import PhoneSender
from k11_hw.protocol import FLAG_COMMAND_TIMEOUT, K11Protocol
from k11_hw.virtual_k11 import VirtualK11

PROTO = K11Protocol()
RES = PROTO.field_resolution()
PARAMS = RoverParameters.default()


def _sim(seed=3):
    return Simulator(PARAMS, seed=seed, initial_soc=0.57, sensor_rate_hz=20.0)


class Rig:
    """A virtual K11 and a bridge on one private virtual channel (and loopback UDP)."""

    def __init__(self, seed=3, phone=True, **bridge_kw):
        self.channel = unique_channel('k11vk')
        kw = dict(interface='virtual', channel=self.channel, phone_enabled=phone, phone_port=0,
                  max_accel_rad_s2=100.0)
        kw.update(bridge_kw)
        self.bridge = BridgeCore(BridgeConfig(**kw))
        self.bridge.open()
        self.bus = can.Bus(interface='virtual', channel=self.channel)
        self.phone = PhoneSender(*self.bridge.phone_address) if phone else None
        self.sim = _sim(seed)
        self.vk = VirtualK11(self.sim, self.bus, phone=self.phone)
        self.vk.emit_due()

    def pump(self, t_s, phone_expected):
        """Deliver what the virtual K11 sent (UDP needs a moment on loopback)."""
        deadline = time.monotonic() + 2.0
        self.bridge.poll(now_s=t_s)
        while self.bridge.counters['phone_datagrams_decoded'] < phone_expected and \
                time.monotonic() < deadline:
            self.bridge.poll(timeout_s=0.001, now_s=t_s)

    def close(self):
        self.bridge.close()
        self.bus.shutdown()
        if self.phone:
            self.phone.close()


@pytest.fixture
def rig():
    r = Rig()
    yield r
    r.close()


def _assert_reading_matches(got, want, context=''):
    for name, step in RES.items():
        g, w = np.atleast_1d(getattr(got, name)), np.atleast_1d(getattr(want, name))
        assert np.all(np.abs(g - w) <= step / 2 + 1e-9), (context, name, g, w)
    for name in ('gps_latitude_deg', 'gps_longitude_deg'):
        assert getattr(got, name) == getattr(want, name), (context, name)   # float64 on UDP
    for name in ('gps_altitude_m', 'gyro_rad_s', 'accel_m_s2', 'mag_ut'):   # float32 on UDP
        np.testing.assert_allclose(getattr(got, name), getattr(want, name), rtol=2e-7, atol=1e-12,
                                   err_msg=f'{context} {name}')


def test_every_sensor_field_crosses_the_bus_within_dbc_resolution(rig):
    """Virtual K11 -> bus -> bridge equals the Simulator's sensors() for the same state."""
    twin = _sim(seed=3)                 # same seed, same calls: the same noise stream
    twin.sensors()                      # the virtual K11 read its t=0 sample in Rig()
    dt = 0.05
    for k in range(1, 101):
        t = k * dt
        if k >= 10:
            rig.bridge.command_wheels([2.5, 2.5, 2.5, 2.5], t)
        rig.bridge.tick(t)
        rig.vk.poll_commands()          # what vk.step will act on
        cmd = rig.vk.effective_command_rad_s()
        rig.vk.step(dt)
        twin.step(cmd, dt)
        want = twin.sensors()
        rig.pump(t, phone_expected=k + 1)
        got = rig.bridge.sample(t)
        _assert_reading_matches(got, rig.vk.last_reading, f'step {k} (vk)')
        _assert_reading_matches(got, want, f'step {k} (twin)')
    assert got.wheel_speed_rad_s.min() > 2.0          # the rover did drive
    c = rig.bridge.counters
    assert c['frames_dropped'] == 0 and c['frames_lost_by_counter'] == 0
    assert c['phone_lost_by_sequence'] == 0 and rig.bridge.stale_sources(t) == []


def test_wheel_command_moves_the_rover_as_a_direct_step():
    rig = Rig(phone=False, max_accel_rad_s2=4.0)
    try:
        twin = _sim(seed=3)
        dt = 0.05
        plan = [(0.0, [2.5] * 4), (3.0, [1.5, 2.5, 1.5, 2.5]), (6.0, [-1.0] * 4)]
        for k in range(1, 181):
            t = k * dt
            for start, cmd in plan:
                if abs(t - start - dt) < 1e-9 or t > start + dt:
                    current = cmd
            rig.bridge.command_wheels(current, t)
            sent = rig.bridge.last_setpoints_rad_s     # the acceleration-limited set-point
            rig.vk.step(dt)
            twin.step(sent, dt)
        a, b = rig.sim.truth(), twin.truth()
        np.testing.assert_allclose(rig.vk.setpoints_rad_s, [-1.0] * 4, atol=1e-3)
        # Set-points travel with 1 mrad/s resolution: the paths agree to well under a mm.
        assert abs(a.x_m - b.x_m) < 1e-3 and abs(a.y_m - b.y_m) < 1e-3
        assert abs(a.theta_rad - b.theta_rad) < 1e-4
        np.testing.assert_allclose(a.wheel_speed_rad_s, b.wheel_speed_rad_s, atol=2e-3)
        assert a.x_m > 1.0 and abs(a.theta_rad) > 0.05    # it drove, turned and backed up
        assert rig.vk.counters['commands'] == 4 * 180
    finally:
        rig.close()


def test_controller_timeout_disable_and_rheostat(rig):
    rig.bridge.config.allow_fault_injection = True
    dt = 0.05
    t = 0.0
    for _ in range(20):
        t += dt
        rig.bridge.command_wheels([2.0] * 4, t)
        rig.vk.step(dt)
    assert rig.sim.truth().wheel_speed_rad_s.min() > 1.5
    # Disable BL: the simulator's wheel is unpowered (the fault shows in its truth).
    rig.bridge.inject_fault(FaultInjection.checked('motor_controller_disabled:BL'), t)
    rig.bridge.inject_fault(FaultInjection.checked('parasitic_resistance', 50.0), t)
    for _ in range(10):
        t += dt
        rig.bridge.command_wheels([2.0] * 4, t)
        rig.vk.step(dt)
    active = [f[0] for f in rig.sim.truth().active_faults]
    assert 'motor_controller_disabled:BL' in active and 'parasitic_resistance' in active
    truth = rig.sim.truth()
    assert truth.parasitic_current_a == pytest.approx(truth.bus_voltage_v / 50.0, rel=0.02)
    rig.pump(t, 0)
    assert rig.bridge.controller_status['BL']['Mode'] == 0
    assert rig.bridge.rheostat_status['Connected'] == 1
    assert rig.bridge.rheostat_status['ResistanceActual'] == pytest.approx(50.0)
    assert rig.bridge.clear_faults('', t) == 2
    rig.vk.step(dt)
    assert rig.sim.truth().active_faults == []
    # The commander goes silent: after 0.5 s the controllers hold 0 and flag it.
    for _ in range(14):
        t += dt
        rig.vk.step(dt)
    rig.pump(t, 0)
    assert all(int(s['Flags']) & FLAG_COMMAND_TIMEOUT
               for s in rig.bridge.controller_status.values())
    np.testing.assert_array_equal(rig.vk.effective_command_rad_s(), np.zeros(4))


def test_sixty_seconds_at_nominal_rates_nothing_lost():
    rig = Rig(phone=True)
    try:
        dt = 0.01
        steps = 6000
        t = 0.0
        for k in range(1, steps + 1):
            t = k * dt
            if k % 5 == 0:
                rig.bridge.command_wheels([2.5] * 4, t)
            rig.vk.step(dt)
            if k % 5 == 0:
                rig.bridge.poll(now_s=t)
        rig.pump(t, rig.vk.counters['phone_tx'])
        expected = 0
        for name in PROTO.sensor_frame_names():
            cycles = int(round(60.0 / PROTO.cycle_time_s(name))) + 1    # t = 0 included
            expected += cycles * PROTO.frames_per_cycle(name)
        c = rig.bridge.counters
        print(f'60 s: {expected} CAN frames expected, {c["frames_decoded"]} decoded, '
              f'{c["phone_datagrams_decoded"]} phone datagrams')
        assert rig.vk.counters['frames_tx'] == expected
        assert c['frames_decoded'] == expected
        assert c['frames_lost_by_counter'] == 0 and c['frames_dropped'] == 0
        assert c['phone_datagrams_decoded'] == rig.vk.counters['phone_tx'] == 1201
        assert c['phone_lost_by_sequence'] == 0
        assert rig.vk.counters['commands'] == 4 * (steps // 5)
        assert rig.sim.truth().x_m > 25.0
    finally:
        rig.close()
