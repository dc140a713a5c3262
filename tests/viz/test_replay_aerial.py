"""The replay of a flight: a translation-only robot is drawn with its trail (the whole path, red
where it collides, the other views' paths in grey) and a marker at its current position, so a
0.25 m sphere over a 48 m city stays visible."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from ompl_gcscert.scene import load_scene
from ompl_gcscert.viz.replay import translation_only, write_replay

RENDER = Path(__file__).with_name("render_replay.js")


@pytest.fixture(scope="module")
def city():
    return load_scene("aerial:world=0")


@pytest.fixture(scope="module")
def flight(city, tmp_path_factory):
    sw, ne, c = city.named("pad_sw"), city.named("pad_ne"), city.named("pad_c")
    high = np.array([[2.0, 2.0, 24.0], [46.0, 46.0, 24.0]])
    paths = {
        "reference": np.vstack([sw, ne]),  # straight through the buildings
        "certified": np.vstack([sw, high[0], high[1], ne]),  # over the roofs
        "via centre": np.vstack([sw, c]),
    }
    out = tmp_path_factory.mktemp("flight") / "flight.html"
    return paths, write_replay(
        city, {k: paths[k] for k in ("reference", "certified")}, out, frames=60
    )


def _data(path: Path) -> dict:
    m = re.search(
        r'<script id="replay-data" type="application/json">(.*?)</script>',
        path.read_text(),
        re.DOTALL,
    )
    return json.loads(m.group(1))


def test_trails_are_on_for_translating_robots_only(city):
    assert translation_only(city) and translation_only(load_scene("floorplan2d"))
    assert not translation_only(load_scene("klink:k=2"))


def test_trail_is_the_flight_path(city, flight):
    paths, res = flight
    data = _data(res.out)
    _, cert = data["views"]
    T = np.asarray(cert["trail"]).reshape(-1, 3)
    assert T.shape == (60, 3)
    # the flyer's origin is its configuration: the trail runs through the waypoints, in order
    assert np.allclose(T[0], paths["certified"][0], atol=1e-3) and np.allclose(
        T[-1], paths["certified"][-1], atol=1e-3
    )
    assert T[:, 2].max() == pytest.approx(24.0, abs=0.5)
    steps = np.linalg.norm(np.diff(T, axis=0), axis=1)
    length = np.linalg.norm(np.diff(paths["certified"], axis=0), axis=1).sum()
    assert np.median(steps) == pytest.approx(length / 59, rel=1e-3)  # equal arc lengths apart
    assert np.all(steps <= length / 59 + 1e-3)  # (shorter only where a frame pair cuts a corner)
    assert res.colliding_frames["reference"] > 0 and res.colliding_frames["certified"] == 0
    # the camera frames the whole city, not the 0.25 m body
    assert data["camera"]["radius"] > 30


def test_trail_can_be_switched(city, flight, tmp_path):
    paths, _ = flight
    off = write_replay(
        city, {"a": paths["via centre"]}, tmp_path / "off.html", frames=10, trail=False
    )
    assert _data(off.out)["views"][0]["trail"] == []
    arm = load_scene("klink:k=2")
    on = write_replay(
        arm,
        {"a": np.vstack([arm.named("east"), arm.named("north")])},
        tmp_path / "on.html",
        frames=10,
        trail=True,
    )
    assert len(_data(on.out)["views"][0]["trail"]) == 30


def test_the_page_draws_the_flight(flight, tmp_path):
    """Runs the page's own script in node (stub DOM): trails and markers land in the pictures."""
    node = shutil.which("node")
    if node is None:
        pytest.skip("node is not installed")
    _, res = flight
    proc = subprocess.run(
        [node, str(RENDER), str(res.out), str(tmp_path / "view")],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    views = [json.loads(line) for line in proc.stdout.splitlines()]
    assert len(views) == 2
    img = [
        np.frombuffer(Path(v["file"]).read_bytes(), np.uint8).reshape(v["height"], v["width"], 4)[
            ..., :3
        ]
        for v in views
    ]
    green = [((im[..., 1] > 140) & (im[..., 0] < 60) & (im[..., 2] < 90)).sum() for im in img]
    red = [((im[..., 0] > 200) & (im[..., 1] < 60) & (im[..., 2] < 60)).sum() for im in img]
    assert green[0] > 10 and green[1] > 200  # both trails drawn, the reference's mostly red
    assert red[0] > 50 and red[1] == 0
    assert views[0]["texts"] == ["IN COLLISION"] and all(len(v["markers"]) == 1 for v in views)
    assert all(float(im.std()) > 20 for im in img)  # a shaded city, not a blank canvas
