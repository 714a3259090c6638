"""One simulation run through a compiled library: the buffers the driver writes into, the repeated C call."""

from __future__ import annotations

import ctypes
import threading
import weakref

import numpy as np

from cargo_opt.hybrid.compiled.interface import DOUBLE_P, INT_P, LOG_FULL, RkCall, pointer
from cargo_opt.hybrid.compiled.library import CompiledModes
from cargo_opt.hybrid.system import OUTCOME_TOLERANCE


class Workspace:
    """The buffers of a run that do not depend on its lattice (the state, the guards' flags, the zeno ring, the
    event log) with their C pointers, made once and handed to the runs of one library one after another.

    Setting up these twenty-odd numpy arrays and ctypes pointers costs a few tenths of a millisecond a run, which
    is much of a short run's cost (a hop of a rough-ground chain, a run of the start scan); the buffers are
    zeroed or overwritten by every run, so reusing them changes no number. :func:`shared_workspace` keeps one per
    library, zeno size and thread.
    """

    DOUBLES = ("y", "q_offset", "orient", "offset", "zeno_ring", "ev_t", "ev_q", "ev_x_before", "ev_x_after")
    INTS = ("armed", "grazing", "two_sided", "ev_guard", "ev_before", "ev_after", "ev_outcome")
    ARRAYS = DOUBLES + INTS
    #: the rk_call field of each per-run buffer (by the buffer's name where it differs) and its pointer type
    POINTER_OF = {"output_flags": "output", "t": "out_t", "x": "out_x", "q": "out_q", "mode": "out_mode"}
    KIND = {"p": DOUBLE_P, "lattice": DOUBLE_P, "t": DOUBLE_P, "x": DOUBLE_P, "q": DOUBLE_P, "mode": INT_P,
            "output_flags": ctypes.POINTER(ctypes.c_ubyte)}

    def __init__(self, modes: CompiledModes, zeno_events: int):
        nx, nq, g, log = modes.nx, modes.nq, max(1, modes.max_guards) + 1, Session.LOG_CAPACITY
        self.y, self.q_offset = np.zeros(nx + nq), np.zeros(nq)
        self.orient, self.offset = np.zeros(g), np.zeros(g)
        self.armed, self.grazing, self.two_sided = (np.zeros(g, dtype=np.intc) for _ in range(3))
        self.zeno_ring = np.zeros(max(1, zeno_events))
        self.ev_t, self.ev_q = np.zeros(log), np.zeros((log, nq))
        self.ev_x_before, self.ev_x_after = np.zeros((log, nx)), np.zeros((log, nx))
        self.ev_guard, self.ev_before, self.ev_after, self.ev_outcome = (np.zeros(log, dtype=np.intc) for _ in range(4))
        self.nx, self.nq = nx, nq
        self.p, self.lattice, self.t = np.zeros(0), np.zeros(0), np.zeros(0)
        self.output_flags, self.mode = np.zeros(0, dtype=np.uint8), np.zeros(0, dtype=np.intc)
        self.x, self.q = np.zeros((0, nx)), np.zeros((0, nq))
        self.pointers = {**{name: pointer(getattr(self, name)) for name in self.DOUBLES},
                         **{name: pointer(getattr(self, name), INT_P) for name in self.INTS}}

    def fit(self, p_size: int, lattice_size: int, capacity: int) -> None:
        """Grow the per-run buffers (parameters, lattice and its output flags, output rows) to these sizes at least
        (a run writes only the first ``capacity`` rows, the pointers follow a buffer that grows)."""
        nx, nq = self.nx, self.nq
        for name, size, make in (
                ("p", p_size, lambda n: np.zeros(n)), ("lattice", lattice_size, lambda n: np.zeros(n)),
                ("output_flags", lattice_size, lambda n: np.zeros(n, dtype=np.uint8)),
                ("t", capacity, lambda n: np.zeros(n)), ("x", capacity, lambda n: np.zeros((n, nx))),
                ("q", capacity, lambda n: np.zeros((n, nq))), ("mode", capacity, lambda n: np.zeros(n, dtype=np.intc))):
            if getattr(self, name).shape[0] < size:
                setattr(self, name, make(max(size, 2 * getattr(self, name).shape[0])))
                self.pointers[self.POINTER_OF.get(name, name)] = pointer(getattr(self, name), self.KIND[name])

    def reset(self) -> None:
        """Zero what a run reads before it writes: the state, the completed segments' quadratures, the guard flags."""
        for name in ("y", "q_offset", "orient", "offset", "armed", "grazing", "two_sided", "zeno_ring"):
            getattr(self, name).fill(0)


