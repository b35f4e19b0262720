"""The phone's UDP datagram (paper 3.2): GPS, gyroscope, accelerometer, magnetometer.

ROS-free. Format (network byte order, 80 bytes, documented in PHONE_UDP.md):

    offset size type     field
    0      4    char[4]  magic b'K11P'
    4      1    uint8    version (1)
    5      1    uint8    flags: bit0 GPS valid, bit1 IMU valid, bit2 magnetometer valid
    6      2    uint16   reserved (0)
    8      4    uint32   sequence number (wraps at 2**32)
    12     8    float64  phone_time_s, phone clock, s
    20     8    float64  gps_latitude_deg, deg north
    28     8    float64  gps_longitude_deg, deg east
    36     4    float32  gps_altitude_m, m
    40     12   float32  gyro_rad_s x, y, z, rad/s
    52     12   float32  accel_m_s2 x, y, z, m/s^2
    64     12   float32  mag_ut x, y, z, uT
    76     4    uint32   CRC-32 (zlib.crc32) of bytes 0..75

A field without a reading is NaN (and its valid flag is clear).
"""
from __future__ import annotations

import ipaddress
import math
import socket
import struct
import zlib
from dataclasses import dataclass, field
from typing import List, Tuple

import numpy as np

MAGIC = b'K11P'
VERSION = 1
FLAG_GPS = 0x01
FLAG_IMU = 0x02
FLAG_MAG = 0x04
_BODY = struct.Struct('!4sBBHIdddf3f3f3f')
_CRC = struct.Struct('!I')
DATAGRAM_SIZE = _BODY.size + _CRC.size
DEFAULT_PORT = 47011


class PhoneDatagramError(ValueError):
    """A datagram that is not a valid phone sample; ``kind`` names the counter."""

    def __init__(self, kind: str, reason: str) -> None:
        super().__init__(reason)
        self.kind = kind


@dataclass
class PhoneSample:
    sequence: int = 0
    phone_time_s: float = math.nan
    gps_latitude_deg: float = math.nan
    gps_longitude_deg: float = math.nan
    gps_altitude_m: float = math.nan
    gyro_rad_s: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    accel_m_s2: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))
    mag_ut: np.ndarray = field(default_factory=lambda: np.full(3, np.nan))


def pack_phone_datagram(sample: PhoneSample) -> bytes:
    """Encode one sample (the input is not modified)."""
    gyro = np.asarray(sample.gyro_rad_s, dtype=float).reshape(3)
    accel = np.asarray(sample.accel_m_s2, dtype=float).reshape(3)
    mag = np.asarray(sample.mag_ut, dtype=float).reshape(3)
    flags = 0
    if math.isfinite(sample.gps_latitude_deg) and math.isfinite(sample.gps_longitude_deg):
        flags |= FLAG_GPS
    if np.all(np.isfinite(gyro)) and np.all(np.isfinite(accel)):
        flags |= FLAG_IMU
    if np.all(np.isfinite(mag)):
        flags |= FLAG_MAG
    body = _BODY.pack(MAGIC, VERSION, flags, 0, int(sample.sequence) & 0xFFFFFFFF,
                      float(sample.phone_time_s), float(sample.gps_latitude_deg),
                      float(sample.gps_longitude_deg), float(sample.gps_altitude_m),
                      *gyro.tolist(), *accel.tolist(), *mag.tolist())
    return body + _CRC.pack(zlib.crc32(body) & 0xFFFFFFFF)


