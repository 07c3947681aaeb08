"""Design studies: many runs of one scenario over a grid or a sample of its parameters.

A sweep spec (TOML, see ``scenarios/sweeps/``)::

    design = "grid"                # or "random", "lhs" (Latin hypercube, scipy.stats.qmc)
    samples = 40                   # random / lhs: number of runs
    seed = 1                       # random / lhs: the draw's seed
    engine = "compiled"            # optional: swmr.simulate.simulate's engine
    series = false                 # optional: also write each run's time series
    point = [0.3, 0.0, 0.2]        # optional: the ISO 2631-1 point of the base [m, base frame]

    [base]
    scenario = "../paper.toml"     # relative to the spec file
    duration_s = 0.2               # overrides of the scenario document, by path

    [[parameter]]
    path = "robot.suspension.stiffness"
    values = [3e5, 4.5e5, 6e5]     # grid; or low = ..., high = ... (random, lhs)

A parameter path names a key of the *scenario TOML document* (units as in the file: ``_deg``,
``_s``; SI elsewhere): ``robot.suspension.stiffness`` [N/m], ``duration_s``, ``dt_s``,
``terrain.road_class``, ``terrain.left.rise``, ``keeper.speed_frequency``,
``arms[0].positions_deg[1][2]``, ``maneuver.speed_m_s``; and ``speed`` (a constant forward speed
[m/s]: ``[speed] times_s = [0], speeds_m_s = [v]``, or a standard manoeuvre's ``speed_m_s``).
Setting ``terrain.kind`` (``maneuver.kind``) starts that table afresh. A path the document's
schema does not have is refused by name before anything runs.

Every run is keyed by ``run_id``: the first 16 hex digits of the SHA-256 of its resolved scenario
document as canonical JSON (sorted keys, no spaces). The key covers the document only: not the
contents of the files it names (a heightmap, a URDF) nor the engine, which are the spec's and
fixed for its dataset (a dataset holding runs of another spec or base scenario is refused). The
dataset ``DATASET/``:

- ``spec.toml``: the spec as given;
- ``series/<run_id>.parquet`` (with ``series = true`` in the spec): the run's samples, its
  data-contract table (:attr:`swmr.result.Result.df`; a failed run's up to the failure), written
  before its row;
- ``runs/<run_id>.parquet``: one row per run, written complete or not at all (a temporary file
  beside it, flushed, then ``os.replace``). Columns: ``run_id``, ``status`` (``ok``,
  ``diverged``, ``physically_invalid``, ``stopped``, ``failed``), ``message``,
  ``wall_time_s`` [s], ``param.<path>`` per swept parameter, ``metric.<name>`` per key of
  :func:`swmr.metrics.run_metrics` (for a failed run, of its samples up to the failure; NaN
  when there are none), ``swmr_version``, ``pinocchio_version``, ``numpy_version``, ``engine``.

The run files are the record: a sweep started again on the same dataset runs only the run_ids
that have no file, or whose row says ``worker lost`` (its worker process died: not a result of the
run; its new row replaces it) (a killed sweep loses at most its runs in flight; a temporary file left by the
kill is removed). The dataset is locked (:class:`swmr.result_files.FolderLock`) while a sweep
writes it. A failed run (diverged, physically invalid, stopped, a refused step or value, any
other exception in the worker) is a row with its status and message; it never stops the sweep.

Where the runs go: by default worker processes on this machine
(:class:`concurrent.futures.ProcessPoolExecutor`): measured by ``benchmarks/bench_sweep.py`` on 2
cores, 40 runs of 0.2 s took 0.54 s on 2 local processes, 0.72 s on a running Dask LocalCluster of
2 workers and 2.97 s with a LocalCluster started for them; 32 runs of 60 s 13.7 s (1.84x one
process), 14.1 s and 16.7 s. ``workers=N`` starts a
``distributed.LocalCluster`` of N worker processes; ``scheduler="tcp://host:port"`` uses an
existing Dask cluster (its workers need swmr and the scenario's files at the same paths). The
rows do not depend on which ran them (only ``wall_time_s`` does).

The local workers are started by a fork server (``multiprocessing`` "forkserver", which imports
swmr once), not forked from the sweep's process: a forked worker held the dataset lock and the
pool's pipes, so that after a SIGKILL of the sweep's process alone it lived on, waiting, and the
sweep could not be started again. Each worker also exits when the sweep's process is gone. The
price, measured on 2 cores (figures above were with fork): the 40 runs of 0.2 s on 2 processes
take 2.1-2.3 s in a fresh process (the fork server's start and imports), 1.26 s with the fork
server running (each worker still loads numba's cache), against 0.7-0.8 s forked; a fixed ~0.5-1.5 s
per sweep, nothing per run. As with any non-fork start method, a script calling :func:`run` with
``processes`` > 1 must guard its top level with ``if __name__ == "__main__":`` (the workers import
the main module; the CLI and notebooks need nothing).

Test hooks, read in the worker, with no other use: ``SWMR_TEST_SWEEP_DELAY`` (seconds, float)
makes each run sleep that long, so that a test can kill a sweep in the middle;
``SWMR_TEST_SWEEP_KILL`` (a run_id) makes the worker of that run SIGKILL itself, as the OOM
killer would.
"""

