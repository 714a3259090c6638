"""Node flows by CVODES: the time-scaled flow of each mode over one node interval, with forward sensitivities.

dx/dσ = h·f(τ + h·σ, x, p), σ ∈ [0, 1], with p_aug = (p, τ, h), so that the
interval start τ [s] and length h [s] are plain inputs; CasADi differentiates
through CVODES by forward sensitivities (which miss the jumps of integrands at
switches, see :mod:`~cargo_opt.hybrid.node_flows.compiled`). The fallback of
the compiled node flows, and what they integrate negative intervals with.
"""

from __future__ import annotations

import casadi as ca

from cargo_opt.hybrid.system import HybridSystem


class CvodesFlows:
    """The CVODES :class:`~cargo_opt.hybrid.node_flows.NodeFlows`: time-scaled flows differentiated by CasADi.

    ``step(mode)``: (x0, p_aug) -> xf, the state after σ ∈ [0, 1] of
    dx/dσ = h·f(τ + h·σ, x, p) with p_aug = (p, τ, h), and qf, the system's
    quadratures integrated over the interval (when it has any); ``transition_matrix``
    adds the state-transition matrix ∂xf/∂x0; ``sampler(mode, n)`` returns the
    states at σ = 1/n, 2/n, …, 1. Built on first use and cached. Holds the
    mode flows, not the system, so that the per-system cache can drop it.
    """

    def __init__(self, system: HybridSystem, rtol: float, atol: float, method: str, max_num_steps: int):
        self.name, self.nx, self.np = system.name, system.nx, system.np
        self.flows = {name: mode.flow for name, mode in system.modes.items()}
        self.quadratures = {name: mode.quadratures for name, mode in system.modes.items()}
        self.nq = len(system.quadrature_names)
        self.opts = {"abstol": atol, "reltol": rtol, "max_num_steps": max_num_steps,
                     "linear_multistep_method": method,
                     "nonlinear_solver_iteration": "newton" if method == "bdf" else "functional",
                     "disable_internal_warnings": True, "show_eval_warnings": False}
        if self.nq:  # the integrands have kinks (|I|, positive parts): unchecked, they are off by 1e-5
            self.opts["quad_err_con"] = True
        self._cache: dict[tuple, ca.Function] = {}

    def _dae(self, mode: str) -> dict:
        x, p = ca.SX.sym("x", self.nx), ca.SX.sym("p", self.np)
        tau, h, sigma = ca.SX.sym("tau"), ca.SX.sym("h"), ca.SX.sym("sigma")
        t = tau + h * sigma
        dae = {"t": sigma, "x": x, "p": ca.vertcat(p, tau, h), "ode": h * self.flows[mode](t, x, p)}
        if self.nq:
            rates = self.quadratures[mode]
            dae["quad"] = h * rates(t, x, p) if rates is not None else ca.SX.zeros(self.nq)
        return dae

    def sampler(self, mode: str, n: int = 1) -> ca.Function:
        key = ("sample", mode, n)
        if key not in self._cache:
            grid = [k / n for k in range(1, n + 1)]
            self._cache[key] = ca.integrator(f"{self.name}_{mode}_{n}", "cvodes", self._dae(mode), 0.0, grid,
                                             self.opts)
        return self._cache[key]

    def step(self, mode: str) -> ca.Function:
        return self.sampler(mode, 1)

    def transition_matrix(self, mode: str) -> ca.Function:
        key = ("stm", mode)
        if key not in self._cache:
            x0, p_aug = ca.MX.sym("x0", self.nx), ca.MX.sym("p_aug", self.np + 2)
            xf = self.step(mode)(x0=x0, p=p_aug)["xf"]
            self._cache[key] = ca.Function(f"stm_{mode}", [x0, p_aug], [xf, ca.jacobian(xf, x0)],
                                           ["x0", "p_aug"], ["xf", "stm"])
        return self._cache[key]

    def clear(self) -> None:
        """Nothing to forget: CVODES node flows keep no values (see ``NodeFlows.clear``)."""
