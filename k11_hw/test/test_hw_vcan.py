"""Virtual K11 <-> bridge over real SocketCAN (vcan). Runs only where the kernel has CAN.

On a machine without CAN support (like the project's CI kind) it skips and says why.
"""
import subprocess

import can
import numpy as np
import pytest

from k11_core.rover import RoverParameters, Simulator
from k11_hw.bridge import BridgeConfig, BridgeCore
from k11_hw.virtual_k11 import VirtualK11

VCAN = 'vcan_k11'


@pytest.fixture
def vcan():
    try:
        probe = can.Bus(interface='socketcan', channel=VCAN)
        probe.shutdown()
        created = False
    except Exception:
        made = subprocess.run(['ip', 'link', 'add', 'dev', VCAN, 'type', 'vcan'],
                              capture_output=True, text=True)
        up = subprocess.run(['ip', 'link', 'set', 'up', VCAN], capture_output=True, text=True)
        if made.returncode or up.returncode:
            pytest.skip(f'no SocketCAN vcan here (kernel without CAN): '
                        f'{(made.stderr or up.stderr).strip()}')
        created = True
    yield VCAN
    if created:
        subprocess.run(['ip', 'link', 'delete', VCAN], capture_output=True)


def test_round_trip_over_vcan(vcan):
    core = BridgeCore(BridgeConfig(interface='socketcan', channel=vcan, phone_enabled=False,
                                   max_accel_rad_s2=100.0))
    core.open()
    bus = can.Bus(interface='socketcan', channel=vcan)
    sim = Simulator(RoverParameters.default(), seed=2, initial_soc=0.57)
    vk = VirtualK11(sim, bus)
    try:
        for k in range(1, 41):
            core.command_wheels([2.0] * 4, 0.05 * k)
            vk.step(0.05)
            core.poll(timeout_s=0.01, now_s=0.05 * k)
        got = core.sample(2.0)
        np.testing.assert_allclose(got.cell_voltage_v, vk.last_reading.cell_voltage_v,
                                   atol=5e-5)
        assert got.wheel_speed_rad_s.min() > 1.5
        assert core.counters['frames_dropped'] == 0
    finally:
        core.close()
        bus.shutdown()
