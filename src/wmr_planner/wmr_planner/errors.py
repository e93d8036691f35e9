"""One exception family for every planning failure (after nav2_core's planner_exceptions.hpp).

The node maps each class one-to-one to a ``wmr_msgs/srv/PlanPath`` error code (the ``code``
attribute holds the numeric value, so this module needs no ROS import) and sends ``str(error)``
as the human ``error_msg``. A planner never returns a partial path as if it were a plan: it
raises one of these instead.
"""

from __future__ import annotations

__all__ = [
    'PlannerError',
    'InvalidPlanner',
    'StartOutsideMap',
    'GoalOutsideMap',
    'StartOccupied',
    'GoalOccupied',
    'PlannerTimedOut',
    'NoValidPath',
    'InvalidMap',
]


class PlannerError(Exception):
    """Base class: a plan could not be produced. ``code`` is the PlanPath error code."""

    code = 200  # PlanPath.Response.UNKNOWN


class InvalidPlanner(PlannerError):
    """The requested planner name is not registered."""

    code = 201


class StartOutsideMap(PlannerError):
    """The start pose is not finite or lies outside the map."""

    code = 203


class GoalOutsideMap(PlannerError):
    """The goal pose is not finite or lies outside the map."""

    code = 204


class StartOccupied(PlannerError):
    """The start cell is blocked (occupied, unknown, or within robot_radius of an obstacle)."""

    code = 205


class GoalOccupied(PlannerError):
    """The goal cell is blocked (occupied, unknown, or within robot_radius of an obstacle)."""

    code = 206


class PlannerTimedOut(PlannerError):
    """The time budget (or the stop callable) ended planning before any path was found."""

    code = 207


class NoValidPath(PlannerError):
    """Start and goal are not connected, or the planner found no path within its limits."""

    code = 208


class InvalidMap(PlannerError):
    """The occupancy grid or map file is malformed, too large, or unsupported."""

    code = 210
