"""Standard-message mirrors of the K11 streams (sensor_msgs, nav_msgs), for
ecosystem tools such as PlotJuggler and Foxglove. Shared by k11_sim, k11_hw and
k11_lc so the three publish identical views."""
import math
from dataclasses import dataclass
from typing import List, Optional, Sequence

import numpy as np
from nav_msgs.msg import Odometry
from sensor_msgs.msg import BatteryState, Imu, JointState, MagneticField, NavSatFix, NavSatStatus

from k11_core.types import STRING_SLICES, SensorReading
from k11_core.wire import yaw_quaternion

from .convert import seconds_to_time

WHEEL_JOINTS = ('wheel_fl_joint', 'wheel_fr_joint', 'wheel_bl_joint', 'wheel_br_joint')


@dataclass
class SensorMirrors:
    batteries: List[BatteryState]   # string A, string B
    imu: Imu
    navsat: NavSatFix
    magnetic_field: MagneticField
    wheel_joints: JointState


def sensor_mirrors(reading: SensorReading, encoder_counts_per_rev: float,
                   design_capacity_ah: float,
                   string_current_a: Optional[Sequence[float]] = None,
                   string_soc: Optional[Sequence[float]] = None) -> SensorMirrors:
    """The sensor_msgs views of one reading. ``string_current_a`` (discharge
    positive) and ``string_soc`` are known in simulation only; NaN otherwise."""
    stamp = seconds_to_time(reading.stamp_s)
    batteries = []
    for k, cells in enumerate(STRING_SLICES):
        msg = BatteryState()
        msg.header.stamp, msg.header.frame_id = stamp, 'base_link'
        msg.voltage = float(np.sum(reading.cell_voltage_v[cells]))
        msg.temperature = float(np.mean(reading.cell_temperature_degc[cells]))
        # ROS convention: negative current = discharging.
        msg.current = -float(string_current_a[k]) if string_current_a is not None else math.nan
        msg.percentage = float(string_soc[k]) if string_soc is not None else math.nan
        msg.charge = msg.capacity = math.nan
        msg.design_capacity = float(design_capacity_ah)
        msg.power_supply_status = (BatteryState.POWER_SUPPLY_STATUS_DISCHARGING
                                   if string_current_a is not None
                                   else BatteryState.POWER_SUPPLY_STATUS_UNKNOWN)
        msg.power_supply_health = BatteryState.POWER_SUPPLY_HEALTH_UNKNOWN
        msg.power_supply_technology = BatteryState.POWER_SUPPLY_TECHNOLOGY_LION
        msg.present = True
        msg.cell_voltage = [float(v) for v in reading.cell_voltage_v[cells]]
        msg.cell_temperature = [float(v) for v in reading.cell_temperature_degc[cells]]
        msg.location = f'string {"AB"[k]}'
        batteries.append(msg)

    imu = Imu()
    imu.header.stamp, imu.header.frame_id = stamp, 'base_link'
    imu.orientation_covariance[0] = -1.0  # no orientation estimate
    imu.angular_velocity.x, imu.angular_velocity.y, imu.angular_velocity.z = (
        float(v) for v in reading.gyro_rad_s)
    imu.linear_acceleration.x, imu.linear_acceleration.y, imu.linear_acceleration.z = (
        float(v) for v in reading.accel_m_s2)

    fix = NavSatFix()
    fix.header.stamp, fix.header.frame_id = stamp, 'base_link'
    has_fix = math.isfinite(reading.gps_latitude_deg) and math.isfinite(reading.gps_longitude_deg)
    fix.status.status = NavSatStatus.STATUS_FIX if has_fix else NavSatStatus.STATUS_NO_FIX
    fix.status.service = NavSatStatus.SERVICE_GPS
    fix.latitude = float(reading.gps_latitude_deg)
    fix.longitude = float(reading.gps_longitude_deg)
    fix.altitude = float(reading.gps_altitude_m)
    fix.position_covariance_type = NavSatFix.COVARIANCE_TYPE_UNKNOWN

    mag = MagneticField()
    mag.header.stamp, mag.header.frame_id = stamp, 'base_link'
    mag.magnetic_field.x, mag.magnetic_field.y, mag.magnetic_field.z = (
        float(v) * 1e-6 for v in reading.mag_ut)  # uT -> T

    joints = JointState()
    joints.header.stamp = stamp
    joints.name = list(WHEEL_JOINTS)
    rad_per_count = 2.0 * math.pi / encoder_counts_per_rev
    joints.position = [float(c) * rad_per_count for c in reading.encoder_counts]
    joints.velocity = [float(w) for w in reading.wheel_speed_rad_s]
    return SensorMirrors(batteries, imu, fix, mag, joints)


def odometry_msg(stamp_s: float, x_m: float, y_m: float, theta_rad: float, v_m_s: float,
                 omega_rad_s: float) -> Odometry:
    """nav_msgs/Odometry in frame map -> base_link (planar pose, yaw quaternion)."""
    odom = Odometry()
    odom.header.stamp = seconds_to_time(stamp_s)
    odom.header.frame_id = 'map'
    odom.child_frame_id = 'base_link'
    odom.pose.pose.position.x = float(x_m)
    odom.pose.pose.position.y = float(y_m)
    odom.pose.pose.orientation.z, odom.pose.pose.orientation.w = yaw_quaternion(theta_rad)
    odom.twist.twist.linear.x = float(v_m_s)
    odom.twist.twist.angular.z = float(omega_rad_s)
    return odom
