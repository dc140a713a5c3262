"""The command line: help for every subcommand, one-line errors with status 2 for user mistakes."""

from __future__ import annotations

import subprocess
import sys

import pytest

from ompl_gcscert.cli.app import COMMANDS



def _run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    code = "from ompl_gcscert.cli.app import run; run()"
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=timeout)


def test_top_level_help_lists_commands():
    res = _run("--help")
    assert res.returncode == 0
    for name in COMMANDS:
        assert name in res.stdout


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_subcommand_has_help(name):
    res = _run(name, "--help")
    assert res.returncode == 0, res.stderr
    assert "usage: gcscert " + name in res.stdout


@pytest.mark.parametrize(
    "args, fragment",
    [
        (("scene", "no_such_scene"), "unknown scene"),
        (("scene", "klink:k=99"), "outside"),
    ],
)
def test_user_errors_are_one_line_with_status_2(args, fragment):
    res = _run(*args)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    assert fragment in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_scene_command_prints_summary_and_timing():
    res = _run("scene", "floorplan2d", "--timing", "20")
    assert res.returncode == 0, res.stderr
    assert "dof 2" in res.stdout and "oracle: boolean" in res.stdout


def test_audit_import_export_round_trip(tmp_path):
    from ompl_gcscert.regions.library import RegionLibrary, write_ab_file
    from ompl_gcscert.geometry.polytope import HPolytope

    boxes = [HPolytope.from_box([0.3, 0.3], [4.6, 4.6]), HPolytope.from_box([4.0, 2.2], [6.0, 2.9])]
    ab = write_ab_file(tmp_path / "ab.npz", [P.A for P in boxes], [P.b for P in boxes])
    lib_path = tmp_path / "lib.npz"
    res = _run("import", str(ab), str(lib_path), "--scene", "floorplan2d")
    assert res.returncode == 0, res.stderr
    assert len(RegionLibrary.load(lib_path).regions) == 2
    res = _run("audit", str(lib_path), "--samples", "100", "--json", str(tmp_path / "audit.json"))
    assert res.returncode == 0, res.stderr
    assert "interface samples: 0 / 100" in res.stdout
    assert (tmp_path / "audit.json").is_file()
    res = _run("export", str(lib_path), str(tmp_path / "out.npz"))
    assert res.returncode == 0 and (tmp_path / "out.npz").is_file()
    res = _run("audit", str(lib_path), "--scene", "panda_shelf")
    assert res.returncode == 2 and "dimension" in res.stderr and "Traceback" not in res.stderr
    res = _run("import", str(tmp_path / "nope.npz"), str(tmp_path / "x.npz"), "--scene", "floorplan2d")
    assert res.returncode == 2 and "not found" in res.stderr
