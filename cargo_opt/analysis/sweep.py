"""A resumable sweep: one function evaluated at many points, in parallel, logged as it goes.

Model-agnostic: a *point* is a dict of JSON-able inputs (its stable key is
the canonical JSON text, :func:`point_key`), the *worker* is a module-level
function ``worker(context, point) -> dict`` (importable by name, so that it
pickles by reference), and ``context`` is a JSON-able dict shared by every
point (e.g. model parameters and protocol settings). Workers never receive
CasADi objects: each worker process rebuilds what it needs from ``context``
and caches it (see :mod:`cargo_opt.models.cargo.cache`), because CasADi
Functions pickle only partly and only within one CasADi version.

**The log.** Every finished point is appended to a JSON-lines file at once
(write, flush, ``os.fsync``), one record per line::

    {"sweep": "pkg.module:worker", "context": {...}, "backend": "compiled"}   <- first line, the header
    {"key": "...", "point": {...}, "status": "ok", "result": {...}, "error": null, "wall_time": 0.93, ...}
    {"key": "...", "point": {...}, "status": "failed", "result": null, "error": "ValueError: ...", ...}

(``wall_time``: the point's wall time [s]; ``peak_rss_mb``: the peak resident memory so far of the process
that computed it, :func:`peak_rss_mb`, absent from logs written before it was recorded; ``stderr_dropped``
when the point kept messages off stderr), so a sweep stopped in any way (Ctrl-C, a kill, a crash, a lost
machine) loses at most the points that were running. **Resume**: :func:`run_sweep` reads the
log, drops a torn last line (a write cut off by a kill), checks that the
header matches this sweep (same worker, same context: mixing results of
different settings would be silent corruption), and evaluates only the
points not yet in it. A log that cannot be one (not a file, a first line
that is not this sweep's header) is refused with
:class:`~cargo_opt.analysis.sweep_log.SweepLogError`
(invalid input: the command line exits 2); a later line that is not a
complete record (not JSON, JSON of another shape, a ``result`` that is not
a mapping, a NaN or an infinity, which the log never holds, or a result whose fields the worker's own
``check_result(point, result)`` refuses: a text where a number belongs, a key missing) is reported on
stderr as ``FILE:LINE: ...`` and skipped, so its point is computed again and every good line is kept.
Records are stored and returned in their JSON form (NaN and infinities as null, see
:mod:`cargo_opt.report.jsonfile`), for fresh
and reused points alike, so the assembled result of a resumed sweep equals
an uninterrupted one's, except for ``wall_time`` and ``peak_rss_mb``. Records of points that are
not in the current list (e.g. after the grid was changed) stay in the log
and are ignored. A point whose worker raised an exception is recorded as
``failed`` with the message and counts as done (it is deterministic, so
resuming would only fail again); the sweep goes on.

**Executors** (:class:`Executor`): ``local`` runs a process pool with one
worker per core (``workers=1`` runs in this process, for tests and
debugging); ``dask`` sends the points to a ``distributed`` scheduler at
``address``, or to a :class:`distributed.LocalCluster` of ``workers``
processes started for the sweep when no address is given.

**Batches.** A worker may carry ``batch(context, points) -> [result, ...]``,
the same results for several points in one call (e.g. protocol runs with
less work per run); a local pool then hands each process ``BATCH`` points
at a time (:func:`evaluate_batch`; a batch that raises is evaluated point by
point, so that each error is its point's), and the log holds one record per
point as before. In this process and on dask points go one at a time.

**Points that follow.** ``run_sweep(..., follow=f)`` calls ``f(record)`` in
this process for every finished record (those already in the log first,
in point order) and evaluates the points it returns as well, as soon as
they are returned: a sweep of points that start from others' results
(each grid point of a continuation once its neighbours are done) keeps
every worker busy without waiting for a whole wave to finish. The result
holds the records of the given points, then of the followed ones in the
order they came.

**Ctrl-C** stops cleanly at any moment: points not started are cancelled,
points already started in a local pool finish and are logged (about one per
worker, one batch with a ``batch`` worker; a second Ctrl-C stops at once), the worker processes are ended, and
:class:`SweepInterrupted` says how many points are saved, so the caller can
tell the user how to resume. Ctrl-C reaches the whole process group; the
pool's processes ignore it from their first instruction (the forkserver
preloads :mod:`cargo_opt.analysis.ignore_sigint`, and is started with SIGINT
blocked), so that only this process decides, and it does so in one place:
its SIGINT handler only sets a flag that the loop collecting the results
reads, so no ``KeyboardInterrupt`` can tear the pool's own bookkeeping.
A progress bar (tqdm) goes to stderr when stderr is a terminal.
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import json
import multiprocessing
import resource
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from collections.abc import Callable, Iterator, Mapping, Sequence

from cargo_opt import interrupts
from cargo_opt.analysis.sweep_log import SweepError, Worker, _append, _header, _normalised, point_key, read_log
from cargo_opt.analysis.executor import Executor
from cargo_opt.report.jsonfile import json_safe

#: Points a local pool gives one task of a worker with a ``batch`` (see the module docs).
BATCH = 8


class SweepInterrupted(Exception):
    """Ctrl-C stopped the sweep; ``done`` of ``total`` points are saved in ``log``."""

    def __init__(self, done: int, total: int, log: Path):
        self.done, self.total, self.log = done, total, log
        super().__init__(f"interrupted: {done} of {total} points done and saved in {log}")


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
    """One point's log record; runs in the worker process. Exceptions become ``failed`` records.

    A point whose computation a stop signal cut short is no result, whatever CasADi made of the signal (an
    error, an IPOPT status): it raises ``KeyboardInterrupt`` instead (:mod:`cargo_opt.interrupts`), so that
    it is never logged.
    """
    started, noise = time.perf_counter(), _noise()
    try:
        result, error, status = worker(context, point), None, "ok"
    except Exception as err:  # noqa: BLE001  (any error of one point is that point's result)
        result, error, status = None, f"{type(err).__name__}: {err}", "failed"
    interrupts.check()
    record = {"key": point_key(point), "point": point, "status": status, "result": result, "error": error,
              "wall_time": time.perf_counter() - started, "peak_rss_mb": peak_rss_mb()}
    quiet = {name: count - noise.get(name, 0) for name, count in _noise().items() if count > noise.get(name, 0)}
    if quiet:  # what this point kept off stderr, wherever it ran (see noise_of)
        record["stderr_dropped"] = quiet
    return record


def evaluate_batch(worker: Worker, context: dict, points: Sequence[dict]) -> list[dict]:
    """The log records of ``points`` from one call of ``worker.batch``; runs in the worker process.

    Each record's wall time is its share of the call's. When the call
    raises, every point is evaluated alone (:func:`evaluate`), so that an
    error is recorded with the point that caused it.
    """
    started, noise = time.perf_counter(), _noise()
    try:
        results = worker.batch(context, list(points))
    except Exception:  # noqa: BLE001  (which point failed, and why, is found point by point)
        interrupts.check()  # unless a stop signal cut the batch short: then nothing of it is a result
        return [evaluate(worker, context, point) for point in points]
    interrupts.check()
    share = (time.perf_counter() - started) / max(1, len(points))
    peak = peak_rss_mb()
    records = [{"key": point_key(point), "point": point, "status": "ok", "result": result, "error": None,
                "wall_time": share, "peak_rss_mb": peak} for point, result in zip(points, results)]
    quiet = {name: count - noise.get(name, 0) for name, count in _noise().items() if count > noise.get(name, 0)}
    if quiet and records:
        records[0]["stderr_dropped"] = quiet
    return records


def peak_rss_mb() -> float:
    """This process's peak resident memory so far [MB of 2**20 bytes] (``getrusage``'s ``ru_maxrss``: KiB on Linux,
    bytes on macOS). Each point's record carries it from the process that computed it: the parent of a pool cannot
    see its workers' peaks, which are children of the forkserver, not its own."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 1024


