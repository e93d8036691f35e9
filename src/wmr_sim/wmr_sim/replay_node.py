"""Replay node: plays a recorded bag back onto the graph."""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class ReplayNode(Node):
    """Placeholder node: starts, announces itself and spins."""

    def __init__(self) -> None:
        super().__init__('replay')
        self.get_logger().info('replay started (placeholder)')


def main(args=None) -> None:
    rclpy.init(args=args)
    node = ReplayNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
