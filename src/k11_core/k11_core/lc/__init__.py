"""Locomotion controller (LC) core, ROS-free (paper §6).

    estimator    PoseEstimator: EKF over (x, y, theta, v, omega) from GPS, magnetometer,
                 wheel odometry and gyro (eqs 29-40 inverted)
    controllers  the two control laws: proportional (eqs 46-51) and friction_robust
                 (eqs 52-57, the paper's differential-speed controller)
    follower     WaypointFollower: plans, guidance, arrivals, progress
    locomotion   LocomotionController.step (one call per Sensors message)
    diagnosis    DiagnosisBook: the latest diagnosis per diagnoser, combined into friction
                 multipliers and excluded pose channels

See src/k11_core/LC.md for equations -> code, parameters and measured figures.
"""
from .controllers import (
                          FrictionDiagnosis,
                          differential_factors,
                          differential_speed_command,
                          friction_coefficients,
                          friction_multipliers_from_candidates,
                          pose_channel_of,
                          pose_channels_from_candidates,
                          proportional_command,
                          proportional_side_speeds,
                          saturate_side_speeds,
)
from .diagnosis import (
                          MAX_CANDIDATES,
                          STATUS_NAMES,
                          Candidate,
                          DiagnoserState,
                          DiagnosisBook,
                          DiagnosisUpdate,
                          parse_diagnosers,
)
from .estimator import (
                          DEFAULT_P0,
                          POSE_CHANNELS,
                          EstimatorNoise,
                          PoseEstimate,
                          PoseEstimator,
                          SensorGeometry,
                          gps_to_local,
                          local_to_gps,
                          magnetometer_heading,
                          odometry_speed,
                          wrap_angle,
)
from .follower import (
                          FollowerParams,
                          Guidance,
                          PlanWaypoint,
                          Progress,
                          ReachedEvent,
                          WaypointFollower,
                          plan_from_mission,
                          validate_plan,
)
from .locomotion import (
                          CONTROL_LAWS,
                          CONTROLLER_CHOICES,
                          FRICTION_ROBUST,
                          PROPORTIONAL,
                          LcStatus,
                          LocomotionController,
)

__all__ = [
    'FrictionDiagnosis', 'differential_factors', 'differential_speed_command',
    'friction_coefficients', 'friction_multipliers_from_candidates', 'proportional_command',
    'pose_channel_of', 'pose_channels_from_candidates', 'POSE_CHANNELS',
    'proportional_side_speeds', 'saturate_side_speeds', 'DEFAULT_P0', 'EstimatorNoise',
    'PoseEstimate', 'PoseEstimator', 'SensorGeometry', 'gps_to_local', 'local_to_gps',
    'magnetometer_heading', 'odometry_speed', 'wrap_angle', 'FollowerParams', 'Guidance',
    'LcStatus', 'LocomotionController', 'PlanWaypoint', 'Progress', 'ReachedEvent',
    'WaypointFollower', 'plan_from_mission', 'validate_plan',
    'CONTROL_LAWS', 'CONTROLLER_CHOICES', 'FRICTION_ROBUST', 'PROPORTIONAL',
    'MAX_CANDIDATES', 'STATUS_NAMES', 'Candidate', 'DiagnoserState', 'DiagnosisBook',
    'DiagnosisUpdate', 'parse_diagnosers',
]