from __future__ import annotations

import contextlib
import copy
import hashlib
import itertools
import json
import math
import os
import re
import sys
import time
from pathlib import Path
from typing import Any

from swmr.errors import ParameterError

DESIGNS = ("grid", "random", "lhs")
STATUSES = ("ok", "diverged", "physically_invalid", "stopped", "failed")
_SPEC_KEYS = {"base", "parameter", "design", "samples", "seed", "engine", "series", "point"}
_PARAMETER_KEYS = {"path", "values", "low", "high"}
_PATH = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*(\.[A-Za-z_][A-Za-z0-9_]*(\[\d+\])*)*$")
_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")
_VERSIONS = None
_SERIES = "__series__"
"""Key of a row (from :func:`execute`) holding the run's time series: written to ``series/``, not a column."""


# --- the spec -----------------------------------------------------------------------------------


class Spec:
    """A parsed sweep spec (see the module).

    Attributes:
        path: The spec file (None for a spec given as a dict).
        text: The spec as given (TOML text), copied to ``DATASET/spec.toml``.
        data: The parsed spec.
        base_path: The base scenario file.
        base: The base scenario document, with the ``[base]`` overrides.
        parameters: ``[(path, values or (low, high))]``.
        design, samples, seed, engine: As in the spec.
        point: The spec's ``point`` (x, y, z) [m, base frame], where the ISO 2631-1 metrics are
            taken (:func:`swmr.metrics.run_metrics`), or None (its default: the base frame's origin).
            It is the spec's, not the run's: not in the run_id (a dataset is of one spec).
    """

    def __init__(self, data: dict, *, path: Path | None = None, text: str | None = None):
        self.path = path
        self.data = data
        self.text = text if text is not None else _to_toml(data)
        where = path.name if path is not None else "spec"
        self.where = where
        for key, value in data.items():
            if key not in _SPEC_KEYS:
                raise ParameterError(f"{where}: {key}", value, f"is not a key of a sweep spec; known: {sorted(_SPEC_KEYS)}")
        base = data.get("base")
        if not isinstance(base, dict) or not isinstance(base.get("scenario"), str):
            raise ParameterError(f"{where}: base.scenario", None if not isinstance(base, dict) else base.get("scenario"),
                                 "is required: the scenario file of the sweep (relative to the spec)")
        folder = path.parent if path is not None else Path.cwd()
        scenario = Path(base["scenario"])
        self.base_path = (scenario if scenario.is_absolute() else folder / scenario).resolve()
        if not self.base_path.is_file():
            raise ParameterError(f"{where}: base.scenario", base["scenario"], f"names no file: {self.base_path} does not exist")
        from swmr.scenario_file import read_toml

        _, document = read_toml(self.base_path)
        self.base = document
        for key, value in _flatten({k: v for k, v in base.items() if k != "scenario"}):
            self.base = set_path(self.base, key, value, where=f"{where}: base.{key}")

        self.series = data.get("series", False)
        if not isinstance(self.series, bool):
            raise ParameterError(f"{where}: series", self.series, "must be true or false (write each run's time series)")
        point = data.get("point")
        if point is not None and (not isinstance(point, list) or len(point) != 3 or not all(map(_finite, point))):
            raise ParameterError(f"{where}: point", point, "must be [x, y, z]: 3 finite numbers [m], the point of the "
                                 "base (base frame) where the ISO 2631-1 metrics (aw_x, aw_y, aw_z) are taken")
        self.point = tuple(float(c) for c in point) if point is not None else None
        self.engine = data.get("engine")
        if self.engine is not None:
            from swmr.simulate import ENGINES

            if self.engine not in ENGINES:
                raise ParameterError(f"{where}: engine", self.engine, f"must be one of {list(ENGINES)}")
        params = data.get("parameter", [])
        if not isinstance(params, list) or not params or not all(isinstance(p, dict) for p in params):
            raise ParameterError(f"{where}: parameter", params, "must be one or more [[parameter]] tables")
        self.design = data.get("design", "grid")
        if self.design not in DESIGNS:
            raise ParameterError(f"{where}: design", self.design, f"must be one of {list(DESIGNS)}")
        self.parameters: list[tuple[str, Any]] = []
        seen = set()
        for i, p in enumerate(params):
            at = f"{where}: parameter[{i}]"
            for key in p:
                if key not in _PARAMETER_KEYS:
                    raise ParameterError(f"{at}.{key}", p[key], f"is not a key of a parameter; known: {sorted(_PARAMETER_KEYS)}")
            name = p.get("path")
            if not isinstance(name, str):
                raise ParameterError(f"{at}.path", name, "is required: the scenario key to vary, e.g. \"robot.suspension.stiffness\"")
            if name in seen:
                raise ParameterError(f"{at}.path", name, "is given twice")
            seen.add(name)
            check_path(self.base, name, where=f"{at}.path")
            grid, ranged = "values" in p, "low" in p or "high" in p
            if grid and ranged:
                raise ParameterError(f"{at}", name, "gives both values (grid) and low/high (random, lhs): give one")
            if self.design == "grid":
                if not grid:
                    raise ParameterError(f"{at}.values", None, "is required for design = \"grid\" (low/high are for random or lhs)")
                values = p["values"]
                if not isinstance(values, list) or not values:
                    raise ParameterError(f"{at}.values", values, "must be a non-empty array")
                if len({_canonical(v) for v in values}) != len(values):
                    raise ParameterError(f"{at}.values", values, "holds the same value twice")
                self.parameters.append((name, list(values)))
            else:
                if grid:
                    raise ParameterError(f"{at}.values", p["values"], f"is for design = \"grid\"; design = {self.design!r} "
                                         "draws each parameter between its low and high")
                lo, hi = p.get("low"), p.get("high")
                for key, v in (("low", lo), ("high", hi)):
                    if not _finite(v):
                        raise ParameterError(f"{at}.{key}", v, f"is required for design = {self.design!r}: a finite number")
                if not lo < hi:
                    raise ParameterError(f"{at}.high", hi, f"must be > low = {lo!r}")
                self.parameters.append((name, (float(lo), float(hi))))
        if self.design == "grid":
            for key in ("samples", "seed"):
                if key in data:
                    raise ParameterError(f"{where}: {key}", data[key], "is for design = \"random\" or \"lhs\", not \"grid\"")
            self.samples, self.seed = math.prod(len(v) for _, v in self.parameters), None
        else:
            self.samples, self.seed = data.get("samples"), data.get("seed", 0)
            if isinstance(self.samples, bool) or not isinstance(self.samples, int) or self.samples < 1:
                raise ParameterError(f"{where}: samples", self.samples, f"is required for design = {self.design!r}: an integer >= 1")
            if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
                raise ParameterError(f"{where}: seed", self.seed, "must be an integer >= 0")

    @classmethod
    def load(cls, path: str | os.PathLike) -> Spec:
        """The spec of the TOML file ``path`` (checked as a scenario file is: size, UTF-8, TOML)."""
        from swmr.scenario_file import read_toml

        path = Path(path)
        text, data = read_toml(path, "a sweep spec")
        return cls(data, path=path, text=text)

    def points(self) -> list[dict[str, Any]]:
        """The design's points: ``[{path: value}]``, in the design's order (grid: the last
        parameter fastest; random: numpy's ``default_rng(seed).uniform``; lhs:
        ``scipy.stats.qmc.LatinHypercube(d, seed=seed)``, scaled to [low, high])."""
        names = [n for n, _ in self.parameters]
        if self.design == "grid":
            return [dict(zip(names, combo)) for combo in itertools.product(*(v for _, v in self.parameters))]
        import numpy as np

        lo = np.array([r[0] for _, r in self.parameters])
        hi = np.array([r[1] for _, r in self.parameters])
        if self.design == "random":
            unit = np.random.default_rng(self.seed).random((self.samples, len(names)))
        else:
            from scipy.stats import qmc

            unit = qmc.LatinHypercube(d=len(names), seed=self.seed).random(self.samples)
        x = lo + unit * (hi - lo)
        return [{n: float(v) for n, v in zip(names, row)} for row in x]

    def tasks(self) -> list[dict]:
        """One task per distinct run: its run_id, resolved document and parameter values."""
        tasks, seen = [], set()
        for point in self.points():
            doc = self.base
            for name, value in point.items():
                doc = set_path(doc, name, value, where=name)
            rid = run_id(doc)
            if rid in seen:  # two points giving the same scenario (a random draw would not)
                continue
            seen.add(rid)
            tasks.append({"run_id": rid, "document": doc, "base_path": str(self.base_path), "params": point,
                          "engine": self.engine, "series": self.series, "point": self.point})
        return tasks


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _flatten(table: dict, prefix: str = "") -> list[tuple[str, Any]]:
    """``{"a": {"b": 1}}`` -> ``[("a.b", 1)]``; a ``kind`` key first in its table."""
    out = []
    for key in sorted(table, key=lambda k: k != "kind"):
        value, path = table[key], f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out.extend(_flatten(value, path + "."))
        else:
            out.append((path, value))
    return out


