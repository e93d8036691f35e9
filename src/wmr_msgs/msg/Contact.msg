# A contact of the robot's disc with the world, published on world/contacts when it begins
# (wmr_sim world node; wmr_sim.contact). A contact lasts until the robot is clear again and is
# reported once.

std_msgs/Header header           # stamp: sim time the contact began; frame_id: map

string STATIC=static
string DYNAMIC=dynamic

geometry_msgs/Point position     # [m] the robot's centre (map frame)
string kind                      # STATIC (a map cell) or DYNAMIC (a scenario obstacle)
int32 obstacle                   # scenario index of the obstacle; -1 for STATIC
int32 cell_x                     # the touched map cell (STATIC); -1 for DYNAMIC
int32 cell_y
geometry_msgs/Point touched      # [m] the touched obstacle's point nearest the robot's centre
float64 clearance                # [m] <= 0: the robot's clearance then (minus the overlap)
uint32 count                     # contacts begun so far, this one included
