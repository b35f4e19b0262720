# The simulator's true state, on /k11/ground_truth, so diagnosers and
# prognosers can be scored. Never used by the reasoners themselves.
# Arrays of 4: FL, FR, BL, BR. Arrays of 24: cells 01..24.

std_msgs/Header header            # frame_id "map"
float64 x_m                       # m, true east position from w0
float64 y_m                       # m, true north position from w0
float64 theta_rad                 # rad, true heading
float64 v_m_s                     # m/s, true forward speed
float64 omega_rad_s               # rad/s, true yaw rate
float64[4] wheel_speed_rad_s      # rad/s
float64[4] winding_current_a      # A, motor winding current i_w (eq. 10)
float64[4] battery_side_current_a # A, i_bw (eq. 11)
float64[4] motor_voltage_v        # V, applied motor voltage V_w
float64[4] winding_temp_degc      # degC, T_d (eq. 12)
float64[4] surface_temp_degc      # degC, T_s (eq. 13)
float64[24] cell_voltage_v        # V, true terminal voltage
float64[24] cell_soc              # 1, state of charge (eq. 14)
float64[24] cell_temp_degc        # degC (eq. 28)
float64 bus_voltage_v             # V, battery terminal voltage V_B
float64 bus_current_a             # A, total battery current i (incl. parasitic)
float64[2] string_current_a       # A, current of string A and B
float64 parasitic_current_a       # A, i_pl
ActiveFault[] active_faults
EolEvent[] eol_events             # every constraint violation so far
