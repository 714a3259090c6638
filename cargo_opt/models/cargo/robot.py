"""Cargo as a :class:`~cargo_opt.robots.interface.RobotModel`: what the layers above the engine ask of it.

:class:`~cargo_opt.models.cargo.model.CargoModel` derives from
:class:`CargoRobot`, which states Cargo's side of the interface: its
parameters with units and which are symbolic, its states with units, the
Table II limits as named limits, the hip torque as its actuation, the
supply energy over m·g·Δx as its cost of transport, its flight phase for
the hop height, the static equilibrium as its rest state, and the paper's
protocol run (a run from standstill that settles into a gait) as the start
of an orbit solve.
"""

from __future__ import annotations

import functools
import math
from typing import Any
from collections.abc import Mapping

import casadi as ca
import numpy as np

from cargo_opt.hybrid.shooting import ShootingOptions, ShootingResult
from cargo_opt.robots.interface import (Actuation, CostOfTransport, Flight, GaitStart, LimitKind, NamedLimit,
                                        ParameterSpec, Quantity, RestState)

#: Units of Cargo's state (x_C, y_C, θ2, θ1 and their rates).
STATE_UNITS = ("m", "m", "rad", "rad", "m/s", "m/s", "rad/s", "rad/s")
#: Cargo's named limits (Table II), in the order :attr:`CargoRobot.limits` declares them.
LIMIT_NAMES = ("motor_speed", "hip_deflection", "mean_current")
#: The per-period numbers of a Cargo gait (:func:`~cargo_opt.models.cargo.paper.orbit_metrics.orbit_metrics`).
METRICS = (Quantity("tcot", "", "total cost of transport, supplied energy / (m g distance) (Eq. 16)"),
           Quantity("cot_mech", "", "mechanical cost of transport, hip work / (m g distance)"),
           Quantity("speed", "m/s", "mean forward speed"), Quantity("period", "s", "the gait's period"),
           Quantity("step_length", "m", "distance per period"),
           Quantity("supply_energy", "J", "energy supplied per period"),
           Quantity("hip_work", "J", "hip work per period"),
           Quantity("mean_abs_current", "A", "period mean of the motor current's magnitude"),
           Quantity("hop_height", "m", "largest foot clearance in flight"),
           Quantity("duty_factor", "", "stance share of the period"),
           Quantity("max_motor_speed", "rad/s", "largest motor speed"),
           Quantity("max_hip_deflection", "rad", "largest hip deflection from the spring's rest angle"),
           Quantity("peak_spring_torque", "N m", "largest hip spring torque"))


#: The co-design's default bounds: the stiffness as factors of the model's, the foot radius in m.
STIFFNESS_FACTORS = (0.5, 2.0)
FOOT_RADIUS_BOUNDS = (0.25, 0.7)


def design_bounds(parameters) -> dict[str, tuple[float, float]]:
    """The co-design's default bounds of Cargo's parameters: 0.5-2x their spring stiffness [N m/rad], a foot
    radius of 0.25-0.7 m."""
    c = parameters.spring_stiffness
    return {"spring_stiffness": (STIFFNESS_FACTORS[0] * c, STIFFNESS_FACTORS[1] * c), "foot_radius": FOOT_RADIUS_BOUNDS}


