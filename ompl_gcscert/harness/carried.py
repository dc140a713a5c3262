"""The carried-objects experiment: a bottle moved between shelves, and a handover between arms.

:func:`carried` runs, per query of a scene that carries a bottle (``[[attached]]``; the
``panda_bottle`` scene by default, its shipped library ``scenes/panda_bottle/carried.npz``),
the reference planners — GCS*, and Drake's ``GcsTrajectoryOptimization`` (corridor mode) when
pydrake is installed — and CertifiedGCS, each in this process with its own time limit. Every
answer faces the same judge (``verify_path``: dense probes plus the certificate); for a
reference answer that collides, the probes in collision are asked which collision pairs
penetrate (``Scene.pair_distances``), and the deepest penetration is split into the carried
object's (a pair holding the bottle) and the robot's own (hand, fingers or another link against
the shelf or the other arm). A certified answer reports its cost and its clearance (the smallest
clearance over probes equally spaced along it).

The handover task (:class:`Handover`, :data:`HANDOVER`) is two legs, each planned, certified
and judged in its own scene: leg 1 in ``bimanual_handover`` (the bottle in the left hand) from
a grasp to ``handover``, leg 2 in ``bimanual_handover_right`` (the bottle held by the right
hand where it is at ``handover``, :func:`~ompl_gcscert.scene.attached.reattach`) from
``handover`` on to a grasp. :func:`handover_task` checks that the legs join (the same
configuration, the bottle at the same world placement in both scenes), and reports each leg and
the whole motion; :func:`~ompl_gcscert.viz.replay.write_legs_replay` plays the legs one after the
other with the bottle in the hand that holds it.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..certify.certificate import verify_path
from ..regions.shipped import scene_library
from ..scene import load_scene
from ..scene.attached import attached_names, geometry_placement
from .records import write_experiment

__all__ = [
    "CARRIED_SCENES",
    "HANDOVER",
    "AnswerFacts",
    "Handover",
    "QueryFacts",
    "carried",
    "carried_queries",
    "colliding_pairs",
    "handover_task",
    "leg_join",
    "path_clearance",
]

#: Scenes of the experiment's queries (a bottle in the hand; their shipped libraries).
CARRIED_SCENES = ("panda_bottle", "bimanual_bottles")
#: Probes of the clearance of a certified answer.
CLEARANCE_PROBES = 200


@dataclass(frozen=True)
class Handover:
    """A handover: leg 1 in ``scene`` from ``start`` to ``handover``, leg 2 in ``receiver`` from
    ``handover`` to ``goal`` (named configurations), the object ``carried`` changing hands."""

    scene: str = "bimanual_handover"
    receiver: str = "bimanual_handover_right"
    start: str = "grasp_left_up_inner_right_low"
    handover: str = "handover"
    goal: str = "grasp_left_up_inner_right_low"
    carried: str = "bottle"


#: The shipped handover: the left arm takes the bottle from the upper inner compartment to the
#: handover in front of the shelf, the right arm puts it into the lower compartment.
HANDOVER = Handover()


@dataclass
class AnswerFacts:
    """One planner's answer to one query, as judged (lengths rad, depths mm, times s)."""

    arm: str
    solved: bool = False
    status: str = ""
    time: float = math.nan
    cost: float = math.inf
    certified: bool = False
    colliding_probes: int = 0
    max_penetration_mm: float = 0.0
    colliding_fraction: float = 0.0
    carried_penetration_mm: float = 0.0  # deepest penetration of a pair holding the carried object
    robot_penetration_mm: float = 0.0  # deepest penetration of the robot's own bodies
    colliding_pairs: dict[str, float] = field(default_factory=dict)  # "a - b" → deepest (mm)
    clearance_mm: float = math.nan  # certified answers: min clearance over the probes
    waypoints: list[list[float]] | None = None


@dataclass
class QueryFacts:
    """The answers of every arm to one query of one scene."""

    scene: str
    query: str
    start: str
    goal: str
    answers: list[AnswerFacts]

    def answer(self, arm: str) -> AnswerFacts | None:
        """The answer of ``arm`` (``None`` if it did not run)."""
        return next((a for a in self.answers if a.arm == arm), None)


# ----------------------------------------------------------------------------------------------
# queries and judging


