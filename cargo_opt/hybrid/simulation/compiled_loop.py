"""The compiled loop: one run by the system's compiled library (method "dop853"), its log turned into the result.

The run itself is a single C call (:class:`~cargo_opt.hybrid.compiled.Session`);
here the event log becomes :class:`Event` and :class:`Segment` objects and
the stop code a status and message, the same as the CVODES loop's.
:func:`run_batch` runs many through one library and returns each completed
run's samples and event log as arrays (:class:`LoggedRun`) without those
objects, for post-processing over whole columns.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from cargo_opt.hybrid.compiled import FAILURES, MAX_EVENTS, NO_OUTCOME, REACHED, ZENO, CompiledModes, Session
from cargo_opt.hybrid.compiled.session import shared_workspace
from cargo_opt.hybrid.simulation.results import COMPLETED, Event, LoggedRun, RunLog, Segment, SimulationResult
from cargo_opt.hybrid.simulation.rules import RunSettings, Stop, choose_outcome, zeno_message

if TYPE_CHECKING:
    from cargo_opt.hybrid.simulation.simulator import Simulator


def run_compiled(sim: Simulator, modes: CompiledModes, grid, settings: RunSettings, p: np.ndarray, t0: float,
                  x0: np.ndarray, mode: str, t_end: float) -> SimulationResult:
    """One run by the compiled library (method "dop853"): a single C call, its event log turned into the result."""
    wall = time.perf_counter()
    session = _session(sim, modes, grid, settings, p)
    return _result(sim, session, session.run(mode, t0, x0), settings, p, t0, x0, t_end, wall)


def _session(sim: Simulator, modes: CompiledModes, grid, settings: RunSettings, p: np.ndarray) -> Session:
    """The driver's buffers and settings for one run of ``sim`` on ``grid``."""
    lattice, output = grid.lattice()
    return Session(modes, p, lattice, output, record_events=grid.records_events, rtol=sim.rtol, atol=sim.atol,
                   event_tol=settings.event_time_tol, hmax=settings.window, eps=settings.guard_zero_tol,
                   max_steps=sim.max_num_steps, max_events=settings.max_events,
                   zeno_events=settings.zeno_events, zeno_window=settings.zeno_window,
                   workspace=shared_workspace(modes, settings.zeno_events))


def _result(sim: Simulator, session: Session, code: int, settings: RunSettings, p: np.ndarray, t0: float,
            x0: np.ndarray, t_end: float, wall: float) -> SimulationResult:
    """The SimulationResult of a finished session whose last C call returned ``code``."""
    system, names, nx = sim.system, session.modes.mode_names, sim.system.nx
    c = session.call
    events, segments = [], []
    start_t, start_x = t0, x0
    for times, guards, before, _after, chosen, x_before, x_after, quadratures in session.log:
        for k in range(times.size):
            mode_before = names[before[k]]
            guard = system.modes[mode_before].guards[guards[k]]
            outcome = guard.outcomes[chosen[k]]
            t = float(times[k])
            segments.append(Segment(mode_before, start_t, t, start_x, x_before[k], quadratures[k]))
            events.append(Event(t, guard.kind, int(guards[k]), mode_before, outcome.target,
                                outcome.name, x_before[k], x_after[k]))
            start_t, start_x = t, x_after[k]
    final_mode, t_final = names[c.mode], float(c.t)
    x_final, q_final = session.y[:nx].copy(), session.y[nx:].copy()
    segments.append(Segment(final_mode, start_t, t_final, start_x, x_final, q_final))
    if code == REACHED:
        status, message = COMPLETED, f"reached t_final = {t_end:.12g} s"
    elif code == ZENO:
        recent = [e.time for e in events[-settings.zeno_events:]]
        status, message = "zeno", zeno_message(recent, events[-1])
    elif code == MAX_EVENTS:
        status, message = "max_events", f"max_events = {settings.max_events} reached at t = {t_final:.12g} s"
    elif code == NO_OUTCOME:
        try:
            choose_outcome(sim.functions, final_mode, c.guard, t_final, x_final, p)
            # far outside the model's range (a payload of 1e9 kg) the two evaluations of one guard's outcomes can
            # round apart: the run has no outcome it can trust, a failed run rather than a crash
            status, message = "no_outcome", (f"no outcome at t = {t_final:.12g} s in mode {final_mode!r}: the "
                                             "compiled and the CasADi outcome choices disagree")
        except Stop as stop:
            status, message = stop.status, str(stop)
    else:
        status, message = "integrator_failure", (f"integrator failed in mode {final_mode!r} at t = {t_final:.12g} s: "
                                                 f"{FAILURES.get(code, code)}")
    rows = session.rows
    labels = np.array(names, dtype=object)
    names_q = system.quadrature_names
    q_total = session.q_offset + q_final
    stats = {"integrator_calls": len(session.log) or 1, **session.stats, "events": len(events),
             "wall_time": time.perf_counter() - wall}
    return SimulationResult(
        t=np.concatenate([r[0] for r in rows]) if rows else np.zeros(0),
        x=np.concatenate([r[1] for r in rows]) if rows else np.zeros((0, nx)),
        mode=labels[np.concatenate([r[3] for r in rows])].tolist() if rows else [],
        q=np.concatenate([r[2] for r in rows]) if rows else np.zeros((0, len(names_q))),
        events=events, segments=segments, t_final=t_final, x_final=x_final, mode_final=final_mode,
        quadrature_names=names_q, quadratures=dict(zip(names_q, q_total.tolist())), status=status, message=message,
        stats=stats)


