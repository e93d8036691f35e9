"""The report's figures, drawn headless (matplotlib's Agg canvas, no pyplot, no display).

One function per figure, each taking :class:`wmr_sim.mission_data.MissionData` and returning a
``Figure`` with a title, axis labels with units and a legend; :func:`write_plots` saves them as
PNG. Times on the x axes are sim seconds since the first message of the run.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .mission_data import OCCUPIED_THRESHOLD, MissionData

__all__ = [
    'trajectory_figure',
    'heading_figure',
    'wheel_speeds_figure',
    'errors_figure',
    'pheromone_figure',
    'write_plots',
]

_SIZE = (7.0, 4.8)  # [in]
_DPI = 90


def _label(axes, title: str | None, xlabel: str | None, ylabel: str, grid: bool = True) -> None:
    """Title, axis labels with units and the light grid every figure has."""
    if title is not None:
        axes.set_title(title)
    if xlabel is not None:
        axes.set_xlabel(xlabel)
    axes.set_ylabel(ylabel)
    if grid:
        axes.grid(True, alpha=0.3)


def _legend(axes, absent: str | None = None) -> None:
    """A legend when something labelled was drawn; else, with ``absent``, say what is missing."""
    if axes.get_legend_handles_labels()[0]:
        axes.legend(loc='best', fontsize='small')
    elif absent is not None:
        _no_data(axes, absent)


def _no_data(axes, text: str) -> None:
    axes.text(0.5, 0.5, text, ha='center', va='center', transform=axes.transAxes, color='gray')


def _draw_replans(axes, data: MissionData) -> None:
    """Every path the controller was given before the last (or every /plan before the last
    when no waypoints were recorded): what the planner replanned around (issue 12)."""
    earlier = (data.waypoint_paths or data.plans)[:-1]
    for k, (_t, points) in enumerate(earlier):
        if len(points):
            axes.plot(points[:, 0], points[:, 1], '-', color='tab:purple', lw=0.8, alpha=0.45,
                      label=f'earlier plans ({len(earlier)})' if k == 0 else None)


def _draw_obstacles(axes, data: MissionData) -> None:
    """Each dynamic obstacle's track while it was live, its disc where it appeared (dotted)
    and where it was last (or vanished), during the run."""
    from matplotlib.patches import Circle

    scenario = data.scenario
    if scenario is None or not len(scenario):
        return
    end = float(data.odom_t[-1]) if len(data.odom_t) else None
    for index, obstacle in enumerate(scenario.obstacles):
        if end is not None and obstacle.appear > end:
            continue  # never there while the robot was
        track = scenario.track(index, end=end)
        if not len(track):
            continue
        label = 'dynamic obstacle' if index == 0 else None
        axes.plot(track[:, 1], track[:, 2], '-', color='tab:brown', lw=1.0, alpha=0.8)
        for row, style in ((track[0], ':'), (track[-1], '-')):
            axes.add_patch(Circle((row[1], row[2]), obstacle.radius, fill=False, ls=style,
                                  edgecolor='tab:brown', lw=1.2, label=label))
            label = None


def _draw_paths(axes, data: MissionData) -> None:
    _draw_replans(axes, data)
    if data.plan is not None and len(data.plan):
        axes.plot(data.plan[:, 0], data.plan[:, 1], '--', color='tab:orange', lw=1.5,
                  label='plan (/plan)')
    if data.waypoints is not None and len(data.waypoints):
        axes.plot(data.waypoints[:, 0], data.waypoints[:, 1], 'o:', color='tab:green', ms=5,
                  lw=1.0, mfc='none', label='waypoints (driven plan)')


def trajectory_figure(data: MissionData) -> Figure:
    """x-y trajectory from /odom over the occupancy map, with the plan and the waypoints."""
    figure = Figure(figsize=_SIZE, dpi=_DPI)
    axes = figure.add_subplot()
    if data.occupancy is not None:
        occupied = np.where(data.occupancy.data >= OCCUPIED_THRESHOLD, 1.0, 0.0)
        occupied[data.occupancy.data < 0] = 0.35
        axes.imshow(occupied, origin='lower', extent=data.occupancy.extent(), cmap='Greys',
                    vmin=0.0, vmax=1.0, interpolation='nearest')
        left, right, bottom, top = data.occupancy.extent()
        axes.add_patch(Rectangle((left, bottom), right - left, top - bottom, fill=False,
                                 edgecolor='gray', lw=0.8))
        axes.plot([], [], 's', color='black', label='obstacle (/map)')
    _draw_obstacles(axes, data)
    _draw_paths(axes, data)
    if len(data.odom_xy):
        axes.plot(data.odom_xy[:, 0], data.odom_xy[:, 1], '-', color='tab:blue', lw=1.8,
                  label='robot (/odom)')
        axes.plot(*data.odom_xy[0], '^', color='tab:blue', ms=8, label='start')
    if data.goal is not None:
        axes.plot(*data.goal, '*', color='tab:red', ms=12, label='goal')
    if not len(data.odom_xy) and data.occupancy is None:
        _no_data(axes, 'no /odom and no /map in this bag')
    axes.set_aspect('equal', adjustable='datalim')
    _label(axes, 'Trajectory over the map', 'x [m]', 'y [m]')
    _legend(axes)
    return figure


def heading_figure(data: MissionData) -> Figure:
    """Robot heading (yaw from /odom) against sim time."""
    figure = Figure(figsize=_SIZE, dpi=_DPI)
    axes = figure.add_subplot()
    if len(data.odom_t):
        axes.plot(data.odom_t - data.t0, np.degrees(data.odom_yaw), color='tab:blue',
                  label='heading (/odom)')
    _legend(axes, 'no /odom in this bag')
    _label(axes, 'Heading', 'time [s]', 'heading [deg]')
    return figure


def wheel_speeds_figure(data: MissionData) -> Figure:
    """Commanded (/wheel_cmd) and measured (/wheel_speeds) wheel rim speeds against time."""
    figure = Figure(figsize=_SIZE, dpi=_DPI)
    axes = figure.add_subplot()
    colors = ('tab:blue', 'tab:red')
    for index, side in enumerate(('left', 'right')):
        if len(data.command_t):
            axes.step(data.command_t - data.t0, data.command[:, index], where='post',
                      color=colors[index], lw=1.0, ls='--', label=f'{side} command')
        if len(data.speed_t):
            axes.plot(data.speed_t - data.t0, data.speed[:, index], color=colors[index],
                      lw=1.6, label=f'{side} actual')
    _legend(axes, 'no /wheel_cmd or /wheel_speeds in this bag')
    _label(axes, 'Wheel speeds: commands and actual', 'time [s]', 'wheel rim speed [m/s]')
    return figure


def errors_figure(data: MissionData) -> Figure:
    """The controller's distance and heading errors (/controller/state) against time."""
    figure = Figure(figsize=_SIZE, dpi=_DPI)
    distance_axes, heading_axes = figure.subplots(2, 1, sharex=True)
    if len(data.state_t):
        time = data.state_t - data.t0
        distance_axes.plot(time, data.distance_error, color='tab:blue', label='distance error')
        heading_axes.plot(time, data.heading_error, color='tab:red', label='heading error')
        reached = np.nonzero(data.goal_reached)[0]
        if len(reached):
            for axes in (distance_axes, heading_axes):
                axes.axvline(time[reached[0]], color='gray', ls=':', label='goal reached')
    _legend(distance_axes, 'no /controller/state in this bag')
    _legend(heading_axes)
    _label(distance_axes, 'Controller errors', None, 'distance [m]')
    _label(heading_axes, None, 'time [s]', 'heading [rad]')
    return figure


