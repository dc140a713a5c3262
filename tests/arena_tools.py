"""OMPL's own log → database converter, and database comparison, for the tests that check ours.

The reference is ``ompl_benchmark_statistics.py``. The 1.7.0 wheel lacks it; the 2.0.1 wheel
carries it as pure Python (``ompl/ompl_benchmark_statistics.py`` + ``ompl/_benchmark_statistics.py``),
whose conversion functions (``readBenchmarkLog``, ``computeViews`` and their helpers) have the
same syntax tree as the 1.7.0 tag's standalone ``scripts/ompl_benchmark_statistics.py``
(compared with ``ast.dump``; only quoting and line breaks differ). It imports ``ompl.tools``,
whose compiled part is guarded by ``except ModuleNotFoundError``, so the wheel's ``ompl/*.py``
files alone, put first on ``PYTHONPATH``, run it: no shim is needed.
"""

from __future__ import annotations

import os
import sqlite3
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

__all__ = ["assert_same_db", "db_rows", "dump_db", "fetch_ompl_script", "run_ompl_script"]


def script_env(pkg: Path) -> dict[str, str]:
    """The environment that runs the wheel's ``ompl`` package from ``pkg`` (not our 1.7.0)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(pkg), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    return env


def fetch_ompl_script(root: Path) -> Path:
    """A folder holding the 2.0.1 wheel's ``ompl/*.py`` (downloaded into ``root``); skips the
    test when it cannot be had."""
    try:
        subprocess.run(
            [sys.executable, "-m", "pip", "download", "--no-deps", "--only-binary=:all:",
             "--disable-pip-version-check", "-q", "ompl==2.0.1", "-d", str(root / "dl")],
            check=True, timeout=180, capture_output=True,
        )  # fmt: skip
        (wheel,) = (root / "dl").glob("ompl-2.0.1-*.whl")
        pkg = root / "pkg"
        with zipfile.ZipFile(wheel) as zf:
            names = [n for n in zf.namelist() if n.startswith("ompl/") and n.count("/") == 1]
            zf.extractall(pkg, [n for n in names if n.endswith(".py")])
    except (OSError, ValueError, subprocess.SubprocessError, zipfile.BadZipFile) as e:
        pytest.skip(f"OMPL's benchmark script is not available: {e}")
    if not (pkg / "ompl" / "ompl_benchmark_statistics.py").is_file():
        pytest.skip("the ompl 2.0.1 wheel has no ompl_benchmark_statistics.py")
    check = subprocess.run(
        [sys.executable, "-c", "import ompl.tools, ompl; print(ompl.__file__)"],
        env=script_env(pkg), capture_output=True, text=True, timeout=60, check=False,
    )  # fmt: skip
    assert check.returncode == 0, check.stderr
    assert Path(check.stdout.strip()).is_relative_to(pkg), check.stdout  # not our 1.7.0 ompl
    return pkg


def run_ompl_script(pkg: Path, logs: list[Path], db: Path) -> None:
    """``ompl_benchmark_statistics.py LOG... -d DB`` with the script in ``pkg``."""
    proc = subprocess.run(
        [sys.executable, "-m", "ompl.ompl_benchmark_statistics", *map(str, logs), "-d", str(db)],
        env=script_env(pkg), cwd=db.parent, capture_output=True, text=True, timeout=60,
        check=False,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr


def db_rows(db: Path, sql: str, args: tuple = ()) -> list[tuple]:
    """The rows of one query on database ``db``."""
    with sqlite3.connect(db) as conn:
        return conn.execute(sql, args).fetchall()


def _norm(value: object) -> object:
    """Storage class and value; floats to 12 significant digits (formatting may differ)."""
    if isinstance(value, float):
        return ("real", float(f"{value:.12g}"))
    return (type(value).__name__, value)


def dump_db(db: Path, skip: tuple[str, ...] = ()) -> dict[str, object]:
    """Schema (objects, columns with types, keys) and contents of every table and view (but the
    tables in ``skip``)."""
    out: dict[str, object] = {}
    objects = db_rows(db, "SELECT type, name FROM sqlite_master ORDER BY type, name")
    out["objects"] = objects
    for kind, name in objects:
        if kind not in ("table", "view") or name == "sqlite_sequence" or name in skip:
            continue
        out[f"{name}.columns"] = db_rows(db, f'PRAGMA table_info("{name}")')
        order = "ORDER BY rowid" if kind == "table" else ""
        raw = db_rows(db, f'SELECT * FROM "{name}" {order}')
        rows = [tuple(_norm(v) for v in row) for row in raw]
        out[f"{name}.rows"] = rows if kind == "table" else sorted(rows, key=repr)  # ties: any order
    return out


def assert_same_db(ours: dict[str, object], theirs: dict[str, object]) -> None:
    """Two :func:`dump_db` results are equal, table by table."""
    assert ours.keys() == theirs.keys()
    for key, value in ours.items():
        assert value == theirs[key], key
