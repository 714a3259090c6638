"""Compiled event-driven integration of a hybrid system's modes (the simulator's default method).

One shared library per system holds, for every mode, the CasADi-generated C
code of its flow with the quadrature rates appended ((t, x, p) → [ẋ; q̇])
and of its guard values, and a driver (:mod:`cargo_opt.hybrid.rk_driver`)
that integrates one segment without returning to Python until an event or
the end:

* **Steps.** Dormand–Prince 8(5,3) (Hairer's DOP853, the tableau taken from
  scipy's ``dop853_coefficients``) with its error control on the state and
  the segment's quadratures (scaled by atol + rtol·|y|, as scipy's DOP853),
  FSAL, the automatic first step of Hairer–Nørsett–Wanner at every segment
  start, steps at most ``hmax`` [s]; a step whose stages are not finite (a
  flow singular past its mode's guards) is retried 4× shorter.
* **Detection.** Guard values at every step end and at every point of the
  *detection lattice* (the output grid refined to the detection step), the
  states there from the step's 7th-order dense output (three extra stages,
  computed only for steps that need them). The guard logic is the
  CVODES path's (:class:`cargo_opt.hybrid.simulate._Run`): oriented values,
  arming, grazing offsets and their exit, a crossing = an armed guard < 0;
  a positive discrete minimum that is small against its neighbouring
  changes is tested for a hidden dip with the cubic Hermite interpolant
  (guard rates by central differences on the dense output) and confirmed
  at the predicted minimum.
* **Location.** The crossing is bracketed between two detection points of
  one step, found on the dense output by the Illinois method, then
  *refined on the computed trajectory*: a real DOP853 step from the step's
  start to the estimate, Newton corrections with the bracket's secant slope
  until the guard there is within event_time_tol/2 of its zero, so the
  event state is an integrator step's result, not an interpolated one.
* **Outputs.** Each output lattice point is written (state from the dense
  output, quadratures plus the completed segments') into buffers that
  Python owns; rows past the event are dropped when an event is found.

Floating-point results are not the CVODES path's (a different integrator);
both are checked against the same closed forms in the tests.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import platform
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.integrate._ivp import dop853_coefficients as dop853

from cargo_opt.hybrid import jit
from cargo_opt.hybrid.rk_driver import SOURCE as DRIVER
from cargo_opt.hybrid.system import HybridSystem

#: Bumped whenever the prelude or the calling convention changes.
FORMAT = "cargo_opt-rk-1"
#: Status codes of ``rk_advance`` (see rk_driver.SOURCE).
REACHED, EVENT = 0, 1
FAILURES = {-1: "step size too small", -2: "more than max_num_steps steps", -3: "right-hand side not finite"}

_double_p = ctypes.POINTER(ctypes.c_double)
_int_p = ctypes.POINTER(ctypes.c_int)


class _Call(ctypes.Structure):
    """Mirror of the driver's ``rk_call`` (field for field)."""

    _fields_ = [
        ("p", _double_p), ("lattice", _double_p), ("output", ctypes.POINTER(ctypes.c_ubyte)),
        ("n_lattice", ctypes.c_long), ("out_t", _double_p), ("out_x", _double_p), ("out_q", _double_p),
        ("capacity", ctypes.c_long), ("rtol", ctypes.c_double), ("atol", ctypes.c_double),
        ("event_tol", ctypes.c_double), ("hmax", ctypes.c_double), ("max_steps", ctypes.c_long),
        ("mode", ctypes.c_int), ("t", ctypes.c_double), ("t_final", ctypes.c_double), ("h", ctypes.c_double),
        ("y", _double_p), ("q_offset", _double_p), ("orient", _double_p), ("offset", _double_p),
        ("armed", _int_p), ("grazing", _int_p), ("two_sided", _int_p), ("eps", ctypes.c_double),
        ("next", ctypes.c_long), ("n_out", ctypes.c_long), ("t_end", ctypes.c_double),
        ("h_used", ctypes.c_double), ("guard", ctypes.c_int), ("steps", ctypes.c_long),
        ("rejected", ctypes.c_long), ("rhs_evals", ctypes.c_long), ("guard_evals", ctypes.c_long),
        ("switch_evals", ctypes.c_long), ("splits", ctypes.c_long),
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
    back to CVODES). ``mode_index`` maps mode names to the library's indices.
    """

    def __init__(self, system: HybridSystem, flags: tuple[str, ...] = jit.FLAGS):
        self.system = system
        self.mode_names = tuple(system.modes)
        self.mode_index = {name: k for k, name in enumerate(self.mode_names)}
        self.nx, self.nq = system.nx, len(system.quadrature_names)
        self.max_guards = max((len(m.guards) for m in system.modes.values()), default=0)
        generated, functions = self._generate()
        source = generated + "\n" + self._prelude(functions) + "\n" + DRIVER
        digest = hashlib.sha256()
        for part in (FORMAT, ca.__version__, platform.machine(), jit.compiler(), " ".join(flags), source):
            digest.update(part.encode())
            digest.update(b"\0")

        def build(work: Path) -> Path:
            path = work / "modes.c"
            path.write_text(source)
            return jit.compile_sources([path], work / "lib.so", flags)

        self.library = jit.cached_library(digest.hexdigest()[:40], build, lambda path: ctypes.CDLL(str(path)))
        self._advance = self.library.rk_advance
        self._advance.argtypes = [ctypes.POINTER(_Call)]
        self._advance.restype = ctypes.c_int

    def _generate(self) -> tuple[str, list[ca.Function]]:
        """C code of every mode's right-hand side and guards, and the Functions."""
        system = self.system
        t, x, p = system.symbols()
        functions = []
        self.switch_counts = []
        generator = ca.CodeGenerator("modes.c", {"with_header": False})
        for k, mode in enumerate(system.modes.values()):
            quad = (mode.quadratures(t, x, p) if mode.quadratures is not None and self.nq else ca.SX.zeros(self.nq))
            rhs = ca.Function(f"m{k}_rhs", [t, x, p], [ca.densify(ca.vertcat(mode.flow(t, x, p), quad))],
                              {"cse": True})
            generator.add(rhs)
            functions.append(rhs)
            kinks = switching_functions(ca.vertcat(mode.flow(t, x, p), quad), ca.vertcat(t, x))
            self.switch_counts.append(len(kinks))
            if kinks:
                switches = ca.Function(f"m{k}_switches", [t, x, p], [ca.densify(ca.vertcat(*kinks))], {"cse": True})
                generator.add(switches)
                functions.append(switches)
            if mode.guards:
                values = ca.vertcat(*[g.function(t, x, p) for g in mode.guards])
                guards = ca.Function(f"m{k}_guards", [t, x, p], [ca.densify(values)], {"cse": True})
                generator.add(guards)
                functions.append(guards)
        return generator.dump(), functions

    def _prelude(self, functions: list[ca.Function]) -> str:
        """Sizes, the per-mode tables and the DOP853 tableau for the driver."""
        names = {f.name() for f in functions}
        modes = range(len(self.mode_names))
        lines = [
            "#include <math.h>", "#include <string.h>",
            "typedef long long cint;", "typedef int (*cfun)(const double **, double **, cint *, double *, int);",
            f"#define NX {self.nx}", f"#define NQ {self.nq}", f"#define MAXG {max(1, self.max_guards)}",
            f"#define SZ_ARG {max(f.sz_arg() for f in functions)}", f"#define SZ_RES {max(f.sz_res() for f in functions)}",
            f"#define SZ_IW {max(f.sz_iw() for f in functions)}", f"#define SZ_W {max(f.sz_w() for f in functions)}",
            f"static const cfun RHS[] = {{{', '.join(f'm{k}_rhs' for k in modes)}}};",
            "static const cfun GUARDS[] = {"
            + ", ".join(f"m{k}_guards" if f"m{k}_guards" in names else "0" for k in modes) + "};",
            f"static const int NG[] = {{{', '.join(str(len(m.guards)) for m in self.system.modes.values())}}};",
            f"#define MAXS {max(1, *self.switch_counts)}",
            "static const cfun SWITCHES[] = {"
            + ", ".join(f"m{k}_switches" if f"m{k}_switches" in names else "0" for k in modes) + "};",
            f"static const int NS[] = {{{', '.join(map(str, self.switch_counts))}}};",
            _c_array("RK_C", dop853.C), _c_array("RK_A", dop853.A), _c_array("RK_E3", dop853.E3),
            _c_array("RK_E5", dop853.E5), _c_array("RK_D", dop853.D),
        ]
        return "\n".join(lines)

    def session(self, p: np.ndarray, lattice: np.ndarray, output: np.ndarray, *, rtol: float, atol: float,
                event_tol: float, hmax: float, eps: float) -> Session:
        """A run's buffers and settings (see :class:`Session`)."""
        return Session(self, p, lattice, output, rtol=rtol, atol=atol, event_tol=event_tol, hmax=hmax, eps=eps)


