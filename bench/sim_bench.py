#!/usr/bin/env python3
"""Simulator benchmark: batch speed and the node graph's achieved real-time factor.

Every figure is a ratio measured in this run, so it survives a noisy machine:

* batch simulator: simulated seconds per wall second at the 1 ms physics step, and that speed
  against two baselines run here on the same controller and duration: a plain per-step loop
  (the same exact motor and arc, one physics step per Python iteration) and scipy's
  ``solve_ivp`` (DOP853) integrating motors + eq. 3.9 control period by control period;
* node graph (motor_left, motor_right, robot as processes): sim seconds per wall second with
  ``real_time_factor`` 0 (unpaced), requested 5 and 10; without a controller and with a
  lock-stepped controller answering every tick (as wmr_control's node does).

Run: ``source install/setup.bash && python bench/sim_bench.py`` (or ``make bench``).
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import threading
import time
from pathlib import Path

from ros_domain import lease_domain

from wmr_sim.batch import simulate
from wmr_sim.kinematics import integrate_arc
from wmr_sim.motor import DcMotor, armature_voltage
from wmr_sim.params import THESIS_ROBOT

# the scipy reference is the tests' (test/support/references.py): the benchmark times the
# solution test_batch.py checks
sys.path.append(str(Path(__file__).resolve().parent.parent / 'test'))

GOAL = (10.0, 10.0)  # [m] the thesis's first target


def go_to_goal(t, pose, wheel_speeds):
    """A small proportional go-to-goal law (only a load for the simulator)."""
    distance = math.hypot(GOAL[0] - pose[0], GOAL[1] - pose[1])
    heading_error = math.remainder(math.atan2(GOAL[1] - pose[1], GOAL[0] - pose[0]) - pose[2],
                                   2.0 * math.pi)
    speed = min(3.0, distance)
    return speed - 2.0 * heading_error, speed + 2.0 * heading_error


def plain_loop(duration: float, physics_step: float = 1e-3, control_period: float = 0.01):
    """Baseline: the same model, one physics step per Python iteration."""
    params = THESIS_ROBOT
    left, right = DcMotor(params, physics_step), DcMotor(params, physics_step)
    state_left, state_right = left.initial_state(), right.initial_state()
    pose = (0.0, 0.0, 0.0)
    per_period = round(control_period / physics_step)
    volts = (0.0, 0.0)
    for k in range(round(duration / physics_step)):
        if k % per_period == 0:
            measured = (left.rim_speed(state_left), right.rim_speed(state_right))
            command = go_to_goal(k * physics_step, pose, measured)
            volts = (armature_voltage(command[0], params), armature_voltage(command[1], params))
        new_left, new_right = left.step(state_left, volts[0]), right.step(state_right, volts[1])
        pose = integrate_arc(pose, params.wheel_radius * (new_left[-1] - state_left[-1]),
                             params.wheel_radius * (new_right[-1] - state_right[-1]),
                             params.wheel_separation)
        state_left, state_right = new_left, new_right
    return pose


def best_of(runs: int, function, *args):
    best, result = math.inf, None
    for _ in range(runs):
        start = time.perf_counter()
        result = function(*args)
        best = min(best, time.perf_counter() - start)
    return best, result


def bench_batch(duration: float) -> None:
    from support.references import scipy_reference  # test/ is on sys.path (above)

    simulate(go_to_goal, 1.0)  # warm-up
    batch_time, batch = best_of(3, simulate, go_to_goal, duration)
    loop_time, loop_pose = best_of(1, plain_loop, duration)
    ivp_time, ivp_pose = best_of(1, scipy_reference, go_to_goal, THESIS_ROBOT, duration, 1e-9)
    speed = duration / batch_time
    print(f'batch simulator, {duration:g} s simulated at a 1 ms physics step, 10 ms control:')
    print(f'  speed                      {speed:10.0f} x real time (target >= 200 x)')
    print(f'  vs plain per-step loop     {loop_time / batch_time:10.1f} x faster '
          f'({duration / loop_time:.0f} x real time); final pose differs by '
          f'{math.dist(batch.final_pose[:2], loop_pose[:2]):.1e} m')
    print(f'  vs scipy solve_ivp DOP853  {ivp_time / batch_time:10.1f} x faster '
          f'({duration / ivp_time:.0f} x real time); final pose differs by '
          f'{math.dist(batch.final_pose[:2], ivp_pose[:2]):.1e} m')


def bench_graph(window: float) -> None:
    import rclpy
    from ament_index_python.packages import get_package_share_directory
    from rcl_interfaces.srv import SetParameters
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    from wmr_msgs.msg import WheelSpeeds
    from wmr_sim.graph import NodeGraph

    params_file = Path(get_package_share_directory('wmr_sim')) / 'config' / 'thesis_robot.yaml'
    domain, lock = lease_domain()
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('sim_bench', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=lambda: _spin(executor, context), daemon=True)
    spinner.start()
    latest = {'clock': -1.0}
    answering = {'on': False}
    cmd_pub = node.create_publisher(WheelSpeeds, '/wheel_cmd', QoSProfile(depth=100))

    def clock_callback(msg: Clock) -> None:
        latest['clock'] = msg.clock.sec + msg.clock.nanosec * 1e-9
        if answering['on']:  # a controller answering every tick, stamped with the tick
            command = WheelSpeeds(left=1.0, right=1.2)
            command.header.stamp = msg.clock
            cmd_pub.publish(command)

    node.create_subscription(Clock, '/clock', clock_callback, QoSProfile(depth=100))
    set_client = node.create_client(SetParameters, '/robot/set_parameters')

    def set_robot(**values) -> None:
        request = SetParameters.Request(parameters=[
            Parameter(name, value=value).to_parameter_msg() for name, value in values.items()])
        future = set_client.call_async(request)
        deadline = time.monotonic() + 60.0
        while not future.done() and time.monotonic() < deadline:
            time.sleep(0.01)
        if not future.done() or not all(r.successful for r in future.result().results):
            raise RuntimeError(f'could not set robot parameters {values}')

    def measure() -> float:
        sim0, wall0 = latest['clock'], time.monotonic()
        time.sleep(window)
        return (latest['clock'] - sim0) / (time.monotonic() - wall0)

    with tempfile.TemporaryDirectory(prefix='wmr-sim-bench-') as logs:
        with NodeGraph(logs, domain_id=domain) as graph:
            for side in ('left', 'right'):
                graph.start('wmr_sim', 'motor', name=f'motor_{side}', params_file=params_file,
                            parameters={'side': side, 'use_sim_time': True})
            graph.start('wmr_sim', 'robot', name='robot', params_file=params_file,
                        parameters={'real_time_factor': 0.0, 'paused': True})
            if not set_client.wait_for_service(timeout_sec=120.0):
                raise RuntimeError('robot did not come up')
            deadline = time.monotonic() + 120.0
            while cmd_pub.get_subscription_count() < 2 and time.monotonic() < deadline:
                time.sleep(0.05)
            set_robot(paused=False)
            print(f'node graph (3 processes, 10 ms ticks), measured over {window:g} s wall each:')
            for controller in (False, True):
                answering['on'] = controller
                label = 'with lock-stepped controller' if controller else 'no controller'
                for requested in (0.0, 5.0, 10.0):
                    set_robot(real_time_factor=requested)
                    time.sleep(0.5)
                    achieved = measure()
                    wanted = 'unpaced' if requested == 0.0 else f'requested {requested:g}'
                    print(f'  {label:29s} {wanted:13s} achieved {achieved:6.2f} x real time')
            answering['on'] = False
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    spinner.join(timeout=2.0)
    lock.close()  # releases the domain


def _spin(executor, context) -> None:
    try:
        while context.ok():
            executor.spin_once(timeout_sec=0.05)
    except Exception:  # noqa: BLE001 - the context shut down under us
        pass


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=20.0, help='batch sim time [s]')
    parser.add_argument('--window', type=float, default=4.0, help='graph wall window [s]')
    parser.add_argument('--no-graph', action='store_true', help='batch simulator only')
    args = parser.parse_args()
    bench_batch(args.duration)
    if not args.no_graph:
        bench_graph(args.window)
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
