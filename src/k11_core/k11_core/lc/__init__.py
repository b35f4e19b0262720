"""Locomotion controller (LC) core, ROS-free (paper §6).

    estimator    PoseEstimator: EKF over (x, y, theta, v, omega) from GPS, magnetometer,
                 wheel odometry and gyro (eqs 29-40 inverted)
    controllers  proportional (eqs 46-51) and differential-speed (eqs 52-57) controllers
    follower     WaypointFollower and LocomotionController.step (one call per Sensors message)

See src/k11_core/LC.md for equations -> code, parameters and measured figures.
"""
from .controllers import (FrictionDiagnosis, differential_factors, differential_speed_command,
                          friction_coefficients, friction_multipliers_from_candidates,
                          pose_channels_from_candidates,
                          proportional_command, proportional_side_speeds, saturate_side_speeds)
from .estimator import (DEFAULT_P0, POSE_CHANNELS, EstimatorNoise, PoseEstimate, PoseEstimator,
                        SensorGeometry,
                        gps_to_local, local_to_gps, magnetometer_heading, odometry_speed,
                        wrap_angle)
from .follower import (FollowerParams, Guidance, LcStatus, LocomotionController, PlanWaypoint,
                       Progress, ReachedEvent, WaypointFollower, plan_from_mission, validate_plan)

__all__ = [
    'FrictionDiagnosis', 'differential_factors', 'differential_speed_command',
    'friction_coefficients', 'friction_multipliers_from_candidates', 'proportional_command',
    'pose_channels_from_candidates', 'POSE_CHANNELS',
    'proportional_side_speeds', 'saturate_side_speeds', 'DEFAULT_P0', 'EstimatorNoise',
    'PoseEstimate', 'PoseEstimator', 'SensorGeometry', 'gps_to_local', 'local_to_gps',
    'magnetometer_heading', 'odometry_speed', 'wrap_angle', 'FollowerParams', 'Guidance',
    'LcStatus', 'LocomotionController', 'PlanWaypoint', 'Progress', 'ReachedEvent',
    'WaypointFollower', 'plan_from_mission', 'validate_plan',
]