def pheromone_figure(data: MissionData) -> Figure:
    """The planner's pheromone map (/planner/pheromone, 0-100) with the plan."""
    figure = Figure(figsize=_SIZE, dpi=_DPI)
    axes = figure.add_subplot()
    grid = data.pheromone
    if grid is None:
        raise ValueError('the bag has no /planner/pheromone')
    image = axes.imshow(np.where(grid.data < 0, np.nan, grid.data), origin='lower',
                        extent=grid.extent(), cmap='viridis', vmin=0, vmax=100,
                        interpolation='nearest')
    figure.colorbar(image, ax=axes, label='pheromone (scaled 0-100)')
    _draw_paths(axes, data)
    axes.set_aspect('equal', adjustable='datalim')
    _label(axes, 'Pheromone map', 'x [m]', 'y [m]', grid=False)
    _legend(axes)
    return figure


def write_plots(data: MissionData, out_dir: Path) -> list[Path]:
    """Save every figure as ``<out_dir>/<name>.png``; the pheromone map only when recorded."""
    figures: list[tuple[str, Callable[[MissionData], Figure]]] = [
        ('trajectory', trajectory_figure),
        ('heading', heading_figure),
        ('wheel_speeds', wheel_speeds_figure),
        ('errors', errors_figure),
    ]
    if data.pheromone is not None:
        figures.append(('pheromone', pheromone_figure))
    paths = []
    for name, draw in figures:
        figure = draw(data)
        figure.tight_layout()
        path = out_dir / f'{name}.png'
        figure.savefig(path)
        paths.append(path)
    return paths
