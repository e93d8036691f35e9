"""A complete simulated robot for the graph tests: motors, robot, controller (and planner,
navigator), in a NodeGraph's namespace, started paused and let go once matched.

The start-up follows the mission's (docs/architecture.md, "A run, step by step"): the robot
holds sim time until every node is visible and each publisher that nothing re-sends once sim
time runs has matched every subscription the graph shows for its topic (its own match report,
``wmr_common.matching``), so no node misses the start to discovery.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ament_index_python.packages import get_package_share_directory
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from wmr_common.matching import latest_reports, unmatched
from wmr_sim.graph import NodeGraph, NodeProcess

__all__ = ['PARAMS_FILE', 'SimRobot']

PARAMS_FILE = Path(get_package_share_directory('wmr_sim')) / 'config' / 'thesis_robot.yaml'
TIMEOUT = 180.0  # [s] wall; discovery on a loaded 2-core machine can be slow


@dataclass
class SimRobot:
    """One robot's processes in ``graph`` (its namespace, its clock)."""

    graph: NodeGraph
    processes: dict[str, NodeProcess] = field(default_factory=dict)
    cmd_vel: bool = False

    @classmethod
    def start(cls, graph: NodeGraph, *, pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
              real_time_factor: float = 4.0, cmd_vel: bool = False,
              motor: dict | None = None, robot: dict | None = None,
              controller: dict | None = None, planner: dict | None = None,
              navigator: dict | None = None, files: dict[str, Path] | None = None
              ) -> SimRobot:
        """Start the robot's nodes (a planner or navigator only if given its parameters);
        ``files``: a params file per node label (motors and robot: the thesis robot's), read
        before the parameters given here."""
        sim = {'use_sim_time': True}
        files = {'motor': PARAMS_FILE, 'robot': PARAMS_FILE, **(files or {})}
        self = cls(graph, cmd_vel=cmd_vel)
        for side in ('left', 'right'):
            self.processes[f'motor_{side}'] = graph.start(
                'wmr_sim', 'motor', name=f'motor_{side}', params_file=files['motor'],
                parameters={**sim, 'side': side, 'command_wait': 5.0, **(motor or {})})
        self.processes['robot'] = graph.start(
            'wmr_sim', 'robot', name='robot', params_file=files['robot'],
            parameters={'x': pose[0], 'y': pose[1], 'theta': pose[2],
                        'real_time_factor': real_time_factor, 'paused': True,
                        'publish_rate': 100.0, 'cmd_vel_input': cmd_vel, **(robot or {})})
        self.processes['controller'] = graph.start(
            'wmr_control', 'controller', name='controller', params_file=files.get('controller'),
            parameters={**sim, 'command_output': 'cmd_vel' if cmd_vel else 'wheel_cmd',
                        **(controller or {})})
        if planner is not None:
            self.processes['planner'] = graph.start(
                'wmr_planner', 'planner', name='planner', params_file=files.get('planner'),
                parameters={**sim, **planner})
        if navigator is not None:
            self.processes['navigator'] = graph.start(
                'wmr_control', 'navigator', name='navigator',
                params_file=files.get('navigator'), parameters={**sim, **navigator})
        return self

    def topic(self, name: str) -> str:
        return self.graph.topic(name)

    def publishers_that_matter(self) -> list[tuple[str, str]]:
        command = 'cmd_vel' if self.cmd_vel else 'wheel_cmd'
        pairs = [('controller', self.topic(command)), ('controller',
                                                       self.topic('controller/state')),
                 ('robot', self.graph.clock_topic), ('robot', self.topic('odom'))]
        if self.cmd_vel:
            pairs.append(('robot', self.topic('wheel_cmd')))
        return pairs

    def wait_until_matched(self, probe, minimum: dict[str, int] | None = None,
                           timeout: float = TIMEOUT) -> None:
        """Every node visible, and every publisher that matters matched with every
        subscription of its topic (at least ``minimum[topic]``, relative names)."""
        node = probe.node
        names = set(self.processes)
        namespace = self.graph.namespace or '/'

        def visible() -> bool:
            return names <= {name for name, ns in node.get_node_names_and_namespaces()
                             if ns == namespace}
        probe.wait_for(visible, timeout, f'nodes {sorted(names)} in {namespace}')
        least = {self.topic(topic): count for topic, count in (minimum or {}).items()}
        least.setdefault(self.topic('wheel_cmd'), 2)

        def matched() -> bool:
            expected = {(label, topic): max(node.count_subscribers(topic), least.get(topic, 1))
                        for label, topic in self.publishers_that_matter()}
            reported = {(label, topic): count for label in {'controller', 'robot'}
                        for topic, count in latest_reports(
                            self.processes[label].output()).items()}
            return not unmatched(expected, reported)
        probe.wait_for(matched, timeout, f'the publishers of {namespace} matched')

    def unpause(self, probe, timeout: float = TIMEOUT) -> None:
        self.set_parameter(probe, 'robot', 'paused', False, timeout)

    def set_parameter(self, probe, node: str, name: str, value, timeout: float = TIMEOUT):
        client = probe.node.create_client(SetParameters, self.topic(f'{node}/set_parameters'))
        request = SetParameters.Request(parameters=[Parameter(name, value=value)
                                                    .to_parameter_msg()])
        result = probe.call(client, request, timeout=timeout, resend_after=20.0).results[0]
        probe.node.destroy_client(client)
        assert result.successful, result.reason
        return result
