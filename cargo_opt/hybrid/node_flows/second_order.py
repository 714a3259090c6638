"""Second-order node flows: the directional derivative of a node flow's state Jacobian, exact.

The monodromy of an orbit is built from the node flows' state-transition
matrices S = ∂x_f/∂x0; its derivative along a direction of the orbit's
unknowns and parameters needs the derivative of S itself. With the
first-order variational system as a system of its own,

    Y = (x, S),   Ẏ = F(t, Y, p) = (f, f_x S),   Y(τ) = (x0, I),

and Y_f = Ψ(τ + h; τ, Y(τ), p) its flow, the derivative of Y_f along
d = (δx0, δp, δτ, δh) is

    δY_f = F(τ + h, Y_f, p)·(δτ + δh) + Y'(τ + h),
    Ẏ' = F_Y Y' + F_p δp,   Y'(τ) = (δx0, 0) − F(τ, Y(τ), p)·δτ

(the start time moves the initial point along the flow; F_Y Y' + F_p δp is
CasADi's forward derivative of F, generated symbolically). Its x block is
δx_f, its S block δS, the second-order (forward-over-forward) variational
equations along one direction. (Y, Y', δp) — δp held constant as states
with zero rate — is integrated by the compiled DOP853 driver as another
guard-less system (error control on every entry), one direction per run,
so one library serves any number of directions and any parameters; where
compilation is off or fails it is integrated by CVODES instead (the
time-scaled system of :mod:`~cargo_opt.hybrid.time_scaled`).

Only the mechanical state is carried: the quadratures do not feed back into
f, so S and δS do not involve them, and neither does any switch of the
quadrature rates (the supply-power branches whose jumps the first-order
library applies to the quadratures' sensitivities). A flow f with switches
of its own (``if_else``, ``fabs`` … in the mechanical right-hand side)
would make S jump at them and needs jump terms this module does not apply:
it refuses such a system.
"""

from __future__ import annotations

import sys

import casadi as ca
import numpy as np

from cargo_opt.hybrid import jit as _jit
from cargo_opt.hybrid.compiled import switching_functions, system_identity
from cargo_opt.hybrid.node_flows.compiled import _guardless, _Integrator
from cargo_opt.hybrid.system import HybridSystem
from cargo_opt.hybrid.time_scaled import cvodes_options, time_scaled_flow