def _noise() -> dict[str, int]:
    """This process's counts of what was kept off stderr (:mod:`cargo_opt.quiet`, the node-flow Callbacks)."""
    from cargo_opt import quiet

    callbacks = sys.modules.get("cargo_opt.hybrid.node_flows.callbacks")
    failures = sum(callbacks.failures.values()) if callbacks is not None else 0
    return {**quiet.summary(), **({"callback_failures": failures} if failures else {})}


#: What the points computed by this process's sweeps kept off stderr, summed over their records (the points of
#: worker processes included): the result's provenance reports it.
computed_noise: dict[str, int] = {}


# --- executors --------------------------------------------------------------

class _InProcess:
    """Evaluate one point after the other in this process."""

    def __init__(self):
        self.queue: collections.deque = collections.deque()

    def results(self, worker: Worker, context: dict, points: Sequence[dict]) -> Iterator[dict]:
        self.queue.extend(points)
        while self.queue:
            yield evaluate(worker, context, self.queue.popleft())

    def add(self, worker: Worker, context: dict, points: Sequence[dict]) -> None:
        self.queue.extend(points)

    def stop(self) -> Iterator[dict]:
        return iter(())

    def close(self) -> None:
        pass


class _LocalPool:
    """A process pool (forkserver where available: no fork of a multi-threaded parent) that Ctrl-C cannot tear.

    While results are collected, SIGINT only sets a flag (:meth:`_on_sigint`):
    the first stops the points not started and lets the started ones finish
    and be logged, the second stops at once. Either way :meth:`results` ends by
    raising ``KeyboardInterrupt`` in one known place, and :meth:`close` ends
    the worker processes that are still running.
    """

    #: [s] between looks at the Ctrl-C flag while waiting for results.
    POLL = 0.2
    #: [s] a worker process is given to end after SIGTERM before it is killed.
    GRACE = 5.0

    def __init__(self, executor: Executor):
        self.executor = executor
        self.pool: concurrent.futures.ProcessPoolExecutor | None = None
        self.pending: set[concurrent.futures.Future] = set()
        self.interrupts = 0

    def _on_sigint(self, signum, frame) -> None:
        interrupts.note(signum)
        self.interrupts += 1 if signum == signal.SIGINT else 2  # SIGTERM, SIGHUP: stop at once
        if self.interrupts == 1:
            print("interrupted: logging the points already started (about one per worker; Ctrl-C again to stop "
                  "at once)", file=sys.stderr)

    def _start(self, worker: Worker, context: dict, points: Sequence[dict]) -> None:
        """Start the pool and submit every point with SIGINT blocked here, so that every process starts without it."""
        methods = multiprocessing.get_all_start_methods()
        mp_context = multiprocessing.get_context("forkserver" if "forkserver" in methods else None)
        if mp_context.get_start_method() == "forkserver":
            mp_context.set_forkserver_preload(["cargo_opt.analysis.ignore_sigint"])
            from multiprocessing import resource_tracker  # it unblocks SIGINT after starting: start it first
            resource_tracker.ensure_running()
        with _stop_signals_blocked():
            self.pool = concurrent.futures.ProcessPoolExecutor(self.executor.worker_count, mp_context=mp_context,
                                                               initializer=interrupts.worker_started)
            self._submit(worker, context, points)

    def _submit(self, worker: Worker, context: dict, points: Sequence[dict]) -> None:
        if getattr(worker, "batch", None) is not None:
            self.pending.update(self.pool.submit(evaluate_batch, worker, context, points[i:i + BATCH])
                                for i in range(0, len(points), BATCH))
        else:
            self.pending.update(self.pool.submit(evaluate, worker, context, point) for point in points)

    def add(self, worker: Worker, context: dict, points: Sequence[dict]) -> None:
        """More points for the running pool (a process it starts for them starts without SIGINT, as in _start);
        none after a Ctrl-C."""
        if self.interrupts:
            return
        with _stop_signals_blocked():
            self._submit(worker, context, points)

    def results(self, worker: Worker, context: dict, points: Sequence[dict]) -> Iterator[dict]:
        # a process started with a stop signal ignored (nohup, a background job of a script) keeps ignoring it
        main = threading.current_thread() is threading.main_thread()
        handled = [s for s in interrupts.STOP_SIGNALS if main and signal.getsignal(s) is not signal.SIG_IGN]
        previous = {s: signal.signal(s, self._on_sigint) for s in handled}
        try:
            self._start(worker, context, points)
            while self.pending and self.interrupts < 2:
                finished, _ = concurrent.futures.wait(self.pending, timeout=self.POLL,
                                                      return_when=concurrent.futures.FIRST_COMPLETED)
                if self.interrupts:
                    for future in list(self.pending):
                        if future.cancel():
                            self.pending.discard(future)
                for future in finished:
                    self.pending.discard(future)
                    if not future.cancelled():
                        yield from self._records(future)
        finally:
            for signum, handler in previous.items():
                signal.signal(signum, handler)
        if self.interrupts:
            raise KeyboardInterrupt

    @staticmethod
    def _records(future: concurrent.futures.Future) -> list[dict]:
        """The records of a finished task (one point's, or a batch's)."""
        try:
            result = future.result()
            return result if isinstance(result, list) else [result]
        except concurrent.futures.process.BrokenProcessPool as err:
            raise SweepError(f"a worker process died ({err}); the finished points are saved") from None

    def stop(self) -> Iterator[dict]:
        return iter(())  # results() has logged what there is to log

    def close(self) -> None:
        """Shut the pool down; worker processes still running (interrupted, failed) are terminated and joined."""
        if self.pool is None:
            return
        if not self.pending:
            self.pool.shutdown(wait=True)
            self.pool = None
            return
        processes = list((self.pool._processes or {}).values())  # noqa: SLF001  (no public handle on them)
        self.pool.shutdown(wait=False, cancel_futures=True)
        for process in processes:
            process.terminate()
        deadline = time.monotonic() + self.GRACE
        for process in processes:
            process.join(max(0.0, deadline - time.monotonic()))
            if process.is_alive():
                process.kill()
                process.join()
        # the pool's manager thread sees its processes gone and closes its queues; joining it and dropping the
        # pool releases their semaphores, which the resource tracker would otherwise report as leaked
        self.pool.shutdown(wait=True)
        self.pool = None


