"""Generate the named grasp / pre-grasp configurations of the Panda shelf scenes.

Usage::

    .venv/bin/python scenes/tools/make_grasps.py panda_shelf      # TOML lines on stdout
    .venv/bin/python scenes/tools/make_grasps.py bimanual_shelf
    .venv/bin/python scenes/tools/make_grasps.py --check          # verify the shipped files
    .venv/bin/python scenes/tools/make_grasps.py --carry panda_bottle  # filter for a carried bottle

A grasp puts the ``panda_hand`` frame inside a shelf compartment, 0.10-0.21 m past the front
edge, with a horizontal approach (hand z-axis along world +x), and close to a board / wall /
divider: the scene clearance (all filtered pairs, arm-arm pairs included) lies in
[0.01, 0.06] m.  Its ``pre_<name>`` backs the hand(s) out by 0.25 m along world -x with the same
orientation.

Method, per arm and grasp:

1. damped least-squares IK (CLIK) on the hand pose -- position plus the z-axis direction as the
   primary task, the roll about the approach axis as a weaker task, a pull towards a reference
   posture in the null space -- from several seeds (three canonical elbow-up postures facing the
   target, wrist below or flipped above the hand; home; 30 seeded random ones), joints clamped
   0.06 rad inside their limits;
2. a slide of the hand target towards the nearest surface (a fixed direction per grasp,
   warm-started IK along the way, then bisection) until the clearance hits a target value drawn
   from the band;
3. a small random null-space refinement (pose held by re-projection) towards that target value;
4. the pre-grasp by Cartesian continuation: the target is walked back 0.25 m along -x in 1 cm
   steps, warm-starting IK, so the pre-grasp sits on the same IK branch;
5. among the seeds that succeed, the candidate whose joint-space segment pre -> grasp is freest
   (200 samples) is kept; ties go to the posture closest to a canonical one with the shortest
   retreat in joint space.

Bimanual grasps combine per-arm solutions (each solved with the other arm at home) into pairs of
compartments; every combination is re-verified in the full 14-DOF scene (arm-arm pairs included).

Reach: with a horizontal approach the Panda cannot put its hand 0.10 m deep into the open space
above either shelf's top board (panda_shelf: about 0.04 m at most; bimanual_shelf: not at all),
so those places carry no grasps.  panda_shelf's bottom compartment (under board_low, 0.24 m
high) is reachable only at the minimum depth (0.10 m, hand low); the bimanual shelf's (0.29 m)
comfortably.

Carried objects (``--carry SCENE``): a scene that carries a bottle (``[[attached]]``) takes its
base scene's grasps unchanged and keeps a grasp with its pre-grasp only if, with the bottle in the
collision model, both are free with clearance >= the band's lower end (0.01 m) and the straight
segment between them is free at all 200 samples; the kept lines are printed as TOML.

Everything is deterministic (``numpy.random.default_rng`` with fixed seeds).  Output values are
rounded to 5 decimals and re-verified after rounding.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from ompl_gcscert.scene import load_scene

LIMIT_MARGIN = 0.06  # rad kept from every joint limit while solving (0.05 required)
BAND = (0.01, 0.06)  # required clearance band (m)
TARGET_BAND = (0.02, 0.045)  # target clearances are drawn from here (margin for rounding)
RETREAT = 0.25  # pre-grasp offset along -x (m)
DECIMALS = 5
N_LINE = 200  # samples on the straight line pre -> grasp
APPROACH = np.array([1.0, 0.0, 0.0])  # hand z-axis in the world


def hand_rotation(roll: float) -> np.ndarray:
    """Hand orientation with z along world +x; roll 0 = fingers open along world y."""
    z = APPROACH
    y0 = np.array([0.0, 1.0, 0.0])
    x0 = np.cross(y0, z)  # (0, 0, -1)
    c, s = np.cos(roll), np.sin(roll)
    x, y = c * x0 + s * y0, -s * x0 + c * y0
    return np.column_stack([x, y, z])


@dataclass
class ArmGrasp:
    """One arm's grasp: hand target, preferred roll, slide direction towards a surface."""

    name: str  # short id, e.g. "low_left"
    where: str  # compartment, for the comment
    depth: float  # hand frame past the shelf front edge (m)
    y: float
    z: float
    slide: tuple[float, float, float]  # direction the target slides to close in on a surface
    roll: float = np.pi  # rad; pi = fingers open along world y, joint 7 as at home


