# wmr's controller, navigator and planner for a TurtleBot3 Burger (ROBOTIS e-Manual: wheel
# separation 0.160 m, wheel radius 0.033 m, at most 0.22 m/s and 2.84 rad/s), real or in
# Gazebo (turtlebot3_gazebo, Jazzy: cmd_vel is geometry_msgs/TwistStamped, odom -> base_footprint
# on tf). The thesis robot's values are in wmr_sim's config/thesis_robot.yaml; what changes for
# another diff-drive base is here (README, "Driving a real base"):
#   --ros-args --params-file install/wmr_control/share/wmr_control/config/turtlebot3_burger.yaml
# Add -p use_sim_time:=true with Gazebo (its /clock); a real robot runs on wall time.
controller:
  ros__parameters:
    command_output: cmd_vel        # TwistStamped on cmd_vel, what the base's driver takes
    wheel_separation: 0.16         # [m] L of eq. 3.3: cmd_vel angular.z = (V_R - V_L) / L
    max_wheel_speed: 0.22          # [m/s] wheel rim limit: 0.22 m/s straight, 2.75 rad/s on the spot
    goal_tolerance: 0.05           # [m] a small robot stops closer
    switching_radius: 0.1          # [m]
    lookahead: 0.3                 # [m] carrot distance, about three robot lengths
    fuzzy.min_distance_universe: 0.5  # [m] floor of the automatic distance universe
    control_rate: 50.0             # [Hz] the base's odometry comes at ~30 Hz
navigator:
  ros__parameters:
    goal_tolerance: 0.08           # [m] at least the controller's goal_tolerance
    footprint_radius: 0.105        # [m] the Burger's disc, for the footprint marker
    base_frame_id: base_footprint  # TurtleBot3's base frame on tf
planner:
  ros__parameters:
    robot_radius: 0.15             # [m] inflation: the Burger's 0.105 m and a margin
