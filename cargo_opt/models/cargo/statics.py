"""Static equilibrium and natural frequencies of the standing robot.

- :func:`equilibrium`: the robot at rest on its foot, rolling contact, no hip
  torque: the total COM is over the contact point and the hip spring carries
  the upper body (the paper's initial posture and fixed point q*).
- :func:`calibrate_hip_angle_offset`: the one calibrated constant of
  model.md, φ_hip0, from the paper's q4* = θ1* = −0.022 rad at 100 kg.
- :func:`eq17_frequency`: Eq. 17 with the upper body + payload inertia about
  the hip (model.md explains why not Eq. 3 as printed).
- :func:`linearised_frequencies`: the full model linearised about the
  equilibrium in rolling stance (two degrees of freedom θ2, θ1, with
  x_C = x_C* − R·(θ2 − θ2*) and y_C = R).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.parameters import CargoParameters, eq17_frequency  # noqa: F401  (Eq. 17 beside the statics)


@dataclass
class Equilibrium:
    """The standing equilibrium of one payload (SI units, radians)."""

    state: np.ndarray  # x = (x_C, y_C, θ2, θ1, 0, 0, 0, 0), x_C = 0, y_C = R + h
    q_paper: np.ndarray  # (q1, q2, q3, q4) of the paper
    hip_angle: float
    spring_torque: float  # −c·(φ_hip − φ_hip,rest) [N m]
    com: np.ndarray  # total COM (x, y) [m]
    contact: np.ndarray  # contact point (x, y) [m]
    normal_force: float  # λ_N [N], equals m·g·cos γ
    tangential_force: float  # λ_T [N], m·g·sin γ (zero on level ground)

    @property
    def com_offset(self) -> float:
        """Distance COM − contact point along the ground [m] (zero at equilibrium on level ground)."""
        return float(self.com[0] - self.contact[0])

    def as_dict(self) -> dict:
        return {
            "theta2": float(self.state[2]),
            "theta1": float(self.state[3]),
            "q_paper": [float(v) for v in self.q_paper],
            "hip_angle": self.hip_angle,
            "spring_torque": self.spring_torque,
            "com": [float(v) for v in self.com],
            "com_height": float(self.com[1]),
            "com_offset_from_contact": self.com_offset,
            "normal_force": self.normal_force,
        }


@functools.lru_cache(maxsize=16)
def _potential_derivatives(model: CargoModel, include_spring: bool = True) -> ca.Function:
    """Function (θ2, θ1, p) -> (∂V/∂(θ2, θ1), ∂²V/∂(θ2, θ1)²) in rolling contact.

    V is the gravitational (plus, by default, spring) energy. On a slope it
    depends on x_C, so the foot rolls with it: x_C = −R·θ2 (the rolling
    constraint up to a constant, which moves V by a constant), y_C = R + h.
    """
    angles = ca.SX.sym("angles", 2)
    p = ca.SX.sym("p", len(model.parameter_names))
    radius = p[model.parameter_names.index("foot_radius")]
    ground = p[model.parameter_names.index("ground_height")]
    x = ca.vertcat(-radius * angles[0], radius + ground, angles, ca.SX.zeros(4))
    energy = model.energy(0, x, p)
    potential = energy[1] + energy[2] if include_spring else energy[1]
    hessian, gradient = ca.hessian(potential, angles)
    return ca.Function("potential_derivatives", [angles, p], [gradient, hessian])


@functools.lru_cache(maxsize=8)
def equilibrium_entries(model: CargoModel) -> np.ndarray:
    """Indices of the entries of p that :func:`equilibrium`'s state depends on.

    Those the potential's derivatives depend on (payload, spring, foot and
    slope, not the actuation), and the ground height and slope and the foot
    radius, which place the state and the Newton guess. Runs whose entries
    agree there stand in the same equilibrium, to the last bit.
    """
    names = model.parameter_names
    angles, p = ca.SX.sym("angles", 2), ca.SX.sym("p", len(names))
    derivatives = ca.vertcat(*[ca.vec(v) for v in _potential_derivatives(model)(angles, p)])
    placed = {names.index(n) for n in ("ground_height", "ground_slope", "foot_radius")}
    return np.array([k for k in range(len(names)) if k in placed or ca.depends_on(derivatives, p[k])], dtype=int)


def equilibrium(model: CargoModel, p: np.ndarray | None = None, guess=(0.04, -0.02)) -> Equilibrium:
    """Static equilibrium in rolling contact for parameter vector ``p`` (payload etc.).

    Newton's method on ∂V/∂(θ2, θ1) = 0 from ``guess`` [rad], the level
    ground's posture, turned by −γ on a slope γ (the robot stands upright in
    the world, whose vertical the slope's frame sees turned by −γ); the
    result is checked to be a minimum of V (a stable standing posture) only
    by :func:`linearised_frequencies`, which reports imaginary frequencies
    otherwise.
    """
    p = model.parameter_vector() if p is None else np.asarray(p, float)
    derivatives = _potential_derivatives(model)
    angles = np.asarray(guess, float) - p[model.parameter_names.index("ground_slope")]
    for _ in range(50):
        gradient, hessian = (np.asarray(v) for v in derivatives(angles, p))
        try:
            step = np.linalg.solve(hessian, gradient.ravel())
        except np.linalg.LinAlgError:
            raise RuntimeError(f"static equilibrium not found: singular stiffness at angles {angles}") from None
        angles = angles - step
        if np.max(np.abs(step)) < 1e-13:
            break
    else:
        raise RuntimeError(f"static equilibrium not found: Newton did not converge from {guess} (last step {step})")
    radius = p[model.parameter_names.index("foot_radius")]
    ground = p[model.parameter_names.index("ground_height")]
    x = np.array([0.0, radius + ground, *angles, 0, 0, 0, 0])
    hip = model.evaluate(model.hip, x, p)
    pts = model.evaluate(model.points, x, p)
    forces = model.evaluate(model.contact_forces["roll"], x, p)
    names = model.point_names
    return Equilibrium(
        state=x,
        q_paper=model.evaluate(model.paper_q, x, p),
        hip_angle=float(hip[0]),
        spring_torque=float(hip[3]),
        com=pts[:, names.index("total_com")],
        contact=pts[:, names.index("contact")],
        normal_force=float(forces[0]),
        tangential_force=float(forces[1]),
    )


def calibrate_hip_angle_offset(parameters: CargoParameters | None = None, payload_mass: float = 100.0,
                               theta1: float = -0.022) -> float:
    """φ_hip0 [rad] such that the equilibrium at ``payload_mass`` has θ1 = ``theta1``.

    At equilibrium the total COM is over the contact point (∂V_grav/∂θ2 +
    ∂V_grav/∂θ1 = 0, the spring terms cancel), which fixes θ2 for the given
    θ1; the spring then carries the upper body's gravity torque,
    c·(φ_hip − φ_hip,rest) = −∂V_grav/∂θ1, which fixes φ_hip, and
    φ_hip0 = φ_hip − θ1 + θ2.
    """
    import scipy.optimize  # here, not at the top: SciPy is most of the command line's start-up
    parameters = parameters or CargoParameters()
    model = CargoModel(parameters)
    p = model.parameter_vector(payload_mass=payload_mass)
    gravity = _potential_derivatives(model, include_spring=False)

    def gravity_gradient(theta2: float) -> np.ndarray:
        return np.asarray(gravity([theta2, theta1], p)[0]).ravel()

    # the posture near θ2 = 0 (lower body roughly upright), found by the secant method
    theta2 = scipy.optimize.root_scalar(lambda th2: float(np.sum(gravity_gradient(th2))), x0=0.0, x1=0.05,
                                        xtol=1e-15).root
    hip_angle = parameters.spring_rest_angle - gravity_gradient(theta2)[1] / parameters.spring_stiffness
    return hip_angle - theta1 + theta2


@dataclass
class LinearModes:
    """Small oscillations of the standing robot about its equilibrium."""

    frequencies: np.ndarray  # undamped natural frequencies [Hz], ascending (NaN where unstable)
    shapes: np.ndarray  # columns: mode shapes in (θ2, θ1), unit norm
    damping_ratios: np.ndarray  # with the hip damper d, per mode
    hip_mode: int  # index of the mode dominated by hip deflection

    @property
    def hip_frequency(self) -> float:
        """Natural frequency of the hip (upper-body bouncing) mode [Hz]."""
        return float(self.frequencies[self.hip_mode])

    @property
    def rocking_frequency(self) -> float:
        """Natural frequency of the whole-robot rocking mode [Hz]."""
        return float(self.frequencies[1 - self.hip_mode])


def linearised_frequencies(model: CargoModel, eq: Equilibrium, p: np.ndarray | None = None) -> LinearModes:
    """Natural frequencies of the standing model linearised about ``eq``.

    Reduced coordinates r = (θ2, θ1) with rolling contact: ∂q/∂r = G with
    rows (−R, 0), (0, 0), (1, 0), (0, 1); mass Gᵀ M G, stiffness ∂²V/∂r²,
    damping d·(∂φ/∂r)ᵀ(∂φ/∂r).
    """
    import scipy.linalg  # here, not at the top: SciPy is most of the command line's start-up
    p = model.parameter_vector() if p is None else np.asarray(p, float)
    radius = p[model.parameter_names.index("foot_radius")]
    damping = p[model.parameter_names.index("hip_damping")]
    G = np.array([[-radius, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    mass = G.T @ model.evaluate(model.mass_matrix, eq.state, p) @ G
    stiffness = np.asarray(_potential_derivatives(model)(eq.state[2:4], p)[1])
    eigenvalues, shapes = scipy.linalg.eigh(stiffness, mass)
    omega = np.sqrt(np.where(eigenvalues > 0, eigenvalues, np.nan))
    shapes = shapes / np.linalg.norm(shapes, axis=0)
    hip_direction = np.array([-1.0, 1.0])
    hip_mode = int(np.argmax(np.abs(hip_direction @ shapes)))
    modal_damping = np.array([damping * (hip_direction @ shapes[:, k]) ** 2 / (shapes[:, k] @ mass @ shapes[:, k])
                              for k in range(2)])
    ratios = modal_damping / (2 * omega)
    return LinearModes(omega / (2 * math.pi), shapes, ratios, hip_mode)
