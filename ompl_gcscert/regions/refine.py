"""Refining a region library for a changed world: cut the regions new obstacles invade.

A library takes minutes to hours to grow; a box left on a shelf invades a few of its regions.
:func:`refine_library` keeps every region the change leaves alone (array for array) and cuts the
invaded ones with the generator's own separating-planes step (:class:`RegionGrower`), warm-started
from the old polytope and its maximum-volume inscribed ellipsoid instead of the joint-limit box,
with the generator's acceptance test. Only the collisions the change *added* count
(:class:`ChangeChecker`: in collision in the new scene, free in the one the library was built
for), so a region keeps what its growth accepted and loses only the new obstacles. A region the
cut leaves too small is grown again from its seed (``region_meta`` holds it) on the new scene;
interfaces are recomputed only for the pairs of changed regions
(:meth:`RegionLibrary.replace_regions`).

Beyond the IRIS papers: IRIS-NP (Petersen & Tedrake 2023, §III.E) suggests warm-starting from
the old polytope; the screen and the change-only oracle are this package's.

Units: configurations in rad / m; times in seconds.
"""

from __future__ import annotations

import json
import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..geometry.polytope import HPolytope
from .generator import FastChecker, GeneratorParams, RegionGrower, grow_region, test_samples
from .library import RegionLibrary

log = logging.getLogger("ompl_gcscert")

__all__ = ["ChangeChecker", "RegionScreen", "audit_change", "built_for_scene", "library_params", "refine_library", "screen_regions", "screen_samples"]