@contextlib.contextmanager
def _stop_signals_blocked():
    """Stop signals blocked in this (main) thread meanwhile: a process started now starts without them; one that
    came meanwhile is delivered at the end, to the handler of the caller."""
    masked = threading.current_thread() is threading.main_thread()
    if masked:
        signal.pthread_sigmask(signal.SIG_BLOCK, set(interrupts.STOP_SIGNALS))
    try:
        yield
    finally:
        if masked:
            signal.pthread_sigmask(signal.SIG_UNBLOCK, set(interrupts.STOP_SIGNALS))


class _Dask:
    """A ``distributed`` client: of the scheduler at ``address``, or of a LocalCluster started here."""

    def __init__(self, executor: Executor):
        try:
            import distributed
        except ImportError:
            raise SweepError("the dask executor needs the 'distributed' package: "
                             "pip install 'cargo_opt[dask]'") from None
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
        self.stream = self.distributed.as_completed()
        self.add(worker, context, points)
        return self._completed()

    def add(self, worker: Worker, context: dict, points: Sequence[dict]) -> None:
        for point in points:
            future = self.client.submit(evaluate, worker, context, point, pure=False)
            self.points[future.key] = point
            self.pending.append(future)
            self.stream.add(future)

    def _completed(self) -> Iterator[dict]:
        for future in self.stream:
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
              description: str = "points", follow: Callable[[dict], Sequence[Mapping[str, Any]]] | None = None,
              total: int | None = None) -> SweepResult:
    """Evaluate ``worker(context, point)`` at every point not yet in ``log``; records in point order.

    ``progress``: show a progress bar on stderr (None: only when stderr is a
    terminal). ``follow(record) -> points``: more points, evaluated as they
    are returned (module docs); ``total``: how many points the sweep will
    have with them (the progress bar's length). Raises
    :class:`SweepInterrupted` on Ctrl-C (the finished points stay in the log)
    and :class:`SweepError` if the log cannot be used.
    """
    started = time.perf_counter()
    executor = executor or Executor()
    log = Path(log)  # a worker may carry check_result(point, result) -> str: its check of a logged result
    points = [json.loads(point_key(p)) for p in points]
    keys = [point_key(p) for p in points]
    if len(set(keys)) != len(keys):
        raise ValueError("the sweep has duplicate points")
    context = json.loads(json.dumps(json_safe(dict(context)), allow_nan=False))
    header = _header(worker, context)
    check_result = getattr(worker, "check_result", None)  # the worker's own check of a logged result's fields
    done = read_log(log, header, check_result)
    wanted = set(keys)

    def followed(record: dict) -> list[dict]:
        """The new points that ``record`` lets start (those already logged followed on at once)."""
        fresh, queue = [], [record]
        while follow is not None and queue:
            for point in follow(queue.pop(0)):
                point = json.loads(point_key(point))
                key = point_key(point)
                if key in wanted:
                    continue
                wanted.add(key)
                points.append(point)
                keys.append(key)
                if key in done:
                    queue.append(done[key])
                else:
                    fresh.append(point)
        return fresh

    todo = [p for p, key in zip(points, keys) if key not in done]
    for key in list(keys):
        if key in done:
            todo.extend(followed(done[key]))
    reused = sum(key in done for key in keys)
    computed = 0
    if todo:
        from tqdm import tqdm  # here, not at the top: the command line starts without it

        log.parent.mkdir(parents=True, exist_ok=True)
        fresh = not log.exists() or log.stat().st_size == 0
        bar = tqdm(total=max(total or 0, len(points)), initial=reused, desc=description, unit="pt", file=sys.stderr,
                   disable=(not sys.stderr.isatty()) if progress is None else not progress, dynamic_ncols=True)
        session = _session(executor)
        try:
            with open(log, "a", encoding="utf-8") as stream:
                if fresh:
                    _append(stream, json.dumps(header))

                def record(raw: dict) -> None:
                    nonlocal computed
                    for name, count in raw.get("stderr_dropped", {}).items():
                        computed_noise[name] = computed_noise.get(name, 0) + count
                    line, parsed = _normalised(raw)
                    _append(stream, line)
                    if parsed["key"] in wanted:
                        done.setdefault(parsed["key"], parsed)
                    computed += 1
                    bar.update()
                    more = followed(parsed)
                    if more:
                        bar.total = max(bar.total, len(points))
                        session.add(worker, context, more)

                try:
                    for raw in session.results(worker, context, todo):
                        record(raw)
                except KeyboardInterrupt:
                    try:
                        for raw in session.stop():
                            record(raw)
                    except KeyboardInterrupt:  # a second Ctrl-C: stop logging them
                        pass
                    # count what the log holds: a Ctrl-C between a record's write and its
                    # bookkeeping above must not make the message disagree with the file
                    stream.flush()
                    saved = read_log(log, header, check_result)
                    raise SweepInterrupted(sum(k in saved for k in keys), len(points), log) from None
        finally:
            bar.close()
            session.close()
    return SweepResult(points=points, records=[done[key] for key in keys], computed=computed, reused=reused,
                       wall_time=time.perf_counter() - started)
