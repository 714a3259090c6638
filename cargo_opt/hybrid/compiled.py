"""Compiled event-driven simulation of a hybrid system (the simulator's default method, "dop853").

One shared library per system (built by gcc, cached on disk by
:func:`cargo_opt.hybrid.jit.cached_library`) holds, for every mode, the
CasADi-generated C code of its flow with the quadrature rates appended
((t, x, p) → [ẋ; q̇]), its switching functions, guard values and guard
rates, and for every guard its outcomes' admissibility and resets; and a
driver (:mod:`cargo_opt.hybrid.rk_driver`) that runs a whole simulation in
one call, returning to Python only at the end (or every
``Session.LOG_CAPACITY`` events):

* **Steps.** Dormand–Prince 8(5,3) (Hairer's DOP853; the tableau from
  scipy's ``dop853_coefficients``), error control on the state and the
  segment's quadratures (scaled by atol + rtol·|y|, as scipy's DOP853),
  FSAL, Hairer's automatic first step at every segment start, steps of at
  most ``hmax`` [s] (the simulator's ``window``); a step whose stages are
  not finite (a flow singular past its mode's guards) is retried 4× shorter.
* **Switches.** The arguments of the non-smooth operations in a mode's
  right-hand side (comparisons of ``if_else``, ``fabs``, ``fmax``, ...;
  :func:`switching_functions`) are checked at 17 points of every attempted
  step's interpolant; a sign change is located on it, steps then end just
  before the switch (all stages on one branch) until they reach it, and the
  next step starts just past it (within 1e-10 s, the state moved by an Euler
  step). A switch within the minimum step (10 ulps) of t_final is not split
  off: the last step ends at t_final. Integrand jumps (Cargo's drivetrain efficiency branches) and kinks
  (|I|) then cost a few steps instead of a cascade of rejections, and the
  interpolants stay smooth.
* **Detection.** Guard values at every step end and at every point of the
  *detection lattice* (the output grid refined to the detection step), the
  states there from the step's 7th-order dense output (three extra stages).
  The guard logic is the CVODES path's (:class:`cargo_opt.hybrid.simulate._Run`):
  oriented values, arming, grazing offsets and their exit (a grazing guard
  detected below −ε is located at its last fall through zero, which may lie
  in an earlier interval), a crossing = an armed guard < 0; a positive
  discrete minimum that is small against its neighbouring changes is tested
  for a hidden dip with the cubic Hermite interpolant (guard rates by central
  differences on the dense output) and confirmed at the predicted minimum.
* **Location.** Between two detection points of one step, by the Illinois
  method on the dense output, then *refined on the computed trajectory*:
  real DOP853 steps from the step's start to the estimate, Newton corrections
  with the bracket's secant slope until the guard is within event_time_tol/2
  of its zero, so the event state is a step's result, not an interpolation.
* **No endless loops.** Every loop is bounded: a step tried
  ``MAX_ATTEMPTS`` times without being accepted ends the run
  ("integrator_failure", no progress), as do a step below 10 ulps of t
  and more than max_num_steps steps per window.
* **Jumps.** The first admissible outcome (admissibility ≥ −1e-10, as
  :meth:`HybridSystem.select_outcome`), its reset, the new mode's entry by
  the rules of ``_Run._begin`` (guards that fire at once cascade), the Zeno
  and max_events limits, and one event-log row per event; the messages are
  built in Python from the log (:func:`cargo_opt.hybrid.simulate._run_compiled`).
* **Outputs.** Each output lattice point is written (state from the dense
  output, quadratures plus the completed segments') with its mode; rows past
  a located event are dropped; with ``record_events`` both sides of every
  event too.

Floating-point results are not the CVODES path's (a different integrator);
both are checked against the same closed forms in the tests, and against
each other on Cargo (tests/test_compiled_integrator.py).
"""

from __future__ import annotations

import ctypes
import hashlib
import inspect
import sys
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as dop853

