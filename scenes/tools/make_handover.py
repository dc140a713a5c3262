"""Generate the handover configuration of the bimanual handover scenes and the right hand's hold.

Usage::

    .venv/bin/python scenes/tools/make_handover.py            # TOML lines on stdout
    .venv/bin/python scenes/tools/make_handover.py --check    # verify the shipped files

Leg 1 (``scenes/bimanual_handover.toml``) carries the bottle in the left hand, as panda_bottle
does: upright, between the fingertips. At ``handover`` the left hand holds it in front of the
shelf, hand horizontal (approach along world +x), and the right hand comes from below, pointing
up (approach along world +z), its fingers opening along world y around the bottle's lowest
``GRIP`` metres; the two pairs of fingers are apart along the bottle. Leg 2
(``scenes/bimanual_handover_right.toml``) is the same shelf with the bottle held by the right
hand where it is at ``handover`` (``ompl_gcscert.scene.attached.reattach``), so both legs put
the bottle at the same place there.

Method: damped least-squares IK on the full hand pose (``pin.log6`` error), each arm on its own,
from home and 40 seeded random postures; among the solutions inside the joint limits (0.05 rad
margin), the pair with the largest smaller clearance over the two legs' scenes is kept (every
collision pair of each scene counts, arm-arm and bottle-hand ones included). Deterministic;
rounded to 5 decimals and re-verified.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
from ompl_gcscert.scene import load_scene
from ompl_gcscert.scene.attached import geometry_placement, reattach, reattached_scene

#: Left hand origin at the handover (m) and the bottle's length, radius and offset (as the file).
LEFT_HAND = np.array([0.24, 0.0, 0.55])
BOTTLE_OFFSET = 0.11  # bottle centre along the left hand's approach axis (m)
BOTTLE_LENGTH = 0.11
#: How far the right fingertips reach up the bottle from its bottom (m).
GRIP = 0.02
#: panda_hand origin → centre of the fingertips along the approach axis (m).
TCP = 0.1034
LIMIT_MARGIN = 0.05
MIN_CLEARANCE = (
    0.004  # required in both legs' scenes (m): the open fingers clear the bottle by 5 mm
)
DECIMALS = 5


def targets() -> tuple[pin.SE3, pin.SE3]:
    """The left and right ``panda_hand`` poses of the handover."""
    # left: approach +x, hand x axis up (roll pi of make_grasps.py), so the bottle stands upright
    left = pin.SE3(np.column_stack([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]), LEFT_HAND)
    centre = LEFT_HAND + np.array([BOTTLE_OFFSET, 0.0, 0.0])
    bottom = centre[2] - BOTTLE_LENGTH / 2
    # right: approach +z, fingers along world y (hand y), hand x = y × z = world x
    R = np.column_stack([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    right = pin.SE3(R, np.array([centre[0], centre[1], bottom + GRIP - TCP]))
    return left, right


def solve_pose(
    scene, frame: str, idx: np.ndarray, target: pin.SE3, q0: np.ndarray, iters: int = 500
):
    """CLIK of ``frame`` to ``target`` over the joints ``idx``; (q, converged)."""
    model = scene.model
    data = model.createData()
    fid = model.getFrameId(frame)
    lo, hi = scene.bounds
    lo, hi = lo + LIMIT_MARGIN, hi - LIMIT_MARGIN
    q = q0.copy()
    q[idx] = np.clip(q[idx], lo[idx], hi[idx])
    lam = 0.05
    for _ in range(iters):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        err = pin.log6(data.oMf[fid].actInv(target)).vector  # in the frame
        if np.linalg.norm(err) < 1e-9:
            break
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL)[:, idx]
        dq = J.T @ np.linalg.solve(J @ J.T + lam**2 * np.eye(6), err)
        n = np.linalg.norm(dq)
        if n > 0.2:
            dq *= 0.2 / n
        q[idx] = np.clip(q[idx] + dq, lo[idx], hi[idx])
        lam = max(1e-4, lam * 0.95)
    pin.framesForwardKinematics(model, data, q)
    ok = np.linalg.norm(pin.log6(data.oMf[fid].actInv(target)).vector) < 1e-6
    return q, bool(ok)


def solutions(
    scene, frame: str, idx: np.ndarray, target: pin.SE3, rng, n_random: int
) -> list[np.ndarray]:
    """Distinct IK solutions of one arm (from home and ``n_random`` random postures)."""
    lo, hi = scene.bounds
    home = scene.named("home")
    seeds = [home] + [
        np.where(np.isin(np.arange(scene.dim), idx), rng.uniform(lo, hi), home)
        for _ in range(n_random)
    ]
    out: list[np.ndarray] = []
    for s in seeds:
        q, ok = solve_pose(scene, frame, idx, target, s)
        if ok and not any(np.allclose(q[idx], o[idx], atol=1e-3) for o in out):
            out.append(q)
    return out


def handover(n_random: int = 40) -> tuple[np.ndarray, dict, float, float]:
    """The handover configuration, the right hand's ``[[attached]]`` entry, both clearances (m)."""
    leg1 = load_scene("bimanual_handover")
    rng = np.random.default_rng(20261217)
    left_t, right_t = targets()
    L = solutions(leg1, "left_panda_hand", np.arange(7), left_t, rng, n_random)
    R = solutions(leg1, "right_panda_hand", np.arange(7, 14), right_t, rng, n_random)
    print(f"{len(L)} left and {len(R)} right IK solutions", file=sys.stderr)
    best = None
    for ql in L:
        for qr in R:
            q = np.round(np.concatenate([ql[:7], qr[7:]]), DECIMALS) + 0.0
            c1 = leg1.clearance(q)
            if c1 < MIN_CLEARANCE:
                continue
            leg2 = reattached_scene(leg1, q, "bottle", "right_panda_hand")
            c2 = leg2.clearance(q)
            if best is None or min(c1, c2) > min(best[2], best[3]):
                best = (q, reattach(leg1, q, "bottle", "right_panda_hand"), c1, c2)
    if best is None or min(best[2], best[3]) < MIN_CLEARANCE:
        raise SystemExit("no handover configuration free in both legs' scenes")
    return best


