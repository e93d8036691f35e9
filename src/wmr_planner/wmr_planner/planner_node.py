"""Planner node: serves /plan_path (wmr_msgs/srv/PlanPath)."""

import time

import rclpy
from geometry_msgs.msg import PoseStamped
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from wmr_msgs.srv import PlanPath

from wmr_planner import straight_line


class PlannerNode(Node):
    """Placeholder planner: answers PlanPath with the straight segment start-goal."""

    def __init__(self) -> None:
        super().__init__('planner')
        self.plan_service = self.create_service(PlanPath, 'plan_path', self.plan_path_callback)
        self.get_logger().info('planner started (placeholder), serving /plan_path')

    def plan_path_callback(self, request: PlanPath.Request,
                           response: PlanPath.Response) -> PlanPath.Response:
        began = time.perf_counter()
        start = (request.start.pose.position.x, request.start.pose.position.y)
        goal = (request.goal.pose.position.x, request.goal.pose.position.y)
        try:
            points, length = straight_line.plan(start, goal)
        except ValueError as error:
            response.error_code = PlanPath.Response.GOAL_OUTSIDE_MAP
            response.error_msg = str(error)
            return response
        response.path.header.frame_id = 'map'
        for x, y in points:
            pose = PoseStamped()
            pose.header.frame_id = 'map'
            pose.pose.position.x, pose.pose.position.y = x, y
            pose.pose.orientation.w = 1.0
            response.path.poses.append(pose)
        response.length = response.raw_length = length
        elapsed = time.perf_counter() - began
        response.planning_time.sec = int(elapsed)
        response.planning_time.nanosec = int((elapsed % 1.0) * 1e9)
        response.error_code = PlanPath.Response.NONE
        return response


def main(args=None) -> None:
    rclpy.init(args=args)
    node = PlannerNode()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
