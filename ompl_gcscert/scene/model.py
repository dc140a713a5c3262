"""Scenes and the collision oracle: robot(s) + obstacles from a small TOML file.

A :class:`Scene` owns a pinocchio model and a coal collision model built once at load (meshes
convexified), answers validity and clearance queries (single and batched, with counters), and
carries the kinematic reach bounds every certificate rests on: per joint, per geometry and per
collision pair.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import time
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import robots as _robots
from .rates import ConfigurationMemo, PairRates, quadratic_strides, stride, strides
from .spec import check_keys, check_obstacle_tables, find_scene_file, parse_scene_name, resolve_path, robot_data_share, scene_error, substitute, typed_parameter, vector
from .worlds import generate_obstacles

log = logging.getLogger("ompl_gcscert")

#: Subtracted from every computed distance (m) so that GJK's tolerance never makes a reported
#: clearance larger than the true one.
DISTANCE_MARGIN = 1e-5
#: GJK stopping tolerance (m); coal's default 1e-6 lets two runs on one pair differ by ~2 µm.
GJK_TOLERANCE = 1e-8
#: Joint acceleration limit (rad/s² or m/s²) where the scene file names none: MoveIt's fallback
#: (``DEFAULT_ACCEL_MAX`` of its iterative parabolic time parameterization).
DEFAULT_ACCELERATION = 1.0
#: Below this many pairs, computing all of them in C++ beats culling them from Python.
ALL_PAIRS_BELOW = 100
#: Non-empty once a scene of this process has made the stride code's first call.
_STRIDE_WARMED: list[bool] = []
_SHAPES = ("box", "cylinder", "sphere", "capsule", "mesh")


@dataclass
class OracleCounters:
    """How often the oracle was asked: boolean checks, clearance queries, exact pair distances."""

    valid_checks: int = 0
    clearance_queries: int = 0
    pair_distances: int = 0

    def reset(self) -> None:
        """Set all counters to zero."""
        self.valid_checks = self.clearance_queries = self.pair_distances = 0

    def snapshot(self) -> dict[str, int]:
        """Counters as a plain dict."""
        return {
            "valid_checks": self.valid_checks,
            "clearance_queries": self.clearance_queries,
            "pair_distances": self.pair_distances,
        }


@dataclass(frozen=True)
class GeometryInfo:
    """A collision geometry: name, kind (robot/attached/obstacle), parent joint, bounding sphere."""

    name: str
    kind: str
    joint: int
    center: np.ndarray  # bounding-sphere centre in the parent joint frame (m)
    radius: float  # bounding-sphere radius (m)
    points: np.ndarray = field(repr=False)  # support points in the parent joint frame (m)
    pad: float = 0.0  # geometry is inside the union of balls of radius pad around conv(points)


@dataclass(frozen=True, eq=False)
class _RobotStage:
    """What a scene keeps when its obstacles change: the parsed robot, never modified."""

    model: Any  # pinocchio Model (shared by every scene derived from this one)
    geom_model: Any  # pinocchio GeometryModel of the robot's own geometry (copied per world)
    srdfs: tuple[str, ...]  # prefixed SRDF texts (disabled collision pairs)
    hash_parts: tuple[str, ...]  # URDF texts, part of the geometry hash
    urdf_text: str
    lower: np.ndarray
    upper: np.ndarray
    joint_names: list[str]
    named: dict[str, np.ndarray]
    meshes: dict = field(default_factory=dict)  # (path, scale) -> (convex hull, file bytes)


def load_scene(name_or_path: str | os.PathLike, **overrides: Any) -> Scene:
    """Load a scene by shipped name (``"panda_shelf"``, ``"klink:k=7"``) or by TOML path.

    Overrides replace the scene's ``[parameters]`` (e.g. ``k`` for the k-link arm).
    """
    name = str(name_or_path)
    name, inline = parse_scene_name(name)
    inline.update(overrides)
    path = find_scene_file(name)
    text = path.read_text()
    try:
        spec = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{path}: malformed TOML: {exc}") from None
    check_keys(spec, str(path), text)
    return Scene(spec, source=path, overrides=inline, checked=True)


# ----------------------------------------------------------------------------------------------
# the scene


class Scene:
    """A robot (one or several) among obstacles, with a coal collision oracle.

    Configurations are vectors of the unlocked joints in model order (rad for revolute joints,
    m for prismatic ones). Distances are in metres.
    """

    def __init__(
        self,
        spec: Mapping[str, Any],
        *,
        source: Path | None = None,
        overrides: Mapping[str, Any] | None = None,
        checked: bool = False,
    ) -> None:
        t0 = time.perf_counter()
        self.source = Path(source) if source is not None else None
        src = str(self.source) if self.source else "<scene>"
        self._overrides = dict(overrides or {})
        base = self.source.parent if self.source else Path.cwd()
        if not isinstance(spec, Mapping):
            raise scene_error(src, "scene must be a table")
        if not checked:
            check_keys(spec, src)
        params = dict(spec.get("parameters", {}))
        unknown = set(self._overrides) - set(params)
        if unknown:
            raise scene_error(src, f"unknown scene parameter(s) {sorted(unknown)}; known: {sorted(params) or 'none'}")
        for key, value in self._overrides.items():
            params[key] = self._overrides[key] = typed_parameter(src, key, value, params[key])
        for key, rng in spec.get("parameter_ranges", {}).items():
            if key not in params:
                raise scene_error(src, f"parameter_ranges names {key!r}, which is not a parameter")
            lo, hi = rng
            if not lo <= params[key] <= hi:
                raise scene_error(src, f"parameter {key}={params[key]} outside [{lo}, {hi}]")
        try:
            spec = substitute({k: v for k, v in spec.items() if k != "parameters"}, params)
        except KeyError as exc:
            raise scene_error(src, f"undefined parameter ${exc.args[0]}") from None
        if "generated_obstacles" in spec:  # expanded once, so hash and oracle see plain boxes
            spec["obstacle"] = list(spec.get("obstacle", [])) + generate_obstacles(spec["generated_obstacles"], src)
        self.parameters = params
        self.name = str(spec.get("name", self.source.stem if self.source else "scene"))
        if self._overrides:
            self.name += ":" + ",".join(f"{k}={v}" for k, v in sorted(self._overrides.items()))
        self.description = str(spec.get("description", ""))
        self.workspace_units = str(spec.get("units", "m"))
        self._spec = spec
        #: The scene this one was changed from (:meth:`with_obstacles`, :meth:`without_obstacles`).
        self.parent: Scene | None = None
        self._changes: tuple[dict[str, list], ...] = ()
        self._build(spec, src, base)
        self.load_time = time.perf_counter() - t0

    # -- construction: the robot stage (parsed once) and the world stage (redone per change) ----

    def _build(self, spec: Mapping[str, Any], src: str, base: Path) -> None:
        self._robot = self._build_robot(spec, src, base)
        self._build_world(spec, src, base)

    def _build_robot(self, spec: Mapping[str, Any], src: str, base: Path) -> _RobotStage:
        """Parse the URDFs and SRDFs, lock joints, convexify meshes, read bounds and named
        configurations: everything a change of obstacles leaves as it is."""
        import coal
        import pinocchio as pin

        robots = spec.get("robot")
        if isinstance(robots, Mapping):
            robots = [robots]
        if not robots:
            raise scene_error(src, "needs at least one [[robot]]")
        roots, srdfs, locked, pkg_dirs, hash_parts = [], [], {}, [], []
        for n, r in enumerate(robots):
            where = f"robot {n + 1}"
            prefix = str(r.get("prefix", ""))
            urdf = r.get("urdf")
            if not isinstance(urdf, str):
                raise scene_error(src, f"{where}: 'urdf' (a path, erd:<path> or generated:<kind>) is required")
            if urdf.startswith("generated:"):
                kind = urdf.split(":", 1)[1]
                if kind not in _robots.GENERATORS:
                    raise scene_error(src, f"{where}: unknown generated robot {kind!r}; known: {sorted(_robots.GENERATORS)}")
                try:
                    text = _robots.GENERATORS[kind](r.get("params", {}))
                except (TypeError, ValueError) as exc:
                    raise scene_error(src, f"{where}: {exc}") from None
            else:
                path = resolve_path(urdf, base)
                if not path.is_file():
                    raise FileNotFoundError(f"{src}: {where}: URDF not found: {path}")
                text = path.read_text()
            hash_parts.append(text)
            try:
                root = _robots.prefix_urdf(text, prefix)
            except Exception as exc:  # noqa: BLE001 - XML errors of any kind are the user's file
                raise scene_error(src, f"{where}: cannot parse URDF: {exc}") from None
            xyz = tuple(vector(src, r.get("base_xyz", [0, 0, 0]), 3, f"{where}: base_xyz"))
            rpy = tuple(vector(src, r.get("base_rpy", [0, 0, 0]), 3, f"{where}: base_rpy"))
            roots.append((root, _robots.root_link(root), xyz, rpy))
            if r.get("srdf"):
                spath = resolve_path(str(r["srdf"]), base)
                if not spath.is_file():
                    raise FileNotFoundError(f"{src}: {where}: SRDF not found: {spath}")
                srdfs.append(_robots.prefix_srdf(spath.read_text(), prefix))
            for jname, val in dict(r.get("locked", {})).items():
                locked[prefix + jname] = float(val)
            for d in r.get("package_dirs", []):
                pkg_dirs.append(str(resolve_path(d, base)))
        if any("package://" in t for t in hash_parts):
            pkg_dirs.append(str(robot_data_share()))
        urdf_text = _robots.combine_urdfs(roots)
        try:
            model = pin.buildModelFromXML(urdf_text)
            gmodel = pin.buildGeomFromUrdfString(model, urdf_text, pin.COLLISION, package_dirs=pkg_dirs)
        except (RuntimeError, ValueError) as exc:
            raise scene_error(src, f"pinocchio could not build the robot: {exc}") from None

        # lock joints
        if locked:
            q_ref = pin.neutral(model)
            ids = []
            for jname, val in locked.items():
                if not model.existJointName(jname):
                    raise scene_error(src, f"locked joint {jname!r} is not in the robot")
                jid = model.getJointId(jname)
                if model.joints[jid].nq != 1:
                    raise scene_error(src, f"locked joint {jname!r} must have one coordinate")
                q_ref[model.joints[jid].idx_q] = val
                ids.append(jid)
            model, gmodel = pin.buildReducedModel(model, gmodel, ids, q_ref)
        for jid in range(1, model.njoints):
            if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
                raise scene_error(src, f"joint {model.names[jid]!r} is not a 1-DOF revolute/prismatic joint")
        for go in gmodel.geometryObjects:  # collision meshes become their convex hulls
            g = go.geometry
            if isinstance(g, coal.BVHModelBase):
                g.buildConvexHull(True, "Qt")
                go.geometry = g.convex

        joint_names = [model.names[j] for j in range(1, model.njoints)]
        lo = np.array(model.lowerPositionLimit, dtype=float)
        hi = np.array(model.upperPositionLimit, dtype=float)
        for jname, (blo, bhi) in dict(spec.get("bounds", {})).items():
            if jname not in joint_names:
                raise scene_error(src, f"bounds for unknown joint {jname!r}; joints: {joint_names}")
            i = joint_names.index(jname)
            lo[i], hi[i] = float(blo), float(bhi)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(lo < hi)):
            raise scene_error(src, f"joint bounds must be finite and increasing: {lo}, {hi}")
        lo.flags.writeable = False
        hi.flags.writeable = False

        dim = model.nq
        named = {}
        for cname, values in dict(spec.get("named_configurations", {})).items():
            if isinstance(values, Mapping):  # {base, bend}: first joint, bend spread over the rest
                try:
                    base_angle, bend = float(values["base"]), float(values["bend"])
                except (KeyError, TypeError, ValueError):
                    raise scene_error(src, f"named configuration {cname!r}: table form needs base and bend") from None
                values = [base_angle] + [bend / max(dim - 1, 1)] * (dim - 1)
            named[cname] = vector(src, values, dim, f"named configuration {cname!r}")
        bad = [n for n, q in named.items() if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9)]
        if bad:
            raise scene_error(src, f"named configurations outside the joint bounds: {bad}")
        return _RobotStage(model, gmodel, tuple(srdfs), tuple(hash_parts), urdf_text, lo, hi, joint_names, named)

    def _build_world(self, spec: Mapping[str, Any], src: str, base: Path) -> None:
        """Add the obstacles and attached objects to a copy of the robot's geometry, filter the
        collision pairs, and derive what depends on them (broadphase, bounding volumes, reaches,
        culling, named configurations in collision)."""
        import pinocchio as pin

        robot = self._robot
        model = robot.model
        gmodel = robot.geom_model.copy()  # the robot's geometry objects; their shapes are shared
        kinds: dict[int, str] = dict.fromkeys(range(gmodel.ngeoms), "robot")
        self._hash_mesh = []

        # obstacles and attached objects
        for kind_key, kind in (("obstacle", "obstacle"), ("attached", "attached")):
            for n, ob_spec in enumerate(spec.get(kind_key, [])):
                where = f"{kind_key} {ob_spec.get('name', n + 1)}"
                shape = self._make_shape(ob_spec, src, where, base)
                local = pin.SE3(
                    pin.rpy.rpyToMatrix(*vector(src, ob_spec.get("rpy", [0, 0, 0]), 3, f"{where}: rpy")),
                    vector(src, ob_spec.get("xyz", [0, 0, 0]), 3, f"{where}: xyz"),
                )
                name = str(ob_spec.get("name", f"{kind_key}{n}"))
                if kind == "obstacle":
                    go = pin.GeometryObject(name, 0, 0, local, shape)
                else:
                    link = ob_spec.get("link")
                    if not isinstance(link, str) or not model.existFrame(link):
                        raise scene_error(src, f"{where}: attached to unknown link {link!r}")
                    fid = model.getFrameId(link)
                    frame = model.frames[fid]
                    go = pin.GeometryObject(name, frame.parentJoint, fid, frame.placement * local, shape)
                kinds[gmodel.addGeometryObject(go)] = kind

        # collision pairs: all, minus SRDF-disabled, adjacent/same-joint robot parts, static-static
        gmodel.addAllCollisionPairs()
        carried = [(cp.first, cp.second) for cp in gmodel.collisionPairs if "attached" in (kinds[cp.first], kinds[cp.second])]
        for srdf in robot.srdfs:
            pin.removeCollisionPairsFromXML(model, gmodel, srdf, False)
        # an SRDF disables pairs of the robot's own links (by link name, so also an object attached
        # to one); a carried object reaches past its link's mesh, so its pairs are kept
        left = {(cp.first, cp.second) for cp in gmodel.collisionPairs}
        for a, b in carried:
            if (a, b) not in left:
                gmodel.addCollisionPair(pin.CollisionPair(a, b))
        keep = []
        parent_joint = [go.parentJoint for go in gmodel.geometryObjects]
        for cp in gmodel.collisionPairs:
            a, b = cp.first, cp.second
            ja, jb = parent_joint[a], parent_joint[b]
            if ja == 0 and jb == 0:
                continue
            if kinds[a] != "obstacle" and kinds[b] != "obstacle":
                if ja == jb or model.parents[ja] == jb or model.parents[jb] == ja:
                    continue
            keep.append((a, b))
        gmodel.removeAllCollisionPairs()
        for a, b in keep:
            gmodel.addCollisionPair(pin.CollisionPair(a, b))
        if not keep:
            raise scene_error(src, "the scene has no collision pairs to check")

        self.model = model
        self.geom_model = gmodel
        self.data = model.createData()
        self.geom_data = gmodel.createData()
        for req in self.geom_data.distanceRequests:
            req.gjk_tolerance = GJK_TOLERANCE
        # boolean checks through coal's dynamic AABB tree: same pairs, ~10x fewer narrow phases
        self._broadphase = pin.BroadPhaseManager_DynamicAABBTreeCollisionManager(
            model, gmodel, self.geom_data
        )
        self.dim = model.nq
        self.joint_names = list(robot.joint_names)
        self.pairs = np.array(keep, dtype=np.int64)
        self.counters = OracleCounters()
        self._geometry_kinds = kinds
        self._urdf_text = robot.urdf_text
        self._hash_parts = list(robot.hash_parts)
        self._lower, self._upper = robot.lower, robot.upper

        self._geometry = [self._geometry_info(gid) for gid in range(gmodel.ngeoms)]
        self._compute_reaches(float(spec.get("reach_pad", 0.005)))
        self._prepare_culling()

        self._named = {k: v.copy() for k, v in robot.named.items()}
        self._named_in_collision = tuple(n for n, q in self._named.items() if self.clearance(q, check=False) <= 0.0)
        if not _STRIDE_WARMED:
            # the stride code's first call in a process pays numpy's and scipy's one-time costs
            # (~6 ms on bimanual_shelf): here, not inside a planner's first timed query
            q0 = 0.5 * (self._lower + self._upper)
            self.min_stride(q0, self.piece_rates(np.full(self.dim, 1.0 / math.sqrt(self.dim))), check=False)
            _STRIDE_WARMED.append(True)
        self.counters.reset()
        if self._named_in_collision:
            log.warning("%s: named configuration(s) in collision: %s", src, ", ".join(self._named_in_collision))

    def _make_shape(self, spec: Mapping[str, Any], src: str, where: str, base: Path):
        import coal

        shape = spec.get("shape")
        if shape not in _SHAPES:
            raise scene_error(src, f"{where}: shape must be one of {_SHAPES}, got {shape!r}")
        try:
            if shape == "box":
                size = vector(src, spec.get("size"), 3, f"{where}: size")
                if np.any(size <= 0):
                    raise scene_error(src, f"{where}: box sizes must be > 0")
                return coal.Box(*size)
            if shape == "sphere":
                return coal.Sphere(self._positive(src, where, spec, "radius"))
            if shape == "cylinder":
                return coal.Cylinder(
                    self._positive(src, where, spec, "radius"), self._positive(src, where, spec, "length")
                )
            if shape == "capsule":
                return coal.Capsule(
                    self._positive(src, where, spec, "radius"), self._positive(src, where, spec, "length")
                )
        except KeyError:
            raise scene_error(src, f"{where}: missing size parameters") from None
        path = resolve_path(str(spec.get("path", "")), base)
        if not path.is_file():
            raise FileNotFoundError(f"{src}: {where}: mesh not found: {path}")
        scale = vector(src, spec.get("scale", [1, 1, 1]), 3, f"{where}: scale")
        key = (str(path.resolve()), tuple(float(x) for x in scale))
        hit = self._robot.meshes.get(key)  # a changed scene reuses the hulls of its meshes
        if hit is None:
            mesh = coal.MeshLoader().load(str(path), scale)
            mesh.buildConvexHull(True, "Qt")
            hit = self._robot.meshes[key] = (mesh.convex, path.read_bytes())
        self._hash_mesh.append(hit[1])
        return hit[0]

    @staticmethod
    def _positive(src: str, where: str, spec: Mapping[str, Any], key: str) -> float:
        if key not in spec:
            raise scene_error(src, f"{where}: missing {key!r}")
        v = float(spec[key])
        if not v > 0 or not math.isfinite(v):
            raise scene_error(src, f"{where}: {key} must be > 0")
        return v

    def _geometry_info(self, gid: int) -> GeometryInfo:
        import coal

        go = self.geom_model.geometryObjects[gid]
        g = go.geometry
        pad = 0.0
        if isinstance(g, coal.Box):
            h = np.asarray(g.halfSide, dtype=float)
            pts = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * h
        elif isinstance(g, coal.Sphere):
            pts, pad = np.zeros((1, 3)), float(g.radius)
        elif isinstance(g, (coal.Cylinder, coal.Capsule)):
            pts = np.array([[0, 0, -g.halfLength], [0, 0, g.halfLength]], dtype=float)
            pad = float(g.radius)
        elif isinstance(g, coal.ConvexBase):
            pts = np.asarray(g.points(), dtype=float).reshape(-1, 3)
        else:
            raise ValueError(f"unsupported collision geometry {type(g).__name__} ({go.name})")
        M = go.placement
        pts = pts @ np.asarray(M.rotation).T + np.asarray(M.translation)
        center = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
        radius = float(np.max(np.linalg.norm(pts - center, axis=1)) + pad)
        return GeometryInfo(go.name, self._geometry_kinds[gid], int(go.parentJoint), center, radius, pts, pad)

    def _compute_reaches(self, reach_pad: float) -> None:
        """Per-geometry, per-joint reach bounds r (m per rad, or 1 for prismatic joints)."""
        import pinocchio as pin

        model = self.model
        nj = model.njoints
        data = model.createData()
        q0 = 0.5 * (self._lower + self._upper)
        pin.computeJointJacobians(model, data, q0)
        axes, prismatic = np.zeros((nj, 3)), np.zeros(nj, dtype=bool)
        for j in range(1, nj):
            col = np.asarray(pin.getJointJacobian(model, data, j, pin.LOCAL))[:, model.joints[j].idx_v]
            lin, ang = col[:3], col[3:]
            if np.linalg.norm(ang) > 1e-9:
                axes[j] = ang / np.linalg.norm(ang)
            else:
                axes[j] = lin / np.linalg.norm(lin)
                prismatic[j] = True
        # |o_j - o_parent(j)| bound: fixed offset plus prismatic travel
        hop = np.zeros(nj)
        for j in range(1, nj):
            hop[j] = np.linalg.norm(np.asarray(model.jointPlacements[j].translation))
            if prismatic[j]:
                iq = model.joints[j].idx_q
                hop[j] += max(abs(self._lower[iq]), abs(self._upper[iq]))
        self._prismatic = prismatic
        R = np.zeros((len(self._geometry), self.dim))
        for gid, info in enumerate(self._geometry):
            j = info.joint
            if j == 0:
                continue
            far = float(np.max(np.linalg.norm(info.points, axis=1))) + info.pad
            p = info.points
            axis_dist = float(np.max(np.linalg.norm(p - np.outer(p @ axes[j], axes[j]), axis=1))) + info.pad
            chain, k = 0.0, j
            while k != 0:
                iq = model.joints[k].idx_q
                if prismatic[k]:
                    R[gid, iq] = 1.0
                else:
                    R[gid, iq] = (axis_dist if k == j else chain + far) + reach_pad
                chain += hop[k]
                k = model.parents[k]
        self.geometry_reaches = R
        self.joint_reaches = R.max(axis=0)
        # a pair's distance moves only with joints that move one body and not the other
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        moves_a, moves_b = R[a] > 0, R[b] > 0
        self.pair_reaches = np.where(moves_a & ~moves_b, R[a], 0.0) + np.where(moves_b & ~moves_a, R[b], 0.0)
        self.lipschitz = float(np.sqrt(np.sum(self.joint_reaches**2)))
        self._prepare_rates(axes, prismatic, moves_a & ~moves_b, moves_b & ~moves_a, reach_pad)

    def _prepare_rates(self, axes, prismatic, only_a, only_b, reach_pad: float) -> None:
        """Static tables of :meth:`piece_rates` and :meth:`min_stride` (see :mod:`.rates`): one
        entry per (moving geometry, revolute joint before its own), the joints' local axes, which
        joints come after which (in configuration indices), and the pairs' one-side masks."""
        model = self.model
        geoms, joints, iqs, pads = [], [], [], []
        after = np.zeros((self.dim, self.dim))  # after[k, k'] = 1: joint k' lies after joint k
        for j in range(1, model.njoints):
            k = model.parents[j]
            while k != 0:
                after[model.joints[k].idx_q, model.joints[j].idx_q] = 1.0
                k = model.parents[k]
        for gid, info in enumerate(self._geometry):
            k = model.parents[info.joint] if info.joint != 0 else 0
            while k != 0:
                if not prismatic[k]:
                    geoms.append(gid)
                    joints.append(k)
                    iqs.append(model.joints[k].idx_q)
                    pads.append(info.radius + reach_pad)
                k = model.parents[k]
        for k in range(1, model.njoints):
            if prismatic[k]:  # a prismatic joint moves every point at rate 1 wherever it is
                after[model.joints[k].idx_q] = 0.0
        self._rate_after = after
        self._rate_joints = sorted(set(joints))
        slot = {k: n for n, k in enumerate(self._rate_joints)}
        self._rate_geom = np.array(geoms, dtype=np.int64)
        self._rate_jslot = np.array([slot[k] for k in joints], dtype=np.int64)
        self._rate_iq = np.array(iqs, dtype=np.int64)
        self._rate_pad = np.array(pads, dtype=float)
        self._rate_axes = np.array([axes[k] for k in self._rate_joints]).reshape(-1, 3)
        # F[p, g·dim + i] = 1 where joint i moves geometry g of pair p and not the other one:
        # a pair's rate is F @ (per-geometry, per-joint rates), one sparse product per query
        from scipy.sparse import csr_array

        a, b = self.pairs[:, 0], self.pairs[:, 1]
        rows, cols = [], []
        for side, mask in ((a, only_a), (b, only_b)):
            p, i = np.nonzero(mask)
            rows.append(p)
            cols.append(side[p] * self.dim + i)
        rows, cols = np.concatenate(rows), np.concatenate(cols)
        self._rate_pairs = csr_array(
            (np.ones(len(rows)), (rows, cols)), shape=(self.num_pairs, len(self._geometry) * self.dim)
        )
        # the entries' columns of it: what a pair's rate loses where an entry is smaller at q
        self._rate_entries = self._rate_pairs[:, self._rate_geom * self.dim + self._rate_iq].tocsr()
        self._rate_R = self.geometry_reaches[self._rate_geom, self._rate_iq]
        # entries' geometries among the moving ones, whose centres the culling computes
        ginfo = self._geometry
        moving = [g for g, info in enumerate(ginfo) if info.joint != 0]
        mslot = {g: n for n, g in enumerate(moving)}
        self._rate_cslot = np.array([mslot[g] for g in geoms], dtype=np.int64)

    def piece_rates(self, speeds: Any, scale: float = 1.0) -> PairRates:
        """The per-pair rates of a piece traversed at unit speed with ``|dq_i/ds| ≤ speeds_i``
        (for a segment of unit direction ``u``: ``|u|``), scaled by ``scale`` ≥ 1 (a padded
        Lipschitz constant); see :mod:`ompl_gcscert.scene.rates`."""
        speeds = np.asarray(speeds, dtype=float)
        if speeds.shape != (self.dim,) or not np.all(np.isfinite(speeds)) or np.any(speeds < 0):
            raise ValueError(f"speeds must be {self.dim} finite non-negative bounds")
        RS = self.geometry_reaches * speeds
        const = np.maximum((self._rate_pairs @ RS.ravel()) * scale, 1e-12)
        V = RS @ self._rate_after.T  # V[g, k]: how fast g's distance from axis k can grow
        growth = (self._rate_pairs @ (V * speeds).ravel()) * scale
        return PairRates(const, growth, speeds[self._rate_iq] * scale)

    def _rates_at(self, rates: PairRates, placed: tuple[np.ndarray, np.ndarray] | None) -> np.ndarray:
        """``w0`` (n_pairs,): each pair's rate bound at the configuration of the last forward
        kinematics (``placed``: the moving geometries' centres and their joints' placements, as
        :meth:`_moving_centres` computes them)."""
        if not len(self._rate_geom):
            return rates.const
        C, H = placed if placed is not None else self._moving_centres()
        H = H[self._rate_hslot]
        ax = (H[:, :3, :3] @ self._rate_axes[:, :, None])[self._rate_jslot, :, 0]
        v = C[self._rate_cslot] - H[self._rate_jslot, :3, 3]
        along = np.einsum("ij,ij->i", v, ax)
        rho = np.sqrt(np.maximum(np.einsum("ij,ij->i", v, v) - along * along, 0.0)) + self._rate_pad
        # the constant rate less what each entry (geometry, axis) is smaller at q
        cut = np.maximum(self._rate_R - rho, 0.0) * rates.entry_speeds
        return np.maximum(rates.const - self._rate_entries @ cut, 1e-12)

    def _prepare_culling(self) -> None:
        ginfo = self._geometry
        moving = [g for g, info in enumerate(ginfo) if info.joint != 0]
        slot = np.full(len(ginfo), -1, dtype=np.int64)
        slot[moving] = np.arange(len(moving))
        # the joints whose placements a query needs: those that carry moving geometries (their
        # centres) and the axes of the rates (:meth:`_rates_at`)
        joints = sorted({ginfo[g].joint for g in moving} | set(self._rate_joints))
        jslot = {j: n for n, j in enumerate(joints)}
        self._placed_joints = joints
        self._gj = np.array([jslot[ginfo[g].joint] for g in moving], dtype=np.int64)
        self._rate_hslot = np.array([jslot[k] for k in self._rate_joints], dtype=np.int64)
        gc = np.array([ginfo[g].center for g in moving]).reshape(-1, 3)
        self._gc1 = np.hstack([gc, np.ones((len(gc), 1))])  # homogeneous centres
        radius = np.array([info.radius for info in ginfo])
        a, b = self.pairs[:, 0], self.pairs[:, 1]
        # order each pair so that side a moves; a static side b is bounded by its world AABB
        swap = slot[a] < 0
        a, b = np.where(swap, b, a), np.where(swap, a, b)
        static_b = slot[b] < 0
        # lb = |distance of a's centre from b's sphere or AABB| - radii, computed in two groups
        # (:meth:`_sphere_bounds`): pairs with a static side b (a's centre outside b's padded
        # world AABB) and pairs of two moving spheres, in one order that it undoes
        static, moving_pairs = np.flatnonzero(static_b), np.flatnonzero(~static_b)
        self._cull_order = np.argsort(np.concatenate([static, moving_pairs]))
        self._cull_sa = slot[a[static]]
        self._cull_slo = np.empty((len(static), 3))
        self._cull_shi = np.empty((len(static), 3))
        for g in {int(g) for g in b[static]}:  # each static geometry's padded world AABB
            rows = b[static] == g
            self._cull_slo[rows] = ginfo[g].points.min(axis=0) - ginfo[g].pad
            self._cull_shi[rows] = ginfo[g].points.max(axis=0) + ginfo[g].pad
        self._cull_ma, self._cull_mb = slot[a[moving_pairs]], slot[b[moving_pairs]]
        self._cull_r = np.where(static_b, radius[a], radius[a] + radius[b])

    def _sphere_bounds(self, q: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
        """Lower bounds (m) of each pair's distance from bounding spheres and static AABBs, and the
        moving geometries' world centres and joint placements (:meth:`_moving_centres`).

        Valid only where positive: a non-positive bound says nothing about penetration depth.
        """
        import pinocchio as pin

        pin.forwardKinematics(self.model, self.data, q)
        C, H = self._moving_centres()
        X = np.take(C, self._cull_sa, axis=0)
        out = np.maximum(self._cull_slo - X, 0.0) + np.maximum(X - self._cull_shi, 0.0)
        D = np.concatenate([out, np.take(C, self._cull_ma, axis=0) - np.take(C, self._cull_mb, axis=0)])
        lb = np.sqrt(np.einsum("ij,ij->i", D, D))[self._cull_order]
        lb -= self._cull_r
        return lb, (C, H)

    def _moving_centres(self) -> tuple[np.ndarray, np.ndarray]:
        """World bounding-sphere centres of the moving geometries (m) and the placements
        (4×4) of the joints that carry them or are the rates' axes, from the last forward
        kinematics."""
        # indexing the vector costs ~3 µs a joint (a new wrapper each time), one tolist() about one
        oMi = self.data.oMi.tolist()
        H = np.array([oMi[j].homogeneous for j in self._placed_joints])
        return np.einsum("nij,nj->ni", H[self._gj, :3, :], self._gc1), H

    # -- changing the world at run time ----------------------------------------------------------

    def with_obstacles(self, obstacles: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> Scene:
        """A new scene: this one with ``obstacles`` added. The robot model is shared, not parsed again.

        Parameters
        ----------
        obstacles : table or sequence of tables
            Tables as a scene file's ``[[obstacle]]`` takes them (``{"name": "box1", "shape":
            "box", "size": [0.05, 0.05, 0.1], "xyz": [0.6, 0.1, 0.3]}``; spheres, cylinders,
            capsules, meshes; m, rad), checked by the same schema. A table with ``link`` is an
            ``[[attached]]`` object carried by that link. Every table needs a ``name`` unique in
            the scene (:meth:`without_obstacles` removes by name).

        Returns
        -------
        Scene
            Its own geometry hash, collision pairs, bounding volumes and reaches; the same robot,
            bounds and named configurations. It pickles (and goes to worker processes) as this
            scene's recipe plus the change, and :attr:`changes` lists what was changed.

        Raises
        ------
        ValueError
            For a table the schema rejects, a missing or duplicate name, or an unknown link.
        """
        entries = [obstacles] if isinstance(obstacles, Mapping) else list(obstacles)
        entries = [_plain(e) for e in entries]
        where = f"{self._source_label()}: with_obstacles"
        check_obstacle_tables(entries, where)
        taken = set(self.obstacle_names)
        for n, e in enumerate(entries, start=1):
            name = e.get("name")
            if not isinstance(name, str) or not name:
                raise ValueError(f"{where}: table {n} needs a 'name' (without_obstacles removes by name)")
            if name in taken:
                raise ValueError(f"{where}: the scene already has an object named {name!r}")
            taken.add(name)
        spec = dict(self._spec)
        for key, part in (("obstacle", [e for e in entries if "link" not in e]), ("attached", [e for e in entries if "link" in e])):
            if part:
                spec[key] = [*spec.get(key, []), *part]
        return self._changed(spec, {"add": entries})

    def without_obstacles(self, names: str | Sequence[str]) -> Scene:
        """A new scene: this one without the obstacles or attached objects ``names``.

        ``ValueError`` listing the scene's objects for a name it does not have. The robot model is
        shared, not parsed again (see :meth:`with_obstacles`).
        """
        names = [names] if isinstance(names, str) else [str(n) for n in names]
        known = self.obstacle_names
        unknown = [n for n in names if n not in known]
        if unknown:
            raise ValueError(
                f"{self._source_label()}: without_obstacles: no object named {', '.join(map(repr, unknown))}; "
                f"the scene has {', '.join(known) or 'none'}"
            )
        drop = set(names)
        spec = dict(self._spec)
        for key in ("obstacle", "attached"):
            if key in spec:
                kept = [e for n, e in enumerate(spec[key]) if _entry_name(e, key, n) not in drop]
                if kept:
                    spec[key] = kept
                else:
                    del spec[key]
        return self._changed(spec, {"remove": names})

    def apply_changes(self, changes: Sequence[Mapping[str, Any]]) -> Scene:
        """This scene with :attr:`changes` of another scene replayed (``{"add": [tables]}``,
        ``{"remove": [names]}``, in order); what library headers record and pickling uses."""
        scene = self
        for op in changes:
            if set(op) == {"add"}:
                scene = scene.with_obstacles(op["add"])
            elif set(op) == {"remove"}:
                scene = scene.without_obstacles(op["remove"])
            else:
                raise ValueError(f"a scene change is {{'add': [...]}} or {{'remove': [...]}}, not {dict(op)!r}")
        return scene

    @property
    def changes(self) -> list[dict[str, list]]:
        """What was added to and removed from the scene file's world, in order (JSON-ready)."""
        return [dict(op) for op in self._changes]

    @property
    def world_tables(self) -> list[dict[str, Any]]:
        """The scene's ``[[obstacle]]`` and ``[[attached]]`` tables (copies; attached ones have
        ``link``), as :meth:`with_obstacles` takes them."""
        return [_plain(e) for key in ("obstacle", "attached") for e in self._spec.get(key, [])]

    @property
    def obstacle_names(self) -> list[str]:
        """Names of the obstacles and attached objects, in model order."""
        return [
            _entry_name(e, key, n) for key in ("obstacle", "attached") for n, e in enumerate(self._spec.get(key, []))
        ]

    def ancestor(self, geometry_hash: str) -> Scene | None:
        """This scene or the one it was changed from (or that one's, ...) with ``geometry_hash``."""
        scene: Scene | None = self
        while scene is not None:
            if scene.geometry_hash == geometry_hash:
                return scene
            scene = scene.parent
        return None

    def _source_label(self) -> str:
        return str(self.source) if self.source else "<scene>"

    def _changed(self, spec: dict[str, Any], op: dict[str, list]) -> Scene:
        """A scene sharing this one's robot stage, with ``spec``'s world built anew."""
        t0 = time.perf_counter()
        new = Scene.__new__(Scene)
        new.source, new._overrides, new.parameters = self.source, dict(self._overrides), dict(self.parameters)
        new.name, new.description, new.workspace_units = self.name, self.description, self.workspace_units
        new._spec = spec
        new.parent = self
        new._changes = (*self._changes, op)
        new._robot = self._robot
        new._build_world(spec, f"{self._source_label()} (changed)", self.source.parent if self.source else Path.cwd())
        new.load_time = time.perf_counter() - t0
        return new

    # -- properties -----------------------------------------------------------------------------

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint bounds ``(lower, upper)`` (rad or m)."""
        return self._lower, self._upper

    @property
    def reference(self) -> str | None:
        """What :func:`load_scene` takes to load this scene again: its TOML path, with any
        overrides (``/path/klink.toml:k=10``); ``None`` for a scene built in memory."""
        if self.source is None:
            return None
        over = ",".join(f"{k}={v}" for k, v in sorted(self._overrides.items()))
        return str(self.source.resolve()) + (f":{over}" if over else "")

    @property
    def library_dir(self) -> Path | None:
        """Folder of this scene's region libraries: ``<folder of the TOML>/<its stem>/``.

        ``None`` for a scene built from a spec in memory.
        """
        if self.source is None:
            return None
        return self.source.parent / self.source.stem

    @property
    def default_library(self) -> Path | None:
        """The region library the scene names (``default_library = "name"`` in its TOML).

        A plain name means ``library_dir / "<name>.npz"``; a relative path (``"libs/x.npz"``)
        is taken from the TOML's folder. Without the key it is ``library_dir / "<stem>.npz"``.
        ``None`` for a scene built in memory. The file need not exist.
        """
        if self.source is None:
            return None
        name = str(self._spec.get("default_library", "") or self.source.stem)
        if "/" in name or name.endswith(".npz"):
            path = Path(name)
            return path if path.is_absolute() else self.source.parent / path
        return self.library_dir / f"{name}.npz"

    @property
    def named_configurations(self) -> dict[str, np.ndarray]:
        """Named configurations (copies)."""
        return {k: v.copy() for k, v in self._named.items()}

    @property
    def named_in_collision(self) -> tuple[str, ...]:
        """Named configurations the collision oracle rejects (reported once, at load)."""
        return self._named_in_collision

    def named(self, name: str) -> np.ndarray:
        """One named configuration; ``ValueError`` listing the known names if unknown."""
        if name not in self._named:
            raise ValueError(f"unknown named configuration {name!r}; known: {sorted(self._named)}")
        return self._named[name].copy()

    # -- motion limits: velocity from the URDF, acceleration from the scene file -----------------

    @property
    def velocity_limits(self) -> np.ndarray:
        """Joint speed limits (rad/s or m/s) of the unlocked joints: the URDF's ``<limit velocity>``.

        Read from pinocchio's ``model.velocityLimit``; ``ValueError`` naming the joints whose
        limit is missing, zero or not finite.
        """
        v = np.array(self.model.velocityLimit, dtype=float)
        bad = [n for n, x in zip(self.joint_names, v) if not (math.isfinite(x) and x > 0)]
        if bad:
            raise ValueError(f"{self.name}: joints without a positive finite <limit velocity=...>: {bad}")
        v.flags.writeable = False
        return v

    @property
    def acceleration_limits(self) -> np.ndarray:
        """Joint acceleration limits (rad/s² or m/s²) from the scene file's ``acceleration_limits``.

        The key is a number (every joint) or a table ``{ joint_name = value }``; joints it does not
        name get :data:`DEFAULT_ACCELERATION` (URDF has no acceleration limits). ``ValueError`` on
        unknown joint names or values that are not positive and finite.
        """
        raw = self._spec.get("acceleration_limits", DEFAULT_ACCELERATION)
        src = str(self.source) if self.source else "<scene>"
        a = np.full(self.dim, DEFAULT_ACCELERATION)
        if isinstance(raw, Mapping):
            for jname, val in raw.items():
                if jname not in self.joint_names:
                    raise scene_error(src, f"acceleration_limits: unknown joint {jname!r}; joints: {self.joint_names}")
                a[self.joint_names.index(jname)] = float(val)
        elif isinstance(raw, (int, float)) and not isinstance(raw, bool):
            a[:] = float(raw)
        else:
            raise scene_error(src, "acceleration_limits must be a number or a table { joint = value }")
        if not np.all(np.isfinite(a) & (a > 0)):
            raise scene_error(src, f"acceleration_limits must be positive and finite, got {a}")
        a.flags.writeable = False
        return a

    @property
    def num_pairs(self) -> int:
        """Number of filtered collision pairs."""
        return len(self.pairs)

    @property
    def geometries(self) -> list[GeometryInfo]:
        """Collision geometries with their bounding spheres."""
        return list(self._geometry)

    @property
    def geometry_hash(self) -> str:
        """SHA-256 of everything that decides collisions (robots, obstacles, pairs, bounds)."""
        if not hasattr(self, "_hash"):
            h = hashlib.sha256()
            for part in self._hash_parts:
                h.update(part.encode())
            for raw in getattr(self, "_hash_mesh", []):
                h.update(raw)
            geo = {k: self._spec.get(k) for k in ("robot", "obstacle", "attached", "bounds")}
            h.update(json.dumps(geo, sort_keys=True, default=str).encode())
            h.update(self.pairs.tobytes())
            self._hash = h.hexdigest()
        return self._hash

    def __repr__(self) -> str:
        return f"Scene({self.name!r}, dim={self.dim}, pairs={self.num_pairs}, L={self.lipschitz:.3f})"

    def __reduce__(self):
        if self._changes:  # the scene file's recipe and the changes, replayed
            root = self
            while root.parent is not None:
                root = root.parent
            return (_changed_scene, (root, self.changes))
        if self.source is None:
            return (Scene, (self._spec,), None)
        return (load_scene, (str(self.source),), None, None, None) if not self._overrides else (
            _load_with_overrides,
            (str(self.source), tuple(sorted(self._overrides.items()))),
        )

    def summary(self) -> str:
        """A few human-readable lines about the scene."""
        kinds = [info.kind for info in self._geometry]
        return "\n".join(
            [
                f"scene {self.name}: {self.description}".rstrip(": "),
                f"  dof {self.dim}: {', '.join(self.joint_names)}",
                f"  geometries: {kinds.count('robot')} robot, {kinds.count('attached')} attached, "
                f"{kinds.count('obstacle')} obstacles; {self.num_pairs} collision pairs",
                f"  Lipschitz bound L = {self.lipschitz:.3f} (joint reaches "
                + ", ".join(f"{r:.2f}" for r in self.joint_reaches)
                + ")",
                f"  named configurations: {', '.join(self._named) or 'none'}",
                f"  loaded in {self.load_time:.2f} s",
            ]
        )

    # -- input checks ---------------------------------------------------------------------------

    def check_configuration(self, q: Any, *, bounds: bool = True) -> np.ndarray:
        """Return ``q`` as a float array of shape (dim,), or raise ``ValueError`` naming the problem."""
        arr = np.asarray(q, dtype=float)
        if arr.shape != (self.dim,):
            raise ValueError(f"configuration must have shape ({self.dim},), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"configuration has NaN or inf: {arr}")
        if bounds:
            tol = 1e-9
            out = np.flatnonzero((arr < self._lower - tol) | (arr > self._upper + tol))
            if out.size:
                i = int(out[0])
                raise ValueError(
                    f"joint {self.joint_names[i]} = {arr[i]:.6g} outside its bounds "
                    f"[{self._lower[i]:.6g}, {self._upper[i]:.6g}]"
                )
        return arr

    def check_batch(self, Q: Any, *, bounds: bool = True) -> np.ndarray:
        """Return ``Q`` as a float array of shape (n, dim), or raise ``ValueError``."""
        arr = np.asarray(Q, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != self.dim:
            raise ValueError(f"configurations must have shape (n, {self.dim}), got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("configurations contain NaN or inf")
        if bounds and arr.size:
            tol = 1e-9
            if np.any(arr < self._lower - tol) or np.any(arr > self._upper + tol):
                raise ValueError("configurations outside the joint bounds")
        return arr

    # -- the oracle -----------------------------------------------------------------------------

    def is_valid(self, q: Any, *, check: bool = True) -> bool:
        """True when ``q`` is inside the bounds and collision-free."""
        import pinocchio as pin

        if check:
            q = self.check_configuration(q, bounds=False)
            if np.any(q < self._lower) or np.any(q > self._upper):
                return False
        self.counters.valid_checks += 1
        return not pin.computeCollisions(self.model, self.data, self._broadphase, q, True)

    def is_valid_batch(self, Q: Any, *, check: bool = True) -> np.ndarray:
        """Validity of each row of ``Q`` (n, dim) → bool array (n,)."""
        import pinocchio as pin

        if check:
            Q = self.check_batch(Q, bounds=False)
        inside = np.all((Q >= self._lower) & (Q <= self._upper), axis=1)
        out = np.zeros(len(Q), dtype=bool)
        model, data, bp = self.model, self.data, self._broadphase
        for i in np.flatnonzero(inside):
            out[i] = not pin.computeCollisions(model, data, bp, Q[i], True)
        self.counters.valid_checks += int(inside.sum())
        return out

    def pair_distances(self, q: Any, *, check: bool = True) -> np.ndarray:
        """Signed distance of every collision pair (m; negative = penetration), in ``pairs`` order."""
        import pinocchio as pin

        if check:
            q = self.check_configuration(q, bounds=True)
        pin.computeDistances(self.model, self.data, self.geom_model, self.geom_data, q)
        self.counters.clearance_queries += 1
        self.counters.pair_distances += self.num_pairs
        d = np.fromiter((r.min_distance for r in self.geom_data.distanceResults), float, self.num_pairs)
        return d - DISTANCE_MARGIN

    def clearance_exact(self, q: Any, *, check: bool = True) -> float:
        """Smallest signed distance over all pairs, every pair computed (the naive reference)."""
        return float(self.pair_distances(q, check=check).min())

    def _min_ratio(self, q: np.ndarray, weights: np.ndarray | None, offset: float = 0.0) -> tuple[float, int]:
        """min over pairs of (d_p − offset) / w_p with exact distances only where a pair can be the
        minimum (a non-positive d_p − offset is taken as it is, unweighted).

        Returns the minimum and the index of the pair attaining it. Pairs are visited in order of
        their lower bound; the loop stops once the next lower bound exceeds the running minimum.
        """
        import pinocchio as pin

        if self.num_pairs < ALL_PAIRS_BELOW:
            d = self.pair_distances(q, check=False) - offset
            val = d if weights is None else np.where(d > 0, d / weights, d)
            k = int(np.argmin(val))
            return float(val[k]), k
        lb = self._sphere_bounds(q)[0] - offset
        # a non-positive bound says nothing about how deep a pair penetrates: compute those always
        keys = lb if weights is None else lb / weights
        keys[lb <= 0] = -np.inf
        pin.updateGeometryPlacements(self.model, self.data, self.geom_model, self.geom_data)
        gm, gd = self.geom_model, self.geom_data
        n = 0

        def distance(k: int) -> float:
            nonlocal n
            n += 1
            return pin.computeDistance(gm, gd, k).min_distance - DISTANCE_MARGIN - offset

        def value(k: int, d: float) -> float:
            return d if weights is None or d <= 0 else d / weights[k]

        best, best_k, _ = _best_pair(keys, distance, value)
        self.counters.clearance_queries += 1
        self.counters.pair_distances += n
        return best, best_k

    def min_distance_ratio(
        self, q: Any, weights: np.ndarray | None = None, *, offset: float = 0.0, check: bool = True
    ) -> tuple[float, int]:
        """``min_p (d_p(q) − offset) / w_p`` over pairs (unweighted where not positive) and the index
        of the binding pair.

        ``weights`` (n_pairs,) are positive rates (e.g. ``pair_reaches @ |u|``); ``None`` gives the
        clearance minus ``offset`` (m, a safety margin). Exact, with the same culling as
        :meth:`clearance`.
        """
        if check:
            q = self.check_configuration(q, bounds=True)
        if weights is not None:
            weights = np.asarray(weights, dtype=float)
            if weights.shape != (self.num_pairs,) or not np.all(weights > 0):
                raise ValueError(f"weights must be {self.num_pairs} positive rates")
        return self._min_ratio(q, weights, float(offset))

    def pair_strides(
        self, q: Any, rates: PairRates, *, offset: float = 0.0, check: bool = True
    ) -> np.ndarray:
        """Every pair's proven stride from ``q`` along a piece with ``rates`` (configuration units;
        the distance beyond ``offset`` where it is not positive), every pair computed: the naive
        reference of :meth:`min_stride`."""
        d = self.pair_distances(q, check=check) - offset  # its kinematics serve the rates
        return strides(d, self._rates_at(rates, None), rates.growth, rates.const)

    def min_stride(
        self,
        q: Any,
        rates: PairRates,
        *,
        offset: float = 0.0,
        check: bool = True,
        memo: ConfigurationMemo | None = None,
    ) -> tuple[float, int, float]:
        """The stride (configuration units) proven free from ``q`` along a piece with ``rates``
        (:meth:`piece_rates`), every pair kept ``offset`` (m) apart: ``(stride, binding pair,
        its distance beyond offset)``; ``stride ≤ 0`` (the distance) in collision.

        Each pair's stride is :func:`~ompl_gcscert.scene.rates.strides` of its distance, with its
        rate at ``q``; exact, with the culling of :meth:`clearance` (a pair is computed only when
        its bounding-sphere stride can be the smallest). Never shorter than the stride of the
        constant rates (``min_distance_ratio(q, rates.const)``).

        ``memo`` (a :class:`~ompl_gcscert.scene.rates.ConfigurationMemo` of this scene) keeps what
        a query learnt at ``q`` (its bounds, placements and exact pair distances) for the next
        piece that starts or ends there, in any direction: a call that computes no new pair
        distance is not a clearance query.
        """
        import pinocchio as pin

        if check:
            q = self.check_configuration(q, bounds=True)
        wc, w1 = rates.const, rates.growth
        key = q.tobytes() if memo is not None else None
        known = memo.get(key) if memo is not None else None
        if self.num_pairs < ALL_PAIRS_BELOW:
            if known is None:
                d_all = self.pair_distances(q, check=False)  # its kinematics serve the rates
                known = (d_all, self._moving_centres())
                if memo is not None:
                    memo.put(key, known)
            d = known[0] - offset
            val = strides(d, self._rates_at(rates, known[1]), w1, wc)
            k = int(np.argmin(val))
            return float(val[k]), k, float(d[k])
        placed_here = known is None  # the model's placements are those of q
        if known is None:
            lb, placed = self._sphere_bounds(q)
            known = (lb, placed, {})
            if memo is not None:
                memo.put(key, known)
        lb, placed, exact = known
        lb = lb - offset
        w0 = self._rates_at(rates, placed)
        # the quadratic stride of the bound: a lower bound of each pair's stride (the larger of
        # it and d / wc), which is all the culling needs
        keys = quadratic_strides(lb, w0, w1)
        keys[lb <= 0] = -np.inf
        gm, gd = self.geom_model, self.geom_data
        n = 0

        def distance(k: int) -> float:
            nonlocal n, placed_here
            d = exact.get(k)
            if d is None:
                if n == 0:
                    if placed_here:
                        pin.updateGeometryPlacements(self.model, self.data, gm, gd)
                    else:
                        pin.updateGeometryPlacements(self.model, self.data, gm, gd, q)
                    placed_here = True
                d = exact[k] = pin.computeDistance(gm, gd, k).min_distance - DISTANCE_MARGIN
                n += 1
            return d - offset

        best, best_k, best_d = _best_pair(
            keys, distance, lambda k, d: stride(d, w0[k], w1[k], wc[k])
        )
        if n:
            self.counters.clearance_queries += 1
            self.counters.pair_distances += n
        return best, best_k, best_d

    def clearance(self, q: Any, *, check: bool = True) -> float:
        """Clearance φ(q) (m): smallest signed distance over all filtered pairs; ≤ 0 in collision.

        Exact: pairs are culled only when their bounding-volume lower bound exceeds the current
        minimum, so the value equals :meth:`clearance_exact` up to the solver's tolerance.
        """
        if check:
            q = self.check_configuration(q, bounds=True)
        return self._min_ratio(q, None)[0]

    def clearance_batch(self, Q: Any, *, check: bool = True) -> np.ndarray:
        """Clearance of each row of ``Q`` (n, dim) → (n,) metres."""
        if check:
            Q = self.check_batch(Q, bounds=True)
        return np.array([self._min_ratio(q, None)[0] for q in Q])

    def directional_stride(self, q: Any, direction: Any, *, check: bool = True) -> float:
        """Length (configuration units) along unit ``direction`` from ``q`` proven collision-free.

        min over pairs of d_p(q) / (Σ_i r_i^p |u_i|), where r^p are the pair's reaches; ≤ 0 in
        collision. Never shorter than ``clearance(q) / lipschitz``.
        """
        if check:
            q = self.check_configuration(q, bounds=True)
        u = np.abs(np.asarray(direction, dtype=float))
        w = self.pair_reaches @ u
        w = np.maximum(w, 1e-12)
        return self._min_ratio(q, w)[0]


def _best_pair(keys: np.ndarray, distance, value) -> tuple[float, int, float]:
    """The pair of smallest ``value(k, distance(k))`` given lower bounds ``keys`` of the values:
    ``(value, pair, distance)``. The pair with the smallest bound first; its value caps which
    other pairs can matter, so only those few are sorted and computed (``distance`` is called
    once per pair it needs)."""
    k0 = int(np.argmin(keys))
    d0 = distance(k0)
    best, best_k, best_d = value(k0, d0), k0, d0
    cand = np.flatnonzero(keys < best)
    for k in cand[np.argsort(keys[cand])].tolist():
        if keys[k] >= best:
            break
        if k == k0:
            continue
        d = distance(k)
        val = value(k, d)
        if val < best:
            best, best_k, best_d = val, k, d
    return best, best_k, best_d


def _load_with_overrides(path: str, items: tuple[tuple[str, Any], ...]) -> Scene:
    return load_scene(path, **dict(items))


def _changed_scene(root: Scene, changes: Sequence[Mapping[str, Any]]) -> Scene:
    return root.apply_changes(changes)


def _entry_name(entry: Mapping[str, Any], key: str, n: int) -> str:
    """The name an [[obstacle]] / [[attached]] entry gets in the model (as ``_build_world``)."""
    return str(entry.get("name", f"{key}{n}"))


def _plain(value: Any) -> Any:
    """``value`` with NumPy arrays and scalars as plain lists and numbers (tables stay dicts)."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def estimate_lipschitz(
    scene: Scene, n: int = 2000, *, rng: np.random.Generator | None = None, step: float = 1e-3
) -> float:
    """Worst measured directional rate |φ(q + h u) − φ(q)| / h over ``n`` random probes (m/rad).

    Probes are uniform in the bounds with random unit directions; ``step`` is h (rad or m).
    """
    rng = np.random.default_rng(0) if rng is None else rng
    lo, hi = scene.bounds
    worst = 0.0
    for _ in range(n):
        q = rng.uniform(lo, hi)
        u = rng.normal(size=scene.dim)
        u /= np.linalg.norm(u)
        q2 = np.clip(q + step * u, lo, hi)
        h = np.linalg.norm(q2 - q)
        if h < 0.5 * step:
            continue
        d1, d2 = scene.clearance_exact(q, check=False), scene.clearance_exact(q2, check=False)
        if d1 > 0 and d2 > 0:
            worst = max(worst, abs(d2 - d1) / h)
    return worst