class Session:
    """One simulation run through a :class:`CompiledModes`: buffers owned here, one ``advance`` per segment.

    ``lattice`` [s] is the detection lattice (increasing, ending at t_final)
    and ``output`` flags its output points; the output rows are
    ``t[:n_out]``, ``x[:n_out]``, ``q[:n_out]``.
    """

    def __init__(self, modes: CompiledModes, p, lattice, output, *, rtol, atol, event_tol, hmax, eps):
        self.modes = modes
        nx, nq, g = modes.nx, modes.nq, max(1, modes.max_guards) + 1
        self.p = np.ascontiguousarray(p, dtype=float)
        self.lattice = np.ascontiguousarray(lattice, dtype=float)
        self.output_flags = np.ascontiguousarray(output, dtype=np.uint8)
        capacity = int(self.output_flags.sum())
        self.t = np.zeros(capacity)
        self.x = np.zeros((capacity, nx))
        self.q = np.zeros((capacity, nq))
        self.y = np.zeros(nx + nq)
        self.q_offset = np.zeros(nq)
        self.orient, self.offset = np.zeros(g), np.zeros(g)
        self.armed, self.grazing, self.two_sided = (np.zeros(g, dtype=np.intc) for _ in range(3))
        c = self.call = _Call()
        c.p, c.lattice, c.output = _pointer(self.p), _pointer(self.lattice), _pointer(
            self.output_flags, ctypes.POINTER(ctypes.c_ubyte))
        c.n_lattice, c.capacity = self.lattice.size, capacity
        c.out_t, c.out_x, c.out_q = _pointer(self.t), _pointer(self.x), _pointer(self.q)
        c.rtol, c.atol, c.event_tol, c.hmax, c.eps = rtol, atol, event_tol, hmax, eps
        c.y, c.q_offset = _pointer(self.y), _pointer(self.q_offset)
        c.orient, c.offset = _pointer(self.orient), _pointer(self.offset)
        c.armed, c.grazing, c.two_sided = (_pointer(a, _int_p) for a in (self.armed, self.grazing, self.two_sided))
        self.hmax = hmax

    def advance(self, mode: str, t: float, x: np.ndarray, t_final: float, q_offset: np.ndarray, orientation,
                armed, grazing, offset, two_sided, max_steps: int) -> int:
        """Integrate ``mode`` from (t, x) to its first event or t_final; returns the driver's status.

        Afterwards ``call.t_end``, ``y`` (state and segment quadratures there)
        and ``call.guard`` (the event's guard, −1 at t_final) describe where
        it stopped, and rows up to ``call.n_out`` are written.
        """
        c = self.call
        n = len(orientation)
        self.orient[:n], self.offset[:n] = orientation, offset
        self.armed[:n], self.grazing[:n], self.two_sided[:n] = armed, grazing, two_sided
        self.y[:self.modes.nx] = x
        self.y[self.modes.nx:] = 0.0
        self.q_offset[:] = q_offset
        c.mode, c.t, c.t_final, c.h, c.max_steps = self.modes.mode_index[mode], t, t_final, 0.0, max_steps
        c.next = int(np.searchsorted(self.lattice, t, side="right"))
        return self._advance_c(c)

    def _advance_c(self, c) -> int:
        return self.modes._advance(ctypes.byref(c))

    @property
    def stats(self) -> dict[str, int]:
        c = self.call
        return {"steps": c.steps, "rejected_steps": c.rejected, "rhs_evaluations": c.rhs_evals,
                "guard_evaluations": c.guard_evals, "switch_evaluations": c.switch_evals, "switch_splits": c.splits}


def available() -> bool:
    """Whether compiled integration can be used here (JIT enabled)."""
    return jit.enabled() and os.environ.get("CARGO_OPT_COMPILED", "1") != "0"
