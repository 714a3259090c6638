"""Compiled node-interval flow maps with exact first derivatives (the optimiser's integrators).

:class:`~cargo_opt.hybrid.node_flows.cvodes.CvodesFlows` integrates each node
interval with CVODES and differentiates through it by forward sensitivities:
general, but slow where it matters most (the optimiser's constraint
Jacobians, most of their time CVODES's own overhead). :class:`CompiledFlows`
offers the same ``step(mode)`` Functions, (x0, p_aug = (p, τ, h)) → (xf, qf),
computed by the compiled DOP853 driver of :mod:`cargo_opt.hybrid.compiled`
(switches of the integrands located and stepped over, error control), with a
Jacobian from the *variational equations* integrated in the same C call:

    y = (x, q),  ẏ = (f, g)(t, x, p),
    Ṡ_x = f_x S_x,  Ṡ_p = f_x S_p + f_p,  Q̇_x = g_x S_x,  Q̇_p = g_x S_p + g_p,

from S_x(τ) = I and zero for the others, over t ∈ [τ, τ + h] (f the mode's
flow, g its quadrature rates). With Φ the flow map, x_f = Φ(τ + h; τ, x0) and
q_f = ∫ g dt, the remaining columns are closed forms:

    ∂x_f/∂h = f(τ+h, x_f),   ∂x_f/∂τ = f(τ+h, x_f) − S_x f(τ, x0),
    ∂q_f/∂h = g(τ+h, x_f),   ∂q_f/∂τ = g(τ+h, x_f) − g(τ, x0) − Q_x f(τ, x0).

Every entry of p is differentiated by default (the augmented state has
ny·(1 + nx + np) entries, ny = nx + nq), so the Functions serve continuation
in any parameter; the optimiser asks for its free actuation only
(``sensitivity_parameters``). The error control covers the sensitivities too
(as CVODES's with ``errconS``).

Where a rate *jumps* (Cargo's drivetrain efficiency branch at a sign change
of the hip power makes the supply power jump), the variational equations
alone miss the term the moving switch time adds. The driver locates every
switch and steps over it; there the sensitivities jump by

    ΔS = (F⁻ − F⁺)·(∂t_s/∂θ)ᵀ,   ∂t_s/∂θ = −(σ_x S_x + ∂σ/∂θ) / (σ_t + σ_x f),

with F = (f, g) on the switch's two sides and σ its switching function
(θ = (x0, p)). CVODES's forward sensitivities miss this term.

Two libraries are compiled per system and cached on disk like the
simulator's: the nominal flows (y only) for function values (kept for the
last points, which IPOPT's Jacobian evaluations ask for again), and the
variational ones for Jacobians. Values always come from the nominal
library, so that they do not depend on which Jacobians were evaluated
before.
"""

from __future__ import annotations

import sys
from collections import OrderedDict

import casadi as ca
import numpy as np

from cargo_opt.hybrid.buffers import Evaluator
from cargo_opt.hybrid.compiled import FAILURES, REACHED, CompiledModes, Session, switching_functions, system_identity
from cargo_opt.hybrid.compiled.session import shared_workspace
from cargo_opt.hybrid.node_flows.callbacks import NumericFunction, Step
from cargo_opt.hybrid.node_flows.cvodes import CvodesFlows
from cargo_opt.hybrid.system import HybridSystem, Mode

#: Values and Jacobians kept per mode: IPOPT asks for g and its Jacobian at the same points (each needs
#: the values), one NLP evaluation integrates some intervals twice (an event's outcome rows and the
#: shooting residual), and the Floquet analysis after the solve asks for the solution's Jacobians again.
CACHE_SIZE = 512