class Arm:
    """IK for one hand frame of a scene (joints of that arm only)."""

    def __init__(self, scene, frame: str, qidx: np.ndarray, base_y: float = 0.0) -> None:
        self.scene = scene
        self.base_y = base_y
        self.model = scene.model
        self.data = self.model.createData()
        self.fid = self.model.getFrameId(frame)
        assert self.fid < self.model.nframes, frame
        self.qidx = np.asarray(qidx)
        lo, hi = scene.bounds
        self.lo = lo + LIMIT_MARGIN
        self.hi = hi - LIMIT_MARGIN
        # pairs that involve this arm's geometry (for per-arm clearance)
        joints_of_arm = {
            j for j in range(1, self.model.njoints) if self.model.joints[j].idx_q in set(self.qidx)
        }
        geo = scene.geometries
        mine = np.array([geo[g].joint in joints_of_arm for g in range(len(geo))])
        self.pair_mask = mine[scene.pairs[:, 0]] | mine[scene.pairs[:, 1]]
        self.q_ref: np.ndarray | None = None  # posture the IK null space is pulled towards

    def canonical(
        self, q_home: np.ndarray, p: np.ndarray, roll: float, wrist: float = 0.0
    ) -> np.ndarray:
        """An elbow-up posture facing the target: base turned towards it, joint 5 at ``wrist``
        (0 = wrist below the hand, about +-2.6 = flipped above it), joint 7 set so that the fingers
        have the requested roll (home's joint 7 is roll pi)."""
        q = q_home.copy()
        a = np.array(
            [
                np.arctan2(p[1] - self.base_y, p[0]),
                0.2,
                0.0,
                -1.8,
                wrist,
                2.9 if wrist == 0 else 2.4,
                0.0,
            ]
        )
        a[6] = 0.785398 + (roll % (2 * np.pi)) - np.pi
        if a[6] > self.hi[self.qidx][6]:
            a[6] -= 2 * np.pi
        if a[6] < self.lo[self.qidx][6]:
            a[6] += 2 * np.pi
        q[self.qidx] = np.clip(a, self.lo[self.qidx], self.hi[self.qidx])
        return q

    def pose(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, q)
        return self.data.oMf[self.fid]

    def pose_error(self, q: np.ndarray, p: np.ndarray) -> tuple[float, float]:
        M = self.pose(q)
        return float(np.linalg.norm(p - M.translation)), float(
            np.arccos(np.clip(M.rotation[:, 2] @ APPROACH, -1, 1))
        )

    def solve(
        self,
        q0: np.ndarray,
        p: np.ndarray,
        roll: float,
        *,
        iters: int = 400,
        roll_weight: float = 0.3,
    ) -> tuple[np.ndarray, bool]:
        """CLIK to hand position ``p``, z-axis along +x, roll pulled towards ``roll``."""
        model, data, fid, idx = self.model, self.data, self.fid, self.qidx
        Rt = hand_rotation(roll)
        q = q0.copy()
        q[idx] = np.clip(q[idx], self.lo[idx], self.hi[idx])
        lam = 0.05
        mid = 0.5 * (self.lo[idx] + self.hi[idx]) if self.q_ref is None else self.q_ref[idx]
        rng_ = self.hi[idx] - self.lo[idx]
        for _ in range(iters):
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            M = data.oMf[fid]
            R = M.rotation
            zh = R[:, 2]
            e_pos = p - M.translation
            e_dir = np.cross(zh, APPROACH)
            e_roll = float(pin.log3(Rt @ R.T) @ zh)
            # basis orthogonal to the approach axis
            b1 = np.cross(zh, [0.0, 0.0, 1.0] if abs(zh[2]) < 0.9 else [0.0, 1.0, 0.0])
            b1 /= np.linalg.norm(b1)
            b2 = np.cross(zh, b1)
            J6 = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:, idx]
            Jl, Ja = J6[:3], J6[3:]
            J = np.vstack([Jl, b1 @ Ja, b2 @ Ja, roll_weight * (zh @ Ja)])
            e = np.concatenate([e_pos, [b1 @ e_dir, b2 @ e_dir, roll_weight * e_roll]])
            err = max(float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_dir)))
            if err < 1e-8 and abs(e_roll) < 1e-3:
                break
            JJt = J @ J.T + lam**2 * np.eye(len(e))
            Jpinv = J.T @ np.linalg.inv(JJt)
            dq = Jpinv @ e
            if err > 1e-4:  # secondary, while far: towards the reference posture (or mid-range)
                grad = -(q[idx] - mid) / (rng_**2)
                dq += 0.05 * (np.eye(len(idx)) - Jpinv @ J) @ grad
            n = np.linalg.norm(dq)
            if n > 0.25:
                dq *= 0.25 / n
            q[idx] = np.clip(q[idx] + dq, self.lo[idx], self.hi[idx])
            lam = max(1e-3, lam * 0.95)
        perr, aerr = self.pose_error(q, p)
        return q, bool(perr < 1e-5 and aerr < 1e-4)

    def nullspace(self, q: np.ndarray) -> np.ndarray:
        """Basis-free projector onto the null space of the 5-D primary task (arm joints)."""
        pin.computeJointJacobians(self.model, self.data, q)
        pin.updateFramePlacements(self.model, self.data)
        zh = self.data.oMf[self.fid].rotation[:, 2]
        b1 = np.cross(zh, [0.0, 0.0, 1.0])
        b1 /= np.linalg.norm(b1)
        b2 = np.cross(zh, b1)
        J6 = pin.getFrameJacobian(self.model, self.data, self.fid, pin.LOCAL_WORLD_ALIGNED)[
            :, self.qidx
        ]
        J = np.vstack([J6[:3], b1 @ J6[3:], b2 @ J6[3:]])
        return np.eye(len(self.qidx)) - np.linalg.pinv(J) @ J

    def clearance(self, q: np.ndarray) -> float:
        """Smallest signed distance over the pairs involving this arm (m)."""
        d = self.scene.pair_distances(q, check=False)
        return float(d[self.pair_mask].min())


