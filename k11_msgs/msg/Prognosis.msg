# The output of a prognoser (PX), on /k11/prognosis: RUL for every EOL
# constraint, conditioned on a plan and speed.

std_msgs/Header header
string prognoser                        # e.g. "k11_px/ukf_mc"
builtin_interfaces/Time prediction_time # time the prediction was made from
float64 horizon_s                       # s, how far ahead it looked
uint32 plan_id                          # the plan (WaypointList.plan_id) the future use is taken from; 0 = current command held
float64 conditioned_speed_m_s           # m/s, cruise speed assumed for the future use
EolPrediction[] events
