"""Pheromone kept across requests: a colony's trail, to start another colony from it.

A colony ends with pheromone on what it walked: cells (the grid colony of
:mod:`wmr_planner.aco`) or the arcs of the map's cluster graph (:mod:`wmr_planner.aco_graph`).
A :class:`Trail` keeps it with what it refers to, so a later request (the same goal after the
robot moved, or the same trip after the map changed: dynamic environments) can start from it
(*warm start*) instead of from uniform pheromone (*cold start*). Its values are found by what
they lie on in the map, cells or pairs of cells, so a trail carries over to a rebuilt map of the
same size: what still exists keeps its pheromone, what is new starts at the trail's tau_max
(the MAX-MIN ant system's optimistic start). A warm start changes where the colony starts, not
its rules; results then depend on the trail as well as on the seed.

:class:`TrailStore` keeps the latest trail per goal cell of one map, bounded.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from wmr_planner.lru import LruCache

__all__ = ['Trail', 'TrailStore']


@dataclass(frozen=True, eq=False)
class Trail:
    """The pheromone one colony ended with.

    Attributes:
        kind: 'cells' (per map cell) or 'arcs' (per arc of a cluster graph).
        width, height: the map's size [cells].
        start_cell, goal_cell: flat map cells of the request.
        values: the pheromone, in the colony's own layout.
        tau_max: the MAX-MIN upper bound at the end, what anything new starts at.
        graph: the cluster graph the arcs belong to ('arcs'), else None.
        start_to: graph nodes the start was joined to ('arcs').
    """

    kind: str
    width: int
    height: int
    start_cell: int
    goal_cell: int
    values: np.ndarray
    tau_max: float
    graph: Any = None
    start_to: np.ndarray | None = None

    @classmethod
    def of_cells(cls, width: int, height: int, start_cell: int, goal_cell: int,
                 tau: np.ndarray) -> Trail:
        return cls('cells', width, height, start_cell, goal_cell, tau.copy(), float(tau.max()))

    @classmethod
    def of_graph(cls, graph, endpoints, tau: np.ndarray) -> Trail:
        return cls('arcs', graph.width, graph.height, endpoints.start_cell, endpoints.goal_cell,
                   tau.copy(), float(tau.max()), graph, endpoints.start_to.copy())

    def fits(self, target) -> bool:
        """Whether this trail can start a colony on ``target``: a grid (for 'cells') or a
        cluster graph (for 'arcs') of the same map size."""
        if self.kind == 'cells':
            return (getattr(target, 'width', None), getattr(target, 'height', None)) == \
                (self.width, self.height) and not hasattr(target, 'arc_to')
        return hasattr(target, 'arc_to') and (target.width, target.height) == \
            (self.width, self.height) and target.cluster_size == self.graph.cluster_size

    def cell_values(self) -> np.ndarray:
        """The per-cell pheromone ('cells')."""
        return self.values.copy()

    def arc_values(self, graph, endpoints) -> np.ndarray:
        """Pheromone for every arc id of a colony on ``graph`` with ``endpoints`` (see
        :mod:`wmr_planner.aco_graph`): the graph's arcs, the start's, the goal's, the direct
        one; what this trail has no value for gets its tau_max."""
        nodes, arcs = graph.nodes, graph.arcs
        starts = endpoints.start_to.size
        values = np.full(arcs + starts + nodes + 1, self.tau_max)
        old = self.graph
        old_starts = self.start_to.size
        if graph is old:  # the same graph: arcs are the same ids
            values[:arcs] = self.values[:arcs]
        else:  # a rebuilt map: arcs are matched by the cells they join
            mine = _arc_keys(old)
            theirs = _arc_keys(graph)
            found, where = _lookup(mine, theirs)
            values[:arcs][found] = self.values[:old.arcs][where[found]]
        if endpoints.start_cell == self.start_cell:
            old_of = dict(zip(old.node_cell[self.start_to].tolist(), range(old_starts)))
            for k, node in enumerate(endpoints.start_to.tolist()):
                j = old_of.get(int(graph.node_cell[node]))
                if j is not None:
                    values[arcs + k] = self.values[old.arcs + j]
        if endpoints.goal_cell == self.goal_cell:
            old_goal = self.values[old.arcs + old_starts:old.arcs + old_starts + old.nodes]
            if graph is old:
                values[arcs + starts:arcs + starts + nodes] = old_goal
            else:
                found, where = _lookup(old.node_cell, graph.node_cell)
                values[arcs + starts:arcs + starts + nodes][found] = old_goal[where[found]]
            if endpoints.start_cell == self.start_cell:
                values[-1] = self.values[-1]
        return values


def _arc_keys(graph) -> np.ndarray:
    """Per arc: tail cell * cells + head cell (a pair of cells names an arc in any rebuild)."""
    tails = np.repeat(graph.node_cell, np.diff(graph.arc_first))
    return tails * (graph.width * graph.height) + graph.node_cell[graph.arc_to]


def _lookup(keys: np.ndarray, queries: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(found, index into keys) of each query."""
    if keys.size == 0:
        return np.zeros(queries.size, dtype=bool), np.zeros(queries.size, dtype=np.int64)
    order = np.argsort(keys, kind='stable')
    position = np.minimum(np.searchsorted(keys[order], queries), keys.size - 1)
    return keys[order][position] == queries, order[position]


class TrailStore(LruCache[int, Trail]):
    """The latest trail per goal cell, for one map; at most ``capacity`` goals (least recently
    used dropped first). Thread-safe."""

    def __init__(self, capacity: int = 32) -> None:
        super().__init__(capacity)

    def put(self, trail: Trail) -> None:  # type: ignore[override]
        """Keep ``trail`` as its goal's latest."""
        super().put(trail.goal_cell, trail)
