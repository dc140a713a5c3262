"""OMPL benchmark logs -> the SQLite database that Planner Arena reads.

``ompl::tools::Benchmark::saveResultsToFile`` writes a line-oriented text log. OMPL ships a script
(``ompl_benchmark_statistics.py``) that turns such logs into an SQLite database; the ``ompl==1.7.0``
wheel does not contain it, so this module provides its own parser and writer.

The database has the layout the script produces (checked against it in ``tests/harness/test_arena.py``):

* ``experiments`` -- one row per log; experiment parameters become extra columns,
* ``plannerConfigs`` -- one row per distinct (planner name, settings text),
* ``runs`` -- one row per run; every run property becomes a column (``"best cost REAL"`` ->
  ``best_cost REAL``), added with ``ALTER TABLE`` when a log brings a new one,
* ``progress`` -- anytime samples keyed by ``(runid, time)``,
* ``enums`` -- ``(name, value, description)``, e.g. the planner status codes,
* views ``bestPlannerConfigsPerExperiment`` and ``bestPlannerConfigs``.

Deliberate differences from the script (all in cases where the script loses or garbles data):

* experiment names and host names keep their spaces (the script keeps only the last word);
* an experiment parameter value may contain ``" = "`` (the script cuts it there);
* non-finite numbers (``nan``, ``-nan``, ``inf``, ``-inf``) in numeric columns become NULL; the
  script does this for ``nan`` and ``inf`` only and stores the other spellings as text;
* ``true``/``false`` in BOOLEAN columns are stored as 1/0 (the script stores the text);
* column names are always quoted, so property names that are SQL keywords or contain ``-`` work
  (the script's unquoted ``ALTER TABLE`` fails on them); SQLite's stored DDL text therefore shows
  quotes around added columns, the columns themselves are the same;
* the whole conversion is one transaction and every log is parsed before the database is
  touched: a malformed log raises :class:`LogFormatError` (a ``ValueError`` naming file and line)
  and leaves an existing database as it was;
* the views are created only when ``runs`` has ``solved`` and ``time`` columns (they would fail
  on use otherwise). Their content is the script's: per planner name, the configuration with the
  *lowest* mean ``solved`` is reported (``MIN(avg_solved)``), which is how OMPL defines them.

MoveIt's log dialect (the script's ``--moveit``) and the MySQL dump (``-m``) are not supported.

:func:`merge_logs` joins the logs of planners that ran in separate processes on one query into
the one log (one experiment) that a single ``ot.Benchmark`` would have written.
"""

from __future__ import annotations

import math
import numbers
import os
import re
import sqlite3
import tempfile
import warnings
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TypeAlias

__all__ = [
    "PROPERTY_TYPES",
    "BenchmarkLog",
    "Experiment",
    "ExperimentParameter",
    "LogFormatError",
    "PlannerLog",
    "Property",
    "Value",
    "insert_progress",
    "logs_to_sqlite",
    "merge_logs",
    "read_log",
]

PROPERTY_TYPES = frozenset({"INTEGER", "REAL", "BOOLEAN", "ENUM", "STRING"})
_TYPE_WORD = re.compile(r"^[A-Z][A-Z0-9_]*$")


def _known_type(type_: str) -> bool:
    """OMPL's five types, or another SQL type word (BIT* logs ``best cost DOUBLE``)."""
    return type_ in PROPERTY_TYPES or bool(_TYPE_WORD.match(type_))


def _parse_type(type_: str) -> str:
    """The type whose parsing rules apply: one of OMPL's five, by SQLite's affinity rules."""
    if type_ in PROPERTY_TYPES:
        return type_
    if "INT" in type_:
        return "INTEGER"
    if any(w in type_ for w in ("CHAR", "CLOB", "TEXT")):
        return "STRING"
    return "REAL"  # REAL, FLOAT, DOUBLE and numeric affinities
"""Property types OMPL's Benchmark writes; they become the declared SQL column types."""

Value: TypeAlias = int | float | bool | str | None
"""A parsed property value; ``None`` where the log has an empty field."""

StrPath: TypeAlias = str | os.PathLike[str]

_RUN_KEYS = ("id", "experimentid", "plannerid")
_PROGRESS_KEYS = ("runid",)
_EXPERIMENT_COLUMNS = (
    "name",
    "totaltime",
    "timelimit",
    "memorylimit",
    "runcount",
    "version",
    "hostname",
    "cpuinfo",
    "date",
    "seed",
    "setup",
)


class LogFormatError(ValueError):
    """A benchmark log that does not follow OMPL's format; names the file and the line."""

    def __init__(self, path: str, line: int, message: str) -> None:
        super().__init__(f"{path}, line {line}: {message}")
        self.path = path
        self.line = line


# --------------------------------------------------------------------------------------------
# Parsed log
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Property:
    """A named, typed property as the log declares it, e.g. ``best cost REAL``."""

    name: str
    type: str

    @property
    def column(self) -> str:
        """Column name in ``runs``/``progress``: words joined by ``_`` (``best_cost``)."""
        return "_".join(self.name.split())

    def __str__(self) -> str:
        return f"{self.name} {self.type}"


