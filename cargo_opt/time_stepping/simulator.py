"""The time-stepping simulator: Moreau's midpoint rule on a fixed step grid, returning a SimulationResult.

**Steps.** Nominal steps of ``step`` [s] on the grid t0 + k·step, the last
one ending at t_final. Each step is one evaluation of the step map of
:mod:`cargo_opt.time_stepping.scheme` (midpoint rule, the contact's 8-case
LCP). A step whose LCP has no solution is bisected and both halves are
taken in turn (each bisected again if needed) as long as a half is at least
``min_step`` [s]; below that the run stops with status
``"no_admissible_outcome"``. The grid thus stays the nominal one: bisection
only refines the step that needed it.

**Compiled.** The step map is generated as C by CasADi and linked with a C
loop (``driver.c``) that runs a whole simulation per call, returning to
Python only at the end (or when its row buffer is full); the library is
built once per machine into the JIT cache (:func:`cargo_opt.hybrid.jit.cached_library`).
Without a compiler, or with ``CARGO_OPT_JIT=0``, the same loop runs in
Python around the step map evaluated by CasADi (far slower, same results up
to round-off).

**Result.** A :class:`~cargo_opt.hybrid.SimulationResult` like the
event-driven simulator's, so that the protocol, its metrics and the maps
read it unchanged. The step modes (open → the system's flight mode, stick →
roll, slip±) split the run into segments; a change of mode between two steps
is an event at the step boundary t_k (``x_before`` = ``x_after`` = the state
there: the impact happens inside the step that follows), named by the guard
of the event-driven system that leads between the same modes (touchdown,
liftoff, slip and roll onsets). Flight therefore means at least one open
step, and a step's foot clearance is seen on the step grid: the paper's
tests on its own grid. The output grid is the points t0 + k·output_step
and t_final, linearly interpolated between the step points around them
(state and accumulated quadratures), so that the torque cycles' boundaries
are samples as the protocol needs, plus every step point that starts an
open step (the foot clearance on the step grid); without ``output_step``,
every step point. A sample's mode is that of the step it starts or lies in
(the last sample: of the last step).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import time
from pathlib import Path

import casadi as ca
import numpy as np

from cargo_opt.hybrid import jit
from cargo_opt.hybrid.simulation import COMPLETED, Event, Segment, SimulationResult
from cargo_opt.time_stepping.scheme import CASE_MODES, INACTIVE, NO_SOLUTION, ContactSystem, step_function

#: The paper's default step and bisection floor (Section III-A) [s].
DEFAULT_STEP, DEFAULT_MIN_STEP = 5e-4, 2.5e-5
#: Bumped whenever the generated code or the calling convention changes.
FORMAT = "cargo_opt-ts-1"
DRIVER = Path(__file__).with_name("driver.c")
#: Status codes of ts_run (driver.c).
REACHED, FULL, NOT_FINITE, NO_MEMORY = 0, 2, -3, -8
#: Contact mode of each step code: the case's mode for 0..7, open for INACTIVE (index 8).
_CODE_MODES = np.array(CASE_MODES + (0,), dtype=int)

_double_p = ctypes.POINTER(ctypes.c_double)


class _Call(ctypes.Structure):
    """Mirror of driver.c's ``ts_call`` (field for field, checked on load by :func:`_load`)."""

    _fields_ = [
        ("p", _double_p), ("nx", ctypes.c_long), ("nq", ctypes.c_long),
        ("t0", ctypes.c_double), ("step", ctypes.c_double), ("min_step", ctypes.c_double),
        ("t_final", ctypes.c_double), ("n_nominal", ctypes.c_long), ("k", ctypes.c_long),
        ("x", _double_p), ("q", _double_p), ("capacity", ctypes.c_long), ("n", ctypes.c_long),
        ("out_t", _double_p), ("out_x", _double_p), ("out_q", _double_p), ("out_impulse", _double_p),
        ("out_code", ctypes.POINTER(ctypes.c_int)), ("steps", ctypes.c_long), ("bisections", ctypes.c_long),
        ("failed_t", ctypes.c_double), ("failed_dt", ctypes.c_double),
    ]


