# Commanded wheel speeds, the input u_w of the motor speed controllers (eq. 10).
# Published by the locomotion controller on /k11/wheel_cmd; consumed by the
# simulator or the hardware bridge. Non-finite values are refused; values beyond
# the motor limit are clamped (with a logged warning) by the consumer.

std_msgs/Header header          # stamp = time the command was computed; frame_id "base_link"
float64[4] wheel_speed_rad_s    # rad/s, FL, FR, BL, BR (+ = forward)
string source                   # who commanded it, e.g. "k11_lc/proportional"
