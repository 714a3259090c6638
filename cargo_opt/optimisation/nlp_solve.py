"""Solving an assembled :class:`~cargo_opt.optimisation.nlp_layout.NlpLayout` with IPOPT, and what to report of it.

Shared by the minimum-TCOT NLP of one payload and the co-design NLP of
several: IPOPT's settings from :class:`~cargo_opt.optimisation.options.MinTcotOptions`,
one solve returning the point, the multipliers, IPOPT's statistics and the
Functions it used, the unscaled measures recomputed with those Functions,
and the mapping of IPOPT's return status to ours.
"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from cargo_opt import interrupts
from cargo_opt.optimisation.nlp_layout import ConstraintKind, NlpLayout
from cargo_opt.optimisation.options import MinTcotOptions

#: Status of an NLP solved to IPOPT's tolerance whose optimum re-solves as a consistent orbit.
OPTIMAL = "optimal"
#: IPOPT return statuses that count as solved.
SOLVED_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
#: IPOPT return statuses that say the constraints cannot hold.
INFEASIBLE_STATUSES = ("Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility")
#: IPOPT's statistics copied into a result's ``ipopt`` record.
IPOPT_KEYS = ("return_status", "iterations", "primal_infeasibility", "dual_infeasibility", "solve_time")


def ipopt_options(options: MinTcotOptions) -> dict:
    """IPOPT's settings for ``options`` (tolerances, iterations, Hessian; quiet; adaptive barrier).

    Quiet includes CasADi's warning per NaN evaluation: a trial point where a
    node interval cannot be integrated (or the margin row is NaN) is an
    evaluation error by design, which IPOPT answers with a shorter step.
    """
    return {"show_eval_warnings": False, "ipopt.tol": options.tolerance,
            "ipopt.constr_viol_tol": options.constraint_tolerance,
            "ipopt.max_iter": options.max_iterations, "ipopt.hessian_approximation": options.hessian,
            "ipopt.print_level": 0, "ipopt.sb": "yes", "print_time": False, "error_on_fail": False,
            "ipopt.mu_strategy": "adaptive", "ipopt.acceptable_tol": options.acceptable_tolerance,
            "ipopt.acceptable_constr_viol_tol": options.constraint_tolerance * 10, "ipopt.acceptable_iter": 3}


#: IPOPT settings for a second attempt from the same start where an NLP of several blocks stalled: a longer
#: L-BFGS memory (the path can stall with one memory where another passes, and the other way round).
SECOND_MEMORY = {"ipopt.limited_memory_max_history": 20}

#: IPOPT's symmetric-rank-one update instead of BFGS. Where the Lagrangian's curvature along IPOPT's steps is
#: negative, BFGS skips its update (it can only hold positive curvature) and, after two skips, restarts its memory:
#: its model stays a multiple of the identity and the path crawls in steps of constant length whatever the memory
#: (docs/optimisation.md, "The co-design's Hessian"). SR1 keeps such curvature and IPOPT corrects the inertia.
SR1_UPDATE = {"ipopt.limited_memory_update_type": "sr1"}


def warm_start_options() -> dict:
    """IPOPT's settings for a start at an earlier optimum's point and multipliers."""
    return {"ipopt.warm_start_init_point": "yes", "ipopt.warm_start_bound_push": 1e-9,
            "ipopt.warm_start_mult_bound_push": 1e-9, "ipopt.mu_init": 1e-6}


def run_ipopt(nlp: dict, options: dict, start: dict, lbx, ubx, lbg, ubg, p=None, solver: ca.Function | None = None
              ) -> dict:
    """One IPOPT solve: point, multipliers, IPOPT's status, its own infeasibilities (the primal one also at its start,
    the rows' largest violation there), the Functions it used.

    ``solver``: the IPOPT Function of ``nlp`` with ``options`` when one was built before (see :func:`solve_layout`).
    """
    solver = solver or ca.nlpsol("min_tcot", "ipopt", nlp, options)
    started = time.perf_counter()
    extra = {} if p is None else {"p": p}
    sol = solver(**start, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, **extra)
    interrupts.check()  # an interrupted solve (CasADi took the signal for a failed evaluation) is no result
    stats = solver.stats()
    iterations = stats.get("iterations", {})
    return {"w": np.asarray(sol["x"]).ravel(), "lam_g": np.asarray(sol["lam_g"]).ravel(),
            "lam_x": np.asarray(sol["lam_x"]).ravel(), "f": float(sol["f"]),
            "return_status": stats["return_status"], "iterations": int(stats["iter_count"]),
            "primal_infeasibility": float(iterations["inf_pr"][-1]) if iterations.get("inf_pr") else math.nan,
            "start_infeasibility": float(iterations["inf_pr"][0]) if iterations.get("inf_pr") else math.nan,
            "dual_infeasibility": float(iterations["inf_du"][-1]) if iterations.get("inf_du") else math.nan,
            "solve_time": time.perf_counter() - started, "options": options,
            "jacobian": solver.get_function("nlp_jac_g"), "gradient": solver.get_function("nlp_grad_f")}


def solve_layout(layout: NlpLayout, objective: ca.MX, g: ca.MX, options: dict, start: dict,
                 solvers: dict | None = None) -> dict:
    """IPOPT on min objective s.t. the layout's rows g and bounds, at the layout's parameter values θ0.

    ``solvers``: a dict in which the IPOPT Functions of this NLP are kept by their options, so that a
    re-solve of the same rows (at other bounds, from another start) does not build IPOPT's Functions again.
    """
    nlp = {"x": layout.w, "f": objective, "g": g}
    if layout.parameter_names:
        nlp["p"] = layout.theta
    solver = None
    if solvers is not None:
        key = tuple(sorted(options.items()))
        if key not in solvers:
            solvers[key] = ca.nlpsol("min_tcot", "ipopt", nlp, options)
        solver = solvers[key]
    return run_ipopt(nlp, options, start, layout.lbw, layout.ubw, layout.lbg, layout.ubg,
                     np.array(layout.theta0) if layout.parameter_names else None, solver)


def unscaled_measures(layout: NlpLayout, raw: dict) -> dict:
    """Constraint violation (max over bounds of g and w) and ‖∇f + Jᵀλ_g + λ_x‖_∞ at the solution.

    Evaluated with the very Functions IPOPT used (``nlp_jac_g``, ``nlp_grad_f``);
    ``max_shooting_residual`` over every gait's shooting residual.
    """
    w, lam_g, lam_x = raw["w"], raw["lam_g"], raw["lam_x"]
    theta = np.array(layout.theta0)
    g, jac = (np.asarray(v) for v in raw["jacobian"](w, theta))
    g = g.ravel()
    lbg, ubg, lbw, ubw = layout.lbg, layout.ubg, layout.lbw, layout.ubw
    violation = max(float(np.max(np.maximum(lbg - g, 0.0), initial=0.0)),
                    float(np.max(np.maximum(g - ubg, 0.0), initial=0.0)),
                    float(np.max(np.maximum(lbw - w, 0.0), initial=0.0)),
                    float(np.max(np.maximum(w - ubw, 0.0), initial=0.0)))
    df = np.asarray(raw["gradient"](w, theta)[1]).ravel()
    stationarity = df + jac.T @ lam_g + lam_x
    residual = np.concatenate([g[b.slice] for b in layout.find(ConstraintKind.SHOOTING)])
    return {"constraint_violation": violation, "stationarity": float(np.max(np.abs(stationarity))),
            "max_shooting_residual": float(np.max(np.abs(residual)))}


def status_of(return_status: str) -> str:
    """Our status for IPOPT's: ``optimal`` (before the orbit checks), ``infeasible`` or ``not_converged``."""
    if return_status in SOLVED_STATUSES:
        return OPTIMAL
    if return_status in INFEASIBLE_STATUSES:
        return "infeasible"
    return "not_converged"
