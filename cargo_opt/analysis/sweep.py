"""A resumable sweep: one function evaluated at many points, in parallel, logged as it goes.

Model-agnostic: a *point* is a dict of JSON-able inputs (its stable key is
the canonical JSON text, :func:`point_key`), the *worker* is a module-level
function ``worker(context, point) -> dict`` (importable by name, so that it
pickles by reference), and ``context`` is a JSON-able dict shared by every
point (e.g. model parameters and protocol settings). Workers never receive
CasADi objects: each worker process rebuilds what it needs from ``context``
and caches it (see :mod:`cargo_opt.analysis.model_cache`), because CasADi
Functions pickle only partly and only within one CasADi version
(``shared/design/casadi-notes.md``, "Processes and clusters").

**The log.** Every finished point is appended to a JSON-lines file at once
(write, flush, ``os.fsync``), one record per line::

    {"sweep": "pkg.module:worker", "context": {...}}          <- first line, the header
    {"key": "...", "point": {...}, "status": "ok", "result": {...}, "error": null, "wall_time": 0.93}
    {"key": "...", "point": {...}, "status": "failed", "result": null, "error": "ValueError: ...", "wall_time": 0.01}

so a sweep stopped in any way (Ctrl-C, a kill, a crash, a lost machine) loses
at most the points that were running. **Resume**: :func:`run_sweep` reads the
log, drops a torn last line (a write cut off by a kill), checks that the
header matches this sweep (same worker, same context: mixing results of
different settings would be silent corruption), and evaluates only the
points not yet in it. Records are stored and returned in their JSON form
(NaN and infinities as null, see :mod:`cargo_opt.report.jsonfile`), for fresh
and reused points alike, so the assembled result of a resumed sweep equals
an uninterrupted one's, except for ``wall_time``. Records of points that are
not in the current list (e.g. after the grid was changed) stay in the log
and are ignored. A point whose worker raised an exception is recorded as
``failed`` with the message and counts as done (it is deterministic, so
resuming would only fail again); the sweep goes on.

**Executors** (:class:`Executor`): ``local`` runs a process pool with one
worker per core (``workers=1`` runs in this process, for tests and
debugging); ``dask`` sends the points to a ``distributed`` scheduler at
``address``, or to a :class:`distributed.LocalCluster` of ``workers``
processes started for the sweep when no address is given.

**Ctrl-C** stops cleanly: points not started are cancelled, points already
started in a local pool finish and are logged (about one per worker; a
second Ctrl-C stops logging them), and :class:`SweepInterrupted` says how
many points are saved, so the caller can tell the user how to resume.
A progress bar (tqdm) goes to stderr when stderr is a terminal.
"""

from __future__ import annotations

import concurrent.futures
import importlib
import json
import multiprocessing
import os
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Mapping, Sequence

from tqdm import tqdm

from cargo_opt.report.jsonfile import json_safe

EXECUTORS = ("local", "dask")

Worker = Callable[[dict, dict], dict]


class SweepError(RuntimeError):
    """A sweep that cannot go on: a log of another sweep, a corrupt log, a worker pool that died."""


class SweepInterrupted(Exception):
    """Ctrl-C stopped the sweep; ``done`` of ``total`` points are saved in ``log``."""

    def __init__(self, done: int, total: int, log: Path):
        self.done, self.total, self.log = done, total, log
        super().__init__(f"interrupted: {done} of {total} points done and saved in {log}")


def point_key(point: Mapping[str, Any]) -> str:
    """The stable identity of a point: its canonical JSON text (sorted keys, no spaces)."""
    return json.dumps(json_safe(dict(point)), sort_keys=True, separators=(",", ":"), allow_nan=False)


def worker_name(worker: Worker) -> str:
    """``module:qualname`` of a module-level function; ValueError for lambdas, closures, methods of locals."""
    module, qualname = getattr(worker, "__module__", None), getattr(worker, "__qualname__", "")
    target: Any = importlib.import_module(module) if module else None
    for part in qualname.split("."):
        target = getattr(target, part, None)
    if target is not worker:
        raise ValueError(f"the sweep worker {worker!r} must be a module-level function (importable by name, so that "
                         "it pickles for worker processes)")
    return f"{module}:{qualname}"


@dataclass(frozen=True)
class Executor:
    """Where points are evaluated: ``kind`` local or dask; ``workers`` (None: all cores); dask ``address``."""

    kind: str = "local"
    workers: int | None = None
    address: str | None = None

    def __post_init__(self):
        if self.kind not in EXECUTORS:
            raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {self.kind!r}")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")
        if self.address is not None and self.kind != "dask":
            raise ValueError("an address is only used by the dask executor")

    @property
    def worker_count(self) -> int:
        return self.workers or os.cpu_count() or 1

    def describe(self) -> str:
        if self.kind == "dask":
            return f"dask scheduler at {self.address}" if self.address else f"dask LocalCluster of {self.worker_count} processes"
        return "this process" if self.worker_count == 1 else f"{self.worker_count} local processes"