from cargo_opt.hybrid import jit
from cargo_opt.hybrid.rk_driver import SOURCE as DRIVER
from cargo_opt.hybrid.system import HybridSystem

#: Bumped whenever the prelude or the calling convention changes.
FORMAT = "cargo_opt-rk-3"
#: Status codes of ``rk_run`` (see rk_driver.SOURCE).
REACHED, LOG_FULL = 0, 2
#: Tries of one step (rejections, switch splits, corrections) after which a run stops with "no progress".
MAX_ATTEMPTS = 1000
FAILURES = {-1: "step size too small", -2: "more than max_num_steps steps", -3: "right-hand side not finite",
            -7: f"no progress (a step tried {MAX_ATTEMPTS} times: rejections, switch splits)"}
NO_OUTCOME, ZENO, MAX_EVENTS = -4, -5, -6
#: Admissibility entries down to this are accepted (HybridSystem.select_outcome's tolerance).
OUTCOME_TOL = 1e-10

_double_p = ctypes.POINTER(ctypes.c_double)
_int_p = ctypes.POINTER(ctypes.c_int)
_long = ctypes.c_long


class _Call(ctypes.Structure):
    """Mirror of the driver's ``rk_call`` (field for field)."""

    _fields_ = [
        ("p", _double_p), ("lattice", _double_p), ("output", ctypes.POINTER(ctypes.c_ubyte)), ("n_lattice", _long),
        ("out_t", _double_p), ("out_x", _double_p), ("out_q", _double_p), ("out_mode", _int_p), ("capacity", _long),
        ("rtol", ctypes.c_double), ("atol", ctypes.c_double), ("event_tol", ctypes.c_double),
        ("hmax", ctypes.c_double), ("eps", ctypes.c_double), ("outcome_tol", ctypes.c_double),
        ("t_final", ctypes.c_double), ("max_steps", _long), ("record_events", ctypes.c_int),
        ("max_events", _long), ("zeno_events", _long), ("zeno_window", ctypes.c_double), ("zeno_ring", _double_p),
        ("log_capacity", _long), ("n_log", _long), ("ev_t", _double_p), ("ev_x_before", _double_p),
        ("ev_x_after", _double_p), ("ev_q", _double_p), ("ev_guard", _int_p), ("ev_before", _int_p),
        ("ev_after", _int_p), ("ev_outcome", _int_p),
        ("started", ctypes.c_int), ("mode", ctypes.c_int), ("fire", ctypes.c_int), ("t", ctypes.c_double),
        ("y", _double_p), ("q_offset", _double_p), ("orient", _double_p), ("offset", _double_p),
        ("armed", _int_p), ("grazing", _int_p), ("two_sided", _int_p),
        ("next", _long), ("next_start_output", _long), ("n_out", _long), ("n_events", _long),
        ("t_end", ctypes.c_double), ("guard", ctypes.c_int),
        ("steps", _long), ("rejected", _long), ("rhs_evals", _long), ("guard_evals", _long),
        ("switch_evals", _long), ("splits", _long),
    ]


#: Operations whose result switches branch (or kinks) where an argument changes sign, with that argument.
_KINKS = {ca.OP_LT: lambda e: e.dep(0) - e.dep(1), ca.OP_LE: lambda e: e.dep(0) - e.dep(1),
          ca.OP_FMAX: lambda e: e.dep(0) - e.dep(1), ca.OP_FMIN: lambda e: e.dep(0) - e.dep(1),
          ca.OP_FABS: lambda e: e.dep(0), ca.OP_SIGN: lambda e: e.dep(0), ca.OP_COPYSIGN: lambda e: e.dep(1)}