def _to_toml(data: dict) -> str:
    """A spec given as a dict, written down for ``spec.toml`` (as canonical JSON in a TOML comment
    and string: the stdlib has no TOML writer; :func:`Spec.load` reads files, this is a record)."""
    # the JSON as a TOML string (a JSON object is not a TOML value): spec.toml stays valid TOML
    return "# spec given as a Python dict (canonical JSON)\nspec_json = " + json.dumps(json.dumps(_canonical(data))) + "\n"


# --- parameter paths ------------------------------------------------------------------------------


def _parts(path: str, where: str) -> list[str | int]:
    if not isinstance(path, str) or not _PATH.match(path):
        raise ParameterError(where, path, "is not a key path like robot.suspension.stiffness or arms[0].times_s")
    out: list[str | int] = []
    for name, index in _PART.findall(path):
        out.append(name)
        out.extend(int(i) for i in re.findall(r"\d+", index))
    return out


def _schema_keys(doc: dict, parts: list) -> set[str] | None:
    """The keys allowed in the table at ``parts`` of a scenario document, or None where any
    subtree is a leaf value (an array, a number)."""
    import dataclasses

    from swmr.forces import CourseKeeperParams
    from swmr.params import ArmParams, RobotParams
    from swmr.params_io import SECTIONS
    from swmr.scenario_file import schema_keys

    schema = schema_keys()
    if not parts:
        return schema["top"]
    head = parts[0]
    if head == "robot":
        if len(parts) == 1:
            return {f.name for f in dataclasses.fields(RobotParams)} | {"urdf", "base_link", "base_locked", "urdf_wheels"}
        if parts[1] in SECTIONS and len(parts) == 2:
            return {f.name for f in dataclasses.fields(SECTIONS[parts[1]])}
        if parts[1] == "arms" and len(parts) == 3:
            return {f.name for f in dataclasses.fields(ArmParams)} | {"urdf", "root", "tip"}
        return None
    if head == "terrain" and len(parts) == 1:
        kind = doc.get("terrain", {}).get("kind", "paper") if isinstance(doc.get("terrain"), dict) else "paper"
        return schema["terrain"].get(kind, {"kind"})
    if head == "terrain" and len(parts) == 2 and parts[1] in ("left", "right"):
        return schema["track"]
    if head == "maneuver" and len(parts) == 1:
        kind = doc.get("maneuver", {}).get("kind", "straight") if isinstance(doc.get("maneuver"), dict) else "straight"
        return {"kind"} | schema["maneuver"].get(kind, set())
    if head == "speed" and len(parts) == 1:
        return {"times_s", "speeds_m_s", "start_x"}
    if head == "keeper" and len(parts) == 1:
        return {f.name for f in dataclasses.fields(CourseKeeperParams)}
    if head == "arms" and len(parts) == 2:
        return {"name", "times_s", "positions_deg", "positions"}
    return None


