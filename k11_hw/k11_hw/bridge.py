"""The K11 hardware bridge core (paper 3.1-3.3), ROS-free, over python-can.

Receives the BMS, DAQ and motor-controller frames (K11 DBC) and the phone's UDP
datagrams, merges them into :class:`k11_core.types.SensorReading` with each
field's freshness tracked, turns wheel commands into motor-controller set-point
frames behind the safety layer shared with the simulator node
(:mod:`k11_core.command_safety`: watchdog, speed and acceleration limits, NaN
refusal), injects software faults when allowed (paper 3.3.3, 3.3.4, 3.3.6) and
survives bad input and bus failures (counted, logged, recovered).

Time: ``now_s`` arguments are seconds of the bridge clock (``clock``, default
``time.monotonic``); it is used for freshness, the watchdog and the limits.
Fault onsets are in ``fault_time_s`` (the caller's simulation/ROS time, default
``now_s``), like the simulator's ``onset_time_s``.
"""
from __future__ import annotations

import dataclasses
import logging
import math
import os
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Tuple

import can
import numpy as np

from k11_core.command_safety import CommandDecision, CommandSafety, SafetyLimits
from k11_core.faults import (FAULT_MODES, CELLS_PER_STRING, FaultInjection, FaultKind, WHEELS)
from k11_core.sensor_faults import SensorFaultInjector
from k11_core.types import ARRAY_FIELDS, SCALAR_FIELDS, SensorReading

from .phone import PhoneDatagramError, PhoneReceiver, unpack_phone_datagram
from .protocol import (MODE_DISABLE, MODE_ENABLE, SOURCES, FrameError, K11Protocol)

LOG = logging.getLogger('k11_hw.bridge')

# diagnostic_msgs/DiagnosticStatus levels
OK, WARN, ERROR, STALE = 0, 1, 2, 3

# SocketCAN error-frame classes (linux/can/error.h), carried in the error frame's id.
CAN_ERR_TX_TIMEOUT = 0x001
CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100

_FIELD_SOURCE: Dict[str, str] = {
    'gps_latitude_deg': 'phone', 'gps_longitude_deg': 'phone', 'gps_altitude_m': 'phone',
    'gyro_rad_s': 'phone', 'accel_m_s2': 'phone', 'mag_ut': 'phone',
    'motor_temperature_degc': 'daq', 'bus_current_a': 'daq', 'motor_current_a': 'daq',
    'cell_temperature_degc': 'bms', 'cell_voltage_v': 'bms',
    'encoder_counts': 'mc', 'wheel_speed_rad_s': 'mc',
}

CONTROLLER_FAULT_MODES = ('motor_controller_disabled', 'motor_controller_zero_command')
RHEOSTAT_FAULT_MODES = ('parasitic_resistance', 'parasitic_load')
RHEOSTAT_MAX_OHM = 100.0


class BridgeOpenError(RuntimeError):
    """The CAN bus (or the phone socket) could not be opened; the message says why."""


class FaultInjectionRefused(ValueError):
    """A fault the bridge will not inject (disabled, unknown, not software-injectable)."""


@dataclass
class BridgeConfig:
    """Bridge settings (all SI). See config/bridge.yaml for the documented defaults."""

    interface: str = 'socketcan'
    channel: str = 'can0'
    bitrate: int = 500000
    bus_kwargs: Dict[str, object] = field(default_factory=dict)
    dbc_path: str = ''
    sample_rate_hz: float = 20.0
    command_rate_hz: float = 20.0
    bms_timeout_s: float = 0.25
    daq_timeout_s: float = 0.25
    mc_timeout_s: float = 0.25
    phone_timeout_s: float = 0.5
    phone_enabled: bool = True
    phone_host: str = '127.0.0.1'
    phone_port: int = 47011
    phone_allow_non_loopback: bool = False
    allow_fault_injection: bool = False
    max_speed_rad_s: float = 8.0
    max_accel_rad_s2: float = 4.0
    watchdog_timeout_s: float = 0.5
    reconnect_initial_s: float = 0.1
    reconnect_max_s: float = 5.0
    reconnect_reset_after_s: float = 10.0
    tx_failures_for_bus_off: int = 3
    shed_frames_older_than_s: float = 0.5
    record_path: str = ''

    @classmethod
    def from_dict(cls, values: Dict[str, object]) -> 'BridgeConfig':
        """Build from a mapping (yaml / node parameters); unknown keys are an error."""
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - set(known))
        if unknown:
            raise KeyError(f'unknown bridge settings: {unknown}; known: {sorted(known)}')
        out = cls()
        for key, value in values.items():
            default = getattr(out, key)
            if isinstance(default, bool):
                ok = isinstance(value, bool)
            elif isinstance(default, int):
                ok = isinstance(value, int) and not isinstance(value, bool)
            elif isinstance(default, float):
                ok = isinstance(value, (int, float)) and not isinstance(value, bool)
                value = float(value) if ok else value
            elif isinstance(default, str):
                ok = isinstance(value, str)
            else:
                ok = isinstance(value, type(default))
            if not ok:
                raise ValueError(f'bridge setting {key} = {value!r}: expected '
                                 f'{type(default).__name__}')
            setattr(out, key, value)
        out.validate()
        return out

    def validate(self) -> None:
        for name in ('sample_rate_hz', 'command_rate_hz', 'bms_timeout_s', 'daq_timeout_s',
                     'mc_timeout_s', 'phone_timeout_s', 'reconnect_initial_s', 'reconnect_max_s',
                     'reconnect_reset_after_s', 'max_speed_rad_s', 'max_accel_rad_s2',
                     'watchdog_timeout_s'):
            value = getattr(self, name)
            if not value > 0.0:
                raise ValueError(f'bridge setting {name} must be > 0, got {value}')
        if self.reconnect_max_s < self.reconnect_initial_s:
            raise ValueError(f'bridge setting reconnect_max_s ({self.reconnect_max_s}) must be '
                             f'>= reconnect_initial_s ({self.reconnect_initial_s})')
        if not math.isfinite(self.reconnect_reset_after_s):
            raise ValueError('bridge setting reconnect_reset_after_s must be finite, got '
                             f'{self.reconnect_reset_after_s}')
        if self.shed_frames_older_than_s < 0.0:
            raise ValueError('shed_frames_older_than_s must be >= 0 (0 = never shed)')

    def limits(self) -> SafetyLimits:
        return SafetyLimits(self.max_speed_rad_s, self.max_accel_rad_s2, self.watchdog_timeout_s)

    def timeout_of(self, source: str) -> float:
        if source.startswith('mc_'):
            return self.mc_timeout_s
        return {'bms': self.bms_timeout_s, 'daq': self.daq_timeout_s,
                'phone': self.phone_timeout_s}[source]


