"""Between OMPL states and numpy: what every planner of this package needs (rad / m)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..ompl import ob, og

__all__ = [
    "PlannerDataWriter",
    "goal_states",
    "path_from_waypoints",
    "read_state",
    "space_bounds",
    "waypoints",
]


def read_state(state: Any, dim: int) -> np.ndarray:
    """A real-vector OMPL state as a numpy array."""
    return np.array([state[i] for i in range(dim)], dtype=float)


def space_bounds(si: Any) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)`` of a real-vector space (rad / m)."""
    space = si.getStateSpace()
    b = space.getBounds()
    n = space.getDimension()
    return np.array([b.low[i] for i in range(n)], dtype=float), np.array([b.high[i] for i in range(n)], dtype=float)


def goal_states(goal: Any, dim: int) -> list[np.ndarray] | None:
    """The goal configurations of a ``GoalState`` or ``GoalStates``; None for other goal types."""
    if hasattr(goal, "getStateCount"):
        return [read_state(goal.getState(i), dim) for i in range(goal.getStateCount())]
    if hasattr(goal, "getState"):
        return [read_state(goal.getState(), dim)]
    return None


def path_from_waypoints(si: Any, waypoints: np.ndarray) -> Any:
    """An ``og.PathGeometric`` through ``waypoints`` (n, dim)."""
    path = og.PathGeometric(si)
    st = ob.State(si.getStateSpace())
    for w in np.asarray(waypoints, dtype=float):
        for i, v in enumerate(w):
            st[i] = float(v)
        path.append(st())
    return path


class PlannerDataWriter:
    """Vertices and edges into an ``ob.PlannerData`` from numpy rows, with fresh states.

    ``PlannerData`` tells vertices apart by their state's address (one reused state is one
    vertex), and does not own the states it is given: each vertex gets a state of its own, and
    :meth:`close` decouples the data (it copies them into states it owns) and frees ours.

    Parameters
    ----------
    data : ob.PlannerData
        The data to fill.
    si : ob.SpaceInformation
        A real-vector space's information (allocates the states).
    """

    def __init__(self, data: Any, si: Any) -> None:
        self.data = data
        self._si = si
        self._states: list[Any] = []

    def _state(self, q: np.ndarray) -> Any:
        s = self._si.allocState()
        self._states.append(s)
        for i, v in enumerate(np.asarray(q, dtype=float).tolist()):
            s[i] = v
        return s

    def vertex(self, q: np.ndarray, tag: int = 0) -> int:
        """Add a vertex at configuration ``q`` (rad / m) with ``tag``; its index."""
        return int(self.data.addVertex(ob.PlannerDataVertex(self._state(q), int(tag))))

    def edge(self, i: int, j: int, weight: float) -> bool:
        """Add the directed edge ``i → j`` with ``weight`` (its length); False if it exists."""
        return bool(self.data.addEdge(int(i), int(j), ob.PlannerDataEdge(), ob.Cost(float(weight))))

    def path(self, points: np.ndarray, tag: int) -> list[int]:
        """Add a path: its waypoints as vertices with ``tag`` (the first a start vertex, the last a
        goal vertex) joined in order by edges weighted by their length; the vertex indices."""
        W = np.asarray(points, dtype=float)
        ids = []
        for k, q in enumerate(W):
            v = ob.PlannerDataVertex(self._state(q), int(tag))
            if k == 0:
                ids.append(int(self.data.addStartVertex(v)))
            elif k == len(W) - 1:
                ids.append(int(self.data.addGoalVertex(v)))
            else:
                ids.append(int(self.data.addVertex(v)))
        for k in range(len(ids) - 1):
            self.edge(ids[k], ids[k + 1], float(np.linalg.norm(W[k + 1] - W[k])))
        return ids

    def close(self) -> None:
        """Let the data own copies of the states, and free ours."""
        if self._states:
            self.data.decoupleFromPlanner()
            for s in self._states:
                self._si.freeState(s)
            self._states = []


def waypoints(path: Any, dim: int) -> np.ndarray:
    """The states of an ``og.PathGeometric`` as an (n, dim) array."""
    return np.array([[path.getState(i)[j] for j in range(dim)] for i in range(path.getStateCount())])
