"""ompl_gcscert: certified motion planning on graphs of convex sets, for OMPL.

Public names are imported lazily so that the geometry layers load without OMPL or pinocchio.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as _np  # noqa: F401 - load OpenBLAS so that the limit below reaches it

from .threads import apply_default as _apply_blas_default

__version__ = "0.1.0"
_apply_blas_default()

_EXPORTS = {
    "load_scene": "scene",
    "Scene": "scene",
    "certify_segment": "certify.certificate",
    "certify_path": "certify.certificate",
    "verify_path": "certify.certificate",
    "certify_curve": "certify.curve",
    "CoalValidityChecker": "certify.validators",
    "CertificateMotionValidator": "certify.validators",
    "make_setup": "certify.validators",
    "HPolytope": "geometry.polytope",
    "RegionLibrary": "regions.library",
    "refine_library": "regions.refine",
    "CertifiedGCS": "planners.certified",
    "PlannerParams": "planners.params",
    "GCSStar": "planners.reference",
    "GCSStarParams": "planners.reference",
    "GCSRelaxation": "planners.reference",
    "GCSRelaxationParams": "planners.reference",
    "PathFile": "planners.path_file",
    "read_path": "planners.path_file",
    "write_path": "planners.path_file",
    "time_parameterize": "trajectory.timing",
    "Trajectory": "trajectory.trajectory",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ompl_gcscert' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"ompl_gcscert.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return __all__
