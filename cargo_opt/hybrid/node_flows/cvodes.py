"""Node flows by CVODES: the time-scaled flow of each mode over one node interval, with forward sensitivities.

dx/dσ = h·f(τ + h·σ, x, p), σ ∈ [0, 1], with p_aug = (p, τ, h), so that the
interval start τ [s] and length h [s] are plain inputs; CasADi differentiates
through CVODES by forward sensitivities (which miss the jumps of integrands at
switches, see :mod:`~cargo_opt.hybrid.node_flows.compiled`). The fallback of
the compiled node flows, and what they integrate negative intervals with.
"""

from __future__ import annotations

import casadi as ca

from cargo_opt.hybrid.time_scaled import cvodes_options, time_scaled_flow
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
        self.max_num_steps, self.rtol, self.atol, self.method = max_num_steps, rtol, atol, method
        self._cache: dict[tuple, ca.Function] = {}

    def _integrator(self, name: str, mode: str, grid: list[float]) -> ca.Function:
        """CVODES over the node interval, σ ∈ [0, 1], with outputs at the ``grid`` points of σ."""
        rates = self.quadratures[mode] if self.nq else None
        sigma, x, p_aug, parts = time_scaled_flow(self.flows[mode], rates, self.nx, self.np)
        dae = {"t": sigma, "x": x, "p": p_aug, **parts}
        if self.nq and "quad" not in dae:  # a mode without quadratures: their rates are zero
            dae["quad"] = ca.SX.zeros(self.nq)
        opts = cvodes_options(self.rtol, self.atol, self.method, self.max_num_steps, self.nq > 0)
        return ca.integrator(name, "cvodes", dae, 0.0, grid, opts)

    def sampler(self, mode: str, n: int = 1) -> ca.Function:
        key = ("sample", mode, n)
        if key not in self._cache:
            grid = [k / n for k in range(1, n + 1)]
            self._cache[key] = self._integrator(f"{self.name}_{mode}_{n}", mode, grid)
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