def switching_functions(expr: ca.SX, variables: ca.SX) -> list[ca.SX]:
    """The switching functions of ``expr``: arguments of its comparisons, fabs, fmax, ... that depend on ``variables``.

    Where one changes sign, ``expr`` jumps or kinks (an ``if_else`` on a
    power's sign, the |I| of a charge integrand); one each, deduplicated.
    """
    found, seen, stack = {}, set(), [expr[i] for i in range(expr.numel())]
    while stack:
        node = stack.pop()
        if node.is_leaf() or node.element_hash() in seen:
            continue
        seen.add(node.element_hash())
        kink = _KINKS.get(node.op())
        if kink is not None:
            argument = kink(node)
            if ca.depends_on(argument, variables):
                found.setdefault(argument.element_hash(), argument)
        stack.extend(node.dep(k) for k in range(node.n_dep()))
    return list(found.values())


def system_identity(system: HybridSystem, *modules) -> str:
    """A digest of what determines a system's generated library: the code that writes it and the system's Functions.

    This module's source and those of ``modules`` (code that derives the
    compiled system), and every mode's serialized flow, quadrature, guard,
    reset and admissibility Functions (which hold the model's constants)
    with the guards' directions and the outcomes' targets. As
    ``CompiledModes(identity=...)`` it lets a cached library load without
    generating its code (about 1 s per process for the simulator's, 2 s for
    the variational flows').
    """
    digest = hashlib.sha256()
    for module in (sys.modules[__name__], *modules):
        digest.update(inspect.getsource(module).encode())

    def add(function) -> None:
        digest.update(function.serialize().encode() if function is not None else b"-")

    for name, mode in system.modes.items():
        digest.update(name.encode())
        add(mode.flow)
        add(mode.quadratures)
        for guard in mode.guards:
            digest.update(f"{guard.kind}/{guard.direction}".encode())
            add(guard.function)
            for outcome in guard.outcomes:
                digest.update(outcome.target.encode())
                add(outcome.reset)
                add(outcome.admissible)
    digest.update(repr((system.state_names, system.parameter_names, system.quadrature_names)).encode())
    return digest.hexdigest()


def _pointer(array: np.ndarray, kind=_double_p):
    return array.ctypes.data_as(kind)


def _c_array(name: str, values) -> str:
    """A C array definition of doubles, exactly (hexadecimal literals)."""
    values = np.asarray(values, dtype=float)
    dims = "".join(f"[{n}]" for n in values.shape)
    return f"static const double {name}{dims} = {{{', '.join(float(v).hex() for v in values.ravel())}}};"