@dataclass(frozen=True)
class ExperimentParameter:
    """An experiment parameter (``Benchmark::addExperimentParameter(name, type, value)``)."""

    name: str
    type: str
    value: Value

    @property
    def column(self) -> str:
        """Column name in ``experiments``: OMPL's script joins the words without separator and
        turns ``-`` into ``_`` (``"max speed"`` -> ``maxspeed``); kept for compatibility."""
        return "".join(self.name.split()).replace("-", "_")


@dataclass
class Experiment:
    """The header of a log."""

    name: str
    library: str  # "OMPL"
    version: str  # "1.7.0"
    host: str
    date: str
    setup: str
    cpu_info: str | None
    seed: int
    time_limit: float  # seconds per run
    memory_limit: float  # MB per run
    run_count: int | None  # runs per planner; None when the log omits it
    total_time: float  # seconds spent to collect the data
    parameters: list[ExperimentParameter] = field(default_factory=list)

    @property
    def version_string(self) -> str:
        """``experiments.version`` as Planner Arena expects it, e.g. ``"OMPL 1.7.0"``."""
        return f"{self.library} {self.version}"


@dataclass
class PlannerLog:
    """One planner's section: configuration, run table and (optional) progress table."""

    name: str
    config: dict[str, str]
    run_properties: list[Property]
    runs: list[tuple[Value, ...]]
    progress_properties: list[Property] = field(default_factory=list)
    progress: list[list[tuple[Value, ...]]] = field(default_factory=list)  # per run, samples

    @property
    def settings(self) -> str:
        """``plannerConfigs.settings``: one ``key = value`` line plus ``;`` per parameter."""
        return "".join(f"{key} = {value}\n;" for key, value in self.config.items())

    def run(self, index: int) -> dict[str, Value]:
        """Run ``index`` as a mapping from property name (``"best cost"``) to value."""
        return {p.name: v for p, v in zip(self.run_properties, self.runs[index])}

    def progress_of(self, index: int) -> list[dict[str, Value]]:
        """The progress samples of run ``index`` as mappings from property name to value."""
        if index >= len(self.progress):
            return []
        return [
            {p.name: v for p, v in zip(self.progress_properties, sample)}
            for sample in self.progress[index]
        ]


@dataclass
class BenchmarkLog:
    """A parsed benchmark log."""

    path: str
    experiment: Experiment
    enums: dict[str, tuple[str, ...]]
    planners: list[PlannerLog]

    def planner(self, name: str) -> PlannerLog:
        """The first planner section called ``name``."""
        for p in self.planners:
            if p.name == name:
                return p
        raise KeyError(name)


# --------------------------------------------------------------------------------------------
# Values
# --------------------------------------------------------------------------------------------


def _parse_value(text: str, type_: str) -> Value:
    """Text of one field -> typed value; ``ValueError`` (message only) when it does not fit."""
    if text == "":
        return None
    type_ = _parse_type(type_)
    if type_ == "STRING":
        return text
    t = text.strip()
    low = t.lower()
    if type_ == "REAL":
        try:
            return float(t)
        except ValueError:
            raise ValueError(f"{text!r} is not a REAL") from None
    if low in ("nan", "-nan", "+nan", "inf", "-inf", "+inf", "infinity", "-infinity"):
        return None  # a missing measurement spelled as a non-finite number
    if type_ == "BOOLEAN":
        if low in ("1", "true"):
            return True
        if low in ("0", "false"):
            return False
        raise ValueError(f"{text!r} is not a BOOLEAN (0, 1, true, false)")
    try:
        return int(t)
    except ValueError:
        pass
    if type_ == "INTEGER":
        try:  # SQLite's INTEGER affinity keeps 1.5 as REAL and turns 1e3 into 1000: do the same
            number = float(t)
        except ValueError:
            raise ValueError(f"{text!r} is not an INTEGER") from None
        return int(number) if number.is_integer() else number
    raise ValueError(f"{text!r} is not an ENUM value (an integer)")


def _sql_value(value: Value) -> int | float | str | None:
    """Typed value -> what goes into SQLite (NULL for non-finite numbers)."""
    if value is None:
        return None
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _coerce(value: object, prop: Property) -> Value:
    """A Python value handed to :func:`insert_progress` -> typed value for ``prop``."""
    if value is None:
        return None
    if isinstance(value, str):
        return _parse_value(value, prop.type)
    kind = _parse_type(prop.type)
    if kind == "STRING":
        return str(value)
    if kind == "REAL" and isinstance(value, numbers.Real):
        return float(value)
    if kind == "BOOLEAN" and isinstance(value, numbers.Integral) and int(value) in (0, 1):
        return bool(value)
    if kind in ("INTEGER", "ENUM") and isinstance(value, numbers.Integral):
        return int(value)
    raise ValueError(f"{value!r} does not fit column {prop}")


def _quote(identifier: str) -> str:
    return '"' + identifier.replace('"', '""') + '"'


# --------------------------------------------------------------------------------------------
# Parser
# --------------------------------------------------------------------------------------------


