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
    """The buffers of a run with their C pointers, made once and handed to the runs of one library one after another.

    Setting up these twenty-odd numpy arrays and ctypes pointers costs a few tenths of a millisecond a run, which
    is much of a short run's cost (a hop of a rough-ground chain, a run of the start scan). The state, guard-flag,
    zeno and event-log buffers have fixed sizes; the per-run ones (parameters, lattice and its output flags,
    output rows) grow to the largest run seen. Every run zeroes or overwrites what it reads, so reusing them
    changes no number. :func:`shared_workspace` keeps one per library, zeno size and thread.
    """

    #: the rk_call field of each buffer whose name differs from it
    FIELD = {"output_flags": "output", "t": "out_t", "x": "out_x", "q": "out_q", "mode": "out_mode"}
    #: the buffers a run reads before it writes them (:meth:`reset`)
    READ_FIRST = ("y", "q_offset", "orient", "offset", "armed", "grazing", "two_sided", "zeno_ring")
    #: the fixed-size buffers, which a :class:`Session` exposes under their names
    FIXED = READ_FIRST + ("ev_t", "ev_q", "ev_x_before", "ev_x_after", "ev_guard", "ev_before", "ev_after",
                          "ev_outcome")
    #: the buffers sized by the run (:meth:`fit`)
    PER_RUN = ("p", "lattice", "output_flags", "t", "x", "q", "mode")

    def __init__(self, modes: CompiledModes, zeno_events: int):
        nx, nq, g, log = modes.nx, modes.nq, max(1, modes.max_guards) + 1, Session.LOG_CAPACITY
        self.y, self.q_offset = np.zeros(nx + nq), np.zeros(nq)
        self.orient, self.offset = np.zeros(g), np.zeros(g)
        self.armed, self.grazing, self.two_sided = (np.zeros(g, dtype=np.intc) for _ in range(3))
        self.zeno_ring = np.zeros(max(1, zeno_events))
        self.ev_t, self.ev_q = np.zeros(log), np.zeros((log, nq))
        self.ev_x_before, self.ev_x_after = np.zeros((log, nx)), np.zeros((log, nx))
        self.ev_guard, self.ev_before, self.ev_after, self.ev_outcome = (np.zeros(log, dtype=np.intc) for _ in range(4))
        self.p, self.lattice, self.t = np.zeros(0), np.zeros(0), np.zeros(0)
        self.output_flags, self.mode = np.zeros(0, dtype=np.uint8), np.zeros(0, dtype=np.intc)
        self.x, self.q = np.zeros((0, nx)), np.zeros((0, nq))
        #: an rk_call holding only the buffers' C pointers, which every run's call starts as a copy of
        self.template = RkCall()
        for name in self.FIXED:
            self._point(name)

    def _point(self, name: str) -> None:
        """The C pointer of buffer ``name``, of the type its dtype asks for, in its rk_call field of the template."""
        buffer = getattr(self, name)
        setattr(self.template, self.FIELD.get(name, name), pointer(buffer, _POINTER_TYPES[buffer.dtype]))

    def fit(self, p_size: int, lattice_size: int, capacity: int) -> None:
        """Grow the per-run buffers to these sizes at least (at least doubling; a run uses only the first rows)."""
        for name, size in zip(self.PER_RUN, (p_size, lattice_size, lattice_size, *(capacity,) * 4)):
            buffer = getattr(self, name)
            if buffer.shape[0] < size:
                setattr(self, name, np.zeros((max(size, 2 * buffer.shape[0]), *buffer.shape[1:]), buffer.dtype))
                self._point(name)

    def reset(self) -> None:
        """Zero what a run reads before it writes: the state, the completed segments' quadratures, the guard flags,
        the zeno ring."""
        for name in self.READ_FIRST:
            getattr(self, name).fill(0)


#: the ctypes pointer type of each buffer dtype
_POINTER_TYPES = {np.dtype(float): DOUBLE_P, np.dtype(np.intc): INT_P,
                  np.dtype(np.uint8): ctypes.POINTER(ctypes.c_ubyte)}
_WORKSPACES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def shared_workspace(modes: CompiledModes, zeno_events: int) -> Workspace:
    """The :class:`Workspace` of ``modes`` for runs with ``zeno_events`` in this thread (made on first use).

    For runs made and finished one after another (a run's outputs are copied out of the buffers before the
    next starts), as the simulator's are; a caller that keeps a session between calls owns its own.
    """
    per_thread = _WORKSPACES.get(modes)
    if per_thread is None:
        per_thread = _WORKSPACES[modes] = threading.local()
    found = per_thread.__dict__.setdefault("by_zeno", {})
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
        for name in Workspace.FIXED + ("t", "x", "q", "mode"):
            setattr(self, name, getattr(work, name))
        c = self.call = RkCall.from_buffer_copy(work.template)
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
                "guard_evaluations": c.guard_evals, "switch_evaluations": c.switch_evals, "switch_splits": c.splits,
                "quadrature_kinks": c.kinks}