def check_path(doc: dict, path: str, *, where: str = "path") -> list:
    """The parts of ``path`` if it names a key of the scenario document ``doc`` (see the module),
    else :class:`ParameterError` naming it and the keys known there."""
    parts = _parts(path, where)
    if parts == ["speed"]:
        return parts
    node: Any = doc
    for k, part in enumerate(parts):
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                have = f"{len(node)} elements" if isinstance(node, list) else "no array"
                raise ParameterError(where, path, f"indexes {_join(parts[:k])} at [{part}], which has {have} "
                                     f"in the base scenario")
            node = node[part]
            continue
        if parts[:k] == ["robot"] and node == "paper":  # the paper's robot: set_path makes it a table
            node = None
        if k and (node is not None and not isinstance(node, dict) or node is None and _is_leaf(doc, parts[:k])):
            what = f"the value {node!r}" if node is not None else "a value"
            raise ParameterError(where, path, f"continues below {_join(parts[:k])}, which is {what} in the scenario, "
                                 f"not a table: {part!r} is no key of it")
        keys = _schema_keys(doc, parts[:k])
        if keys is not None and part not in keys:
            raise ParameterError(where, path, f"names no key of the scenario: {part!r} is not one of "
                                 f"{_join(parts[:k]) or 'the top level'}'s keys {sorted(keys)}")
        node = node.get(part) if isinstance(node, dict) else None
    return parts


def _is_leaf(doc: dict, parts: list) -> bool:
    """Whether the key at ``parts`` (of a table whose keys are known) holds a value, not a table
    (the scenario's tables: robot, its sections, urdf_wheels and arms, terrain and its tracks,
    speed, keeper, maneuver, arms)."""
    if any(isinstance(p, int) for p in parts) or _schema_keys(doc, parts[:-1]) is None:
        return False
    from swmr.params_io import SECTIONS

    if len(parts) == 1:
        return parts[0] not in ("robot", "terrain", "speed", "keeper", "maneuver", "arms")
    if parts[0] == "robot" and len(parts) == 2:
        return parts[1] not in SECTIONS and parts[1] not in ("urdf_wheels", "arms")
    if parts[0] == "terrain" and len(parts) == 2:
        return parts[1] not in ("left", "right")
    return True


