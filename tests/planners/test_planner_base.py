"""PlannerBase: one OMPL base for CertifiedGCS, GCSStar, GCSRelaxation and DrakeGCS."""

from __future__ import annotations

import pytest

from ompl_gcscert.certify.validators import make_setup
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.ompl import ob
from ompl_gcscert.planners.base import PlannerBase
from ompl_gcscert.planners.certified import CertifiedGCS
from ompl_gcscert.planners.gcs_star import GCSStarParams
from ompl_gcscert.planners.params import PlannerParams, SolveReport
from ompl_gcscert.planners.reference import DrakeGCS, GCSRelaxation, GCSStar, ReferenceResult
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.scene import load_scene

PLANNERS = (CertifiedGCS, GCSStar, GCSRelaxation, DrakeGCS)
#: two rooms of floorplan2d joined by the south door (5 cm clear of the walls)
BOXES = [([0.25, 0.25], [4.65, 4.65]), ([4.05, 2.25], [5.95, 2.85]), ([5.35, 0.25], [6.75, 4.65])]


@pytest.fixture(scope="module")
def scene():
    return load_scene("floorplan2d")


def _library(scene=None):
    polys = [HPolytope.from_box(lo, hi) for lo, hi in BOXES]
    return RegionLibrary.from_arrays(
        [P.A for P in polys], [P.b for P in polys], scene=scene, executor=None
    )


def _query(ss, qs, qg):
    a, b = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    for i in range(len(qs)):
        a[i], b[i] = float(qs[i]), float(qg[i])
    ss.setStartAndGoalStates(a, b)


def test_every_planner_is_one_base_and_checks_its_parameter_type(scene):
    si = make_setup(scene).getSpaceInformation()
    lib = _library(scene)
    for cls in PLANNERS:
        assert issubclass(cls, PlannerBase)
        with pytest.raises(TypeError, match=f"{cls.NAME} takes {cls.PARAMS.__name__}"):
            cls(si, lib, scene, GCSStarParams() if cls is CertifiedGCS else PlannerParams())
    assert isinstance(CertifiedGCS(si, lib, scene).config, PlannerParams)


@pytest.mark.parametrize("cls", PLANNERS, ids=lambda c: c.NAME)
@pytest.mark.parametrize("source", ["in memory", "file"])
def test_a_library_of_another_scene_is_refused_at_setup_in_one_line(scene, tmp_path, cls, source):
    other = load_scene("klink", k=2)  # same dimension, other geometry
    lib = _library(scene)
    if source == "file":
        lib = RegionLibrary.load(lib.save(tmp_path / "lib.npz"))  # no scene: no load-time check
    assert lib.meta["scene_hash"] == scene.geometry_hash
    planner = cls(make_setup(other).getSpaceInformation(), lib, other)
    with pytest.raises(ValueError, match="geometry hash") as err:
        planner.setup()
    msg = str(err.value)
    assert "\n" not in msg and msg.startswith(f"{cls.NAME}: ") and "belongs to this scene" in msg


@pytest.mark.parametrize("cls", [CertifiedGCS, GCSStar, GCSRelaxation], ids=lambda c: c.NAME)
def test_a_library_without_a_recorded_hash_passes(scene, cls):
    lib = _library(None)
    assert "scene_hash" not in lib.meta
    ss = make_setup(scene)
    planner = cls(ss.getSpaceInformation(), lib, scene)
    ss.setPlanner(planner)
    _query(ss, (1.0, 1.0), (6.0, 4.0))
    assert ss.solve(10.0) and ss.haveExactSolutionPath()


@pytest.mark.parametrize(
    "cls, kind", [(CertifiedGCS, SolveReport), (GCSStar, ReferenceResult)], ids=["cert", "star"]
)
def test_one_result_naming_and_the_goal_types(scene, cls, kind):
    lib = _library(scene)
    ss = make_setup(scene)
    planner = cls(ss.getSpaceInformation(), lib, scene)
    ss.setPlanner(planner)
    _query(ss, (1.0, 1.0), (6.0, 4.0))
    assert ss.solve(10.0) and ss.haveExactSolutionPath()
    assert isinstance(planner.last_result, kind) and planner.results == [planner.last_result]
    props = planner.run_properties()
    assert props["claimed cost REAL"] == repr(float(planner.last_result.cost))
    assert all(" " in k and k.rsplit(" ", 1)[1] in ("BOOLEAN", "INTEGER", "REAL", "STRING")
               for k in props)
    assert all(isinstance(v, str) for v in props.values())
    data = ob.PlannerData(ss.getSpaceInformation())
    planner.getPlannerData(data)
    assert {k.key(): k.data() for k in data.properties}["claimed cost REAL"] == props[
        "claimed cost REAL"
    ]
    # GoalStates: one query per goal configuration, the cheapest solved one is the last result
    ss.clear()
    assert planner.last_result is None and planner.results == []
    start = ob.State(ss.getStateSpace())
    start[0], start[1] = 1.0, 1.0
    ss.setStartState(start)
    goals = ob.GoalStates(ss.getSpaceInformation())
    for q in ((6.0, 4.0), (4.4, 2.5)):
        g = ob.State(ss.getStateSpace())
        g[0], g[1] = q
        goals.addState(g)
    ss.setGoal(goals)
    assert ss.solve(10.0) and ss.haveExactSolutionPath()
    assert len(planner.results) == 2
    assert planner.last_result.cost == min(r.cost for r in planner.results)
    planner.clearQuery()
    assert planner.last_result is None
    # any other goal type is refused with OMPL's status, not a crash
    ss.clear()
    ss.setStartState(start)

    class Near(ob.GoalRegion):
        def distanceGoal(self, s):
            return abs(s[0] - 6.0) + abs(s[1] - 4.0)

    ss.setGoal(Near(ss.getSpaceInformation()))
    assert ss.solve(1.0).getStatus() == ob.PlannerStatus.UNRECOGNIZED_GOAL_TYPE
