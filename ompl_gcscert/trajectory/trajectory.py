"""The timed trajectory a robot executes, its samples, their exports (JSON, CSV, JointTrajectory).

A :class:`Trajectory` is a :class:`~ompl_gcscert.trajectory.curve.BlendedCurve` and, for each of
its sections (stop to stop), a :class:`TimeLaw` ``s(τ)``. Positions, velocities and
accelerations are exact compositions, ``q = c(s)``, ``q̇ = c'(s) ṡ``,
``q̈ = c''(s) ṡ² + c'(s) s̈``, so every position it reports is a point of the certified curve.

Exports (no ROS needed):

* :meth:`Trajectory.save` / :meth:`TrajectorySamples.to_csv`: a CSV with ``time`` and, per joint,
  position, velocity and acceleration columns (``<joint>``, ``<joint>.vel``, ``<joint>.acc``).
* :meth:`Trajectory.save` to ``.json``: the exact trajectory (waypoints, blend sizes, time laws)
  plus its samples; :meth:`Trajectory.from_json` rebuilds it exactly.
* :meth:`TrajectorySamples.to_joint_trajectory`: a mapping shaped like ROS 2's
  ``trajectory_msgs/msg/JointTrajectory`` (``header``, ``joint_names``, ``points`` with
  ``positions``, ``velocities``, ``accelerations``, ``effort``, ``time_from_start = {sec,
  nanosec}``), ready for ``rclpy``'s message constructors or a YAML dump.
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .curve import BlendedCurve

__all__ = ["FORMAT", "BlendReport", "TimeLaw", "Trajectory", "TrajectorySamples", "sample_times"]

#: ``format`` field of the JSON export.
FORMAT = "ompl_gcscert.trajectory/1"


def sample_times(duration: float, rate: float) -> np.ndarray:
    """``0, 1/rate, 2/rate, …`` up to ``duration``, and ``duration`` itself (s)."""
    if not (rate > 0 and math.isfinite(rate)):
        raise ValueError(f"rate must be a positive number of samples per second, got {rate!r}")
    n = math.floor(duration * rate + 1e-9)
    t = np.arange(n + 1) / rate
    if duration - t[-1] > 1e-12:
        t = np.append(t, duration)
    else:
        t[-1] = min(t[-1], duration)
    return t


# ----------------------------------------------------------------------------------------------
# the time law of one section


@dataclass(frozen=True, eq=False)
class TimeLaw:
    """Arc length against time on one section: constant path acceleration between gridpoints.

    The parameterization toppra computes (``ParametrizeConstAccel``): path speeds ``sd`` at
    gridpoints ``s`` (arc length, configuration units), and between two gridpoints the constant
    path acceleration ``u_i = (sd_{i+1}² − sd_i²) / (2 Δs)``, which takes
    ``Δt_i = 2 Δs / (sd_i + sd_{i+1})``.

    Attributes
    ----------
    s : ndarray, shape (N+1,)
        Gridpoints (arc length along the whole curve), increasing.
    sd : ndarray, shape (N+1,)
        Path speed ``ṡ`` at the gridpoints (units/s); 0 at both ends (rest to rest).
    t : ndarray, shape (N+1,)
        Time at each gridpoint from the section's start (s).
    u : ndarray, shape (N,)
        Path acceleration ``s̈`` on each interval (units/s²).
    """

    s: np.ndarray
    sd: np.ndarray
    t: np.ndarray = field(init=False)
    u: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        s = np.array(self.s, dtype=float)
        sd = np.array(self.sd, dtype=float)
        if s.ndim != 1 or s.shape != sd.shape or len(s) < 2:
            raise ValueError("a time law needs matching gridpoints and speeds (at least 2)")
        if not (np.all(np.diff(s) > 0) and np.all(np.isfinite(sd)) and np.all(sd >= 0)):
            raise ValueError("gridpoints must increase and speeds be finite and >= 0")
        mean = sd[:-1] + sd[1:]
        if np.any(mean <= 0):
            raise ValueError("the path speed vanishes on a whole interval (the motion never ends)")
        ds = np.diff(s)
        t = np.concatenate([[0.0], np.cumsum(2.0 * ds / mean)])
        u = (sd[1:] ** 2 - sd[:-1] ** 2) / (2.0 * ds)
        for name, value in (("s", s), ("sd", sd), ("t", t), ("u", u)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)

    @property
    def duration(self) -> float:
        """Time from the section's start to its end (s)."""
        return float(self.t[-1])

    def evaluate(self, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(s, ṡ, s̈)`` at times ``tau`` (n,) from the section's start, clipped to the section."""
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, self.duration)
        i = np.clip(np.searchsorted(self.t, tau, side="right") - 1, 0, len(self.u) - 1)
        dt = tau - self.t[i]
        u = self.u[i]
        s = np.clip(self.s[i] + dt * (self.sd[i] + 0.5 * u * dt), self.s[i], self.s[i + 1])
        sd = np.maximum(self.sd[i] + u * dt, 0.0)
        end = tau >= self.t[-1]  # exactly at rest at the end, whatever the rounding
        s[end], sd[end] = self.s[-1], self.sd[-1]
        return s, sd, u

    def scaled(self, k: float) -> TimeLaw:
        """The same motion ``k`` times slower (``k ≥ 1``): speeds / k, accelerations / k²."""
        return TimeLaw(self.s, self.sd / k)