def target_of(g: ArmGrasp, front: float) -> np.ndarray:
    return np.array([front + g.depth, g.y, g.z])


def in_bounds(scene, q: np.ndarray, margin: float) -> bool:
    lo, hi = scene.bounds
    return bool(np.all(q >= lo + margin) and np.all(q <= hi - margin))


def slide_to_clearance(
    arm: Arm, q: np.ndarray, g: ArmGrasp, front: float, c_target: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """Move the hand target along ``g.slide`` until the arm's clearance is ``c_target`` (±2 mm)."""
    p0 = target_of(g, front)
    d = np.asarray(g.slide, float)
    d /= np.linalg.norm(d)

    def at(s: float, q_start: np.ndarray):
        qs, ok = arm.solve(q_start, p0 + s * d, g.roll)
        if not ok:
            return qs, None
        if not arm.scene.is_valid(qs):
            return qs, -1.0
        return qs, arm.clearance(qs)

    q, c = at(0.0, q)
    if c is None:
        return None
    if abs(c - c_target) < 0.002:
        return q, p0
    # towards the surface when too far, away from it when too close (or colliding)
    sign = 1.0 if c > c_target else -1.0
    s_prev, q_prev, c_prev = 0.0, q, c
    step = 0.004
    for k in range(1, 26):  # at most 10 cm
        s = sign * step * k
        qs, cs = at(s, q_prev)
        if cs is None:
            return None
        if (cs - c_target) * (c_prev - c_target) <= 0:  # crossed: bisect
            a, qa, b = s_prev, q_prev, s
            for _ in range(20):
                m = 0.5 * (a + b)
                qm, cm = at(m, qa)
                if cm is None:
                    return None
                if abs(cm - c_target) < 0.002:
                    return qm, p0 + m * d
                if (cm - c_target) * (c_prev - c_target) > 0:
                    a, qa = m, qm
                else:
                    b = m
            return None
        s_prev, q_prev, c_prev = s, qs, cs
    return None


def refine(
    arm: Arm,
    q: np.ndarray,
    p: np.ndarray,
    g: ArmGrasp,
    front: float,
    c_target: float,
    rng: np.random.Generator,
    trials: int = 30,
) -> tuple[np.ndarray, np.ndarray]:
    """Random refinement towards clearance ``c_target``: null-space steps of the arm plus small
    moves of the hand target (y, z within ±3 cm of the nominal, depth within ±2 cm and inside
    [0.10, 0.22] m); the pose is kept by re-projection with IK."""
    p_nom = target_of(g, front)
    lo_box = p_nom - np.array([0.02, 0.03, 0.03])
    hi_box = p_nom + np.array([0.02, 0.03, 0.03])
    lo_box[0] = max(lo_box[0], front + 0.10)
    hi_box[0] = min(hi_box[0], front + 0.22)
    best_q, best_p = q, p
    best_err = abs(arm.clearance(q) - c_target)
    for _ in range(trials):
        if best_err < 0.002:
            break
        N = arm.nullspace(best_q)
        cand = best_q.copy()
        cand[arm.qidx] += N @ rng.normal(0.0, 0.15, len(arm.qidx))
        pc = np.clip(best_p + rng.normal(0.0, 0.01, 3) * [0.5, 1.0, 1.0], lo_box, hi_box)
        cand, ok = arm.solve(cand, pc, g.roll, iters=200)
        if (
            not ok
            or not arm.scene.is_valid(cand)
            or not in_bounds(arm.scene, cand, LIMIT_MARGIN - 1e-9)
        ):
            continue
        err = abs(arm.clearance(cand) - c_target)
        if err < best_err - 1e-4:
            best_q, best_p, best_err = cand, pc, err
    return best_q, best_p


def retreat(arm: Arm, q: np.ndarray, p: np.ndarray, g: ArmGrasp) -> tuple[np.ndarray, bool, int]:
    """Walk the hand back 0.25 m along -x with warm-started IK: (q_pre, ok, #invalid steps)."""
    steps = 25
    bad = 0
    qc = q.copy()
    for k in range(1, steps + 1):
        qc, ok = arm.solve(qc, p - APPROACH * RETREAT * k / steps, g.roll, iters=200)
        if not ok:
            return qc, False, bad
        if not arm.scene.is_valid(qc):
            bad += 1
    return qc, True, bad


def line_fraction(scene, qa: np.ndarray, qb: np.ndarray, n: int = N_LINE) -> float:
    ts = np.linspace(0.0, 1.0, n)
    Q = qa[None] + ts[:, None] * (qb - qa)[None]
    return float(scene.is_valid_batch(Q).mean())


def solve_arm_grasp(
    arm: Arm, g: ArmGrasp, front: float, q_home: np.ndarray, rng: np.random.Generator, n_random: int
):
    """Best (grasp, pre, info) for one arm; the other arm's joints stay as in ``q_home``."""
    c_target = float(rng.uniform(*TARGET_BAND))
    canons = [arm.canonical(q_home, target_of(g, front), g.roll, w) for w in (0.0, 2.6, -2.6)]
    seeds = canons + [q_home.copy()]
    lo, hi = arm.lo, arm.hi
    for _ in range(n_random):
        qs = q_home.copy()
        qs[arm.qidx] = rng.uniform(lo[arm.qidx], hi[arm.qidx])
        seeds.append(qs)
    best = None
    why = {"ik": 0, "collision": 0, "band": 0, "retreat": 0}
    for n, seed in enumerate(seeds):
        arm.q_ref = canons[n] if n < len(canons) else canons[0]
        q, ok = arm.solve(seed, target_of(g, front), g.roll)
        if not ok:
            why["ik"] += 1
            continue
        res = slide_to_clearance(arm, q, g, front, c_target)  # also backs out of a collision
        if res is None and not arm.scene.is_valid(q):
            why["collision"] += 1
            continue
        q, p = res if res is not None else (q, target_of(g, front))
        q, p = refine(arm, q, p, g, front, c_target, rng)
        c = arm.clearance(q)
        if not (BAND[0] + 0.004 <= c <= BAND[1] - 0.004) or not arm.scene.is_valid(q):
            why["band"] += 1
            continue
        q_pre, ok, bad = retreat(arm, q, p, g)
        if (
            not ok
            or not arm.scene.is_valid(q_pre)
            or not in_bounds(arm.scene, q_pre, LIMIT_MARGIN - 1e-9)
        ):
            why["retreat"] += 1
            continue
        frac = line_fraction(arm.scene, q_pre, q)
        c_pre = arm.clearance(q_pre)
        # freest retreat first, then the posture closest to the canonical one with a short retreat
        cost = min(float(np.linalg.norm((q - c0)[arm.qidx])) for c0 in canons)
        cost += 0.5 * float(np.linalg.norm((q_pre - q)[arm.qidx]))
        score = (frac >= 0.995, -bad, c_pre >= 0.015, frac, -cost)
        if best is None or score > best[0]:
            best = (
                score,
                q,
                q_pre,
                {"p": p, "c": c, "c_pre": c_pre, "frac": frac, "bad": bad, "cost": cost},
            )
    if best is None:
        raise RuntimeError(f"no grasp for {g.name} from {len(seeds)} seeds; failures: {why}")
    return best[1], best[2], best[3]


# ----------------------------------------------------------------------------------------------
# the grasp sets

PANDA_FRONT = 0.45
PANDA_GRASPS = [
    # divided lower compartment (board_low z=0.25 .. board_mid z=0.6), divider at y=0
    ArmGrasp("low_left", "lower-left compartment, over board_low", 0.15, 0.20, 0.36, (0, 0, -1)),
    ArmGrasp("low_right", "lower-right compartment, over board_low", 0.14, -0.20, 0.36, (0, 0, -1)),
    ArmGrasp(
        "low_left_divider",
        "lower-left compartment, beside the divider",
        0.19,
        0.10,
        0.44,
        (0, -1, 0),
        np.pi / 2,
    ),
    ArmGrasp(
        "low_right_deep",
        "lower-right compartment, deep, over board_low",
        0.21,
        -0.12,
        0.36,
        (0, 0, -1),
    ),
    ArmGrasp(
        "low_left_high", "lower-left compartment, under board_mid", 0.12, 0.28, 0.50, (0, 0, 1)
    ),
    ArmGrasp(
        "low_right_wall",
        "lower-right compartment, beside side_right",
        0.13,
        -0.30,
        0.45,
        (0, -1, 0),
        np.pi / 2,
    ),
    # undivided mid compartment (board_mid z=0.6 .. board_top z=0.95)
    ArmGrasp("mid_left", "mid compartment left, over board_mid", 0.13, 0.24, 0.71, (0, 0, -1)),
    ArmGrasp("mid_centre", "mid compartment centre, over board_mid", 0.17, 0.0, 0.71, (0, 0, -1)),
    ArmGrasp("mid_right", "mid compartment right, over board_mid", 0.12, -0.24, 0.71, (0, 0, -1)),
    ArmGrasp("mid_left_high", "mid compartment left, under board_top", 0.10, 0.12, 0.84, (0, 0, 1)),
    ArmGrasp(
        "mid_right_wall",
        "mid compartment right, beside side_right",
        0.11,
        -0.30,
        0.76,
        (0, -1, 0),
        np.pi / 2,
    ),
    # bottom compartment (floor .. board_low z=0.25): reachable only at the minimum depth
    ArmGrasp("bottom_centre", "bottom compartment, under board_low", 0.10, 0.0, 0.11, (0, 0, 1)),
    ArmGrasp("bottom_right", "bottom compartment, on the floor", 0.10, -0.20, 0.07, (0, 0, -1)),
    ArmGrasp("bottom_left", "bottom compartment, under board_low", 0.10, 0.12, 0.10, (0, 0, 1)),
]

BI_FRONT = 0.50
# left arm (base y=+0.42) keeps to y>0, right arm (base y=-0.42) to y<0
BI_LEFT = {
    "bottom": ArmGrasp(
        "bottom", "bottom compartment (left half), under board_low", 0.11, 0.30, 0.15, (0, 0, 1)
    ),
    "low": ArmGrasp("low", "lower-left compartment, over board_low", 0.15, 0.30, 0.40, (0, 0, -1)),
    "low_inner": ArmGrasp(
        "low_inner",
        "lower-left compartment, beside divider_centre",
        0.17,
        0.12,
        0.47,
        (0, -1, 0),
        np.pi / 2,
    ),
    "up_inner": ArmGrasp(
        "up_inner", "upper-left-inner compartment, over board_mid", 0.12, 0.25, 0.85, (0, 0, -1)
    ),
    "up_outer": ArmGrasp(
        "up_outer", "upper-left-outer compartment, over board_mid", 0.10, 0.62, 0.86, (0, 0, -1)
    ),
}


def mirror(g: ArmGrasp) -> ArmGrasp:
    return ArmGrasp(
        g.name,
        g.where.replace("left", "right"),
        g.depth,
        -g.y,
        g.z,
        (g.slide[0], -g.slide[1], g.slide[2]),
        -g.roll,
    )


BI_RIGHT = {k: mirror(v) for k, v in BI_LEFT.items()}
# (left, right) pairs: always different compartments, mostly different heights.  Both hands beside
# divider_centre (low_inner, low_inner) is left out: its pre -> grasp segment collides arm-arm (7%).
BI_COMBOS = [
    ("low", "up_inner"),
    ("up_inner", "low"),
    ("low", "up_outer"),
    ("up_outer", "low"),
    ("bottom", "up_inner"),
    ("up_inner", "bottom"),
    ("bottom", "low"),
    ("low", "bottom"),
    ("up_outer", "up_inner"),
    ("up_inner", "up_outer"),
    ("low_inner", "up_outer"),
    ("up_outer", "low_inner"),
    ("low", "low_inner"),
    ("low_inner", "low"),
    ("bottom", "up_outer"),
    ("up_outer", "bottom"),
    ("low_inner", "bottom"),
]


# ----------------------------------------------------------------------------------------------


def fmt(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.{DECIMALS}f}" for v in q) + "]"