class _Reader:
    """Lines of a log with 1-based numbers, one-line look-ahead and error helpers."""

    def __init__(self, path: str, text: str) -> None:
        self.path = path
        self.lines = text.split("\n")
        if self.lines and self.lines[-1] == "":
            self.lines.pop()  # the newline that ends the last line
        self.pos = 0  # index of the next line to read

    @property
    def lineno(self) -> int:
        """Number of the line most recently read."""
        return self.pos

    def error(self, message: str, line: int | None = None) -> LogFormatError:
        return LogFormatError(self.path, self.pos if line is None else line, message)

    def peek(self) -> str | None:
        return self.lines[self.pos] if self.pos < len(self.lines) else None

    def next(self, expected: str) -> str:
        if self.pos >= len(self.lines):
            raise LogFormatError(
                self.path, len(self.lines) + 1, f"unexpected end of file, expected {expected}"
            )
        self.pos += 1
        return self.lines[self.pos - 1]

    def match(self, pattern: re.Pattern[str], expected: str) -> re.Match[str]:
        line = self.next(expected)
        m = pattern.fullmatch(line.strip())
        if m is None:
            raise self.error(f"expected {expected}, got {line!r}")
        return m

    def optional(self, pattern: re.Pattern[str]) -> re.Match[str] | None:
        line = self.peek()
        if line is None:
            return None
        m = pattern.fullmatch(line.strip())
        if m is not None:
            self.pos += 1
        return m

    def number(self, m: re.Match[str], kind: type[int] | type[float], what: str) -> int | float:
        try:
            return kind(m.group(1))
        except ValueError:
            raise self.error(f"{m.group(1)!r} is not a valid {what}") from None

    def count(self, pattern: re.Pattern[str], expected: str) -> int:
        return int(self.match(pattern, expected).group(1))

    def block(self, expected: str) -> str:
        """A ``<<<|`` ... ``|>>>`` block: the text between the markers."""
        start = self.next(f"'<<<|' opening {expected}")
        if not start.startswith("<<<|"):
            raise self.error(f"expected '<<<|' opening {expected}, got {start!r}")
        opened = self.lineno
        parts: list[str] = []
        while True:
            if self.peek() is None:
                raise LogFormatError(
                    self.path,
                    len(self.lines) + 1,
                    f"unexpected end of file: the block of line {opened} has no '|>>>'",
                )
            line = self.next("'|>>>'")
            if line.startswith("|>>>"):
                return "".join(parts)
            if line.endswith("|>>>"):  # text that did not end with a newline
                parts.append(line[: -len("|>>>")])
                return "".join(parts)
            parts.append(line + "\n")

    def prop(self, expected: str) -> Property:
        line = self.next(expected)
        words = line.split()
        if len(words) < 2:
            raise self.error(f"expected {expected} ('<name> <TYPE>'), got {line!r}")
        type_ = words[-1]
        if not _known_type(type_):
            raise self.error(
                f"unknown property type {type_!r} in {line!r} "
                f"(expected one of {', '.join(sorted(PROPERTY_TYPES))})"
            )
        return Property(" ".join(words[:-1]), type_)


_VERSION = re.compile(r"(\S+)\s+version\s+(?:.*\s)?(\S+)")
_EXPERIMENT = re.compile(r"Experiment\s+(.+)")
_N_EXP_PROPS = re.compile(r"(\d+)\s+experiment\s+propert(?:y|ies)")
_RUNNING_ON = re.compile(r"Running\s+on\s+(.+)")
_STARTING_AT = re.compile(r"Starting\s+at\s+(.*)")
_SEED = re.compile(r"(\S+)\s+is\s+the\s+random\s+seed")
_TIME_LIMIT = re.compile(r"(\S+)\s+seconds\s+per\s+run")
_MEMORY_LIMIT = re.compile(r"(\S+)\s+MB\s+per\s+run")
_RUN_COUNT = re.compile(r"(\S+)\s+runs\s+per\s+planner")
_TOTAL_TIME = re.compile(r"(\S+)\s+seconds\s+spent\s+to\s+collect\s+the\s+data")
_N_ENUMS = re.compile(r"(\d+)\s+enum\s+types?")
_N_PLANNERS = re.compile(r"(\d+)\s+planners?")
_N_COMMON = re.compile(r"(\d+)\s+common\s+propert(?:y|ies)")
_N_RUN_PROPS = re.compile(r"(\d+)\s+propert(?:y|ies)\s+for\s+each\s+run")
_N_RUNS = re.compile(r"(\d+)\s+runs?")
_N_PROGRESS_PROPS = re.compile(r"(\d+)\s+progress\s+propert(?:y|ies)\s+for\s+each\s+run")


def _typed(r: _Reader, fields: Sequence[str], props: Sequence[Property]) -> tuple[Value, ...]:
    out: list[Value] = []
    for text, prop in zip(fields, props):
        try:
            out.append(_parse_value(text, prop.type))
        except ValueError as e:
            raise r.error(f"property '{prop}': {e}") from None
    return tuple(out)


