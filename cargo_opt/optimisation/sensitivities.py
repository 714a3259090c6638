"""Sensitivities of a solved NLP's optimum in its parameters θ: dJ*/dθ and dw*/dθ (hence dA*/dθ, df*/dθ).

θ are model parameters (by name, e.g. ``spring_stiffness`` [N m/rad],
``foot_radius`` [m]) that enter the NLP as parameters
(``MinTcotOptions.sensitivities``): the node flows integrate their
sensitivities as well, so ∂g/∂θ and ∂f/∂θ are as exact as the constraint
Jacobian.

Optimal value (envelope theorem)
    With L(w, θ, λ) = f(w, θ) + λ_gᵀ g(w, θ) + λ_xᵀ w (CasADi's sign
    convention) and (w*, λ*) the solution,

        dJ*/dθ = ∂L/∂θ = ∂f/∂θ + λ_g*ᵀ ∂g/∂θ,

    valid while the active set does not change (strict complementarity) and
    the bounds of the rows and unknowns do not depend on θ. They are held at
    their values at θ0: the default frequency window f_nat ± 1 Hz follows
    f_nat(θ) only when the NLP is rebuilt; where such a bound is active, the
    result says so (``notes``).

Optimal point (the KKT system's parametric sensitivity)
    With A the active set (the equality rows, the inequality rows and
    bounds of w with non-zero multipliers), J_A = ∂g_A/∂w (unit rows for
    bounds) and Z an orthonormal basis of its null space, the sensitivity
    dw*/dθ_k = d_k + Z u_k solves

        J_A d_k = −∂g_A/∂θ_k,     (Zᵀ H Z) u_k = −Zᵀ (H d_k + ∂²L/∂w∂θ_k),

    H = ∂²L/∂w² at λ*. The products H v and H d_k + ∂²L/∂w∂θ_k are
    directional derivatives of the exact gradient ∇_w L along (v, 0) and
    (d_k, e_k), taken by central differences (the node flows have exact
    first derivatives only): two Jacobian evaluations per direction, the
    null space being as small as the free actuation minus the active
    design rows. This is the solution of the full KKT sensitivity system
    [H J_Aᵀ; J_A 0] (dw, dλ) = −(∂²L/∂w∂θ, ∂g_A/∂θ) restricted to the
    tangent space, so it needs neither second-order sensitivities nor a
    re-solve.

The result also states the active set (by block label) on which the
derivatives hold.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from cargo_opt.optimisation.nlp_layout import VariableKind

#: A multiplier is active above this fraction of the largest one (as ``NlpLayout.active``).
ACTIVE_TOLERANCE = 1e-6
#: Relative step of the central differences of ∇_w L along a direction (the gradients carry the node
#: integrators' noise, so a smaller step trades truncation for noise).
DIRECTION_STEP = 1e-4


def optimum_sensitivities(problem, raw: dict) -> dict:
    """dJ*/dθ, dw*/dθ of ``problem`` (a :class:`~cargo_opt.optimisation.min_tcot.MinTcotProblem`-like object).

    ``problem`` has ``layout`` (with the θ parameters), ``objective``, ``g``
    and ``gait`` (its actuation block is reported); ``raw`` is the IPOPT
    solution (``w``, ``lam_g``, ``lam_x``). Returns ``tcot`` {θ name: dJ*/dθ},
    ``actuation`` {free name: {θ name: d a*/dθ}}, ``active_set`` (labels),
    ``null_space`` (its dimension), ``notes``.
    """
    layout = problem.layout
    names = list(layout.parameter_names)
    w, lam_g, lam_x = (np.asarray(raw[k], float) for k in ("w", "lam_g", "lam_x"))
    theta = np.array(layout.theta0)
    derivatives = ca.Function("sensitivity_derivatives", [layout.w, layout.theta],
                              [ca.jacobian(problem.g, layout.w), ca.jacobian(problem.g, layout.theta),
                               ca.gradient(problem.objective, layout.w), ca.gradient(problem.objective, layout.theta)])

    def evaluate(w_at, theta_at):
        jw, jt, fw, ft = (np.asarray(v) for v in derivatives(w_at, theta_at))
        return jw, jt, fw.ravel(), ft.ravel()

    jw, jt, fw, ft = evaluate(w, theta)
    dtcot = ft + jt.T @ lam_g

    def lagrangian_gradient(w_at, theta_at):
        jw_at, _, fw_at, _ = evaluate(w_at, theta_at)
        return fw_at + jw_at.T @ lam_g + lam_x

    scale_w, scale_t = np.maximum(np.abs(w), 1.0), np.maximum(np.abs(theta), 1.0)

    def directional(v, e):
        """(∇_w L(w + εv, θ + εe) − ∇_w L(w − εv, θ − εe)) / 2ε, ε relative to the direction's largest entry."""
        size = max(float(np.max(np.abs(v) / scale_w, initial=0.0)), float(np.max(np.abs(e) / scale_t, initial=0.0)))
        eps = DIRECTION_STEP / size
        return (lagrangian_gradient(w + eps * v, theta + eps * e)
                - lagrangian_gradient(w - eps * v, theta - eps * e)) / (2 * eps)

    rows, labels, notes = [], [], []
    threshold = max(1.0, float(np.max(np.abs(lam_g), initial=0.0))) * ACTIVE_TOLERANCE
    for block in layout.constraints:
        for k in range(block.size):
            i = block.start + k
            if block.lower[k] == block.upper[k] or abs(lam_g[i]) > threshold:
                rows.append(("g", i))
                if block.inequality:
                    labels.append(block.label + (f" [{k}]" if block.size > 1 else ""))
    for block in layout.variables:
        for k in range(block.size):
            i = block.start + k
            if abs(lam_x[i]) > threshold:
                rows.append(("w", i))
                labels.append(f"bound on {block.entries[k]}" if block.entries else f"bound on {block.label} [{k}]")
                if block.kind is VariableKind.ACTUATION:
                    notes.append(f"the bound on {block.entries[k]} is active and held at its value at θ0")
    j_active = np.array([jw[i] if kind == "g" else np.eye(w.size)[i] for kind, i in rows])
    t_active = np.array([jt[i] if kind == "g" else np.zeros(len(names)) for kind, i in rows])
    _, singular, vt = np.linalg.svd(j_active)
    rank = int(np.sum(singular > singular[0] * 1e-10))
    if rank < len(rows):
        notes.append(f"the active constraints' Jacobian has rank {rank} < {len(rows)} (LICQ fails): "
                     "the point sensitivities are a least-squares answer")
    basis = vt[rank:].T
    hz = np.column_stack([directional(basis[:, i], np.zeros(len(names))) for i in range(basis.shape[1])]) \
        if basis.shape[1] else np.zeros((w.size, 0))
    reduced = basis.T @ hz
    dw = np.zeros((w.size, len(names)))
    for k in range(len(names)):
        particular = np.linalg.lstsq(j_active, -t_active[:, k], rcond=None)[0]
        e = np.zeros(len(names))
        e[k] = 1.0
        rhs = basis.T @ directional(particular, e)
        dw[:, k] = particular + (basis @ np.linalg.solve(reduced, -rhs) if basis.shape[1] else 0.0)
    actuation = problem.layout.one(VariableKind.ACTUATION, gait=problem.gait.gait)
    return {"tcot": dict(zip(names, map(float, dtcot))),
            "actuation": {entry: dict(zip(names, map(float, dw[actuation.start + i])))
                          for i, entry in enumerate(actuation.entries)},
            "tcot_by_chain_rule": dict(zip(names, map(float, ft + fw @ dw))),
            "active_set": labels, "null_space": int(basis.shape[1]), "notes": notes}
