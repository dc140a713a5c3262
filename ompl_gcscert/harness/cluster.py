"""Jobs on any executor or a dask cluster: fan-out with retries, the resume store, the code version.

The client submits every job, takes each result as it arrives, and alone writes files: on a
cluster without a shared filesystem a job's outputs come back through its future. A job whose
executor fails it (its worker died, the connection broke) is submitted again, up to ``retries``
times; one that a worker refuses (:class:`JobRefused`: another scene, library or code) stops the
sweep with the worker's reason. Finished jobs are kept in a :class:`ResultStore` under a key
that hashes the job's specification and :func:`code_version`, so an interrupted sweep resumes
with the jobs it lacks.
"""

from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, CancelledError, Executor, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .records import json_default

__all__ = [
    "JobRefused",
    "Lost",
    "ResultStore",
    "as_executor",
    "code_version",
    "connect",
    "fan_out",
    "file_hash",
    "host",
    "is_dask_client",
    "job_key",
    "library_file",
    "run_tasks",
    "share",
    "worker_inputs",
]

log = logging.getLogger("ompl_gcscert")

#: The package's source folder (its ``.py`` files make the code version).
PACKAGE_DIR = Path(__file__).resolve().parents[1]


class JobRefused(ValueError):
    """A worker cannot run a job as specified (other scene files, library or code): the sweep
    stops with this message, naming the worker."""


@dataclass(frozen=True)
class Lost:
    """A job the executor failed ``attempts`` times (its worker died, its connection broke)."""

    error: str
    attempts: int


@functools.cache
def code_version() -> str:
    """``<package version>+<first 12 hex digits of the SHA-256 of the package's .py files>``.

    Two machines with this same string run the same code (an edited source file changes it).
    """
    from .. import __version__

    h = hashlib.sha256()
    for p in sorted(PACKAGE_DIR.rglob("*.py")):
        h.update(p.relative_to(PACKAGE_DIR).as_posix().encode() + b"\0")
        h.update(p.read_bytes())
    return f"{__version__}+{h.hexdigest()[:12]}"


