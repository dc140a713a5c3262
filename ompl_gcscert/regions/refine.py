"""Refining a region library for a changed world: cut the regions new obstacles invade.

A library takes minutes to hours to grow; a box left on a shelf invades a few of its regions.
:func:`refine_library` keeps every region the change leaves alone (array for array) and cuts the
invaded ones with the generator's own separating-planes step (:class:`RegionGrower`), warm-started
from the old polytope and an ellipsoid inscribed in it (the inertia ellipsoid of uniform samples)
instead of the joint-limit box, with the generator's acceptance test; its planes cut only the
coordinates that move the colliding geometries (:func:`subspace_normal`). Only the collisions the change *added* count
(:class:`ChangeChecker`: in collision in the new scene, free in the one the library was built
for), so a region keeps what its growth accepted and loses only the new obstacles. A region the
cut leaves too small is grown again by the generator's next outer iteration inside its old
polytope (keeping its seed, which ``region_meta`` holds); interfaces are recomputed only for the pairs of changed
regions (:meth:`RegionLibrary.replace_regions`).

Beyond the IRIS papers: IRIS-NP (Petersen & Tedrake 2023, §III.E) suggests warm-starting from
the old polytope; the screen and the change-only oracle are this package's.

Units: configurations in rad / m; times in seconds.
"""

from __future__ import annotations

import copy
import json
import logging
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry.polytope import HPolytope
from .generator import (
    FastChecker,
    GeneratorParams,
    Growth,
    RegionGrower,
    StopReason,
    batched_collisions,
    grow_from,
    limit_worker_threads,
    scene_from_token,
    scene_token,
    test_samples,
)
from .library import RegionLibrary

log = logging.getLogger("ompl_gcscert")

__all__ = [
    "ChangeChecker",
    "RegionScreen",
    "audit_change",
    "built_for_scene",
    "delta_geometry",
    "library_params",
    "lineage_partners",
    "reconnect_regions",
    "refine_library",
    "screen_regions",
    "screen_samples",
]


class ChangeChecker:
    """Batched collision checks that count only the collisions a change of the scene added.

    A configuration is in collision when ``scene``'s oracle says so and ``before``'s does not
    (the old oracle is asked only about the new collisions). Same interface as
    :class:`~ompl_gcscert.regions.generator.FastChecker` (``free``, ``checks``, ``time``), so the
    generator's steps run on it unchanged.

    A collision the change added is one on a collision pair of ``scene`` with an object that
    ``before`` lacks (an obstacle or attached object whose table is new): a pair of objects both
    scenes have collides in both, and removing an object frees configurations, never blocks
    them. So the new scene is asked only about those pairs (:func:`delta_geometry`: the robot and
    the added objects, the old obstacles left out; ~3x cheaper on bimanual_shelf than the whole
    scene), then the old scene about the hits. The answers are the full check's.
    """

    def __init__(self, scene: Any, before: Any, threads: int = 1) -> None:
        import pinocchio as pin

        self.scene, self.before = scene, before
        self.threads = int(threads)
        self.old = FastChecker(before, threads)
        self.delta = delta_geometry(scene, before)
        self._pool = None
        if self.delta.ngeoms and len(self.delta.collisionPairs):
            self._pool = pin.BroadPhaseManagerPool_DynamicAABBTreeCollisionManager(
                scene.model, self.delta, self.threads
            )
        self._pin = pin
        self.lo, self.hi = (np.asarray(x, dtype=float) for x in scene.bounds)
        self.checks = 0
        self.time = 0.0
        self._coords: dict[int, np.ndarray] = {}  # geometry -> the coordinates that move it
        self._data = self._gdata = None

    def moving(self, q: np.ndarray) -> np.ndarray | None:
        """Which coordinates of ``q`` move the geometries of the new pairs in collision at
        ``q`` ((dim,) bool: the joints supporting their links); None when no new pair collides.

        A collision on such a pair depends on these coordinates only: the change's obstacle
        in configuration space is a cylinder over the others.
        """
        if self._pool is None:
            return None
        pin, model, delta, data = self._pin, self.scene.model, self.delta, self._data
        if data is None:
            data = self._data = model.createData()
            self._gdata = pin.GeometryData(delta)
            info = {g.name: g for g in self.scene.geometries}
            objs = [info[go.name] for go in delta.geometryObjects]
            self._joints = [int(g.joint) for g in objs]
            self._centres = np.array([g.center for g in objs], dtype=float)
            self._radii = np.array([g.radius + g.pad for g in objs], dtype=float)
            self._pairs = np.array([(cp.first, cp.second) for cp in delta.collisionPairs])
        q = np.clip(np.asarray(q, dtype=float), self.lo, self.hi)
        pin.updateGeometryPlacements(model, data, delta, self._gdata, q)
        # only pairs whose bounding spheres meet can collide
        oMi = data.oMi.tolist()  # indexing the vector makes a new wrapper per joint
        H = np.array([oMi[j].homogeneous for j in self._joints])
        X = np.einsum("gij,gj->gi", H[:, :3, :3], self._centres) + H[:, :3, 3]
        a, b = self._pairs[:, 0], self._pairs[:, 1]
        near = np.linalg.norm(X[a] - X[b], axis=1) <= self._radii[a] + self._radii[b] + 1e-9
        out = np.zeros(len(q), dtype=bool)
        hit = False
        for k in np.flatnonzero(near):
            if pin.computeCollision(delta, self._gdata, int(k)):
                hit = True
                out |= self._geometry_coords(int(a[k])) | self._geometry_coords(int(b[k]))
        return out if hit else None

    def _geometry_coords(self, g: int) -> np.ndarray:
        got = self._coords.get(g)
        if got is None:
            model = self.scene.model
            got = np.zeros(model.nq, dtype=bool)
            for j in model.supports[self.delta.geometryObjects[g].parentJoint]:
                if j:
                    jm = model.joints[j]
                    got[jm.idx_q : jm.idx_q + jm.nq] = True
            self._coords[g] = got
        return got

    def free(self, Q: np.ndarray) -> np.ndarray:
        """False where a row of ``Q`` (n, dim) collides in the new scene but not in the old one."""
        t0 = time.perf_counter()
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        free = np.ones(len(Q), dtype=bool)
        if len(Q) and self._pool is not None:
            # outside the bounds (beyond the batched checker's tolerance): invalid in both scenes
            idx, hit = batched_collisions(self._pin, self.threads, self._pool, Q, self.lo, self.hi)
            hit = idx[hit]
            if hit.size:
                free[hit] = ~self.old.free(Q[hit])  # colliding before too: not the change's
        self.checks += len(Q)
        self.scene.counters.valid_checks += len(Q)
        self.time += time.perf_counter() - t0
        return free