class ChangeChecker:
    """Batched collision checks that count only the collisions a change of the scene added.

    A configuration is in collision when ``scene``'s oracle says so and ``before``'s does not
    (the old oracle is asked only about the new collisions). Same interface as
    :class:`~ompl_gcscert.regions.generator.FastChecker` (``free``, ``checks``, ``time``), so the
    generator's steps run on it unchanged.
    """

    def __init__(self, scene: Any, before: Any, threads: int = 1) -> None:
        self.scene, self.before = scene, before
        self.new = FastChecker(scene, threads)
        self.old = FastChecker(before, threads)
        self.checks = 0
        self.time = 0.0

    def free(self, Q: np.ndarray) -> np.ndarray:
        """False where a row of ``Q`` (n, dim) collides in the new scene but not in the old one."""
        t0 = time.perf_counter()
        Q = np.atleast_2d(np.asarray(Q, dtype=float))
        free = self.new.free(Q)
        hit = np.flatnonzero(~free)
        if hit.size:
            free[hit[~self.old.free(Q[hit])]] = True  # colliding before the change: not its doing
        self.checks += len(Q)
        self.time += time.perf_counter() - t0
        return free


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
    out = {}
    for i in range(len(library.regions)) if regions is None else regions:
        P = library.regions[i]
        grower = RegionGrower(scene, P.chebyshev()[0], params, np.random.default_rng(children[i]), checker=checker)
        grower.draw(P, params.sampling_chains)  # burn-in: the chains leave the centre
        X = grower.draw(P, n)
        out[int(i)] = RegionScreen(X, ~checker.free(X))
    return out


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
    progress: bool = False,
) -> RegionLibrary:
    """The library refined for ``scene``: invaded regions cut, the rest kept as they are.

    For each region, :func:`screen_regions` draws uniform samples and checks them with
    :class:`ChangeChecker` (new collisions only). A region without a hit is kept unchanged. An
    invaded region is cut by one separating-planes step of the generator
    (:meth:`RegionGrower.separating_planes`), started from the old polytope with its
    maximum-volume inscribed ellipsoid, rounds and acceptance test as in growth; every plane keeps
    the region's seed (or, when the change covers it, the ellipsoid's centre, or the free sample
    nearest to it) strictly inside. When the cut keeps less than ``keep_fraction`` of the screen's
    samples, and ``regrow`` is on and the seed is free, the region is grown again from its seed
    on ``scene`` with the library's generator settings and the random stream the build gave that
    seed (so it equals what a rebuild would grow for it). A region with no free point left is
    dropped. Interfaces are classified again only for pairs of changed regions.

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
        screen's uniform samples), in [0, 1].
    regrow : bool
        Allow regrowing.
    seed : int
        Root of the screen's and the cuts' random streams.
    progress : bool
        Log one line per invaded region.

    Returns
    -------
    RegionLibrary
        For ``scene`` (its geometry hash); ``meta["refined_for"]`` says what was refined, from
        which hash, how many regions were invaded, cut, regrown and dropped, and how long it took;
        ``region_meta[i]["refined"]`` is ``"cut"`` / ``"regrown"`` for changed regions.

    Raises
    ------
    ValueError
        If the dimensions differ, ``keep_fraction`` is outside [0, 1], or the scene the library
        was built for cannot be found.
    """
    t0 = time.perf_counter()
    if int(scene.dim) != library.dim:
        raise ValueError(f"the library has dimension {library.dim}, the scene {scene.name!r} has {scene.dim}")
    if not 0.0 <= float(keep_fraction) <= 1.0:
        raise ValueError(f"keep_fraction must lie in [0, 1], got {keep_fraction!r}")
    before = built_for if built_for is not None else built_for_scene(library, scene)
    if library.meta.get("scene_hash") not in (None, before.geometry_hash):
        raise ValueError(
            f"built_for has geometry hash {before.geometry_hash[:12]}…, the library was built for "
            f"{str(library.meta.get('scene_hash'))[:12]}…"
        )
    params = params or library_params(library)
    t_screen = time.perf_counter()
    screens = screen_regions(library, scene, before, samples=samples, params=params, seed=seed)
    t_screen = time.perf_counter() - t_screen
    invaded = sorted(i for i, s in screens.items() if s.invaded)
    checker = ChangeChecker(scene, before, params.check_threads)
    children = np.random.SeedSequence([int(seed), 2]).spawn(len(library.regions))
    changed: dict[int, HPolytope] = {}
    records: dict[int, dict[str, Any]] = {}
    shrunk, dropped, clean = [], [], []
    t_cut = time.perf_counter()
    for i in invaded:
        rng = np.random.default_rng(children[i])
        P_old, scr = library.regions[i], screens[i]
        cut = _cut_region(library, i, scene, checker, params, rng, scr)
        if cut is None:
            dropped.append(i)
            log.info("refine: region %d has no free point left: dropped", i)
            continue
        P_new, rec = cut
        if P_new is P_old:  # the cut's own samples found nothing: the region stays as it is
            clean.append(i)
            continue
        rec["screen_colliding"] = int(scr.hit.sum())
        if rec["kept_fraction"] < keep_fraction and regrow:
            grown = _regrow(library, i, scene, params)
            if grown is not None:
                P_new, rec = grown.polytope, {**grown.to_meta(), "refined": "regrown", "cut_kept_fraction": rec["kept_fraction"]}
        if rec.get("refined") == "cut":
            shrunk.append(i)
        changed[i], records[i] = P_new, rec
        if progress:
            log.info("refine: region %d %s (kept %.0f %%)", i, rec["refined"], 100 * rec.get("kept_fraction", 1.0))
    t_cut = time.perf_counter() - t_cut
    t_graph = time.perf_counter()
    meta = {
        "scene": scene.name,
        "scene_hash": scene.geometry_hash,
        "scene_source": scene.reference,
        "scene_changes": scene.changes,
    }
    out = library.replace_regions(changed, region_meta=records, meta=meta, shrunk=shrunk) if changed else None
    if out is None:
        out = library.replace_regions({}, meta=meta)
    if dropped:
        out = out.subset([i for i in range(len(out.regions)) if i not in set(dropped)])
        out.meta.pop("subset_of", None)
    t_graph = time.perf_counter() - t_graph
    out.meta["refined_for"] = {
        "scene": scene.name,
        "scene_hash": scene.geometry_hash,
        "from_scene_hash": before.geometry_hash,
        "changes": _changes_since(scene, before),
        "regions": len(library.regions),
        "invaded": len(invaded),
        "uncut": len(clean),
        "cut": len(shrunk),
        "regrown": sum(r.get("refined") == "regrown" for r in records.values()),
        "dropped": dropped,
        "screen_samples": int(screens[0].samples.shape[0]) if screens else 0,
        "keep_fraction": float(keep_fraction),
        "seed": int(seed),
        "screen_time": round(t_screen, 3),
        "cut_time": round(t_cut, 3),
        "graph_time": round(t_graph, 3),
        "time": round(time.perf_counter() - t0, 3),
    }
    log.info(
        "refined %d regions for %s: %d invaded, %d cut, %d regrown, %d dropped in %.1f s",
        len(library.regions), scene.name, len(invaded), len(shrunk),
        out.meta["refined_for"]["regrown"], len(dropped), out.meta["refined_for"]["time"],
    )
    return out


