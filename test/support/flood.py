"""A flood publisher process (``python test/support/flood.py POSES``): a POSES-pose
/waypoints in the frame 'elsewhere' every 10 ms until stopped.

A path in a frame the controller refuses is cheap for it to refuse and costly to convert
(every pose becomes a Python object inside rclpy's take), so most of the controller's time goes
into taking messages: the moment D8's shutdown race needs (issue 16).
"""

from __future__ import annotations

import sys
import time


def main(argv: list[str]) -> int:
    import rclpy
    from geometry_msgs.msg import PoseStamped
    from nav_msgs.msg import Path
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    rclpy.init()
    node = rclpy.create_node('flood')
    publisher = node.create_publisher(Path, '/waypoints', QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL))
    path = Path()
    path.header.frame_id = 'elsewhere'
    for k in range(int(argv[0])):
        pose = PoseStamped()
        pose.pose.position.x = 0.01 * k
        path.poses.append(pose)
    print('FLOODING', flush=True)
    try:
        while True:
            publisher.publish(path)
            time.sleep(0.01)
    except KeyboardInterrupt:
        pass
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
