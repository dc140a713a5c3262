"""The planner arms: every planner a benchmark, ``gcscert plan`` or a script can ask for by name.

An arm is a planner and the motion validator of its setup: ``RRTConnect`` is OMPL's planner with
OMPL's discrete validator, ``RRTConnect+cert`` the same planner with our certificate.
:func:`make_planner` builds any of them on a ``SpaceInformation``.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

log = logging.getLogger("ompl_gcscert")

#: The planner arms a benchmark can run: (planner, motion validator of the setup).
ARMS: dict[str, tuple[str, str]] = {
    "CertifiedGCS": ("CertifiedGCS", "certificate"),
    "GCSStar": ("GCSStar", "certificate"),
    "GCSRelaxation": ("GCSRelaxation", "certificate"),
    "RRTConnect": ("RRTConnect", "discrete"),
    "RRTConnect+cert": ("RRTConnect", "certificate"),
    "BITstar": ("BITstar", "discrete"),
    "BITstar+cert": ("BITstar", "certificate"),
    "AITstar": ("AITstar", "discrete"),
    "AITstar+cert": ("AITstar", "certificate"),
    "DrakeGCS": ("DrakeGCS", "certificate"),
    "DrakeGCS-full": ("DrakeGCS-full", "certificate"),
}
GCS_PLANNERS = ("CertifiedGCS", "GCSStar", "GCSRelaxation", "DrakeGCS", "DrakeGCS-full")
#: Arms that run Drake's GcsTrajectoryOptimization (need pydrake, the ``[drake]`` extra): on the
#: Dijkstra corridor, and on the full library (time-limited, memory-capped in the job process).
DRAKE_ARMS = ("DrakeGCS", "DrakeGCS-full")
#: RRT-Connect as in the paper: 0.35 rad extension, 0.03 rad discrete edge resolution.
RRT_RANGE = 0.35
EDGE_RESOLUTION = 0.03


def drake_params(arm: str, time_limit: float | None = None) -> Any:
    """The :class:`~ompl_gcscert.planners.drake_gcs.DrakeGCSParams` of a Drake arm.

    ``DrakeGCS`` runs on the Dijkstra corridor, ``DrakeGCS-full`` on the whole library; a
    ``time_limit`` (the run's) replaces the default 60 s.
    """
    from .drake_gcs import DrakeGCSParams

    if arm not in DRAKE_ARMS:
        raise ValueError(f"{arm!r} is not a Drake arm ({', '.join(DRAKE_ARMS)})")
    extra = {"time_limit": float(time_limit)} if time_limit else {}
    return DrakeGCSParams(mode="full" if arm == "DrakeGCS-full" else "corridor", **extra)


def _drake_arms_in(arms: Sequence[str]) -> list[str]:
    """The arms of ``arms`` that run Drake."""
    return [a for a in arms if a in ARMS and ARMS[a][0] in DRAKE_ARMS]


def check_drake_arms(arms: Sequence[str]) -> None:
    """Raise ``ValueError`` when ``arms`` ask for Drake and pydrake is not importable."""
    wanted = _drake_arms_in(arms)
    if wanted:
        from .drake_gcs import DRAKE_MISSING, drake_available

        if not drake_available():
            raise ValueError(f"planner arm(s) {', '.join(wanted)}: {DRAKE_MISSING}")


def available_arms(arms: Sequence[str]) -> list[str]:
    """``arms`` without the Drake arms when pydrake is missing (one-line notice), else as given.

    For default arm lists; an explicit request for a Drake arm goes through
    :func:`check_drake_arms` and fails instead.
    """
    from .drake_gcs import drake_available

    dropped = _drake_arms_in(arms)
    if not dropped or drake_available():
        return list(arms)
    log.warning("pydrake is not installed: skipping %s (pip install 'ompl_gcscert[drake]')",
                ", ".join(dropped))
    return [a for a in arms if a not in dropped]


def make_planner(name: str, si: Any, library: Any, scene: Any, params: dict[str, str],
                  time_limit: float | None = None):
    """The planner of arm ``name`` on ``si`` (GCS planners take ``library``; ``params``: CertifiedGCS's
    ``--param`` strings; ``time_limit`` caps Drake's solver)."""
    from ..ompl import og

    if name in DRAKE_ARMS:
        check_drake_arms([name])
        from .reference import DrakeGCS

        return DrakeGCS(si, library, scene, drake_params(name, time_limit))
    if name == "CertifiedGCS":
        from .certified import CertifiedGCS
        from .params import PlannerParams

        return CertifiedGCS(si, library, scene, PlannerParams.from_strings(params))
    if name in ("GCSStar", "GCSRelaxation"):
        from . import reference

        return getattr(reference, name)(si, library, scene)
    planner = getattr(og, name)(si)
    if name == "RRTConnect":
        planner.setRange(RRT_RANGE)
    return planner
