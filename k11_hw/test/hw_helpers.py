"""Shared helpers of the k11_hw tests (ROS-free)."""
from __future__ import annotations

import itertools
import shutil
import subprocess
from typing import List, Optional

import can
import numpy as np

from k11_core.types import SensorReading

_channels = itertools.count()


def unique_channel(prefix: str = 'k11test') -> str:
    """A python-can 'virtual' channel name no other test uses."""
    return f'{prefix}_{next(_channels)}'


def random_reading(rng: np.random.Generator) -> SensorReading:
    """A plausible, seeded SensorReading (inside every DBC range)."""
    return SensorReading(
        stamp_s=0.0,
        gps_latitude_deg=float(rng.uniform(-60, 60)),
        gps_longitude_deg=float(rng.uniform(-170, 170)),
        gps_altitude_m=float(rng.uniform(0, 3000)),
        gyro_rad_s=rng.normal(0, 0.3, 3),
        accel_m_s2=np.array([rng.normal(0, 0.5), rng.normal(0, 0.5), 9.81 + rng.normal(0, 0.1)]),
        mag_ut=rng.normal(0, 30, 3),
        motor_temperature_degc=rng.uniform(10, 90, 4),
        cell_temperature_degc=rng.uniform(5, 45, 24),
        cell_voltage_v=rng.uniform(3.0, 4.2, 24),
        encoder_counts=np.round(rng.uniform(-1e6, 1e8, 4)),
        wheel_speed_rad_s=rng.uniform(-4, 4, 4),
        bus_current_a=float(rng.uniform(-2, 25)),
        motor_current_a=rng.uniform(-3, 8, 4),
    )


class FlakyBus(can.BusABC):
    """A test bus: wraps a virtual bus and fails on demand (send/recv raise, bus-off)."""

    def __init__(self, channel: str, fail_open: bool = False, **kwargs) -> None:
        if fail_open:
            raise can.CanInitializationError(f'no such device: {channel}')
        self.inner = can.Bus(interface='virtual', channel=channel)
        self.fail_send = False
        self.fail_recv = False
        self.injected: List[can.Message] = []
        self.sent: List[can.Message] = []
        super().__init__(channel=channel)

    def send(self, msg: can.Message, timeout: Optional[float] = None) -> None:
        if self.fail_send:
            raise can.CanOperationError('Transmit buffer full (ENOBUFS)')
        self.sent.append(msg)
        self.inner.send(msg, timeout)

    def _recv_internal(self, timeout):
        if self.fail_recv:
            raise can.CanOperationError('Network is down (ENETDOWN)')
        if self.injected:
            return self.injected.pop(0), False
        return self.inner.recv(timeout), False

    def shutdown(self) -> None:
        self.inner.shutdown()
        super().shutdown()


# A private network namespace with multicast on loopback: python-can's
# udp_multicast then crosses processes without sending a packet off the machine.
NETNS_SETUP = ('ip link set lo up && ip link set lo multicast on && '
               'ip route add 224.0.0.0/4 dev lo')


def require_private_netns() -> None:
    """Fail (naming what is missing) unless unshare -n, ip and msgpack are usable."""
    assert shutil.which('unshare'), 'unshare (util-linux) is not installed: cannot isolate ' \
        'udp_multicast in a private network namespace'
    assert shutil.which('ip'), 'ip (iproute2) is not installed: cannot bring loopback up'
    probe = subprocess.run(['unshare', '-n', 'sh', '-c', NETNS_SETUP], capture_output=True,
                           text=True, timeout=20)
    assert probe.returncode == 0, f'unshare -n / loopback set-up failed here: {probe.stderr}'
    try:
        import msgpack  # noqa: F401  (python-can's udp_multicast needs it)
    except ImportError as exc:
        raise AssertionError('python-can udp_multicast needs msgpack (pip install msgpack)') \
            from exc
