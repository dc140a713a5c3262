"""The paper's experiments on our scenes, each writing JSON + markdown under results/.

Run one:  .venv/bin/python benchmarks/experiments.py contamination
          .venv/bin/python benchmarks/experiments.py answers --scene bimanual_shelf [--limit N --time 60]
          .venv/bin/python benchmarks/experiments.py head-to-head --scene bimanual_shelf --seeds 0 1 2
          .venv/bin/python benchmarks/experiments.py sampling --scene panda_shelf --runs 5 --time 10
          .venv/bin/python benchmarks/experiments.py remedies --scene panda_shelf [--strict-scene klink:k=5 --strict-seeds 20]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from ompl_gcscert.harness import experiments as E
from ompl_gcscert.progress import Progress


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("experiment", choices=["contamination", "answers", "head-to-head", "sampling", "remedies"])
    ap.add_argument("--scene", default=None)
    ap.add_argument("--library", default=None)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--limit", type=int, default=None, help="at most this many queries")
    ap.add_argument("--no-answers", action="store_true", help="contamination: skip the k-link reference answers")
    ap.add_argument("--certified-time", type=float, default=None,
                    help="head-to-head: seconds per CertifiedGCS run (default: --time)")
    ap.add_argument("--reuse-reference", action="store_true",
                    help="head-to-head: run CertifiedGCS only, with the GCS* and Drake runs already in --out")
    ap.add_argument("--strict-scene", default="klink:k=7", help="remedies: scene of the stricter rebuild ('none' skips)")
    ap.add_argument("--strict-seeds", type=int, default=60, help="remedies: random seeds of the stricter rebuild")
    a = ap.parse_args()
    out = a.out or Path("results") / a.experiment.replace("-", "_")
    if a.experiment == "contamination":
        data = E.contamination(out, samples=a.samples, answers=not a.no_answers)
    elif a.experiment == "answers":
        data = E.answer_failure(a.scene or "bimanual_shelf", a.library, out, timeout=a.time or 60.0, limit=a.limit)
    elif a.experiment == "head-to-head":
        try:
            data = E.head_to_head(a.scene or "bimanual_shelf", a.library, out, seeds=a.seeds, time_limit=a.time or 60.0,
                                  limit=a.limit, progress=Progress(1, "jobs"), certified_time=a.certified_time,
                                  reuse_reference=a.reuse_reference)
        except ValueError as exc:
            raise SystemExit(f"error: {exc}") from None
    elif a.experiment == "sampling":
        data = E.sampling_planners(a.scene or "panda_shelf", a.library, out, runs=a.runs, time_limit=a.time or 10.0,
                                   limit=a.limit, progress=Progress(1, "jobs"))
    else:
        data = E.remedies(a.scene or "panda_shelf", a.library, out, samples=a.samples,
                          strict_scene=None if a.strict_scene == "none" else a.strict_scene, strict_seeds=a.strict_seeds)
    print(Path(data["files"]["markdown"]).read_text())
    print(json.dumps(data["files"]))


if __name__ == "__main__":
    main()