@dataclass
class SweepResult:
    """The records of every point, in point order, and what this call did."""

    points: list[dict]
    records: list[dict]
    computed: int  # points evaluated by this call
    reused: int  # points read from the log
    wall_time: float  # [s] of this call

    @property
    def failed(self) -> list[dict]:
        return [r for r in self.records if r["status"] != "ok"]


def evaluate(worker: Worker, context: dict, point: dict) -> dict:
    """One point's log record; runs in the worker process. Exceptions become ``failed`` records."""
    started = time.perf_counter()
    try:
        result, error, status = worker(context, point), None, "ok"
    except Exception as err:  # noqa: BLE001  (any error of one point is that point's result)
        result, error, status = None, f"{type(err).__name__}: {err}", "failed"
    return {"key": point_key(point), "point": point, "status": status, "result": result, "error": error,
            "wall_time": time.perf_counter() - started}


def _normalised(record: dict) -> tuple[str, dict]:
    """The record's log line and the record as read back from it (what every caller sees)."""
    line = json.dumps(json_safe(record), allow_nan=False)
    return line, json.loads(line)


# --- the log ----------------------------------------------------------------

def _header(worker: Worker, context: dict) -> dict:
    return _normalised({"sweep": worker_name(worker), "context": context})[1]


def read_log(log: Path, header: dict) -> dict[str, dict]:
    """Records already in ``log`` by key (empty if it does not exist); drops a torn last line.

    Raises :class:`SweepError` if the log belongs to another sweep or a
    complete line is not a record.
    """
    if not log.exists():
        return {}
    data = log.read_bytes()
    complete = data.rfind(b"\n") + 1
    if complete < len(data):  # a write cut off by a kill: truncate so that appends start on a fresh line
        with open(log, "r+b") as stream:
            stream.truncate(complete)
    lines = data[:complete].decode("utf-8").splitlines()
    if not lines:
        return {}
    try:
        parsed = [json.loads(line) for line in lines]
    except json.JSONDecodeError as err:
        bad = next(i for i, line in enumerate(lines, 1) if not _parses(line))
        raise SweepError(f"{log}:{bad}: not a sweep record ({err.msg}); the log is corrupt: move it aside to start "
                         "afresh") from None
    first, records = parsed[0], parsed[1:]
    if first != header:
        raise SweepError(f"{log} was written by another sweep ({_difference(first, header)}); move it aside or "
                         "write to another folder")
    done: dict[str, dict] = {}
    for record in records:
        done.setdefault(record["key"], record)
    return done


def _parses(line: str) -> bool:
    try:
        json.loads(line)
    except json.JSONDecodeError:
        return False
    return True


def _difference(found: Any, expected: Any, path: str = "") -> str:
    """The first differing entry of two headers, e.g. ``context.protocol.cycles is 8, now 50``."""
    if isinstance(found, dict) and isinstance(expected, dict):
        for key in sorted(set(found) | set(expected), key=str):
            if found.get(key) != expected.get(key):
                return _difference(found.get(key), expected.get(key), f"{path}.{key}" if path else str(key))
    return f"{path or 'header'} is {found!r} there, {expected!r} now"


def _append(stream, line: str) -> None:
    stream.write(line + "\n")
    stream.flush()
    os.fsync(stream.fileno())


# --- executors --------------------------------------------------------------

class _InProcess:
    """Evaluate one point after the other in this process."""

    def results(self, worker: Worker, context: dict, points: Sequence[dict]) -> Iterator[dict]:
        return (evaluate(worker, context, point) for point in points)

    def stop(self) -> Iterator[dict]:
        return iter(())

    def close(self) -> None:
        pass