def _join(parts: list) -> str:
    out = ""
    for p in parts:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def set_path(doc: dict, path: str, value: Any, *, where: str = "path") -> dict:
    """A copy of the scenario document ``doc`` with ``path`` set to ``value`` (``speed``: a constant
    speed [m/s]; ``terrain.kind`` / ``maneuver.kind``: that table started afresh)."""
    parts = check_path(doc, path, where=where)
    doc = copy.deepcopy(doc)
    value = value.item() if hasattr(value, "item") else value  # numpy scalar -> Python
    if parts == ["speed"]:
        maneuver = doc.get("maneuver")
        if isinstance(maneuver, dict) and maneuver.get("kind", "straight") != "straight":
            from swmr.scenario_file import schema_keys

            if "speed_m_s" not in schema_keys()["maneuver"].get(maneuver["kind"], set()):
                raise ParameterError(where, path, f"is no single speed of [maneuver] kind = {maneuver['kind']!r}; "
                                     "name its key, e.g. maneuver.v0_m_s")
            maneuver["speed_m_s"] = value
            return doc
        table = doc.get("speed") if isinstance(doc.get("speed"), dict) else {}
        doc["speed"] = {**{k: v for k, v in table.items() if k == "start_x"}, "times_s": [0.0], "speeds_m_s": [value]}
        return doc
    if parts[0] == "robot" and not isinstance(doc.get("robot"), dict):
        if doc.get("robot", "paper") != "paper":
            raise ParameterError(where, path, f"cannot set a field of robot = {doc['robot']!r}")
        doc["robot"] = {}  # "paper": the paper's robot, with overrides
    if len(parts) == 2 and parts[1] == "kind" and parts[0] in ("terrain", "maneuver"):
        doc[parts[0]] = {"kind": value}
        return doc
    node = doc
    for k, part in enumerate(parts[:-1]):
        nxt = parts[k + 1]
        if isinstance(part, int):
            node = node[part]
            continue
        if part not in node or not isinstance(node[part], (dict, list)):
            if isinstance(nxt, int):
                raise ParameterError(where, path, f"indexes {_join(parts[:k + 1])}, which the base scenario does not give")
            node[part] = {}
        node = node[part]
    node[parts[-1]] = value
    return doc


# --- run ids and rows -----------------------------------------------------------------------------


