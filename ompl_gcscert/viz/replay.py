"""A self-contained offline HTML replay of robot paths (reference and certified, side by side).

The HTML file carries everything it needs: the collision geometry of the scene as triangle
meshes (every collision geometry is convex here, so its convex hull *is* the shape), per-frame
joint poses computed by pinocchio, the colliding stretch of each path, and about 200 lines of
inline JavaScript that draw the scene on a ``<canvas>`` with a small z-buffered software
rasterizer (flat shading, headlight). There is no three.js, no CDN, no server, no network
address anywhere: it opens from ``file://`` in any browser, also headless.

Controls: play/pause, a frame slider shared by all views, speed, view presets (front, side,
top) and mouse drag (orbit) / wheel (zoom) on any view; all views share the camera. Frames where
a path collides show the robot in red (the colliding bodies bright red) and are marked red on
each view's timeline.

A robot that only translates (every joint prismatic: the aerial flyer) is small against its
world, so its views also draw the *trail*: the whole path of the body as a line (green, red
where it collides; fainter where a building hides it), the other views' paths in grey for
comparison, and a marker at the body's current position (``trail=`` turns it on or off for any
scene; it follows the last joint's origin).

:func:`write_replay` is the low-level entry (paths given as waypoints, or as timed
:class:`~ompl_gcscert.trajectory.trajectory.Trajectory` objects, which play in real time: frames
at the trajectory's own times); the ``gcscert replay`` command (:mod:`ompl_gcscert.cli.visual`)
plans the two answers first. A carried object (``[[attached]]``) is part of the
robot's geometry, so it moves with its hand in any replay; :func:`write_legs_replay` plays a
motion of several legs, each in its own scene (a handover: the object held by one hand, then by
the other), one leg after the other.
"""

from __future__ import annotations

import html
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "ReplayResult",
    "frame_poses",
    "mesh_of_geometry",
    "translation_only",
    "write_legs_replay",
    "write_replay",
]

#: Colours (CSS hex) of robot bodies, obstacles and collisions.
ROBOT_COLOR = "#d9dde3"
ROBOT_COLORS = ("#d9dde3", "#f2c48d")  # one per robot prefix (bimanual: left, right)
OBSTACLE_COLOR = "#b48a5a"
FLOOR_COLOR = "#c9c9c9"
HIT_COLOR = "#ff1a1a"


@dataclass(frozen=True)
class ReplayResult:
    """What :func:`write_replay` wrote.

    Attributes
    ----------
    out : Path
        The HTML file.
    frames : int
        Frames per path.
    labels : tuple of str
        The paths, in view order.
    colliding_frames : dict of str to int
        Frames shown in collision, per path.
    collision_intervals : dict of str to tuple
        Colliding stretches per path as ``(start, end)`` arc lengths (configuration units).
    triangles : int
        Triangles in the embedded scene.
    bytes : int
        Size of the HTML file.
    """

    out: Path
    frames: int
    labels: tuple[str, ...]
    colliding_frames: dict[str, int] = field(default_factory=dict)
    collision_intervals: dict[str, tuple[tuple[float, float], ...]] = field(default_factory=dict)
    triangles: int = 0
    bytes: int = 0


# ----------------------------------------------------------------------------------------------
# geometry


def _shape_points(geometry: Any) -> np.ndarray:
    """Points whose convex hull is the shape, in the geometry's own frame (m)."""
    import coal

    g = geometry
    if isinstance(g, coal.Box):
        h = np.asarray(g.halfSide, dtype=float)
        return np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
    if isinstance(g, coal.ConvexBase):
        return np.asarray(g.points(), dtype=float).reshape(-1, 3)
    ring = np.linspace(0.0, 2 * math.pi, 20, endpoint=False)
    if isinstance(g, coal.Cylinder):
        r, hl = float(g.radius), float(g.halfLength)
        c = np.column_stack([r * np.cos(ring), r * np.sin(ring)])
        return np.vstack([np.column_stack([c, np.full(len(c), z)]) for z in (-hl, hl)])
    if isinstance(g, (coal.Sphere, coal.Capsule)):
        r = float(g.radius)
        hl = float(getattr(g, "halfLength", 0.0))
        pts = []
        for lat in np.linspace(-math.pi / 2, math.pi / 2, 9):
            for lon in ring:
                p = r * np.array(
                    [math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)]
                )
                p[2] += hl if lat >= 0 else -hl
                pts.append(p)
        return np.array(pts)
    raise ValueError(f"cannot draw collision geometry of type {type(g).__name__}")