def rounded(q: np.ndarray) -> np.ndarray:
    return np.round(q, DECIMALS) + 0.0  # no negative zeros


def nearest(scene, q: np.ndarray) -> str:
    """The collision pair attaining the clearance, e.g. ``panda_link6 - board_low``."""
    k = int(np.argmin(scene.pair_distances(q, check=False)))
    a, b = (scene.geometries[int(i)].name for i in scene.pairs[k])
    return f"{a.removesuffix('_0')} - {b.removesuffix('_0')}"


def verify(scene, q: np.ndarray) -> float:
    """Clearance of a rounded configuration, raising if it breaks a requirement."""
    if not in_bounds(scene, q, 0.05):
        raise AssertionError("configuration closer than 0.05 rad to a joint limit")
    if not scene.is_valid(q):
        raise AssertionError("configuration in collision")
    return scene.clearance(q)


def gen_panda(n_random: int) -> list[str]:
    scene = load_scene("panda_shelf")
    rng = np.random.default_rng(20260808)
    arm = Arm(scene, "panda_hand", np.arange(7))
    home = scene.named("home")
    lines = []
    for g in PANDA_GRASPS:
        q, q_pre, info = solve_arm_grasp(arm, g, PANDA_FRONT, home, rng, n_random)
        q, q_pre = rounded(q), rounded(q_pre)
        c, c_pre = verify(scene, q), verify(scene, q_pre)
        if not BAND[0] <= c <= BAND[1]:
            raise AssertionError(f"{g.name}: clearance {c} outside the band after rounding")
        frac = line_fraction(scene, q_pre, q)
        p = info["p"]
        name = f"grasp_{g.name}"
        lines.append(
            f"# {name}: {g.where}; hand {p[0] - PANDA_FRONT:.3f} m deep at y={p[1]:+.3f} z={p[2]:.3f}; "
            f"clearance {1e3 * c:.1f} mm ({nearest(scene, q)})"
        )
        lines.append(f"{name} = {fmt(q)}")
        lines.append(
            f"# pre_{name}: hand backed out 0.25 m along -x (x={p[0] - RETREAT:.3f}); clearance {1e3 * c_pre:.1f} mm; "
            f"segment to {name} {100 * frac:.1f}% free"
        )
        lines.append(f"pre_{name} = {fmt(q_pre)}")
        print(
            f"[panda_shelf] {name}: c={1e3 * c:.1f} mm pre c={1e3 * c_pre:.1f} mm line={frac:.3f}",
            file=sys.stderr,
        )
    return lines


