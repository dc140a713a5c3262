"""The certified local optimiser (planners/shortening.py) and the engine's check of outside
improvers: certified, never longer, endpoints kept, close to the taut path where it is known."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ompl_gcscert.certify.certificate import certify_segment, verify_path
from ompl_gcscert.planners.engine import CertifiedEngine
from ompl_gcscert.planners.shortening import PathShortener, path_length
from ompl_gcscert.regions.library import RegionLibrary
from ompl_gcscert.scene import load_scene


@pytest.fixture(scope="module")
def scene():
    return load_scene("floorplan2d")


def _check(scene):
    return lambda a, b: certify_segment(scene, a, b, check=False).certified


def _certified(scene, W) -> bool:
    return all(certify_segment(scene, a, b).certified for a, b in itertools.pairwise(W))


def test_a_zigzag_in_one_room_becomes_the_straight_segment(scene):
    W = np.array([[1.0, 1.0], [3.0, 1.5], [1.5, 3.0], [4.0, 4.0]])
    assert _certified(scene, W)
    out = PathShortener(_check(scene)).run(W, lambda: False)
    assert len(out) == 2
    np.testing.assert_array_equal(out[0], W[0])
    np.testing.assert_array_equal(out[-1], W[-1])
    assert path_length(out) == pytest.approx(math.dist(W[0], W[-1]))


def test_corner_cuts_pull_the_path_taut_around_the_door_jamb(scene):
    # south-west room -> south door (x = 5, y in [2.0, 3.1]) -> south-east room, west of the pillar
    W = np.array([[1.0, 1.0], [4.0, 2.55], [6.0, 2.55], [6.5, 1.0]])
    assert _certified(scene, W)
    calls = []
    sh = PathShortener(_check(scene))
    out = sh.run(W, lambda: False, lambda P, c: calls.append(c))
    assert verify_path(scene, out, probes=4000).certified  # every segment certified on its own
    np.testing.assert_array_equal(out[0], W[0])
    np.testing.assert_array_equal(out[-1], W[-1])
    # any path crosses x = 5 with the disc (r = 0.2) above the jamb's end at y = 2.0
    bound = min(math.dist(W[0], (5.0, y)) + math.dist((5.0, y), W[-1]) for y in np.linspace(2.2, 2.9, 71))
    assert bound <= path_length(out) <= 1.02 * bound
    assert path_length(out) < path_length(W) - 0.5
    assert calls == sorted(calls, reverse=True) and calls[-1] == pytest.approx(path_length(out))
    assert sh.stats.checks > sh.stats.accepted > 0


def test_the_termination_condition_keeps_what_is_done(scene):
    W = np.array([[1.0, 1.0], [4.0, 2.55], [6.0, 2.55], [6.5, 1.0]])
    n = {"calls": 0}

    def ptc() -> bool:
        n["calls"] += 1
        return n["calls"] > 12

    out = PathShortener(_check(scene)).run(W, ptc)
    assert _certified(scene, out) and path_length(out) <= path_length(W)


def test_outside_improvers_are_checked_again(scene):
    lib = RegionLibrary.load(scene.default_library, scene)
    eng = CertifiedEngine(lib, scene)
    W = np.array([[1.0, 1.0], [2.0, 2.0], [4.0, 2.55], [6.0, 2.55], [6.5, 1.0]])
    ptc = lambda: False
    # through the wall at x = 5, y < 2: rejected
    through = np.array([W[0], [5.0, 1.0], W[-1]])
    assert eng.accept_improved(W, lambda P, _: through, ptc) is None
    # other endpoints or junk: rejected
    assert eng.accept_improved(W, lambda P, _: P[1:], ptc) is None
    assert eng.accept_improved(W, lambda P, _: np.full((3, 2), np.nan), ptc) is None
    assert eng.accept_improved(W, lambda P, _: None, ptc) is None
    # its own segments: accepted without a new certificate; pieces of them are certified again
    q0 = scene.counters.clearance_queries
    assert eng.accept_improved(W, lambda P, _: P.copy(), ptc) is not None
    assert scene.counters.clearance_queries == q0
    halves = np.vstack([np.vstack([a, 0.5 * (a + b)]) for a, b in itertools.pairwise(W)] + [W[-1:]])
    out = eng.accept_improved(W, lambda P, _: halves, ptc)
    assert out is not None and len(out) == 2 * len(W) - 1
    assert scene.counters.clearance_queries > q0

    # a segment the improver had certified through the engine: accepted as well
    def improve(P, _ptc):
        assert eng.certify(P[0], P[2]).certified  # inside the south-west room
        return np.vstack([P[0], P[2:]])

    q0 = scene.counters.clearance_queries
    out = eng.accept_improved(W, improve, ptc)
    assert out is not None and len(out) == len(W) - 1
    spent = scene.counters.clearance_queries - q0
    assert spent > 0 and eng.accept_improved(W, improve, ptc) is not None
    assert scene.counters.clearance_queries - q0 == 2 * spent  # nothing certified twice
