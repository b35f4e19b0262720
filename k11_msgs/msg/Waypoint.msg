# One mission waypoint w_i = {(x_i, y_i), r_i} (paper section 5), in frame "map"
# (local ENU, origin at w0, x east, y north).

uint32 id         # waypoint id, stable for the mission (w0 = 0, goals 1..N)
float64 x_m       # m, east of w0
float64 y_m       # m, north of w0
float64 reward    # reward r_i for visiting it (dimensionless score)
