"""k11_core plain types <-> k11_msgs messages (field names match one to one).

Every process of the project runs with ROS_PYTHON_CHECK_FIELDS=1, so the
generated classes check each field on assignment: fixed arrays (float64[4])
take numpy arrays of that size, unbounded sequences (float64[]) an
``array.array('d')`` (``_f64_sequence``) or a list of floats, of any length: a
sequence whose length the contract fixes (``WheelCommand.wheel_speed_rad_s``, 4) is
checked here, where the message is built and where it is received.
"""
from __future__ import annotations

import array
from typing import TYPE_CHECKING, Iterable, List, Optional, Sequence, Tuple

import numpy as np
from builtin_interfaces.msg import Time

from k11_core.types import ARRAY_FIELDS, SCALAR_FIELDS, SensorReading
from k11_core.wire import bus_power, stamp_parts, stamp_seconds, yaw_from_quaternion
from k11_msgs.msg import ActiveFault, EolEvent, GroundTruth, Sensors, WheelCommand

if TYPE_CHECKING:
    import numpy.typing as npt
    from nav_msgs.msg import Odometry

    from k11_core.faults import FaultInjection
    from k11_core.rover import TruthState
    from k11_msgs.msg import SensorsBatch


def seconds_to_time(t_s: float) -> Time:
    """Seconds (>= 0) -> builtin_interfaces/Time; NaN or negative -> zero time
    (``k11_core.wire.stamp_parts``)."""
    sec, nanosec = stamp_parts(t_s)
    return Time(sec=sec, nanosec=nanosec)


def time_to_seconds(stamp: Time) -> float:
    return stamp_seconds(stamp.sec, stamp.nanosec)


def odometry_pose(msg: 'Odometry') -> Tuple[float, float, float]:
    """(x_m, y_m, heading_rad) of a nav_msgs/Odometry (the yaw of its orientation)."""
    q = msg.pose.pose.orientation
    heading = yaw_from_quaternion(q.x, q.y, q.z, q.w)
    return float(msg.pose.pose.position.x), float(msg.pose.pose.position.y), heading


def sensors_to_msg(reading: SensorReading, frame_id: str = 'base_link') -> Sensors:
    msg = Sensors()
    msg.header.stamp = seconds_to_time(reading.stamp_s)
    msg.header.frame_id = frame_id
    for name in SCALAR_FIELDS:
        setattr(msg, name, float(getattr(reading, name)))
    for name in ARRAY_FIELDS:
        setattr(msg, name, np.asarray(getattr(reading, name), dtype=float))
    return msg


