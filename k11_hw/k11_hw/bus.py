"""The CAN bus handle of the bridge: open, send, bus-off, back-off and reopen
(part of ``k11_hw.bridge``; see the k11_hw README, "Bus failures").

:class:`BusLink` is owned by :class:`k11_hw.bridge.BridgeCore` and shares its lock
(an ``RLock``), its counters and its rate-limited log. ``failed`` and ``try_reopen``
take the lock themselves (as the core's methods did); everything else is called by
the core, under the lock where the core held it.
"""
from __future__ import annotations

import logging
import threading
import time
from collections import Counter
from typing import Callable, Optional

import can

from .bridge_config import BridgeConfig
from .bridge_log import LOG, _RateLimitedLog, _ThrottledLog

# SocketCAN error-frame classes (linux/can/error.h), carried in the error frame's id.
CAN_ERR_TX_TIMEOUT = 0x001
CAN_ERR_CRTL = 0x004
CAN_ERR_BUSOFF = 0x040
CAN_ERR_RESTARTED = 0x100


class BridgeOpenError(RuntimeError):
    """The CAN bus (or the phone socket) could not be opened; the message says why."""


class BusLink:
    """The bus, its state (closed | open | recovering) and the reopen back-off."""

    def __init__(self, config: BridgeConfig, bus_factory: Callable[[BridgeConfig], can.BusABC],
                 lock: threading.RLock, counters: Counter, log: _RateLimitedLog,
                 log_period_s: float) -> None:
        self.config = config
        self._bus_factory = bus_factory
        self._lock = lock
        self.counters = counters
        self._log = log
        self.bus: Optional[can.BusABC] = None
        self.state = 'closed'          # closed | open | recovering
        self.failure_reason = ''
        self.backoff_s = config.reconnect_initial_s   # the wait of the next failure
        self.next_reopen_s = 0.0
        # When the bus came back after a failure (None: back-off at its initial value).
        # The back-off resets only once the bus has stayed healthy reconnect_reset_after_s.
        self.reopened_at_s: Optional[float] = None
        self._bus_log = _ThrottledLog(log_period_s)
        self.consecutive_tx_failures = 0

    def open(self) -> None:
        """Open the bus; raises BridgeOpenError naming the interface, channel and reason."""
        try:
            self.bus = self._bus_factory(self.config)
        except Exception as exc:
            self.state = 'closed'
            raise BridgeOpenError(
                f"cannot open CAN interface '{self.config.interface}' channel "
                f"'{self.config.channel}': {type(exc).__name__}: {exc}") from exc
        self.state = 'open'

    def shutdown(self) -> None:
        """Drop the bus handle (the state is the caller's business)."""
        bus, self.bus = self.bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception as exc:  # a broken bus may fail to close; we drop it anyway
                LOG.warning('CAN bus shutdown failed: %s', exc)

    def close(self) -> None:
        self.shutdown()
        self.state = 'closed'

    def maybe_reset_backoff(self, now_s: float) -> None:
        """Back to reconnect_initial_s once the bus has stayed open, without a failure,
        for reconnect_reset_after_s since it came back."""
        if self.state == 'open' and self.reopened_at_s is not None and \
                now_s - self.reopened_at_s >= self.config.reconnect_reset_after_s:
            self.reopened_at_s = None
            self.backoff_s = self.config.reconnect_initial_s
            self.counters['backoff_resets'] += 1

    def failed(self, reason: str, now_s: float) -> None:
        """Bus-off or a dead interface: close, back off, reopen later from tick().

        The back-off doubles with every failure (and failed reopen) up to
        reconnect_max_s; a bus that fails again within reconnect_reset_after_s
        of coming back keeps the grown back-off, so a bus that goes bus-off
        right after each reopen is not hammered every reconnect_initial_s.
        """
        with self._lock:
            if self.state == 'recovering':
                return
            self.maybe_reset_backoff(now_s)
            self.counters['bus_failures'] += 1
            self.failure_reason = reason
            self._bus_log('bus_failure', logging.ERROR, now_s,
                          'CAN bus failure: %s; reopening in %.2f s (failure #%d)', reason,
                          self.backoff_s, self.counters['bus_failures'])
            self.shutdown()
            self.state = 'recovering'
            self.reopened_at_s = None
            self.next_reopen_s = now_s + self.backoff_s
            self.backoff_s = min(2.0 * self.backoff_s, self.config.reconnect_max_s)

    def try_reopen(self, now_s: float) -> None:
        with self._lock:
            if self.state != 'recovering' or now_s < self.next_reopen_s:
                return
            self.counters['reopen_attempts'] += 1
            try:
                self.bus = self._bus_factory(self.config)
            except Exception as exc:
                self.failure_reason = f'reopen failed: {exc}'
                self.next_reopen_s = now_s + self.backoff_s
                self._bus_log('reopen_failed', logging.WARNING, now_s,
                              'CAN reopen failed (%s); next try in %.2f s', exc, self.backoff_s)
                self.backoff_s = min(2.0 * self.backoff_s, self.config.reconnect_max_s)
                return
            self.state = 'open'
            self.consecutive_tx_failures = 0
            # The back-off is kept: it resets only after reconnect_reset_after_s healthy.
            self.reopened_at_s = now_s
            self.counters['reopens'] += 1
            self._bus_log('reopened', logging.INFO, now_s,
                          'CAN bus reopened after: %s (next failure waits %.2f s unless the '
                          'bus stays healthy for %.1f s)', self.failure_reason,
                          self.backoff_s, self.config.reconnect_reset_after_s)

    def handle_error_frame(self, msg: can.Message, now_s: float) -> None:
        self.counters['error_frames'] += 1
        err = msg.arbitration_id
        if err & CAN_ERR_BUSOFF:
            self.counters['bus_off_events'] += 1
            self.failed('bus-off (error frame)', now_s)
        elif err & CAN_ERR_RESTARTED:
            self.counters['controller_restarts'] += 1
        self._log('error_frame', f'CAN error frame class 0x{err:X} data {bytes(msg.data).hex()}')

    def send(self, frame: can.Message, now_s: float) -> bool:
        """Send one frame (stamped with the wall clock); True if it went out. Send
        failures are counted; tx_failures_for_bus_off in a row start recovery."""
        bus = self.bus
        if bus is None or self.state != 'open':
            self.counters['frames_tx_skipped_bus_down'] += 1
            return False
        frame.timestamp = time.time()
        try:
            bus.send(frame, timeout=0.01)
        except Exception as exc:
            self.counters['tx_errors'] += 1
            self.consecutive_tx_failures += 1
            self._log('tx_error', f'CAN send failed: {type(exc).__name__}: {exc}')
            if self.consecutive_tx_failures >= self.config.tx_failures_for_bus_off:
                self.failed(f'{self.consecutive_tx_failures} consecutive send failures '
                            f'({exc})', now_s)
            return False
        self.consecutive_tx_failures = 0
        self.counters['frames_tx'] += 1
        return True