def subspace_normal(checker: ChangeChecker):
    """A plane direction for :class:`RegionGrower` (its ``normal``) that cuts only the
    coordinates the collision depends on (:meth:`ChangeChecker.moving`).

    The new obstacle's set in configuration space is a cylinder ``X × R^o`` over the
    coordinates ``o`` that do not move the colliding geometries; the point of such a set
    nearest to the ellipsoid ``(x − c)ᵀ M (x − c)`` has a tangent plane whose normal is zero on
    ``o``: ``S (q_s − c_s)`` with ``S`` the Schur complement of ``M_oo`` in ``M``. Such a plane
    cuts the moving coordinates only and keeps the others' whole extent (the ellipsoid's
    gradient at ``q``, the generator's direction, tilts into them). None (the generator's own
    direction) when every coordinate moves or none collides.
    """

    def normal(q: np.ndarray, c: np.ndarray, ATA: np.ndarray) -> np.ndarray | None:
        s = checker.moving(q)
        if s is None or s.all() or not s.any():
            return None
        o = ~s
        Mso = ATA[np.ix_(s, o)]
        schur = ATA[np.ix_(s, s)] - Mso @ np.linalg.solve(ATA[np.ix_(o, o)], Mso.T)
        g = np.zeros(len(q))
        g[s] = schur @ (q[s] - c[s])
        return g

    return normal


#: Place the refinement's planes in the colliding geometries' coordinates (subspace_normal).
SUBSPACE_PLANES = True


def delta_geometry(scene: Any, before: Any) -> Any:
    """The collision model of what ``scene`` added to ``before``: a pinocchio ``GeometryModel``
    with the robot's geometries and the objects whose tables ``before`` lacks, and ``scene``'s
    collision pairs that involve one of those objects (none: the change added nothing). When the
    new objects cannot be told apart by name (a table without a name, a name twice), ``scene``'s
    whole model (every pair is checked: slower, the same answers)."""
    import pinocchio as pin

    old = {json.dumps(e, sort_keys=True) for e in before.world_tables}
    new = [e for e in scene.world_tables if json.dumps(e, sort_keys=True) not in old]
    g = scene.geom_model
    kinds = [info.kind for info in scene.geometries]
    names = [go.name for go in g.geometryObjects]
    added_names = {e.get("name") for e in new}
    if any(not isinstance(n, str) or names.count(n) != 1 for n in added_names) or len(
        added_names
    ) != len(new):
        return g
    added = {i for i, n in enumerate(names) if kinds[i] != "robot" and n in added_names}
    out = pin.GeometryModel()
    if not added:
        return out
    pairs = [(cp.first, cp.second) for cp in g.collisionPairs if added & {cp.first, cp.second}]
    # the robot and what it carries, the new objects, and the old obstacles a new attached
    # object can hit
    keep = {i for i in range(len(names)) if kinds[i] != "obstacle"} | added | {
        i for pair in pairs for i in pair
    }
    index = {i: out.addGeometryObject(g.geometryObjects[i]) for i in sorted(keep)}
    for a, b in pairs:
        out.addCollisionPair(pin.CollisionPair(index[a], index[b]))
    return out


@dataclass(frozen=True)
class RegionScreen:
    """What the screen of one region found: uniform samples and which of them the change hit.

    ``samples`` are uniform in the region (rad / m); ``hit`` flags those in collision in the new
    scene and free in the old one.
    """

    samples: np.ndarray
    hit: np.ndarray

    @property
    def invaded(self) -> bool:
        """Whether any sample collides because of the change."""
        return bool(self.hit.any())


def screen_samples(params: GeneratorParams) -> int:
    """Samples per region of the screen: the generator's first test, N₁ = ⌈2 ln(1/δ₁)/(τ²ε)⌉."""
    return max(test_samples(params.epsilon, params.test_delta(0, 1), params.tau), 1)


def screen_regions(
    library: RegionLibrary,
    scene: Any,
    before: Any,
    *,
    samples: int | None = None,
    params: GeneratorParams | None = None,
    seed: int = 0,
    regions: Sequence[int] | None = None,
) -> dict[int, RegionScreen]:
    """Which regions a change of the scene invades: uniform samples per region, checked.

    Parameters
    ----------
    library : RegionLibrary
        Regions grown for ``before``.
    scene, before : Scene
        The changed scene and the one the library was built for.
    samples : int, optional
        Uniform samples per region (the generator's hit-and-run chains, after one burn-in
        draw); default
        :func:`screen_samples` of ``params`` (3191 at the generator's defaults).
    params : GeneratorParams, optional
        Whose test decides the default sample count.
    seed : int
        Region ``i`` samples from child ``i`` of ``SeedSequence([seed, 1])``.
    regions : sequence of int, optional
        Screen only these (default: all).

    Returns
    -------
    dict
        Region index → :class:`RegionScreen`.
    """
    params = params or GeneratorParams()
    n = screen_samples(params) if samples is None else int(samples)
    checker = ChangeChecker(scene, before, params.check_threads)
    children = np.random.SeedSequence([int(seed), 1]).spawn(len(library.regions))
    return {
        int(i): _screen_one(
            library.regions[i], scene, checker, params, np.random.default_rng(children[i]), n
        )
        for i in (range(len(library.regions)) if regions is None else regions)
    }


