"""Between OMPL states and numpy: what every planner of this package needs (rad / m)."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..ompl import ob, og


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


def waypoints(path: Any, dim: int) -> np.ndarray:
    """The states of an ``og.PathGeometric`` as an (n, dim) array."""
    return np.array([[path.getState(i)[j] for j in range(dim)] for i in range(path.getStateCount())])
