# One block of the unified sensor stream (k11_msgs/Sensors), for reasoners that
# do not need every sample delivered one by one (diagnosers, prognosers, bag
# tools): n consecutive samples, one flat array per field. Published by the
# simulator on /k11/sensors_batch beside the 20 Hz /k11/sensors, once per sync
# block (1 s of samples by default). Every sample of /k11/sensors is in exactly
# one batch, in order. Field meanings and units are those of Sensors.msg.
#
# Layout: a scalar field of Sensors is an array of n (sample k at [k]); an
# array field of width w (3, 4 or 24) is n*w values, row-major: sample k's
# values at [k*w, (k+1)*w). NaN = no reading, as in Sensors.

std_msgs/Header header      # stamp = the last sample's stamp; frame_id "base_link"
uint32 count                # n, samples in this batch

float64[] stamp_s           # n, s: each sample's stamp (the header.stamp of its Sensors message)
float64[] gps_latitude_deg  # n
float64[] gps_longitude_deg # n
float64[] gps_altitude_m    # n
float64[] gyro_rad_s        # n*3
float64[] accel_m_s2        # n*3
float64[] mag_ut            # n*3
float64[] motor_temperature_degc  # n*4
float64[] cell_temperature_degc   # n*24
float64[] cell_voltage_v          # n*24
float64[] encoder_counts          # n*4
float64[] wheel_speed_rad_s       # n*4
float64[] bus_current_a           # n
float64[] motor_current_a         # n*4

# The wheel command (rad/s, FL FR BL BR) the locomotion controller answered
# each sample with, i.e. the input u applied from that sample's stamp to the
# next one (what /k11/wheel_cmd carries): n*4; NaN where not known.
float64[] wheel_cmd_rad_s