def _screen_one(
    P: HPolytope,
    scene: Any,
    checker: ChangeChecker,
    params: GeneratorParams,
    rng: np.random.Generator,
    n: int,
) -> RegionScreen:
    grower = RegionGrower(scene, P.chebyshev()[0], params, rng, checker=checker)
    grower.draw(P, params.sampling_chains)  # burn-in: the chains leave the centre
    X = grower.draw(P, n)
    return RegionScreen(X, ~checker.free(X))


def built_for_scene(library: RegionLibrary, scene: Any) -> Any:
    """The scene ``library`` was built for: ``scene`` itself or one it was changed from, else the
    scene its header names (its ``scene_source`` with its ``scene_changes``), when that one has
    the recorded geometry hash. ``ValueError`` otherwise."""
    want = library.meta.get("scene_hash")
    if want is None:
        raise ValueError("the library records no geometry hash: pass the scene it was built for")
    found = scene.ancestor(want)
    if found is not None:
        return found
    source = library.meta.get("scene_source")
    if source:
        from ..scene import load_scene

        try:
            cand = load_scene(source).apply_changes(library.meta.get("scene_changes") or [])
        except (OSError, ValueError):
            cand = None
        if cand is not None and cand.geometry_hash == want:
            return cand
    raise ValueError(
        f"the library was built for scene {library.meta.get('scene')!r} with geometry hash "
        f"{str(want)[:12]}…, which is neither scene {scene.name!r} nor one it was changed from; "
        "pass built_for=<that scene>"
    )


