"""A ball bouncing on a sinusoidally vibrating table: the reference hybrid system.

It is small enough for closed-form answers and exercises everything the Cargo
model needs from the generic machinery: a time-dependent guard, a
time-dependent reset, and a forced periodic orbit.

State x = (y, v): ball height [m] and vertical velocity [m/s].
Parameters p = (g, e, a, f): gravity [m/s²], coefficient of restitution [-],
table amplitude [m] and frequency [Hz]; the table height is
z(t) = a·sin(2π f t).
Mode ``flight``: ẏ = v, v̇ = −g. Guard ``impact``: y − z(t) falling.
Reset (Newton's impact law relative to the table): v⁺ = ż − e·(v⁻ − ż).

With a = 0 the impact times are those of the classic bouncing ball
(:func:`impact_times`). With a > 0 the period-one orbits (one impact per table
period) and their Floquet multipliers have a closed form
(:func:`period_one_orbits`).
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from cargo_opt.hybrid.system import Guard, HybridSystem, Mode, Outcome, make_function

PARAMETER_NAMES = ("gravity", "restitution", "table_amplitude", "table_frequency")


def bouncing_ball(gravity: float = 9.81, restitution: float = 0.8, table_amplitude: float = 0.0,
                  table_frequency: float = 1.0) -> HybridSystem:
    """Build the ball-on-a-vibrating-table hybrid system with the given defaults."""
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    p = ca.SX.sym("p", 4)
    g, e, a, f = p[0], p[1], p[2], p[3]
    omega = 2 * ca.pi * f
    table_height = a * ca.sin(omega * t)
    table_velocity = a * omega * ca.cos(omega * t)
    flow = make_function("ball_flow", t, x, p, ca.vertcat(x[1], -g), "xdot")
    guard = make_function("ball_gap", t, x, p, x[0] - table_height, "gap")
    reset = make_function(
        "ball_impact", t, x, p,
        ca.vertcat(table_height, table_velocity - e * (x[1] - table_velocity)), "x_plus",
    )
    mode = Mode("flight", flow, (Guard("impact", guard, (Outcome("flight", reset, label="bounce"),), -1),))
    return HybridSystem(
        name="bouncing_ball",
        state_names=("height", "velocity"),
        parameter_names=PARAMETER_NAMES,
        default_parameters=np.array([gravity, restitution, table_amplitude, table_frequency]),
        modes={"flight": mode},
        forcing_frequency="table_frequency",
    )


def impact_times(height: float, velocity: float, gravity: float, restitution: float, count: int) -> np.ndarray:
    """Closed-form times [s] of the first ``count`` impacts on a still table (a = 0)."""
    first = (velocity + math.sqrt(velocity**2 + 2 * gravity * height)) / gravity
    impact_speed = math.sqrt(velocity**2 + 2 * gravity * height)
    flights = [2 * impact_speed * restitution**k / gravity for k in range(1, count)]
    return first + np.concatenate([[0.0], np.cumsum(flights)])


def period_one_orbits(gravity: float, restitution: float, table_amplitude: float,
                      table_frequency: float) -> list[dict]:
    """Period-one orbits (one impact per table period T) and their multipliers.

    On such an orbit the ball leaves the table with absolute velocity gT/2 and
    lands with −gT/2 at the same table phase, so Newton's law gives the table
    velocity at impact, ż* = gT(1−e)/(2(1+e)) = aω·cos φ*, with two phases φ*
    (cos φ* > 0, sin φ* of either sign). The multipliers are the eigenvalues
    of the Jacobian of the exact impact-to-impact map (impact time, velocity
    after impact) -> (next impact time, next velocity after impact), obtained
    in closed form by implicit differentiation of the flight-time equation
    (its determinant is e², the phase-space contraction of the impact law).

    Returns a list of dicts with keys ``phase`` [rad], ``impact_time`` [s] in
    [0, T), ``velocity_after`` [m/s] and ``multipliers`` (complex array).
    """
    g, e, a = gravity, restitution, table_amplitude
    omega = 2 * math.pi * table_frequency
    period = 1.0 / table_frequency
    needed = g * period * (1 - e) / (2 * (1 + e))
    if a * omega < needed:
        return []
    cos_phi = needed / (a * omega)
    orbits = []
    for sin_sign in (+1.0, -1.0):
        sin_phi = sin_sign * math.sqrt(max(0.0, 1 - cos_phi**2))
        phi = math.atan2(sin_phi, cos_phi) % (2 * math.pi)
        t0 = phi / omega
        u = g * period / 2  # absolute ball velocity after impact
        # Exact map (t_k, u_k) -> (t_{k+1}, u_{k+1}) with flight time τ:
        #   F(τ) = z(t_k) + u τ − g τ²/2 − z(t_k + τ) = 0,
        #   u_{k+1} = (1+e) ż(t_{k+1}) − e (u − g τ).
        # Its Jacobian by implicit differentiation at τ = T, z(t_k+T) = z(t_k):
        zd = a * omega * math.cos(omega * t0)
        zdd = -a * omega**2 * math.sin(omega * t0)
        v_rel = u - g * period - zd  # ball-minus-table velocity just before impact (negative)
        dtau_dt = 0.0  # ∂F/∂t_k = ż(t_k) − ż(t_k+τ) vanishes on the orbit
        dtau_du = -period / v_rel
        # t_{k+1} = t_k + τ
        dt1_dt = 1 + dtau_dt
        dt1_du = dtau_du
        # u_{k+1} = (1+e) ż(t_{k+1}) − e (u_k − g τ)
        du1_dt = (1 + e) * zdd * dt1_dt + e * g * dtau_dt
        du1_du = (1 + e) * zdd * dt1_du - e + e * g * dtau_du
        jacobian = np.array([[dt1_dt, dt1_du], [du1_dt, du1_du]])
        orbits.append({
            "phase": phi,
            "impact_time": t0,
            "velocity_after": u,
            "multipliers": np.linalg.eigvals(jacobian),
        })
    return orbits
