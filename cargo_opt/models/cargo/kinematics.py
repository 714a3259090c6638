"""Planar kinematics of Cargo (model.md, "Frames and coordinates").

Generalised coordinates q = (x_C, y_C, θ2, θ1): the foot-circle centre C in
the world [m], the lower-body angle θ2 and the upper-body angle θ1 [rad],
both absolute and counter-clockwise positive. With C as the base point the
contact quantities are linear in the state (gap g_N = y_C − R_foot, contact
velocity v_T = ẋ_C + R_foot·θ̇2), so every Runge–Kutta or BDF integrator keeps
the stance constraints exactly up to round-off.

Lower-body points are given in e2 relative to the foot reference point F
(the point of the circle that touches the ground at θ2 = 0); C sits at
(0, R_foot) in e2. Changing the foot radius keeps the leg (F, H, COM2) and
moves the circle centre, so leg length is unchanged by a radius study.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca


def rotation(angle: ca.SX) -> ca.SX:
    """2×2 rotation matrix by ``angle`` [rad], counter-clockwise."""
    c, s = ca.cos(angle), ca.sin(angle)
    return ca.vertcat(ca.horzcat(c, -s), ca.horzcat(s, c))


def vec(x, y) -> ca.SX:
    """Column 2-vector."""
    return ca.vertcat(x, y)


@dataclass
class Points:
    """World positions [m] of every named point, as 2×1 CasADi expressions."""

    foot_centre: ca.SX
    foot_reference: ca.SX
    contact: ca.SX
    lower_body_com: ca.SX
    hip: ca.SX
    upper_body_com: ca.SX
    payload: ca.SX
    total_com: ca.SX
    upper_with_payload_com: ca.SX

    NAMES = ("foot_centre", "foot_reference", "contact", "lower_body_com", "hip", "upper_body_com",
             "payload", "total_com", "upper_with_payload_com")


def points(q: ca.SX, par) -> Points:
    """Positions of all points for coordinates ``q`` and (symbolic) parameters ``par``.

    ``par`` is anything with the attributes of :class:`CargoParameters`
    (numbers or CasADi symbols).
    """
    centre = q[0:2]
    rot2 = rotation(q[2])
    rot1 = rotation(q[3])
    radius = par.foot_radius

    def lower(x, y):  # a point given in e2 relative to F
        return centre + ca.mtimes(rot2, vec(x, y - radius))

    hx, hy = par.hip_point
    hip = lower(hx, hy)
    com2 = lower(*par.lower_body_com)
    com1 = hip + ca.mtimes(rot1, vec(*par.upper_body_com))
    payload = hip + ca.mtimes(rot1, vec(*par.payload_point))
    m1, m2, mpl = par.upper_body_mass, par.lower_body_mass, par.payload_mass
    upper = (m1 * com1 + mpl * payload) / (m1 + mpl)
    total = (m1 * com1 + m2 * com2 + mpl * payload) / (m1 + m2 + mpl)
    return Points(
        foot_centre=centre,
        foot_reference=lower(0.0, 0.0),
        contact=vec(q[0], q[1] - radius),
        lower_body_com=com2,
        hip=hip,
        upper_body_com=com1,
        payload=payload,
        total_com=total,
        upper_with_payload_com=upper,
    )


def hip_angle(q: ca.SX, par) -> ca.SX:
    """φ_hip = φ_hip0 + θ1 − θ2 [rad]."""
    return par.hip_angle_offset + q[3] - q[2]


#: ∂φ_hip/∂q: the hip torque enters the generalised forces along this row.
HIP_ANGLE_GRADIENT = (0.0, 0.0, -1.0, 1.0)


def paper_coordinates(q: ca.SX, par) -> ca.SX:
    """The paper's q1..q4: lower-body COM (x, y) [m], q3 = φ_hip0 − θ2, q4 = θ1 [rad]."""
    com2 = points(q, par).lower_body_com
    return ca.vertcat(com2[0], com2[1], par.hip_angle_offset - q[2], q[3])
