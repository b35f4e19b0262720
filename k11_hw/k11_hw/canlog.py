"""A field run's CAN log (candump ``-L`` ``.log``, Vector ``.asc``, ``.blf``) as a rosbag2 bag
of the topics the bridge publishes, ROS-free.

The log is read with python-can (:func:`k11_hw.recording.read_log`) and every frame
goes through the bridge's own receive path, ``BridgeCore.handle_frame`` (the
K11Protocol decoder, frame validation, the per-source freshness rules), on the log's
own clock. Every ``1 / sample_rate_hz`` s of log time ``BridgeCore.sample()`` gives
the merged reading, as the bridge node's timer does live, and it becomes a
``k11_msgs/Sensors`` on ``/k11/sensors`` with that time as its ``header.stamp``
(stale fields NaN, exactly as live). The bridge's own command frames in the log
(MC_Command, marked Tx by the bridge's recorder, or seen with a Tx id) are decoded
by the same protocol into ``k11_msgs/WheelCommand`` on ``/k11/wheel_cmd`` (the four
latest set-points, at the sample tick after a new one arrived; ``source``
``k11_hw/can_log``). So a field run and a simulated run look alike downstream:
``bag_replay`` plays either into a diagnoser.

Not in a CAN log: the phone (GPS, IMU, magnetometer: UDP, not CAN; those fields
are NaN) and the ground truth (hardware has none).

Messages are built with the ``rosbags`` type store (``k11_core.bags``), so no ROS
installation is needed.
"""
from __future__ import annotations

import math
import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Dict, Iterator, List, Mapping, Optional, Tuple

import numpy as np

from k11_core import bags
from k11_core.faults import WHEELS
from k11_core.types import ARRAY_FIELDS, SCALAR_FIELDS, SensorReading

from .bridge import BridgeConfig, BridgeCore
from .recording import SUPPORTED_SUFFIXES, read_log

SENSORS_TOPIC = '/k11/sensors'
WHEEL_CMD_TOPIC = '/k11/wheel_cmd'
COMMAND_SOURCE = 'k11_hw/can_log'
FRAME_ID = 'base_link'
# The bridge node's publishers (k11_conversions.topics): STREAM_QOS, COMMAND_QOS.
SENSORS_QOS = dict(reliability='reliable', durability='volatile', history='keep_last', depth=50)
WHEEL_CMD_QOS = dict(reliability='reliable', durability='volatile', history='keep_last', depth=10)


@dataclass(frozen=True)
class CanSample:
    """One tick of the converter: the bridge's merged reading at ``stamp_ns`` (log time)
    and, when a new MC_Command arrived since the last tick, the four set-points."""

    stamp_ns: int
    reading: SensorReading
    setpoints_rad_s: Optional[Tuple[float, ...]] = None


@dataclass
class CanLogReport:
    log: str
    bag: str
    frames: int = 0
    frames_tx: int = 0
    samples: int = 0
    commands: int = 0
    start_s: float = math.nan
    end_s: float = math.nan
    counters: Dict[str, int] = field(default_factory=dict)
    """The bridge's counters after the log (``frames_rx``, ``malformed_<kind>``, ...)."""

    @property
    def malformed(self) -> Dict[str, int]:
        return {k: v for k, v in self.counters.items() if k.startswith('malformed_')}


def _check_log(path: Path) -> None:
    if not path.is_file():
        raise ValueError(f'{path}: no such CAN log file')
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise ValueError(f'{path}: unsupported CAN log suffix {path.suffix!r} (use one of '
                         f"{', '.join(SUPPORTED_SUFFIXES)}; .log = candump -L format)")


def iter_samples(log_path: os.PathLike, sample_rate_hz: float = 20.0,
                 config: Optional[BridgeConfig] = None,
                 counters: Optional[Counter] = None) -> Iterator[CanSample]:
    """The bridge's view of a CAN log, tick by tick. Ticks are on the grid
    k / ``sample_rate_hz`` of log time, from the first after the first frame to the
    first after the last frame. ``counters`` (a Counter) receives the bridge's
    counters as frames are handled. A frame the log reader cannot parse is a
    ValueError naming the file."""
    path = Path(log_path)
    _check_log(path)
    if not (math.isfinite(sample_rate_hz) and sample_rate_hz > 0):
        raise ValueError(f'sample_rate_hz {sample_rate_hz}: expected a positive number')
    cfg = config or BridgeConfig(interface='virtual', phone_enabled=False)
    core = BridgeCore(cfg)
    proto = core.protocol
    period_ns = int(round(1e9 / sample_rate_hz))
    setpoints: Dict[int, float] = {}
    new_command = False
    next_ns: Optional[int] = None

    def tick(t_ns: int) -> CanSample:
        nonlocal new_command
        reading = core.sample(t_ns * 1e-9)
        reading.stamp_s = t_ns * 1e-9
        cmd = None
        if new_command and len(setpoints) == len(WHEELS):
            cmd = tuple(setpoints[i] for i in range(len(WHEELS)))
        new_command = False
        return CanSample(t_ns, reading, cmd)

    command_ids = {proto.frame_id(f'MC_Command_{w}'): i for i, w in enumerate(WHEELS)}
    tx_frames = read_frames = 0

    def sync_counters() -> None:
        if counters is not None:
            counters.clear()
            counters.update(core.counters)
            counters['frames_tx'] = tx_frames
            counters['frames_read'] = read_frames

    try:
        for msg in read_log(path):
            read_frames += 1
            t_ns = int(round(float(msg.timestamp) * 1e9))
            if next_ns is None:
                next_ns = (t_ns // period_ns + 1) * period_ns
            while t_ns >= next_ns:
                sync_counters()
                yield tick(next_ns)
                next_ns += period_ns
            is_tx = msg.is_rx is False or proto.direction_of(msg.arbitration_id) == 'tx'
            if is_tx:
                tx_frames += 1
                wheel = command_ids.get(msg.arbitration_id)
                if wheel is not None and not msg.is_extended_id:
                    try:
                        decoded = proto.decode(msg)
                    except ValueError:   # a bad frame (FrameError): no set-point from it
                        decoded = None
                    if decoded is not None:
                        speed = decoded.extra.get('SpeedSetpoint', math.nan)
                        setpoints[wheel] = float(speed)
                        new_command = True
                if msg.is_rx is False:
                    continue    # sent by the bridge, not received: it never handles those
            core.handle_frame(msg, t_ns * 1e-9)
    except (ValueError, IndexError, KeyError, UnicodeDecodeError) as exc:
        raise ValueError(f'{path}: cannot read the CAN log: {exc}') from None
    if next_ns is not None:     # the frames after the last tick
        sync_counters()
        yield tick(next_ns)


def sensors_message(typestore: Any, reading: SensorReading, stamp_ns: int) -> Any:
    """``k11_msgs/Sensors`` of the type store: every SensorReading field by its name, as
    ``k11_conversions.convert.sensors_to_msg`` fills it for the bridge node."""
    types = typestore.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000),
                                                   nanosec=int(stamp_ns % 1_000_000_000)),
        frame_id=FRAME_ID)
    values = {name: float(getattr(reading, name)) for name in SCALAR_FIELDS}
    values.update({name: np.asarray(getattr(reading, name), dtype=np.float64)
                   for name in ARRAY_FIELDS})
    return types['k11_msgs/msg/Sensors'](header=header, **values)


