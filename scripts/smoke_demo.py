#!/usr/bin/env python3
"""Smoke demo: start the package nodes as separate processes and make one PlanPath call.

Run through ``make run`` (or ``source install/setup.bash && python scripts/smoke_demo.py``).
Prints which nodes came up, the PlanPath response, and exits 0 on success.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from wmr_msgs.srv import PlanPath

from wmr_sim.graph import NodeGraph

NODES = [
    ('wmr_sim', 'motor', 'motor_left'),
    ('wmr_sim', 'motor', 'motor_right'),
    ('wmr_sim', 'robot', 'robot'),
    ('wmr_control', 'controller', 'controller'),
    ('wmr_planner', 'planner', 'planner'),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--timeout', type=float, default=30.0, help='seconds to wait for the graph')
    args = parser.parse_args()

    domain_id = int(os.environ.get('ROS_DOMAIN_ID', '0'))
    log_dir = tempfile.mkdtemp(prefix='wmr-smoke-')
    rclpy.init(domain_id=domain_id)
    node = rclpy.create_node('smoke_demo')
    with NodeGraph(log_dir, domain_id=domain_id) as graph:
        for package, executable, name in NODES:
            graph.start(package, executable, name=name)
        deadline = time.monotonic() + args.timeout
        expected = {name for _, _, name in NODES}
        while time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.1)
            names = {n for n, _ in node.get_node_names_and_namespaces()}
            if expected <= names:
                break
        else:
            print(f'smoke demo: nodes did not come up: missing {sorted(expected - names)}; '
                  f'logs in {log_dir}', file=sys.stderr)
            return 1
        print('nodes up (separate processes): '
              + ', '.join(f'{n} (pid {p.pid})' for (_, _, n), p in zip(NODES, graph.processes)))

        client = node.create_client(PlanPath, 'plan_path')
        if not client.wait_for_service(timeout_sec=args.timeout):
            print('smoke demo: /plan_path not available', file=sys.stderr)
            return 1
        request = PlanPath.Request()
        request.use_start = True
        request.start = PoseStamped()
        request.start.pose.position.x = request.start.pose.position.y = 1.0
        request.goal.pose.position.x = request.goal.pose.position.y = 20.0
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=args.timeout)
        response = future.result()
        if response is None:
            print('smoke demo: no PlanPath response', file=sys.stderr)
            return 1
        print(f'PlanPath (1, 1) -> (20, 20): error_code={response.error_code} '
              f'poses={len(response.path.poses)} length={response.length:.4f} m '
              f'planning_time={response.planning_time.sec + response.planning_time.nanosec * 1e-9:.6f} s')
    node.destroy_node()
    rclpy.try_shutdown()
    return 0 if response.error_code == PlanPath.Response.NONE else 1


if __name__ == '__main__':
    sys.exit(main())
