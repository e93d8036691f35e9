"""wmr_sim: differential-drive kinematics, DC-motor model, batch simulator and their ROS 2 nodes."""
