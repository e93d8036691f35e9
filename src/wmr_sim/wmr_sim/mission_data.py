"""What a mission bag holds, as arrays: the data model of the report (no rclpy, no matplotlib).

``wmr_sim.report.read_mission`` fills :class:`MissionData` from a bag; ``wmr_sim.report``
computes the summary from it and ``wmr_sim.report_plots`` draws it. Both import this module,
neither imports the other's internals: the report calls the plots, the plots only read data.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from wmr_common.geometry import RowMajorCells

__all__ = ['OCCUPIED_THRESHOLD', 'MissionData', 'OccupancyMap']

OCCUPIED_THRESHOLD = 50  # occupancy [0..100] at and above which a map cell is an obstacle


@dataclass
class OccupancyMap(RowMajorCells):
    """An occupancy grid: ``data[row, col]`` in [-1, 100], cell (0, 0) at ``origin``."""

    data: np.ndarray  # (height, width) int
    resolution: float  # [m] cell side
    origin_x: float  # [m] map frame position of the grid's corner
    origin_y: float  # [m]
    origin_yaw: float = 0.0  # [rad]

    def extent(self) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) [m] for imshow, ignoring any rotation of the origin."""
        return (self.origin_x, self.origin_x + self.width * self.resolution,
                self.origin_y, self.origin_y + self.height * self.resolution)


@dataclass
class MissionData:
    """The time series of one run, times in sim seconds (absolute; see ``t0``)."""

    bag: str
    t0: float = 0.0  # [s] first sim time in the bag, the origin of the plots
    odom_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    odom_xy: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))  # [m]
    odom_yaw: np.ndarray = field(default_factory=lambda: np.empty(0))  # [rad]
    plan: np.ndarray | None = None  # (n, 2) [m] last /plan
    waypoints: np.ndarray | None = None  # (n, 2) [m] last /waypoints
    # every plan of the run, (stamp [s], (n, 2) [m]) in bag order: more than one when the
    # planner replanned (dynamic environments, issue 12)
    plans: list[tuple[float, np.ndarray]] = field(default_factory=list)  # /plan
    waypoint_paths: list[tuple[float, np.ndarray]] = field(default_factory=list)  # /waypoints
    scenario: Any = None  # the run's wmr_sim.scenario.Scenario (dynamic obstacles), or None
    # /world/contacts: (stamp [s], kind 'static' | 'dynamic', scenario index or -1)
    contacts: list[tuple[float, str, int]] = field(default_factory=list)
    # /planner/replans: (stamp [s], reason, succeeded, planning_time [s])
    replan_events: list[tuple[float, str, bool, float]] = field(default_factory=list)
    monitor_stops: int | None = None  # the controller's collision-monitor stops, last state
    goal: tuple[float, float] | None = None  # [m]
    goal_t: float | None = None  # [s] first /goal_pose
    occupancy: OccupancyMap | None = None
    pheromone: OccupancyMap | None = None
    state_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    distance_error: np.ndarray = field(default_factory=lambda: np.empty(0))  # [m]
    heading_error: np.ndarray = field(default_factory=lambda: np.empty(0))  # [rad]
    waypoint_count: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=int))
    goal_reached: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=bool))
    law: str | None = None
    command_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    command: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))  # [m/s] left, right
    speed_t: np.ndarray = field(default_factory=lambda: np.empty(0))
    speed: np.ndarray = field(default_factory=lambda: np.empty((0, 2)))  # [m/s] left, right
    message_counts: dict[str, int] = field(default_factory=dict)
    recovered: list[dict[str, Any]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
