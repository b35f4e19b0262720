"""What a value becomes on its way through a message: the one home of each encoding the
graph applies between nodes (ROS-free).

Most of what the nodes exchange is float64 and crosses the middleware unchanged. A few
values do not, and a reasoner or a record downstream sees the changed value:

* **stamps** (``builtin_interfaces/Time``): whole seconds and nanoseconds, so a time in
  seconds comes back rounded to 1 ns, and NaN or a time <= 0 becomes the zero time
  (:func:`stamp_parts`, :func:`stamp_seconds`, :func:`through_stamp`);
* **the yaw of an odometry message** (``nav_msgs/Odometry``): a quaternion, read back
  by the reasoners (:func:`yaw_from_quaternion`) and by the recorder
  (:func:`recorder_yaw`) with two formulas of their own;
* **the battery power of a sensors batch**, which the decision maker takes without
  building the readings (:func:`bus_power`).

``k11_conversions`` (the messages) and the in-process engine (``k11_inprocess.engine``,
no messages) both call these, so both give the same records, bit for bit.
"""
from __future__ import annotations

import math
from typing import Tuple

import numpy as np

NS_PER_S = 1_000_000_000


def stamp_parts(t_s: float) -> Tuple[int, int]:
    """Seconds -> (sec, nanosec) of a ``builtin_interfaces/Time``; NaN or <= 0 -> (0, 0)."""
    if not math.isfinite(t_s) or t_s <= 0.0:
        return 0, 0
    sec = int(t_s)
    nanosec = int(round((t_s - sec) * 1e9))
    if nanosec >= NS_PER_S:
        sec, nanosec = sec + 1, nanosec - NS_PER_S
    return sec, nanosec


def stamp_seconds(sec: int, nanosec: int) -> float:
    """(sec, nanosec) -> seconds, as every node reads a stamp."""
    return sec + nanosec * 1e-9


def through_stamp(t_s: float) -> float:
    """``t_s`` as a node reads it back from a stamp (1 ns resolution; NaN, <= 0 -> 0.0)."""
    return stamp_seconds(*stamp_parts(t_s))


def time_or_nan(t_s: float) -> float:
    """A diagnosis time read back from a stamp: the zero time ("not yet") -> NaN."""
    t_s = through_stamp(t_s)
    return t_s if math.isfinite(t_s) and t_s > 0.0 else math.nan


def yaw_quaternion(theta_rad: float) -> Tuple[float, float]:
    """(z, w) of the planar orientation ``theta_rad`` (x = y = 0)."""
    return math.sin(theta_rad / 2.0), math.cos(theta_rad / 2.0)


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """The yaw of a quaternion, as the reasoners read an odometry message's heading."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def recorder_yaw(z: float, w: float) -> float:
    """The yaw the run's recorder reads from a planar quaternion's (z, w)."""
    return 2.0 * math.atan2(z, w)


def bus_power(current_a: np.ndarray, cells_v: np.ndarray) -> np.ndarray:
    """Battery power per sample, W: bus current (n) times the mean of the two strings'
    cell-voltage sums (``cells_v``: n x 24, string A's 12 cells first)."""
    half = cells_v.shape[1] // 2
    return current_a * 0.5 * (cells_v[:, :half].sum(axis=1) + cells_v[:, half:].sum(axis=1))