def refine_library(
    library: RegionLibrary,
    scene: Any,
    params: GeneratorParams | None = None,
    *,
    built_for: Any = None,
    samples: int | None = None,
    keep_fraction: float = 0.5,
    regrow: bool = True,
    seed: int = 0,
    fill: bool = True,
    jobs: int | None = 1,
    progress: bool = False,
) -> RegionLibrary:
    """The library refined for ``scene``: invaded regions cut, the rest kept as they are.

    For each region, :func:`screen_regions` draws uniform samples and checks them with
    :class:`ChangeChecker` (new collisions only). A region without a hit is kept unchanged. An
    invaded region is cut by one separating-planes step of the generator
    (:func:`~ompl_gcscert.regions.generator.grow_from` with one outer iteration), started from the
    old polytope with the inertia ellipsoid of the screen's samples (:func:`inertia_ellipsoid`),
    rounds and acceptance test as in growth, the planes in the coordinates the collision depends
    on (:func:`subspace_normal`); every plane keeps the region's seed (or, when the change covers it, the ellipsoid's
    centre, or the free sample nearest to it) strictly inside. When the cut keeps less than
    ``keep_fraction`` of the screen's samples, ``regrow`` is on and the seed is free, the region
    is grown again by the generator's next outer iteration inside the old polytope, the cut as
    its first (the cut's ellipsoid, then separating planes from the old polytope at the test of
    iteration 1; from its seed in two iterations when the cut did not pass its test or that
    ellipsoid's centre collides), on the same change-only oracle, and kept when it holds more of the old volume than the cut. Either
    way the result is the old polytope with planes added. A region with no free point left is
    dropped.

    The change-only oracle asks the new scene only about the collision pairs of the objects the
    change added (:func:`delta_geometry`), and the old scene only about those hits: the answers
    of two whole-scene checks at a fraction of the cost.

    Interfaces are classified again only for pairs of changed regions
    (:meth:`RegionLibrary.replace_regions`): a cut or regrown region keeps its old bounding box
    and meets only its old partners; a filling region is its old region plus rows, so it meets
    only that region, its old partners and what was added within them, and takes its box; an
    old overlap whose Chebyshev ball survives the new rows is kept without a solve, and the
    other pairs that had an interface solve their Chebyshev LP by constraint generation from
    the old centre (:func:`~ompl_gcscert.regions.interfaces.chebyshev_rows`).

    Cuts can leave a named configuration outside every region, or break the only link between
    two parts of the graph. With ``regrow`` and ``fill`` on, :func:`reconnect_regions` then
    adds regions (grown inside an old region as a fill is, from the named configuration or the
    centre of the lost interface, when that point is free in ``scene``), so the refined graph
    joins what the old one joined wherever the new obstacles leave room.

    Parameters
    ----------
    library : RegionLibrary
        A library built for ``built_for``.
    scene : Scene
        The changed scene (e.g. ``built_for.with_obstacles(...)``).
    params : GeneratorParams, optional
        The generator's settings; default the ones the library's header records (else defaults).
    built_for : Scene, optional
        The scene the library was built for; default :func:`built_for_scene`.
    samples : int, optional
        Screen samples per region (default: the generator's first test, :func:`screen_samples`).
    keep_fraction : float
        Regrow a cut region that keeps less than this share of its old volume (estimated by the
        screen's uniform samples), in [0, 1]; 0 never regrows.
    regrow : bool
        Allow regrowing (and filling).
    fill : bool
        When a region keeps less than ``keep_fraction`` even so, add a region for what it lost:
        grown inside the old polytope (as a regrowth) from the free screen sample outside the
        kept part that lies deepest in the old one; kept when it holds at least
        ``FILL_MIN_SHARE`` of the old region's samples. Added regions are appended, with
        ``region_meta`` ``{"refined": "added", "from_region": i, "seed": ...}``. Also turns
        the reconnection on (:func:`reconnect_regions`; its regions have ``"reconnects"``).
    seed : int
        Root of the screen's and the cuts' random streams (region ``i`` uses child ``i`` of
        each, so the result does not depend on ``jobs``).
    jobs : int, optional
        Worker processes (spawned; the scenes go to them as their recipes); 1: this process;
        None: one per core.
    progress : bool
        Log one line per invaded region.

    Returns
    -------
    RegionLibrary
        For ``scene`` (its geometry hash); ``meta["refined_for"]`` says what was refined, from
        which hash, how many regions were invaded, cut, regrown, added (of them
        ``reconnected``) and dropped, and how long it took (``screen_time``, ``cut_time``,
        ``graph_time``, ``reconnect_time``, ``time``); ``region_meta[i]["refined"]`` is ``"cut"`` / ``"regrown"`` / ``"added"``.
        Its :attr:`~RegionLibrary.before_refinement` is ``library`` (saved with it): the
        certified planner plans on it, certified against ``scene``, when the refined graph
        refuses a query (``PlannerParams.refined_fallback``).

    Raises
    ------
    ValueError
        If the dimensions differ, ``keep_fraction`` is outside [0, 1], or the scene the library
        was built for cannot be found.
    """
    t0 = time.perf_counter()
    if int(scene.dim) != library.dim:
        raise ValueError(
            f"the library has dimension {library.dim}, the scene {scene.name!r} has {scene.dim}"
        )
    if not 0.0 <= float(keep_fraction) <= 1.0:
        raise ValueError(f"keep_fraction must lie in [0, 1], got {keep_fraction!r}")
    before = built_for if built_for is not None else built_for_scene(library, scene)
    if library.meta.get("scene_hash") not in (None, before.geometry_hash):
        raise ValueError(
            f"built_for has geometry hash {before.geometry_hash[:12]}…, the library was built for "
            f"{str(library.meta.get('scene_hash'))[:12]}…"
        )
    params = params or library_params(library)
    n = screen_samples(params) if samples is None else int(samples)
    screen_ss = np.random.SeedSequence([int(seed), 1]).spawn(len(library.regions))
    cut_ss = np.random.SeedSequence([int(seed), 2]).spawn(len(library.regions))
    keep = float(keep_fraction) if regrow else 0.0
    tasks = [
        (
            scene,
            before,
            i,
            P,
            library.region_meta[i].get("seed"),
            params,
            n,
            screen_ss[i],
            cut_ss[i],
            keep,
            fill,
        )
        for i, P in enumerate(library.regions)
    ]
    results = _run_tasks(tasks, scene, before, jobs)
    invaded = [r["i"] for r in results if r["outcome"] != "untouched"]
    changed: dict[int, HPolytope] = {}
    records: dict[int, dict[str, Any]] = {}
    dropped = [r["i"] for r in results if r["outcome"] == "dropped"]
    clean = [r["i"] for r in results if r["outcome"] == "clean"]
    for r in results:
        if r["outcome"] == "changed":
            changed[r["i"]], records[r["i"]] = r["polytope"], r["record"]
            if progress:
                log.info(
                    "refine: region %d %s (kept %.0f %%)",
                    r["i"],
                    r["record"]["refined"],
                    100 * r["record"]["kept_fraction"],
                )
    for i in dropped:
        log.info("refine: region %d has no free point left: dropped", i)
    fills = [r["fill"] for r in results if r.get("fill") is not None]
    t_screen = sum(r["screen_time"] for r in results)
    t_cut = sum(r["cut_time"] for r in results)
    t_graph = time.perf_counter()
    meta = {
        "scene": scene.name,
        "scene_hash": scene.geometry_hash,
        "scene_source": scene.reference,
        "scene_changes": scene.changes,
    }
    out = library.replace_regions(
        changed,
        region_meta=records,
        meta=meta,
        shrunk=list(changed),
        added=[F for F, _ in fills],
        added_meta=[m for _, m in fills],
        added_within=[m["from_region"] for _, m in fills],  # a fill is its old region plus rows
        executor=None if _workers(jobs, len(library.regions)) == 1 else "auto",
    )
    t_graph = time.perf_counter() - t_graph
    t_rec = time.perf_counter()
    repairs: list[tuple[HPolytope, dict[str, Any]]] = []
    if regrow and fill:
        repairs = reconnect_regions(library, out, scene, before, params, seed, dropped)
        if repairs:
            out = out.replace_regions(
                {},
                added=[F for F, _ in repairs],
                added_meta=[m for _, m in repairs],
                added_partners=[
                    lineage_partners(library, out, int(m["from_region"])) for _, m in repairs
                ],
                # grown inside an old region: in its box
                added_boxes=[
                    tuple(x[int(m["from_region"])] for x in library.region_boxes())
                    for _, m in repairs
                ],
                executor=None if _workers(jobs, len(library.regions)) == 1 else "auto",
            )
    t_rec = time.perf_counter() - t_rec
    if dropped:
        out = out.subset([i for i in range(len(out.regions)) if i not in set(dropped)])
        out.meta.pop("subset_of", None)
    out.meta["refined_for"] = {
        "scene": scene.name,
        "scene_hash": scene.geometry_hash,
        "from_scene_hash": before.geometry_hash,
        "changes": _changes_since(scene, before),
        "regions": len(library.regions),
        "invaded": len(invaded),
        "uncut": len(clean),
        "cut": sum(r["refined"] == "cut" for r in records.values()),
        "regrown": sum(r["refined"] == "regrown" for r in records.values()),
        "added": len(fills) + len(repairs),
        "reconnected": len(repairs),
        "dropped": dropped,
        "screen_samples": n,
        "keep_fraction": float(keep_fraction),
        "seed": int(seed),
        "screen_time": round(t_screen, 3),  # summed over regions (over workers with jobs > 1)
        "cut_time": round(t_cut, 3),
        "jobs": _workers(jobs, len(library.regions)),
        "graph_time": round(t_graph, 3),
        "reconnect_time": round(t_rec, 3),
        "time": round(time.perf_counter() - t0, 3),
    }
    # kept for the certified planner's fallback: the library itself, not a chain of them
    before_lib = copy.copy(library)
    before_lib.meta = {k: v for k, v in library.meta.items() if k != "used_with"}
    before_lib.before_refinement = None
    out.before_refinement = before_lib
    log.info(
        "refined %d regions for %s: %d invaded, %d cut, %d regrown, %d dropped in %.1f s",
        len(library.regions),
        scene.name,
        len(invaded),
        out.meta["refined_for"]["cut"],
        out.meta["refined_for"]["regrown"],
        len(dropped),
        out.meta["refined_for"]["time"],
    )
    return out


