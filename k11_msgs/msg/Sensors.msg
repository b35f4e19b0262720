# The unified sensor stream of the K11 (paper Table 1 and section 4.1.4).
# Published by the simulator (k11_sim) and by the hardware bridge (k11_hw) alike,
# on /k11/sensors. NaN in any field means "no reading" (sensor absent, stale or
# dropped out). Arrays of 4 are in wheel order FL, FR, BL, BR. Arrays of 24 are
# cells 01..24: string A = cells 01-12, string B = cells 13-24.

std_msgs/Header header  # stamp = sample time (sim time under use_sim_time); frame_id "base_link"

# Phone GPS (eqs. 29-31), WGS84.
float64 gps_latitude_deg    # deg, north positive
float64 gps_longitude_deg   # deg, east positive
float64 gps_altitude_m      # m above the ellipsoid

# Phone IMU, body frame base_link (x forward, y left, z up).
float64[3] gyro_rad_s       # rad/s, roll/pitch/yaw rates (eqs. 35-37)
float64[3] accel_m_s2       # m/s^2, specific force; eqs. 32-34 (z = +9.81 at rest)
float64[3] mag_ut           # uT, magnetic field (eqs. 38-40)

float64[4] motor_temperature_degc   # degC, motor surface (thermocouple) temperature T_s
float64[24] cell_temperature_degc   # degC, cell surface temperature
float64[24] cell_voltage_v          # V, cell terminal voltage
float64[4] encoder_counts           # counts, cumulative wheel encoder position (float so NaN can mark "no reading")
float64[4] wheel_speed_rad_s        # rad/s, wheel angular speed reported by the motor controller (+ = forward)
float64 bus_current_a               # A, total current from the battery to the power bus (i)
float64[4] motor_current_a          # A, current on the line from the bus to each motor controller (i_bw, eq. 11)
