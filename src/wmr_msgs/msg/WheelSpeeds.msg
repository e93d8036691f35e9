# Wheel rim linear speeds of a differential-drive robot (V_L, V_R of thesis eq. 3.3).
# Used as the command from the controller to the motors on /wheel_cmd.
# header.stamp: the (sim) time the command was computed; header.frame_id: base_link.

std_msgs/Header header

float64 left   # [m/s] left wheel rim speed, positive drives the robot forward
float64 right  # [m/s] right wheel rim speed, positive drives the robot forward