def _run_row(r: _Reader, props: Sequence[Property]) -> tuple[Value, ...]:
    """A run row: every field followed by ``"; "``."""
    line = r.next(f"a run row with {len(props)} values")
    if line.endswith("; "):
        body = line[:-2]
    elif line.endswith(";"):  # trailing blank lost in an editor
        body = line[:-1]
    elif not props and line.strip() == "":
        body = None
    else:
        raise r.error(f"a run row must end with '; ', got {line!r}")
    fields = [] if body is None else body.split("; ")
    if len(fields) != len(props):
        raise r.error(
            f"run row has {len(fields)} values for {len(props)} properties "
            "(a value containing '; '?)"
        )
    return _typed(r, fields, props)


def _progress_row(r: _Reader, props: Sequence[Property]) -> list[tuple[Value, ...]]:
    """A progress row: samples ``v,v,...,;`` one after another."""
    line = r.next("a progress row").rstrip()
    if line == "":
        return []
    if not line.endswith(";"):
        raise r.error(f"a progress row must end with ';', got {line[-40:]!r}")
    samples: list[tuple[Value, ...]] = []
    for k, sample in enumerate(line[:-1].split(";")):
        if sample.endswith(","):
            fields = sample[:-1].split(",")
        elif sample == "" and not props:
            fields = []
        else:
            raise r.error(f"progress sample {k} must end with ',', got {sample!r}")
        if len(fields) != len(props):
            raise r.error(
                f"progress sample {k} has {len(fields)} values for {len(props)} properties"
            )
        samples.append(_typed(r, fields, props))
    return samples


def _check_columns(
    r: _Reader, props: Sequence[Property], reserved: Sequence[str], where: str, first_line: int
) -> None:
    seen: dict[str, int] = {}
    for k, p in enumerate(props):
        col = p.column.lower()
        if col in reserved:
            raise r.error(f"{where} property '{p}' collides with column {col!r}", first_line + k)
        if col in seen:
            raise r.error(
                f"{where} property '{p}' maps to the same column as line {seen[col]}",
                first_line + k,
            )
        seen[col] = first_line + k


def _parse_header(r: _Reader) -> Experiment:
    library, version = "OMPL", "0.0.0"  # the script's defaults, which Planner Arena accepts
    m = r.optional(_VERSION)
    if m is not None:
        library, version = m.group(1), m.group(2)
    name = r.match(_EXPERIMENT, "'Experiment <name>'").group(1).strip()

    parameters: list[ExperimentParameter] = []
    m = r.optional(_N_EXP_PROPS)
    n_params = int(m.group(1)) if m else 0
    columns: dict[str, int] = {}
    for _ in range(n_params):
        line = r.next("an experiment property '<name> <TYPE> = <value>'").strip()
        if " = " in line:
            left, _sep, raw = line.partition(" = ")
        elif line.endswith(" ="):
            left, raw = line[:-2], ""
        else:
            raise r.error(f"expected '<name> <TYPE> = <value>', got {line!r}")
        words = left.split()
        if len(words) < 2 or not _known_type(words[-1]):
            raise r.error(f"expected '<name> <TYPE> = <value>' with a known TYPE, got {line!r}")
        type_ = words[-1]
        try:
            value = _parse_value(raw, type_)
        except ValueError as e:
            raise r.error(f"experiment property {left!r}: {e}") from None
        param = ExperimentParameter(" ".join(words[:-1]), type_, value)
        col = param.column.lower()
        if col in _EXPERIMENT_COLUMNS or col == "id":
            raise r.error(f"experiment property {left!r} collides with column {col!r}")
        if col in columns:
            raise r.error(
                f"experiment property {left!r} maps to the same column as line {columns[col]}"
            )
        columns[col] = r.lineno
        parameters.append(param)

    host = r.match(_RUNNING_ON, "'Running on <host>'").group(1).strip()
    date = " ".join(r.match(_STARTING_AT, "'Starting at <date>'").group(1).split())
    setup = r.block("the setup description")
    cpu_info = r.block("the CPU description") if (r.peek() or "").startswith("<<<|") else None
    seed = r.number(r.match(_SEED, "'<seed> is the random seed'"), int, "seed")
    time_limit = r.number(r.match(_TIME_LIMIT, "'<t> seconds per run'"), float, "time limit")
    memory_limit = r.number(r.match(_MEMORY_LIMIT, "'<m> MB per run'"), float, "memory limit")
    m = r.optional(_RUN_COUNT)
    run_count = int(r.number(m, int, "run count")) if m else None
    total_time = r.number(
        r.match(_TOTAL_TIME, "'<t> seconds spent to collect the data'"), float, "total time"
    )
    return Experiment(
        name=name,
        library=library,
        version=version,
        host=host,
        date=date,
        setup=setup,
        cpu_info=cpu_info,
        seed=int(seed),
        time_limit=float(time_limit),
        memory_limit=float(memory_limit),
        run_count=run_count,
        total_time=float(total_time),
        parameters=parameters,
    )