def _canonical(obj: Any) -> Any:
    """``obj`` with every number made a Python int/float and tuples lists (for JSON)."""
    if isinstance(obj, dict):
        return {str(k): _canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_canonical(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):
        return obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        raise ParameterError("scenario", obj, "holds a non-finite number")
    if obj is None or isinstance(obj, (str, int, float, bool)):
        return obj
    return str(obj)  # a TOML date or time


def canonical_json(document: dict) -> str:
    """The canonical JSON of a scenario document: sorted keys, no spaces, floats as Python's
    shortest round-trip ``repr``."""
    return json.dumps(_canonical(document), sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False)


def run_id(document: dict) -> str:
    """First 16 hex digits of the SHA-256 of the scenario document's :func:`canonical_json`."""
    return hashlib.sha256(canonical_json(document).encode()).hexdigest()[:16]


def scenario_from_document(document: dict, base_path: str | os.PathLike):
    """The :class:`swmr.maneuver.Scenario` of a scenario document, read as
    :func:`swmr.scenario_file.load_scenario` reads a file (its checks and its messages; relative files
    relative to ``base_path``'s folder), as if the document were the file ``base_path``."""
    from swmr.scenario_file import scenario_from_document as from_document

    return from_document(copy.deepcopy(document), Path(base_path))


def _versions() -> dict[str, str]:
    global _VERSIONS
    if _VERSIONS is None:
        from swmr.result_files import versions

        v = versions()
        _VERSIONS = {"swmr_version": v["swmr"], "pinocchio_version": v["pinocchio"], "numpy_version": v["numpy"]}
    return _VERSIONS


def _metrics(result, point=None) -> dict[str, float]:
    from swmr.metrics import run_metrics

    return {f"metric.{k}": float(v) for k, v in run_metrics(result, point=point).items()}


def _status(err: BaseException) -> str:
    from swmr.errors import PhysicallyInvalid, SimulationDiverged

    if isinstance(err, PhysicallyInvalid):
        return "physically_invalid"
    if isinstance(err, SimulationDiverged):
        partial = getattr(err, "partial", None)
        return "stopped" if partial is not None and partial.info.get("status") == "stopped" else "diverged"
    return "failed"


def execute(task: dict) -> dict:
    """Run one task (of :meth:`Spec.tasks`) and return its row; never raises but for
    ``KeyboardInterrupt`` (a failed run is a row with its status and message)."""
    from swmr.errors import SwmrError

    t0 = time.perf_counter()
    delay = os.environ.get("SWMR_TEST_SWEEP_DELAY")
    if delay:
        time.sleep(float(delay))
    if os.environ.get("SWMR_TEST_SWEEP_KILL") == task["run_id"]:
        import signal

        os.kill(os.getpid(), signal.SIGKILL)
    row: dict[str, Any] = {"run_id": task["run_id"], "status": "ok", "message": ""}
    row.update({f"param.{k}": v for k, v in task["params"].items()})
    engine = task.get("engine")
    result = None
    try:
        from swmr.simulate import simulate

        scenario = scenario_from_document(task["document"], task["base_path"])
        result = simulate(scenario, engine=engine)
    except SwmrError as err:
        row["status"], row["message"] = _status(err), " ".join(str(err).split())
        result = getattr(err, "partial", None)
    except Exception as err:  # noqa: BLE001 (any failure of one run is its row, never the sweep's end)
        row["status"] = "failed"
        row["message"] = " ".join(f"internal error: {type(err).__name__}: {err}".split())
    metrics: dict[str, float] = {}
    if result is not None and len(result):
        try:
            metrics = _metrics(result, task.get("point"))
        except Exception as err:  # noqa: BLE001 (metrics of a partial run may be undefined)
            if row["status"] == "ok":
                row["status"], row["message"] = "failed", f"metrics: {type(err).__name__}: {err}"
    row.update(metrics)
    row["wall_time_s"] = time.perf_counter() - t0
    row.update(_versions())
    info = result.info if result is not None else {}
    row["engine"] = str(info.get("engine", engine or "compiled"))
    if task.get("series") and result is not None and len(result):
        row[_SERIES] = result.df.reset_index(drop=True)
    return row


# --- the dataset ----------------------------------------------------------------------------------


def _write_row(runs: Path, row: dict) -> Path:
    """``runs/<run_id>.parquet`` from ``row``, complete or not at all; its time series first (if the
    row holds one) to ``series/<run_id>.parquet`` beside ``runs/``, likewise (a series without its
    row is a run still missing: written again when the sweep resumes)."""
    import pyarrow as pa

    row = dict(row)
    series = row.pop(_SERIES, None)
    if series is not None:
        folder = runs.parent / "series"
        folder.mkdir(exist_ok=True)
        _write_table(folder / f"{row['run_id']}.parquet", pa.Table.from_pandas(series, preserve_index=False))
    return _write_table(runs / f"{row['run_id']}.parquet", pa.Table.from_pylist([row]))


def _write_table(path: Path, table) -> Path:
    """The Parquet file ``path`` of ``table``, complete or not at all
    (:func:`swmr.result_files.write_atomically`)."""
    import pyarrow.parquet as pq

    from swmr.result_files import write_atomically

    return write_atomically(path, lambda fh: pq.write_table(table, fh))


def _done(runs: Path) -> set[str]:
    return {p.stem for p in runs.glob("*.parquet") if not p.name.startswith(".")}


def _lost(runs: Path) -> set[str]:
    """The run_ids of the rows "worker lost" (a failed row whose worker died, e.g. by the OOM killer:
    not a result of the run itself), run again when the sweep resumes (the new row replaces it)."""
    import pyarrow.parquet as pq

    lost = set()
    for rid in _done(runs):
        row = pq.read_table(runs / f"{rid}.parquet", columns=["status", "message"]).to_pylist()[0]
        if row["status"] == "failed" and str(row["message"]).startswith("worker lost"):
            lost.add(rid)
    return lost


def load_dataset(path: str | os.PathLike):
    """The rows of the sweep dataset ``path``: a DataFrame, one row per run file, sorted by run_id
    (temporary files ignored).

    Raises:
        ParameterError: If ``path`` is not a sweep dataset (no ``runs/`` folder).
    """
    import pandas as pd
    import pyarrow.parquet as pq

    runs = Path(path) / "runs"
    if not runs.is_dir():
        raise ParameterError("dataset", str(path), "is not a sweep dataset: it has no runs/ folder")
    files = sorted(p for p in runs.glob("*.parquet") if not p.name.startswith("."))
    if not files:
        return pd.DataFrame(columns=["run_id", "status", "message"])
    frames = [pq.read_table(f).to_pandas() for f in files]
    df = pd.concat(frames, ignore_index=True)
    return df.sort_values("run_id", kind="stable").reset_index(drop=True)


def _prepare(out: Path, spec: Spec) -> None:
    """Create the dataset folder, or check that it holds this spec's sweep."""
    spec_file = out / "spec.toml"
    if spec_file.exists():
        from swmr.scenario_file import tomllib

        old = tomllib.loads(spec_file.read_text(encoding="utf-8"))
        new = tomllib.loads(spec.text)
        if _canonical(old) != _canonical(new):
            raise ParameterError("--out", str(out), "holds the dataset of another sweep spec (its spec.toml differs); "
                                 "choose another --out")
    elif out.exists() and any(out.iterdir()):
        raise ParameterError("--out", str(out), "exists and is not a sweep dataset (no spec.toml); choose another --out")
    from swmr.result_files import write_text_atomically

    if not spec_file.exists():  # spec.toml first, whole: a kill before runs/ leaves a dataset that resumes
        out.mkdir(parents=True, exist_ok=True)
        write_text_atomically(spec_file, spec.text)
    (out / "runs").mkdir(exist_ok=True)


def default_out(spec: Spec) -> Path:
    """``sweeps/<spec name>`` beside the working directory, the dataset of a spec without ``--out``."""
    stem = spec.path.stem if spec.path is not None else "sweep"
    return Path("sweeps") / stem


def run(spec, out: str | os.PathLike | None = None, workers: int | None = None, scheduler: str | None = None, *,
        processes: int | None = None, progress: bool = False):
    """Run the sweep ``spec`` (a :class:`Spec`, a spec file, or a dict) into the dataset ``out``
    (default :func:`default_out`), only the runs it does not hold yet; returns
    :func:`load_dataset` of it.

    Args:
        workers: Start a ``distributed.LocalCluster`` of this many worker processes (one thread each).
        scheduler: The address of an existing Dask scheduler to run on (not with ``workers``).
        processes: Local default only: worker processes (default: the CPUs, at most the runs);
            1 runs here, one after the other.
        progress: A tqdm bar on stderr: done, failed, remaining, ETA.

    Raises:
        ParameterError: A bad spec, naming the key; a dataset of another spec at ``out``; pyarrow
            missing; a bad or unreachable ``scheduler``.
        ResultFileError: If another sweep is writing ``out``.
    """
    from swmr.result_files import FolderLock

    if not isinstance(spec, Spec):
        spec = Spec(spec) if isinstance(spec, dict) else Spec.load(spec)
    if workers is not None and scheduler is not None:
        raise ParameterError("workers", workers, "cannot be given with scheduler (the cluster has its own workers)")
    for name, n in (("workers", workers), ("processes", processes)):
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
            raise ParameterError(name, n, "must be an integer >= 1")
    out = Path(out) if out is not None else default_out(spec)
    try:
        import pyarrow.parquet  # noqa: F401 (the rows are Parquet files: refused before any run, not after the first)
    except ImportError:
        raise ParameterError("out", str(out), "is a Parquet dataset, which needs pyarrow: pip install \"swmr[parquet]\"") from None
    tasks = spec.tasks()
    _check_scenarios(spec, tasks)
    with _dask_client(workers, scheduler) as client, FolderLock(out):
        _prepare(out, spec)
        runs = out / "runs"
        for stale in [*runs.glob(".*.tmp"), *(out / "series").glob(".*.tmp")]:  # a kill's half-written file:
            stale.unlink(missing_ok=True)                                     # the lock says no one writes it
        done = _done(runs) - _lost(runs)
        foreign = done - {t["run_id"] for t in tasks}
        if foreign:
            raise ParameterError("--out", str(out), f"holds {len(foreign)} runs that are not of this spec (e.g. "
                                 f"{min(foreign)}): did the base scenario {spec.base_path} change? Choose another --out")
        todo = [t for t in tasks if t["run_id"] not in done]
        _run_tasks(todo, runs, total=len(tasks), done=len(done & {t["run_id"] for t in tasks}),
                   client=client, processes=processes, progress=progress)
    return load_dataset(out)


def _check_scenarios(spec: Spec, tasks: list[dict]) -> None:
    """Refuse, before running anything, a base scenario its loader refuses (a bad override), and a
    spec none of whose runs the loader reads (the tasks' resolved documents are read in order until
    one is read: one read for a good spec). A parameter value the loader refuses for some runs only
    is their failed rows, not the sweep's end."""
    try:
        scenario_from_document(spec.base, spec.base_path)
    except ParameterError as err:
        raise ParameterError(f"{spec.where}: base", str(spec.base_path), f"gives a scenario that cannot be read: {err}") from None
    first = None
    for task in tasks:
        try:
            scenario_from_document(task["document"], task["base_path"])
            return
        except Exception as err:  # noqa: BLE001 (another failure is the run's row: execute says it)
            first = first or err
    if isinstance(first, ParameterError):
        raise ParameterError(f"{spec.where}: parameter", [n for n, _ in spec.parameters],
                             f"gives no run whose scenario can be read (all {len(tasks)} refused); the first: {first}") from None


def _run_tasks(todo, runs: Path, *, total: int, done: int, client, processes, progress) -> None:
    from tqdm import tqdm

    failed = 0
    bar = tqdm(total=total, initial=done, unit="run", desc="sweep", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)

    def record(row: dict) -> None:
        nonlocal failed
        _write_row(runs, row)
        failed += row["status"] != "ok"
        bar.update(1)
        bar.set_postfix_str(f"done {bar.n}, failed {failed}, remaining {total - bar.n}")

    def lost(task: dict, err: BaseException) -> dict:  # the worker itself died or could not answer
        row = {"run_id": task["run_id"], "status": "failed",
               "message": " ".join(f"worker lost: {type(err).__name__}: {err}".split()), "wall_time_s": float("nan")}
        row.update({f"param.{k}": v for k, v in task["params"].items()})
        row.update(_versions())
        row["engine"] = str(task.get("engine") or "compiled")
        return row

    try:
        if not todo:
            return
        if client is not None:
            _run_dask(todo, record, lost, client)
            return
        n = processes if processes is not None else max(1, min(os.cpu_count() or 1, len(todo)))
        if n == 1:
            for task in todo:
                record(execute(task))
            return
        _run_pool(todo, record, lost, n)
    finally:
        bar.close()


def _pool(n: int):
    """A pool of ``n`` worker processes started by a fork server (not forked from this process: a
    forked worker would hold the dataset lock's descriptor and this process's ends of the pool's
    pipes, and outlive a SIGKILL of this process alone, waiting forever with the lock held). Each
    worker also watches this process and exits when it is gone (:func:`_worker_start`: the fork
    server alone is not enough, as a worker holds the write end of its own call queue), and gets
    this process's environment of now (the fork server keeps the one of its own start)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    context = multiprocessing.get_context("forkserver")
    context.set_forkserver_preload(_PRELOAD)  # imported once, by the fork server when it starts
    return ProcessPoolExecutor(max_workers=n, mp_context=context,
                               initializer=_worker_start, initargs=(dict(os.environ),))


_PRELOAD = ["swmr.sweep", "swmr.simulate", "swmr.scenario_file", "swmr.metrics", "pyarrow.parquet", "swmr.compiled.preload"]
"""Modules the fork server imports once, so that each worker forked from it starts warm (the last one
compiles or loads the simulation kernels: :mod:`swmr.compiled.preload`)."""


def _worker_start(environ: dict[str, str]) -> None:
    """In a worker: the environment ``environ``, and a daemon thread that ends the process
    (``os._exit``) once the process that started the pool has died (its sentinel,
    :func:`multiprocessing.parent_process`, readable)."""
    import multiprocessing
    import threading
    from multiprocessing.connection import wait as wait_for

    os.environ.clear()
    os.environ.update(environ)

    parent = multiprocessing.parent_process()
    if parent is None or parent.sentinel is None:
        return

    def watch() -> None:
        wait_for([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="swmr-sweep-parent-watch", daemon=True).start()


def _run_pool(todo, record, lost, n: int) -> None:
    """The tasks on a pool of ``n`` worker processes, at most ``2 n`` submitted at a time (so that a
    stop cancels little, and a worker that dies leaves few suspects). A worker killed by a signal
    breaks the pool: each run it held is run again alone, in a pool of its own; the one that breaks
    that pool too is a ``failed`` row ("worker lost"); the sweep goes on in a new pool."""
    from concurrent.futures import FIRST_COMPLETED, wait
    from concurrent.futures.process import BrokenProcessPool

    queue = list(reversed(todo))
    while queue:
        suspects, clean = [], False
        pool = _pool(n)
        try:
            pending: dict = {}
            broken = False
            while queue or pending:
                while queue and len(pending) < 2 * n and not broken:
                    try:
                        pending[pool.submit(execute, queue[-1])] = queue[-1]
                    except BrokenProcessPool:  # it broke since the last answer: the task stays queued
                        broken = True
                        break
                    queue.pop()
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    task = pending.pop(fut)
                    try:
                        row = fut.result()
                    except BrokenProcessPool:
                        suspects.append(task)
                        continue
                    record(row)
                if suspects or broken:  # the pool is broken: every pending run comes back so
                    for fut in wait(pending).done:
                        task = pending.pop(fut)
                        try:
                            record(fut.result())
                        except BrokenProcessPool:
                            suspects.append(task)
                    break
            clean = not suspects and not broken
        finally:  # a stop (Ctrl-C) or a broken pool: wait for nothing
            pool.shutdown(wait=clean, cancel_futures=True)
        for task in suspects:
            with _pool(1) as alone:
                try:
                    row = alone.submit(execute, task).result()
                except BrokenProcessPool as err:
                    row = lost(task, err)
            record(row)


_CONNECT_TIMEOUT_S = 10.0
"""How long to try to reach a ``scheduler`` [s] (Dask's default is 30 s)."""


@contextlib.contextmanager
def _dask_client(workers: int | None, scheduler: str | None):
    """The Dask client of ``scheduler`` (or of a LocalCluster of ``workers`` processes), None for the
    local default; opened before the dataset is touched, so that a bad or unreachable address is a
    :class:`ParameterError` naming it, with no dataset folder made."""
    if workers is None and scheduler is None:
        yield None
        return
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise ParameterError("workers" if workers is not None else "scheduler", workers or scheduler,
                             "needs Dask: pip install \"dask[distributed]\"") from None
    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=_CONNECT_TIMEOUT_S)
        except (ValueError, OSError, TimeoutError) as err:
            raise ParameterError("scheduler", scheduler, f"is no Dask scheduler that could be reached within "
                                 f"{_CONNECT_TIMEOUT_S:g} s (e.g. tcp://host:8786): {type(err).__name__}: "
                                 f"{' '.join(str(err).split())}") from None
    else:
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
        client = Client(cluster)
    try:
        yield client
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _run_dask(todo, record, lost, client) -> None:
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    futures = client.map(execute, todo, pure=False)
    by_key = {f.key: t for f, t in zip(futures, todo)}
    for fut in as_completed(futures):
        try:
            row = fut.result()
        except KilledWorker as err:  # the run killed its workers (distributed.scheduler allowed-failures times)
            row = lost(by_key[fut.key], err)
        record(row)