def run_batch(sim: Simulator, modes: CompiledModes, runs: Sequence[tuple], settings: RunSettings,
              ) -> list[LoggedRun | SimulationResult]:
    """Many runs by the compiled library, one C call each, in order.

    ``runs``: (grid, p, t0 [s], x0, mode, t_end [s]) per run. A completed
    run comes back as a :class:`LoggedRun` (samples and event log as arrays,
    taken from the driver's buffers without Event or Segment objects);
    any other as the SimulationResult :func:`run_compiled` gives, with its
    status and message. The numbers are run_compiled's.
    """
    out, tables = [], _guard_tables(sim.system, modes.mode_names)
    for grid, p, t0, x0, mode, t_end in runs:
        wall = time.perf_counter()
        session = _session(sim, modes, grid, settings, p)
        code = session.run(mode, t0, x0)
        out.append(_logged(sim, session, t0, x0, wall, tables) if code == REACHED
                   else _result(sim, session, code, settings, p, t0, x0, t_end, wall))
    return out


def _logged(sim: Simulator, session: Session, t0: float, x0: np.ndarray, wall: float,
            tables: tuple[np.ndarray, np.ndarray]) -> LoggedRun:
    """A completed session's samples as arrays, its end, and its event log as arrays built on first use (the rows
    :func:`_result` turns into objects); ``tables``: :func:`_guard_tables` of the system."""
    system, names, nx = sim.system, session.modes.mode_names, sim.system.nx
    labels = np.array(names, dtype=object)
    c = session.call
    x_final, q_final = session.y[:nx].copy(), session.y[nx:].copy()
    rows = [column[0] if len(column) == 1 else np.concatenate(column) for column in zip(*session.rows)]
    make_log = functools.partial(_run_log, session.log, session.modes.nq, labels, tables, t0, x0, c.mode, float(c.t),
                                 x_final, q_final)
    return LoggedRun(t=rows[0], x=rows[1], mode=labels[rows[3]], q=rows[2], x_final=x_final,
                     mode_final=names[c.mode], quadrature_names=system.quadrature_names, make_log=make_log,
                     stats={**session.stats, "events": sum(chunk[0].size for chunk in session.log),
                            "wall_time": time.perf_counter() - wall})


def _run_log(chunks: list[tuple[np.ndarray, ...]], nq: int, labels: np.ndarray, tables: tuple[np.ndarray, np.ndarray],
             t0: float, x0: np.ndarray, mode_final: int, t_final: float, x_final: np.ndarray,
             q_final: np.ndarray) -> RunLog:
    """The RunLog of a completed run from its event log's chunks (:attr:`Session.log`) and where it started and
    ended (mode by index)."""
    nx = x0.size
    empty = (np.zeros(0), *(np.zeros(0, dtype=np.intc) for _ in range(4)), np.zeros((0, nx)), np.zeros((0, nx)),
             np.zeros((0, nq)))
    times, guards, before, _after, chosen, x_before, x_after, quadratures = (
        [np.concatenate(column) for column in zip(*chunks)] if chunks else empty)
    kinds, outcomes = tables
    return RunLog(event_time=times, event_kind=kinds[before, guards], event_guard=guards.astype(int),
                  event_outcome=outcomes[before, guards, chosen], event_x_before=x_before, event_x_after=x_after,
                  segment_mode=labels[np.append(before, mode_final)], segment_start=np.append(t0, times),
                  segment_end=np.append(times, t_final), segment_x_start=np.vstack([x0, x_after]),
                  segment_x_end=np.vstack([x_before, x_final]), segment_quadratures=np.vstack([quadratures, q_final]))


def _guard_tables(system, names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """By (mode index, guard index): the guard's kind; by (mode, guard, outcome index): the outcome's label (its
    target mode when unlabelled, as :class:`Event` has it); padded with "" (object arrays)."""
    guards = [system.modes[name].guards for name in names]
    most = max((len(mode) for mode in guards), default=0) or 1
    choices = max((len(g.outcomes) for mode in guards for g in mode), default=0) or 1
    kinds = np.full((len(names), most), "", dtype=object)
    outcomes = np.full((len(names), most, choices), "", dtype=object)
    for m, mode in enumerate(guards):
        for g, guard in enumerate(mode):
            kinds[m, g] = guard.kind
            outcomes[m, g, :len(guard.outcomes)] = [o.name for o in guard.outcomes]
    return kinds, outcomes