@dataclass
class HealthStatus:
    """One diagnostic entry (maps 1:1 onto diagnostic_msgs/DiagnosticStatus)."""

    name: str
    level: int
    message: str
    values: Dict[str, str] = field(default_factory=dict)


def only_loopback_here() -> bool:
    """True inside a network namespace whose only interface is loopback (unshare -n)."""
    import socket
    try:   # if_nameindex asks the kernel about this namespace (sysfs may show the host's)
        return {name for _, name in socket.if_nameindex()} <= {'lo'}
    except OSError:
        return False


def check_multicast_allowed(interface: str) -> None:
    """python-can's udp_multicast sends real multicast: only where nothing but loopback
    exists, unless K11_ALLOW_HOST_MULTICAST=1 says the network is meant for it."""
    if interface == 'udp_multicast' and not only_loopback_here() and \
            os.environ.get('K11_ALLOW_HOST_MULTICAST') != '1':
        raise can.CanInitializationError(
            'udp_multicast refused: this network namespace has interfaces besides loopback '
            '(run inside `unshare -n` with lo up, or set K11_ALLOW_HOST_MULTICAST=1)')


def default_bus_factory(config: BridgeConfig) -> can.BusABC:
    check_multicast_allowed(config.interface)
    kwargs = dict(config.bus_kwargs)
    if config.interface in ('socketcan', 'pcan', 'kvaser', 'vector', 'ixxat', 'slcan', 'gs_usb'):
        kwargs.setdefault('bitrate', config.bitrate)
    return can.Bus(interface=config.interface, channel=config.channel, **kwargs)


class _RateLimitedLog:
    """Logs the first few events of a kind, then every n-th (so floods stay readable)."""

    def __init__(self, first: int = 5, every: int = 1000) -> None:
        self.first, self.every = first, every
        self.seen: Counter = Counter()

    def __call__(self, kind: str, text: str) -> None:
        self.seen[kind] += 1
        n = self.seen[kind]
        if n <= self.first or n % self.every == 0:
            LOG.warning('%s (%s #%d)', text, kind, n)


class _ThrottledLog:
    """At most one line per kind every ``period_s`` (on the caller's clock); the next
    line logged says how many were suppressed since the previous one."""

    def __init__(self, period_s: float) -> None:
        self.period_s = period_s
        self._last_s: Dict[str, float] = {}
        self.suppressed: Counter = Counter()

    def __call__(self, kind: str, level: int, now_s: float, text: str, *args) -> bool:
        last = self._last_s.get(kind)
        if last is not None and 0.0 <= now_s - last < self.period_s:
            self.suppressed[kind] += 1
            return False
        n = self.suppressed.pop(kind, 0)
        if n:
            text += ' (%d similar line(s) suppressed in the last %.1f s)'
            args = args + (n, now_s - last)
        LOG.log(level, text, *args, stacklevel=2)   # the caller's line, not this one
        self._last_s[kind] = now_s
        return True


