"""floorplan2d's free space as six boxes (5 cm clear of the walls), its library and two queries:
the small world the harness and OMPL-protocol tests plan in."""

from __future__ import annotations

from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.harness.records import Query
from ompl_gcscert.regions.library import RegionLibrary

FREE = [
    ([0.25, 0.25], [4.65, 4.65]),
    ([4.05, 2.25], [5.95, 2.85]),
    ([5.35, 0.25], [6.75, 4.65]),
    ([5.35, 3.25], [9.75, 4.65]),
    ([8.25, 0.25], [9.75, 4.65]),
    ([5.35, 0.25], [9.75, 1.75]),
]
QUERIES = [Query("a", (1.0, 1.0), (8.8, 1.0)), Query("b", (1.0, 4.4), (9.5, 4.4))]


def free_library(scene) -> RegionLibrary:
    """The library of the :data:`FREE` boxes for ``scene`` (floorplan2d)."""
    polys = [HPolytope.from_box(lo, hi) for lo, hi in FREE]
    return RegionLibrary.from_arrays([P.A for P in polys], [P.b for P in polys], scene=scene, executor=None)