def _parse_planner(r: _Reader) -> PlannerLog:
    name = r.next("a planner name")
    if not name.strip():
        raise r.error("empty planner name")

    config: dict[str, str] = {}
    for _ in range(r.count(_N_COMMON, "'<n> common properties'")):
        line = r.next("a planner parameter '<name> = <value>'")
        if " = " in line:
            key, _sep, value = line.partition(" = ")
        elif line.endswith(" ="):
            key, value = line[:-2], ""
        else:
            raise r.error(f"expected '<name> = <value>', got {line!r}")
        config[key] = value

    n_props = r.count(_N_RUN_PROPS, "'<n> properties for each run'")
    first = r.lineno + 1
    run_props = [r.prop("a run property") for _ in range(n_props)]
    _check_columns(r, run_props, _RUN_KEYS, "run", first)
    runs = [_run_row(r, run_props) for _ in range(r.count(_N_RUNS, "'<n> runs'"))]

    progress_props: list[Property] = []
    progress: list[list[tuple[Value, ...]]] = []
    line = r.next("'.' or '<n> progress properties for each run'")
    if line.strip() != ".":
        m = _N_PROGRESS_PROPS.fullmatch(line.strip())
        if m is None:
            raise r.error(f"expected '.' or '<n> progress properties for each run', got {line!r}")
        first = r.lineno + 1
        progress_props = [r.prop("a progress property") for _ in range(int(m.group(1)))]
        _check_columns(r, progress_props, _PROGRESS_KEYS, "progress", first)
        n_series = r.count(_N_RUNS, "'<n> runs' of progress data")
        if n_series > len(runs):
            raise r.error(f"progress data for {n_series} runs, but the planner has {len(runs)}")
        progress = [_progress_row(r, progress_props) for _ in range(n_series)]
        end = r.next("'.' ending the planner section")
        if end.strip() != ".":
            raise r.error(f"expected '.' ending the planner section, got {end!r}")
    return PlannerLog(name, config, run_props, runs, progress_props, progress)


def read_log(path: StrPath) -> BenchmarkLog:
    """Parse a log written by ``ot.Benchmark.saveResultsToFile``.

    Raises :class:`LogFormatError` (a ``ValueError``) naming the file and the line when the log
    does not follow OMPL's format, and ``OSError`` when it cannot be read.
    """
    spath = os.fspath(path)
    text = Path(spath).read_text(encoding="utf-8", errors="replace")  # universal newlines
    r = _Reader(spath, text)
    experiment = _parse_header(r)

    enums: dict[str, tuple[str, ...]] = {}
    m = r.optional(_N_ENUMS)
    for _ in range(int(m.group(1)) if m else 0):
        fields = r.next("an enum '<name>|<description>|...'").split("|")
        if not fields[0].strip():
            raise r.error("enum without a name")
        enums[fields[0]] = tuple(fields[1:])

    n_planners = r.count(_N_PLANNERS, "'<n> planners'")
    planners = [_parse_planner(r) for _ in range(n_planners)]
    while r.peek() is not None:
        line = r.next("")
        if line.strip():
            raise r.error(f"unexpected text after the last planner: {line[:60]!r}")
    return BenchmarkLog(spath, experiment, enums, planners)


# --------------------------------------------------------------------------------------------
# Merging logs
# --------------------------------------------------------------------------------------------


def _number(x: float) -> str:
    """A header number as OMPL's stream writes it: ``2`` for 2.0, else the shortest repr."""
    return str(int(x)) if float(x).is_integer() else repr(float(x))


def _split_log(path: StrPath) -> tuple[BenchmarkLog, list[str], list[str], list[str]]:
    """A log, its experiment-property lines, its enum lines and its planner sections' lines."""
    spath = os.fspath(path)
    log = read_log(spath)  # validates the whole file
    text = Path(spath).read_text(encoding="utf-8", errors="replace")
    r = _Reader(spath, text)
    _parse_header(r)
    prop_lines: list[str] = []
    for k, line in enumerate(r.lines[:3]):
        m = _N_EXP_PROPS.fullmatch(line.strip())
        if m is not None:
            prop_lines = r.lines[k + 1 : k + 1 + int(m.group(1))]
            break
    start = r.pos
    m = r.optional(_N_ENUMS)
    for _ in range(int(m.group(1)) if m else 0):
        r.next("an enum")
    enum_lines = r.lines[start : r.pos]
    r.count(_N_PLANNERS, "'<n> planners'")
    return log, prop_lines, enum_lines, r.lines[r.pos :]