def gen_bimanual(n_random: int) -> list[str]:
    scene = load_scene("bimanual_shelf")
    rng = np.random.default_rng(20260809)
    home = scene.named("home")
    arms = {
        "left": Arm(scene, "left_panda_hand", np.arange(7), 0.42),
        "right": Arm(scene, "right_panda_hand", np.arange(7, 14), -0.42),
    }
    sols: dict[tuple[str, str], tuple[np.ndarray, np.ndarray, dict]] = {}
    for side, table in (("left", BI_LEFT), ("right", BI_RIGHT)):
        for key, g in table.items():
            q, q_pre, info = solve_arm_grasp(arms[side], g, BI_FRONT, home, rng, n_random)
            sols[side, key] = (q, q_pre, info)
            print(
                f"[bimanual_shelf] {side} {key}: c={1e3 * info['c']:.1f} mm pre c={1e3 * info['c_pre']:.1f} mm "
                f"line={info['frac']:.3f}",
                file=sys.stderr,
            )
    lines = []
    for lk, rk in BI_COMBOS:
        ql, ql_pre, il = sols["left", lk]
        qr, qr_pre, ir = sols["right", rk]
        q = np.concatenate([ql[:7], qr[7:]])
        q_pre = np.concatenate([ql_pre[:7], qr_pre[7:]])
        q, q_pre = rounded(q), rounded(q_pre)
        c, c_pre = verify(scene, q), verify(scene, q_pre)
        if not BAND[0] <= c <= BAND[1]:
            raise AssertionError(f"{lk}/{rk}: clearance {c} outside the band after rounding")
        frac = line_fraction(scene, q_pre, q)
        name = f"grasp_left_{lk}_right_{rk}"
        gl, gr = BI_LEFT[lk], BI_RIGHT[rk]
        lines.append(
            f"# {name}: left hand {gl.where} ({il['p'][0] - BI_FRONT:.3f} m deep, z={il['p'][2]:.3f}), right hand "
            f"{gr.where} ({ir['p'][0] - BI_FRONT:.3f} m deep, z={ir['p'][2]:.3f}); clearance {1e3 * c:.1f} mm "
            f"({nearest(scene, q)})"
        )
        lines.append(f"{name} = {fmt(q)}")
        lines.append(
            f"# pre_{name}: both hands backed out 0.25 m along -x; clearance {1e3 * c_pre:.1f} mm; "
            f"segment to {name} {100 * frac:.1f}% free"
        )
        lines.append(f"pre_{name} = {fmt(q_pre)}")
        print(
            f"[bimanual_shelf] {name}: c={1e3 * c:.1f} mm pre c={1e3 * c_pre:.1f} mm line={frac:.3f}",
            file=sys.stderr,
        )
    return lines


