"""C-IRIS regions: the θ-polytope of a certified set lies inside it (both constructions, against
dense samples), and with pydrake the testbed checks exactly the scene's pairs and certifies a
region whose samples are all free."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ompl_gcscert.regions.ciris import (
    CertifiedRegion,
    CIrisParams,
    drake_available,
    tangent_coordinates,
    theta_polytope,
)
from ompl_gcscert.scene import load_scene

needs_drake = pytest.mark.skipif(not drake_available(), reason="pydrake is not installed")


def _random_set(rng, dim, faces=8):
    """A random s-polytope about the seed: unit normals, offsets 0.2–1.2 (s units)."""
    C = rng.normal(size=(faces, dim))
    C /= np.linalg.norm(C, axis=1, keepdims=True)
    return C, rng.uniform(0.2, 1.2, faces), np.full(dim, -3.0), np.full(dim, 3.0)


def _exact(X, C, d, sl, su, seed, revolute):
    r = CertifiedRegion(seed, C, d, sl, su, None, "", 0.0)
    return r.contains(X, revolute)


@pytest.mark.parametrize("method", ["hull", "faces"])
def test_theta_polytope_lies_inside_the_certified_set(method):
    rng = np.random.default_rng(3)
    revolute = np.array([True, True])
    for trial in range(2):
        seed = rng.uniform(-1.0, 1.0, 2)
        C, d, sl, su = _random_set(rng, 2)
        Q = theta_polytope(C, d, sl, su, seed, revolute, method=method)
        assert Q is not None and Q.contains(seed)
        X = np.vstack(
            [Q.sample(m, 1000, np.random.default_rng(trial)) for m in ("area", "contour")]
        )
        assert _exact(X, C, d, sl, su, seed, revolute).all()
        # and it is not a sliver of it: a good share of the exact set's samples are inside
        box = seed + 2 * np.arctan(np.array([sl, su]))
        U = rng.uniform(np.maximum(box[0], seed - 3), np.minimum(box[1], seed + 3), (6000, 2))
        ex = _exact(U, C, d, sl, su, seed, revolute)
        share = Q.contains(U)[ex].mean()
        assert share > (0.85 if method == "hull" else 0.5), share


def test_theta_polytope_in_three_joints_one_prismatic():
    rng = np.random.default_rng(5)
    for revolute in (np.array([True, False, True]),):
        seed = rng.uniform(-0.5, 0.5, 3)
        C, d, sl, su = _random_set(rng, 3, faces=6)
        Q = theta_polytope(C, d, sl, su, seed, revolute, rays=8, cells=4)
        assert Q is not None
        X = Q.sample("contour", 2000, np.random.default_rng(0))
        assert _exact(X, C, d, sl, su, seed, revolute).all()


def test_tangent_coordinates_and_settings():
    seed = np.array([0.5, 1.0])
    S = tangent_coordinates(np.array([[0.5 + math.pi / 2, 3.0]]), seed, np.array([True, False]))
    assert S[0, 0] == pytest.approx(1.0) and S[0, 1] == pytest.approx(2.0)
    with pytest.raises(ValueError, match="solver"):
        CIrisParams(solver="gurobi")
    with pytest.raises(ValueError, match="angle_margin"):
        CIrisParams(angle_margin=2.0)
    with pytest.raises(ValueError, match="method"):
        theta_polytope(
            np.eye(2),
            np.ones(2),
            -np.ones(2),
            np.ones(2),
            np.zeros(2),
            np.ones(2, bool),
            method="x",
        )


@needs_drake
def test_testbed_checks_exactly_the_scenes_pairs():
    from ompl_gcscert.regions.ciris import DrakeTestbed

    scene = load_scene("klink:k=2")
    tb = DrakeTestbed(scene)
    cfp, _keep, ignored = tb.free_polytope(scene.named("north"))
    assert len(cfp.map_geometries_to_separating_planes()) - len(ignored) == scene.num_pairs == 10
    lo, hi = tb.limits(np.array([2.9, 0.0]))
    assert hi[0] == pytest.approx(math.pi - 0.001, abs=0.01) and lo[0] == pytest.approx(
        2.9 - math.pi + 0.25
    )
    with pytest.raises(ValueError, match="not a box, sphere, cylinder or capsule"):
        DrakeTestbed(load_scene("panda_shelf"))  # meshes (their convex hulls) are not supported


@needs_drake
def test_a_certified_region_is_free():
    from ompl_gcscert.regions.ciris import DrakeTestbed, grow_certified_region

    scene = load_scene("klink:k=2")
    tb = DrakeTestbed(scene)
    r = grow_certified_region(
        tb, scene.named("north"), CIrisParams(binary_iterations=3, bilinear_iterations=0)
    )
    assert r.certified and r.polytope.contains(scene.named("north"))
    rng = np.random.default_rng(0)
    X = r.polytope.sample("area", 1500, rng)
    assert scene.is_valid_batch(X).all()
    assert r.contains(X, tb.revolute).all()
    assert r.record()["status"] == "certified" and r.programs >= 2
