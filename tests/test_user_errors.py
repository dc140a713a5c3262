"""Nothing silently wrong: every bad input is one clear line (CLI, exit status) or one exception (API).

Each row of issue #17's table is fed through the API and, where the command line reaches it,
through ``gcscert`` in a subprocess: one line on stderr, no traceback, the documented exit
status, and nothing written where an output was asked for.
"""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ompl_gcscert import CertifiedGCS, CoalValidityChecker, RegionLibrary, load_scene, make_setup, verify_path
from ompl_gcscert.cli.common import EXIT_NO_PATH, EXIT_OK, EXIT_UNCERTIFIED, EXIT_USER
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.ompl import ob
from ompl_gcscert.scene import scenes_dir


def gcscert(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    code = "from ompl_gcscert.cli import run; run()"
    return subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout, cwd=cwd
    )


def one_line(res: subprocess.CompletedProcess, status: int, *fragments: str) -> str:
    """Assert a user-error exit: ``status``, one stderr line without a traceback, ``fragments`` in it."""
    err = res.stderr.strip()
    assert res.returncode == status, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if line.startswith("gcscert")]
    assert len(lines) == 1, err
    for f in fragments:
        assert f in lines[0], (f, lines[0])
    return lines[0]


@pytest.fixture(scope="module")
def floor():
    return load_scene("floorplan2d")


def _edited_scene(tmp_path: Path, name: str, old: str, new: str, count: int = 1) -> Path:
    """floorplan2d's TOML with ``old`` replaced by ``new`` (the first ``count`` times)."""
    text = (scenes_dir() / "floorplan2d.toml").read_text()
    assert old in text
    out = tmp_path / f"{name}.toml"
    out.write_text(text.replace(old, new, count))
    return out


# ----------------------------------------------------------------------------------------------
# scene files


@pytest.mark.parametrize(
    "old, new, fragments",
    [
        ("[[obstacle]]", "[[obstacles]]", ("unknown table or key 'obstacles'", "did you mean 'obstacle'?")),
        ("\nxyz", "\nxzy", ("unknown key 'xzy'", "did you mean 'xyz'?")),
        ("\nsize = ", "\nradius = ", ("unknown key 'radius'", "a box takes size")),
        ('shape = "box"', 'shape = "cube"', ("shape must be one of",)),
        ("[named_configurations]", "[named_configuration]", ("did you mean 'named_configurations'?",)),
    ],
)
def test_scene_typos_name_the_file_line_and_key(tmp_path, old, new, fragments):
    path = _edited_scene(tmp_path, "typo", old, new)
    with pytest.raises(ValueError) as err:
        load_scene(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}:") and all(f in msg for f in fragments), msg
    if "obstacle" in old or "xyz" in old or "size" in old:
        line = int(msg.split(":")[1])  # the line of the mistake
        assert new.strip().split()[0].strip("[]") in path.read_text().splitlines()[line - 1]
    one_line(gcscert("scene", str(path), "--timing", "0"), EXIT_USER, *fragments)


def test_scene_parameters_are_typed(tmp_path):
    with pytest.raises(ValueError, match="must be an integer"):
        load_scene("klink:k=abc")
    with pytest.raises(ValueError, match="outside"):
        load_scene("klink", k=99)
    with pytest.raises(ValueError, match="unknown scene parameter"):
        load_scene("klink:q=3")
    assert load_scene("klink:k=3").dim == 3
    one_line(gcscert("scene", "klink:k=abc", "--timing", "0"), EXIT_USER, "k='abc' must be an integer")


def test_urdf_rooted_at_world_takes_its_base_pose(tmp_path):
    """example-robot-data's UR5 is rooted at ``world``: base_xyz must still lift its shoulder."""
    import pinocchio as pin

    heights = {}
    for z in (0.0, 0.3):
        path = tmp_path / f"ur5_{z}.toml"
        path.write_text(
            '[[robot]]\nurdf = "erd:ur_description/urdf/ur5_robot.urdf"\n'
            'srdf = "erd:ur_description/srdf/ur5.srdf"\n'
            f"base_xyz = [0.0, 0.0, {z}]\nbase_rpy = [0.0, 0.0, {1.0 if z else 0.0}]\n"
            '[[obstacle]]\nname = "floor"\nshape = "box"\nsize = [2.0, 2.0, 0.02]\nxyz = [0.0, 0.0, -0.05]\n'
        )
        s = load_scene(path)
        pin.framesForwardKinematics(s.model, s.data, np.zeros(s.dim))
        heights[z] = s.data.oMf[s.model.getFrameId("shoulder_link")].translation.copy()
    assert heights[0.0][2] == pytest.approx(0.089159, abs=1e-6)
    assert heights[0.3][2] == pytest.approx(0.3 + 0.089159, abs=1e-6)


def test_named_configuration_in_collision_is_reported_and_refused(tmp_path, caplog):
    # wall_south of floorplan2d spans y in [0, 0.2]: (5.0, 0.1) puts the disc inside it
    path = _edited_scene(tmp_path, "inwall", "[named_configurations]", "[named_configurations]\nin_wall = [5.0, 0.1]")
    with caplog.at_level("WARNING", logger="ompl_gcscert"):
        s = load_scene(path)
    assert s.named_in_collision == ("in_wall",)
    assert any("in_wall" in r.getMessage() for r in caplog.records)
    out = tmp_path / "plan.json"
    res = gcscert("plan", str(path), "in_wall", "goal", "--out", str(out), "--time", "1")
    one_line(res, EXIT_USER, "'in_wall'", "in collision")
    assert not out.exists()


# ----------------------------------------------------------------------------------------------
# library files


