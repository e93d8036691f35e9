"""Record node: records topics to a rosbag2-compatible MCAP bag."""

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


class RecordNode(Node):
    """Placeholder node: starts, announces itself and spins."""

    def __init__(self) -> None:
        super().__init__('record')
        self.get_logger().info('record started (placeholder)')


def main(args=None) -> None:
    rclpy.init(args=args)
    node = RecordNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
