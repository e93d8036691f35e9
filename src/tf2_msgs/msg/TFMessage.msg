# The transforms of the tf tree published in one message on /tf and /tf_static.
# Written for wmr from tf2_msgs' interface (ros2/geometry2, Jazzy): the same name and field, so
# the same RIHS01 type hash as the upstream package.
geometry_msgs/TransformStamped[] transforms
