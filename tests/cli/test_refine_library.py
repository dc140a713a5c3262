"""``gcscert refine-library``: a library refined for an obstacles file, its header, its errors."""

from __future__ import annotations

import json
import shutil

from ompl_gcscert.cli.app import main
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
