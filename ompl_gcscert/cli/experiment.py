"""``gcscert experiment NAME``: the paper's experiments on our scenes, each writing JSON + markdown.

    gcscert experiment contamination
    gcscert experiment answers --scene bimanual_shelf [--limit N --time 60]
    gcscert experiment head-to-head --scene bimanual_shelf --seeds 0 1 2
    gcscert experiment sampling --scene panda_shelf --runs 5 --time 10
    gcscert experiment remedies --scene panda_shelf [--strict-scene klink:k=5 --strict-seeds 20]
    gcscert experiment aerial [--worlds 0 1 --limit 3 --time 5 --reference-time 30 --jobs 1]
    gcscert experiment sos-regions [--scene klink:k=2 --queries 30 --time 5]
    gcscert experiment carried [--scene panda_bottle --limit 6 --time 30 --reference-time 30 --no-handover]

Every one takes ``--scheduler ADDRESS`` (run on a dask cluster, docs/cluster.md) and ``--resume``
(keep what an interrupted run of the same command finished in ``--out``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .benchmark import add_cluster_options, job_executor, resume_hint
from .common import Command, check_positive

__all__ = ["COMMANDS", "EXPERIMENTS", "cmd_experiment"]

#: Experiment name → what it measures (``--help``).
EXPERIMENTS = {
    "contamination": "interface contamination of the shipped libraries and the k-link dimension law",
    "answers": "GCS* answers on a library's grasp queries, judged by verify_path",
    "head-to-head": "CertifiedGCS against GCS* (and Drake's GCS) on a scene's task queries",
    "sampling": "share of certified answers of the sampling planners beside CertifiedGCS",
    "remedies": "library-level remedies: uniform erosion and a stricter acceptance contract",
    "aerial": "the twelve aerial worlds: library audit and every planner arm on each world's queries",
    "sos-regions": "C-IRIS (sums-of-squares certified regions, needs pydrake) against ours, same seeds",
    "carried": "a carried bottle: reference penetration (bottle / robot) and certified answers, and a handover",
}


def configure_experiment(p: argparse.ArgumentParser) -> None:
    """Options of ``gcscert experiment``."""
    p.add_argument("name", choices=list(EXPERIMENTS), help="; ".join(f"{k}: {v}" for k, v in EXPERIMENTS.items()))
    p.add_argument("--scene", default=None, help="scene (default: the experiment's own)")
    p.add_argument("--library", default=None, help="library name of the scene (default: its default library)")
    p.add_argument("--out", type=Path, default=None, help="output folder (default results/<name>)")
    p.add_argument("--samples", type=int, default=2000, help="audit samples (default 2000)")
    p.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2], help="head-to-head: planner seeds")
    p.add_argument("--runs", type=int, default=None, help="runs per query and planner (sampling: default 5; aerial: 1)")
    p.add_argument("--time", type=float, default=None, help="time limit per run in s (default: the experiment's)")
    p.add_argument("--limit", type=int, default=None, help="at most this many queries")
    p.add_argument("--no-answers", action="store_true", help="contamination: skip the k-link reference answers")
    p.add_argument("--certified-time", type=float, default=None,
                   help="head-to-head: seconds per CertifiedGCS run (default: --time)")
    p.add_argument("--reuse-reference", action="store_true",
                   help="head-to-head: run CertifiedGCS only, with the GCS* and Drake runs already in --out")
    p.add_argument("--strict-scene", default="klink:k=7", help="remedies: scene of the stricter rebuild ('none' skips)")
    p.add_argument("--strict-seeds", type=int, default=60, help="remedies: random seeds of the stricter rebuild")
    p.add_argument("--worlds", type=int, nargs="*", default=None, help="aerial: worlds to run (default 0..11)")
    p.add_argument("--reference-time", type=float, default=30.0,
                   help="aerial, carried: seconds per run of the reference arms (GCS*, Drake; default 30)")
    p.add_argument("--queries", type=int, default=30, help="sos-regions: random queries (default 30)")
    p.add_argument("--no-handover", action="store_true", help="carried: skip the handover task")
    p.add_argument("--jobs", type=int, default=None,
                   help="Benchmark jobs at once (default: one per core; not with --scheduler)")
    add_cluster_options(p)


def cmd_experiment(args: argparse.Namespace) -> int:
    """Run one of the paper's experiments; print its table and where its JSON and markdown are."""
    from ..harness import experiments as E
    from ..progress import Progress

    check_positive(args, "runs", "time", "limit", "certified_time", "strict_seeds", "reference_time", "queries",
                   "jobs")
    check_positive(args, "samples", allow_zero=True)
    out = args.out or Path("results") / args.name.replace("-", "_")
    ex, client = job_executor(args)
    cluster = {"executor": ex, "resume": args.resume}
    try:
        if args.name == "contamination":
            if client is not None or args.resume:
                print("contamination: runs here and from the start (its audits take minutes); "
                      "--scheduler and --resume do not apply")
            data = E.contamination(out, samples=args.samples, answers=not args.no_answers)
        elif args.name == "answers":
            data = E.answer_failure(args.scene or "bimanual_shelf", args.library, out, timeout=args.time or 60.0,
                                    limit=args.limit, progress=Progress(1, "queries"), **cluster)
        elif args.name == "head-to-head":
            data = E.head_to_head(args.scene or "bimanual_shelf", args.library, out, seeds=args.seeds,
                                  time_limit=args.time or 60.0, limit=args.limit, progress=Progress(1, "jobs"),
                                  certified_time=args.certified_time, reuse_reference=args.reuse_reference,
                                  **cluster)
        elif args.name == "sampling":
            data = E.sampling_planners(args.scene or "panda_shelf", args.library, out, runs=args.runs or 5,
                                       time_limit=args.time or 10.0, limit=args.limit, progress=Progress(1, "jobs"),
                                       **cluster)
        elif args.name == "aerial":
            from ..harness.aerial import WORLDS

            data = E.aerial(out, worlds=tuple(args.worlds) if args.worlds else WORLDS, samples=args.samples,
                            limit=args.limit or 3, time_limit=args.time or 5.0,
                            reference_time=args.reference_time, runs=args.runs or 1,
                            progress=Progress(1, "jobs"), **cluster)
        elif args.name == "sos-regions":
            if client is not None or args.resume:
                print("sos-regions: runs here and from the start (its region programs run in this "
                      "process); --scheduler and --resume do not apply")
            data = E.sos_regions(out, scene_name=args.scene or "klink:k=2", samples=args.samples,
                                 queries=args.queries, time_limit=args.time or 5.0)
        elif args.name == "carried":
            from ..harness.carried import CARRIED_SCENES

            if client is not None or args.resume:
                print("carried: runs here and from the start (its planners run in this process); "
                      "--scheduler and --resume do not apply")
            data = E.carried(out, scenes=(args.scene,) if args.scene else CARRIED_SCENES,
                             limit=args.limit or 6, time_limit=args.time or 30.0,
                             reference_time=args.reference_time, handover=not args.no_handover)
        else:
            data = E.remedies(args.scene or "panda_shelf", args.library, out, samples=args.samples,
                              strict_scene=None if args.strict_scene == "none" else args.strict_scene,
                              strict_seeds=args.strict_seeds, **cluster)
    except KeyboardInterrupt:
        print(resume_hint(out), file=sys.stderr)
        raise
    finally:
        if client is not None:
            client.close()
        elif ex is not None:
            ex.shutdown()
    print(Path(data["files"]["markdown"]).read_text())
    print(json.dumps(data["files"]))
    return 0


COMMANDS = (Command("experiment", "run one of the paper's experiments (JSON + markdown under results/)",
                    configure_experiment, cmd_experiment),)
