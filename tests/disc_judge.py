"""An exact judge of the floor-plan disc (box footprints, no coal), shared by the certificate tests."""

from __future__ import annotations

import numpy as np

from ompl_gcscert.scene import Scene


class DiscJudge:
    """Exact clearance of the floor-plan disc from the box footprints, without coal."""

    def __init__(self, scene: Scene) -> None:
        obstacles = [g for g in scene.geometries if g.kind == "obstacle"]
        self.lo = np.array([g.points[:, :2].min(axis=0) for g in obstacles])
        self.hi = np.array([g.points[:, :2].max(axis=0) for g in obstacles])
        (robot,) = [g for g in scene.geometries if g.kind == "robot"]
        self.radius = robot.pad  # a cylinder's support points are its axis, padded by the radius

    def clearance(self, Q: np.ndarray) -> np.ndarray:
        x, y = Q[:, 0], Q[:, 1]
        best = np.full(len(Q), np.inf)
        for (x0, y0), (x1, y1) in zip(self.lo, self.hi):
            dx = np.maximum(np.maximum(x0 - x, x - x1), 0.0)
            dy = np.maximum(np.maximum(y0 - y, y - y1), 0.0)
            inside = np.minimum(np.minimum(x - x0, x1 - x), np.minimum(y - y0, y1 - y))
            d = np.where((dx > 0) | (dy > 0), np.hypot(dx, dy), -inside)
            np.minimum(best, d, out=best)
        return best - self.radius
