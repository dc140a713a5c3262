"""``gcscert refine-library``: a library refined for an obstacles file, its header, its errors."""

from __future__ import annotations

import json
import shutil

import numpy as np

from ompl_gcscert.cli.app import main
from ompl_gcscert.geometry.polytope import HPolytope
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.regions.shipped import load_library
from ompl_gcscert.scene import load_scene

CRATE = (
    '[[obstacle]]\nname = "crate"\nshape = "box"\nsize = [0.6, 0.6, 0.5]\nxyz = [1.6, 3.4, 0.0]\n'
)


def _library_copy(tmp_path):
    src = load_scene("floorplan2d").default_library
    for suffix in (".npz", ".json"):
        shutil.copy(src.with_suffix(suffix), tmp_path / f"lib{suffix}")
    return tmp_path / "lib.npz"


def test_refine_library_writes_a_library_for_the_changed_scene(tmp_path, capsys):
    lib = _library_copy(tmp_path)
    obstacles = tmp_path / "crate.toml"
    obstacles.write_text(CRATE)
    args = [
        "refine-library",
        str(lib),
        "--obstacles",
        str(obstacles),
        "--samples",
        "500",
        "--params",
        "epsilon=0.05",
        "num_particles=300",
        "--audit",
        "500",
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "regions invaded" in out and "audit: 0/" in out
    refined = tmp_path / "lib_refined.npz"
    header = json.loads(refined.with_suffix(".json").read_text())
    info = header["refined_for"]
    assert info["cut"] + info["regrown"] >= 1 and info["command"].startswith(
        "gcscert refine-library"
    )
    assert header["scene_changes"] == [
        {
            "add": [
                {"name": "crate", "shape": "box", "size": [0.6, 0.6, 0.5], "xyz": [1.6, 3.4, 0.0]}
            ]
        }
    ]
    library, scene = load_library(refined)  # the scene of the header, with the crate
    assert "crate" in scene.obstacle_names and library.meta["scene_hash"] == scene.geometry_hash


def test_refine_library_user_errors_are_one_line(tmp_path, capsys):
    lib = _library_copy(tmp_path)
    assert main(["refine-library", str(lib)]) == 2
    assert "nothing to refine for" in capsys.readouterr().err
    assert main(["refine-library", str(lib), "--obstacles", str(tmp_path / "none.toml")]) == 2
    err = capsys.readouterr().err
    assert "obstacles file not found" in err and err.count("\n") == 1
    assert main(["refine-library", str(lib), "--remove", "no_such_wall"]) == 2
    assert "no object named 'no_such_wall'" in capsys.readouterr().err
    assert not (tmp_path / "lib_refined.npz").exists()


def test_plan_says_when_it_planned_on_the_library_before_refinement(tmp_path, capsys):
    """A refined library whose graph splits start from goal: ``gcscert plan`` answers on the
    library it was refined from and says so."""
    scene = load_scene("floorplan2d")
    lib = RegionLibrary.load(scene.default_library, scene)
    holders = {int(i) for i in lib.regions_containing(scene.named("goal"))}
    near = {F.v if F.u in holders else F.u for F in lib.interfaces if (F.u in holders) != (F.v in holders)}

    def tiny(P):
        c, _ = P.chebyshev()
        box = HPolytope.from_box(c - 0.05, c + 0.05)
        return HPolytope(np.vstack([P.A, box.A]), np.concatenate([P.b, box.b]))

    split = lib.replace_regions(
        {i: tiny(lib.regions[i]) for i in near},
        shrunk=sorted(near),
        meta={"refined_for": {"from_scene_hash": scene.geometry_hash}},
        executor=None,
    )
    split.before_refinement = lib
    path = split.save(tmp_path / "split.npz")
    args = ["plan", "floorplan2d", "start", "goal", "--library", str(path), "--time", "5"]
    assert main([*args, "--param", "direct_route=0"]) == 0
    out = capsys.readouterr().out
    assert "planned on the library before refinement" in out and "judge: certified" in out
    assert main([*args, "--param", "direct_route=0", "--param", "refined_fallback=false"]) != 0
    assert "different components" in capsys.readouterr().out
