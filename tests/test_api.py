"""The public API as users' scripts and the acceptance checks call it."""

from __future__ import annotations

import subprocess
import sys

import ompl_gcscert

PUBLIC = (
    "load_scene Scene certify_segment certify_path verify_path CoalValidityChecker "
    "CertificateMotionValidator make_setup HPolytope RegionLibrary CertifiedGCS GCSStar GCSRelaxation"
).split()


def test_public_names_import_from_the_package():
    for name in PUBLIC:
        assert getattr(ompl_gcscert, name) is not None, name
        assert name in ompl_gcscert.__all__


def test_one_place_imports_ompl():
    from ompl_gcscert.ompl import ob, og, ot

    assert hasattr(og, "RRTConnect") and hasattr(ob, "Planner") and hasattr(ot, "Benchmark")


def test_geometry_loads_without_ompl_or_pinocchio():
    """The lazy package face: the geometry layer imports neither OMPL nor pinocchio."""
    code = (
        "import sys, ompl_gcscert.geometry.polytope, ompl_gcscert.geometry.convex; "
        "print(any(m == 'ompl' or m.startswith(('ompl.', 'pinocchio')) for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