@pytest.mark.parametrize("damage", ["truncated", "bitflip", "empty", "not a zip"])
def test_malformed_library_files_are_one_error(tmp_path, damage):
    good = (scenes_dir() / "floorplan2d" / "floorplan2d.npz").read_bytes()
    bad = tmp_path / "lib.npz"
    if damage == "truncated":
        bad.write_bytes(good[: len(good) // 2])
    elif damage == "bitflip":
        data = bytearray(good)
        data[len(data) // 3] ^= 0x10
        bad.write_bytes(bytes(data))
    elif damage == "empty":
        bad.write_bytes(b"")
    else:
        bad.write_text("hello")
    with pytest.raises(ValueError, match=str(bad)):
        RegionLibrary.load(bad)
    report = tmp_path / "audit.json"
    res = gcscert("audit", str(bad), "--scene", "floorplan2d", "--samples", "10", "--json", str(report))
    one_line(res, EXIT_USER, str(bad))
    assert not report.exists()


def test_in_memory_library_of_another_scene_is_refused_at_setup(floor):
    klink2 = load_scene("klink:k=2")  # also 2-D: only the geometry hash tells them apart
    box = HPolytope.from_box(*klink2.bounds)
    other = RegionLibrary.from_arrays([box.A], [box.b], scene=klink2)
    ss = make_setup(floor)
    planner = CertifiedGCS(ss.getSpaceInformation(), other, floor)
    with pytest.raises(ValueError, match="geometry hash"):
        planner.setup()


def test_user_scene_workflow_resolves_beside_its_toml(tmp_path):
    """A user's scene: its default library, build-library's output and the audit's scene lookup
    all live beside its TOML; a missing library is named."""
    path = _edited_scene(tmp_path, "mine", 'default_library = "floorplan2d"', 'default_library = "lib"')
    scene = load_scene(path)
    assert scene.default_library == tmp_path / "mine" / "lib.npz"
    res = gcscert("plan", str(path), "start", "goal", "--time", "1")
    one_line(res, EXIT_USER, "no region library", str(tmp_path / "mine" / "lib.npz"))
    res = gcscert(
        "build-library", str(path), "--seeds", "named:room_s*", "--jobs", "1", "--quiet",
        "--params", "max_iterations=1", "max_iterations_separating_planes=3", "--audit", "0",
        cwd=tmp_path.parent,
    )
    assert res.returncode == 0, res.stderr
    assert scene.default_library.is_file() and not (scenes_dir() / "mine").exists()
    res = gcscert("audit", str(scene.default_library), "--samples", "20", cwd="/")
    assert res.returncode == 0, res.stderr


# ----------------------------------------------------------------------------------------------
# queries, planners and the judge


def test_out_of_bounds_goal_is_invalid_goal_not_a_crash(floor):
    lib = RegionLibrary.load(floor.default_library, floor)
    ss = make_setup(floor)
    planner = CertifiedGCS(ss.getSpaceInformation(), lib, floor)
    ss.setPlanner(planner)
    start, goal = ob.State(ss.getStateSpace()), ob.State(ss.getStateSpace())
    start[0], start[1], goal[0], goal[1] = 1.0, 1.0, 11.0, 1.0
    ss.setStartAndGoalStates(start, goal)
    assert ss.solve(1.0).getStatus() == ob.PlannerStatus.INVALID_GOAL
    out = Path("never_written.json")
    res = gcscert("plan", "floorplan2d", "start", "11,1", "--out", str(out))
    one_line(res, EXIT_USER, "outside its bounds")
    assert not out.exists()


def test_command_line_numbers(tmp_path):
    res = gcscert("plan", "klink:k=2", "-0.5,1.2", "0.5,-1.2", "--time", "2")
    assert res.returncode == EXIT_OK, res.stderr
    assert "judge: certified=True" in res.stdout
    for args in (("benchmark", "floorplan2d", "--limit", "0"), ("benchmark", "floorplan2d", "--time", "-1"),
                 ("experiment", "sampling", "--limit", "0"), ("plan", "floorplan2d", "start", "goal", "--time", "0")):
        out = tmp_path / "out"
        one_line(gcscert(*args, "--out", str(out)), EXIT_USER, "must be > 0")
        assert not out.exists()


def test_plan_exit_status_says_whether_the_judge_certified_the_answer(tmp_path):
    """GCS*'s answer on this panda query drives the arm 9 mm into the shelf: status 3, not 0."""
    out = tmp_path / "answer.json"
    res = gcscert("plan", "panda_shelf", "grasp_low_left_high", "grasp_mid_left_high",
                  "--planner", "GCSStar", "--time", "30", "--out", str(out))
    assert res.returncode == EXIT_UNCERTIFIED, (res.stdout, res.stderr)
    assert "NOT certified" in res.stdout and out.is_file()
    res = gcscert("plan", "floorplan2d", "start", "goal", "--planner", "GCSStar", "--time", "0.001")
    assert res.returncode in (EXIT_OK, EXIT_NO_PATH)


def test_out_of_bounds_checker_and_judge(floor):
    ss = make_setup(floor)
    checker = CoalValidityChecker(ss.getSpaceInformation(), floor)
    s = ob.State(ss.getStateSpace())
    s[0], s[1] = -1.0, 5.0
    assert not checker.isValid(s())
    assert checker.clearance(s()) == -math.inf
    with pytest.raises(ValueError, match="outside"):
        floor.clearance(np.array([-1.0, 5.0]))
    v = verify_path(floor, np.array([[1.0, 1.0], [-1.0, 1.0]]))  # through the west wall, then out
    assert not v.certified
    assert v.out_of_bounds_probes == pytest.approx(v.probes / 2, rel=0.01)
    assert v.colliding_probes > 0 and np.all(v.depth_profile[:, 1] > 0)  # no "colliding at 0.00 mm"
    assert "outside_bounds=" in v.summary()
