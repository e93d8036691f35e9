"""Controller node: turns goal error into wheel speed commands."""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class ControllerNode(Node):
    """Placeholder node: starts, announces itself and spins."""

    def __init__(self) -> None:
        super().__init__('controller')
        self.get_logger().info('controller started (placeholder)')


def main(args=None) -> None:
    rclpy.init(args=args)
    node = ControllerNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
