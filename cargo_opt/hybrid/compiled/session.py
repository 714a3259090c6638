"""One simulation run through a compiled library: the buffers the driver writes into, the repeated C call."""

from __future__ import annotations

import ctypes

import numpy as np

from cargo_opt.hybrid.compiled.interface import INT_P, LOG_FULL, RkCall, pointer
from cargo_opt.hybrid.compiled.library import CompiledModes
from cargo_opt.hybrid.system import OUTCOME_TOLERANCE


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
                 zeno_window: float):
        self.modes = modes
        nx, nq, g = modes.nx, modes.nq, max(1, modes.max_guards) + 1
        self.p = np.ascontiguousarray(p, dtype=float)
        self.lattice = np.ascontiguousarray(lattice, dtype=float)
        self.output_flags = np.ascontiguousarray(output, dtype=np.uint8)
        log = self.LOG_CAPACITY
        capacity = int(self.output_flags.sum()) + (2 * log + 1 if record_events else 0)
        self.t, self.x, self.q = np.zeros(capacity), np.zeros((capacity, nx)), np.zeros((capacity, nq))
        self.mode = np.zeros(capacity, dtype=np.intc)
        self.y, self.q_offset = np.zeros(nx + nq), np.zeros(nq)
        self.orient, self.offset = np.zeros(g), np.zeros(g)
        self.armed, self.grazing, self.two_sided = (np.zeros(g, dtype=np.intc) for _ in range(3))
        self.zeno_ring = np.zeros(max(1, zeno_events))
        self.ev_t, self.ev_q = np.zeros(log), np.zeros((log, nq))
        self.ev_x_before, self.ev_x_after = np.zeros((log, nx)), np.zeros((log, nx))
        self.ev_guard, self.ev_before, self.ev_after, self.ev_outcome = (np.zeros(log, dtype=np.intc) for _ in range(4))
        c = self.call = RkCall()
        for name in ("p", "lattice", "y", "q_offset", "orient", "offset", "zeno_ring", "ev_t", "ev_q",
                     "ev_x_before", "ev_x_after"):
            setattr(c, name, pointer(getattr(self, name)))
        for name in ("armed", "grazing", "two_sided", "ev_guard", "ev_before", "ev_after", "ev_outcome"):
            setattr(c, name, pointer(getattr(self, name), INT_P))
        c.output = pointer(self.output_flags, ctypes.POINTER(ctypes.c_ubyte))
        c.out_t, c.out_x, c.out_q, c.out_mode = (pointer(self.t), pointer(self.x), pointer(self.q),
                                                 pointer(self.mode, INT_P))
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