def _library(step: ca.Function):
    """The compiled step map and loop (from the JIT cache, built on first use); raises on failure."""
    flags = (*jit.NATIVE_FLAGS, "-Wall", "-Wextra")
    driver = DRIVER.read_text()
    digest = hashlib.sha256()
    for part in (FORMAT, ca.__version__, jit.host(), jit.compiler(), " ".join(flags), driver, step.serialize()):
        digest.update(part.encode())
        digest.update(b"\0")

    def build(work: Path) -> Path:
        generator = ca.CodeGenerator("ts_step.c", {"with_header": False})
        generator.add(step)
        generator.generate(str(work) + "/")
        (work / "driver.c").write_text(driver)
        return jit.compile_sources([work / "ts_step.c", work / "driver.c"], work / "lib.so", flags)

    library = jit.cached_library(digest.hexdigest()[:40], build, _load)
    library.ts_run.argtypes = [ctypes.POINTER(_Call)]
    library.ts_run.restype = ctypes.c_int
    return library


def _load(path: Path) -> ctypes.CDLL:
    """The library at ``path``, its ``ts_call`` layout checked against the ctypes mirror (raises on a mismatch)."""
    library = ctypes.CDLL(str(path))
    offsets = (ctypes.c_long * len(_Call._fields_))()
    library.ts_layout.restype = ctypes.c_long
    size = library.ts_layout(offsets)
    mirror = [getattr(_Call, name).offset for name, _ in _Call._fields_]
    if size != ctypes.sizeof(_Call) or list(offsets) != mirror:
        raise RuntimeError(f"ts_call layout: the library has {size} bytes at offsets {list(offsets)}, the ctypes "
                           f"mirror {ctypes.sizeof(_Call)} at {mirror}")
    return library


class _Steps:
    """The accepted steps of one run: end times, states, accumulated quadratures, codes, impulses."""

    def __init__(self):
        self.chunks: list[tuple[np.ndarray, ...]] = []

    def add(self, t, x, q, code, impulse):
        self.chunks.append((t, x, q, code, impulse))

    def arrays(self, nx: int, nq: int) -> tuple[np.ndarray, ...]:
        if not self.chunks:
            return np.zeros(0), np.zeros((0, nx)), np.zeros((0, nq)), np.zeros(0, int), np.zeros((0, 2))
        return tuple(np.concatenate(parts) for parts in zip(*self.chunks))