def mesh_of_geometry(
    geometry: Any, placement: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh ``(V (n, 3), T (m, 3))`` of a convex collision geometry, outward-oriented.

    ``placement`` (4×4) maps the geometry frame to the output frame (its parent joint's, or the
    world for static bodies).
    """
    from scipy.spatial import ConvexHull

    P = _shape_points(geometry)
    if placement is not None:
        P = P @ placement[:3, :3].T + placement[:3, 3]
    hull = ConvexHull(P)
    used = np.unique(hull.simplices)
    remap = -np.ones(len(P), dtype=np.int64)
    remap[used] = np.arange(len(used))
    V = P[used]
    T = remap[hull.simplices]
    # orient every triangle so that its normal agrees with the hull's outward facet normal
    n = np.cross(V[T[:, 1]] - V[T[:, 0]], V[T[:, 2]] - V[T[:, 0]])
    flip = np.einsum("ij,ij->i", n, hull.equations[:, :3]) < 0
    T[flip] = T[flip][:, [0, 2, 1]]
    return V, T


def _chain_roots(scene: Any) -> dict[int, int]:
    """Joint id → index of its kinematic chain (the ancestor whose parent is the universe)."""
    parents = scene.model.parents
    roots: dict[int, int] = {}
    order: list[int] = []
    for j in range(1, scene.model.njoints):
        r = j
        while parents[r] != 0:
            r = parents[r]
        if r not in order:
            order.append(r)
        roots[j] = order.index(r)
    return roots


def _scene_meshes(scene: Any) -> tuple[list[dict[str, Any]], list[int]]:
    """Meshes of every collision geometry; moving ones in their parent joint's frame (m)."""
    gm = scene.geom_model
    roots = _chain_roots(scene)
    joints = sorted({int(go.parentJoint) for go in gm.geometryObjects if int(go.parentJoint) != 0})
    meshes = []
    for go, info in zip(gm.geometryObjects, scene.geometries):
        V, T = mesh_of_geometry(go.geometry, np.asarray(go.placement.homogeneous))
        j = int(go.parentJoint)
        if info.kind == "obstacle":
            color = FLOOR_COLOR if float(V[:, 2].max()) <= 1e-6 else OBSTACLE_COLOR
        else:
            color = ROBOT_COLORS[roots.get(j, 0) % len(ROBOT_COLORS)] if j else ROBOT_COLOR
        meshes.append(
            {
                "name": info.name,
                "kind": info.kind,
                "joint": joints.index(j) if j else -1,
                "color": color,
                "v": [round(float(x), 5) for x in V.ravel()],
                "t": [int(i) for i in T.ravel()],
            }
        )
    return meshes, joints


def translation_only(scene: Any) -> bool:
    """True when every joint of the scene's model is prismatic (the robot only translates)."""
    model = scene.model
    kinds = [model.joints[j].shortname() for j in range(1, model.njoints)]
    return bool(kinds) and all(k.startswith("JointModelP") for k in kinds)


def frame_poses(scene: Any, Q: np.ndarray, joints: Sequence[int]) -> np.ndarray:
    """World poses of ``joints`` at each configuration: ``(frames, joints, 7)`` = (qx, qy, qz, qw, x, y, z)."""
    import pinocchio as pin

    model = scene.model
    data = model.createData()
    out = np.zeros((len(Q), len(joints), 7))
    for f, q in enumerate(Q):
        pin.forwardKinematics(model, data, q)
        for k, j in enumerate(joints):
            M = data.oMi[j]
            quat = pin.Quaternion(M.rotation)
            out[f, k, :4] = [quat.x, quat.y, quat.z, quat.w]
            out[f, k, 4:] = M.translation
    return out


def _colliding_geometries(scene: Any, Q: np.ndarray) -> list[list[int]]:
    """Per configuration, the geometry ids in some colliding pair (empty when free)."""
    import pinocchio as pin

    model, gm = scene.model, scene.geom_model
    data, gdata = model.createData(), gm.createData()
    out = []
    for q in Q:
        pin.computeCollisions(model, data, gm, gdata, q, False)
        hit: set[int] = set()
        for k, cp in enumerate(gm.collisionPairs):
            if gdata.collisionResults[k].isCollision():
                hit.update((int(cp.first), int(cp.second)))
        out.append(sorted(hit))
    return out


def _is_trajectory(path: Any) -> bool:
    """A timed trajectory (has ``duration`` and ``position(t)``) rather than waypoints."""
    return hasattr(path, "duration") and callable(getattr(path, "position", None))


def _resample(W: np.ndarray, frames: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``frames`` configurations equally spaced in arc length, their arc lengths, the length."""
    W = np.asarray(W, dtype=float)
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cum[-1])
    s = np.linspace(0.0, total, frames)
    if total == 0:
        return np.repeat(W[:1], frames, axis=0), s, 0.0
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(W) - 2)
    t = np.where(seg[i] > 0, (s - cum[i]) / np.where(seg[i] > 0, seg[i], 1.0), 0.0)
    return W[i] + np.clip(t, 0, 1)[:, None] * (W[i + 1] - W[i]), s, total


def _probe_intervals(
    scene: Any, W: np.ndarray, probes: int
) -> tuple[tuple[tuple[float, float], ...], float]:
    """Colliding stretches (arc-length intervals) and the deepest penetration (m) of a path,
    from :func:`~ompl_gcscert.certify.certificate.verify_path`'s dense probes (no certificate)."""
    from ..certify.certificate import verify_path

    v = verify_path(scene, W, probes=probes, certify=False)
    return tuple(v.collision_intervals), float(v.max_penetration)


# ----------------------------------------------------------------------------------------------
# the HTML file


def write_replay(
    scene: Any,
    paths: Mapping[str, Any],
    out: str | os.PathLike,
    *,
    colliding: Mapping[str, Sequence[tuple[float, float]]] | None = None,
    notes: Mapping[str, str] | None = None,
    frames: int = 150,
    probes: int = 2000,
    title: str | None = None,
    trail: bool | None = None,
    fps: float = 30.0,
) -> ReplayResult:
    """Write a self-contained HTML replay of ``paths`` (label → waypoints ``(n, dim)`` or a Trajectory).

    Parameters
    ----------
    scene : Scene
        The scene the paths live in (any scene: its collision geometry is drawn).
    paths : mapping of str to array_like or Trajectory
        Waypoints per path, in view order (e.g. ``{"reference": W_ref, "certified": W}``). A
        :class:`~ompl_gcscert.trajectory.trajectory.Trajectory` plays in real time: with any
        trajectory among the paths, frames are ``1/fps`` s apart over the longest duration
        (``frames`` is ignored), trajectories show their position at each frame's time and
        waypoint paths are spread evenly in arc length over the same frames.
    out : path
        The HTML file to write.
    colliding : mapping of str to sequence of (float, float), optional
        Colliding stretches per path as arc-length intervals (configuration units), e.g. a
        :class:`~ompl_gcscert.certify.certificate.PathVerdict`'s ``collision_intervals``; paths not
        given here are probed with ``probes`` dense checks (``verify_path`` without the
        certificate). Frames are also checked one by one, so a frame in collision is red even
        between probes.
    notes : mapping of str to str, optional
        One line shown under each view (status, planner, cost...).
    frames : int
        Frames per path, equally spaced in arc length; all paths play in the same time.
    title : str, optional
        Page title (default: scene name).
    trail : bool, optional
        Draw each path's trail (the last joint's origin, m) and a marker at the current frame;
        default: on when every joint is prismatic (a flying or sliding body).
    fps : float
        Frames per second of real time when a trajectory is among the paths (and the playback
        rate at speed 1×).

    Returns
    -------
    ReplayResult
    """
    if not paths:
        raise ValueError("write_replay needs at least one path")
    if frames < 2:
        raise ValueError("frames must be >= 2")
    timed = {k: v for k, v in paths.items() if _is_trajectory(v)}
    if timed:
        if not fps > 0:
            raise ValueError("fps must be > 0")
        horizon = max(float(v.duration) for v in timed.values())
        frames = max(2, math.ceil(horizon * fps) + 1)
        clock = np.minimum(np.arange(frames) / fps, horizon)
    meshes, joints = _scene_meshes(scene)
    if trail is None:
        trail = translation_only(scene)
    views = []
    result_colliding: dict[str, int] = {}
    result_intervals: dict[str, tuple[tuple[float, float], ...]] = {}
    for label, W in paths.items():
        if _is_trajectory(W):
            traj = W
            W = traj.positions(1000.0)  # the executed curve at 1 kHz: probed and drawn
        else:
            traj = None
        W = np.asarray(W, dtype=float)
        if W.ndim != 2 or W.shape[1] != scene.dim or len(W) < 1:
            raise ValueError(
                f"path {label!r}: waypoints must have shape (n, {scene.dim}), got {W.shape}"
            )
        if not np.all(np.isfinite(W)):
            raise ValueError(f"path {label!r}: waypoints contain NaN or inf")
        if len(W) == 1:
            W = np.vstack([W, W])
        if traj is not None:
            Q, s = traj.position(clock), traj.path_position(clock)
            total = float(traj.length)
        else:
            Q, s, total = _resample(W, frames)
        if colliding is not None and label in colliding:
            intervals = tuple((float(a), float(b)) for a, b in colliding[label])
            depth = math.nan
        else:
            intervals, depth = _probe_intervals(scene, W, probes)
        hits = _colliding_geometries(scene, Q)
        in_interval = np.array([any(a - 1e-12 <= x <= b + 1e-12 for a, b in intervals) for x in s])
        bad = [bool(h) or bool(i) for h, i in zip(hits, in_interval)]
        poses = frame_poses(scene, Q, joints)
        trail_points = []
        if trail and joints:  # the last joint's origin (m): the flyer itself
            trail_points = [round(float(x), 4) for x in poses[:, -1, 4:].ravel()]
        share = sum(b - a for a, b in intervals) / total if total > 0 else 0.0
        status = (
            f"collides on {100 * share:.1f}% of its length"
            + (f", {1e3 * depth:.0f} mm deep" if math.isfinite(depth) and depth > 0 else "")
            if intervals or any(bad)
            else "no collision found"
        )
        views.append(
            {
                "label": str(label),
                "note": str((notes or {}).get(label, "")),
                "status": status,
                "length": round(total, 6),
                "s": [round(float(x), 5) for x in s],
                "intervals": [[round(a, 6), round(b, 6)] for a, b in intervals],
                "bad": [int(b) for b in bad],
                "hits": [h for h in hits],
                "poses": [round(float(x), 5) for x in poses.ravel()],
                "trail": trail_points,
                "duration": round(float(traj.duration), 4) if traj is not None else None,
            }
        )
        result_colliding[str(label)] = int(sum(bad))
        result_intervals[str(label)] = intervals
    allv = np.vstack(
        [np.asarray(m["v"]).reshape(-1, 3) for m in meshes if m["joint"] < 0] or [np.zeros((1, 3))]
    )
    robot_reach = float(np.max(scene.joint_reaches)) if hasattr(scene, "joint_reaches") else 1.0
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    target = 0.5 * (lo + hi)
    radius = max(float(np.linalg.norm(hi - lo)) / 2, robot_reach, 0.5)
    data = {
        "title": title or f"{scene.name}: path replay",
        "scene": scene.name,
        "frames": frames,
        "fps": fps if timed else 30.0,
        "timed": bool(timed),
        "meshes": meshes,
        "njoints": len(joints),
        "views": views,
        "camera": {"target": [round(float(x), 4) for x in target], "radius": round(radius, 4)},
        "hitColor": HIT_COLOR,
    }
    out = _write_html(data, out)
    return ReplayResult(
        out,
        frames,
        tuple(str(k) for k in paths),
        result_colliding,
        result_intervals,
        sum(len(m["t"]) // 3 for m in meshes),
        out.stat().st_size,
    )


def _write_html(data: dict[str, Any], out: str | os.PathLike) -> Path:
    """The page with ``data`` embedded, written to ``out``."""
    text = _HTML.replace("__TITLE__", html.escape(data["title"]))
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    text = text.replace("__DATA__", payload)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(text, encoding="utf-8")
    return out


def write_legs_replay(
    scenes: Sequence[Any],
    paths: Mapping[str, Sequence[Any]],
    out: str | os.PathLike,
    *,
    notes: Mapping[str, str] | None = None,
    frames: int = 100,
    probes: int = 2000,
    title: str | None = None,
) -> ReplayResult:
    """Write a replay of motions made of legs, each leg in its own scene, played one after another.

    The scenes are one robot among the same obstacles whose carried objects (``[[attached]]``)
    change hands between legs: they must hold the same geometries in the same order (names
    checked). A carried object is drawn where its leg's scene puts it (with the hand that holds it
    in that leg); the rest is drawn from ``scenes[0]``.

    Parameters
    ----------
    scenes : sequence of Scene
        One scene per leg.
    paths : mapping of str to sequence of array_like
        Per view (e.g. ``"reference"``, ``"certified"``) the legs' waypoints, one ``(n, dim)``
        array per scene.
    out : path
        The HTML file to write.
    notes : mapping of str to str, optional
        One line under each view.
    frames : int
        Frames per leg (equally spaced in arc length within the leg).
    probes : int
        Dense checks per leg for the colliding stretches (``verify_path`` without certificate).
    title : str, optional
        Page title.

    Returns
    -------
    ReplayResult
        ``frames`` counts all legs' frames; collision intervals are in the whole motion's arc
        length.
    """
    import pinocchio as pin

    if not scenes or not paths:
        raise ValueError("write_legs_replay needs scenes and at least one path")
    names = [g.name for g in scenes[0].geometries]
    for s in scenes[1:]:
        if [g.name for g in s.geometries] != names or s.dim != scenes[0].dim:
            raise ValueError(f"scene {s.name!r} does not hold {scenes[0].name!r}'s geometries and joints")
    meshes, joints = _scene_meshes(scenes[0])
    carried = [g for g, info in enumerate(scenes[0].geometries) if info.kind == "attached"]
    gm0 = scenes[0].geom_model
    for k, g in enumerate(carried):  # drawn in their own frame, posed per frame from the leg's scene
        V, T = mesh_of_geometry(gm0.geometryObjects[g].geometry, np.eye(4))
        meshes[g]["joint"] = len(joints) + k
        meshes[g]["v"] = [round(float(x), 5) for x in V.ravel()]
        meshes[g]["t"] = [int(i) for i in T.ravel()]
    views, result_colliding, result_intervals = [], {}, {}
    for label, legs in paths.items():
        if len(legs) != len(scenes):
            raise ValueError(f"path {label!r}: {len(legs)} legs for {len(scenes)} scenes")
        S, bad, hits, poses, intervals, offset = [], [], [], [], [], 0.0
        for scene, W in zip(scenes, legs):
            W = np.asarray(W, dtype=float)
            if W.ndim != 2 or W.shape[1] != scene.dim or not np.all(np.isfinite(W)):
                raise ValueError(f"path {label!r}: waypoints must be finite, shape (n, {scene.dim})")
            if len(W) == 1:
                W = np.vstack([W, W])
            Q, s, total = _resample(W, frames)
            leg_intervals, _ = _probe_intervals(scene, W, probes)
            leg_hits = _colliding_geometries(scene, Q)
            inside = [any(a - 1e-12 <= x <= b + 1e-12 for a, b in leg_intervals) for x in s]
            P = frame_poses(scene, Q, joints)
            extra = np.zeros((len(Q), len(carried), 7))
            data, gdata = scene.model.createData(), scene.geom_model.createData()
            for f, q in enumerate(Q):
                pin.forwardKinematics(scene.model, data, q)
                pin.updateGeometryPlacements(scene.model, data, scene.geom_model, gdata)
                for k, g in enumerate(carried):
                    M = gdata.oMg[g]
                    quat = pin.Quaternion(M.rotation)
                    extra[f, k] = [quat.x, quat.y, quat.z, quat.w, *M.translation]
            S.append(s + offset)
            bad += [bool(h) or bool(i) for h, i in zip(leg_hits, inside)]
            hits += leg_hits
            poses.append(np.concatenate([P, extra], axis=1))
            intervals += [(a + offset, b + offset) for a, b in leg_intervals]
            offset += total
        share = sum(b - a for a, b in intervals) / offset if offset > 0 else 0.0
        views.append(
            {
                "label": str(label),
                "note": str((notes or {}).get(label, "")),
                "status": f"collides on {100 * share:.1f}% of its length" if any(bad) else "no collision found",
                "length": round(offset, 6),
                "s": [round(float(x), 5) for x in np.concatenate(S)],
                "intervals": [[round(a, 6), round(b, 6)] for a, b in intervals],
                "bad": [int(b) for b in bad],
                "hits": hits,
                "poses": [round(float(x), 5) for x in np.concatenate(poses).ravel()],
                "trail": [],
                "duration": None,
            }
        )
        result_colliding[str(label)] = int(sum(bad))
        result_intervals[str(label)] = tuple(intervals)
    allv = np.vstack([np.asarray(m["v"]).reshape(-1, 3) for m in meshes if m["joint"] < 0] or [np.zeros((1, 3))])
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    reach = float(np.max(scenes[0].joint_reaches)) if hasattr(scenes[0], "joint_reaches") else 1.0
    data = {
        "title": title or " → ".join(s.name for s in scenes),
        "scene": scenes[0].name,
        "frames": frames * len(scenes),
        "fps": 30.0,
        "timed": False,
        "meshes": meshes,
        "njoints": len(joints) + len(carried),
        "views": views,
        "camera": {
            "target": [round(float(x), 4) for x in 0.5 * (lo + hi)],
            "radius": round(max(float(np.linalg.norm(hi - lo)) / 2, reach, 0.5), 4),
        },
        "hitColor": HIT_COLOR,
    }
    out = _write_html(data, out)
    return ReplayResult(
        out,
        frames * len(scenes),
        tuple(str(k) for k in paths),
        result_colliding,
        result_intervals,
        sum(len(m["t"]) // 3 for m in meshes),
        out.stat().st_size,
    )


_HTML = r"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<meta name="viewport" content="width=device-width, initial-scale=1">
<title>__TITLE__</title>
<style>
body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:10px;background:#f4f5f7;color:#222}
h1{font-size:17px;margin:2px 0 8px 0}
#views{display:flex;flex-wrap:wrap;gap:10px}
.view{background:#fff;border:1px solid #d0d4da;border-radius:6px;padding:6px}
.view h2{font-size:14px;margin:0 0 2px 0}
.note{font-size:12px;color:#555;min-height:15px}
.status{font-size:12px;font-weight:600}
.status.bad{color:#c00}.status.ok{color:#197a35}
canvas.scene{display:block;background:#eef1f5;cursor:grab;border-radius:4px}
canvas.bar{display:block;margin-top:4px}
#controls{margin:8px 0;display:flex;gap:8px;align-items:center;flex-wrap:wrap;font-size:13px}
#slider{width:420px}
button{font-size:13px;padding:3px 10px}
.legend span{display:inline-block;width:11px;height:11px;margin:0 3px 0 8px;vertical-align:-1px;border:1px solid #888}
</style></head>
<body>
<h1 id="title"></h1>
<div id="controls">
<button id="play">&#9654; play</button>
<input id="slider" type="range" min="0" value="0" step="1">
<span id="frame"></span>
<label>speed <select id="speed"><option value="0.5">0.5&times;</option><option value="1" selected>1&times;</option><option value="2">2&times;</option><option value="4">4&times;</option></select></label>
<button data-view="front">front</button><button data-view="side">side</button><button data-view="top">top</button>
<span class="legend"><span style="background:#d9dde3"></span>robot<span style="background:#b48a5a"></span>obstacles<span style="background:#ff1a1a"></span>in collision</span>
</div>
<div id="views"></div>
<p id="caption" style="font-size:12px;color:#666">Drag a view to orbit, wheel to zoom. Frames are equally spaced in arc length; every path plays in the same time. The bar under each view is its path: red where it collides.</p>
<script id="replay-data" type="application/json">__DATA__</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("replay-data").textContent);
document.getElementById("title").textContent = D.title;
document.title = D.title;
const W = 440, H = 380, BAR = 16;
function hex(c){const n=parseInt(c.slice(1),16);return [(n>>16)&255,(n>>8)&255,n&255];}
const HIT = hex(D.hitColor);
// meshes: local vertices, triangles, local normals
const meshes = D.meshes.map(m => {
  const v = new Float32Array(m.v), t = new Uint32Array(m.t), nt = t.length/3, n = new Float32Array(nt*3);
  for (let i=0;i<nt;i++){const a=t[3*i]*3,b=t[3*i+1]*3,c=t[3*i+2]*3;
    const ux=v[b]-v[a],uy=v[b+1]-v[a+1],uz=v[b+2]-v[a+2],wx=v[c]-v[a],wy=v[c+1]-v[a+1],wz=v[c+2]-v[a+2];
    let nx=uy*wz-uz*wy,ny=uz*wx-ux*wz,nz=ux*wy-uy*wx;const l=Math.hypot(nx,ny,nz)||1;n[3*i]=nx/l;n[3*i+1]=ny/l;n[3*i+2]=nz/l;}
  return {joint:m.joint, kind:m.kind, color:hex(m.color), v, t, n, wv:new Float32Array(v.length), wn:new Float32Array(n.length)};
});
// eye = target + dist (cos el cos az, cos el sin az, sin el); z is up
const cam = {az:Math.PI+0.65, el:0.42, dist:2.0*D.camera.radius, target:D.camera.target.slice()};
const presets = {front:[Math.PI, 0.15], side:[-Math.PI/2, 0.15], top:[Math.PI, 1.45]};
function quatMat(x,y,z,w){return [1-2*(y*y+z*z),2*(x*y-z*w),2*(x*z+y*w),2*(x*y+z*w),1-2*(x*x+z*z),2*(y*z-x*w),2*(x*z-y*w),2*(y*z+x*w),1-2*(x*x+y*y)];}
function pose(view, f){
  const P = view.data.poses, nj = D.njoints, out = [];
  for (let j=0;j<nj;j++){const o=(f*nj+j)*7;out.push({R:quatMat(P[o],P[o+1],P[o+2],P[o+3]),t:[P[o+4],P[o+5],P[o+6]]});}
  return out;
}
function render(view, f){
  const ctx = view.ctx, img = view.img, px = view.px, zb = view.zb;
  px.fill(0xfff5f1ee); zb.fill(0);
  const ca=Math.cos(cam.az), sa=Math.sin(cam.az), ce=Math.cos(cam.el), se=Math.sin(cam.el);
  const T=cam.target, eye=[T[0]+cam.dist*ce*ca, T[1]+cam.dist*ce*sa, T[2]+cam.dist*se];
  let fx=T[0]-eye[0], fy=T[1]-eye[1], fz=T[2]-eye[2]; let l=Math.hypot(fx,fy,fz); fx/=l;fy/=l;fz/=l;
  let rx=fy, ry=-fx, rz=0; l=Math.hypot(rx,ry)||1; rx/=l; ry/=l;
  const ux=ry*fz-rz*fy, uy=rz*fx-rx*fz, uz=rx*fy-ry*fx;
  const foc = 1.1*H, cx=W/2, cy=H/2;
  let lx=-fx+0.3*rx+0.6*ux, ly=-fy+0.3*ry+0.6*uy, lz=-fz+0.3*rz+0.6*uz; l=Math.hypot(lx,ly,lz); lx/=l;ly/=l;lz/=l;
  const poses = pose(view, f), bad = view.data.bad[f], hits = new Set(view.data.hits[f]);
  const sx = new Float32Array(3), sy = new Float32Array(3), iz = new Float32Array(3);
  for (let g=0; g<meshes.length; g++){
    const m = meshes[g]; let R=null, t=null;
    if (m.joint>=0){R=poses[m.joint].R; t=poses[m.joint].t;}
    let col = m.color;
    if (hits.has(g)) col = HIT; else if (bad && m.kind!=="obstacle") col = [Math.min(255,col[0]*0.6+110), col[1]*0.55, col[2]*0.55];
    const v=m.v, n=m.n, tri=m.t, nt=tri.length/3;
    for (let i=0;i<nt;i++){
      let nx=n[3*i], ny=n[3*i+1], nz=n[3*i+2];
      if (R){const a=nx,b=ny,c=nz; nx=R[0]*a+R[1]*b+R[2]*c; ny=R[3]*a+R[4]*b+R[5]*c; nz=R[6]*a+R[7]*b+R[8]*c;}
      let skip=false;
      for (let k=0;k<3;k++){
        const o=tri[3*i+k]*3; let x=v[o], y=v[o+1], z=v[o+2];
        if (R){const a=x,b=y,c=z; x=R[0]*a+R[1]*b+R[2]*c+t[0]; y=R[3]*a+R[4]*b+R[5]*c+t[1]; z=R[6]*a+R[7]*b+R[8]*c+t[2];}
        const dx=x-eye[0], dy=y-eye[1], dz=z-eye[2];
        if (k===0 && nx*dx+ny*dy+nz*dz >= 0){skip=true;break;}
        const zc = dx*fx+dy*fy+dz*fz; if (zc<0.02){skip=true;break;}
        iz[k]=1/zc; sx[k]=cx+foc*(dx*rx+dy*ry+dz*rz)*iz[k]; sy[k]=cy-foc*(dx*ux+dy*uy+dz*uz)*iz[k];
      }
      if (skip) continue;
      const sh = 0.38+0.62*Math.max(0, nx*lx+ny*ly+nz*lz);
      const rgb = 0xff000000 | (Math.min(255,col[2]*sh)<<16) | (Math.min(255,col[1]*sh)<<8) | Math.min(255,col[0]*sh);
      const x0=Math.max(0,Math.floor(Math.min(sx[0],sx[1],sx[2]))), x1=Math.min(W-1,Math.ceil(Math.max(sx[0],sx[1],sx[2])));
      const y0=Math.max(0,Math.floor(Math.min(sy[0],sy[1],sy[2]))), y1=Math.min(H-1,Math.ceil(Math.max(sy[0],sy[1],sy[2])));
      const area=(sx[1]-sx[0])*(sy[2]-sy[0])-(sx[2]-sx[0])*(sy[1]-sy[0]);
      if (Math.abs(area)<1e-9) continue;
      for (let yy=y0; yy<=y1; yy++){
        const py=yy+0.5;
        for (let xx=x0; xx<=x1; xx++){
          const pxx=xx+0.5;
          let w0=((sx[1]-pxx)*(sy[2]-py)-(sx[2]-pxx)*(sy[1]-py))/area;
          let w1=((sx[2]-pxx)*(sy[0]-py)-(sx[0]-pxx)*(sy[2]-py))/area;
          const w2=1-w0-w1;
          if (w0<0||w1<0||w2<0) continue;
          const z = w0*iz[0]+w1*iz[1]+w2*iz[2], idx=yy*W+xx;
          if (z>zb[idx]){zb[idx]=z; px[idx]=rgb;}
        }
      }
    }
  }
  if (view.data.trail.length){
    // trails: the other views' paths in grey, then this view's (red where it collides)
    const proj = (T,k) => {const dx=T[3*k]-eye[0], dy=T[3*k+1]-eye[1], dz=T[3*k+2]-eye[2];
      const zc=dx*fx+dy*fy+dz*fz; if (zc<0.02) return null; const i=1/zc;
      return [cx+foc*(dx*rx+dy*ry+dz*rz)*i, cy-foc*(dx*ux+dy*uy+dz*uz)*i, i];};
    for (const o of views) if (o!==view && o.data.trail.length) trailLine(o.data.trail, null, TRAIL_OTHER, 1, proj, px, zb);
    trailLine(view.data.trail, view.data.bad, TRAIL, 2, proj, px, zb);
    view.marker = proj(view.data.trail, f);
  }
  ctx.putImageData(img,0,0);
  if (view.marker){const m=view.marker; ctx.beginPath(); ctx.arc(m[0],m[1],5,0,2*Math.PI);
    ctx.fillStyle=bad?"#ff1a1a":"#ffffff"; ctx.fill(); ctx.lineWidth=2; ctx.strokeStyle="#111"; ctx.stroke();}
  if (bad){ctx.fillStyle="rgba(220,0,0,0.88)";ctx.font="bold 14px sans-serif";ctx.fillText("IN COLLISION",10,22);}
  // timeline
  const b = view.bar, L = view.data.length || 1;
  b.clearRect(0,0,W,BAR); b.fillStyle="#8fd19e"; b.fillRect(0,4,W,BAR-8);
  b.fillStyle="#e00000"; for (const [s0,s1] of view.data.intervals){b.fillRect(W*s0/L,2,Math.max(2,W*(s1-s0)/L),BAR-4);}
  const s = view.data.s[f]; b.fillStyle="#111"; b.fillRect(Math.min(W-2,W*s/L-1),0,3,BAR);
}
// a path as a line of `width` px, depth-tested against the z-buffer (hidden stretches drawn faint)
const TRAIL = [26,158,58], TRAIL_OTHER = [90,90,90];
function trailLine(T, bad, rgb, width, proj, px, zb){
  const n = T.length/3;
  let p = proj(T,0);
  for (let k=0;k<n-1;k++){
    const q = proj(T,k+1);
    if (p && q){
      const col = bad && (bad[k]||bad[k+1]) ? HIT : rgb;
      const steps = Math.max(1, Math.ceil(Math.max(Math.abs(q[0]-p[0]), Math.abs(q[1]-p[1]))));
      for (let s=0;s<=steps;s++){
        const t=s/steps, x=p[0]+(q[0]-p[0])*t, y=p[1]+(q[1]-p[1])*t, iz=p[2]+(q[2]-p[2])*t;
        for (let ox=0;ox<width;ox++) for (let oy=0;oy<width;oy++){
          const xx=Math.floor(x)+ox, yy=Math.floor(y)+oy;
          if (xx<0||yy<0||xx>=W||yy>=H) continue;
          const idx=yy*W+xx, a = iz*1.003 >= zb[idx] ? 1.0 : 0.3, v=px[idx];
          const r=(v&255)*(1-a)+col[0]*a, g=((v>>8)&255)*(1-a)+col[1]*a, b=((v>>16)&255)*(1-a)+col[2]*a;
          px[idx] = 0xff000000 | (b<<16) | (g<<8) | r;
        }
      }
    }
    p = q;
  }
}
const views = [];
const host = document.getElementById("views");
for (const vd of D.views){
  const div=document.createElement("div"); div.className="view";
  const h=document.createElement("h2"); h.textContent=vd.label; div.appendChild(h);
  const note=document.createElement("div"); note.className="note"; note.textContent=vd.note; div.appendChild(note);
  const st=document.createElement("div"); st.className="status "+(vd.intervals.length||vd.bad.some(x=>x)?"bad":"ok"); st.textContent=vd.status; div.appendChild(st);
  const c=document.createElement("canvas"); c.className="scene"; c.width=W; c.height=H; div.appendChild(c);
  const bc=document.createElement("canvas"); bc.className="bar"; bc.width=W; bc.height=BAR; div.appendChild(bc);
  host.appendChild(div);
  const ctx=c.getContext("2d"), img=ctx.createImageData(W,H);
  views.push({data:vd, ctx, img, px:new Uint32Array(img.data.buffer), zb:new Float32Array(W*H), bar:bc.getContext("2d"), canvas:c});
}
if (D.views.some(v=>v.trail.length)) document.querySelector(".legend").insertAdjacentHTML("beforeend",
  '<span style="background:#1a9e3a"></span>path<span style="background:#5a5a5a"></span>the other path');
const slider=document.getElementById("slider"), label=document.getElementById("frame"), playBtn=document.getElementById("play");
slider.max = D.frames-1;
let frame=0, playing=false, last=0, acc=0;
if (D.timed) document.getElementById("caption").textContent="Drag a view to orbit, wheel to zoom. Timed trajectories play in real time at 1\u00d7 (frames "+(1000/D.fps).toFixed(1)+" ms apart); paths without times are spread evenly in arc length over the same frames. The bar under each view is its path: red where it collides.";
function draw(){for (const v of views) render(v, frame); slider.value=frame; label.textContent=D.timed?("t = "+(frame/D.fps).toFixed(2)+" s"):("frame "+(frame+1)+" / "+D.frames);}
slider.addEventListener("input", ()=>{frame=+slider.value; draw();});
playBtn.addEventListener("click", ()=>{playing=!playing; playBtn.innerHTML=playing?"&#10074;&#10074; pause":"&#9654; play"; if (playing){if (frame>=D.frames-1) frame=0; last=performance.now(); requestAnimationFrame(tick);}});
function tick(now){
  if (!playing) return;
  acc += (now-last)/1000*D.fps*(+document.getElementById("speed").value); last=now;
  const step=Math.floor(acc); if (step>0){acc-=step; frame=Math.min(D.frames-1, frame+step); draw();}
  if (frame>=D.frames-1){playing=false; playBtn.innerHTML="&#9654; play"; return;}
  requestAnimationFrame(tick);
}
for (const b of document.querySelectorAll("button[data-view]")) b.addEventListener("click", ()=>{const p=presets[b.dataset.view]; cam.az=p[0]; cam.el=p[1]; draw();});
let drag=null;
for (const v of views){
  v.canvas.addEventListener("mousedown", e=>{drag=[e.clientX,e.clientY,cam.az,cam.el];});
  v.canvas.addEventListener("wheel", e=>{e.preventDefault(); cam.dist*=Math.exp(0.001*e.deltaY); draw();}, {passive:false});
}
window.addEventListener("mousemove", e=>{if(!drag) return; cam.az=drag[2]-0.01*(e.clientX-drag[0]); cam.el=Math.max(-1.5,Math.min(1.5,drag[3]+0.01*(e.clientY-drag[1]))); draw();});
window.addEventListener("mouseup", ()=>{drag=null;});
// start on the first colliding frame of any view, so a still image shows the failure
const firstBad = Math.min(...views.map(v=>{const k=v.data.bad.indexOf(1); return k<0?Infinity:k;}));
if (isFinite(firstBad)) frame = firstBad;
draw();
</script>
</body></html>
"""