# ----------------------------------------------------------------------------------------------
# samples and their exports


@dataclass(frozen=True, eq=False)
class TrajectorySamples:
    """A trajectory sampled at given times.

    Attributes
    ----------
    joint_names : tuple of str
    times : ndarray, shape (n,)
        Seconds from the start.
    positions, velocities, accelerations : ndarray, shape (n, dim)
        rad or m, rad/s or m/s, rad/s² or m/s².
    """

    joint_names: tuple[str, ...]
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray

    def __len__(self) -> int:
        return len(self.times)

    # -- CSV ---------------------------------------------------------------------------------------

    def csv_header(self) -> list[str]:
        """``time``, then each joint's position, ``.vel`` and ``.acc`` columns."""
        return (
            ["time"]
            + list(self.joint_names)
            + [f"{j}.vel" for j in self.joint_names]
            + [f"{j}.acc" for j in self.joint_names]
        )

    def to_csv(self, path: str | os.PathLike | None = None) -> str:
        """Write (and return) the CSV text: one row per sample, full float precision."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(self.csv_header())
        table = np.column_stack([self.times, self.positions, self.velocities, self.accelerations])
        for row in table:
            w.writerow([repr(float(x)) for x in row])
        text = buf.getvalue()
        if path is not None:
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            Path(path).write_text(text)
        return text

    @classmethod
    def from_csv(cls, path_or_text: str | os.PathLike) -> TrajectorySamples:
        """Read a CSV written by :meth:`to_csv` (a path, or the text itself)."""
        p = Path(path_or_text) if not str(path_or_text).startswith("time,") else None
        text = p.read_text() if p is not None else str(path_or_text)
        rows = list(csv.reader(io.StringIO(text)))
        head = rows[0]
        if not head or head[0] != "time" or (len(head) - 1) % 3:
            raise ValueError("not a trajectory CSV: the header must be time, joints, .vel, .acc")
        dim = (len(head) - 1) // 3
        data = np.array([[float(x) for x in r] for r in rows[1:]], dtype=float).reshape(
            -1, len(head)
        )
        return cls(
            tuple(head[1 : 1 + dim]),
            data[:, 0],
            data[:, 1 : 1 + dim],
            data[:, 1 + dim : 1 + 2 * dim],
            data[:, 1 + 2 * dim :],
        )

    # -- JSON and JointTrajectory ------------------------------------------------------------------

    def to_dict(self) -> dict[str, Any]:
        """The samples as plain lists (``joint_names``, ``time``, ``positions``, …)."""
        return {
            "joint_names": list(self.joint_names),
            "time": self.times.tolist(),
            "positions": self.positions.tolist(),
            "velocities": self.velocities.tolist(),
            "accelerations": self.accelerations.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TrajectorySamples:
        """Inverse of :meth:`to_dict`."""
        names = tuple(data["joint_names"])
        dim = len(names)

        def arr(key: str) -> np.ndarray:
            return np.asarray(data[key], dtype=float).reshape(-1, dim)

        return cls(
            names,
            np.asarray(data["time"], dtype=float),
            arr("positions"),
            arr("velocities"),
            arr("accelerations"),
        )

    def to_joint_trajectory(self, frame_id: str = "") -> dict[str, Any]:
        """The samples as a ROS 2 ``trajectory_msgs/msg/JointTrajectory``-shaped mapping.

        ``time_from_start`` is a ``builtin_interfaces/msg/Duration`` (``sec``, ``nanosec``,
        rounded to the nanosecond); ``effort`` is empty. For ROS 1 rename them ``secs``/``nsecs``.
        """
        points = []
        for t, q, v, a in zip(self.times, self.positions, self.velocities, self.accelerations):
            ns = round(float(t) * 1e9)
            points.append(
                {
                    "positions": q.tolist(),
                    "velocities": v.tolist(),
                    "accelerations": a.tolist(),
                    "effort": [],
                    "time_from_start": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000},
                }
            )
        return {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id},
            "joint_names": list(self.joint_names),
            "points": points,
        }


# ----------------------------------------------------------------------------------------------
# the trajectory


@dataclass(frozen=True)
class BlendReport:
    """What happened at the corners of the path.

    Attributes
    ----------
    corners : int
        Interior waypoints where the path turns.
    blended : int
        Corners the executed curve rounds with a certified arc.
    shrunk : int
        Of those, arcs smaller than first tried (the first size failed the certificate).
    stopped : int
        Corners where no arc could be certified: the motion stops at the exact corner.
    unblendable : int
        Corners that reverse the direction (no arc possible: a stop too).
    rounds : int
        Certification rounds of the blend fallback.
    """

    corners: int = 0
    blended: int = 0
    shrunk: int = 0
    stopped: int = 0
    unblendable: int = 0
    rounds: int = 0

    def summary(self) -> str:
        """One line."""
        return (
            f"{self.corners} corners: {self.blended} blended ({self.shrunk} shrunk), "
            f"{self.stopped} stops where no blend certified, {self.unblendable} reversals"
        )


class Trajectory:
    """A timed, rest-to-rest motion along a (certified) blended curve.

    Built by :func:`~ompl_gcscert.trajectory.timing.time_parameterize`. Times are seconds from the
    start; positions rad or m, velocities rad/s or m/s, accelerations rad/s² or m/s².

    Attributes
    ----------
    curve : BlendedCurve
        The executed configuration-space curve.
    laws : tuple of TimeLaw
        One per section of the curve (stop to stop), in order.
    joint_names : tuple of str
    velocity_limits, acceleration_limits : ndarray
        The limits the trajectory was timed for (after ``vel_scale`` / ``acc_scale``).
    certificate : CurveCertificate or None
        The proof that the whole curve is collision-free (``None`` when timed without it, or
        read back from JSON: then ``certified`` keeps the recorded verdict).
    blends : BlendReport
    scene_name : str
    """

    def __init__(
        self,
        curve: BlendedCurve,
        laws: Sequence[TimeLaw],
        *,
        joint_names: Sequence[str],
        velocity_limits: np.ndarray,
        acceleration_limits: np.ndarray,
        certificate: Any = None,
        certified: bool | None = None,
        blends: BlendReport | None = None,
        scene_name: str = "",
    ) -> None:
        self.curve = curve
        self.laws = tuple(laws)
        self.joint_names = tuple(joint_names)
        if len(self.joint_names) != curve.dim:
            raise ValueError(f"{len(self.joint_names)} joint names for a {curve.dim}-D curve")
        self.velocity_limits = np.asarray(velocity_limits, dtype=float)
        self.acceleration_limits = np.asarray(acceleration_limits, dtype=float)
        self.certificate = certificate
        self._certified = certified
        self.blends = blends or BlendReport()
        self.scene_name = scene_name
        self._starts = np.concatenate([[0.0], np.cumsum([law.duration for law in self.laws])])
        self._sections = [curve.section_pieces(law.s[0], law.s[-1]) for law in self.laws]

    # -- facts -------------------------------------------------------------------------------------

    @property
    def duration(self) -> float:
        """Total time (s)."""
        return float(self._starts[-1])

    @property
    def dim(self) -> int:
        """Degrees of freedom."""
        return self.curve.dim

    @property
    def certified(self) -> bool:
        """Whether the whole executed curve carries a certificate."""
        if self.certificate is not None:
            return bool(self.certificate.certified)
        return bool(self._certified)

    @property
    def length(self) -> float:
        """Arc length of the executed curve (configuration units)."""
        return self.curve.length

    def __repr__(self) -> str:
        return (
            f"Trajectory({self.scene_name or 'scene'}, {self.duration:.3f} s, "
            f"{len(self.laws)} sections, certified={self.certified})"
        )

    # -- evaluation --------------------------------------------------------------------------------

    def _eval(self, t: Any) -> tuple[bool, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        scalar = np.ndim(t) == 0
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if not np.all(np.isfinite(t)):
            raise ValueError("times must be finite")
        t = np.clip(t, 0.0, self.duration)
        n = len(t)
        s, sd, sdd = np.zeros(n), np.zeros(n), np.zeros(n)
        k = np.clip(
            np.searchsorted(self._starts, t, side="right") - 1, 0, max(len(self.laws) - 1, 0)
        )
        secs = np.zeros(n, dtype=int) if not self.laws else k
        for j in np.unique(secs) if self.laws else ():
            m = secs == j
            s[m], sd[m], sdd[m] = self.laws[j].evaluate(t[m] - self._starts[j])
        return scalar, s, sd, sdd, secs

    def _derivatives(self, s: np.ndarray, secs: np.ndarray, order: int) -> np.ndarray:
        out = np.zeros((len(s), self.dim))
        if not self.laws:
            return self.curve.evaluate(s, order) if order == 0 else out
        for j in np.unique(secs):
            m = secs == j
            out[m] = self.curve.evaluate(s[m], order, pieces=self._sections[j])
        return out

    def path_position(self, t: Any) -> Any:
        """Arc length ``s(t)`` along the curve (configuration units)."""
        scalar, s, *_ = self._eval(t)
        return float(s[0]) if scalar else s

    def position(self, t: Any) -> np.ndarray:
        """Configuration at time(s) ``t``: (dim,) for a scalar, (n, dim) for an array."""
        scalar, s, _, _, secs = self._eval(t)
        q = self._derivatives(s, secs, 0)
        return q[0] if scalar else q

    def velocity(self, t: Any) -> np.ndarray:
        """Joint velocities ``c'(s) ṡ`` at time(s) ``t`` (rad/s or m/s)."""
        scalar, s, sd, _, secs = self._eval(t)
        v = self._derivatives(s, secs, 1) * sd[:, None]
        return v[0] if scalar else v

    def acceleration(self, t: Any) -> np.ndarray:
        """Joint accelerations ``c''(s) ṡ² + c'(s) s̈`` at time(s) ``t`` (rad/s² or m/s²)."""
        scalar, s, sd, sdd, secs = self._eval(t)
        a = (
            self._derivatives(s, secs, 2) * (sd**2)[:, None]
            + self._derivatives(s, secs, 1) * sdd[:, None]
        )
        return a[0] if scalar else a

    def times(self, rate: float = 100.0) -> np.ndarray:
        """Sample times at ``rate`` Hz, from 0 to the duration (which is always included)."""
        return sample_times(self.duration, rate)

    def positions(self, rate: float = 100.0) -> np.ndarray:
        """Configurations at :meth:`times` ``(rate)`` → (n, dim)."""
        return self.position(self.times(rate))

    def sample(self, rate: float = 100.0, times: Any = None) -> TrajectorySamples:
        """Positions, velocities and accelerations at ``rate`` Hz (or at the given ``times``)."""
        t = self.times(rate) if times is None else np.asarray(times, dtype=float)
        _, s, sd, sdd, secs = self._eval(t)
        d1 = self._derivatives(s, secs, 1)
        return TrajectorySamples(
            self.joint_names,
            np.atleast_1d(t).astype(float),
            self._derivatives(s, secs, 0),
            d1 * sd[:, None],
            self._derivatives(s, secs, 2) * (sd**2)[:, None] + d1 * sdd[:, None],
        )

    def limit_ratios(self, rate: float = 1000.0) -> tuple[float, float]:
        """Largest ``|q̇_i| / v_i`` and ``|q̈_i| / a_i`` over the samples at ``rate`` Hz."""
        smp = self.sample(rate)
        rv = float(np.max(np.abs(smp.velocities) / self.velocity_limits, initial=0.0))
        ra = float(np.max(np.abs(smp.accelerations) / self.acceleration_limits, initial=0.0))
        return rv, ra

    # -- exports ---------------------------------------------------------------------------------

    def to_joint_trajectory(self, rate: float = 100.0, frame_id: str = "") -> dict[str, Any]:
        """A ``trajectory_msgs/JointTrajectory``-shaped mapping of the samples at ``rate`` Hz."""
        return self.sample(rate).to_joint_trajectory(frame_id)

    def to_dict(self, rate: float = 100.0) -> dict[str, Any]:
        """Everything needed to rebuild the trajectory exactly, plus its samples at ``rate`` Hz."""
        return {
            "format": FORMAT,
            "scene": self.scene_name,
            "joint_names": list(self.joint_names),
            "duration": self.duration,
            "certified": self.certified,
            "clearance_queries": None if self.certificate is None else self.certificate.queries,
            "velocity_limits": self.velocity_limits.tolist(),
            "acceleration_limits": self.acceleration_limits.tolist(),
            "blends": self.blends.__dict__,
            "curve": {
                "waypoints": self.curve.waypoints.tolist(),
                "blend_sizes": self.curve.blends.tolist(),
            },
            "time_laws": [{"s": law.s.tolist(), "sd": law.sd.tolist()} for law in self.laws],
            "samples": {"rate": rate, **self.sample(rate).to_dict()},
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Trajectory:
        """Rebuild a trajectory from :meth:`to_dict` (the certificate itself is not stored)."""
        if data.get("format") != FORMAT:
            raise ValueError(f"not a trajectory of format {FORMAT!r}: {data.get('format')!r}")
        curve = BlendedCurve(data["curve"]["waypoints"], data["curve"]["blend_sizes"])
        return cls(
            curve,
            [TimeLaw(law["s"], law["sd"]) for law in data["time_laws"]],
            joint_names=data["joint_names"],
            velocity_limits=np.asarray(data["velocity_limits"], dtype=float),
            acceleration_limits=np.asarray(data["acceleration_limits"], dtype=float),
            certified=bool(data.get("certified", False)),
            blends=BlendReport(**data.get("blends", {})),
            scene_name=str(data.get("scene", "")),
        )

    @classmethod
    def from_json(cls, path: str | os.PathLike) -> Trajectory:
        """Read a trajectory written by :meth:`save` to a ``.json`` file."""
        return cls.from_dict(json.loads(Path(path).read_text()))

    def save(self, path: str | os.PathLike, rate: float = 100.0) -> Path:
        """Write ``.json`` (exact trajectory + samples) or ``.csv`` (samples at ``rate`` Hz)."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".json", ".csv"):
            raise ValueError(f"trajectory file must end in .json or .csv, got {path.name!r}")
        path.parent.mkdir(parents=True, exist_ok=True)
        if suffix == ".csv":
            self.sample(rate).to_csv(path)
        else:
            path.write_text(json.dumps(self.to_dict(rate)))
        return path