def _refine_region(task: tuple) -> dict[str, Any]:
    """One region's screen and, when the change invades it, its cut (an executor task)."""
    scene, before, i, P, seed, params, n, screen_ss, cut_ss, keep, fill = task
    if isinstance(scene, tuple):  # in a worker process: the scenes come as their recipes
        limit_worker_threads()
        scene, before = scene_from_token(scene), scene_from_token(before)
    checker = _checker(scene, before, params.check_threads)
    t0 = time.perf_counter()
    screen = _screen_one(P, scene, checker, params, np.random.default_rng(screen_ss), n)
    out: dict[str, Any] = {
        "i": i,
        "outcome": "untouched",
        "screen_time": time.perf_counter() - t0,
        "cut_time": 0.0,
    }
    if not screen.invaded:
        return out
    t1 = time.perf_counter()
    rng = np.random.default_rng(cut_ss)
    cut = _cut_region(P, seed, scene, checker, params, rng, screen, keep)
    if cut is None:
        out["outcome"] = "dropped"
    elif cut[0] is P:  # the cut's own samples found nothing: the region stays as it is
        out["outcome"] = "clean"
    else:
        P_new, C, rec = cut
        out.update(
            outcome="changed",
            polytope=P_new,
            record={**rec, "screen_colliding": int(screen.hit.sum())},
        )
        if fill and rec["kept_fraction"] < keep:
            out["fill"] = _fill(P, P_new, C, i, scene, checker, params, rng, screen)
    out["cut_time"] = time.perf_counter() - t1
    return out


#: A filling region is kept when it holds at least this share of the old region's samples.
FILL_MIN_SHARE = 0.05


def _fill(
    P: HPolytope,
    P_new: HPolytope,
    C: np.ndarray,
    i: int,
    scene: Any,
    checker: ChangeChecker,
    params: GeneratorParams,
    rng: np.random.Generator,
    screen: RegionScreen,
) -> tuple[HPolytope, dict[str, Any]] | None:
    """A region for what the cut of ``P`` lost: grown inside ``P`` (as a regrowth) from the free
    screen sample outside ``P_new`` deepest in ``P``; None when too little is lost or found."""
    X = screen.samples[~screen.hit & ~P_new.contains(screen.samples)]
    if len(X) < FILL_MIN_SHARE * len(screen.samples):
        return None
    z = X[int(np.argmax(np.min(P.b - X @ P.A.T, axis=1)))]
    fit = float(np.min((P.b - P.A @ z) / np.linalg.norm(P.A @ C, axis=1)))
    checks0 = checker.checks
    grower = _grower(scene, z, params, rng, checker, _known(P, screen))
    got = grow_from(
        grower,
        z.copy(),
        _metric(max(fit, 1e-3) * C),
        start=P,
        iterations=FILL_ITERATIONS,
        ellipsoid=_sampled_ellipsoid(screen.samples, grower),
    )
    share = float(np.mean(got.polytope.contains(screen.samples)))
    if share < FILL_MIN_SHARE:
        return None
    return got.polytope, {
        "seed": [float(x) for x in z],
        "name": f"fill of region {i}",
        "refined": "added",
        "from_region": int(i),
        **_growth_meta(got, P, checker.checks - checks0, share),
    }


#: Old interfaces whose blocked centre :func:`reconnect_regions` replaces by a free sample of
#: the old interface (at most), and the samples drawn in each.
RECONNECT_SAMPLED = 100
RECONNECT_SAMPLES = 16


def reconnect_regions(
    library: RegionLibrary,
    out: RegionLibrary,
    scene: Any,
    before: Any,
    params: GeneratorParams,
    seed: int,
    dropped: Sequence[int],
) -> list[tuple[HPolytope, dict[str, Any]]]:
    """Regions that give back what the cuts took from the graph: grown (as a fill, inside the
    old polytope) from a named configuration that is free in ``scene`` and lay in an old region
    but lies in no refined one, and from the centre of an old interface that joined two
    components ``out`` splits, when that centre is free in ``scene``, else from the first free
    one of ``RECONNECT_SAMPLES`` uniform samples of the old interface (the largest lost
    interface first, one per pair of components, samples for at most ``RECONNECT_SAMPLED``
    interfaces). Each is kept when it contains its seed."""
    gone = {int(i) for i in dropped}
    rng_ss = np.random.SeedSequence([int(seed), 4])
    checker = _checker(scene, before, params.check_threads)
    got: list[tuple[HPolytope, dict[str, Any]]] = []

    def grow(z: np.ndarray, w: int, r: float, why: str, name: str) -> HPolytope | None:
        P = library.regions[w]
        if not (P.contains(z) and scene.is_valid(z) and scene.clearance(z) > 0):
            return None
        rng = np.random.default_rng(rng_ss.spawn(1)[0])
        fit = max(min(float(r), float(np.min(P.b - P.A @ z))), 1e-3)
        checks0 = checker.checks
        grower = _grower(scene, z, params, rng, checker)
        grown = grow_from(
            grower,
            z.copy(),
            np.eye(len(z)) / fit**2,
            start=P,
            iterations=REGROW_ITERATIONS,
            ellipsoid=_sampled_ellipsoid(np.zeros((0, len(z))), grower),  # from its chains
        )
        if not grown.polytope.contains(z):
            return None
        got.append(
            (
                grown.polytope,
                {
                    "seed": [float(x) for x in z],
                    "name": name,
                    "refined": "added",
                    "from_region": int(w),
                    "reconnects": why,
                    **{
                        k: v
                        for k, v in _growth_meta(grown, P, checker.checks - checks0, 0.0).items()
                        if k != "kept_fraction"
                    },
                },
            )
        )
        return grown.polytope

    # named configurations the refinement left outside every region
    for name, q in sorted(scene.named_configurations.items()):
        q = np.asarray(q, dtype=float)
        old_in = [int(i) for i in library.regions_containing(q) if int(i) not in gone]
        new_in = [int(i) for i in out.regions_containing(q) if int(i) not in gone]
        if old_in and not new_in:
            grow(q, old_in[0], 0.05, "named", f"refill of {name}")
    # components the old graph joined and the refined one splits
    comp = out.components
    parent = {int(c): int(c) for c in comp}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    old_comp = library.components
    lost = [
        F
        for F in library.interfaces
        if F.u not in gone
        and F.v not in gone
        and old_comp[F.u] == old_comp[F.v]
        and comp[F.u] != comp[F.v]
    ]
    sampled = 0
    for F in sorted(lost, key=lambda F: -float(F.radius)):
        a, b = find(int(comp[F.u])), find(int(comp[F.v]))
        if a == b:
            continue
        z = np.asarray(F.center, dtype=float)
        if not scene.is_valid(z) and sampled < RECONNECT_SAMPLED:
            # the centre is blocked now: a free point elsewhere in the old interface
            sampled += 1
            rng = np.random.default_rng(rng_ss.spawn(1)[0])
            try:
                Z = F.polytope.sample("area", RECONNECT_SAMPLES, rng)
            except (ValueError, RuntimeError):
                Z = np.zeros((0, len(z)))
            ok = np.flatnonzero(scene.is_valid_batch(Z, check=False)) if len(Z) else []
            if len(ok):
                z = Z[ok[0]]
        # grow inside the region that lost the centre (a refined one)
        w = next(
            (x for x in (F.u, F.v) if not out.regions[x].contains(z)),
            F.u,
        )
        if grow(z, int(w), float(F.radius), "interface", f"bridge of {F.u}-{F.v}") is not None:
            parent[a] = b
    if got:
        log.info("refine: %d regions added to reconnect the graph", len(got))
    return got