#: Carried-object scene → the scene whose grasps it filters (``--carry``).
CARRIED_BASES = {
    "panda_bottle": "panda_shelf",
    "bimanual_bottles": "bimanual_shelf",
    "bimanual_handover": "bimanual_shelf",
    "bimanual_handover_right": "bimanual_shelf",
}


def carry_filter(name: str) -> list[str]:
    """The base scene's grasp / pre-grasp pairs that stay free with the carried geometry of
    scene ``name`` (see the module docstring), as TOML lines with their comments."""
    import tomllib

    from ompl_gcscert.scene import Scene
    from ompl_gcscert.scene.spec import find_scene_file

    base = load_scene(CARRIED_BASES[name])
    path = find_scene_file(name)
    spec = tomllib.loads(path.read_text())
    spec["named_configurations"] = {"home": list(base.named("home"))}
    scene = Scene(spec, source=path)
    lines = []
    for gname, q in base.named_configurations.items():
        if not gname.startswith("grasp_") or f"pre_{gname}" not in base.named_configurations:
            continue
        q_pre = base.named(f"pre_{gname}")
        c, c_pre = scene.clearance(q), scene.clearance(q_pre)
        frac = line_fraction(scene, q_pre, q)
        ok = c >= BAND[0] and c_pre >= BAND[0] and frac == 1.0 and in_bounds(scene, q, 0.05)
        print(
            f"[{name}] {'keep' if ok else 'drop'} {gname}: c={1e3 * c:.1f} mm pre c={1e3 * c_pre:.1f} mm "
            f"line={frac:.3f}",
            file=sys.stderr,
        )
        if not ok:
            continue
        lines.append(f"# {gname}: {CARRIED_BASES[name]}'s; with the bottle clearance {1e3 * c:.1f} mm ({nearest(scene, q)})")
        lines.append(f"{gname} = {fmt(q)}")
        lines.append(f"# pre_{gname}: clearance {1e3 * c_pre:.1f} mm; segment to {gname} {100 * frac:.1f}% free")
        lines.append(f"pre_{gname} = {fmt(q_pre)}")
    return lines