_WORKSPACES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def shared_workspace(modes: CompiledModes, zeno_events: int) -> Workspace:
    """The :class:`Workspace` of ``modes`` for runs with ``zeno_events`` in this thread (made on first use).

    For runs made and finished one after another (a run's outputs are copied out of the buffers before the
    next starts), as the simulator's are; a caller that keeps a session between calls owns its own.
    """
    per_thread = _WORKSPACES.setdefault(modes, threading.local())
    found = getattr(per_thread, "by_zeno", None)
    if found is None:
        found = per_thread.by_zeno = {}
    if zeno_events not in found:
        found[zeno_events] = Workspace(modes, zeno_events)
    return found[zeno_events]


class Session:
    """One simulation run through a :class:`CompiledModes`, its buffers owned here.

    ``lattice`` [s] is the detection lattice (increasing, ending at t_final)
    and ``output`` flags its output points; ``record_events`` also outputs
    both sides of every event and each segment start. :meth:`run` runs to
    the end or a stop, collecting the output rows and the event log.
    """

    LOG_CAPACITY = 1024  # events per C call (the log is emptied and the call repeated when full)

    def __init__(self, modes: CompiledModes, p, lattice, output, *, record_events: bool, rtol: float, atol: float,
                 event_tol: float, hmax: float, eps: float, max_steps: int, max_events: int, zeno_events: int,
                 zeno_window: float, workspace: Workspace | None = None):
        self.modes = modes
        work = self.workspace = workspace or Workspace(modes, zeno_events)
        work.reset()
        lattice = np.asarray(lattice, dtype=float)
        output = np.asarray(output, dtype=np.uint8)
        log = self.LOG_CAPACITY
        capacity = int(output.sum()) + (2 * log + 1 if record_events else 0)
        work.fit(p_size=np.size(p), lattice_size=lattice.size, capacity=capacity)
        self.p, self.lattice, self.output_flags = (work.p[:np.size(p)], work.lattice[:lattice.size],
                                                   work.output_flags[:lattice.size])
        self.p[:], self.lattice[:], self.output_flags[:] = np.ravel(p), lattice, output
        for name in Workspace.ARRAYS + ("t", "x", "q", "mode"):
            setattr(self, name, getattr(work, name))
        c = self.call = RkCall()
        for name, value in work.pointers.items():
            setattr(c, name, value)
        c.n_lattice, c.capacity, c.log_capacity = self.lattice.size, capacity, log
        c.rtol, c.atol, c.event_tol, c.hmax, c.eps, c.outcome_tol = rtol, atol, event_tol, hmax, eps, OUTCOME_TOLERANCE
        c.t_final, c.max_steps, c.record_events = self.lattice[-1], max_steps, int(record_events)
        c.max_events, c.zeno_events, c.zeno_window = max_events, max(1, zeno_events), zeno_window
        self.rows: list[tuple[np.ndarray, ...]] = []  # (t, x, q, mode index) chunks of output rows
        self.log: list[tuple[np.ndarray, ...]] = []  # event log chunks (see _flush)

    def run(self, mode: str, t0: float, x0: np.ndarray) -> int:
        """Simulate from (t0, x0) in ``mode``; returns the final status (REACHED or a stop code)."""
        c = self.call
        c.mode, c.t, c.started = self.modes.mode_index[mode], t0, 0
        self.y[:self.modes.nx] = x0
        while True:
            status = self.modes.run(ctypes.byref(c))
            self._flush()
            if status != LOG_FULL:
                return status

    def _flush(self):
        """Move the output rows and the event log written so far out of the C buffers."""
        c = self.call
        n, e = c.n_out, c.n_log
        if n:
            self.rows.append((self.t[:n].copy(), self.x[:n].copy(), self.q[:n].copy(), self.mode[:n].copy()))
        if e:
            self.log.append(tuple(a[:e].copy() for a in (self.ev_t, self.ev_guard, self.ev_before, self.ev_after,
                                                         self.ev_outcome, self.ev_x_before, self.ev_x_after,
                                                         self.ev_q)))
        c.n_out = c.n_log = 0

    @property
    def stats(self) -> dict[str, int]:
        c = self.call
        return {"steps": c.steps, "rejected_steps": c.rejected, "rhs_evaluations": c.rhs_evals,
                "guard_evaluations": c.guard_evals, "switch_evaluations": c.switch_evals, "switch_splits": c.splits}