class CompiledModes:
    """The compiled library of one system (built or loaded from the JIT cache on construction).

    Raises when the compiler or the library fails (the simulator then falls
    back to CVODES). ``mode_names[k]`` is the mode of the library's index k.
    ``switch_jumps(mode, t, y, t_after, y_after, p, switches)``, when given,
    returns for every switching function of the mode (SX in t, y, p) the
    change to apply to the state where the driver steps over that switch,
    from the points on its old side (t, y) and its new side (t_after,
    y_after), as an NY × (number of switches) matrix; the driver applies the
    first crossed switch's column. These are the jumps of sensitivities
    integrated as states (:mod:`cargo_opt.hybrid.interval_flows`); a
    simulated system has none. ``switches(mode, t, y, p)``, when given, lists
    the switching functions instead of :func:`switching_functions` of the
    right-hand side (for a right-hand side whose branches are known to be
    another's: a variational system's are its flow's). ``identity``, when
    given, replaces the generated source in the cache key: a string that
    determines that source (the caller's duty), so that a cached library is
    loaded without generating its code.
    """

    def __init__(self, system: HybridSystem, flags: tuple[str, ...] = jit.NATIVE_FLAGS, switch_jumps=None,
                 switches=None, identity: str | None = None):
        self.system, self.switch_jumps, self.switches = system, switch_jumps, switches
        self.mode_names = tuple(system.modes)
        self.mode_index = {name: k for k, name in enumerate(self.mode_names)}
        self.nx, self.nq = system.nx, len(system.quadrature_names)
        self.max_guards = max((len(m.guards) for m in system.modes.values()), default=0)

        def source() -> str:
            generated, functions = self._generate()
            return generated + "\n" + self._prelude(functions) + "\n" + DRIVER

        # the cache key: the generated source, or (when given) a cheaper identity of it, so that
        # a cached library loads without generating its code (seconds for a variational system)
        code = source() if identity is None else None
        digest = hashlib.sha256()
        for part in (FORMAT, ca.__version__, jit.host(), jit.compiler(), " ".join(flags),
                     code if identity is None else DRIVER + identity):
            digest.update(part.encode())
            digest.update(b"\0")

        def build(work: Path) -> Path:
            path = work / "modes.c"
            path.write_text(code if code is not None else source())
            return jit.compile_sources([path], work / "lib.so", flags)

        self.library = jit.cached_library(digest.hexdigest()[:40], build, lambda path: ctypes.CDLL(str(path)))
        self.run = self.library.rk_run
        self.run.argtypes = [ctypes.POINTER(_Call)]
        self.run.restype = ctypes.c_int

    def _generate(self) -> tuple[str, list[ca.Function]]:
        """C code of every mode's right-hand side, switching functions, guards, guard rates and outcomes."""
        system = self.system
        t, x, p = system.symbols()
        functions, self.switch_counts = [], []
        generator = ca.CodeGenerator("modes.c", {"with_header": False})

        def add(name: str, outputs: list) -> None:
            function = ca.Function(name, [t, x, p], [ca.densify(o) for o in outputs], {"cse": True})
            generator.add(function)
            functions.append(function)

        for k, (name, mode) in enumerate(system.modes.items()):
            quad = (mode.quadratures(t, x, p) if mode.quadratures is not None and self.nq else ca.SX.zeros(self.nq))
            rhs = ca.vertcat(mode.flow(t, x, p), quad)
            add(f"m{k}_rhs", [rhs])
            kinks = (switching_functions(rhs, ca.vertcat(t, x)) if self.switches is None
                     else self.switches(name, t, x, p))
            self.switch_counts.append(len(kinks))
            if kinks:
                add(f"m{k}_switches", [ca.vertcat(*kinks)])
            if kinks and self.switch_jumps is not None:
                t_after, after = ca.SX.sym("t_after"), ca.SX.sym("y_after", self.nx)
                jumps = ca.Function(f"m{k}_jumps", [t, x, t_after, after, p],
                                    [ca.densify(self.switch_jumps(name, t, x, t_after, after, p, kinks))],
                                    {"cse": True})
                generator.add(jumps)
                functions.append(jumps)
            if mode.guards:
                add(f"m{k}_guards", [ca.vertcat(*[g.function(t, x, p) for g in mode.guards])])
                add(f"m{k}_rates", [ca.vertcat(*[system.guard_rate(name, i)(t, x, p) for i in range(len(mode.guards))])])
            for i, guard in enumerate(mode.guards):
                checks = [o.admissible(t, x, p) for o in guard.outcomes if o.admissible is not None]
                add(f"m{k}_g{i}_outcomes", [ca.vertcat(*checks) if checks else ca.SX(0, 1),
                                            ca.horzcat(*[o.reset(t, x, p) for o in guard.outcomes])])
        return generator.dump(), functions

    def _prelude(self, functions: list[ca.Function]) -> str:
        """Sizes, the per-mode and per-guard tables and the DOP853 tableau for the driver."""
        names = {f.name() for f in functions}
        modes = list(self.system.modes.values())
        g_max, o_max = max(1, self.max_guards), max((len(g.outcomes) for m in modes for g in m.guards), default=1)

        def table(kind: str) -> str:
            return ", ".join(f"m{k}_{kind}" if f"m{k}_{kind}" in names else "0" for k in range(len(modes)))

        def per_guard(value, size: int, fill="0") -> str:  # one row per mode, g_max entries
            return ", ".join("{" + ", ".join([value(g) for g in m.guards] + [fill] * (size - len(m.guards))) + "}"
                             for m in modes)

        def per_outcome(value) -> str:
            return per_guard(lambda g: "{" + ", ".join([value(o) for o in g.outcomes]
                                                       + ["0"] * (o_max - len(g.outcomes))) + "}", g_max, "{0}")

        outcome_functions = ", ".join(f"m{k}_g{i}_outcomes" if i < len(m.guards) else "0"
                                      for k, m in enumerate(modes) for i in range(g_max))
        admissibility = max((f.numel_out(0) for f in functions if f.name().endswith("_outcomes")), default=1)
        lines = [
            "#include <math.h>", "#include <string.h>",
            "typedef long long cint;", "typedef int (*cfun)(const double **, double **, cint *, double *, int);",
            f"#define NX {self.nx}", f"#define NQ {self.nq}", f"#define MAXG {g_max}", f"#define MAXO {o_max}",
            f"#define MAXA {max(1, admissibility)}", f"#define MAX_ATTEMPTS {MAX_ATTEMPTS}", f"#define MAXS {max(1, *self.switch_counts)}",
            f"#define SZ_ARG {max(f.sz_arg() for f in functions)}", f"#define SZ_RES {max(f.sz_res() for f in functions)}",
            f"#define SZ_IW {max(f.sz_iw() for f in functions)}", f"#define SZ_W {max(f.sz_w() for f in functions)}",
            f"static const cfun RHS[] = {{{table('rhs')}}};",
            f"static const cfun SWITCHES[] = {{{table('switches')}}};",
            f"static const cfun GUARDS[] = {{{table('guards')}}};",
            f"static const cfun RATES[] = {{{table('rates')}}};",
            f"static const cfun JUMPS[] = {{{table('jumps')}}};",
            f"static const cfun OUTCOMES[] = {{{outcome_functions}}};",
            f"static const int NG[] = {{{', '.join(str(len(m.guards)) for m in modes)}}};",
            f"static const int NS[] = {{{', '.join(map(str, self.switch_counts))}}};",
            f"static const int DIR[][MAXG] = {{{per_guard(lambda g: str(g.direction), g_max)}}};",
            f"static const int N_OUT[][MAXG] = {{{per_guard(lambda g: str(len(g.outcomes)), g_max)}}};",
            "static const int ADM[][MAXG][MAXO] = {"
            + per_outcome(lambda o: str(o.admissible.numel_out(0) if o.admissible is not None else 0)) + "};",
            "static const int TARGET[][MAXG][MAXO] = {"
            + per_outcome(lambda o: str(self.mode_index[o.target])) + "};",
            _c_array("RK_C", dop853.C), _c_array("RK_A", dop853.A), _c_array("RK_E3", dop853.E3),
            _c_array("RK_E5", dop853.E5), _c_array("RK_D", dop853.D),
        ]
        return "\n".join(lines)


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
        c = self.call = _Call()
        for name in ("p", "lattice", "y", "q_offset", "orient", "offset", "zeno_ring", "ev_t", "ev_q",
                     "ev_x_before", "ev_x_after"):
            setattr(c, name, _pointer(getattr(self, name)))
        for name in ("armed", "grazing", "two_sided", "ev_guard", "ev_before", "ev_after", "ev_outcome"):
            setattr(c, name, _pointer(getattr(self, name), _int_p))
        c.output = _pointer(self.output_flags, ctypes.POINTER(ctypes.c_ubyte))
        c.out_t, c.out_x, c.out_q, c.out_mode = (_pointer(self.t), _pointer(self.x), _pointer(self.q),
                                                 _pointer(self.mode, _int_p))
        c.n_lattice, c.capacity, c.log_capacity = self.lattice.size, capacity, log
        c.rtol, c.atol, c.event_tol, c.hmax, c.eps, c.outcome_tol = rtol, atol, event_tol, hmax, eps, OUTCOME_TOL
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