class SecondOrderFlows:
    """Directional derivatives of the node flows' state Jacobians of one system (see the module docs).

    ``rtol``/``atol`` are the integrator's tolerances on (Y, Y', δp).
    """

    def __init__(self, system: HybridSystem, rtol: float, atol: float, max_steps: int = 20000):
        self.system, self.nx, self.np = system, system.nx, system.np
        t, x, p = system.symbols()
        for mode_name, mode in system.modes.items():
            kinks = switching_functions(mode.flow(t, x, p), ca.vertcat(t, x))
            if kinks:
                raise ValueError(f"the flow of mode {mode_name!r} has {len(kinks)} switch(es); the second-order "
                                 "variational equations without jump terms would be wrong across them")
        self.ny = self.nx * (1 + self.nx)  # Y = (x, vec S)
        self._identity = np.eye(self.nx).ravel(order="F")  # S at a node interval's start
        self.states = 2 * self.ny + self.np
        y = ca.SX.sym("y", self.ny)
        self._first = {name: ca.Function(f"first_order_{name}", [t, y, p], [self._first_order(name, t, y, p)])
                       for name in system.modes}
        self._integrate = None
        if _jit.enabled():
            try:
                self._integrate = _Integrator(_guardless(system, "second_order", self.states, self._rates), rtol, atol,
                                              max_steps, identity="second order" + system_identity(
                                                  system, sys.modules[__name__]))
            except Exception as err:  # noqa: BLE001 - any failure falls back to CVODES, as the other flows
                _jit.fallback(f"second-order node flows of {system.name!r}", "CVODES", err)
        if self._integrate is None:
            self._cvodes = {}
            self._integrate = self._by_cvodes
            self.opts = cvodes_options(rtol, atol, "adams", max_steps, quadratures=False)

    def _first_order(self, mode: str, t, y, p):
        """F(t, Y, p) = (f, f_x S): the first-order variational rates, S column-major after x."""
        x = y[:self.nx]
        f = self.system.modes[mode].flow(t, x, p)
        sens = ca.reshape(y[self.nx:], self.nx, self.nx)
        return ca.vertcat(f, ca.vec(ca.mtimes(ca.jacobian(f, x), sens)))

    def _rates(self, mode: str, t, y, p):
        """(F, F_Y Y' + F_p δp, 0) on the state (Y, Y', δp)."""
        ny = self.ny
        big, tangent, d_p = y[:ny], y[ny:2 * ny], y[2 * ny:]
        rates = self._first_order(mode, t, big, p)
        return ca.vertcat(rates, ca.jtimes(rates, ca.vertcat(big, p), ca.vertcat(tangent, d_p)),
                          ca.SX.zeros(self.np))

    def _by_cvodes(self, mode: str, y0: np.ndarray, p: np.ndarray, tau: float, h: float) -> np.ndarray:
        """The same integration by CVODES (time-scaled, Adams), where the compiled driver is unavailable."""
        if mode not in self._cvodes:
            t, y, q = ca.SX.sym("t"), ca.SX.sym("y", self.states), ca.SX.sym("p", self.np)
            rates = ca.Function(f"second_order_{mode}", [t, y, q], [self._rates(mode, t, y, q)])
            sigma, state, p_aug, parts = time_scaled_flow(rates, None, self.states, self.np)
            self._cvodes[mode] = ca.integrator(f"second_order_{mode}", "cvodes",
                                               {"t": sigma, "x": state, "p": p_aug, **parts}, 0.0, 1.0, self.opts)
        return np.asarray(self._cvodes[mode](x0=y0, p=np.concatenate([p, [tau, h]]))["xf"]).ravel()

    def clear(self) -> None:
        """Nothing to forget: these flows keep no values between evaluations, only their integrators (the node
        flows' cache clears every entry it holds, :func:`~cargo_opt.hybrid.node_flows.cache.clear_flow_caches`)."""

    def directional(self, mode: str, x0: np.ndarray, p_aug: np.ndarray, direction: np.ndarray
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(x_f, S, δx_f, δS) of the node interval (τ, h) = p_aug[-2:] from x0 along direction (δx0, δp, δτ, δh).

        S = ∂x_f/∂x0 (nx × nx); δx_f and δS its derivatives along the
        direction (length nx + np + 2, in the order of (x0, p_aug)).
        """
        nx, ny, npar = self.nx, self.ny, self.np
        p, tau, h = p_aug[:-2], float(p_aug[-2]), float(p_aug[-1])
        if not h >= 0:
            raise ValueError(f"node interval of negative length {h!r} s")
        d_x0, d_p, d_tau, d_h = direction[:nx], direction[nx:nx + npar], direction[-2], direction[-1]
        start = np.concatenate([x0, self._identity])
        tangent = np.zeros(ny)
        if d_tau:  # F is evaluated only where the times move (its call costs about as much as a short run)
            tangent -= np.asarray(self._first[mode](tau, start, p)).ravel() * d_tau
        tangent[:nx] += d_x0
        y = self._integrate(mode, np.concatenate([start, tangent, d_p]), p, tau, h)
        end = y[:ny]
        d_end = y[ny:2 * ny]
        if d_tau + d_h:
            d_end = d_end + np.asarray(self._first[mode](tau + h, end, p)).ravel() * (d_tau + d_h)
        return (end[:nx], end[nx:].reshape((nx, nx), order="F"), d_end[:nx],
                d_end[nx:].reshape((nx, nx), order="F"))
