"""Record and replay raw K11 CAN traffic (candump ``.log`` or Vector ``.asc``).

ROS-free; uses python-can's loggers and players, so files interoperate with
can-utils (``candump -L`` / ``canplayer``) and Vector tools.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable, Iterable, Iterator, List, Optional, Tuple

import can

from k11_core.types import SensorReading

SUPPORTED_SUFFIXES = ('.log', '.asc', '.blf')


def _check_suffix(path: Path) -> None:
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise ValueError(f'{path}: use one of {SUPPORTED_SUFFIXES} (.log = candump -L format)')


def write_log(path, messages: Iterable[can.Message]) -> int:
    """Write frames to a candump/ASC/BLF file (format from the suffix); returns the count."""
    path = Path(path)
    _check_suffix(path)
    n = 0
    with can.Logger(str(path)) as writer:
        for msg in messages:
            writer.on_message_received(msg)
            n += 1
    return n


def read_log(path) -> Iterator[can.Message]:
    """The frames of a log file, in file order."""
    path = Path(path)
    _check_suffix(path)
    yield from can.LogReader(str(path))


class BusRecorder:
    """Records everything a bus receives to a file, in a background Notifier."""

    def __init__(self, bus: can.BusABC, path) -> None:
        path = Path(path)
        _check_suffix(path)
        self.logger = can.Logger(str(path))
        self.notifier = can.Notifier(bus, [self.logger], timeout=0.05)

    def stop(self) -> None:
        self.notifier.stop()
        self.logger.stop()


def replay_to_bus(path, bus: can.BusABC, realtime: bool = True, speed: float = 1.0,
                  skip_tx: bool = True) -> int:
    """Play a log onto a bus (e.g. into a bridge over 'virtual' or vcan).

    With ``realtime`` the original inter-frame gaps are kept (divided by
    ``speed``); ``skip_tx`` leaves out frames the log marks as transmitted by
    the recorder (the bridge's own commands). Returns frames sent.
    """
    n = 0
    frames: Iterable[can.Message] = (m for m in read_log(path)
                                     if not (skip_tx and m.is_rx is False))
    if realtime and speed == 1.0:
        frames = can.MessageSync(frames, timestamps=True, gap=0.0, skip=3600.0 * 24)
    elif realtime:
        frames = _scaled(frames, speed)
    for msg in frames:
        bus.send(msg)
        n += 1
    return n


def _scaled(frames: Iterable[can.Message], speed: float) -> Iterator[can.Message]:
    wall0: Optional[float] = None
    t0 = 0.0
    for msg in frames:
        if wall0 is None:
            wall0, t0 = time.perf_counter(), msg.timestamp
        wait = (msg.timestamp - t0) / speed - (time.perf_counter() - wall0)
        if wait > 0:
            time.sleep(wait)
        yield msg


def replay_into_bridge(path, bridge, sample_period_s: float = 0.05, skip_tx: bool = True,
                       sample_phase_s: float = 0.0,
                       on_sample: Optional[Callable[[SensorReading], None]] = None
                       ) -> List[SensorReading]:
    """Feed a log straight into a BridgeCore on the log's own clock (as fast as possible).

    Each frame is handled at its logged timestamp; a SensorReading is sampled
    every ``sample_period_s`` of log time, the first ``sample_phase_s`` after
    the first frame (the bridge's stale-source rules apply exactly as live).
    Returns the samples (also passed to ``on_sample``).
    """
    samples: List[SensorReading] = []
    next_sample: Optional[float] = None
    t = 0.0
    for msg in read_log(path):
        if skip_tx and msg.is_rx is False:
            continue
        t = msg.timestamp
        if next_sample is None:
            next_sample = t + sample_phase_s + (sample_period_s if sample_phase_s <= 0 else 0.0)
        while t >= next_sample:
            reading = bridge.sample(next_sample)
            samples.append(reading)
            if on_sample:
                on_sample(reading)
            next_sample += sample_period_s
        bridge.handle_frame(msg, t)
    if next_sample is not None:
        reading = bridge.sample(t)
        samples.append(reading)
        if on_sample:
            on_sample(reading)
    return samples


def log_time_span(path) -> Tuple[float, float, int]:
    """(first timestamp, last timestamp, frames) of a log."""
    first = last = None
    n = 0
    for msg in read_log(path):
        first = msg.timestamp if first is None else first
        last = msg.timestamp
        n += 1
    return (first or 0.0, last or 0.0, n)