def merge_logs(
    log_paths: Iterable[StrPath],
    out_path: StrPath,
    *,
    name: str | None = None,
    parameters: Sequence[tuple[str, str, str]] | None = None,
) -> Path:
    """Write one log holding every planner section of ``log_paths``: one experiment.

    For benchmarks whose planners ran in separate processes (one ``ot.Benchmark`` each, e.g. for
    crash isolation) on the same query: the result is the log one ``ot.Benchmark`` with all of
    them would have written, so OMPL's ``ompl_benchmark_statistics.py`` and
    :func:`logs_to_sqlite` make one experiment of it, and Planner Arena shows the planners side
    by side. Header: the first log's, with the experiment ``name`` and ``parameters``
    (``(name, TYPE, value)``) if given, the setup descriptions of all logs one after another and
    the total time their sum; the planner sections are copied as they are, in order.

    Raises :class:`LogFormatError` for a malformed log and ``ValueError`` when the logs differ in
    time limit, memory limit, run count or random seed (they are not one experiment) or none
    is given.
    """
    parts = [_split_log(p) for p in log_paths]
    if not parts:
        raise ValueError("merge_logs needs at least one log")
    first = parts[0][0].experiment
    for log, *_ in parts[1:]:
        e = log.experiment
        same = (e.time_limit, e.memory_limit, e.run_count, e.seed)
        if same != (first.time_limit, first.memory_limit, first.run_count, first.seed):
            raise ValueError(
                f"{log.path}: time limit, memory limit, run count or seed differ from "
                f"{parts[0][0].path}'s; they are not one experiment"
            )
    if parameters is None:
        prop_lines = parts[0][1]
    else:
        prop_lines = [f"{n} {t} = {v}" for n, t, v in parameters]
    setup = "".join(
        log.experiment.setup if log.experiment.setup.endswith("\n") else log.experiment.setup + "\n"
        for log, *_ in parts
    )
    lines = [
        f"{first.library} version {first.version}",
        f"Experiment {name if name is not None else first.name}",
        f"{len(prop_lines)} experiment properties",
        *prop_lines,
        f"Running on {first.host}",
        f"Starting at {first.date}",
        "<<<|",
        setup + "|>>>",
        "<<<|",
        (first.cpu_info or "") + "|>>>",
        f"{first.seed} is the random seed",
        f"{_number(first.time_limit)} seconds per run",
        f"{_number(first.memory_limit)} MB per run",
    ]
    if first.run_count is not None:
        lines.append(f"{first.run_count} runs per planner")
    total = sum(log.experiment.total_time for log, *_ in parts)
    lines.append(f"{_number(total)} seconds spent to collect the data")
    lines.extend(parts[0][2])
    lines.append(f"{sum(len(log.planners) for log, *_ in parts)} planners")
    for _log, _props, _enums, body in parts:
        lines.extend(body)
    out = Path(os.fspath(out_path))
    out.write_text("\n".join(lines) + "\n", encoding="utf-8")
    read_log(out)  # what was written is a log
    return out

# --------------------------------------------------------------------------------------------
# SQLite
# --------------------------------------------------------------------------------------------

_SCHEMA = (
    """CREATE TABLE IF NOT EXISTS experiments (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        name VARCHAR(512), totaltime REAL, timelimit REAL, memorylimit REAL,
        runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
        date DATETIME, seed VARCHAR(24), setup TEXT)""",
    """CREATE TABLE IF NOT EXISTS plannerConfigs (
        id INTEGER PRIMARY KEY AUTOINCREMENT,
        name VARCHAR(512) NOT NULL, settings TEXT)""",
    """CREATE TABLE IF NOT EXISTS enums (
        name VARCHAR(512), value INTEGER, description TEXT,
        PRIMARY KEY (name, value))""",
    """CREATE TABLE IF NOT EXISTS runs (
        id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
        FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
        FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE)""",
    """CREATE TABLE IF NOT EXISTS progress (
        runid INTEGER, time REAL,
        PRIMARY KEY (runid, time),
        FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE)""",
)


def _columns(conn: sqlite3.Connection, table: str) -> dict[str, str]:
    """Lower-cased column name -> declared type."""
    return {
        row[1].lower(): row[2] for row in conn.execute(f"PRAGMA table_info({_quote(table)})")
    }


def _add_columns(conn: sqlite3.Connection, table: str, wanted: Iterable[tuple[str, str]]) -> None:
    existing = _columns(conn, table)
    for column, type_ in wanted:
        if column.lower() not in existing:
            conn.execute(f"ALTER TABLE {_quote(table)} ADD COLUMN {_quote(column)} {type_}")
            existing[column.lower()] = type_


def _insert(table: str, columns: Sequence[str], verb: str = "INSERT") -> str:
    cols = ", ".join(_quote(c) for c in columns)
    marks = ", ".join("?" * len(columns))
    return f"{verb} INTO {_quote(table)} ({cols}) VALUES ({marks})"