def file_hash(path: str | os.PathLike) -> str:
    """SHA-256 (hex) of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def job_key(payload: Any) -> str:
    """The key of a job: SHA-256 (24 hex digits) of its JSON form (sorted keys).

    ``payload`` must hold everything that decides the job's result, the code version included,
    and nothing that does not (output folders).
    """
    text = json.dumps(payload, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:24]


class ResultStore:
    """Finished jobs of a sweep, one JSON file each (``<folder>/<name>.json``), for ``--resume``.

    Each file holds the job's key and its payload; :meth:`get` returns the payload only when the
    key matches (same specification, same code), so a stale file is never taken.
    """

    def __init__(self, folder: str | os.PathLike) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def path(self, name: str) -> Path:
        """File of the job ``name``."""
        return self.folder / f"{name}.json"

    def get(self, name: str, key: str) -> dict[str, Any] | None:
        """The stored payload of ``name`` if it was stored under ``key``, else ``None``."""
        p = self.path(name)
        if not p.is_file():
            return None
        try:
            data = json.loads(p.read_text())
        except (OSError, ValueError):
            return None  # a file cut short by an interruption: run the job again
        return data if isinstance(data, dict) and data.get("key") == key else None

    def put(self, name: str, key: str, payload: dict[str, Any]) -> Path:
        """Store ``payload`` under ``key`` (written to a temporary file, then renamed)."""
        p = self.path(name)
        tmp = p.with_suffix(".json.tmp")
        tmp.write_text(json.dumps({**payload, "key": key}, default=json_default))
        os.replace(tmp, p)
        return p


# ----------------------------------------------------------------------------------------------
# executors


def is_dask_client(obj: Any) -> bool:
    """Whether ``obj`` is a ``dask.distributed.Client`` (without importing dask)."""
    return type(obj).__name__ == "Client" and type(obj).__module__.startswith("distributed")


def connect(address: str, timeout: float = 30.0) -> Any:
    """A ``dask.distributed.Client`` of the scheduler at ``address`` (``tcp://host:8786``).

    ``ValueError`` with what to do when dask is missing or the scheduler cannot be reached.
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise ValueError(
            "--scheduler needs dask.distributed: pip install 'ompl_gcscert[cluster]' (or 'dask[distributed]')"
        ) from None
    try:
        return Client(address, timeout=timeout)
    except (OSError, TimeoutError, ValueError) as exc:
        raise ValueError(f"cannot reach the dask scheduler at {address}: {exc}") from None


def as_executor(executor: Any) -> Executor | None:
    """A ``concurrent.futures.Executor`` for ``executor``: itself, or for a dask ``Client`` its
    executor with ``pure=False`` (a job submitted again is run again, not looked up)."""
    if is_dask_client(executor):
        return executor.get_executor(pure=False)
    return executor


def share(executor: Any, data: bytes) -> Any:
    """``data`` as a job argument: scattered to every worker once for a dask ``Client`` (a
    future the workers resolve), else the bytes themselves."""
    if is_dask_client(executor):
        return executor.scatter(data, broadcast=True, hash=False)
    return data


# ----------------------------------------------------------------------------------------------
# fan-out


def fan_out(
    fn: Callable[..., Any],
    items: Sequence[Any],
    executor: Executor,
    *,
    args: Sequence[Any] = (),
    retries: int = 2,
    on_result: Callable[[int, Any], None] | None = None,
) -> list[Any]:
    """``fn(item, *args)`` for every item on ``executor``; the results in the order of ``items``.

    Results are handed to ``on_result(index, result)`` as they arrive. A call that raises
    :class:`JobRefused` stops everything (the others are cancelled) and the exception goes to the
    caller; any other exception (a lost worker, a broken connection) submits the call again, at
    most ``retries`` times, after which its result is a :class:`Lost`. An interruption
    (``KeyboardInterrupt``) cancels what has not run and is raised again.
    """
    results: list[Any] = [None] * len(items)
    attempts = [0] * len(items)
    pending: dict[Future, int] = {}

    def submit(i: int) -> None:
        attempts[i] += 1
        pending[executor.submit(fn, items[i], *args)] = i

    try:
        for i in range(len(items)):
            submit(i)
        while pending:
            done, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for fut in done:
                i = pending.pop(fut)
                try:
                    res = fut.result()
                except JobRefused:
                    raise
                except (Exception, CancelledError) as exc:  # noqa: BLE001 - the executor's failure
                    reason = f"{type(exc).__name__}: {exc}"
                    if attempts[i] <= retries:
                        log.warning(
                            "job %d failed on its executor (%s); submitted again", i, reason
                        )
                        try:
                            submit(i)
                            continue
                        except Exception as sub:  # noqa: BLE001 - a dead executor takes no jobs
                            reason += f"; could not submit again: {sub}"
                    res = Lost(reason, attempts[i])
                results[i] = res
                if on_result is not None:
                    on_result(i, res)
    except BaseException:
        for fut in pending:
            fut.cancel()
        raise
    return results


def run_tasks(
    fn: Callable[..., dict[str, Any]],
    items: Sequence[Any],
    *,
    names: Sequence[str],
    keys: Sequence[str],
    executor: Any = None,
    store: ResultStore | None = None,
    resume: bool = False,
    args: Sequence[Any] = (),
    retries: int = 2,
    progress: Callable[..., None] | None = None,
) -> list[dict[str, Any] | Lost]:
    """``fn(item, *args)`` (a JSON-able dict) for every item; in this process when ``executor``
    is ``None``, else on it (any executor, or a dask ``Client``).

    Each finished result is put in ``store`` under ``names[i]`` and ``keys[i]`` (which must hash
    everything that decides it, :func:`code_version` included); with ``resume`` the stored ones
    are taken instead of run. ``progress(done, total, failed=, kept=)`` follows them.
    """
    from ..progress import Progress

    results: list[Any] = [None] * len(items)
    if resume and store is not None:
        for i in range(len(items)):
            kept = store.get(names[i], keys[i])
            if kept is not None:
                results[i] = {k: v for k, v in kept.items() if k != "key"}
    todo = [i for i, r in enumerate(results) if r is None]
    n_kept, done, failed = len(items) - len(todo), len(items) - len(todo), 0

    def tick() -> None:
        if isinstance(progress, Progress):
            progress(done, len(items), failed=failed, kept=n_kept)
        elif progress is not None:
            progress(done, len(items))

    def on_result(j: int, res: Any) -> None:
        nonlocal done, failed
        i = todo[j]
        results[i] = res
        done += 1
        if isinstance(res, Lost):
            failed += 1
        elif store is not None:
            store.put(names[i], keys[i], res)
        tick()

    if n_kept:
        tick()
    if executor is None:  # here, one after the other: an exception is this process's own
        for j, i in enumerate(todo):
            on_result(j, fn(items[i], *args))
    else:
        jobs = [items[i] for i in todo]
        fan_out(fn, jobs, as_executor(executor), args=args, retries=retries, on_result=on_result)
    return results


# ----------------------------------------------------------------------------------------------
# on a worker: the scene and the library of a task, loaded once per process


def library_file(path: str, sha256: str, scene: Any) -> str:
    """A region library on this machine: ``path`` itself, else the file of that name in the
    scene's library folder here, when its bytes hash to ``sha256`` (empty: ``path`` as it is).

    :class:`JobRefused` when neither holds that library.
    """
    if not sha256:
        return path
    tried = [Path(path)]
    if getattr(scene, "library_dir", None) is not None:
        tried.append(scene.library_dir / Path(path).name)
    for cand in tried:
        if cand.is_file() and file_hash(cand) == sha256:
            return str(cand)
    where = " or ".join(map(str, dict.fromkeys(tried)))
    raise JobRefused(
        f"region library {Path(path).name} (sha256 {sha256[:12]}…) is not at {where}: copy it "
        "there, or run through a dask Client (--scheduler), which ships it"
    )


_LOADED: dict[tuple[str, str, str], tuple[Any, Any]] = {}


def worker_inputs(
    scene: Any, library: str | None, library_hash: str = "", shipped: bytes | None = None
) -> tuple[Any, Any]:
    """``(scene, library)`` of a task on this process, loaded once and kept.

    ``scene`` is a :class:`~ompl_gcscert.scene.identity.SceneIdentity`; ``library`` the client's
    path (``None``: no library), found as :func:`library_file` says or written from the
    ``shipped`` bytes. :class:`JobRefused` names this machine when either differs.
    """
    import tempfile

    from ..regions.library import RegionLibrary
    from ..scene.identity import SceneMismatch

    key = (scene.reference, scene.geometry_hash, library_hash or str(library))
    if key not in _LOADED:
        try:
            sc = scene.load()
            lib = None
            if library and shipped is not None:
                with tempfile.TemporaryDirectory(prefix="gcscert-lib-") as tmp:
                    p = Path(tmp) / Path(library).name
                    p.write_bytes(shipped)
                    lib = RegionLibrary.load(p, sc)
            elif library:
                lib = RegionLibrary.load(library_file(library, library_hash, sc), sc)
        except (SceneMismatch, JobRefused) as exc:
            raise JobRefused(f"{host()}: {exc}") from None
        _LOADED[key] = (sc, lib)
    return _LOADED[key]


def host() -> str:
    """This machine and, inside a dask worker, the worker's address (for messages)."""
    import socket
    import sys

    name = socket.gethostname()
    if "distributed" in sys.modules:
        try:
            from distributed import get_worker

            return f"worker {get_worker().address} ({name})"
        except (ImportError, ValueError):
            pass
    return f"host {name}"
