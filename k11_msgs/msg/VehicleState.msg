# Estimated rover state (pose and velocities) from the locomotion controller's
# estimator, on /k11/vehicle_state. Frame "map": local ENU with origin at w0
# (x east, y north), theta counter-clockwise from +x.

std_msgs/Header header  # frame_id "map"
float64 x_m             # m, east of w0
float64 y_m             # m, north of w0
float64 theta_rad       # rad, heading, in [-pi, pi]
float64 v_m_s           # m/s, forward speed (body x)
float64 omega_rad_s     # rad/s, yaw rate
float64[25] covariance  # 5x5 row-major covariance of (x, y, theta, v, omega), SI units squared
string estimator        # name of the estimator, e.g. "k11_lc/ekf"