def msg_to_sensors(msg: Sensors) -> SensorReading:
    """Sensors -> SensorReading. Raises ValueError naming the field when an array
    does not have its fixed length (a third-party publisher without
    ROS_PYTHON_CHECK_FIELDS can build one) or a value is not a number."""
    reading = SensorReading(stamp_s=time_to_seconds(msg.header.stamp))
    for name in SCALAR_FIELDS:
        try:
            setattr(reading, name, float(getattr(msg, name)))
        except (TypeError, ValueError):
            raise ValueError(f'Sensors.{name}: {getattr(msg, name)!r} is not a number') from None
    for name, width in ARRAY_FIELDS.items():
        raw = getattr(msg, name)
        try:
            values = np.array(raw, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError(f'Sensors.{name}: not an array of numbers') from None
        if values.size != width:
            raise ValueError(f'Sensors.{name}: {values.size} values, expected {width}')
        setattr(reading, name, values)
    return reading


N_WHEEL_SPEEDS = 4   # WheelCommand.wheel_speed_rad_s: FL, FR, BL, BR


def wheel_command_msg(speeds_rad_s: Iterable[float], stamp_s: float, source: str) -> WheelCommand:
    """A WheelCommand of exactly 4 speeds (ValueError otherwise: the field is a sequence,
    which the generated setter takes at any length)."""
    speeds = np.asarray(list(speeds_rad_s), dtype=float).reshape(-1)
    if speeds.size != N_WHEEL_SPEEDS:
        raise ValueError(f'WheelCommand.wheel_speed_rad_s: {speeds.size} values, '
                         f'expected {N_WHEEL_SPEEDS}')
    msg = WheelCommand()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = 'base_link'
    msg.wheel_speed_rad_s = _f64_sequence(speeds)
    msg.source = source
    return msg


def msg_to_wheel_speeds(msg: WheelCommand) -> np.ndarray:
    """The 4 speeds of a received WheelCommand; ValueError naming the field when it
    holds another number of values (a publisher without field checks can send any:
    the sequence carries the length) or one that is not a finite number."""
    try:
        speeds = np.array(msg.wheel_speed_rad_s, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError('WheelCommand.wheel_speed_rad_s: not an array of numbers') from None
    if speeds.size != N_WHEEL_SPEEDS:
        raise ValueError(f'WheelCommand.wheel_speed_rad_s: {speeds.size} values, '
                         f'expected {N_WHEEL_SPEEDS}')
    if not np.all(np.isfinite(speeds)):
        raise ValueError(f'WheelCommand.wheel_speed_rad_s: non-finite {speeds.tolist()}')
    return speeds


_TRUTH_ARRAYS = ('wheel_speed_rad_s', 'winding_current_a', 'battery_side_current_a',
                 'motor_voltage_v', 'winding_temp_degc', 'surface_temp_degc',
                 'cell_voltage_v', 'cell_soc', 'cell_temp_degc', 'string_current_a')
_TRUTH_SCALARS = ('x_m', 'y_m', 'theta_rad', 'v_m_s', 'omega_rad_s', 'bus_voltage_v',
                  'bus_current_a', 'parasitic_current_a')


def truth_to_msg(truth: TruthState, injections: Iterable[FaultInjection] = ()) -> GroundTruth:
    """k11_core.rover.TruthState -> GroundTruth.

    ``injections``: the simulator's FaultInjection list; those in force at
    truth.t_s go into active_faults with their current magnitude.
    """
    msg = GroundTruth()
    msg.header.stamp = seconds_to_time(truth.t_s)
    msg.header.frame_id = 'map'
    for name in _TRUTH_SCALARS:
        setattr(msg, name, float(getattr(truth, name)))
    for name in _TRUTH_ARRAYS:
        setattr(msg, name, np.asarray(getattr(truth, name), dtype=float))
    for injection in injections:
        magnitude = injection.value_at(truth.t_s)
        if magnitude is None:
            continue
        msg.active_faults.append(ActiveFault(
            fault_id=injection.fault_id, magnitude=float(magnitude),
            final_magnitude=float(injection.magnitude), onset_time_s=injection.onset_time_s,
            progression=int(injection.progression)))
    for event in truth.eol_events:
        msg.eol_events.append(EolEvent(event=event.name, time_s=float(event.t_s),
                                       detail=event.detail))
    return msg


_BATCH_FIELDS = tuple(SCALAR_FIELDS) + tuple(ARRAY_FIELDS)


def _f64_sequence(values: npt.ArrayLike) -> array.array:
    """A float64[] field's value: array.array('d') copied from a numpy array in one
    memcpy (what the generated setter accepts with field checks, and would
    otherwise build element by element)."""
    out = array.array('d')
    out.frombytes(np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return out


def sensors_batch_msg(readings: Sequence[SensorReading],
                      commands: Optional[Sequence[npt.ArrayLike]] = None,
                      frame_id: str = 'base_link') -> SensorsBatch:
    """k11_msgs/SensorsBatch of consecutive SensorReadings (see SensorsBatch.msg).

    ``commands``: the wheel command (4 rad/s) that answered each reading, or
    None (NaN). Built with one numpy copy per field, so a block costs about as
    much as one Sensors message.
    """
    from k11_msgs.msg import SensorsBatch
    n = len(readings)
    msg = SensorsBatch()
    msg.header.frame_id = frame_id
    msg.count = n
    if n == 0:
        return msg
    msg.header.stamp = seconds_to_time(readings[-1].stamp_s)
    msg.stamp_s = _f64_sequence(np.fromiter((r.stamp_s for r in readings), dtype=float,
                                            count=n))
    for name in SCALAR_FIELDS:
        setattr(msg, name, _f64_sequence(np.fromiter((getattr(r, name) for r in readings),
                                                     dtype=float, count=n)))
    for name in ARRAY_FIELDS:
        setattr(msg, name, _f64_sequence(np.concatenate(
            [np.asarray(getattr(r, name), dtype=float) for r in readings])))
    if commands is None:
        msg.wheel_cmd_rad_s = _f64_sequence(np.full(4 * n, np.nan))
    else:
        msg.wheel_cmd_rad_s = _f64_sequence(np.concatenate(
            [np.asarray(c, dtype=float).reshape(4) for c in commands]))
    return msg


def batch_bus_power(msg: SensorsBatch) -> Tuple[np.ndarray, np.ndarray]:
    """SensorsBatch -> (stamps, s; battery power, W: bus current times the mean of the two
    strings' cell-voltage sums), per sample, without building the readings. Raises
    ValueError naming the field when an array's length does not match ``count``."""
    n = int(msg.count)
    stamps = np.asarray(msg.stamp_s, dtype=float)
    current = np.asarray(msg.bus_current_a, dtype=float)
    cells = np.asarray(msg.cell_voltage_v, dtype=float)
    width = ARRAY_FIELDS['cell_voltage_v']
    for name, values, need in (('stamp_s', stamps, n), ('bus_current_a', current, n),
                               ('cell_voltage_v', cells, n * width)):
        if values.size != need:
            raise ValueError(f'SensorsBatch.{name}: {values.size} values for count {n} '
                             f'(expected {need})')
    return stamps, bus_power(current, cells.reshape(n, width))


def batch_msg_to_readings(msg: SensorsBatch) -> Tuple[List[SensorReading], np.ndarray]:
    """SensorsBatch -> (list of SensorReading, n x 4 array of wheel commands).

    Raises ValueError naming the field when an array's length does not match
    ``count`` (a malformed batch is refused whole, never half-read).
    """
    n = int(msg.count)
    stamps = np.asarray(msg.stamp_s, dtype=float)
    arrays = {}
    for name in _BATCH_FIELDS:
        width = ARRAY_FIELDS.get(name, 1)
        values = np.asarray(getattr(msg, name), dtype=float)
        if values.size != n * width:
            raise ValueError(f'SensorsBatch.{name}: {values.size} values for count {n} '
                             f'(expected {n * width})')
        arrays[name] = values.reshape(n, width) if name in ARRAY_FIELDS else values
    commands = np.asarray(msg.wheel_cmd_rad_s, dtype=float)
    if stamps.size != n or commands.size != 4 * n:
        raise ValueError(f'SensorsBatch: stamp_s has {stamps.size}, wheel_cmd_rad_s '
                         f'{commands.size} values for count {n}')
    readings = []
    for k in range(n):
        reading = SensorReading(stamp_s=float(stamps[k]))
        for name in SCALAR_FIELDS:
            setattr(reading, name, float(arrays[name][k]))
        for name in ARRAY_FIELDS:
            setattr(reading, name, arrays[name][k].copy())
        readings.append(reading)
    return readings, commands.reshape(n, 4)
