"""Offline HTML replay: no network reference, the embedded data is right, and headless Chromium
renders it (a non-blank screenshot with the colliding stretch in red)."""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ompl_gcscert.cli.common import UserError
from ompl_gcscert.viz.replay import frame_poses, mesh_of_geometry, write_replay
from ompl_gcscert.scene import load_scene

NETWORK = (
    "http://",
    "https://",
    "//cdn",
    "ws://",
    "wss://",
    "ftp://",
    "<link",
    "@import",
    "url(",
    " src=",
    "fetch(",
    "XMLHttpRequest",
)


@pytest.fixture(scope="module")
def panda():
    return load_scene("panda_shelf")


@pytest.fixture(scope="module")
def paths(panda):
    home = panda.named("home")
    grasp = panda.named("grasp_mid_centre")
    pre = panda.named("pre_grasp_mid_centre")
    near = home + np.array([0.25, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    return {
        "reference": np.vstack([home, grasp]),  # straight into the shelf: collides
        "certified": np.vstack([home, near]),  # a short free motion
        "via": np.vstack([home, pre, grasp]),
    }


@pytest.fixture(scope="module")
def replay(panda, paths, tmp_path_factory):
    out = tmp_path_factory.mktemp("replay") / "replay.html"
    res = write_replay(
        panda,
        {k: paths[k] for k in ("reference", "certified")},
        out,
        frames=40,
        notes={"reference": "GCS* optimum"},
    )
    return res


def _data(path: Path) -> dict:
    text = path.read_text()
    m = re.search(
        r'<script id="replay-data" type="application/json">(.*?)</script>', text, re.DOTALL
    )
    assert m, "the replay data block is missing"
    return json.loads(m.group(1))


def test_html_references_no_network_address(replay):
    text = replay.out.read_text()
    low = text.lower()
    for needle in NETWORK:
        assert needle.lower() not in low, f"network reference {needle!r} in the replay"
    assert "<script" in text and "<canvas" not in text  # canvases are created by the inline script
    assert replay.bytes == replay.out.stat().st_size < 2_000_000


def test_embedded_data_matches_the_scene_and_paths(panda, paths, replay):
    data = _data(replay.out)
    assert len(data["meshes"]) == panda.geom_model.ngeoms
    moving = {int(go.parentJoint) for go in panda.geom_model.geometryObjects} - {0}
    assert data["njoints"] == len(moving) == 7
    assert [v["label"] for v in data["views"]] == ["reference", "certified"] == list(replay.labels)
    ref, cert = data["views"]
    assert ref["note"] == "GCS* optimum"
    assert len(ref["poses"]) == 40 * 7 * 7 and len(ref["bad"]) == 40
    # the straight path collides, the short one does not; frames agree with the result
    assert sum(ref["bad"]) == replay.colliding_frames["reference"] > 0 and ref["intervals"]
    assert sum(cert["bad"]) == replay.colliding_frames["certified"] == 0 and not cert["intervals"]
    assert "collides" in ref["status"] and cert["status"] == "no collision found"
    # a colliding frame names the bodies in contact, one of them an obstacle
    k = ref["bad"].index(1)
    kinds = {data["meshes"][g]["kind"] for g in ref["hits"][k]}
    assert "obstacle" in kinds and "robot" in kinds
    # arc lengths: equally spaced from 0 to the path length
    L = float(np.linalg.norm(paths["reference"][1] - paths["reference"][0]))
    assert ref["s"][0] == 0 and ref["s"][-1] == pytest.approx(L, abs=1e-4)
    assert np.allclose(np.diff(ref["s"]), L / 39, atol=1e-4)


def test_poses_are_pinocchio_forward_kinematics(panda):
    import pinocchio as pin

    q = panda.named("home")
    P = frame_poses(panda, q[None], [1, 4, 7])
    data = panda.model.createData()
    pin.forwardKinematics(panda.model, data, q)
    for k, j in enumerate([1, 4, 7]):
        quat = pin.Quaternion(P[0, k, 3], P[0, k, 0], P[0, k, 1], P[0, k, 2])  # (w, x, y, z)
        assert np.allclose(quat.toRotationMatrix(), data.oMi[j].rotation, atol=1e-9)
        assert np.allclose(P[0, k, 4:], data.oMi[j].translation)


def test_meshes_are_closed_and_outward(panda):
    import coal

    for go in panda.geom_model.geometryObjects:
        V, T = mesh_of_geometry(go.geometry)
        if isinstance(go.geometry, coal.Box):
            assert len(V) == 8 and len(T) == 12
        # outward: every triangle normal points away from the centroid (the shapes are convex)
        n = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]])
        assert np.all(np.einsum("ij,ij->i", n, V[T[:, 0]] - V.mean(axis=0)) > 0)
        # closed: every edge is shared by exactly two triangles
        edges = np.sort(np.vstack([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
        _, counts = np.unique(edges, axis=0, return_counts=True)
        assert np.all(counts == 2)
    disc = load_scene("floorplan2d").geom_model.geometryObjects[0].geometry  # a cylinder
    V, _ = mesh_of_geometry(disc)
    assert np.allclose(np.linalg.norm(V[:, :2], axis=1), 0.2) and np.allclose(np.abs(V[:, 2]), 0.05)


def test_given_intervals_are_used_and_inputs_checked(panda, paths, tmp_path):
    res = write_replay(
        panda,
        {"via": paths["via"]},
        tmp_path / "r.html",
        frames=10,
        colliding={"via": [(0.0, 0.1)]},
    )
    assert res.collision_intervals["via"] == ((0.0, 0.1),) and res.colliding_frames["via"] >= 1
    with pytest.raises(ValueError, match="shape"):
        write_replay(panda, {"bad": np.zeros((3, 2))}, tmp_path / "x.html")
    with pytest.raises(ValueError, match="at least one path"):
        write_replay(panda, {}, tmp_path / "x.html")


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def test_headless_chromium_renders_the_replay(replay, tmp_path):
    exe = _chromium()
    if exe is None:
        pytest.skip("chromium is not installed (apt-get install -y chromium)")
    shot = tmp_path / "shot.png"
    cmd = [
        exe,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'profile'}",
        f"--screenshot={shot}",
        "--window-size=1000,700",
        "--enable-logging=stderr",
        "--v=0",
        replay.out.resolve().as_uri(),
    ]
    proc = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=120)
    assert shot.is_file(), proc.stderr[-2000:]
    assert "Uncaught" not in proc.stderr, proc.stderr[-2000:]
    import matplotlib.image as mpimg

    img = mpimg.imread(shot)[..., :3]
    assert img.shape[0] >= 600 and img.shape[1] >= 900
    assert float(img.std()) > 0.05  # not blank
    assert (
        len(np.unique((img[::4, ::4] * 31).astype(int).reshape(-1, 3), axis=0)) > 40
    )  # shaded 3-D, not flat
    # the page opens on the first colliding frame: red bodies and the "IN COLLISION" label
    red = (img[..., 0] > 0.85) & (img[..., 1] < 0.3) & (img[..., 2] < 0.3)
    assert red.sum() > 300


# ----------------------------------------------------------------------------------------------
# the command


def _replay_args(argv):
    from ompl_gcscert.cli.visual import configure_replay

    p = argparse.ArgumentParser()
    configure_replay(p)
    return p.parse_args(argv)


def test_cmd_replay_end_to_end_on_a_tiny_library(panda, tmp_path, capsys):
    from ompl_gcscert.regions.library import RegionLibrary
    from ompl_gcscert.geometry.polytope import HPolytope
    from ompl_gcscert.cli.visual import cmd_replay

    home = panda.named("home")
    goal = home + np.array([0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    lo, hi = panda.bounds
    boxes = [
        HPolytope.from_box(
            np.maximum(home - 0.05, lo), np.minimum(home + np.r_[0.2, [0.05] * 6], hi)
        ),
        HPolytope.from_box(
            np.maximum(goal - np.r_[0.2, [0.05] * 6], lo), np.minimum(goal + 0.05, hi)
        ),
    ]
    lib = RegionLibrary.from_arrays(
        [P.A for P in boxes], [P.b for P in boxes], scene=panda, executor=None
    )
    path = lib.save(tmp_path / "tiny.npz")
    out = tmp_path / "replay.html"
    query = "home:" + ",".join(f"{v:.6f}" for v in goal)
    assert (
        cmd_replay(
            _replay_args(
                ["panda_shelf", query, "--out", str(out), "--library", str(path), "--frames", "20"]
            )
        )
        == 0
    )
    data = _data(out)
    assert [v["label"] for v in data["views"]] == ["reference", "certified"]
    assert (
        data["views"][1]["note"].startswith("CertifiedGCS, cost")
        and sum(data["views"][1]["bad"]) == 0
    )
    assert "replay.html" in capsys.readouterr().out


def test_cmd_replay_user_errors(tmp_path):
    from ompl_gcscert.cli.visual import cmd_replay

    with pytest.raises(UserError, match="neither a named configuration"):
        cmd_replay(
            _replay_args(["panda_shelf", "home:nowhere", "--library", str(tmp_path / "x.npz")])
        )
    with pytest.raises(UserError, match="does not exist"):
        cmd_replay(
            _replay_args(
                ["panda_shelf", "home:grasp_mid_centre", "--library", str(tmp_path / "x.npz")]
            )
        )
    with pytest.raises(UserError, match="A:B"):
        cmd_replay(_replay_args(["panda_shelf", "home"]))
