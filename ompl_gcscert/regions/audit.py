"""How sound is a region library? Uniform samples on interfaces and in regions against the oracle.

The paper's instrument: interface contamination (the share of uniform interface samples in
collision) is what paths crossing between regions meet; the volume statistic (uniform samples in
the regions) is what the generator's acceptance test controls. The two differ, and the first grows
with dimension.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .library import RegionLibrary


@dataclass(frozen=True)
class AuditRow:
    """Samples and colliding samples of one interface or region."""

    index: int
    samples: int
    colliding: int
    regions: tuple[int, ...] = ()
    kind: str = ""

    @property
    def contamination(self) -> float:
        """Colliding share of the samples (0..1); 0 without samples."""
        return self.colliding / self.samples if self.samples else 0.0


@dataclass(frozen=True)
class AuditReport:
    """Interface and volume statistics of a library (shares in 0..1)."""

    scene: str
    regions: int
    interfaces: int
    interface_samples: int
    interface_colliding: int
    volume_samples: int
    volume_colliding: int
    per_interface: list[AuditRow] = field(repr=False)
    per_region: list[AuditRow] = field(repr=False)  # over the interfaces touching the region
    per_region_volume: list[AuditRow] = field(repr=False)
    seed: int = 0

    @property
    def interface_contamination(self) -> float:
        """Colliding share of all interface samples."""
        return self.interface_colliding / self.interface_samples if self.interface_samples else 0.0

    @property
    def volume_contamination(self) -> float:
        """Colliding share of all volume samples."""
        return self.volume_colliding / self.volume_samples if self.volume_samples else 0.0

    def to_json(self) -> dict[str, Any]:
        """Plain data for JSON files."""
        out = asdict(self)
        out["interface_contamination"] = self.interface_contamination
        out["volume_contamination"] = self.volume_contamination
        return out

    def table(self, worst: int = 10) -> str:
        """A text table: totals, then the most contaminated interfaces and regions."""
        lines = [
            f"library audit: scene {self.scene}, {self.regions} regions, {self.interfaces} interfaces (seed {self.seed})",
            f"  interface samples: {self.interface_colliding} / {self.interface_samples} in collision "
            f"({100 * self.interface_contamination:.2f} %)",
            f"  volume samples:    {self.volume_colliding} / {self.volume_samples} in collision "
            f"({100 * self.volume_contamination:.2f} %)",
        ]
        bad = sorted((r for r in self.per_interface if r.colliding), key=lambda r: -r.contamination)[:worst]
        if bad:
            lines.append(f"  {'interface':>9s} {'regions':>11s} {'kind':>7s} {'samples':>7s} {'colliding':>9s} {'share':>7s}")
            for r in bad:
                lines.append(
                    f"  {r.index:9d} {str(r.regions):>11s} {r.kind:>7s} {r.samples:7d} {r.colliding:9d} "
                    f"{100 * r.contamination:6.1f}%"
                )
        badr = sorted((r for r in self.per_region if r.colliding), key=lambda r: -r.contamination)[:worst]
        if badr:
            lines.append(f"  {'region':>9s} {'samples':>7s} {'colliding':>9s} {'share':>7s}  (interface samples)")
            for r in badr:
                lines.append(f"  {r.index:9d} {r.samples:7d} {r.colliding:9d} {100 * r.contamination:6.1f}%")
        return "\n".join(lines)


def _spread(total: int, parts: int) -> np.ndarray:
    """``total`` samples over ``parts`` items as evenly as possible (the first get the remainder)."""
    if parts == 0:
        return np.zeros(0, dtype=int)
    base = np.full(parts, total // parts, dtype=int)
    base[: total % parts] += 1
    return base


def audit_library(
    library: RegionLibrary,
    scene: Any,
    samples: int = 2000,
    *,
    volume_samples: int | None = None,
    rng: np.random.Generator | int | None = 0,
) -> AuditReport:
    """Audit ``library`` on ``scene``: ``samples`` uniform interface samples spread evenly over the
    interfaces (one each on a random subset when there are more interfaces than samples), and
    ``volume_samples`` (default: the same number) spread evenly over the regions."""
    if samples < 0:
        raise ValueError("samples must be >= 0")
    if scene.dim != library.dim:
        raise ValueError(f"library has dimension {library.dim}, scene {scene.name!r} has {scene.dim}")
    seed = rng if isinstance(rng, int) else 0
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(seed)
    volume_samples = samples if volume_samples is None else volume_samples

    per_if = []
    touching = [[0, 0] for _ in library.regions]
    n_if = len(library.interfaces)
    if 0 < samples < n_if:  # fewer samples than interfaces: one each on a random subset
        if_counts = np.zeros(n_if, dtype=int)
        if_counts[gen.choice(n_if, samples, replace=False)] = 1
    else:
        if_counts = _spread(samples, n_if)
    for k, (F, n) in enumerate(zip(library.interfaces, if_counts)):
        bad = 0
        if n:
            X = F.polytope.sample("area", int(n), gen)
            bad = int(n - scene.is_valid_batch(X, check=False).sum())
        per_if.append(AuditRow(k, int(n), bad, (F.u, F.v), F.kind))
        for r in (F.u, F.v):
            touching[r][0] += int(n)
            touching[r][1] += bad
    per_region = [AuditRow(i, s, c) for i, (s, c) in enumerate(touching)]
    per_vol = []
    for i, (P, n) in enumerate(zip(library.regions, _spread(volume_samples, len(library.regions)))):
        bad = 0
        if n:
            X = P.sample("area", int(n), gen)
            bad = int(n - scene.is_valid_batch(X, check=False).sum())
        per_vol.append(AuditRow(i, int(n), bad))
    return AuditReport(
        scene=str(library.meta.get("scene", scene.name)),
        regions=library.num_regions,
        interfaces=len(library.interfaces),
        interface_samples=sum(r.samples for r in per_if),
        interface_colliding=sum(r.colliding for r in per_if),
        volume_samples=sum(r.samples for r in per_vol),
        volume_colliding=sum(r.colliding for r in per_vol),
        per_interface=per_if,
        per_region=per_region,
        per_region_volume=per_vol,
        seed=seed,
    )


def write_report(report: AuditReport, path: str | Path) -> Path:
    """Write the report as JSON."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report.to_json(), indent=1) + "\n")
    return path
