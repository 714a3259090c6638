"""CVODES on a time-scaled flow: the one set-up of the simulator's CVODES loop and of the CVODES node flows.

An interval starting at τ [s] is integrated in scaled time σ,
dx/dσ = h·f(τ + h·σ, x, p), so that τ and the interval (or grid) length
h [s] are plain parameters, p_aug = (p, τ, h): one integrator per mode
serves every interval.
"""

from __future__ import annotations

import casadi as ca


def time_scaled_flow(flow: ca.Function, quadratures: ca.Function | None, nx: int, n_p: int):
    """(σ, x, p_aug, parts) of a mode's flow (and quadrature rates, when given) in scaled time.

    ``parts`` holds the scaled right-hand sides: ``"ode"``, and ``"quad"``
    when ``quadratures`` is given, as CasADi's integrator takes them.
    """
    x, p = ca.SX.sym("x", nx), ca.SX.sym("p", n_p)
    tau, h, sigma = ca.SX.sym("tau"), ca.SX.sym("h"), ca.SX.sym("sigma")
    t = tau + h * sigma
    parts = {"ode": h * flow(t, x, p)}
    if quadratures is not None:
        parts["quad"] = h * quadratures(t, x, p)
    return sigma, x, ca.vertcat(p, tau, h), parts


def cvodes_options(rtol: float, atol: float, method: str, max_num_steps: int, quadratures: bool, **extra) -> dict:
    """CVODES's options: tolerances, ``method`` "adams" (functional iteration) or "bdf" (Newton), ``extra``.

    With ``quadratures`` their error is controlled too (``quad_err_con``):
    integrands with kinks (|I|, positive parts) are otherwise far off.
    """
    options = {"abstol": atol, "reltol": rtol, "max_num_steps": max_num_steps, "linear_multistep_method": method,
               "nonlinear_solver_iteration": "newton" if method == "bdf" else "functional",
               "disable_internal_warnings": True, "show_eval_warnings": False, **extra}
    if quadratures:
        options["quad_err_con"] = True
    return options