class TimeSteppingSimulator:
    """Time-stepping simulator of one :class:`ContactSystem` with a fixed step and bisection floor [s].

    ``compiled=None`` compiles unless ``CARGO_OPT_JIT`` is off; ``False``
    runs the Python loop. Not thread-safe (one per thread), as the
    event-driven one.
    """

    def __init__(self, contact: ContactSystem, step: float = DEFAULT_STEP, min_step: float = DEFAULT_MIN_STEP,
                 compiled: bool | None = None):
        if not (0 < min_step <= step and math.isfinite(step)):
            raise ValueError(f"need 0 < min_step <= step, got step {step!r} s, min_step {min_step!r} s")
        self.contact, self.step, self.min_step = contact, float(step), float(min_step)
        self.system = contact.system
        self.step_map = step_function(contact)
        self._jit = jit.enabled() if compiled is None else compiled
        self._library = None
        self._modes = contact.mode_names()
        self._events = {}
        for name, mode in self.system.modes.items():
            for index, guard in enumerate(mode.guards):
                for outcome in guard.outcomes:
                    label = outcome.name
                    self._events.setdefault((name, outcome.target), (guard.kind, index, label))

    def library(self):
        """The compiled loop, or None when compilation is off or failed (then the Python loop runs)."""
        if self._jit and self._library is None:
            try:
                self._library = _library(self.step_map)
            except Exception as err:  # noqa: BLE001 - any failure falls back to the Python loop
                jit.fallback("compiling the time-stepping loop", "the Python loop", err)
                self._jit = False
        return self._library

    def run(self, x0, mode: str, t_final: float, p=None, *, t0: float = 0.0,
            output_step: float | None = None) -> SimulationResult:
        """Simulate from ``x0`` at ``t0`` to ``t_final`` [s]; the contact state comes from the LCP.

        ``mode`` only names the run's first segment when the run is empty
        (t_final = t0); the steps' modes follow from the contact's LCP.
        ``output_step`` [s] adds the interpolated output grid (module docs).
        """
        started = time.perf_counter()
        system = self.system
        x0 = np.asarray(x0, dtype=float).ravel()
        p = system.default_parameters if p is None else np.asarray(p, dtype=float).ravel()
        if x0.size != system.nx or p.size != system.np:
            raise ValueError(f"{system.name}: x0 needs {system.nx} and p {system.np} entries")
        if output_step is not None and output_step <= 0:
            raise ValueError("output_step must be positive")
        t0, t_final = float(t0), float(t_final)
        n_nominal = max(0, math.ceil((t_final - t0) / self.step - 1e-9))
        library = self.library()
        runner = self._run_compiled if library is not None else self._run_python
        steps, status, counts, failure = runner(x0, p, t0, t_final, n_nominal)
        counts["wall_time"] = time.perf_counter() - started
        return self._result(x0, mode, t0, t_final, steps, status, failure, counts, output_step)

    def _run_compiled(self, x0, p, t0, t_final, n_nominal):
        nx, nq = self.system.nx, len(self.system.quadrature_names)
        capacity = min(n_nominal, 1 << 16) + 64
        buffers = {"t": np.zeros(capacity), "x": np.zeros((capacity, nx)), "q": np.zeros((capacity, nq)),
                   "impulse": np.zeros((capacity, 2)), "code": np.zeros(capacity, dtype=np.intc)}
        state, quad = x0.copy(), np.zeros(nq)
        p = np.ascontiguousarray(p)
        c = _Call(p=p.ctypes.data_as(_double_p), nx=nx, nq=nq, t0=t0, step=self.step, min_step=self.min_step,
                  t_final=t_final, n_nominal=n_nominal, k=0, x=state.ctypes.data_as(_double_p),
                  q=quad.ctypes.data_as(_double_p), capacity=capacity, n=0)
        for name in ("t", "x", "q", "impulse"):
            setattr(c, f"out_{name}", buffers[name].ctypes.data_as(_double_p))
        c.out_code = buffers["code"].ctypes.data_as(ctypes.POINTER(ctypes.c_int))
        steps = _Steps()
        while True:
            status = self._library.ts_run(ctypes.byref(c))
            n = c.n
            steps.add(*(buffers[k][:n].copy() for k in ("t", "x", "q", "code", "impulse")))
            c.n = 0
            if status != FULL:
                break
        if status == NO_MEMORY:
            raise MemoryError("the time-stepping loop could not allocate its work arrays")
        return steps, status, {"steps": c.steps, "bisections": c.bisections}, (c.failed_t, c.failed_dt)

    def _run_python(self, x0, p, t0, t_final, n_nominal):
        """The loop of driver.c, in Python around the CasADi step map."""
        nx = self.system.nx
        rows, counts = [], {"steps": 0, "bisections": 0}
        state = {"x": x0.copy(), "q": np.zeros(len(self.system.quadrature_names))}

        def advance(ta: float, tb: float):
            out = np.asarray(self.step_map(ta, state["x"], p, tb - ta)).ravel()
            counts["steps"] += 1
            code = int(out[nx])
            if code == NO_SOLUTION:
                if 0.5 * (tb - ta) >= self.min_step * (1 - 1e-12):
                    counts["bisections"] += 1
                    mid = ta + 0.5 * (tb - ta)
                    return advance(ta, mid) or advance(mid, tb)
                return NO_SOLUTION, (ta, tb - ta)
            if not np.all(np.isfinite(out)):
                return NOT_FINITE, (ta, tb - ta)
            state["x"] = out[:nx]
            state["q"] = state["q"] + out[nx + 3:]
            rows.append((tb, state["x"], state["q"], code, out[nx + 1:nx + 3]))
            return None

        stop = None
        for k in range(n_nominal):
            tb = t_final if k + 1 == n_nominal else t0 + (k + 1) * self.step
            stop = advance(t0 + k * self.step, tb)
            if stop:
                break
        steps = _Steps()
        if rows:
            steps.add(*(np.array(column) for column in zip(*rows)))
        status, failure = stop if stop else (REACHED, (math.nan, math.nan))
        return steps, status, counts, failure

    def _result(self, x0, mode, t0, t_final, steps: _Steps, status, failure, counts, output_step) -> SimulationResult:
        system = self.system
        nx, nq = system.nx, len(system.quadrature_names)
        t_steps, x_steps, q_steps, codes, _ = steps.arrays(nx, nq)
        t = np.concatenate([[t0], t_steps])
        x = np.vstack([x0, x_steps])
        q = np.vstack([np.zeros(nq), q_steps])
        names = np.array(self._modes)
        step_mode = _CODE_MODES[np.where(codes == INACTIVE, len(CASE_MODES), codes).astype(int)]
        n = step_mode.size
        starts = np.concatenate([[0], np.flatnonzero(step_mode[1:] != step_mode[:-1]) + 1])
        ends = np.concatenate([starts[1:], [n]])
        segments = [Segment(str(names[step_mode[a]]) if n else mode, float(t[a]), float(t[b]), x[a].copy(),
                            x[b].copy(), q[b] - q[a]) for a, b in zip(starts, ends)]
        events = []
        for before, after, k in zip(segments, segments[1:], starts[1:]):
            kind, index, label = self._events.get((before.mode, after.mode), ("switch", -1, after.mode))
            events.append(Event(float(t[k]), kind, index, before.mode, after.mode, label, x[k].copy(), x[k].copy()))
        sample_mode = np.concatenate([step_mode, step_mode[-1:]])
        t_out, x_out, q_out, mode_out = _with_output_grid(t, x, q, sample_mode, t0, t[-1], output_step,
                                                          sample_mode == 0)
        mode_names = names[mode_out].tolist() if n else [mode]
        if status == REACHED:
            status_name, message = COMPLETED, f"reached t = {t[-1]:.6g} s"
        else:
            at, dt = failure
            status_name = "no_admissible_outcome" if status == NO_SOLUTION else "integrator_failure"
            why = "no LCP case holds" if status == NO_SOLUTION else "the step's result is not finite"
            message = (f"time stepping stopped at t = {at:.6g} s in {segments[-1].mode}: {why} even with a step "
                       f"of {dt:.3g} s (floor {self.min_step:.3g} s)")
        counts["events"] = len(events)
        quadratures = dict(zip(system.quadrature_names, q[-1].tolist()))
        return SimulationResult(t_out, x_out, mode_names, q_out, events, segments, float(t[-1]), x[-1].copy(),
                                segments[-1].mode, system.quadrature_names, quadratures, status_name, message,
                                counts)


