"""Scene layer: ``load_scene`` → :class:`Scene` (robot model, obstacles, the collision oracle)."""

from .model import DISTANCE_MARGIN, GeometryInfo, OracleCounters, Scene, estimate_lipschitz, load_scene
from .rates import ConfigurationMemo, PairRates
from .spec import scenes_dir

__all__ = [
    "DISTANCE_MARGIN",
    "ConfigurationMemo",
    "GeometryInfo",
    "OracleCounters",
    "PairRates",
    "Scene",
    "estimate_lipschitz",
    "load_scene",
    "scenes_dir",
]