def _places(name: str) -> tuple[str, ...]:
    """Where a grasp puts each hand: ``grasp_low_left`` → ``("low",)`` (the shelf level),
    ``grasp_left_up_inner_right_low`` → ``("up_inner", "low")`` (each hand's compartment)."""
    rest = name.removeprefix("grasp_")
    if rest.startswith("left_") and "_right_" in rest:
        left, _, right = rest.removeprefix("left_").partition("_right_")
        return left, right
    return (rest.split("_")[0],)


def carried_queries(scene: Any, library: Any, limit: int | None = None) -> list[tuple[str, str]]:
    """Pairs of grasps that move every hand's bottle to another place (another shelf level; for
    two hands another compartment each) and that the library connects, by name; the first
    ``limit``."""
    names = sorted(n for n in scene.named_configurations if n.startswith("grasp_"))
    pairs = [
        (a, b)
        for i, a in enumerate(names)
        for b in names[i + 1 :]
        if all(x != y for x, y in zip(_places(a), _places(b)))
        and library.connects(scene.named(a), scene.named(b))
    ]
    return pairs[:limit] if limit else pairs


def _along(W: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Configurations at arc lengths ``s`` of the polyline ``W``."""
    seg = np.linalg.norm(np.diff(W, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    i = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(W) - 2)
    t = np.where(seg[i] > 0, (s - cum[i]) / np.where(seg[i] > 0, seg[i], 1.0), 0.0)
    return W[i] + np.clip(t, 0.0, 1.0)[:, None] * (W[i + 1] - W[i])


def colliding_pairs(scene: Any, W: Any, arcs: Sequence[float]) -> dict[str, float]:
    """The collision pairs that penetrate at the arc lengths ``arcs`` of the path ``W``.

    Returns ``"a - b"`` → deepest penetration (mm) over those probes, deepest first; names are
    the scene's geometry names (``_0`` suffixes of robot links dropped).
    """
    W = np.asarray(W, dtype=float)
    if not len(arcs) or len(W) < 2:
        return {}
    names = [g.name.removesuffix("_0") for g in scene.geometries]
    out: dict[str, float] = {}
    for q in _along(W, np.asarray(arcs, dtype=float)):
        d = scene.pair_distances(q, check=False)
        for k in np.flatnonzero(d < 0):
            a, b = scene.pairs[k]
            key = f"{names[a]} - {names[b]}"
            out[key] = max(out.get(key, 0.0), -1e3 * float(d[k]))
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def path_clearance(scene: Any, W: Any, probes: int = CLEARANCE_PROBES) -> float:
    """Smallest clearance (m) over ``probes`` configurations equally spaced along ``W``."""
    W = np.asarray(W, dtype=float)
    if len(W) < 2:
        return float(scene.clearance(W[0]))
    total = float(np.linalg.norm(np.diff(W, axis=0), axis=1).sum())
    Q = np.vstack([_along(W, np.linspace(0.0, total, probes)), W])
    return float(min(scene.clearance(q) for q in Q))


def _judge(
    scene: Any, facts: AnswerFacts, W: np.ndarray, probes: int, keep_path: bool
) -> AnswerFacts:
    """Fill ``facts`` from ``verify_path`` (and the colliding pairs, or the clearance)."""
    v = verify_path(scene, W, probes)
    facts.certified = bool(v.certified)
    facts.colliding_probes = int(v.colliding_probes)
    facts.max_penetration_mm = 1e3 * float(v.max_penetration)
    facts.colliding_fraction = float(v.colliding_fraction)
    if v.colliding_probes:
        pairs = colliding_pairs(scene, W, [float(s) for s, _ in v.depth_profile])
        carried = set(attached_names(scene))
        facts.colliding_pairs = {k: round(x, 2) for k, x in pairs.items()}
        mine = [x for k, x in pairs.items() if set(k.split(" - ")) & carried]
        other = [x for k, x in pairs.items() if not set(k.split(" - ")) & carried]
        facts.carried_penetration_mm = max(mine, default=0.0)
        facts.robot_penetration_mm = max(other, default=0.0)
    if facts.certified:
        facts.clearance_mm = 1e3 * path_clearance(scene, W)
    if keep_path:
        facts.waypoints = np.asarray(W, dtype=float).round(6).tolist()
    return facts


def _deadline(seconds: float):
    end = time.perf_counter() + seconds
    return lambda: time.perf_counter() > end


class _Arms:
    """The planners of one scene and library, built once (CertifiedGCS's engine is prepared once
    and answers every query of the scene)."""

    def __init__(self, scene: Any, library: Any, arms: Sequence[str], seed: int) -> None:
        from ..planners.arms import available_arms

        self.scene, self.library = scene, library
        self.arms = available_arms(arms)
        self.seed = seed
        self._engine = None

    def run(
        self, arm: str, qs: np.ndarray, qg: np.ndarray, seconds: float
    ) -> tuple[AnswerFacts, np.ndarray | None]:
        t = time.perf_counter()
        facts = AnswerFacts(arm)
        if arm == "CertifiedGCS":
            from ..planners.engine import CertifiedEngine
            from ..planners.params import PlannerParams

            if self._engine is None:
                self._engine = CertifiedEngine(
                    self.library, self.scene, PlannerParams(seed=self.seed)
                )
                self._engine.prepare()
            rep = self._engine.solve(qs, qg, ptc=_deadline(seconds))
            facts.status, W = rep.status.value, rep.path if rep.certified else None
        elif arm == "GCSStar":
            from ..planners.gcs_star import gcs_star

            res = gcs_star(self.library, qs, qg, should_stop=_deadline(seconds))
            facts.status, W = res.status.value, res.waypoints if res.solved else None
        elif arm == "DrakeGCS":
            from ..planners.arms import drake_params
            from ..planners.drake_gcs import drake_gcs

            res = drake_gcs(
                self.library, qs, qg, drake_params(arm, seconds), should_stop=_deadline(seconds)
            )
            facts.status, W = res.status.value, res.waypoints if res.solved else None
        else:
            raise ValueError(f"arm {arm!r} is not one of CertifiedGCS, GCSStar, DrakeGCS")
        facts.time = time.perf_counter() - t
        if W is not None and len(W):
            facts.solved = True
            facts.cost = float(np.linalg.norm(np.diff(W, axis=0), axis=1).sum())
        return facts, (np.asarray(W, dtype=float) if facts.solved else None)


def _run_query(
    arms: _Arms,
    query: tuple[str, str],
    time_limit: float,
    reference_time: float,
    probes: int,
    keep_paths: bool,
) -> QueryFacts:
    scene = arms.scene
    a, b = query
    qs, qg = scene.named(a), scene.named(b)
    answers = []
    for arm in arms.arms:
        facts, W = arms.run(arm, qs, qg, time_limit if arm == "CertifiedGCS" else reference_time)
        if W is not None:
            _judge(scene, facts, W, probes, keep_paths)
        answers.append(facts)
    return QueryFacts(scene.name, f"{a}-{b}", a, b, answers)


# ----------------------------------------------------------------------------------------------
# the handover


def leg_join(task: Handover = HANDOVER) -> dict[str, Any]:
    """How well the two legs' scenes join at the handover configuration.

    Returns the configuration difference (rad), the carried object's world-placement difference
    between the two scenes there (max abs entry of the 4×4 matrices), and the holding links.
    """
    s1, s2 = load_scene(task.scene), load_scene(task.receiver)
    q1, q2 = s1.named(task.handover), s2.named(task.handover)
    P1, P2 = geometry_placement(s1, q1, task.carried), geometry_placement(s2, q2, task.carried)

    def holder(s: Any) -> str:
        g = next(g for g in s.geometries if g.name == task.carried)
        return s.model.names[g.joint]

    return {
        "configuration_difference": float(np.abs(q1 - q2).max()),
        "placement_difference": float(np.abs(P1 - P2).max()),
        "holders": [holder(s1), holder(s2)],
        "bottle_position": P1[:3, 3].round(6).tolist(),
    }


def handover_task(
    task: Handover = HANDOVER,
    *,
    arms: Sequence[str] = ("GCSStar", "DrakeGCS", "CertifiedGCS"),
    time_limit: float = 30.0,
    reference_time: float = 30.0,
    probes: int = 2000,
    seed: int = 0,
    keep_paths: bool = True,
) -> dict[str, Any]:
    """Plan, certify and judge both legs of ``task``, each in its own scene, and the whole motion.

    Returns ``{"join": leg_join(...), "legs": [QueryFacts as dict, ...], "whole": {arm: ...}}``;
    an arm's whole motion is solved / certified when both of its legs are, its cost is the sum,
    its clearance and penetration the extreme over the legs.
    """
    join = leg_join(task)
    legs = []
    for scene_name, a, b in (
        (task.scene, task.start, task.handover),
        (task.receiver, task.handover, task.goal),
    ):
        scene = load_scene(scene_name)
        lib = scene_library(scene)
        legs.append(
            _run_query(
                _Arms(scene, lib, arms, seed),
                (a, b),
                time_limit,
                reference_time,
                probes,
                keep_paths,
            )
        )
    whole = {}
    for arm in legs[0].answers:
        both = [leg.answer(arm.arm) for leg in legs]
        if any(x is None for x in both):
            continue
        whole[arm.arm] = {
            "solved": all(x.solved for x in both),
            "certified": all(x.certified for x in both),
            "cost": sum(x.cost for x in both),
            "clearance_mm": min(x.clearance_mm for x in both)
            if all(x.certified for x in both)
            else math.nan,
            "max_penetration_mm": max(x.max_penetration_mm for x in both),
            "time": sum(x.time for x in both),
        }
    return {
        "task": asdict(task),
        "join": join,
        "legs": [asdict(leg) for leg in legs],
        "whole": whole,
    }


# ----------------------------------------------------------------------------------------------
# the experiment


def carried(
    out: Path = Path("results/carried"),
    *,
    scenes: Sequence[str] = CARRIED_SCENES,
    limit: int | None = 6,
    time_limit: float = 30.0,
    reference_time: float = 30.0,
    probes: int = 2000,
    arms: Sequence[str] = ("GCSStar", "DrakeGCS", "CertifiedGCS"),
    handover: bool = True,
    seed: int = 0,
    replay: bool = True,
) -> dict[str, Any]:
    """Run the carried-objects experiment; write ``carried.json`` and ``carried.md`` to ``out``.

    Parameters
    ----------
    out : Path
        Output folder (also ``handover.html``, the replay of both legs, with ``replay``).
    scenes : sequence of str
        Scenes with a carried bottle whose queries run (:func:`carried_queries`).
    limit : int, optional
        Queries per scene (``None``: all).
    time_limit, reference_time : float
        Seconds per query for CertifiedGCS, and for each reference planner.
    probes : int
        ``verify_path`` probes per answer.
    arms : sequence of str
        Of ``GCSStar``, ``DrakeGCS`` (dropped with a notice without pydrake), ``CertifiedGCS``.
    handover : bool
        Also run the handover task (:data:`HANDOVER`).
    """
    from ..planners.arms import available_arms

    arms = available_arms(arms)
    queries: list[QueryFacts] = []
    libraries = []
    for name in scenes:
        scene = load_scene(name)
        lib = scene_library(scene)
        pairs = carried_queries(scene, lib, limit)
        libraries.append(
            {
                "scene": scene.name,
                "library": str(lib.path),
                "regions": lib.num_regions,
                "queries": len(pairs),
            }
        )
        planner = _Arms(scene, lib, arms, seed)
        for pair in pairs:
            queries.append(
                _run_query(planner, pair, time_limit, reference_time, probes, keep_paths=False)
            )
    task = None
    if handover:
        task = handover_task(
            arms=arms,
            time_limit=time_limit,
            reference_time=reference_time,
            probes=probes,
            seed=seed,
        )
        if replay:
            task["replay"] = str(_handover_replay(task, out / "handover.html"))
    settings = {
        "scenes": list(scenes),
        "limit": limit,
        "time_limit": time_limit,
        "reference_time": reference_time,
        "probes": probes,
        "arms": list(arms),
        "seed": seed,
    }
    data = {
        "settings": settings,
        "libraries": libraries,
        "queries": [asdict(q) for q in queries],
        "handover": task,
    }
    data["files"] = write_experiment(out, "carried", data, _markdown(data))
    return data


def _handover_replay(task: dict[str, Any], out: Path) -> Path:
    """Both legs of the reference's and the certified answer, one after the other."""
    from ..viz.replay import write_legs_replay

    scenes = [load_scene(leg["scene"].split("@")[0]) for leg in task["legs"]]
    paths, notes = {}, {}
    for arm in ("GCSStar", "CertifiedGCS"):
        legs = [next((a for a in leg["answers"] if a["arm"] == arm), None) for leg in task["legs"]]
        if all(a is not None and a["waypoints"] for a in legs):
            label = "GCS* (reference)" if arm == "GCSStar" else "CertifiedGCS"
            paths[label] = [np.asarray(a["waypoints"]) for a in legs]
            notes[label] = " | ".join(
                f"leg {i + 1}: {a['cost']:.2f} rad" for i, a in enumerate(legs)
            )
    if not paths:
        return out
    write_legs_replay(scenes, paths, out, notes=notes, title="handover: left hand → right hand")
    return out


def _mm(x: float) -> str:
    return "—" if not math.isfinite(x) else f"{x:.1f}"


def _cell(a: dict[str, Any] | None) -> list[str]:
    """cost, verdict, penetration (carried / robot), colliding pairs of one answer."""
    if a is None:
        return ["—"] * 4
    if not a["solved"]:
        return [f"no answer ({a['status']})", "—", "—", "—"]
    verdict = (
        "certified"
        if a["certified"]
        else ("collides" if a["colliding_probes"] else "not certified")
    )
    if a["certified"]:
        verdict += f", clearance {_mm(a['clearance_mm'])} mm"
    bottle, robot = a["carried_penetration_mm"], a["robot_penetration_mm"]
    depth = (
        f"{a['max_penetration_mm']:.1f} ({bottle:.1f} / {robot:.1f})"
        if a["colliding_probes"]
        else "0"
    )
    pairs = ", ".join(f"{k} {v:.0f}" for k, v in list(a["colliding_pairs"].items())[:3]) or "—"
    return [f"{a['cost']:.3f}", verdict, depth, pairs]


def _markdown(data: dict[str, Any]) -> str:
    st = data["settings"]
    md = [
        "# Carried objects",
        "",
        (
            f"Reference planners {st['reference_time']:g} s per query, CertifiedGCS "
            f"{st['time_limit']:g} s; every answer judged by verify_path ({st['probes']} probes + "
            "the certificate). Penetration: deepest (mm), then the deepest of a pair holding the "
            "bottle / of the robot's own bodies; pairs: the deepest colliding pairs (mm)."
        ),
        "",
        "| scene | query | arm | cost (rad) | verdict | penetration mm (bottle / robot) "
        "| colliding pairs |",
        "| --- | --- | --- | ---: | --- | ---: | --- |",
    ]
    for q in data["queries"]:
        for a in q["answers"]:
            md.append("| " + " | ".join([q["scene"], q["query"], a["arm"], *_cell(a)]) + " |")
    refs = [
        a
        for q in data["queries"]
        for a in q["answers"]
        if a["arm"] != "CertifiedGCS" and a["solved"]
    ]
    ours = [a for q in data["queries"] for a in q["answers"] if a["arm"] == "CertifiedGCS"]
    if refs or ours:
        bad = [a for a in refs if a["colliding_probes"]]
        md += [
            "",
            (
                f"{len(bad)} of {len(refs)} reference answers collide"
                + (f", deepest {max(a['max_penetration_mm'] for a in bad):.1f} mm" if bad else "")
                + f"; CertifiedGCS certified {sum(a['certified'] for a in ours)} of "
                f"{len(ours)} queries."
            ),
        ]
    task = data.get("handover")
    if task:
        j, t = task["join"], task["task"]
        md += [
            "",
            "## Handover",
            "",
            (
                f"Leg 1 in `{t['scene']}` ({t['start']} → {t['handover']}, the bottle held by "
                f"`{j['holders'][0]}`), leg 2 in `{t['receiver']}` ({t['handover']} → {t['goal']}, "
                f"held by `{j['holders'][1]}`). At the handover the legs' configurations differ by "
                f"{j['configuration_difference']:.1e} rad and the bottle's placement by "
                f"{j['placement_difference']:.1e} m (at {j['bottle_position']} m)."
            ),
            "",
            "| leg | arm | cost (rad) | verdict | penetration mm (bottle / robot) "
            "| colliding pairs |",
            "| --- | --- | ---: | --- | ---: | --- |",
        ]
        for i, leg in enumerate(task["legs"]):
            for a in leg["answers"]:
                md.append(
                    "| " + " | ".join([f"{i + 1} ({leg['scene']})", a["arm"], *_cell(a)]) + " |"
                )
        md += [
            "",
            "| whole motion | solved | certified | cost (rad) | clearance (mm) "
            "| deepest penetration (mm) |",
            "| --- | :---: | :---: | ---: | ---: | ---: |",
        ]
        for arm, w in task["whole"].items():
            yes = ["yes" if w[k] else "no" for k in ("solved", "certified")]
            md.append(
                f"| {arm} | {yes[0]} | {yes[1]} | {w['cost']:.3f} | {_mm(w['clearance_mm'])} | "
                f"{w['max_penetration_mm']:.1f} |"
            )
        if task.get("replay"):
            md += ["", f"Replay of both legs: `{task['replay']}`."]
    return "\n".join(md)