def _store_log(conn: sqlite3.Connection, log: BenchmarkLog) -> int:
    exp = log.experiment
    # Experiment parameters become columns, added in name order as OMPL's script does.
    _add_columns(conn, "experiments", sorted((p.column, p.type) for p in exp.parameters))
    for name, descriptions in log.enums.items():
        if conn.execute("SELECT 1 FROM enums WHERE name = ?", (name,)).fetchone() is None:
            conn.executemany(
                "INSERT INTO enums (name, value, description) VALUES (?, ?, ?)",
                [(name, value, text) for value, text in enumerate(descriptions)],
            )
    columns = list(_EXPERIMENT_COLUMNS) + [p.column for p in exp.parameters]
    values = [
        exp.name,
        exp.total_time,
        exp.time_limit,
        exp.memory_limit,
        -1 if exp.run_count is None else exp.run_count,
        exp.version_string,
        exp.host,
        exp.cpu_info,
        exp.date,
        str(exp.seed),
        exp.setup,
    ] + [_sql_value(p.value) for p in exp.parameters]
    experiment_id = conn.execute(_insert("experiments", columns), values).lastrowid
    assert experiment_id is not None

    ignored = 0
    for planner in log.planners:
        settings = planner.settings
        row = conn.execute(
            "SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?",
            (planner.name, settings),
        ).fetchone()
        if row is None:
            planner_id = conn.execute(
                "INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)",
                (planner.name, settings),
            ).lastrowid
        else:
            planner_id = row[0]

        _add_columns(conn, "runs", [(p.column, p.type) for p in planner.run_properties])
        run_columns = ["experimentid", "plannerid"] + [p.column for p in planner.run_properties]
        run_sql = _insert("runs", run_columns)
        run_ids: list[int] = []
        for run in planner.runs:
            typed = [_sql_value(v) for v in run]
            run_id = conn.execute(run_sql, [experiment_id, planner_id, *typed]).lastrowid
            assert run_id is not None
            run_ids.append(run_id)

        if planner.progress_properties:
            props = planner.progress_properties
            _add_columns(conn, "progress", [(p.column, p.type) for p in props])
            sql = _insert("progress", ["runid"] + [p.column for p in props], "INSERT OR IGNORE")
            for run_id, samples in zip(run_ids, planner.progress):
                for sample in samples:
                    typed = [_sql_value(v) for v in sample]
                    if conn.execute(sql, [run_id, *typed]).rowcount == 0:
                        ignored += 1
    if ignored:
        warnings.warn(
            f"{log.path}: ignored {ignored} progress samples with a duplicate time "
            "(consider a larger Benchmark.Request.timeBetweenUpdates)",
            stacklevel=3,
        )
    return experiment_id


def _create_views(conn: sqlite3.Connection) -> None:
    """The views Planner Arena uses for its overview, as OMPL's script defines them."""
    conn.execute("DROP VIEW IF EXISTS bestPlannerConfigsPerExperiment")
    conn.execute("DROP VIEW IF EXISTS bestPlannerConfigs")
    runs = _columns(conn, "runs")
    if "solved" not in runs or "time" not in runs:
        return
    total = "runs.time + runs.simplification_time" if "simplification_time" in runs else "runs.time"
    per_config = f"""
        SELECT runs.plannerid AS plannerid, plannerConfigs.name AS plannerName,
               runs.experimentid AS experimentid,
               AVG(runs.solved) AS avg_solved, AVG({total}) AS avg_total_time
        FROM runs
        JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid
        JOIN experiments ON experiments.id = runs.experimentid
        GROUP BY runs.plannerid{{extra}}"""
    # SQLite takes the bare columns (plannerid, avg_total_time) from the row holding the MIN.
    conn.execute(
        f"""CREATE VIEW bestPlannerConfigsPerExperiment AS
        SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time
        FROM ({per_config.format(extra=", runs.experimentid")})
        GROUP BY plannerName, experimentid
        ORDER BY avg_solved DESC, avg_total_time ASC"""
    )
    conn.execute(
        f"""CREATE VIEW bestPlannerConfigs AS
        SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time
        FROM ({per_config.format(extra="")})
        GROUP BY plannerName
        ORDER BY avg_solved DESC, avg_total_time ASC"""
    )


@contextmanager
def _transaction(conn: sqlite3.Connection) -> Iterator[None]:
    """``BEGIN IMMEDIATE`` … ``COMMIT``; any exception (even KeyboardInterrupt) rolls back."""
    conn.execute("BEGIN IMMEDIATE")
    try:
        yield
        conn.execute("COMMIT")
    except BaseException:
        if conn.in_transaction:
            conn.execute("ROLLBACK")
        raise


def _connect(path: StrPath) -> sqlite3.Connection:
    conn = sqlite3.connect(os.fspath(path), isolation_level=None)  # explicit transactions
    conn.execute("PRAGMA foreign_keys = ON")
    return conn


def logs_to_sqlite(
    log_paths: StrPath | BenchmarkLog | Iterable[StrPath | BenchmarkLog],
    db_path: StrPath,
    *,
    append: bool = False,
) -> None:
    """Convert benchmark logs into one Planner Arena database (the script's ``-d db log...``).

    Without ``append`` an existing database at ``db_path`` is replaced (atomically, once all logs
    parsed and were written); with it, the logs are added as further experiments and planner
    configurations already present (same name and settings) are reused. Items of ``log_paths``
    may also be :class:`BenchmarkLog` objects from :func:`read_log`.
    """
    items = [log_paths] if isinstance(log_paths, (str, os.PathLike, BenchmarkLog)) else log_paths
    logs = [x if isinstance(x, BenchmarkLog) else read_log(x) for x in items]  # all before writing

    target = Path(os.fspath(db_path))
    if append:
        work = target
    else:
        fd, tmp = tempfile.mkstemp(prefix=target.name + ".", suffix=".tmp", dir=target.parent)
        os.close(fd)
        os.unlink(tmp)  # sqlite creates it afresh
        work = Path(tmp)
    try:
        conn = _connect(work)
        try:
            with _transaction(conn):
                for statement in _SCHEMA:
                    conn.execute(statement)
                for log in logs:
                    _store_log(conn, log)
                _create_views(conn)
        finally:
            conn.close()
        if not append:
            os.replace(work, target)
    finally:
        if not append and work.exists():
            work.unlink()