def lineage_partners(library: RegionLibrary, out: RegionLibrary, w: int) -> list[int]:
    """The regions of ``out`` (a refinement of ``library``: region ``j`` lies in ``library``'s
    region ``j``, an added one in its ``from_region``) that can meet a region grown inside
    ``library``'s region ``w``: those lying in ``w`` or in a region that met ``w`` (an interface,
    a contact, or a pair whose classification failed). Two sets lying in old regions that did
    not meet do not meet either."""
    near = {int(w)}
    for F in [*library.interfaces, *library.contacts]:
        if w in (F.u, F.v):
            near.add(F.v if F.u == w else F.u)
    for u, v in library.meta.get("pairs_unclassified", []):
        if w in (u, v):
            near.add(v if u == w else u)
    n_old = len(library.regions)

    def within(j: int) -> int | None:
        got = j if j < n_old else out.region_meta[j].get("from_region")
        return None if got is None else int(got)

    # a region without a record of where it lies could meet anything
    return [j for j in range(len(out.regions)) if within(j) is None or within(j) in near]


#: Outer iterations of a regrowth inside the old polytope (cut, ellipsoid step, cut).
REGROW_ITERATIONS = 2

#: Outer iterations of a fill (as a regrowth).
FILL_ITERATIONS = 2


#: Clarabel tolerance of the refinement's ellipsoid programs: their ellipsoids only place planes
#: (and are checked where it matters: a new centre must be free), so 1e-4 (relative log-volume
#: ~4e-5 from the 1e-8 optimum on bimanual_shelf) instead of the default 1e-8, ~40 % faster.
ELLIPSOID_TOL = 1e-4


