"""The simulator: one hybrid system, fixed integrator settings, runs by the compiled or the CVODES loop."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cargo_opt.hybrid import jit as _jit
from cargo_opt.hybrid.compiled import CompiledModes, system_identity
from cargo_opt.hybrid.per_system import PerSystemCache
from cargo_opt.hybrid.simulation.compiled_loop import run_batch, run_compiled
from cargo_opt.hybrid.simulation.cvodes_loop import CvodesRun
from cargo_opt.hybrid.simulation.functions import CvodesFunctions
from cargo_opt.hybrid.simulation.grids import FixedGrid, FreeGrid
from cargo_opt.hybrid.simulation.results import LoggedRun, SimulationResult
from cargo_opt.hybrid.simulation.rules import RunSettings
from cargo_opt.hybrid.system import HybridSystem


class Simulator:
    """Event-driven simulator of one hybrid system with fixed integrator settings.

    With ``method="dop853"`` (default) it holds the system's compiled library
    (:meth:`compiled_modes`, built or loaded on the first run); with
    ``"adams"``/``"bdf"`` the CVODES loop's Functions (``functions``, a
    :class:`~cargo_opt.hybrid.simulation.functions.CvodesFunctions`: one
    CVODES integrator per mode, built on first use). Either way repeated runs
    with any p, x0 and horizon reuse them.

    ``rtol``/``atol`` are the relative and absolute tolerances of the state
    and the quadratures (the error control of DOP853, CVODES' tolerances);
    ``points_per_window`` is the number of grid intervals per
    integrator call, at each of which the guards are checked (120 by
    default: with its many divisors, a window on an output lattice can cover
    nearly any whole number of lattice intervals up to 120, and fewer
    windows mean fewer CVODES restarts, each far costlier than a grid point;
    for DOP853 it sets the detection lattice window/points_per_window);
    ``method`` is ``"dop853"`` (compiled, see :mod:`cargo_opt.hybrid.compiled`;
    falls back to ``"adams"`` without the JIT), ``"adams"`` (Adams–Moulton,
    for non-stiff mechanics, the Cargo flows included) or ``"bdf"`` (for
    stiff flows); ``max_num_steps`` caps CVODES steps per call (for DOP853:
    steps per ``window`` of integration). ``jit`` is the CVODES loop's
    choice of compiled evaluation (see ``CvodesFunctions``); ``jit=False``
    also turns "dop853" into "adams". ``quadratures_apart`` (DOP853) lets a
    mode with a smooth flow take a kinked step's quadratures from their
    pieces between the kinks instead of splitting the steps at its
    integrands' switches (:mod:`cargo_opt.hybrid.compiled`, "Switches"):
    fewer steps at the same tolerance; False splits them. ``compiled`` names
    what is evaluated by compiled code ("modes" for the compiled library).
    """

    def __init__(self, system: HybridSystem, *, rtol: float = 1e-10, atol: float = 1e-12,
                 points_per_window: int = 120, method: str = "dop853", max_num_steps: int = 20000,
                 jit: bool | None = None, quadratures_apart: bool = True):
        if method not in METHODS:
            raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}, not {method!r}")
        if points_per_window < 1:
            raise ValueError("points_per_window must be at least 1")
        self.system = system
        self.rtol, self.atol = rtol, atol
        self.points_per_window = int(points_per_window)
        self.method = method
        self._modes: CompiledModes | None = None
        if method == "dop853" and (jit is False or not _jit.enabled()):
            self.method = "adams"  # compiled integration needs the compiler: CVODES on the virtual machine
        self.max_num_steps = int(max_num_steps)
        self.jit, self.quadratures_apart = jit, bool(quadratures_apart)
        # the CVODES loop's Functions: built only when used ("dop853" falls back to "adams")
        self.functions = CvodesFunctions(system, rtol=rtol, atol=atol, points_per_window=self.points_per_window,
                                         method="adams" if method == "dop853" else method,
                                         max_num_steps=self.max_num_steps, jit=jit)
        self.compiled = self.functions.compiled  # names of the Functions evaluated by compiled code

    def compiled_modes(self) -> CompiledModes | None:
        """The system's compiled library (method "dop853"), built or loaded on first use, one per system family.

        None after a failed build, which falls back to CVODES (``method``
        becomes "adams") with one logged warning.
        """
        if self._modes is None and self.method == "dop853":
            try:
                # keyed by the builder too: a test's builder of another variant gets its own library
                self._modes = _LIBRARIES.get(
                    self.system, (CompiledModes, self.quadratures_apart),
                    lambda: CompiledModes(self.system, identity=system_identity(self.system),
                                          quadratures_apart=self.quadratures_apart))
                self.compiled.add("modes")
            except Exception as err:  # noqa: BLE001 - any failure falls back to CVODES
                _jit.fallback(f"compiled integration of {self.system.name!r}", "CVODES", err)
                self.method = "adams"
        return self._modes


    def run(self, x0, mode: str, t_final: float, p=None, *, t0: float = 0.0, output_step: float | None = None,
            window: float = 0.5, max_events: int = 10000, event_time_tol: float = 1e-10,
            zeno_events: int = 50, zeno_window: float = 1e-6, guard_zero_tol: float = 1e-9) -> SimulationResult:
        """Simulate from state ``x0`` in ``mode`` at time ``t0`` [s] to ``t_final`` [s].

        ``p`` defaults to the system's default parameters. ``output_step`` [s]
        selects a fixed output grid (guards are then checked on a lattice that
        contains it, spaced at most window/points_per_window). ``window`` [s]
        is the longest stretch one integrator call covers (CVODES; the first
        window of a segment is about 1.1× the mode's last duration), guards
        being checked at points_per_window equally spaced points of each
        window; for DOP853 it is the longest step, guards being checked at
        every step end and on the lattice of spacing at most
        window/points_per_window.
        ``event_time_tol`` [s] bounds the error of each located event time
        relative to the computed trajectory (the trajectory itself carries the
        integration error set by rtol/atol). The run stops with status
        ``"max_events"`` after ``max_events`` events and ``"zeno"`` when
        ``zeno_events`` consecutive events fall within ``zeno_window`` [s].
        ``guard_zero_tol`` (in guard units) is how close to zero a guard must
        be at mode entry to count as *at* zero (see :func:`~cargo_opt.hybrid.simulation.rules.entry_rule`).
        """
        grid, settings, p, x0 = self._checked(x0, mode, t_final, p, t0, output_step, window, max_events,
                                              event_time_tol, zeno_events, zeno_window, guard_zero_tol)
        modes = self.compiled_modes()
        if modes is not None:
            return run_compiled(self, modes, grid, settings, p, float(t0), x0, mode, float(t_final))
        return CvodesRun(self, grid, settings, p).execute(float(t0), x0, mode, float(t_final))

    def run_batch(self, runs, *, t0: float | Sequence[float] = 0.0, output_step: float | None = None,
                  window: float = 0.5, max_events: int = 10000, event_time_tol: float = 1e-10, zeno_events: int = 50,
                  zeno_window: float = 1e-6, guard_zero_tol: float = 1e-9) -> list[LoggedRun | SimulationResult]:
        """Many runs with one set of settings: ``runs`` holds (x0, mode, t_final [s], p) per run.

        ``t0`` [s] (each run's start) and ``output_step`` [s] are one number
        for all runs, or one per run (a sequence). With the compiled library
        a completed run comes back as a
        :class:`~cargo_opt.hybrid.simulation.results.LoggedRun` (its samples
        and event log as arrays, no per-event objects), a stopped one as its
        SimulationResult; without it (CVODES) every run is a
        SimulationResult of :meth:`run`. The numbers are :meth:`run`'s.
        """
        steps, starts = (list(value) if isinstance(value, (list, tuple, np.ndarray)) else [value] * len(runs)
                         for value in (output_step, t0))
        options = dict(window=window, max_events=max_events, event_time_tol=event_time_tol,
                       zeno_events=zeno_events, zeno_window=zeno_window, guard_zero_tol=guard_zero_tol)
        modes = self.compiled_modes()
        if modes is None:
            return [self.run(x0, mode, t_final, p, t0=start, output_step=step, **options)
                    for (x0, mode, t_final, p), step, start in zip(runs, steps, starts)]
        checked = []
        for (x0, mode, t_final, p), step, start in zip(runs, steps, starts):
            grid, settings, p, x0 = self._checked(x0, mode, t_final, p, start, step, **options)
            checked.append((grid, p, float(start), x0, mode, float(t_final)))
        return run_batch(self, modes, checked, settings) if checked else []

    def _checked(self, x0, mode: str, t_final: float, p, t0: float, output_step: float | None, window: float,
                 max_events: int, event_time_tol: float, zeno_events: int, zeno_window: float,
                 guard_zero_tol: float):
        """(grid, settings, p, x0) of one run, its arguments checked (see :meth:`run`)."""
        system = self.system
        if mode not in system.modes:
            raise KeyError(f"{system.name}: unknown mode {mode!r}; known: {', '.join(system.modes)}")
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.size != system.nx:
            raise ValueError(f"{system.name}: x0 has {x0.size} entries, the state has {system.nx}")
        p = system.default_parameters if p is None else np.asarray(p, dtype=float).ravel()
        if p.size != system.np:
            raise ValueError(f"{system.name}: p has {p.size} entries, expected {system.np}")
        if min(window, event_time_tol, zeno_window) <= 0 or (output_step is not None and output_step <= 0):
            raise ValueError("window, event_time_tol, zeno_window and output_step must be positive")
        n = self.points_per_window
        grid = (FreeGrid(t0, t_final, n, window / n) if output_step is None
                else FixedGrid(t0, t_final, output_step, window / n, n))
        settings = RunSettings(window, max_events, event_time_tol, zeno_events, zeno_window, guard_zero_tol)
        return grid, settings, p, x0


#: Integration methods: compiled DOP853 (default), CVODES Adams–Moulton or BDF.
METHODS = ("dop853", "adams", "bdf")

#: Simulators per system object (a run without p takes its system's defaults); libraries per family.
_SIMULATORS = PerSystemCache(by_family=False)
_LIBRARIES = PerSystemCache()


def simulator_for(system: HybridSystem, **options) -> Simulator:
    """The cached :class:`Simulator` of ``system`` with these constructor options.

    Cached per system object and dropped with it, so that :func:`simulate`
    builds each integrator once per system and options (a system must not be
    changed after its first simulation). A Simulator evaluates into shared
    buffers: use one per thread.
    """
    return _SIMULATORS.get(system, tuple(sorted(options.items())), lambda: Simulator(system, **options))


def simulate(system: HybridSystem, x0, mode: str, t_final: float, p=None, *, t0: float = 0.0,
             rtol: float = 1e-10, atol: float = 1e-12, output_step: float | None = None,
             max_events: int = 10000, event_time_tol: float = 1e-10, window: float = 0.5,
             points_per_window: int = 120, method: str = "dop853", max_num_steps: int = 20000,
             jit: bool | None = None,
             zeno_events: int = 50, zeno_window: float = 1e-6, guard_zero_tol: float = 1e-9) -> SimulationResult:
    """Simulate ``system`` from ``x0`` in ``mode`` over [t0, t_final] [s]; see :meth:`Simulator.run`.

    ``method``: ``"dop853"`` (compiled, default), ``"adams"`` or ``"bdf"``
    (CVODES), see :class:`Simulator`. The integrators are cached per system
    and (rtol, atol, points_per_window, method, max_num_steps, jit), so
    repeated calls cost no rebuilding.
    """
    sim = simulator_for(system, rtol=rtol, atol=atol, points_per_window=points_per_window, method=method,
                        max_num_steps=max_num_steps, jit=jit)
    return sim.run(x0, mode, t_final, p, t0=t0, output_step=output_step, window=window, max_events=max_events,
                   event_time_tol=event_time_tol, zeno_events=zeno_events, zeno_window=zeno_window,
                   guard_zero_tol=guard_zero_tol)