def _progress_property(spec: str) -> Property:
    words = spec.split()
    if len(words) < 2 or not _known_type(words[-1]):
        raise ValueError(
            f"progress column {spec!r} must be '<name> <TYPE>' with TYPE one of "
            f"{', '.join(sorted(PROPERTY_TYPES))}"
        )
    prop = Property(" ".join(words[:-1]), words[-1])
    if prop.column.lower() in _PROGRESS_KEYS:
        raise ValueError(f"progress column {spec!r} collides with column 'runid'")
    return prop


def _find_run(
    conn: sqlite3.Connection, experiment_id: int | None, planner_name: str, run_index: int
) -> int:
    if run_index < 0:
        raise ValueError(f"run_index must be >= 0, got {run_index}")
    if experiment_id is None:
        (experiment_id,) = conn.execute(
            """SELECT MAX(runs.experimentid) FROM runs
               JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid
               WHERE plannerConfigs.name = ?""",
            (planner_name,),
        ).fetchone()
        if experiment_id is None:
            raise ValueError(f"no runs of planner {planner_name!r} in the database")
    rows = conn.execute(
        """SELECT runs.id, runs.plannerid FROM runs
           JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid
           WHERE plannerConfigs.name = ? AND runs.experimentid = ?
           ORDER BY runs.id""",
        (planner_name, experiment_id),
    ).fetchall()
    if not rows:
        raise ValueError(f"no runs of planner {planner_name!r} in experiment {experiment_id}")
    if len({planner_id for _run, planner_id in rows}) > 1:
        raise ValueError(
            f"experiment {experiment_id} has several configurations named {planner_name!r}; "
            "the run index would be ambiguous"
        )
    if run_index >= len(rows):
        raise ValueError(
            f"planner {planner_name!r} has {len(rows)} runs in experiment {experiment_id}, "
            f"no run {run_index}"
        )
    return int(rows[run_index][0])


def insert_progress(
    db_path: StrPath,
    experiment_id: int | None,
    planner_name: str,
    run_index: int,
    rows: Sequence[Sequence[object]],
    *,
    columns: Sequence[str] = ("time REAL", "best cost REAL"),
) -> None:
    """Add anytime samples of one run to the ``progress`` table.

    The run is the ``run_index``-th (0-based, log order) run of the planner called
    ``planner_name`` in experiment ``experiment_id``; ``None`` means the newest experiment that
    has runs of that planner. ``columns`` declares the fields of each row as ``"<name> <TYPE>"``
    (``"best cost REAL"`` -> column ``best_cost``); missing columns are added. One column must be
    ``time`` (part of the table's key). A sample whose time the run already has updates the given
    columns of that sample. Non-finite numbers are stored as NULL. Raises ``ValueError`` for an
    unknown run, bad columns or bad rows; nothing is written then.
    """
    props = [_progress_property(c) for c in columns]
    names = [p.column for p in props]
    lowered = [n.lower() for n in names]
    if len(set(lowered)) != len(lowered):
        raise ValueError(f"duplicate progress columns in {list(columns)!r}")
    if "time" not in lowered:
        raise ValueError(f"columns must include 'time REAL', got {list(columns)!r}")
    t = lowered.index("time")

    typed_rows: list[list[int | float | str | None]] = []
    for k, row in enumerate(rows):
        if len(row) != len(props):
            raise ValueError(f"row {k} has {len(row)} values for columns {list(columns)!r}")
        try:
            values = [_coerce(v, p) for v, p in zip(row, props)]
        except ValueError as e:
            raise ValueError(f"row {k}: {e}") from None
        time_value = values[t]
        if not isinstance(time_value, (int, float)) or not math.isfinite(time_value):
            raise ValueError(f"row {k}: time must be a finite number, got {row[t]!r}")
        typed_rows.append([_sql_value(v) for v in values])

    if not Path(os.fspath(db_path)).is_file():
        raise ValueError(f"no database at {os.fspath(db_path)!r}")
    conn = _connect(db_path)
    try:
        tables = {r[0] for r in conn.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        if not {"runs", "plannerConfigs", "progress"} <= tables:
            raise ValueError(f"{os.fspath(db_path)!r} is not a benchmark database")
        with _transaction(conn):
            run_id = _find_run(conn, experiment_id, planner_name, run_index)
            _add_columns(conn, "progress", [(p.column, p.type) for p in props])
            others = [n for n in names if n.lower() != "time"]
            update = (
                "DO UPDATE SET " + ", ".join(f"{_quote(n)} = excluded.{_quote(n)}" for n in others)
                if others
                else "DO NOTHING"
            )
            sql = _insert("progress", ["runid", *names]) + f" ON CONFLICT (runid, time) {update}"
            conn.executemany(sql, [[run_id, *row] for row in typed_rows])
    finally:
        conn.close()