def check() -> int:
    """Verify every named configuration of the two shipped scenes; print a report."""
    bad = 0
    for name in ("panda_shelf", "bimanual_shelf"):
        scene = load_scene(name)
        lo, hi = scene.bounds
        print(
            f"{name}: load_time {scene.load_time:.3f} s, {len(scene.named_configurations)} named configurations"
        )
        named = scene.named_configurations
        for cname, q in named.items():
            inside = bool(np.all(q >= lo) and np.all(q <= hi))
            margin = float(min(np.min(q - lo), np.min(hi - q)))
            valid = scene.is_valid(q)
            c = scene.clearance(q)
            line = ""
            if cname.startswith("pre_") and cname[4:] in named:
                line = f"  segment to {cname[4:]}: {100 * line_fraction(scene, q, named[cname[4:]]):.1f}% of {N_LINE} free"
            ok = inside and valid
            if cname != "home":
                ok = ok and margin >= 0.05 and (cname.startswith("pre_") or BAND[0] <= c <= BAND[1])
            bad += not ok
            print(
                f"  {'ok ' if ok else 'BAD'} {cname:40s} clearance {1e3 * c:7.1f} mm  limit margin {margin:.3f}{line}"
            )
    return 1 if bad else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", nargs="?", choices=["panda_shelf", "bimanual_shelf"])
    ap.add_argument("--check", action="store_true", help="verify the shipped scene files")
    ap.add_argument("--carry", choices=sorted(CARRIED_BASES), help="filter grasps for a carried object")
    ap.add_argument(
        "--seeds", type=int, default=30, help="random IK seeds per grasp (besides home)"
    )
    args = ap.parse_args()
    if args.check:
        return check()
    if args.carry:
        print("\n".join(carry_filter(args.carry)))
        return 0
    if not args.scene:
        ap.error("name a scene or pass --check")
    t0 = time.perf_counter()
    lines = gen_panda(args.seeds) if args.scene == "panda_shelf" else gen_bimanual(args.seeds)
    print("\n".join(lines))
    print(f"generated in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
