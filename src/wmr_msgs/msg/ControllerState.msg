# State of the go-to-goal controller, published on /controller/state at every control step.

std_msgs/Header header

string law               # name of the active control law, e.g. "f3mpi"
float64 distance_error   # [m] distance from the robot to the active waypoint
float64 heading_error    # [rad] bearing to the active waypoint minus robot heading, wrapped to [-pi, pi]
float64 left_command     # [m/s] commanded left wheel rim speed
float64 right_command    # [m/s] commanded right wheel rim speed
uint32 waypoint_index    # index of the active waypoint in the current plan (0-based)
uint32 waypoint_count    # number of waypoints in the current plan (0: no goal)
bool goal_reached        # true once the final waypoint is within goal_tolerance; wheels are stopped
builtin_interfaces/Time plan_stamp  # header stamp of the plan (Path or goal) last taken, an empty
                                    # Path's too, so a client knows which plan the state is about

# the collision monitor (wmr_control.collision_monitor, issue 12): what it did to this step's
# command; the commands above are what was sent, after it
uint8 MONITOR_NONE=0                # as nav2_msgs/CollisionMonitorState DO_NOTHING
uint8 MONITOR_STOP=1
uint8 MONITOR_SLOWDOWN=2
uint8 monitor_action     # MONITOR_NONE (also with no scan received yet: the monitor is off)
string monitor_reason    # 'clear', 'stop zone', 'slowdown zone', 'held', 'no scan', 'turning in place', 'off'
uint32 monitor_stops     # stops the stop zone has started so far
