"""Moreau's midpoint rule with one frictional contact point, its LCP solved by enumerating the 8 cases.

The system is described by a :class:`ContactSystem`: a mechanical state
x = (q, u) with u = q̇, the mass matrix M(q), the generalised forces
h(t, q, u) (everything but the contact force), and one contact point whose
gap g_N(q) [m] and normal and tangential velocities (v_N, v_T) = W(q)·u
[m/s] are declared as Functions; W = ∂(v_N, v_T)/∂u is derived from them.

**One step** from (t_A, q_A, u_A) of length Δt [s] (Moreau's midpoint rule;
restitution ε_N = ε_T = 0):

    t_M = t_A + Δt/2,  q_M = q_A + Δt/2·u_A,
    M(q_M)·(u_E − u_A) = Δt·h(t_M, q_M, u_A) + W(q_M)ᵀ·Λ,
    q_E = q_M + Δt/2·u_E,

with the contact impulse Λ = (Λ_N, Λ_T) [N s] zero unless the contact is
*active*, g_N(q_M) ≤ 0. Then Λ solves the velocity-level linear
complementarity problem of the contact with Coulomb friction (μ): with
ξ = W·u_E = G·Λ + c (G = W M⁻¹ Wᵀ, c = W·u_free, u_free = u_A + Δt·M⁻¹h)
and the tangential velocity split ξ_T = ξ⁺ − ξ⁻,

    0 ≤ ξ_N ⊥ Λ_N ≥ 0,   0 ≤ ξ⁺ ⊥ μΛ_N + Λ_T ≥ 0,   0 ≤ ξ⁻ ⊥ μΛ_N − Λ_T ≥ 0:

three complementarity pairs, so 2³ = 8 cases (which member of each pair is
zero), each a linear system in closed form. They are tried in a fixed order
(:data:`CASES`) and the first one whose remaining members are all ≥ −tol is
taken; when none is (a singular or Painlevé-type Delassus matrix), the step
reports "no solution" and the driver bisects it.

The case fixes the step's contact mode: ``stick`` (ξ = 0: rolling),
``slip_positive`` / ``slip_negative`` (Λ_T = ∓μΛ_N, the contact sliding
with ξ_T > 0 / < 0), or ``open`` (Λ = 0: every case with Λ_N = 0, which
forces Λ_T = 0, and the case with both friction bounds active). A step with
an inactive contact is open too. The paper's "flight in at least one
simulation time step" is an open step.

**Why here, not in cargo_opt.hybrid.** The scheme is not an integrator of a
:class:`~cargo_opt.hybrid.HybridSystem`'s mode flows: it needs the mass
matrix, the generalised forces and the contact Jacobian separately, which a
hybrid system's modes do not expose. So it takes its own declared contact
description, which a model builds (Cargo: ``CargoModel.contact``), and uses
the model's hybrid system only to name modes and events the way the
event-driven simulator does, so that the protocol's metrics read both
results alike.

The energy integrals (the hybrid system's quadratures) are taken by the
midpoint rule on each step: Δt times the open mode's rates at
(t_M, q_M, (u_A + u_E)/2); the declared friction-loss quadrature gets the
work of the tangential impulse in sliding steps instead,
−Λ_T·(v_T,A + v_T,E)/2 [J] (impact losses are not a quadrature, as in the
event-driven simulator).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca

from cargo_opt.hybrid.system import HybridSystem

#: Contact modes of a step, in the order of their codes.
CONTACT_MODES = ("open", "stick", "slip_positive", "slip_negative")
#: The 8 LCP cases in the order they are tried: for the pairs (N, +, −), 1 = the velocity member is zero
#: (ξ = 0, the force member free), 0 = the force member is zero.
CASES = ((1, 1, 1), (1, 0, 1), (1, 1, 0), (1, 0, 0), (0, 1, 1), (0, 0, 1), (0, 1, 0), (0, 0, 0))
#: The contact mode of each case (index into CONTACT_MODES).
CASE_MODES = (1, 2, 3, 0, 0, 0, 0, 0)
#: Step codes beside the case indices 0..7.
INACTIVE, NO_SOLUTION = 8, -1
#: Complementarity members down to −TOL [N s, m/s] are accepted (the event-driven outcomes' tolerance).
TOL = 1e-10


@dataclass(frozen=True)
class ContactSystem:
    """A mechanical system with one frictional unilateral contact point, for the time-stepping scheme.

    Every Function takes (t, x, p) with x = (q, u), u = q̇. ``mass_matrix``
    → M (n×n); ``forces`` → h, the generalised forces except the contact's
    (gyroscopic, gravity, springs, dampers, actuation); ``contact`` → (g_N,
    v_N, v_T), the gap [m] and the contact point's normal and tangential
    velocities [m/s], linear in u; ``friction`` → μ. ``system`` is the
    model's hybrid system, whose state, quadratures and mode names the
    results use: ``modes`` maps CONTACT_MODES to its mode names, and its
    ``modes[open]`` quadrature rates are the integrands (see the module
    docstring for ``friction_loss``, the name of the quadrature that takes
    the sliding work instead).
    """

    system: HybridSystem
    mass_matrix: ca.Function
    forces: ca.Function
    contact: ca.Function
    friction: ca.Function
    modes: dict[str, str]
    friction_loss: str | None = None
    #: Simulators built for this system, by their options (:func:`~cargo_opt.time_stepping.simulator_for`).
    simulators: dict = field(default_factory=dict, repr=False, compare=False)

    def mode_names(self) -> tuple[str, ...]:
        """The system's mode name of each contact mode code."""
        return tuple(self.modes[m] for m in CONTACT_MODES)