def _cut_region(
    library: RegionLibrary,
    i: int,
    scene: Any,
    checker: ChangeChecker,
    params: GeneratorParams,
    rng: np.random.Generator,
    screen: RegionScreen,
) -> tuple[HPolytope, dict[str, Any]] | None:
    """One separating-planes step of region ``i`` from its old polytope (see refine_library)."""
    from ..geometry.convex import max_volume_inscribed_ellipsoid

    P = library.regions[i]
    try:
        C, c = max_volume_inscribed_ellipsoid(P.A, P.b)
        Cinv = np.linalg.inv(C)
        ATA = Cinv.T @ Cinv
        ATA = 0.5 * (ATA + ATA.T)
    except (ValueError, RuntimeError, np.linalg.LinAlgError):
        c, r = P.chebyshev()
        if c is None or not r > 0:
            return None
        ATA = np.eye(library.dim) / float(r) ** 2
    c = np.asarray(c, dtype=float)
    # the point every plane keeps inside: the seed if the change leaves it free, else the
    # ellipsoid's centre, else the free screen sample nearest to it (in the ellipsoid's metric)
    cands: list[tuple[str, np.ndarray]] = []
    seed = np.asarray(library.region_meta[i].get("seed", []), dtype=float)
    if seed.shape == (library.dim,) and P.contains(seed):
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
    if not ok[[n for n, _ in cands].index("centre")]:
        c = z  # bisection starts from a point the change leaves free
    grower = RegionGrower(scene, z, params, rng, checker=checker)
    checks0 = checker.checks
    P_new, passed, rounds, fraction = grower.separating_planes(0, c, ATA, start=P)
    kept = float(np.mean(P_new.contains(screen.samples))) if len(screen.samples) else 1.0
    return P_new, {
        "refined": "cut",
        "refine_planes": int(P_new.num_rows - P.num_rows),
        "refine_rounds": int(rounds),
        "refine_status": "accepted" if passed else "unfinished",
        "refine_last_fraction": float(fraction),
        "refine_checks": int(checker.checks - checks0),
        "kept_fraction": kept,
        "containment": label,
    }


def _regrow(library: RegionLibrary, i: int, scene: Any, params: GeneratorParams) -> Any:
    """Region ``i`` grown again from its seed on ``scene`` with the build's random stream for it,
    or None without a usable seed."""
    seed = np.asarray(library.region_meta[i].get("seed", []), dtype=float)
    if seed.shape != (library.dim,):
        return None
    root = int(library.meta.get("root_seed", 0))
    rng = np.random.default_rng(np.random.SeedSequence(root).spawn(len(library.regions))[i])
    try:
        return grow_region(scene, seed, params, rng, name=str(library.region_meta[i].get("name", "")))
    except ValueError as exc:  # the seed collides in the changed scene
        log.info("refine: region %d cannot be regrown (%s)", i, exc)
        return None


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