def _guardless(system: HybridSystem, name: str, states: int, rhs) -> HybridSystem:
    """A system with ``system``'s modes, no guards, ``states`` states and flows ``rhs(mode, t, y, p)``."""
    t, y, p = ca.SX.sym("t"), ca.SX.sym("y", states), ca.SX.sym("p", system.np)
    modes = {mode: Mode(mode, ca.Function(f"{name}_{mode}", [t, y, p], [rhs(mode, t, y, p)], ["t", "x", "p"], ["f"]))
             for mode in system.modes}
    return HybridSystem(f"{system.name}_{name}", tuple(f"y{k}" for k in range(states)), system.parameter_names,
                        system.default_parameters, modes)


class _Integrator:
    """One reusable run of a guard-less compiled library: y(τ + h) from y(τ) in a mode."""

    def __init__(self, system: HybridSystem, rtol: float, atol: float, max_steps: int, switch_jumps=None,
                 switches=None, identity: str | None = None):
        self.library = CompiledModes(system, switch_jumps=switch_jumps, switches=switches, identity=identity)
        self.settings = dict(rtol=rtol, atol=atol, event_tol=1e-10, eps=1e-9, max_steps=max_steps, max_events=1,
                             zeno_events=1, zeno_window=1e-6)
        self.session = Session(self.library, system.default_parameters, np.zeros(1), np.zeros(1), record_events=False,
                               hmax=np.inf, **self.settings)

    def __call__(self, mode: str, y0: np.ndarray, p: np.ndarray, tau: float, h: float) -> np.ndarray:
        if not h >= 0:
            raise ValueError(f"node interval of negative length {h!r} s")
        s, c = self.session, self.session.call
        if h == 0:
            return np.array(y0, dtype=float)
        s.p[:] = p
        s.lattice[0] = c.t_final = tau + h
        c.hmax = h
        c.n_out = c.n_log = c.n_events = 0
        self._check(s.run(mode, tau, y0), mode, tau, h)
        return s.y.copy()

    def sampled(self, mode: str, y0: np.ndarray, p: np.ndarray, tau: float, h: float, n: int) -> np.ndarray:
        """y (n × len(y0)) at τ + h·k/n, k = 1 … n: one run over the interval, the same steps as
        :meth:`__call__`'s (the last row is its y(τ + h)), the others from the steps' dense output."""
        if not h >= 0:
            raise ValueError(f"node interval of negative length {h!r} s")
        if h == 0:
            return np.tile(np.asarray(y0, dtype=float), (n, 1))
        lattice = tau + h * np.arange(1, n + 1) / n
        lattice[-1] = tau + h
        session = Session(self.library, p, lattice, np.ones(n, dtype=bool), record_events=False, hmax=h,
                          workspace=shared_workspace(self.library, 1), **self.settings)
        self._check(session.run(mode, tau, y0), mode, tau, h)
        rows = np.concatenate([x for _, x, _, _ in session.rows])
        rows[-1] = session.y  # exactly the run's end (the output row interpolates the last step at its end)
        return rows

    @staticmethod
    def _check(status: int, mode: str, tau: float, h: float) -> None:
        if status != REACHED:
            raise RuntimeError(f"{mode} interval from t = {tau:.9g} s over {h:.3g} s: {INTEGRATION_FAILED} "
                               f"({FAILURES.get(status, status)})")


#: The words of a node interval the compiled driver could not integrate: CasADi passes an error raised in a
#: Callback on as a RuntimeError whose message ends in them, which the optimiser reports as a failed solve.
INTEGRATION_FAILED = "the compiled integrator stopped"