@dataclass
class _Case:
    """One LCP case: the impulse it gives and its admissibility entries (all ≥ −TOL when it holds)."""

    impulse: ca.SX  # (Λ_N, Λ_T)
    admissible: ca.SX


def _cases(G: ca.SX, c: ca.SX, mu: ca.SX) -> list[_Case]:
    """The 8 cases of :data:`CASES`, each in closed form (module docstring)."""
    g_nn, g_nt, g_tt = G[0, 0], G[0, 1], G[1, 1]
    c_n, c_t = c[0], c[1]
    zero = ca.SX(0)
    out = []
    for normal, plus, minus in CASES:
        if normal and plus and minus:  # stick: G Λ = −c
            impulse = -ca.solve(G, c)
            lam_n, lam_t = impulse[0], impulse[1]
            checks = [lam_n, mu * lam_n + lam_t, mu * lam_n - lam_t]
        elif normal and plus != minus:  # slip: Λ_T = −s μ Λ_N, ξ_N = 0, s ξ_T ≥ 0
            s = 1 if minus else -1
            denominator = g_nn - s * mu * g_nt
            lam_n = -c_n / denominator
            lam_t = -s * mu * lam_n
            xi_t = g_nt * lam_n + g_tt * lam_t + c_t
            impulse = ca.vertcat(lam_n, lam_t)
            checks = [denominator, lam_n, s * xi_t, 2 * mu * lam_n]
        elif normal:  # both friction bounds active: Λ = 0, so ξ_N = c_N must vanish
            impulse = ca.vertcat(zero, zero)
            checks = [c_n, -c_n]
        elif plus and minus:  # Λ_N = 0 with ξ_T = 0: Λ_T = −c_T/G_TT must vanish
            lam_t = -c_t / g_tt
            impulse = ca.vertcat(zero, lam_t)
            checks = [lam_t, -lam_t, g_nt * lam_t + c_n]
        else:  # Λ = 0, ξ = c: the open contact (one sign of ξ_T, or either)
            impulse = ca.vertcat(zero, zero)
            sign = [c_t] if plus == 0 and minus == 1 else [-c_t] if plus == 1 else []
            checks = [c_n] + sign
        out.append(_Case(impulse, ca.vertcat(*checks)))
    return out


def _select(cases: list[_Case]) -> tuple[ca.SX, ca.SX]:
    """(case index, impulse) of the first admissible case; (NO_SOLUTION, 0) when none is."""
    index, impulse = ca.SX(NO_SOLUTION), ca.SX.zeros(2)
    for k in reversed(range(len(cases))):
        ok = ca.mmin(cases[k].admissible) >= -TOL
        index = ca.if_else(ok, k, index)
        impulse = ca.if_else(ok, cases[k].impulse, impulse)
    return index, impulse


def step_function(contact: ContactSystem) -> ca.Function:
    """The step map (t, x, p, Δt) → [x_E; code; Λ_N; Λ_T; quadrature increments].

    ``code`` is the LCP case index 0..7 (:data:`CASES`), INACTIVE (g_N(q_M)
    > 0, Λ = 0) or NO_SOLUTION (x_E is then meaningless).
    """
    system = contact.system
    t, x, p = system.symbols()
    dt = ca.SX.sym("dt")
    n = system.nx // 2
    q, u = x[:n], x[n:]
    t_mid, q_mid = t + dt / 2, q + dt / 2 * u
    x_mid = ca.vertcat(q_mid, u)
    mass = contact.mass_matrix(t_mid, x_mid, p)
    kinematics = contact.contact(t_mid, x_mid, p)
    W = ca.jacobian(kinematics[1:3], u)
    solved = ca.solve(mass, ca.horzcat(contact.forces(t_mid, x_mid, p), W.T))
    u_free = u + dt * solved[:, 0]
    along = solved[:, 1:3]  # M⁻¹ Wᵀ
    G = ca.mtimes(W, along)
    c = ca.mtimes(W, u_free)
    mu = contact.friction(t_mid, x_mid, p)
    index, impulse = _select(_cases(G, c, mu))
    active = kinematics[0] <= 0
    code = ca.if_else(active, index, INACTIVE)
    impulse = ca.if_else(active, impulse, ca.SX.zeros(2))
    u_end = u_free + ca.mtimes(along, impulse)
    q_end = q_mid + dt / 2 * u_end
    names = system.quadrature_names
    rates = system.modes[contact.modes["open"]].quadratures
    increments = dt * rates(t_mid, ca.vertcat(q_mid, (u + u_end) / 2), p) if rates is not None else ca.SX.zeros(
        len(names))
    if contact.friction_loss is not None:
        sliding = ca.logic_and(active, ca.logic_or(index == 1, index == 2))
        tangential = ca.mtimes(W[1, :], u + u_end) / 2
        k = names.index(contact.friction_loss)
        increments[k] = ca.if_else(sliding, -impulse[1] * tangential, 0)
    out = ca.vertcat(q_end, u_end, code, impulse, increments)
    return ca.Function("ts_step", [t, x, p, dt], [ca.densify(out)], ["t", "x", "p", "dt"], ["step"], {"cse": True})


def contact_mode(code: int) -> int:
    """The contact mode (index into CONTACT_MODES) of a step code; −1 for NO_SOLUTION."""
    if code == NO_SOLUTION:
        return -1
    return 0 if code == INACTIVE else CASE_MODES[code]
