# Progress of the locomotion controller through the current plan, on /k11/mission_progress.

uint8 STATE_IDLE=0          # no plan yet
uint8 STATE_DRIVING=1       # driving to current_waypoint_id
uint8 STATE_COMPLETE=2      # every waypoint of the plan reached; stopped
uint8 STATE_STALE=3         # sensors stale: commanding zero speed
uint8 STATE_STOPPED=4       # stopped for another reason (see message), e.g. an EOL event

std_msgs/Header header
uint8 state
uint32 plan_id                    # WaypointList.plan_id being executed
int64 current_waypoint_id         # -1 when none
uint32[] reached_ids              # waypoints reached so far, in order
float64[] reached_times_s         # s, time each was reached
int64 last_reached_id             # the reached event: id of the waypoint just reached (-1 if none yet)
float64 reward_collected          # sum of rewards of reached waypoints
float64 distance_travelled_m      # m, estimated distance driven
float64 distance_to_waypoint_m    # m, estimated distance to the current waypoint (NaN if none)
string message                    # human-readable reason for the state
