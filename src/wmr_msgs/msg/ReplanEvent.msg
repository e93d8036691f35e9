# One replanning attempt of the planner (issue 12), published on planner/replans: why it
# replanned, how long it took and what came of it. The plan itself goes on waypoints and plan.

std_msgs/Header header           # stamp: sim time of the attempt; frame_id: map

string BLOCKED=blocked           # the obstacle layer blocks the rest of the route
string PERIOD=period             # replan_period of sim time passed since the last plan

string reason                    # BLOCKED or PERIOD
bool succeeded                   # a new plan was sent on waypoints
string error                     # why not (the planner's error), empty on success
float64 planning_time            # [s] wall time of the attempt (search and smoothing)
float64 length                   # [m] the new plan's length (0 when none)
float64 blocked_distance         # [m] along the route to the first blocked point (BLOCKED), else -1
uint32 replans                   # plans sent by replanning so far, this one included
uint32 attempts                  # attempts so far, this one included
bool warm_start                  # the colony started from the previous pheromone
