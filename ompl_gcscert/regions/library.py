"""Region libraries: convex regions of a scene's C-space, their interface graph, files and audit.

A :class:`RegionLibrary` holds H-polytopes ``{q : A q <= b}`` (rad / m), per-region metadata
(seed, generator status), the scene's name and geometry hash, and the interface graph: every pair
of regions whose intersection is a volume overlap (dimension d) or a shared face (d − 1). Contacts
of lower dimension are rejected (the paper's traversability rule, Eq. 3): a path through an edge
or a corner claims a passage with zero clearance in the world.
"""

from __future__ import annotations

import copy
import hashlib
import json
import logging
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..geometry.polytope import HPolytope, stack_polytopes
from .interfaces import BOX_SLACK, Contact, Interface, classify_pair, outer_box

log = logging.getLogger("ompl_gcscert")

FORMAT = "ompl_gcscert.region_library"
FORMAT_VERSION = 1
#: Key prefix of the arrays of a refined library's :attr:`RegionLibrary.before_refinement`.
BEFORE = "before_refinement."
#: Job counts above which interface-graph work fans out over local processes by default.
PARALLEL_ABOVE = 200


def _fan_out(fn: Callable, jobs: list, executor: Any, progress: Callable[[int, int], None] | None) -> list:
    """``[fn(j) for j in jobs]``, over ``executor`` ("auto": local processes for many jobs)."""
    own = None
    if executor == "auto":
        executor = None
        if len(jobs) > PARALLEL_ABOVE and (os.cpu_count() or 1) > 1:
            from concurrent.futures import ProcessPoolExecutor

            executor = own = ProcessPoolExecutor(max_workers=os.cpu_count())
    try:
        if executor is None:
            out = []
            for k, job in enumerate(jobs):
                out.append(fn(job))
                if progress is not None and (k % 100 == 0 or k == len(jobs) - 1):
                    progress(k + 1, len(jobs))
            return out
        chunk = max(1, len(jobs) // (8 * (os.cpu_count() or 1)))
        out = list(executor.map(fn, jobs, chunksize=chunk))
        if progress is not None:
            progress(len(jobs), len(jobs))
        return out
    finally:
        if own is not None:
            own.shutdown()


class RegionLibrary:
    """Convex regions of one scene with their interface graph (see module docstring)."""

    #: For a library :func:`~ompl_gcscert.regions.refine.refine_library` made: the library it
    #: refined (built for the scene before the change), kept beside it (and saved with it) so
    #: the certified planner can fall back on it when the refined graph refuses a query; None
    #: otherwise.
    before_refinement: RegionLibrary | None = None

    def __init__(
        self,
        regions: Sequence[HPolytope],
        *,
        meta: dict[str, Any] | None = None,
        region_meta: Sequence[dict[str, Any]] | None = None,
        interfaces: Sequence[Interface] | None = None,
        contacts: Sequence[Contact] | None = None,
        boxes: tuple[np.ndarray, np.ndarray] | None = None,
        executor: Any = "auto",
        progress: Callable[[int, int], None] | None = None,
    ) -> None:
        regions = list(regions)
        if not regions:
            raise ValueError("a region library needs at least one region")
        d = regions[0].dim
        for i, P in enumerate(regions):
            if not isinstance(P, HPolytope):
                raise TypeError(f"region {i} is a {type(P).__name__}, not an HPolytope")
            if P.dim != d:
                raise ValueError(f"region {i} has dimension {P.dim}, region 0 has {d}")
        self.regions: list[HPolytope] = regions
        self.dim = d
        self.meta: dict[str, Any] = dict(meta or {})
        self.meta.setdefault("dim", d)
        rm = [dict(m) for m in (region_meta or [{} for _ in regions])]
        if len(rm) != len(regions):
            raise ValueError(f"{len(rm)} region metadata entries for {len(regions)} regions")
        self.region_meta = rm
        self._stack = stack_polytopes(regions)
        self._boxes: tuple[np.ndarray, np.ndarray] | None = None
        if boxes is not None:
            self._boxes = (np.asarray(boxes[0], dtype=float).reshape(-1, d), np.asarray(boxes[1], dtype=float).reshape(-1, d))
        if interfaces is None:
            interfaces, contacts = self._build_interfaces(executor, progress)
        self.interfaces: list[Interface] = list(interfaces)
        self.contacts: list[Contact] = list(contacts or [])
        self._adj: list[list[int]] = [[] for _ in regions]
        for k, F in enumerate(self.interfaces):
            self._adj[F.u].append(k)
            self._adj[F.v].append(k)
        self._components = self._label_components()

    # -- interface graph ----------------------------------------------------------------------

    def _candidate_pairs(self, executor: Any, progress: Callable[[int, int], None] | None) -> list[tuple[int, int]]:
        """Pairs whose bounding boxes (2d LPs per region) touch: the only ones that can meet."""
        lo, hi = self.region_boxes(executor, progress)
        pairs = []
        for u in range(len(self.regions) - 1):
            pairs.extend((u, v) for v in self._box_partners(u, np.arange(u + 1, len(self.regions)), lo, hi))
        return pairs

    def _box_partners(self, u: int, vs: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> list[int]:
        """The regions of ``vs`` whose boxes touch region ``u``'s and that no facet separates."""
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
        vs = vs[np.all(lo[vs] <= hi[u] + BOX_SLACK, axis=1) & np.all(lo[u] <= hi[vs] + BOX_SLACK, axis=1)]
        if vs.size == 0:
            return []
        # a facet of u whose half-space misses v's box separates them (and vice versa)
        A, b = self.regions[u].A, self.regions[u].b
        low = mid[vs] @ A.T - half[vs] @ np.abs(A).T  # min of a_i.x over each box of v
        sep = np.any(low > b + BOX_SLACK, axis=1)
        out = []
        for k, v in enumerate(vs):
            if sep[k]:
                continue
            Av, bv = self.regions[v].A, self.regions[v].b
            if np.any(Av @ mid[u] - np.abs(Av) @ half[u] > bv + BOX_SLACK):
                continue
            out.append(int(v))
        return out

    def region_boxes(self, executor: Any = "auto", progress: Callable[[int, int], None] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Outer bounding boxes ``(lo, hi)`` of the regions, (regions, dim) each; cached."""
        if getattr(self, "_boxes", None) is None:
            boxes = _fan_out(outer_box, [(P.A, P.b) for P in self.regions], executor, progress)
            lo = np.array([b[0] for b in boxes]).reshape(-1, self.dim)
            hi = np.array([b[1] for b in boxes]).reshape(-1, self.dim)
            lo.setflags(write=False)
            hi.setflags(write=False)
            self._boxes = (lo, hi)
        return self._boxes

    def _build_interfaces(self, executor: Any, progress: Callable[[int, int], None] | None):
        t0 = time.perf_counter()
        pairs = self._candidate_pairs(executor, progress)
        jobs = [(self.regions[u].A, self.regions[u].b, self.regions[v].A, self.regions[v].b, self.dim) for u, v in pairs]
        results = _fan_out(classify_pair, jobs, executor, progress)
        interfaces, contacts = [], []
        for (u, v), (kind, dim, c, r) in zip(pairs, results):
            if kind in ("overlap", "face"):
                P = self.regions[u].intersect(self.regions[v])
                c.setflags(write=False)
                interfaces.append(Interface(u, v, P, dim, kind, c, r))
            elif kind == "contact":
                contacts.append(Contact(u, v, dim))
            elif kind == "failed":
                self.meta.setdefault("pairs_unclassified", []).append([u, v])
        n_all = len(self.regions) * (len(self.regions) - 1) // 2
        log.info(
            "interface graph: %d regions, %d of %d pairs pass the box filter, %d interfaces "
            "(%d faces), %d lower-dimensional contacts rejected, %.2f s",
            len(self.regions), len(pairs), n_all, len(interfaces),
            sum(F.kind == "face" for F in interfaces), len(contacts), time.perf_counter() - t0,
        )
        return interfaces, contacts

    def _label_components(self) -> np.ndarray:
        n = len(self.regions)
        parent = list(range(n))

        def find(x: int) -> int:
            while parent[x] != x:
                parent[x] = parent[parent[x]]
                x = parent[x]
            return x

        for F in self.interfaces:
            ru, rv = find(F.u), find(F.v)
            if ru != rv:
                parent[ru] = rv
        roots = [find(i) for i in range(n)]
        _, labels = np.unique(roots, return_inverse=True)
        return labels

    # -- changed regions ------------------------------------------------------------------------

    def replace_regions(
        self,
        changed: dict[int, HPolytope],
        *,
        region_meta: dict[int, dict[str, Any]] | None = None,
        meta: dict[str, Any] | None = None,
        shrunk: Sequence[int] = (),
        added: Sequence[HPolytope] = (),
        added_meta: Sequence[dict[str, Any]] | None = None,
        added_within: Sequence[int | None] | None = None,
        added_partners: Sequence[Sequence[int] | None] | None = None,
        added_boxes: Sequence[tuple[np.ndarray, np.ndarray] | None] | None = None,
        executor: Any = "auto",
    ) -> RegionLibrary:
        """A library with the regions ``changed`` (index → polytope) replaced, the others kept,
        and the regions ``added`` appended (with their records ``added_meta``).

        Only pairs that involve a changed or added region are classified again; the interfaces
        between unchanged regions are kept as they are. For a region in ``shrunk`` (its new
        polytope is the old one with rows added) only its old interfaces and contacts can
        remain, its old bounding box still bounds it (no box LPs), and an old volume overlap
        whose Chebyshev ball satisfies every added row keeps its centre and radius without a
        solve (the ball is still the largest: the set only shrank). An added region ``k`` with
        ``added_within[k] = i`` is region ``i``'s old polytope with rows added: it can meet only
        region ``i``, ``i``'s old partners (interfaces and contacts) and the regions added within
        those, it takes ``i``'s old box, and the Chebyshev ball of ``i``'s old interface with a
        partner is kept in the same way. An added region ``k`` with ``added_partners[k]`` (and
        no ``added_within``) can meet only those regions of this library and the other added
        regions: its pairs with every other region are not looked at.

        Parameters
        ----------
        changed : dict
            Region index → its new polytope (same dimension).
        region_meta, meta : dict, optional
            Updates of the per-region records (index → fields) and of the library's metadata.
        shrunk : sequence of int
            Changed regions whose new polytope is the old one plus rows.
        added_within : sequence of int or None, optional
            Per added region, the old region whose polytope it is with rows added (its first
            rows are that region's), or None (then every region is a possible partner).
        added_partners : sequence of (sequence of int) or None, optional
            Per added region, regions of this library that include every one it can meet (the
            caller's proof, e.g. the regions that lie in old regions meeting one it was grown
            in), or None.
        added_boxes : sequence of (lo, hi) or None, optional
            Per added region, a box ``(lo, hi)`` (dim each) known to contain it (e.g. the box of
            an old region it was grown in), used instead of solving its box LPs; or None.
        executor : Executor, "auto" or None
            Where the boxes and classifications run (as the constructor's); None: this process.
        """
        changed = {int(i): P for i, P in changed.items()}
        for i, P in changed.items():
            if not 0 <= i < len(self.regions):
                raise ValueError(f"region {i} does not exist ({len(self.regions)} regions)")
            if not isinstance(P, HPolytope) or P.dim != self.dim:
                raise ValueError(f"region {i}: a replacement must be an HPolytope of dimension {self.dim}")
        shrunk = {int(i) for i in shrunk} & set(changed)
        added = list(added)
        for P in added:
            if not isinstance(P, HPolytope) or P.dim != self.dim:
                raise ValueError(f"an added region must be an HPolytope of dimension {self.dim}")
        n_old = len(self.regions)
        within = list(added_within) if added_within is not None else [None] * len(added)
        if len(within) != len(added):
            raise ValueError(f"{len(within)} added_within entries for {len(added)} added regions")
        given = list(added_partners) if added_partners is not None else [None] * len(added)
        if len(given) != len(added):
            raise ValueError(f"{len(given)} added_partners entries for {len(added)} added regions")
        # limit[w]: the regions of this library an added region w can meet, when the caller knows
        limit: dict[int, set[int]] = {}
        for k, js in enumerate(given):
            if js is not None and within[k] is None:
                js = {int(j) for j in js}
                if any(not 0 <= j < n_old for j in js):
                    raise ValueError(f"added region {k}: a partner is not one of the {n_old} regions")
                limit[n_old + k] = js
        # origin[w]: the old region whose polytope region w is with rows added (w itself when
        # unchanged or shrunk; the region it was added within)
        origin: dict[int, int] = {i: i for i in range(n_old) if i not in changed or i in shrunk}
        for k, (P, i) in enumerate(zip(added, within)):
            if i is None:
                continue
            i = int(i)
            if not 0 <= i < n_old:
                raise ValueError(f"added region {k}: region {i} does not exist ({n_old} regions)")
            P0 = self.regions[i]
            if P.num_rows < P0.num_rows or not (
                np.array_equal(P.A[: P0.num_rows], P0.A) and np.array_equal(P.b[: P0.num_rows], P0.b)
            ):
                raise ValueError(f"added region {k} is not region {i}'s polytope with rows added")
            origin[n_old + k] = i
        changed.update({n_old + k: P for k, P in enumerate(added)})  # new regions: every pair looked at
        regions = [changed.get(i, P) for i, P in enumerate(self.regions)] + added
        lo, hi = (np.vstack([np.array(x), np.zeros((len(added), self.dim))]) for x in self.region_boxes())
        order = sorted(changed)
        origin_box: set[int] = set()
        if added_boxes is not None and len(added_boxes) != len(added):
            raise ValueError(f"{len(added_boxes)} added_boxes entries for {len(added)} added regions")
        for w in order:  # a subset of an old polytope lies in its old box
            if w >= n_old and w in origin:
                lo[w], hi[w] = lo[origin[w]], hi[origin[w]]
        for k, box in enumerate(added_boxes or []):  # a box the caller knows contains it
            w = n_old + k
            if box is not None and w not in origin:
                lo[w], hi[w] = (np.asarray(x, dtype=float).reshape(self.dim) for x in box)
                origin_box.add(w)
        solve_box = [i for i in order if i not in origin and i not in origin_box]
        boxes = _fan_out(outer_box, [(changed[i].A, changed[i].b) for i in solve_box], executor, None)
        for i, (blo, bhi) in zip(solve_box, boxes):
            lo[i], hi[i] = blo, bhi
        rm = [dict(m) for m in self.region_meta] + [dict(m) for m in (added_meta or [{} for _ in added])]
        if len(rm) != len(regions):
            raise ValueError(f"{len(added_meta or [])} records for {len(added)} added regions")
        for i, upd in (region_meta or {}).items():
            rm[int(i)].update(upd)
        new_meta = dict(self.meta)
        new_meta.pop("used_with", None)
        new_meta.update(meta or {})
        out = RegionLibrary.__new__(RegionLibrary)
        out.regions, out.dim, out.meta, out.region_meta = regions, self.dim, new_meta, rm
        out._stack = stack_polytopes(regions)
        lo.setflags(write=False)
        hi.setflags(write=False)
        out._boxes = (lo, hi)
        # the pairs to look at again: old partners of shrunk regions and of the regions added
        # within old ones (and what was added within those), box partners of the others
        old = {(F.u, F.v): F for F in self.interfaces}
        old_partners: dict[int, set[int]] = {i: set() for i in range(n_old)}
        for u, v in [*old, *((c.u, c.v) for c in self.contacts)]:
            old_partners[u].add(v)
            old_partners[v].add(u)
        added_in: dict[int, list[int]] = {}
        for w in range(n_old, len(regions)):
            if w in origin:
                added_in.setdefault(origin[w], []).append(w)
        pairs: set[tuple[int, int]] = set()
        n = len(regions)
        for i in order:
            if i in origin:  # shrunk, or added within an old region
                near = old_partners[origin[i]] | {origin[i]}
                cand = (near | {w for j in near for w in added_in.get(j, ())}) - {i}
                partners = out._box_partners(i, np.array(sorted(cand), dtype=np.int64), lo, hi)
            elif i in limit:  # the caller's partners and the added regions
                cand = (limit[i] | set(range(n_old, n))) - {i}
                partners = out._box_partners(i, np.array(sorted(cand), dtype=np.int64), lo, hi)
            else:
                partners = out._box_partners(i, np.delete(np.arange(n), i), lo, hi)
            pairs.update((min(i, v), max(i, v)) for v in partners)
        # an added region with given partners meets no other region of this library
        pairs = {(u, v) for u, v in pairs if v not in limit or u >= n_old or u in limit[v]}
        interfaces = [F for F in self.interfaces if F.u not in changed and F.v not in changed]
        contacts = [c for c in self.contacts if c.u not in changed and c.v not in changed]
        todo = []
        for u, v in sorted(pairs):
            ou, ov = origin.get(u), origin.get(v)
            F = old.get((min(ou, ov), max(ou, ov))) if None not in (ou, ov) and ou != ov else None
            if F is not None and F.kind == "overlap":
                if _ball_kept(F, [self.regions[ou], self.regions[ov]], [regions[u], regions[v]]):
                    P = regions[u].intersect(regions[v])
                    interfaces.append(Interface(u, v, P, F.dim, F.kind, F.center, F.radius))
                    continue
            todo.append((u, v, None if F is None else F.center))
        # a pair that had an interface starts its Chebyshev LP from the rows tightest at the old
        # centre, inside the two boxes (chebyshev_rows: the same radius, ~2x faster in 14-D)
        jobs = []
        for u, v, near in todo:
            job = (regions[u].A, regions[u].b, regions[v].A, regions[v].b, self.dim)
            if near is not None:
                job += ((near, np.maximum(lo[u], lo[v]), np.minimum(hi[u], hi[v])),)
            jobs.append(job)
        todo = [(u, v) for u, v, _ in todo]
        for (u, v), (kind, dim, c, r) in zip(todo, _fan_out(classify_pair, jobs, executor, None)):
            if kind in ("overlap", "face"):
                c.setflags(write=False)
                interfaces.append(Interface(u, v, regions[u].intersect(regions[v]), dim, kind, c, r))
            elif kind == "contact":
                contacts.append(Contact(u, v, dim))
            elif kind == "failed":
                out.meta.setdefault("pairs_unclassified", []).append([u, v])
        interfaces.sort(key=lambda F: (F.u, F.v))
        contacts.sort(key=lambda c: (c.u, c.v))
        out.interfaces, out.contacts = interfaces, contacts
        out._adj = [[] for _ in regions]
        for k, F in enumerate(interfaces):
            out._adj[F.u].append(k)
            out._adj[F.v].append(k)
        out._components = out._label_components()
        log.info(
            "replaced %d regions, added %d: %d pairs classified again, %d kept by their Chebyshev "
            "ball; %d interfaces",
            len(changed) - len(added), len(added), len(todo), len(pairs) - len(todo), len(interfaces),
        )
        return out

    def subset(self, keep: Sequence[int], *, meta: dict[str, Any] | None = None) -> RegionLibrary:
        """The library of the regions ``keep`` (in that order) and the interfaces among them.

        Nothing is solved again: interfaces, contacts and boxes are taken over, re-indexed.
        ``meta["subset_of"]`` records the original indices.
        """
        keep = [int(i) for i in keep]
        if not keep:
            raise ValueError("a region library needs at least one region")
        index = {old: new for new, old in enumerate(keep)}
        interfaces = []
        for F in self.interfaces:
            if F.u in index and F.v in index:
                u, v = sorted((index[F.u], index[F.v]))
                interfaces.append(Interface(u, v, F.polytope, F.dim, F.kind, F.center, F.radius))
        contacts = [
            Contact(*sorted((index[c.u], index[c.v])), c.dim) for c in self.contacts if c.u in index and c.v in index
        ]
        lo, hi = self.region_boxes()
        new_meta = dict(self.meta)
        new_meta["subset_of"] = keep
        new_meta.update(meta or {})
        return RegionLibrary(
            [self.regions[i] for i in keep],
            meta=new_meta,
            region_meta=[self.region_meta[i] for i in keep],
            interfaces=interfaces,
            contacts=contacts,
            boxes=(lo[keep], hi[keep]),
        )

    # -- the scene a library is used with -------------------------------------------------------

    def used_with(self, scene: Any) -> RegionLibrary:
        """This library, used on purpose with ``scene`` although it was built for another world.

        The planners refuse a library whose recorded geometry hash is not the scene's (an
        accident); this is the explicit choice. The copy shares the regions and the interface
        graph and records ``meta["used_with"]`` (the scene's name and geometry hash) beside the
        hash it was built for, so the planners accept it with ``scene`` and their run properties
        say ``library stale``. The certified planner still certifies every answer against
        ``scene``; planners that trust the regions do not (that is what a stale library costs).

        Raises ``ValueError`` when the dimensions differ.
        """
        if int(scene.dim) != self.dim:
            raise ValueError(f"the library has dimension {self.dim}, the scene {scene.name!r} has {scene.dim}")
        lib = copy.copy(self)
        lib.meta = dict(self.meta)
        lib.meta["used_with"] = {"scene": scene.name, "scene_hash": scene.geometry_hash}
        return lib

    @property
    def stale(self) -> bool:
        """True for a library :meth:`used_with` a scene whose geometry it was not built for."""
        used = self.meta.get("used_with") or {}
        return bool(used) and used.get("scene_hash") != self.meta.get("scene_hash")

    # -- queries --------------------------------------------------------------------------------

    @property
    def num_regions(self) -> int:
        """Number of regions."""
        return len(self.regions)

    def __len__(self) -> int:
        return len(self.regions)

    def __repr__(self) -> str:
        faces = sum(F.kind == "face" for F in self.interfaces)
        return (
            f"RegionLibrary({self.meta.get('scene', '?')!r}, dim={self.dim}, regions={len(self.regions)}, "
            f"interfaces={len(self.interfaces)} ({faces} faces))"
        )

    def memberships(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Which regions contain ``q`` (bool per region): the rows of the regions whose bounding
        box holds it when the boxes are known (a quarter of bimanual_shelf's, ~5x faster), else
        one matmul over the stacked rows."""
        q = np.asarray(q, dtype=float)
        boxes = getattr(self, "_boxes", None)
        if boxes is None or q.shape != (self.dim,):
            return self._stack.memberships(q, tol)
        lo, hi = boxes
        pad = tol + BOX_SLACK  # the boxes come from LPs: a point on a facet may sit just outside
        near = np.flatnonzero(np.all((q >= lo - pad) & (q <= hi + pad), axis=1))
        return self._stack.memberships_among(q, near, tol)

    def memberships_batch(self, Q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Region memberships of the rows of ``Q``: bool array (n, regions)."""
        return self._stack.memberships_batch(np.asarray(Q, dtype=float), tol)

    def regions_containing(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        """Indices of the regions that contain ``q``."""
        return np.flatnonzero(self.memberships(q, tol))

    def neighbors(self, u: int) -> list[int]:
        """Regions sharing an interface with region ``u``."""
        return [self.interfaces[k].v if self.interfaces[k].u == u else self.interfaces[k].u for k in self._adj[u]]

    def interfaces_of(self, u: int) -> list[Interface]:
        """Interfaces touching region ``u``."""
        return [self.interfaces[k] for k in self._adj[u]]

    def interface_indices_of(self, u: int) -> list[int]:
        """Indices into :attr:`interfaces` of the interfaces touching region ``u`` (a copy)."""
        return list(self._adj[u])

    @property
    def components(self) -> np.ndarray:
        """Connected-component label of each region in the interface graph."""
        return self._components.copy()

    def connects(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        """True when both configurations lie in regions joined by a chain of interfaces."""
        ra, rb = self.regions_containing(qa), self.regions_containing(qb)
        if ra.size == 0 or rb.size == 0:
            return False
        return bool(np.intersect1d(self._components[ra], self._components[rb]).size)

    def to_arrays(self) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """The regions as lists of ``A`` and ``b`` arrays (Drake's HPolyhedron form)."""
        return [P.A.copy() for P in self.regions], [P.b.copy() for P in self.regions]

    # -- construction from arrays ----------------------------------------------------------------

    @classmethod
    def from_arrays(
        cls,
        As: Sequence[np.ndarray],
        bs: Sequence[np.ndarray],
        *,
        scene: Any = None,
        meta: dict[str, Any] | None = None,
        region_meta: Sequence[dict[str, Any]] | None = None,
        executor: Any = "auto",
    ) -> RegionLibrary:
        """Regions from ``(A, b)`` pairs, validated against ``scene`` (dimension, joint bounds).

        With a scene each region is intersected with the joint-limit box (planning outside it is
        meaningless) and an empty result is an error naming the region.
        """
        As, bs = list(As), list(bs)
        if len(As) != len(bs):
            raise ValueError(f"{len(As)} A matrices but {len(bs)} b vectors")
        if not As:
            raise ValueError("no regions given")
        regions = []
        box = None
        if scene is not None:
            lo, hi = scene.bounds
            box = HPolytope.from_box(lo, hi)
        for i, (A, b) in enumerate(zip(As, bs)):
            A = np.asarray(A, dtype=float)
            b = np.asarray(b, dtype=float).reshape(-1)
            if A.ndim != 2 or A.shape[0] != b.shape[0]:
                raise ValueError(f"region {i}: A {A.shape} and b {b.shape} do not match")
            if scene is not None and A.shape[1] != scene.dim:
                raise ValueError(f"region {i}: dimension {A.shape[1]}, scene {scene.name!r} has {scene.dim}")
            if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
                raise ValueError(f"region {i}: A and b must be finite")
            try:
                P = HPolytope(A, b)
            except ValueError as exc:
                raise ValueError(f"region {i}: {exc}") from None
            if box is not None and not _inside_box(P, scene.bounds):
                clipped = P.intersect(box)
                if clipped.is_empty():
                    raise ValueError(f"region {i} lies outside the scene's joint bounds")
                P = clipped.reduce()
            if P.is_empty():
                raise ValueError(f"region {i} is empty")
            regions.append(P)
        meta = dict(meta or {})
        if scene is not None:
            meta.setdefault("scene", scene.name)
            meta.setdefault("scene_hash", scene.geometry_hash)
            meta.setdefault("scene_source", scene.reference)
        return cls(regions, meta=meta, region_meta=region_meta, executor=executor)

    # -- files ----------------------------------------------------------------------------------

    def header(self) -> dict[str, Any]:
        """The JSON header: format, scene, counts, generator settings and seeds."""
        h = {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "dim": self.dim,
            "regions": len(self.regions),
            "interfaces": len(self.interfaces),
            "faces": sum(F.kind == "face" for F in self.interfaces),
            "contacts_rejected": len(self.contacts),
        }
        h.update({k: v for k, v in self.meta.items() if k not in h and k != "before_refinement"})
        before = self.before_refinement
        if before is not None:  # what the .npz keeps beside the regions (its own header there)
            h["before_refinement"] = {
                "regions": len(before.regions),
                "interfaces": len(before.interfaces),
                "scene_hash": before.meta.get("scene_hash"),
            }
        h["region_meta"] = self.region_meta
        return h

    def save(self, path: str | os.PathLike) -> Path:
        """Write ``path`` (.npz: arrays + header) and ``path`` with suffix .json (the header).

        A refined library's :attr:`before_refinement` goes into the same .npz (its arrays under
        the prefix ``before_refinement.``, under the same checksum).
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        text, arrays = self._arrays()
        before = self.before_refinement
        if before is not None:
            arrays.update({BEFORE + k: a for k, a in before._arrays()[1].items()})
        arrays["checksum"] = np.frombuffer(_checksum(arrays).encode(), dtype=np.uint8)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        os.replace(tmp, path)
        json_path = path.with_suffix(".json")
        tmpj = json_path.with_name(json_path.name + ".tmp")
        tmpj.write_text(text + "\n")
        os.replace(tmpj, json_path)
        return path

    def _arrays(self) -> tuple[str, dict[str, np.ndarray]]:
        """The header's text and the arrays of the .npz (without the checksum)."""
        text = json.dumps(self.header(), indent=1, sort_keys=True, default=_json_default)
        F = self.interfaces
        arrays = {
            "A": self._stack.A_all,
            "b": self._stack.b_all,
            "offsets": self._stack.offsets,
            "rows": np.array([P.num_rows for P in self.regions], dtype=np.int64),
            "if_uv": np.array([[f.u, f.v] for f in F], dtype=np.int64).reshape(-1, 2),
            "if_dim": np.array([f.dim for f in F], dtype=np.int64),
            "if_center": np.array([f.center for f in F], dtype=float).reshape(-1, self.dim),
            "if_radius": np.array([f.radius for f in F], dtype=float),
            "contacts": np.array([[c.u, c.v, c.dim] for c in self.contacts], dtype=np.int64).reshape(-1, 3),
            "header": np.frombuffer(text.encode(), dtype=np.uint8),
        }
        lo, hi = self.region_boxes()
        arrays["box_lo"], arrays["box_hi"] = lo, hi
        return text, arrays

    @classmethod
    def load(cls, path: str | os.PathLike, scene: Any = None) -> RegionLibrary:
        """Read a library; with ``scene``, check it was built for that scene's geometry.

        Raises ``FileNotFoundError`` or ``ValueError`` explaining any mismatch (format, version,
        checksum, dimensions, finiteness, scene hash).
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"region library not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: z[k] for k in z.files}
        except Exception as exc:  # noqa: BLE001 - zip, zlib, EOF and format errors alike: a bad file
            raise ValueError(f"{path}: not a region library .npz ({type(exc).__name__}: {exc})") from None
        if "checksum" not in arrays:
            raise ValueError(f"{path}: not a region library (missing ['checksum'])")
        try:
            stored = bytes(arrays.pop("checksum")).decode()
        except UnicodeDecodeError:
            stored = ""
        if stored != _checksum(arrays):
            raise ValueError(f"{path}: checksum mismatch: the file is corrupt or was edited")
        nested = {k[len(BEFORE) :]: arrays.pop(k) for k in list(arrays) if k.startswith(BEFORE)}
        lib = cls._from_arrays(arrays, path, scene, "")
        if nested:
            before = cls._from_arrays(nested, path, None, "the library before refinement")
            want = (lib.meta.get("refined_for") or {}).get("from_scene_hash")
            if before.dim != lib.dim or before.meta.get("scene_hash") not in (None, want):
                raise ValueError(
                    f"{path}: the library before refinement is not the one this library was refined from"
                )
            lib.before_refinement = before
        lib.path = path
        return lib

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], path: Path | str, scene: Any, what: str) -> RegionLibrary:
        """The library of a .npz's arrays (checksum verified), checked as :meth:`load` says;
        ``what`` names a nested library in the messages."""
        path = f"{path}: {what}" if what else path  # where every message says the fault is
        need = {"A", "b", "offsets", "rows", "if_uv", "if_dim", "if_center", "if_radius", "contacts", "header"}
        missing = need - set(arrays)
        if missing:
            raise ValueError(f"{path}: not a region library (missing {sorted(missing)})")
        try:
            header = json.loads(bytes(arrays["header"]).decode())
            if not isinstance(header, dict):
                raise ValueError(f"{path}: the header is not a table")
            if header.get("format") != FORMAT:
                raise ValueError(f"{path}: format {header.get('format')!r} is not {FORMAT!r}")
            if header.get("version") != FORMAT_VERSION:
                raise ValueError(f"{path}: format version {header.get('version')} (this build reads {FORMAT_VERSION})")
            A, b, off, rows = arrays["A"], arrays["b"], arrays["offsets"], arrays["rows"]
            d = int(header["dim"])
            n_regions = int(header["regions"])
        except (KeyError, TypeError, UnicodeDecodeError, AttributeError) as exc:
            raise ValueError(f"{path}: malformed region library header ({type(exc).__name__}: {exc})") from None
        if A.ndim != 2 or A.shape[1] != d or b.shape != (A.shape[0],):
            raise ValueError(f"{path}: row arrays have shapes {A.shape}, {b.shape}; header says dim {d}")
        if not (np.all(np.isfinite(A)) and np.all(np.isfinite(b))):
            raise ValueError(f"{path}: non-finite entries in the region rows")
        if len(off) != n_regions or len(rows) != len(off):
            raise ValueError(f"{path}: {len(off)} regions stored, header says {n_regions}")
        if np.any(off < 0) or np.any(rows < 0) or (len(off) and int((off + rows).max()) > len(A)):
            raise ValueError(f"{path}: region offsets point outside the stored rows")
        if scene is not None:
            if scene.dim != d:
                raise ValueError(f"{path}: library has dimension {d}, scene {scene.name!r} has {scene.dim}")
            want = header.get("scene_hash")
            if want != scene.geometry_hash:
                raise ValueError(
                    f"{path}: built for scene {header.get('scene')!r} with geometry hash {str(want)[:12]}…, "
                    f"but scene {scene.name!r} has {scene.geometry_hash[:12]}…: the obstacles, robot or "
                    "bounds differ; rebuild the library (gcscert build-library) or load the right scene"
                )
        regions = [HPolytope(A[o : o + r], b[o : o + r]) if r else HPolytope(np.zeros((0, d)), np.zeros(0)) for o, r in zip(off, rows)]
        interfaces = []
        for (u, v), dim, c, r in zip(arrays["if_uv"], arrays["if_dim"], arrays["if_center"], arrays["if_radius"]):
            u, v = int(u), int(v)
            if not (0 <= u < v < len(regions)):
                raise ValueError(f"{path}: interface ({u}, {v}) names regions that do not exist")
            c = np.array(c)
            c.setflags(write=False)
            interfaces.append(
                Interface(u, v, regions[u].intersect(regions[v]), int(dim), "overlap" if dim == d else "face", c, float(r))
            )
        contacts = [Contact(int(u), int(v), int(k)) for u, v, k in arrays["contacts"]]
        region_meta = header.pop("region_meta", None)
        meta = {k: v for k, v in header.items() if k not in ("format", "version", "regions", "interfaces", "faces", "contacts_rejected", "before_refinement")}
        boxes = None
        if "box_lo" in arrays and "box_hi" in arrays:
            boxes = (arrays["box_lo"], arrays["box_hi"])
            if boxes[0].shape != (len(regions), d) or boxes[1].shape != (len(regions), d):
                raise ValueError(f"{path}: region boxes have shape {boxes[0].shape}, expected {(len(regions), d)}")
        return cls(regions, meta=meta, region_meta=region_meta, interfaces=interfaces, contacts=contacts, boxes=boxes)


def _ball_kept(F: Interface, before: Sequence[HPolytope], after: Sequence[HPolytope]) -> bool:
    """Whether the Chebyshev ball of a volume overlap satisfies every row its regions gained."""
    c, r = np.asarray(F.center), float(F.radius)
    for P0, P1 in zip(before, after):
        if P1 is P0:
            continue
        extra = P1.A[P0.num_rows :], P1.b[P0.num_rows :]
        if P1.num_rows < P0.num_rows or not np.array_equal(P1.A[: P0.num_rows], P0.A):
            return False
        if np.any(extra[0] @ c + r > extra[1]):
            return False
    return True


def _inside_box(P: HPolytope, bounds: tuple[np.ndarray, np.ndarray]) -> bool:
    lo, hi = P.bounding_box()
    return bool(np.all(lo >= bounds[0] - 1e-9) and np.all(hi <= bounds[1] + 1e-9))


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for k in sorted(arrays):
        if k == "checksum":
            continue
        a = np.ascontiguousarray(arrays[k])
        h.update(k.encode())
        h.update(str(a.dtype).encode())
        h.update(str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if hasattr(o, "__dataclass_fields__"):
        return asdict(o)
    raise TypeError(f"cannot store {type(o).__name__} in a library header")


# ----------------------------------------------------------------------------------------------
# plain (A, b) files for interop with Drake's IRIS tools


def read_ab_file(path: str | os.PathLike) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Read a plain .npz of regions: keys ``A_0, b_0, A_1, b_1, ...`` (or stacked ``A``, ``b``)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            if {"A", "b"} <= files and z["A"].ndim == 3:
                return list(z["A"]), list(z["b"])
            idx = sorted(int(k[2:]) for k in files if k.startswith("A_") and k[2:].isdigit())
            if not idx:
                raise ValueError(f"{path}: expected keys A_0, b_0, A_1, b_1, ... (or stacked A, b)")
            missing = [i for i in idx if f"b_{i}" not in files]
            if missing:
                raise ValueError(f"{path}: A_{missing[0]} has no b_{missing[0]}")
            return [z[f"A_{i}"] for i in idx], [z[f"b_{i}"] for i in idx]
    except (OSError, EOFError) as exc:
        raise ValueError(f"{path}: not a readable .npz ({exc})") from None


def write_ab_file(path: str | os.PathLike, As: Sequence[np.ndarray], bs: Sequence[np.ndarray]) -> Path:
    """Write regions as a plain .npz with keys ``A_i``, ``b_i``."""
    path = Path(path)
    arrays = {}
    for i, (A, b) in enumerate(zip(As, bs)):
        arrays[f"A_{i}"] = np.asarray(A, dtype=float)
        arrays[f"b_{i}"] = np.asarray(b, dtype=float)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **arrays)
    return path