def _with_output_grid(t, x, q, mode, t0, t_end, output_step, keep):
    """t0 + k·output_step and t_end, interpolated linearly between the step points around them, plus the step
    points flagged in ``keep``, sorted by time; every step point when ``output_step`` is None."""
    if output_step is None or t.size < 2:
        return t, x, q, mode
    lattice = t0 + output_step * np.arange(math.floor((t_end - t0) / output_step + 1e-9) + 1)
    if t_end - lattice[-1] > 1e-10:
        lattice = np.append(lattice, t_end)
    i = np.clip(np.searchsorted(t, lattice, side="right") - 1, 0, t.size - 2)
    weight = np.clip((lattice - t[i]) / (t[i + 1] - t[i]), 0, 1)[:, None]
    at = np.clip(np.searchsorted(t, lattice + 1e-10, side="right") - 1, 0, t.size - 1)  # the step a point is in
    on_lattice = np.zeros(t.size, dtype=bool)
    on_lattice[at[np.abs(t[at] - lattice) <= 1e-10]] = True
    steps = np.flatnonzero(keep & ~on_lattice)
    order = np.argsort(np.concatenate([lattice, t[steps]]), kind="stable")
    return (np.concatenate([lattice, t[steps]])[order],
            np.vstack([(1 - weight) * x[i] + weight * x[i + 1], x[steps]])[order],
            np.vstack([(1 - weight) * q[i] + weight * q[i + 1], q[steps]])[order],
            np.concatenate([mode[at], mode[steps]])[order])


def simulator_for(contact: ContactSystem, **options) -> TimeSteppingSimulator:
    """The :class:`TimeSteppingSimulator` of ``contact`` with these options, built once and kept with ``contact``."""
    key = tuple(sorted(options.items()))
    if key not in contact.simulators:
        contact.simulators[key] = TimeSteppingSimulator(contact, **options)
    return contact.simulators[key]