def wheel_command_message(typestore: Any, setpoints_rad_s: Tuple[float, ...],
                          stamp_ns: int) -> Any:
    types = typestore.types
    header = types['std_msgs/msg/Header'](
        stamp=types['builtin_interfaces/msg/Time'](sec=int(stamp_ns // 1_000_000_000),
                                                   nanosec=int(stamp_ns % 1_000_000_000)),
        frame_id=FRAME_ID)
    return types['k11_msgs/msg/WheelCommand'](
        header=header, wheel_speed_rad_s=np.asarray(setpoints_rad_s, dtype=np.float64),
        source=COMMAND_SOURCE)


def can_log_to_bag(log_path: os.PathLike, bag_path: os.PathLike, sample_rate_hz: float = 20.0,
                   config: Optional[BridgeConfig] = None, storage: str = 'mcap',
                   compression: str = 'zstd',
                   custom_data: Optional[Mapping[str, str]] = None) -> CanLogReport:
    """Convert a CAN log into a new bag folder ``bag_path`` (must not exist) holding
    ``/k11/sensors`` and ``/k11/wheel_cmd`` (see the module docstring). On any error
    the partly written bag is removed and the error (ValueError / BagError naming the
    file) raised; the log is only read."""
    log = Path(log_path)
    out = Path(bag_path)
    _check_log(log)
    if out.exists():
        raise bags.BagError(f'{out}: exists already; a bag is written into a new folder')
    report = CanLogReport(str(log), str(out))
    meta = {'source': 'can_log', 'can_log': log.name,
            'sample_rate_hz': f'{sample_rate_hz:g}'}
    meta.update({str(k): str(v) for k, v in (custom_data or {}).items()})
    store = bags.make_typestore()
    counters: Counter = Counter()
    writer = bags.BagWriter(out, storage, compression, store, custom_data=meta)
    try:
        writer.add_topic(SENSORS_TOPIC, 'k11_msgs/msg/Sensors', [bags.qos_profile(**SENSORS_QOS)])
        writer.add_topic(WHEEL_CMD_TOPIC, 'k11_msgs/msg/WheelCommand',
                         [bags.qos_profile(**WHEEL_CMD_QOS)])
        for s in iter_samples(log, sample_rate_hz, config, counters):
            if report.samples == 0:
                report.start_s = s.stamp_ns * 1e-9
            report.end_s = s.stamp_ns * 1e-9
            if s.setpoints_rad_s is not None:
                writer.write_message(WHEEL_CMD_TOPIC, s.stamp_ns,
                                     wheel_command_message(store, s.setpoints_rad_s, s.stamp_ns))
                report.commands += 1
            writer.write_message(SENSORS_TOPIC, s.stamp_ns,
                                 sensors_message(store, s.reading, s.stamp_ns))
            report.samples += 1
        if report.samples == 0:
            raise ValueError(f'{log}: no CAN frames in the log; nothing to convert')
        writer.close()
    except BaseException:
        writer.abort()
        _remove_tree(out)
        raise
    report.counters = dict(counters)
    report.frames = int(counters.get('frames_read', 0))
    report.frames_tx = int(counters.get('frames_tx', 0))
    return report


def _remove_tree(path: Path) -> None:
    import shutil
    shutil.rmtree(path, ignore_errors=True)


def summary(report: CanLogReport) -> str:
    bad = ', '.join(f'{k} {v}' for k, v in sorted(report.malformed.items())) or 'none'
    return (f'{report.log} -> {report.bag}: {report.samples} /k11/sensors, {report.commands} '
            f'/k11/wheel_cmd from {report.start_s:.3f} s to {report.end_s:.3f} s '
            f'(log time); {report.frames} frames read, {report.counters.get("frames_rx", 0)} '
            'through the bridge, '
            f'{report.frames_tx} command (Tx) frames; malformed: {bad}')


__all__: List[str] = ['CanSample', 'CanLogReport', 'iter_samples', 'can_log_to_bag',
                      'sensors_message', 'wheel_command_message', 'summary', 'SENSORS_TOPIC',
                      'WHEEL_CMD_TOPIC']