def unpack_phone_datagram(data: bytes) -> PhoneSample:
    """Decode and validate; raises PhoneDatagramError(kind, reason)."""
    if len(data) != DATAGRAM_SIZE:
        raise PhoneDatagramError('wrong_length', f'phone datagram of {len(data)} bytes, '
                                 f'expected {DATAGRAM_SIZE}')
    body, (crc,) = data[:_BODY.size], _CRC.unpack(data[_BODY.size:])
    fields = _BODY.unpack(body)
    if fields[0] != MAGIC:
        raise PhoneDatagramError('bad_magic',
                                 f'phone datagram magic {fields[0]!r}, expected {MAGIC!r}')
    if fields[1] != VERSION:
        raise PhoneDatagramError('bad_version', f'phone datagram version {fields[1]}, '
                                 f'expected {VERSION}')
    if zlib.crc32(body) & 0xFFFFFFFF != crc:
        raise PhoneDatagramError('bad_crc', 'phone datagram CRC mismatch')
    flags = fields[2]
    lat, lon, alt = fields[6], fields[7], fields[8]
    gyro, accel, mag = (np.array(fields[9:12]), np.array(fields[12:15]), np.array(fields[15:18]))
    if not flags & FLAG_GPS:
        lat = lon = alt = math.nan
    if not flags & FLAG_IMU:
        gyro, accel = np.full(3, np.nan), np.full(3, np.nan)
    if not flags & FLAG_MAG:
        mag = np.full(3, np.nan)
    # Plausibility: NaN is "no reading"; anything else must be physically possible.
    checks = ((lat, 90.0, 'gps_latitude_deg'), (lon, 180.0, 'gps_longitude_deg'),
              (alt, 1.0e5, 'gps_altitude_m'))
    for value, limit, name in checks:
        if not math.isnan(value) and not abs(value) <= limit:
            raise PhoneDatagramError('out_of_range', f'{name} = {value} outside +-{limit}')
    for values, limit, name in ((gyro, 100.0, 'gyro_rad_s'), (accel, 1000.0, 'accel_m_s2'),
                                (mag, 1.0e4, 'mag_ut')):
        finite = values[~np.isnan(values)]
        if not np.all(np.abs(finite) <= limit):
            raise PhoneDatagramError('out_of_range',
                                     f'{name} = {values.tolist()} outside +-{limit}')
    return PhoneSample(fields[4], fields[5], lat, lon, alt, gyro, accel, mag)


def _require_loopback(host: str, allow_non_loopback: bool) -> None:
    if allow_non_loopback:
        return
    try:
        is_loop = ipaddress.ip_address(host).is_loopback
    except ValueError:
        is_loop = host == 'localhost'
    if not is_loop:
        raise ValueError(f'phone UDP address {host} is not loopback; set allow_non_loopback '
                         'to use a real network')


class PhoneReceiver:
    """Non-blocking UDP receiver of phone datagrams, bound to (host, port); port 0 = any."""

    def __init__(self, host: str = '127.0.0.1', port: int = DEFAULT_PORT,
                 allow_non_loopback: bool = False) -> None:
        _require_loopback(host, allow_non_loopback)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.sock.bind((host, int(port)))
        except OSError as exc:
            self.sock.close()
            raise OSError(f'cannot bind phone UDP socket to {host}:{port}: {exc}') from exc
        self.sock.setblocking(False)

    @property
    def address(self) -> Tuple[str, int]:
        return self.sock.getsockname()

    def receive_all(self, max_datagrams: int = 1000) -> List[bytes]:
        out: List[bytes] = []
        while len(out) < max_datagrams:
            try:
                data, _ = self.sock.recvfrom(2048)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            out.append(data)
        return out

    def wait(self, timeout_s: float) -> bool:
        import select
        r, _, _ = select.select([self.sock], [], [], max(0.0, timeout_s))
        return bool(r)

    def close(self) -> None:
        self.sock.close()


class PhoneSender:
    """Sends phone datagrams to (host, port), loopback only unless allowed."""

    def __init__(self, host: str = '127.0.0.1', port: int = DEFAULT_PORT,
                 allow_non_loopback: bool = False) -> None:
        _require_loopback(host, allow_non_loopback)
        self.target = (host, int(port))
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sequence = 0

    def send(self, sample: PhoneSample) -> None:
        self.sock.sendto(pack_phone_datagram(sample), self.target)

    def close(self) -> None:
        self.sock.close()