def _ignore_sigint() -> None:
    """Pool worker initializer: Ctrl-C is the parent's to handle (it reaches the whole process group)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class _LocalPool:
    """A process pool (forkserver where available: no fork of a multi-threaded parent)."""

    def __init__(self, executor: Executor):
        methods = multiprocessing.get_all_start_methods()
        context = multiprocessing.get_context("forkserver" if "forkserver" in methods else None)
        self.pool = concurrent.futures.ProcessPoolExecutor(executor.worker_count, mp_context=context,
                                                           initializer=_ignore_sigint)
        self.pending: set[concurrent.futures.Future] = set()

    def results(self, worker: Worker, context: dict, points: Sequence[dict]) -> Iterator[dict]:
        self.pending = {self.pool.submit(evaluate, worker, context, point) for point in points}
        return self._completed(list(self.pending))

    def _completed(self, futures) -> Iterator[dict]:
        for future in concurrent.futures.as_completed(futures):
            self.pending.discard(future)
            try:
                yield future.result()
            except concurrent.futures.process.BrokenProcessPool as err:
                raise SweepError(f"a worker process died ({err}); the finished points are saved") from None

    def stop(self) -> Iterator[dict]:
        running = [future for future in self.pending if not future.cancel()]
        return self._completed(running)

    def close(self) -> None:
        self.pool.shutdown(wait=True, cancel_futures=True)


class _Dask:
    """A ``distributed`` client: of the scheduler at ``address``, or of a LocalCluster started here."""

    def __init__(self, executor: Executor):
        try:
            import distributed
        except ImportError:
            raise SweepError("the dask executor needs the 'distributed' package: pip install 'cargo_opt[dask]'") from None
        self.distributed = distributed
        self.cluster = None
        if executor.address is None:
            self.cluster = distributed.LocalCluster(n_workers=executor.worker_count, threads_per_worker=1,
                                                    processes=True, dashboard_address=None)
        try:
            self.client = distributed.Client(executor.address or self.cluster, timeout="30s")
        except OSError as err:
            self._close_cluster()
            raise SweepError(f"cannot reach the dask scheduler at {executor.address}: {err}") from None
        self.pending: list = []
        self.points: dict[str, dict] = {}  # future key -> point

    def results(self, worker: Worker, context: dict, points: Sequence[dict]) -> Iterator[dict]:
        for point in points:
            future = self.client.submit(evaluate, worker, context, point, pure=False)
            self.points[future.key] = point
            self.pending.append(future)
        return self._completed()

    def _completed(self) -> Iterator[dict]:
        for future in self.distributed.as_completed(self.pending):
            self.pending.remove(future)
            try:
                yield future.result()
            except Exception as err:  # noqa: BLE001  (e.g. KilledWorker: this point crashed its workers)
                point = self.points[future.key]
                yield {"key": point_key(point), "point": point, "status": "failed", "result": None,
                       "error": f"{type(err).__name__}: {err}", "wall_time": 0.0}

    def stop(self) -> Iterator[dict]:
        self.client.cancel(self.pending)
        self.pending = []
        return iter(())

    def close(self) -> None:
        self.client.close()
        self._close_cluster()

    def _close_cluster(self) -> None:
        if self.cluster is not None:
            self.cluster.close()


def _session(executor: Executor):
    if executor.kind == "dask":
        return _Dask(executor)
    return _InProcess() if executor.worker_count == 1 else _LocalPool(executor)


# --- the sweep --------------------------------------------------------------

def run_sweep(worker: Worker, points: Sequence[Mapping[str, Any]], context: Mapping[str, Any], log: str | Path,
              executor: Executor | None = None, progress: bool | None = None,
              description: str = "points") -> SweepResult:
    """Evaluate ``worker(context, point)`` at every point not yet in ``log``; records in point order.

    ``progress``: show a progress bar on stderr (None: only when stderr is a
    terminal). Raises :class:`SweepInterrupted` on Ctrl-C (the finished points
    stay in the log) and :class:`SweepError` if the log cannot be used.
    """
    started = time.perf_counter()
    executor = executor or Executor()
    log = Path(log)
    points = [json.loads(point_key(p)) for p in points]
    keys = [point_key(p) for p in points]
    if len(set(keys)) != len(keys):
        raise ValueError("the sweep has duplicate points")
    context = json.loads(json.dumps(json_safe(dict(context)), allow_nan=False))
    header = _header(worker, context)
    done = read_log(log, header)
    wanted = set(keys)
    reused = sum(key in done for key in keys)
    todo = [p for p, key in zip(points, keys) if key not in done]
    computed = 0
    if todo:
        log.parent.mkdir(parents=True, exist_ok=True)
        fresh = not log.exists() or log.stat().st_size == 0
        bar = tqdm(total=len(points), initial=reused, desc=description, unit="pt", file=sys.stderr,
                   disable=(not sys.stderr.isatty()) if progress is None else not progress, dynamic_ncols=True)
        session = _session(executor)
        try:
            with open(log, "a", encoding="utf-8") as stream:
                if fresh:
                    _append(stream, json.dumps(header))

                def record(raw: dict) -> None:
                    nonlocal computed
                    line, parsed = _normalised(raw)
                    _append(stream, line)
                    if parsed["key"] in wanted:
                        done.setdefault(parsed["key"], parsed)
                    computed += 1
                    bar.update()

                try:
                    for raw in session.results(worker, context, todo):
                        record(raw)
                except KeyboardInterrupt:
                    bar.write("interrupted: logging the points already started (about one per worker)",
                              file=sys.stderr)
                    try:
                        for raw in session.stop():
                            record(raw)
                    except KeyboardInterrupt:  # a second Ctrl-C: stop logging them
                        pass
                    # count what the log holds: a Ctrl-C between a record's write and its
                    # bookkeeping above must not make the message disagree with the file
                    stream.flush()
                    saved = read_log(log, header)
                    raise SweepInterrupted(sum(k in saved for k in keys), len(points), log) from None
        finally:
            bar.close()
            session.close()
    return SweepResult(points=points, records=[done[key] for key in keys], computed=computed, reused=reused,
                       wall_time=time.perf_counter() - started)
