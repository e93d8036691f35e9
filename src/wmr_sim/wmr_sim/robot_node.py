"""Robot node: integrates wheel states into odometry and owns /clock."""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class RobotNode(Node):
    """Placeholder node: starts, announces itself and spins."""

    def __init__(self) -> None:
        super().__init__('robot')
        self.get_logger().info('robot started (placeholder)')


def main(args=None) -> None:
    rclpy.init(args=args)
    node = RobotNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