class CargoRobot:
    """Cargo's side of the robot-model interface (mixed into :class:`~cargo_opt.models.cargo.model.CargoModel`)."""

    name = "cargo"
    metrics = METRICS
    #: The bifurcation diagram's panels (metric, label).
    branch_panels = (("speed", "speed [m/s]"), ("tcot", "TCOT"))

    @property
    def states(self) -> tuple[Quantity, ...]:
        return tuple(Quantity(n, u) for n, u in zip(self.system.state_names, STATE_UNITS))

    @functools.cached_property
    def limits(self) -> tuple[NamedLimit, ...]:
        """Table II: the motor speed and the hip deflection along the gait, the cycle-mean |current|."""
        par = self.parameters
        t, x, p = self.system.symbols()
        hip = self.hip(t, x, p)
        speed = ca.Function("motor_speed", [t, x, p], [hip[1] * par.gear_ratio], ["t", "x", "p"], ["value"])
        angle = ca.Function("hip_angle", [t, x, p], [hip[0]], ["t", "x", "p"], ["value"])
        speed_name, deflection_name, current_name = LIMIT_NAMES
        return (NamedLimit(speed_name, "motor speed", "rad/s", par.max_motor_speed, "max_motor_speed",
                           LimitKind.PATH, speed),
                NamedLimit(deflection_name, "hip deflection", "rad", par.max_hip_deflection, "max_hip_deflection",
                           LimitKind.PATH, angle, reference=par.spring_rest_angle),
                NamedLimit(current_name, "cycle-mean current", "A", par.max_continuous_current,
                           "mean_abs_current", LimitKind.MEAN, quadrature="current_charge"))

    @property
    def actuator(self) -> Actuation:
        """The hip torque's parameters (the torque profile's), ``frequency`` its fundamental frequency."""
        return Actuation(tuple(self.actuation.parameter_names), "frequency")

    @property
    def cost_of_transport(self) -> CostOfTransport:
        return CostOfTransport("supply_energy", self.weight)

    @functools.cached_property
    def flight(self) -> Flight:
        t, x, p = self.system.symbols()
        gap = ca.Function("clearance", [t, x, p], [self.contact_kinematics(t, x, p)[0]], ["t", "x", "p"],
                          ["value"])
        return Flight("flight", gap, "dy_C")

    def weight(self, p):
        """The robot's weight (m_pl + m1 + m2)·g [N] at parameters p (numeric or symbolic)."""
        par = self.parameters
        return (p[self.parameter_names.index("payload_mass")] + par.upper_body_mass + par.lower_body_mass) \
            * par.gravity

    def parameter_specs(self) -> tuple[ParameterSpec, ...]:
        """Every Cargo parameter (Table I/II and the reconstruction), the torque profile's and the ground's (slope,
        height; level by default), with units."""
        from cargo_opt.models.cargo.model import DESIGN_PARAMETERS, GROUND_SPECS

        defaults = self.actuation.defaults()
        return self.parameters.specs(DESIGN_PARAMETERS) + tuple(
            ParameterSpec(name, defaults[name], "Hz" if name == "frequency" else "N m",
                          "hip torque " + ("frequency f" if name == "frequency" else f"coefficient {name}"),
                          "actuation", 0.0 if name == "frequency" else None, None, True, defaults[name])
            for name in self.actuation.parameter_names) + GROUND_SPECS

    def spec(self) -> dict[str, Any]:
        """{name: cargo, parameters: every Cargo parameter and the torque's values, options: the torque profile}."""
        return {"name": self.name, "parameters": {**self.parameters.as_dict(), **self.actuation_values},
                "options": {"actuation": self.actuation_options()}}

    def parameter_values(self) -> dict[str, Any]:
        return {**self.parameters.as_dict(), **self.actuation.defaults()}

    def with_parameters(self, **values: Any):
        """Cargo with other parameter values (the model cache shares the Functions where only design ones change)."""
        from cargo_opt.models.cargo.cache import cargo_model

        torque = {name: values.pop(name) for name in list(values) if name in self.actuation.parameter_names}
        model = cargo_model({**self.parameters.as_dict(), **values}, self.actuation_options())
        merged = {**self.actuation_values, **torque}
        return model.with_actuation_values(**merged) if merged else model

    def actuation_options(self) -> dict[str, Any]:
        """The torque profile as plain data ({"profile": name, ...})."""
        return self.actuation.options()

    def natural_frequency(self, p: np.ndarray) -> float:
        """Eq. 17 at p's stiffness and payload [Hz]: √(c/J)/(2π), J the hip inertia of the upper body and payload."""
        par = self.parameters
        names = self.parameter_names
        inertia = par.upper_body_inertia_hip + p[names.index("payload_mass")] * float(np.sum(np.square(
            par.payload_point)))
        return math.sqrt(p[names.index("spring_stiffness")] / inertia) / (2 * math.pi)

    def period_guess(self, p: np.ndarray) -> float:
        """The forcing period 1/f [s]."""
        return 1.0 / float(p[self.parameter_names.index("frequency")])

    def rest_state(self, p: np.ndarray) -> RestState:
        from cargo_opt.models.cargo.statics import equilibrium

        return RestState(equilibrium(self, p).state, "roll")

    def gait_start(self, p: np.ndarray, settings: Mapping[str, Any] | None = None) -> GaitStart:
        """One torque period of the paper's protocol run at p, when it settles into running (``settings``: the
        protocol's, a :class:`~cargo_opt.models.cargo.paper.protocol.Protocol` or its keys)."""
        from cargo_opt.models.cargo.paper.protocol import settled_start

        return settled_start(self, p, settings)

    def orbit_metrics(self, orbit: ShootingResult) -> dict[str, float]:
        from cargo_opt.models.cargo.paper.orbit_metrics import orbit_metrics

        return orbit_metrics(self, orbit)

    def shooting_options(self) -> ShootingOptions:
        return ShootingOptions()

    # -- runs from standstill: the paper's protocol

    def run_settings(self, **values: Any):
        """The paper's protocol with ``values`` of its settings."""
        from cargo_opt.models.cargo.paper.protocol import Protocol

        return Protocol(**values)

    def run_from_rest(self, p: np.ndarray, settings=None, keep_simulation: bool = False):
        """The paper's protocol run at p (:func:`~cargo_opt.models.cargo.paper.protocol.run_at`)."""
        from cargo_opt.models.cargo.paper.protocol import run_at

        return run_at(self, p, settings, keep_simulation=keep_simulation)

    def runs_from_rest(self, ps, settings=None, keep_simulation: bool = False) -> list:
        """The paper's protocol run at every p of ``ps`` in one batch
        (:func:`~cargo_opt.models.cargo.paper.protocol.run_batch`)."""
        from cargo_opt.models.cargo.paper.protocol import run_batch

        return run_batch(self, ps, settings, keep_simulation=keep_simulation)

    def settled_guess(self, run, settings, periods: int = 1):
        from cargo_opt.models.cargo.paper.protocol import gait_guess

        return gait_guess(run, run.frequency, settings, periods)

    def actuated(self, p: np.ndarray, amplitude: float, frequency: float) -> np.ndarray:
        """p with the sine's amplitude (a Fourier torque's sin_1) and the frequency set."""
        p = np.array(p, float)
        names = self.parameter_names
        p[names.index("amplitude" if "amplitude" in names else "sin_1")] = amplitude
        p[names.index("frequency")] = frequency
        return p

    def design_bounds(self) -> dict[str, tuple[float, float]]:
        """The co-design's default design and its bounds (:func:`design_bounds`)."""
        return design_bounds(self.parameters)

    def derived_series(self, t: np.ndarray, x: np.ndarray, p: np.ndarray) -> dict:
        """COM, foot clearance, hip and drivetrain series on samples (name -> (unit, values))."""
        from cargo_opt.models.cargo.paper.orbit_figure import derived_series

        return derived_series(self, t, x, p)

    def orbit_figure(self, series, stem, formats, title: str):
        """Cargo's figure of one period of an orbit (the hip-deflection limit drawn)."""
        from cargo_opt.models.cargo.paper.orbit_figure import plot_orbit

        return plot_orbit(self, series, stem, formats, title)