class BridgeCore:
    """The bridge, minus ROS. See the module docstring; thread-safe."""

    #: bus failure / reopen log lines: at most one of each kind per this many seconds
    BUS_LOG_PERIOD_S = 10.0

    def __init__(self, config: Optional[BridgeConfig] = None,
                 bus_factory: Optional[Callable[[BridgeConfig], can.BusABC]] = None,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.config = config or BridgeConfig()
        self.config.validate()
        self.protocol = K11Protocol(self.config.dbc_path or None)
        self.clock = clock
        self._bus_factory = bus_factory or default_bus_factory
        self._lock = threading.RLock()
        self._bus: Optional[can.BusABC] = None
        self._bus_state = 'closed'          # closed | open | recovering
        self._bus_failure_reason = ''
        self._backoff_s = self.config.reconnect_initial_s   # the wait of the next failure
        self._next_reopen_s = 0.0
        # When the bus came back after a failure (None: back-off at its initial value).
        # The back-off resets only once the bus has stayed healthy reconnect_reset_after_s.
        self._reopened_at_s: Optional[float] = None
        self._bus_log = _ThrottledLog(self.BUS_LOG_PERIOD_S)
        self._consecutive_tx_failures = 0
        self._phone: Optional[PhoneReceiver] = None
        self._recorder: Optional[can.Listener] = None
        self._record_lock = threading.Lock()   # rx thread and senders share one file
        self._thread: Optional[threading.Thread] = None
        self._stop = threading.Event()
        self.counters: Counter = Counter()
        self._log = _RateLimitedLog()
        # Latest value and its arrival time per SensorReading field (scalars as arrays of 1).
        self._values: Dict[str, np.ndarray] = {}
        self._stamps: Dict[str, np.ndarray] = {}
        self._timeouts: Dict[str, np.ndarray] = {}
        self._element_source: Dict[str, List[str]] = {}
        for name in list(SCALAR_FIELDS) + list(ARRAY_FIELDS):
            n = ARRAY_FIELDS.get(name, 1)
            self._values[name] = np.full(n, np.nan)
            self._stamps[name] = np.full(n, -np.inf)
            src = _FIELD_SOURCE[name]
            sources = [f'mc_{w}' for w in WHEELS] if src == 'mc' else [src] * n
            self._element_source[name] = sources
            self._timeouts[name] = np.array([self.config.timeout_of(s) for s in sources])
        self._source_last_s: Dict[str, float] = {s: -math.inf for s in SOURCES}
        self._source_frames: Counter = Counter()
        self._frame_counters: Dict[int, int] = {}
        self._phone_sequence: Optional[int] = None
        self.controller_status: Dict[str, Dict[str, float]] = {w: {} for w in WHEELS}
        self.rheostat_status: Dict[str, float] = {}
        # Commands
        self.safety = CommandSafety(self.config.limits())
        self._tx_counter = 0
        self._last_command_tx_s = -math.inf
        self._last_rheostat_tx_s = -math.inf
        self._last_setpoints = np.zeros(len(WHEELS))
        self._last_modes = [MODE_ENABLE] * len(WHEELS)
        self._force_command_tx = False
        self._fault_clock_offset_s = 0.0
        # Faults
        self._sensor_faults = SensorFaultInjector()
        self._component_faults: Dict[int, FaultInjection] = {}
        self._sensor_fault_ids: Dict[int, FaultInjection] = {}
        self._next_injection_id = 1
        self._rheostat_resistance_ohm: Optional[float] = None  # None = open circuit
        self._parasitic_fixed_ohm: Dict[int, float] = {}

    # ================================================================ bus lifecycle
    def open(self) -> None:
        """Open the CAN bus (and phone socket); raises BridgeOpenError naming the reason."""
        with self._lock:
            try:
                self._bus = self._bus_factory(self.config)
            except Exception as exc:
                self._bus_state = 'closed'
                raise BridgeOpenError(
                    f"cannot open CAN interface '{self.config.interface}' channel "
                    f"'{self.config.channel}': {type(exc).__name__}: {exc}") from exc
            self._bus_state = 'open'
            if self.config.phone_enabled and self._phone is None:
                try:
                    self._phone = PhoneReceiver(self.config.phone_host, self.config.phone_port,
                                                self.config.phone_allow_non_loopback)
                except (OSError, ValueError) as exc:
                    self._shutdown_bus()
                    self._bus_state = 'closed'
                    raise BridgeOpenError(f'phone UDP: {exc}') from exc
            if self.config.record_path and self._recorder is None:
                try:
                    self._recorder = can.Logger(self.config.record_path)
                except Exception as exc:
                    self._shutdown_bus()
                    self._bus_state = 'closed'
                    if self._phone is not None:
                        self._phone.close()
                        self._phone = None
                    raise BridgeOpenError(f'cannot record to {self.config.record_path}: {exc}') \
                        from exc

    @property
    def phone_address(self) -> Optional[Tuple[str, int]]:
        return self._phone.address if self._phone else None

    @property
    def bus_state(self) -> str:
        return self._bus_state

    def _shutdown_bus(self) -> None:
        bus, self._bus = self._bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as exc:  # a broken bus may fail to close; we drop it anyway
                LOG.warning('CAN bus shutdown failed: %s', exc)

    def close(self) -> None:
        self.stop()
        with self._lock:
            self._shutdown_bus()
            self._bus_state = 'closed'
            if self._phone is not None:
                self._phone.close()
                self._phone = None
            if self._recorder is not None:
                with self._record_lock:
                    self._recorder.stop()
                    self._recorder = None

    @property
    def reconnect_backoff_s(self) -> float:
        """The back-off the next bus failure (or failed reopen attempt) will wait, s."""
        return self._backoff_s

    def _maybe_reset_backoff(self, now_s: float) -> None:
        """Back to reconnect_initial_s once the bus has stayed open, without a failure,
        for reconnect_reset_after_s since it came back."""
        if self._bus_state == 'open' and self._reopened_at_s is not None and \
                now_s - self._reopened_at_s >= self.config.reconnect_reset_after_s:
            self._reopened_at_s = None
            self._backoff_s = self.config.reconnect_initial_s
            self.counters['backoff_resets'] += 1

    def _bus_failed(self, reason: str, now_s: float) -> None:
        """Bus-off or a dead interface: close, back off, reopen later from tick().

        The back-off doubles with every failure (and failed reopen) up to
        reconnect_max_s; a bus that fails again within reconnect_reset_after_s
        of coming back keeps the grown back-off, so a bus that goes bus-off
        right after each reopen is not hammered every reconnect_initial_s.
        """
        with self._lock:
            if self._bus_state == 'recovering':
                return
            self._maybe_reset_backoff(now_s)
            self.counters['bus_failures'] += 1
            self._bus_failure_reason = reason
            self._bus_log('bus_failure', logging.ERROR, now_s,
                          'CAN bus failure: %s; reopening in %.2f s (failure #%d)', reason,
                          self._backoff_s, self.counters['bus_failures'])
            self._shutdown_bus()
            self._bus_state = 'recovering'
            self._reopened_at_s = None
            self._next_reopen_s = now_s + self._backoff_s
            self._backoff_s = min(2.0 * self._backoff_s, self.config.reconnect_max_s)

    def _try_reopen(self, now_s: float) -> None:
        with self._lock:
            if self._bus_state != 'recovering' or now_s < self._next_reopen_s:
                return
            self.counters['reopen_attempts'] += 1
            try:
                self._bus = self._bus_factory(self.config)
            except Exception as exc:
                self._bus_failure_reason = f'reopen failed: {exc}'
                self._next_reopen_s = now_s + self._backoff_s
                self._bus_log('reopen_failed', logging.WARNING, now_s,
                              'CAN reopen failed (%s); next try in %.2f s', exc, self._backoff_s)
                self._backoff_s = min(2.0 * self._backoff_s, self.config.reconnect_max_s)
                return
            self._bus_state = 'open'
            self._consecutive_tx_failures = 0
            # The back-off is kept: it resets only after reconnect_reset_after_s healthy.
            self._reopened_at_s = now_s
            self.counters['reopens'] += 1
            self._bus_log('reopened', logging.INFO, now_s,
                          'CAN bus reopened after: %s (next failure waits %.2f s unless the '
                          'bus stays healthy for %.1f s)', self._bus_failure_reason,
                          self._backoff_s, self.config.reconnect_reset_after_s)

    # ================================================================ receiving
    def handle_frame(self, msg: can.Message, now_s: Optional[float] = None) -> bool:
        """Process one received frame; True if it updated the sensor state.

        Bad frames are counted under ``malformed_<kind>``, logged (rate limited)
        and dropped; error frames are counted and bus-off starts recovery.
        """
        now_s = self.clock() if now_s is None else now_s
        self.counters['frames_rx'] += 1
        if self._recorder is not None:
            try:
                with self._record_lock:
                    self._recorder(msg)
            except Exception as exc:
                self._log('record_error', f'recording failed: {exc}')
        if msg.is_error_frame:
            self._handle_error_frame(msg, now_s)
            return False
        try:
            decoded = self.protocol.decode(msg)
        except FrameError as exc:
            self.counters[f'malformed_{exc.kind}'] += 1
            self.counters['frames_dropped'] += 1
            self._log(exc.kind, f'dropped CAN frame: {exc}')
            return False
        except Exception as exc:  # anything unforeseen is still only a dropped frame
            self.counters['malformed_other'] += 1
            self.counters['frames_dropped'] += 1
            self._log('other', f'dropped CAN frame: {type(exc).__name__}: {exc}')
            return False
        if self.protocol.direction_of(msg.arbitration_id) == 'tx':
            # Our own command frames (echo on multicast buses, or another commander).
            self.counters['command_frames_seen'] += 1
            return False
        with self._lock:
            self._check_counter(msg.arbitration_id, decoded.extra.get('Counter'))
            for name, index, value in decoded.values:
                i = 0 if index is None else index
                self._values[name][i] = value
                self._stamps[name][i] = now_s
            if decoded.source in self._source_last_s:
                self._source_last_s[decoded.source] = now_s
            self._source_frames[decoded.source] += 1
            if decoded.source.startswith('mc_'):
                self.controller_status[decoded.source[3:]].update(
                    {k: v for k, v in decoded.extra.items() if k != 'Counter'})
            elif decoded.source == 'rheostat':
                self.rheostat_status.update(decoded.extra)
                self.rheostat_status['stamp_s'] = now_s
            self.counters['frames_decoded'] += 1
        return True

    def _check_counter(self, frame_id: int, value: Optional[float]) -> None:
        if value is None or math.isnan(value):
            return
        c = int(value)
        last = self._frame_counters.get(frame_id)
        self._frame_counters[frame_id] = c
        if last is not None:
            gap = (c - last - 1) % 256
            if gap > 128:
                # A repeat or a late frame, not a loss (a loss of > 128 frames of one id
                # takes > 6 s at 20 Hz: the source shows as stale long before).
                self.counters['frames_repeated_by_counter'] += 1
            elif gap:
                self.counters['frames_lost_by_counter'] += gap

    def _handle_error_frame(self, msg: can.Message, now_s: float) -> None:
        self.counters['error_frames'] += 1
        err = msg.arbitration_id
        if err & CAN_ERR_BUSOFF:
            self.counters['bus_off_events'] += 1
            self._bus_failed('bus-off (error frame)', now_s)
        elif err & CAN_ERR_RESTARTED:
            self.counters['controller_restarts'] += 1
        self._log('error_frame', f'CAN error frame class 0x{err:X} data {bytes(msg.data).hex()}')

    def handle_phone_datagram(self, data: bytes, now_s: Optional[float] = None) -> bool:
        now_s = self.clock() if now_s is None else now_s
        self.counters['phone_datagrams_rx'] += 1
        try:
            sample = unpack_phone_datagram(bytes(data))
        except PhoneDatagramError as exc:
            self.counters[f'phone_malformed_{exc.kind}'] += 1
            self._log(f'phone_{exc.kind}', f'dropped phone datagram: {exc}')
            return False
        with self._lock:
            last = self._phone_sequence
            if last is not None:
                step = (sample.sequence - last) % (1 << 32)
                if step == 0 or step > (1 << 31):
                    self.counters['phone_out_of_order'] += 1
                    return False
                self.counters['phone_lost_by_sequence'] += step - 1
            self._phone_sequence = sample.sequence
            for name in ('gps_latitude_deg', 'gps_longitude_deg', 'gps_altitude_m'):
                self._values[name][0] = getattr(sample, name)
                self._stamps[name][0] = now_s
            for name in ('gyro_rad_s', 'accel_m_s2', 'mag_ut'):
                self._values[name][:] = getattr(sample, name)
                self._stamps[name][:] = now_s
            self._source_last_s['phone'] = now_s
            self._source_frames['phone'] += 1
            self.counters['phone_datagrams_decoded'] += 1
        return True

    def poll(self, timeout_s: float = 0.0, max_frames: int = 100000,
             now_s: Optional[float] = None) -> int:
        """Read and process what is waiting on the bus and the phone socket.

        Waits up to ``timeout_s`` for the first frame. ``now_s`` stamps every
        frame read (deterministic tests); by default each frame gets the clock.
        Returns the number of frames and datagrams processed.
        """
        n = 0
        if self._phone is not None:
            for data in self._phone.receive_all():
                self.handle_phone_datagram(data, now_s)
                n += 1
        bus = self._bus
        if bus is None or self._bus_state != 'open':
            if timeout_s > 0:
                time.sleep(min(timeout_s, 0.05))
            return n
        wait = timeout_s
        shed_age = self.config.shed_frames_older_than_s
        while n < max_frames:
            try:
                msg = bus.recv(timeout=wait)
            except Exception as exc:
                if bus is self._bus:
                    self.counters['rx_errors'] += 1
                    self._bus_failed(f'receive failed: {type(exc).__name__}: {exc}',
                                     self.clock() if now_s is None else now_s)
                break
            if msg is None:
                break
            wait = 0.0
            age = time.time() - msg.timestamp if msg.timestamp else 0.0
            # Only wall-clock stamps (socketcan, virtual, udp_multicast) can be aged; some
            # drivers count from their own start, which looks hours old: never shed those.
            if shed_age > 0.0 and shed_age < age < 3600.0:
                self.counters['frames_shed'] += 1
                n += 1
                continue
            self.handle_frame(msg, now_s)
            n += 1
        return n

    def start(self) -> None:
        """Receive in a background thread (bus and phone) until stop()."""
        if self._thread is not None:
            return
        self._stop.clear()
        self._thread = threading.Thread(target=self._receive_loop, name='k11_bridge_rx',
                                        daemon=True)
        self._thread.start()

    def stop(self) -> None:
        if self._thread is None:
            return
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._thread = None

    def _receive_loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.poll(timeout_s=0.01 if self._phone is None else 0.005)
            except Exception as exc:  # the receiver must never die
                self.counters['rx_loop_errors'] += 1
                self._log('rx_loop', f'receiver error: {type(exc).__name__}: {exc}')
                time.sleep(0.01)

    # ================================================================ the Sensors stream
    def sample(self, now_s: Optional[float] = None,
               fault_time_s: Optional[float] = None) -> SensorReading:
        """The merged SensorReading at ``now_s``: stale fields NaN, sensor faults applied."""
        now_s = self.clock() if now_s is None else now_s
        with self._lock:
            kwargs = {}
            for name, values in self._values.items():
                fresh = (now_s - self._stamps[name]) <= self._timeouts[name]
                merged = np.where(fresh, values, np.nan)
                kwargs[name] = float(merged[0]) if name in SCALAR_FIELDS else merged
            reading = SensorReading(stamp_s=float(now_s), **kwargs)
            return self._sensor_faults.apply(reading, self._fault_time(now_s, fault_time_s))

    def field_age_s(self, now_s: Optional[float] = None) -> Dict[str, np.ndarray]:
        """Age (s) of every SensorReading field element; inf = never received."""
        now_s = self.clock() if now_s is None else now_s
        with self._lock:
            return {name: now_s - stamps for name, stamps in self._stamps.items()}

    def stale_sources(self, now_s: Optional[float] = None) -> List[str]:
        now_s = self.clock() if now_s is None else now_s
        with self._lock:
            return [s for s in SOURCES
                    if s != 'phone' or self.config.phone_enabled
                    if now_s - self._source_last_s[s] > self.config.timeout_of(s)]

    # ================================================================ commands
    def command_wheels(self, speeds_rad_s, now_s: Optional[float] = None,
                       fault_time_s: Optional[float] = None) -> CommandDecision:
        """A wheel command (4 speeds, rad/s): validated, limited, sent at once if accepted."""
        now_s = self.clock() if now_s is None else now_s
        with self._lock:
            decision = self.safety.command(speeds_rad_s, now_s)
            if not decision.accepted:
                self._log('command_refused', f'wheel command {decision.reason}')
                return decision
            if decision.reason:
                self._log('command_clamped', f'wheel command {decision.reason}')
            self._send_setpoints(now_s, self._fault_time(now_s, fault_time_s))
            return decision

    def stop_wheels(self, now_s: Optional[float] = None,
                    fault_time_s: Optional[float] = None) -> bool:
        """Zero speed now (shutdown, deactivation): target and output set-points to 0 at
        once (not rate limited, like the watchdog) and the four MC_Command frames sent
        immediately, not at the next tick(). Returns True when all four went out (False:
        bus down or send failed; the controllers then zero themselves after their own
        0.5 s command timeout). Controllers disabled by an injected fault stay disabled.
        """
        now_s = self.clock() if now_s is None else now_s
        with self._lock:
            self.safety.stop(now_s)
            before = self.counters['frames_tx']
            self._send_setpoints(now_s, self._fault_time(now_s, fault_time_s))
            return self.counters['frames_tx'] - before == len(WHEELS)

    def tick(self, now_s: Optional[float] = None, fault_time_s: Optional[float] = None) -> None:
        """Periodic duties (call at >= command_rate_hz): reopen a failed bus, watchdog,
        set-point refresh, rheostat refresh, fault schedule."""
        now_s = self.clock() if now_s is None else now_s
        t_fault = self._fault_time(now_s, fault_time_s)
        self._try_reopen(now_s)
        with self._lock:
            self._maybe_reset_backoff(now_s)
            period = 1.0 / self.config.command_rate_hz
            modes, zero = self._controller_overrides(t_fault)
            overrides_changed = modes != self._last_modes or \
                np.any(zero & (self._last_setpoints != 0.0))
            watchdog_stop = self.safety.check_watchdog(now_s) and \
                np.any(self._last_setpoints != 0.0)
            if now_s - self._last_command_tx_s >= 0.9 * period or watchdog_stop or \
                    overrides_changed or self._force_command_tx:
                self._send_setpoints(now_s, t_fault)
            rheostat = self._rheostat_wanted(t_fault)
            if rheostat != self._rheostat_resistance_ohm or \
                    now_s - self._last_rheostat_tx_s >= self.protocol.cycle_time_s('RHEO_Command'):
                self._rheostat_resistance_ohm = rheostat
                self._send(self.protocol.encode_rheostat_command(
                    rheostat if rheostat is not None else RHEOSTAT_MAX_OHM, rheostat is not None),
                    now_s)
                self._last_rheostat_tx_s = now_s

    def _fault_time(self, now_s: float, fault_time_s: Optional[float]) -> float:
        """The fault clock at now_s: given, else mapped from the last given one."""
        if fault_time_s is not None:
            self._fault_clock_offset_s = fault_time_s - now_s
            return fault_time_s
        return now_s + self._fault_clock_offset_s

    def _controller_overrides(self, t_fault: float) -> Tuple[List[int], np.ndarray]:
        modes = [MODE_ENABLE] * len(WHEELS)
        zero = np.zeros(len(WHEELS), dtype=bool)
        for fault in self._component_faults.values():
            parsed = fault.parsed
            if parsed.mode.mode not in CONTROLLER_FAULT_MODES or fault.value_at(t_fault) is None:
                continue
            i = parsed.wheel_index
            zero[i] = True
            if parsed.mode.mode == 'motor_controller_disabled':
                modes[i] = MODE_DISABLE
        return modes, zero

    def _send_setpoints(self, now_s: float, t_fault: float) -> None:
        output = self.safety.step(now_s)
        modes, zero = self._controller_overrides(t_fault)
        setpoints = np.where(zero, 0.0, output)
        frames = self.protocol.encode_wheel_setpoints(setpoints, modes, self._tx_counter)
        self._tx_counter = (self._tx_counter + 1) % 256
        for frame in frames:
            self._send(frame, now_s)
        self._last_setpoints = setpoints
        self._last_modes = modes
        self._last_command_tx_s = now_s
        self._force_command_tx = False

    def _send(self, frame: can.Message, now_s: float) -> bool:
        bus = self._bus
        if bus is None or self._bus_state != 'open':
            self.counters['frames_tx_skipped_bus_down'] += 1
            return False
        frame.timestamp = time.time()
        try:
            bus.send(frame, timeout=0.01)
        except Exception as exc:
            self.counters['tx_errors'] += 1
            self._consecutive_tx_failures += 1
            self._log('tx_error', f'CAN send failed: {type(exc).__name__}: {exc}')
            if self._consecutive_tx_failures >= self.config.tx_failures_for_bus_off:
                self._bus_failed(f'{self._consecutive_tx_failures} consecutive send failures '
                                 f'({exc})', now_s)
            return False
        self._consecutive_tx_failures = 0
        self.counters['frames_tx'] += 1
        if self._recorder is not None:
            out = can.Message(timestamp=frame.timestamp, arbitration_id=frame.arbitration_id,
                              data=frame.data, is_extended_id=frame.is_extended_id, is_rx=False,
                              channel=self.config.channel)
            try:
                with self._record_lock:
                    self._recorder(out)
            except Exception as exc:
                self._log('record_error', f'recording failed: {exc}')
        return True

    @property
    def last_setpoints_rad_s(self) -> np.ndarray:
        return self._last_setpoints.copy()

    @property
    def last_modes(self) -> List[int]:
        return list(self._last_modes)

    # ================================================================ fault injection
    def _pack_voltage_v(self, now_s: float) -> float:
        """Mean string voltage from the latest fresh cell voltages (NaN if unknown)."""
        cells = self.sample(now_s).cell_voltage_v
        strings = [np.sum(cells[:CELLS_PER_STRING]), np.sum(cells[CELLS_PER_STRING:])]
        return float(np.mean(strings))

    def inject_fault(self, fault: FaultInjection, now_s: Optional[float] = None) -> int:
        """Schedule a software fault; returns its injection id or raises FaultInjectionRefused.

        Sensor faults (3.3.6) substitute values in the Sensors stream; motor
        controller faults (3.3.4) go out as controller commands; parasitic
        load / resistance (3.3.3) set the rheostat. Other modes need hardware
        (brake, aged cells or components) and are refused.
        """
        if not self.config.allow_fault_injection:
            raise FaultInjectionRefused('fault injection is disabled on this bridge '
                                        '(set allow_fault_injection: true to enable it)')
        if not isinstance(fault, FaultInjection):
            raise FaultInjectionRefused(f'not a FaultInjection: {fault!r}')
        try:
            checked = FaultInjection.checked(fault.fault_id, fault.magnitude, fault.onset_time_s,
                                             fault.progression, fault.growth_rate_per_s)
        except ValueError as exc:
            raise FaultInjectionRefused(str(exc)) from exc
        parsed = checked.parsed
        mode = parsed.mode
        with self._lock:
            injection_id = self._next_injection_id
            if mode.kind is FaultKind.SENSOR:
                self._sensor_faults.inject(checked)
                self._sensor_fault_ids[injection_id] = checked
            elif mode.mode in CONTROLLER_FAULT_MODES:
                self._component_faults[injection_id] = checked
            elif mode.mode in RHEOSTAT_FAULT_MODES:
                if any(f.parsed.mode.mode in RHEOSTAT_FAULT_MODES
                       for f in self._component_faults.values()):
                    raise FaultInjectionRefused('the rheostat already carries a fault; '
                                                'clear it first')
                if mode.mode == 'parasitic_resistance':
                    if checked.magnitude > RHEOSTAT_MAX_OHM:
                        raise FaultInjectionRefused(
                            f'{checked.fault_id}: {checked.magnitude} ohm beyond the rheostat\'s '
                            f'{RHEOSTAT_MAX_OHM} ohm (paper 3.3.3)')
                else:
                    if checked.progression != 0:
                        raise FaultInjectionRefused('parasitic_load: only abrupt on the rheostat; '
                                                    'use parasitic_resistance to ramp')
                    v = self._pack_voltage_v(self.clock() if now_s is None else now_s)
                    if not math.isfinite(v) or checked.magnitude <= 0.0:
                        raise FaultInjectionRefused(
                            f'parasitic_load: needs a fresh pack voltage and a current > 0 A '
                            f'(pack voltage {v} V)')
                    ohm = v / checked.magnitude
                    lo = FAULT_MODES['parasitic_resistance'].allowed_range[0]
                    if not lo <= ohm <= RHEOSTAT_MAX_OHM:
                        raise FaultInjectionRefused(
                            f'parasitic_load {checked.magnitude} A at {v:.2f} V needs '
                            f'{ohm:.1f} ohm, '
                            f'outside the rheostat range [{lo}, {RHEOSTAT_MAX_OHM}] ohm')
                    self._parasitic_fixed_ohm[injection_id] = ohm
                self._component_faults[injection_id] = checked
            else:
                raise FaultInjectionRefused(
                    f'{checked.fault_id}: cannot be injected by the bridge in software '
                    f'(needs {mode.injection})')
            self._next_injection_id += 1
            LOG.warning('fault injected: %s magnitude %s onset %s (id %d)', checked.fault_id,
                        checked.magnitude, checked.onset_time_s, injection_id)
        if mode.kind is not FaultKind.SENSOR:
            self.tick(now_s)
        return injection_id

    def _rheostat_wanted(self, t_fault: float) -> Optional[float]:
        for injection_id, fault in self._component_faults.items():
            mode = fault.parsed.mode.mode
            value = fault.value_at(t_fault)
            if mode not in RHEOSTAT_FAULT_MODES or value is None:
                continue
            if mode == 'parasitic_load':
                return self._parasitic_fixed_ohm[injection_id]
            return min(value, RHEOSTAT_MAX_OHM) if value <= RHEOSTAT_MAX_OHM else None
        return None

    def clear_faults(self, fault_id: str = '', now_s: Optional[float] = None) -> int:
        """Remove injected faults with this id (all when empty); returns how many."""
        with self._lock:
            removed = self._sensor_faults.clear(fault_id)
            self._sensor_fault_ids = {k: f for k, f in self._sensor_fault_ids.items()
                                      if fault_id and f.fault_id != fault_id}
            keep = {k: f for k, f in self._component_faults.items()
                    if fault_id and f.fault_id != fault_id}
            removed += len(self._component_faults) - len(keep)
            self._component_faults = keep
            self._force_command_tx = True
        self.tick(now_s)
        return removed

    def active_faults(self) -> List[FaultInjection]:
        with self._lock:
            return list(self._sensor_fault_ids.values()) + list(self._component_faults.values())

    # ================================================================ health
    def health(self, now_s: Optional[float] = None) -> List[HealthStatus]:
        """Diagnostic entries: one per source, the CAN bus, commands, fault injection."""
        now_s = self.clock() if now_s is None else now_s
        out: List[HealthStatus] = []
        with self._lock:
            for source in SOURCES:
                if source == 'phone' and not self.config.phone_enabled:
                    continue
                age = now_s - self._source_last_s[source]
                timeout = self.config.timeout_of(source)
                values = {'age_s': f'{age:.3f}', 'timeout_s': f'{timeout:.3f}',
                          'messages': str(self._source_frames[source])}
                if source.startswith('mc_'):
                    values.update({k: f'{v:g}' for k, v in
                                   self.controller_status[source[3:]].items()})
                if math.isinf(age):
                    out.append(HealthStatus(f'k11_hw: {source}', WARN, 'no data received', values))
                elif age > timeout:
                    out.append(HealthStatus(f'k11_hw: {source}', WARN,
                                            f'stale: silent for {age:.2f} s (> {timeout} s); '
                                            'its fields are NaN', values))
                else:
                    out.append(HealthStatus(f'k11_hw: {source}', OK, 'ok', values))
            bus_values = {k: str(v) for k, v in sorted(self.counters.items())}
            bus_values.update({'interface': self.config.interface, 'channel': self.config.channel,
                               'state': self._bus_state,
                               'reconnect_backoff_s': f'{self._backoff_s:.3f}'})
            malformed = sum(v for k, v in self.counters.items() if k.startswith('malformed_'))
            if self._bus_state == 'open':
                level, text = (WARN, f'{malformed} malformed frames dropped') if malformed else \
                    (OK, 'open')
            elif self._bus_state == 'recovering':
                level, text = ERROR, (f'recovering from: {self._bus_failure_reason}; next try in '
                                      f'{max(0.0, self._next_reopen_s - now_s):.2f} s')
            else:
                level, text = ERROR, 'closed'
            out.append(HealthStatus('k11_hw: can bus', level, text, bus_values))
            cmd_values = {k: str(v) for k, v in self.safety.counters()}
            cmd_values.update({'setpoints_rad_s': str(np.round(self._last_setpoints, 4).tolist()),
                               'modes': str(self._last_modes),
                               'watchdog_tripped': str(self.safety.watchdog_tripped)})
            tripped = self.safety.watchdog_tripped
            if tripped and self.safety.watchdog_trips:
                # Commands had been flowing and stopped: the commander is lost.
                cmd_level, cmd_text = WARN, (f'watchdog: no wheel command for > '
                                             f'{self.config.watchdog_timeout_s} s; zero speed')
            elif tripped:
                cmd_level, cmd_text = OK, 'idle: no wheel command yet; zero speed'
            else:
                cmd_level, cmd_text = OK, 'following commands'
            out.append(HealthStatus('k11_hw: commands', cmd_level, cmd_text, cmd_values))
            faults = [f.fault_id for f in self.active_faults()]
            fi_values = {'allow_fault_injection': str(self.config.allow_fault_injection),
                         'active': ', '.join(faults)}
            if self.rheostat_status:
                fi_values.update({f'rheostat_{k}': f'{v:g}'
                                  for k, v in self.rheostat_status.items()
                                  if k != 'stamp_s'})
            out.append(HealthStatus('k11_hw: fault injection', WARN if faults else OK,
                                    f'{len(faults)} injected fault(s)' if faults else 'none',
                                    fi_values))
        return out