def fmt(q: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.{DECIMALS}f}" for v in q) + "]"


def check() -> int:
    """Verify the shipped handover: free in both scenes, the bottle at one place in both."""
    leg1, leg2 = load_scene("bimanual_handover"), load_scene("bimanual_handover_right")
    q1, q2 = leg1.named("handover"), leg2.named("handover")
    same = np.array_equal(q1, q2)
    d = np.abs(
        geometry_placement(leg1, q1, "bottle") - geometry_placement(leg2, q2, "bottle")
    ).max()
    want = reattach(leg1, q1, "bottle", "right_panda_hand")
    c1, c2 = leg1.clearance(q1), leg2.clearance(q2)
    ok = same and d < 1e-6 and c1 >= MIN_CLEARANCE and c2 >= MIN_CLEARANCE
    print(
        f"{'ok ' if ok else 'BAD'} handover: clearance leg 1 {1e3 * c1:.1f} mm, leg 2 {1e3 * c2:.1f} mm, "
        f"bottle placement differs by {d:.2e} m; right hold xyz {want['xyz']} rpy {want['rpy']}"
    )
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="verify the shipped files")
    ap.add_argument("--seeds", type=int, default=40, help="random IK seeds per arm (besides home)")
    args = ap.parse_args()
    if args.check:
        return check()
    q, entry, c1, c2 = handover(args.seeds)
    print(
        f"# handover: left hand at {LEFT_HAND.tolist()} (approach +x), right hand from below (approach +z) "
        f"around the bottle's lowest {1e3 * GRIP:.0f} mm; clearance leg 1 {1e3 * c1:.1f} mm, leg 2 {1e3 * c2:.1f} mm"
    )
    print(f"handover = {fmt(q)}")
    print("# the right hand's hold (bimanual_handover_right.toml):")
    print(f"# xyz = {entry['xyz']}")
    print(f"# rpy = {entry['rpy']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