def _ellipsoid(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The maximum-volume inscribed ellipsoid ``(C, c)`` of ``{A x <= b}`` at ``ELLIPSOID_TOL``."""
    from ..geometry.clarabel import clarabel_settings
    from ..geometry.convex import max_volume_inscribed_ellipsoid

    return max_volume_inscribed_ellipsoid(A, b, settings=clarabel_settings(ELLIPSOID_TOL))


#: Start a cut from the inertia ellipsoid of the screen's samples instead of the maximum-volume
#: inscribed one (one ellipsoid program less per invaded region).
INERTIA_START = True


def inertia_ellipsoid(P: HPolytope, X: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """An ellipsoid ``(C, c)`` inscribed in ``P`` with the shape of the samples ``X`` (uniform in
    ``P``, (n, dim)): centre their mean, shape their covariance's square root, scaled to touch
    the nearest row. It has the orientation and proportions the maximum-volume inscribed
    ellipsoid approximates, from a covariance instead of a conic program (for a uniform
    distribution on an ellipsoid the two coincide). None for fewer than ``4 dim`` samples or a
    degenerate covariance."""
    n, d = X.shape
    if n < 4 * d:
        return None
    c = X.mean(axis=0)
    w, V = np.linalg.eigh(np.cov(X, rowvar=False))
    if not (w.min() > 1e-12 * max(w.max(), 1e-300)) or not P.contains(c):
        return None
    S = (V * np.sqrt(w)) @ V.T
    scale = float(np.min((P.b - P.A @ c) / np.linalg.norm(P.A @ S, axis=1)))
    if not scale > 0:
        return None
    return scale * S, c


#: Samples per dimension a polytope must hold for :func:`_sampled_ellipsoid` to use their
#: inertia ellipsoid instead of an ellipsoid program.
SAMPLED_ELLIPSOID_MIN = 10

#: Top up too few samples with fresh hit-and-run samples in the polytope (its grower's chains)
#: instead of solving the ellipsoid program (~0.13 s in 14-D against ~10 ms of sampling).
SAMPLED_ELLIPSOID_DRAW = True


def _sampled_ellipsoid(X: np.ndarray, grower: RegionGrower | None = None):
    """An ``ellipsoid(A, b)`` for :func:`grow_from`: the inertia ellipsoid of the samples ``X``
    (uniform in a polytope containing ``{A x <= b}``, so uniform in it too) that lie in it when
    they are at least ``SAMPLED_ELLIPSOID_MIN`` per dimension; else, with ``grower`` (and
    ``SAMPLED_ELLIPSOID_DRAW``), of those and ``2 SAMPLED_ELLIPSOID_MIN`` per dimension drawn in
    it by the grower's hit-and-run chains (uniform there too); else the ellipsoid program."""

    def ellipsoid(A: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        Q = HPolytope(A, b)
        inside = X[Q.contains(X)] if len(X) else X
        need = SAMPLED_ELLIPSOID_MIN * Q.dim
        if len(inside) < need and grower is not None and SAMPLED_ELLIPSOID_DRAW:
            inside = np.vstack([inside.reshape(-1, Q.dim), grower.draw(Q, 2 * need)])
        got = None
        if len(inside) >= need:
            got = inertia_ellipsoid(Q, inside)
        return got if got is not None else _ellipsoid(A, b)

    return ellipsoid


def _metric(C: np.ndarray) -> np.ndarray:
    """``AᵀA`` of the ellipsoid ``{C u + c : |u| <= 1}`` (the generator's metric)."""
    Cinv = np.linalg.inv(C)
    ATA = Cinv.T @ Cinv
    return 0.5 * (ATA + ATA.T)


_CHECKERS: dict[tuple[str, str], ChangeChecker] = {}


def _checker(scene: Any, before: Any, threads: int) -> ChangeChecker:
    """One change checker per (scene, before) and process (pinocchio pools are not shared)."""
    key = (scene.geometry_hash, before.geometry_hash)
    hit = _CHECKERS.get(key)
    if hit is None or hit.scene is not scene or hit.before is not before:
        hit = _CHECKERS[key] = ChangeChecker(scene, before, threads)
    return hit


#: Let the first round of a separating-planes step from an invaded region's old polytope take
#: the screen's samples of it and their answers (uniform there, the same sampler and oracle)
#: instead of drawing and checking as many again.
REUSE_SCREEN = True


def _grower(
    scene: Any,
    z: np.ndarray,
    params: GeneratorParams,
    rng: np.random.Generator,
    checker: ChangeChecker,
    known: tuple[HPolytope, np.ndarray, np.ndarray] | None = None,
) -> RegionGrower:
    """The refinement's separating-planes step from ``z``: the change-only oracle ``checker``,
    planes in the colliding coordinates (:func:`subspace_normal`, with ``SUBSPACE_PLANES``);
    ``known``: ``(P, samples, free)``, the screen of the start polytope ``P`` (with
    ``REUSE_SCREEN``: :attr:`RegionGrower.known`)."""
    normal = subspace_normal(checker) if SUBSPACE_PLANES else None
    grower = RegionGrower(scene, z, params, rng, checker=checker, normal=normal)
    if REUSE_SCREEN:
        grower.known = known
    return grower


def _known(P: HPolytope, screen: RegionScreen) -> tuple[HPolytope, np.ndarray, np.ndarray]:
    """The screen of ``P`` as :attr:`RegionGrower.known`: its samples and which are free."""
    return P, screen.samples, ~screen.hit


def _workers(jobs: int | None, n: int) -> int:
    return max(1, min(n, int(jobs) if jobs else (os.cpu_count() or 1)))


def _run_tasks(
    tasks: list[tuple], scene: Any, before: Any, jobs: int | None
) -> list[dict[str, Any]]:
    """The tasks in this process (one worker) or over spawned processes, in task order."""
    workers = _workers(jobs, len(tasks))
    if workers == 1:
        return [_refine_region(t) for t in tasks]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    tokens = (scene_token(scene), scene_token(before))
    remote = [(*tokens, *t[2:]) for t in tasks]
    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn")) as pool:
        return list(
            pool.map(_refine_region, remote, chunksize=max(1, len(remote) // (4 * workers)))
        )


def _cut_region(
    P: HPolytope,
    seed: Any,
    scene: Any,
    checker: ChangeChecker,
    params: GeneratorParams,
    rng: np.random.Generator,
    screen: RegionScreen,
    keep_fraction: float,
) -> tuple[HPolytope, np.ndarray, dict[str, Any]] | None:
    """``P`` cut from itself, or regrown in it from its ``seed`` (see refine_library), with the
    shape ``C`` of the ellipsoid inscribed in P the cut starts from; None when no point of P is free of the
    change."""
    dim = P.dim
    try:
        got = inertia_ellipsoid(P, screen.samples) if INERTIA_START else None
        C, c = got if got is not None else _ellipsoid(P.A, P.b)
        ATA = _metric(C)
    except (ValueError, RuntimeError, np.linalg.LinAlgError):
        c, r = P.chebyshev()
        if c is None or not r > 0:
            return None
        C = float(r) * np.eye(dim)
        ATA = np.eye(dim) / float(r) ** 2
    c = np.asarray(c, dtype=float)
    # the point every plane keeps inside: the seed if the change leaves it free, else the
    # ellipsoid's centre, else the free screen sample nearest to it (in the ellipsoid's metric)
    cands: list[tuple[str, np.ndarray]] = []
    seed = np.asarray(seed if seed is not None else [], dtype=float)
    if seed.shape == (dim,) and P.contains(seed):
        cands.append(("seed", seed))
    cands.append(("centre", c))
    free_X = screen.samples[~screen.hit]
    if len(free_X):
        D = free_X - c
        cands.append(("sample", free_X[int(np.argmin(np.einsum("ij,jk,ik->i", D, ATA, D)))]))
    ok = checker.free(np.array([q for _, q in cands]))
    if not ok.any():
        return None
    label, z = cands[int(np.argmax(ok))]
    t = np.linspace(0.0, 1.0, 33)[:, None]
    if not checker.free(c + t * (z - c)).all():
        # the change lies between the centre and the point kept inside (or covers the centre):
        # the planes are placed from that point, in the ellipsoid's metric
        c = z

    def kept(Q: HPolytope) -> float:
        return float(np.mean(Q.contains(screen.samples))) if len(screen.samples) else 1.0

    checks0 = checker.checks
    grower = _grower(scene, z, params, rng, checker, _known(P, screen))
    got = grow_from(grower, c, ATA, start=P, iterations=1)
    how, share = "cut", kept(got.polytope)
    if share < keep_fraction and label == "seed" and got.polytope is not P:
        # too little kept: the generator's next outer iteration, with the cut as its first one
        # (the cut's maximum-volume inscribed ellipsoid, then separating planes from the old
        # polytope again, every plane keeping the seed inside); when the cut did not pass its
        # test or that ellipsoid's centre collides, grown again from the seed (two iterations)
        again = None
        if REGROW_AFTER_CUT and got.tests[-1]:
            again = _regrow_after_cut(
                P, got, z, scene, checker, params, rng, screen, grower
            )
        if again is None:
            again = _regrow_from_seed(P, C, got, z, scene, checker, params, rng, screen)
        if again is not None and kept(again.polytope) > share:
            got, how, share = again, "regrown", kept(again.polytope)
    return (
        got.polytope,
        C,
        {
            "refined": how,
            **_growth_meta(got, P, checker.checks - checks0, share),
            "containment": label,
        },
    )


#: Regrow a cut region by continuing the cut (its ellipsoid, one more pass) instead of growing
#: it again from its seed (two passes).
REGROW_AFTER_CUT = True


def _regrow_from_seed(P, C, cut, z, scene, checker, params, rng, screen) -> Growth | None:
    """Grow again from the seed ``z`` inside ``P`` (old ellipsoid shape ``C`` shrunk to fit)."""
    fit = float(np.min((P.b - P.A @ z) / np.linalg.norm(P.A @ C, axis=1)))
    return grow_from(
        _grower(scene, z, params, rng, checker, _known(P, screen)),
        z.copy(),
        _metric(max(fit, 1e-3) * C),
        start=P,
        iterations=REGROW_ITERATIONS,
        ellipsoid=_ellipsoid,
    )


def _regrow_after_cut(
    P: HPolytope,
    cut: Growth,
    z: np.ndarray,
    scene: Any,
    checker: ChangeChecker,
    params: GeneratorParams,
    rng: np.random.Generator,
    screen: RegionScreen,
    cut_grower: RegionGrower | None = None,
) -> Growth | None:
    """The generator's second outer iteration after the cut of ``P`` (its first): the cut's
    maximum-volume inscribed ellipsoid, then the separating-planes step from ``P`` again with
    the test of outer iteration 1, every plane keeping ``z`` inside (the ellipsoid from the
    ``screen``'s samples in the cut, topped up by the chains of the cut's ``cut_grower``:
    :func:`_sampled_ellipsoid`). None when the ellipsoid program fails or its centre collides
    (the generator stops there too)."""
    t_e = time.perf_counter()
    try:
        C1, c1 = _sampled_ellipsoid(screen.samples, cut_grower)(cut.polytope.A, cut.polytope.b)
        ATA = _metric(C1)
    except (ValueError, RuntimeError, np.linalg.LinAlgError):
        return None
    ell = time.perf_counter() - t_e
    c1 = np.asarray(c1, dtype=float)
    if not checker.free(c1[None, :])[0]:
        return None
    grower = _grower(scene, z, params, rng, checker, _known(P, screen))
    Q, passed, rounds, fraction = grower.separating_planes(1, c1, ATA, start=P)
    return Growth(
        Q,
        (*cut.tests, bool(passed)),
        cut.rounds + rounds,
        cut.ellipsoid_time + ell,
        StopReason.ITERATIONS,
        float(fraction),
    )


def library_params(library: RegionLibrary) -> GeneratorParams:
    """The generator settings a library's header records (``generator_params``; the defaults for
    a setting it does not record)."""
    raw = library.meta.get("generator_params")
    if not isinstance(raw, dict):
        return GeneratorParams()
    known = set(GeneratorParams.names())
    return GeneratorParams().replace(**{k: v for k, v in raw.items() if k in known})


def _changes_since(scene: Any, before: Any) -> list[dict[str, list]]:
    """The changes that lead from ``before`` to ``scene`` when ``scene`` was made from it, else
    the obstacles of ``scene`` that ``before`` lacks, by their tables."""
    ours = scene.changes
    theirs = before.changes
    if ours[: len(theirs)] == theirs and scene.ancestor(before.geometry_hash) is not None:
        return ours[len(theirs) :]
    old = {json.dumps(e, sort_keys=True) for e in before.world_tables}
    return [{"add": [e for e in scene.world_tables if json.dumps(e, sort_keys=True) not in old]}]


def audit_change(
    library: RegionLibrary,
    scene: Any,
    before: Any,
    regions: Sequence[int],
    *,
    samples: int = 2000,
    seed: int = 0,
) -> tuple[int, int]:
    """Uniform samples in ``regions`` that collide because of the change: ``(colliding, drawn)``.

    The audit's sampler (:meth:`HPolytope.sample`, ``"area"``; independent of the generator's
    chains), ``samples`` per region, checked by :class:`ChangeChecker` (``scene`` against
    ``before``). Measures what a refinement leaves of the new obstacles, or what a stale
    library holds of them.
    """
    checker = ChangeChecker(scene, before)
    rng = np.random.default_rng([int(seed), 3])
    hit = drawn = 0
    for i in regions:
        X = library.regions[int(i)].sample("area", int(samples), rng)
        hit += int(np.count_nonzero(~checker.free(X)))
        drawn += len(X)
    return hit, drawn


def _growth_meta(got, start: HPolytope, checks: int, share: float) -> dict:
    """The region_meta entries of a cut or regrown region (``got``: a generator ``Growth``)."""
    return {
        "refine_planes": int(got.polytope.num_rows - start.num_rows),
        "refine_rounds": int(got.rounds),
        "refine_status": "accepted" if got.tests[-1] else "unfinished",
        "refine_last_fraction": float(got.last_fraction),
        "refine_checks": int(checks),
        "kept_fraction": share,
    }
