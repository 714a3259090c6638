"""A system's compiled library: the generated C code of its modes, built with the driver, cached on disk.

See :mod:`cargo_opt.hybrid.compiled` for what the library computes;
:class:`CompiledModes` generates the code (CasADi's code generator for the
modes' functions, a generated header ``rk_modes.h`` of sizes and tables for
the driver), compiles it with ``rk_driver.c`` and loads it.
"""

from __future__ import annotations

import ctypes
import hashlib
import inspect
import shutil
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from cargo_opt.hybrid import jit
from cargo_opt.hybrid.compiled import interface
from cargo_opt.hybrid.system import HybridSystem

#: Bumped whenever the generated code or the calling convention changes.
FORMAT = "cargo_opt-rk-5"
#: Gauss-Legendre nodes per piece of a kinked step's quadratures (exact for polynomials of degree 11).
GAUSS_NODES = 6
#: Warning flags of the driver's compilation (the generated code is CasADi's, compiled without them).
DRIVER_WARNINGS: tuple[str, ...] = ("-Wall", "-Wextra")


def _load(path: Path) -> ctypes.CDLL:
    """The library at ``path``, its ``rk_call`` layout checked against the ctypes mirror."""
    library = ctypes.CDLL(str(path))
    interface.check_layout(library)
    return library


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

    This module's source, the interface's and those of ``modules`` (code
    that derives the compiled system), and every mode's serialized flow, quadrature, guard,
    reset and admissibility Functions (which hold the model's constants)
    with the guards' directions and the outcomes' targets. As
    ``CompiledModes(identity=...)`` it lets a cached library load without
    generating its code (seconds per process for a large system).
    """
    digest = hashlib.sha256()
    for module in (sys.modules[__name__], interface, *modules):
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


def _c_array(name: str, values) -> str:
    """A C array definition of doubles, exactly (hexadecimal literals)."""
    values = np.asarray(values, dtype=float)
    dims = "".join(f"[{n}]" for n in values.shape)

    def braced(array: np.ndarray) -> str:
        if array.ndim == 1:
            return "{" + ", ".join(float(v).hex() for v in array) + "}"
        return "{" + ", ".join(braced(row) for row in array) + "}"

    return f"static const double {name}{dims} = {braced(values)};"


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
    integrated as states (:mod:`cargo_opt.hybrid.node_flows.compiled`); a
    simulated system has none. ``switches(mode, t, y, p)``, when given, lists
    the switching functions instead of :func:`switching_functions` of the
    right-hand side (for a right-hand side whose branches are known to be
    another's: a variational system's are its flow's). ``identity``, when
    given, replaces the generated source in the cache key: a string that
    determines that source (the caller's duty), so that a cached library is
    loaded without generating its code. ``defines`` are preprocessor macros
    of the driver (``-D`` flags; see ``RK_SPLIT_AT_T_FINAL`` in rk_driver.c).
    ``quadratures_apart`` (a simulated system, neither ``switches`` nor
    ``switch_jumps`` given) lets every mode with a smooth flow integrate its
    quadratures apart from the steps' splitting (see
    :mod:`cargo_opt.hybrid.compiled`, "Switches"); off, their switches
    split the steps as a flow's do.
    The driver is compiled with ``DRIVER_WARNINGS`` (its warnings are
    logged), the generated code without; the loaded library's ``rk_call``
    layout is checked against the ctypes mirror.
    """

    def __init__(self, system: HybridSystem, flags: tuple[str, ...] = jit.NATIVE_FLAGS, switch_jumps=None,
                 switches=None, identity: str | None = None, defines: tuple[str, ...] = (),
                 quadratures_apart: bool = True):
        self.system, self.switch_jumps, self.switches = system, switch_jumps, switches
        self.quadratures_apart = quadratures_apart and switches is None and switch_jumps is None
        self.mode_names = tuple(system.modes)
        self.mode_index = {name: k for k, name in enumerate(self.mode_names)}
        self.nx, self.nq = system.nx, len(system.quadrature_names)
        self.max_guards = max((len(m.guards) for m in system.modes.values()), default=0)

        driver_defines = tuple(f"-D{name}" for name in defines)
        driver = interface.DRIVER_SOURCE.read_text() + interface.DRIVER_HEADER.read_text()

        def source() -> tuple[str, str]:
            """The generated code of the modes and the generated header the driver includes."""
            generated, functions = self._generate()
            return generated, self._prelude(functions)

        # the cache key: the generated source, or (when given) a cheaper identity of it, so that
        # a cached library loads without generating its code (seconds for a variational system)
        code = source() if identity is None else None
        digest = hashlib.sha256()
        for part in (FORMAT, ca.__version__, jit.host(), jit.compiler(), " ".join(flags + DRIVER_WARNINGS),
                     f"apart={self.quadratures_apart}",
                     " ".join(driver_defines), driver + ("\n".join(code) if identity is None else identity)):
            digest.update(part.encode())
            digest.update(b"\0")

        def build(work: Path) -> Path:
            generated, prelude = code if code is not None else source()
            (work / "modes.c").write_text(generated)
            (work / "rk_modes.h").write_text(prelude)
            for path in (interface.DRIVER_SOURCE, interface.DRIVER_HEADER):
                shutil.copyfile(path, work / path.name)
            return jit.compile_sources([work / "modes.c", (work / "rk_driver.c", DRIVER_WARNINGS + driver_defines)],
                                       work / "lib.so", flags)

        self.library = jit.cached_library(digest.hexdigest()[:40], build, _load)
        self.run = self.library.rk_run
        self.run.argtypes = [ctypes.POINTER(interface.RkCall)]
        self.run.restype = ctypes.c_int
        self._guard_values = self.library.rk_guard_values
        self._guard_values.argtypes = [ctypes.c_int, ctypes.c_long] + [interface.DOUBLE_P] * 4
        self._guard_values.restype = None

    def guard_values(self, mode: str, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The guards of ``mode`` (in its order) at times t [s] (n) and states x (n × nx), by the compiled code:
        (n × the mode's guards)."""
        t, x = np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(x, dtype=float).reshape(-1, self.nx)
        p = np.ascontiguousarray(p, dtype=float)
        out = np.zeros((t.size, len(self.system.modes[mode].guards)))
        if out.size:
            self._guard_values(self.mode_index[mode], t.size, *(interface.pointer(a) for a in (t, x, p, out)))
        return out

    def _generate(self) -> tuple[str, list[ca.Function]]:
        """C code of every mode's right-hand side, switching functions, guards, guard rates and outcomes."""
        system = self.system
        t, x, p = system.symbols()
        functions, self.switch_counts, self.apart = [], [], []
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
            # quadratures apart from the error control: those of a simulated mode whose flow is smooth
            apart = (self.quadratures_apart and self.nq > 0
                     and not switching_functions(mode.flow(t, x, p), ca.vertcat(t, x)))
            self.apart.append(apart)
            if apart:
                add(f"m{k}_qrates", [quad])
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
        """The header rk_modes.h: sizes, the generated functions, the per-mode and per-guard tables, the tableau."""
        from scipy.integrate._ivp import dop853_coefficients as dop853  # only when a library is built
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
        nodes, weights = np.polynomial.legendre.leggauss(GAUSS_NODES)
        admissibility = max((f.numel_out(0) for f in functions if f.name().endswith("_outcomes")), default=1)
        lines = [
            "#include <math.h>", "#include <string.h>",
            "typedef long long cint;", "typedef int (*cfun)(const double **, double **, cint *, double *, int);",
            *(f"int {f.name()}(const double **arg, double **res, cint *iw, double *w, int mem);" for f in functions),
            f"#define NX {self.nx}", f"#define NQ {self.nq}", f"#define MAXG {g_max}", f"#define MAXO {o_max}",
            f"#define MAXA {max(1, admissibility)}", f"#define MAX_ATTEMPTS {interface.MAX_ATTEMPTS}", f"#define MAXS {max(1, *self.switch_counts)}",
            f"#define SZ_ARG {max(f.sz_arg() for f in functions)}", f"#define SZ_RES {max(f.sz_res() for f in functions)}",
            f"#define SZ_IW {max(f.sz_iw() for f in functions)}", f"#define SZ_W {max(f.sz_w() for f in functions)}",
            f"static const cfun RHS[] = {{{table('rhs')}}};",
            f"static const cfun SWITCHES[] = {{{table('switches')}}};",
            f"static const cfun GUARDS[] = {{{table('guards')}}};",
            f"static const cfun RATES[] = {{{table('rates')}}};",
            f"static const cfun JUMPS[] = {{{table('jumps')}}};",
            f"static const cfun QRATES[] = {{{table('qrates')}}};",
            f"static const int APART[] = {{{', '.join(str(int(a)) for a in self.apart)}}};",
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
            f"#define GAUSS {GAUSS_NODES}", _c_array("GAUSS_X", (nodes + 1) / 2), _c_array("GAUSS_W", weights / 2),
        ]
        return "\n".join(lines)
