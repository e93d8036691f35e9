"""Motor node: simulates one wheel's DC motor."""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class MotorNode(Node):
    """Placeholder node: starts, announces itself and spins."""

    def __init__(self) -> None:
        super().__init__('motor')
        self.get_logger().info('motor started (placeholder)')


def main(args=None) -> None:
    rclpy.init(args=args)
    node = MotorNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