class CompiledFlows:
    """The compiled :class:`~cargo_opt.hybrid.node_flows.NodeFlows`, with exact Jacobians.

    Built from a system and the integrator tolerances; see the module docs.
    A node interval of negative length (a trial point past a mode-sequence
    boundary) is integrated backwards by CVODES instead. Each ``step``
    Function is a CasADi Callback (numeric evaluation only, usable in MX
    graphs and by IPOPT), its Jacobian another.
    ``sensitivity_parameters`` (indices into p; None: all) are the
    parameters whose sensitivities are integrated; the Jacobians declare
    the others' columns structurally zero, so only a caller that holds them
    constant may use it (the optimiser: its free actuation only, a smaller
    variational system).
    """

    def __init__(self, system: HybridSystem, rtol: float, atol: float, max_steps: int = 20000,
                 sensitivity_parameters: tuple[int, ...] | None = None):
        self.system, self.rtol, self.atol, self.max_steps = system, rtol, atol, max_steps
        self.nx, self.np, self.nq = system.nx, system.np, len(system.quadrature_names)
        self.sensitive = tuple(range(system.np)) if sensitivity_parameters is None else \
            tuple(sorted(set(sensitivity_parameters)))
        nx, npar, nq = self.nx, len(self.sensitive), self.nq
        self.ny = nx + nq
        identity = system_identity(system, sys.modules[__name__])
        self.nominal = _Integrator(_guardless(system, "nominal", self.ny, self._rates), rtol, atol, max_steps,
                                   identity="nominal" + identity)
        self.variational = _Integrator(
            _guardless(system, "variational", self.ny * (1 + nx + npar), self._variational_rates), rtol, atol,
            max_steps, self._switch_jumps, self._switches, f"variational {self.sensitive}" + identity)
        t, x, p = system.symbols()
        self._end_rates = {  # called twice per Jacobian: through buffers, not Function.call's conversions
            mode: Evaluator(ca.Function(f"rates_{mode}", [t, x, p],
                                        [ca.densify(self._rates(mode, t, ca.vertcat(x, ca.SX.zeros(nq)), p))],
                                        ["t", "x", "p"], ["rates"]), ("t", "x", "p"), ("rates",))
            for mode in system.modes}
        self._functions: dict[tuple, ca.Function] = {}
        self._cvodes_flows = None
        # the variational run's start but for x0: (x0, q = 0, S = ∂y/∂(x0, p_s) = [I; 0 | 0]), S column-major
        sens0 = np.zeros((self.ny, nx + npar))
        sens0[:nx, :nx] = np.eye(nx)
        self._variational_start = np.concatenate([np.zeros(self.ny), sens0.ravel(order="F")])
        self._sensitive_columns = list(range(nx)) + [nx + k for k in self.sensitive]
        self.cache: dict[str, OrderedDict] = {mode: OrderedDict() for mode in system.modes}
        self.jacobians: dict[str, OrderedDict] = {mode: OrderedDict() for mode in system.modes}

    # -- the right-hand sides

    def _rates(self, mode: str, t, y, p):
        """(f, g) of ``mode`` at (t, x = y[:nx], p): the state's and the quadratures' rates."""
        m, x = self.system.modes[mode], y[:self.nx]
        quad = m.quadratures(t, x, p) if m.quadratures is not None and self.nq else ca.SX.zeros(self.nq)
        return ca.vertcat(m.flow(t, x, p), quad)

    def _variational_rates(self, mode: str, t, y, p):
        """The rates of (y, S = ∂y/∂(x0, p_s)) with S stored column-major after y (ny × (nx + n_s)).

        p_s: the sensitivity parameters.
        """
        ny, nx = self.ny, self.nx
        rates = self._rates(mode, t, y, p)
        sens = ca.reshape(y[ny:], ny, nx + len(self.sensitive))
        state = y[:nx]
        grad_x, grad_p = ca.jacobian(rates, state), ca.jacobian(rates, self._sensitive(p))
        d_sens = ca.mtimes(grad_x, sens[:nx, :]) + ca.horzcat(ca.SX.zeros(ny, nx), grad_p)
        return ca.vertcat(rates, ca.vec(d_sens))

    def _switches(self, mode: str, t, y, p) -> list:
        """The switching functions of the variational rates: the rates' own (their derivatives branch alike).

        Found on (f, g), far smaller than the variational expression (whose
        traversal is slow).
        """
        return switching_functions(self._rates(mode, t, y, p), ca.vertcat(t, y[:self.nx]))

    def _switch_jumps(self, mode: str, t, y, t_after, y_after, p, switches):
        """ΔS at each switch (columns, stacked below zeros for y) from the points on its two sides."""
        ny, nx = self.ny, self.nx
        before, after = self._rates(mode, t, y, p), self._rates(mode, t_after, y_after, p)
        sens = ca.reshape(y[ny:], ny, nx + len(self.sensitive))
        state = y[:nx]
        columns = []
        for sigma in switches:
            grad_x = ca.jacobian(sigma, state)
            d_sigma = ca.mtimes(grad_x, sens[:nx, :]) \
                + ca.horzcat(ca.SX.zeros(1, nx), ca.jacobian(sigma, self._sensitive(p)))
            rate = ca.jacobian(sigma, t) + ca.mtimes(grad_x, before[:nx])
            columns.append(ca.vertcat(ca.SX.zeros(ny), ca.vec(ca.mtimes(before - after, -d_sigma / rate))))
        return ca.horzcat(*columns)

    def _sensitive(self, p):
        return ca.vertcat(*[p[k] for k in self.sensitive])

    # -- numbers

    def clear(self) -> None:
        """Forget the kept values and Jacobians (a benchmark's repeated run must integrate again)."""
        for cache in (*self.cache.values(), *self.jacobians.values()):
            cache.clear()

    def _cvodes(self) -> CvodesFlows:
        """CVODES node flows of the system with the same tolerances (for negative intervals)."""
        if self._cvodes_flows is None:
            self._cvodes_flows = CvodesFlows(self.system, self.rtol, self.atol, "adams", self.max_steps)
        return self._cvodes_flows

    def _backward(self, mode: str, jacobian: bool) -> ca.Function:
        """(x0, p_aug) → (x_f, q_f), or their Jacobian, by CVODES, for a node interval of negative length h.

        The compiled driver integrates forward only; a negative duration
        occurs only at trial points past a mode-sequence boundary (Newton,
        continuation), where the residual must still be defined and smooth.
        Values and Jacobian are separate Functions: a residual evaluation
        must not pay for CVODES's forward sensitivities.
        """
        key = ("backward", mode, jacobian)
        if key not in self._functions:
            step = self._cvodes().step(mode)
            x0, p_aug = ca.MX.sym("x0", self.nx), ca.MX.sym("p_aug", self.np + 2)
            out = step(x0=x0, p=p_aug)
            y = ca.vertcat(out["xf"], out["qf"]) if self.nq else out["xf"]
            self._functions[key] = ca.Function(f"backward_{'jacobian_' if jacobian else ''}{mode}", [x0, p_aug],
                                               [ca.jacobian(y, ca.vertcat(x0, p_aug)) if jacobian else y])
        return self._functions[key]

    def values(self, mode: str, x0: np.ndarray, p_aug: np.ndarray) -> np.ndarray:
        """(x_f, q_f) after the node interval (τ, h) = p_aug[-2:] from x0 at p = p_aug[:-2]."""
        return _kept(self.cache[mode], x0, p_aug, lambda: self._values(mode, x0, p_aug))

    def _values(self, mode: str, x0: np.ndarray, p_aug: np.ndarray) -> np.ndarray:
        if p_aug[-1] < 0:
            return np.asarray(self._backward(mode, jacobian=False)(x0, p_aug)).ravel()
        return self.nominal(mode, np.concatenate([x0, np.zeros(self.nq)]), p_aug[:-2], p_aug[-2], p_aug[-1])

    def jacobian(self, mode: str, x0: np.ndarray, p_aug: np.ndarray) -> np.ndarray:
        """∂(x_f, q_f)/∂(x0, p, τ, h), (nx + nq) × (nx + np + 2) (zero in the parameters not sensitive)."""
        return _kept(self.jacobians[mode], x0, p_aug, lambda: self._jacobian(mode, x0, p_aug))

    def _jacobian(self, mode: str, x0: np.ndarray, p_aug: np.ndarray) -> np.ndarray:
        ny, nx, ns = self.ny, self.nx, len(self.sensitive)
        p, tau, h = p_aug[:-2], float(p_aug[-2]), float(p_aug[-1])
        if h < 0:
            jac = np.asarray(self._backward(mode, jacobian=True)(x0, p_aug))
            fixed = [nx + k for k in range(self.np) if k not in self.sensitive]
            jac[:, fixed] = 0.0
            return jac
        y0 = self._variational_start.copy()
        y0[:nx] = x0
        y = self.variational(mode, y0, p, tau, h)
        end, jac = y[:ny], np.zeros((ny, nx + self.np + 2))
        jac[:, self._sensitive_columns] = y[ny:].reshape((ny, nx + ns), order="F")
        rates = self._end_rates[mode]
        rate_end, rate_start = rates(tau + h, end[:nx], p)[0].ravel(), rates(tau, x0, p)[0].ravel()
        d_tau = rate_end - jac[:, :nx] @ rate_start[:nx]
        d_tau[nx:] -= rate_start[nx:]
        jac[:, -2], jac[:, -1] = d_tau, rate_end
        return jac

    def samples(self, mode: str, x0: np.ndarray, p_aug: np.ndarray, n: int) -> np.ndarray:
        """States (nx × n) at τ + h·k/n, k = 1 … n, of the node interval (τ, h) = p_aug[-2:] from x0."""
        p, tau, h = p_aug[:-2], float(p_aug[-2]), float(p_aug[-1])
        if h < 0:
            return np.asarray(self._cvodes().sampler(mode, n)(x0=x0, p=p_aug)["xf"])
        return self.nominal.sampled(mode, np.concatenate([x0, np.zeros(self.nq)]), p, tau, h, n)[:, :self.nx].T

    def step(self, mode: str) -> ca.Function:
        """(x0, p_aug) → (xf, qf) of ``mode`` over one node interval (see ``NodeFlows.step``)."""
        return self._function(("step", mode), lambda: Step(self, mode))

    def sampler(self, mode: str, n: int = 1) -> ca.Function:
        """(x0, p) → xf, the states (nx × n) at σ = 1/n … 1 of the node interval (see ``NodeFlows.sampler``)."""
        return self._function(("sample", mode, n), lambda: NumericFunction(
            f"compiled_sampler_{mode}_{n}", [("x0", self.nx), ("p", self.np + 2)], [("xf", (self.nx, n))],
            lambda x0, p_aug: [self.samples(mode, x0, p_aug, n)]))

    def transition_matrix(self, mode: str) -> ca.Function:
        """(x0, p_aug) → (xf, stm = ∂xf/∂x0) of ``mode`` over one node interval (see ``NodeFlows``)."""
        nx = self.nx

        def evaluate(x0, p_aug):
            jac = self.jacobian(mode, x0, p_aug)
            return [self.values(mode, x0, p_aug)[:nx], jac[:nx, :nx]]

        return self._function(("stm", mode), lambda: NumericFunction(
            f"compiled_stm_{mode}", [("x0", nx), ("p_aug", self.np + 2)], [("xf", (nx, 1)), ("stm", (nx, nx))],
            evaluate))

    def _function(self, key: tuple, build) -> ca.Function:
        if key not in self._functions:
            self._functions[key] = build()
        return self._functions[key]


def _kept(cache: OrderedDict, x0: np.ndarray, p_aug: np.ndarray, compute) -> np.ndarray:
    """``compute()`` for the node interval (x0, p_aug), from ``cache`` when it was computed lately."""
    key = x0.tobytes() + p_aug.tobytes()
    if key not in cache:
        cache[key] = compute()
        if len(cache) > CACHE_SIZE:
            cache.popitem(last=False)
    return cache[key]
