"""The robot-model interface: what every layer above the engine asks of a robot, and nothing more.

The engine (:mod:`cargo_opt.hybrid`) simulates, shoots and continues any
:class:`~cargo_opt.hybrid.system.HybridSystem`. The layers above it
(gaits as orbits, their stability and continuation, the minimum-cost
optimiser, design studies, problem files, reports, the command line) need
a little more of a robot: its parameters with units and bounds, its state
names and units, the limits its gaits must keep, a guess of a periodic gait
to start an orbit solve from, the period or frequency that bounds and
starts searches, its rest state, and the numbers of a gait a researcher
reads (speed, cost of transport, ...). A :class:`RobotModel` supplies
exactly that; a robot is a plug-in (:mod:`cargo_opt.robots.registry`:
built in, a Python file, or an entry point in the group
``cargo_opt.models``), not a dependency of the layers that use it.

Optional capabilities (None when a robot lacks them):

* ``actuator``: the parameters of its actuator an optimiser may vary
  (an unactuated robot, such as a passive walker, has none);
* ``cost_of_transport``: how the energy spent over a distance is measured
  (the quadrature of the supplied energy, the weight), for minimum-cost
  gaits;
* ``flight``: the flight mode, its clearance function and the state whose
  zero marks the apex, for hop-height constraints;
* runs from standstill under a fixed actuation (:meth:`RobotModel.run_from_rest`,
  Cargo's: the paper's protocol), for the optimiser's start scan and its
  proof of an optimum by simulation.

The limits are *named* (:class:`NamedLimit`): one declaration serves the
optimiser's constraints, the run classification, the report's margin
tables and the robustness record.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable
from collections.abc import Callable, Mapping

if TYPE_CHECKING:  # annotations only: the interface loads without CasADi (the command line's start-up)
    import casadi as ca
    import numpy as np

    from cargo_opt.hybrid.shooting import OrbitGuess, ShootingOptions, ShootingResult
    from cargo_opt.hybrid.system import HybridSystem


@dataclass(frozen=True)
class Quantity:
    """A named quantity with its unit (a state, a metric)."""

    name: str
    unit: str
    description: str = ""


@dataclass(frozen=True)
class ParameterSpec:
    """One robot parameter: its value, unit, meaning, source, accepted range, whether it is symbolic, its default.

    ``design``: the parameter enters the robot's Functions through the
    parameter vector p, so a design study, a continuation or the optimiser
    may vary it without rebuilding the model. ``reference`` is the value of
    the robot's own reference design (Cargo: Table I), where a search with
    no better start begins.
    """

    name: str
    default: Any
    unit: str
    description: str
    source: str = ""
    low: float | None = None
    high: float | None = None
    design: bool = False
    reference: Any = None


class LimitKind(str, enum.Enum):
    """How a named limit is measured on a gait."""

    PATH = "path"  # |value(t, x, p) − reference| ≤ bound at every instant of the gait
    MEAN = "mean"  # the period mean of a quadrature's rate ≤ bound (e.g. the cycle-mean |current|)


@dataclass(frozen=True)
class NamedLimit:
    """A limit every gait of the robot must keep, declared once.

    ``name`` keys it everywhere (the NLP's constraint block, the run's
    classification, the margins: (bound − value)/bound); ``label`` is what
    a reader sees; ``metric`` the gait and run metric that reports its
    value [``unit``]. ``PATH`` limits give ``value`` (a Function of
    (t, x, p)) and its ``reference`` (|value − reference| ≤ bound);
    ``MEAN`` limits name the ``quadrature`` whose period mean is bounded.
    """

    name: str
    label: str
    unit: str
    bound: float
    metric: str
    kind: LimitKind
    value: ca.Function | None = field(default=None, repr=False, compare=False)
    reference: float = 0.0
    quadrature: str | None = None

    def margin(self, value: float) -> float:
        """The limit's margin at a measured ``value``: (bound − value)/bound (negative when broken)."""
        return 1.0 - value / self.bound


@dataclass(frozen=True)
class Actuation:
    """The actuator's parameters an optimiser may vary, and which of them sets the forcing frequency."""

    parameters: tuple[str, ...]
    frequency: str | None = None


@dataclass(frozen=True)
class CostOfTransport:
    """Energy per weight and distance: the quadrature of the supplied energy [J] and the weight m·g [N] at p."""

    energy: str
    weight: Callable[[Any], Any] = field(repr=False, compare=False)


@dataclass(frozen=True)
class Flight:
    """A hopping robot's flight: its mode, the clearance Function of (t, x, p) [m], the apex state (ẏ = 0)."""

    mode: str
    clearance: ca.Function = field(repr=False, compare=False)
    apex_state: str


@dataclass(frozen=True)
class RestState:
    """Where a run from standstill starts: the state and its contact mode."""

    state: np.ndarray
    mode: str


@dataclass
class GaitStart:
    """A guess of a periodic gait at the parameters p, or why there is none (``guess`` None: ``status``,
    ``message``); ``details`` what the robot wants kept with the gait (Cargo: its protocol run)."""

    guess: OrbitGuess | None
    p: np.ndarray
    status: str = "no_start"
    message: str = ""
    details: dict = field(default_factory=dict)


@runtime_checkable
class RobotModel(Protocol):
    """A robot as the layers above the engine see it (module docs).

    ``parameter_names`` is the order of the parameter vector p of
    ``system``; ``parameter_values`` the robot's own values {name: value}
    of every parameter (those in p and those built into its Functions);
    ``states`` the state's entries and ``metrics`` the entries of
    :meth:`orbit_metrics`, with their units.
    """

    name: str
    system: HybridSystem
    parameter_names: tuple[str, ...]
    states: tuple[Quantity, ...]
    metrics: tuple[Quantity, ...]
    limits: tuple[NamedLimit, ...]
    actuator: Actuation | None
    cost_of_transport: CostOfTransport | None
    flight: Flight | None

    def spec(self) -> dict[str, Any]:
        """The plain data the robot registry rebuilds this robot from: {name, parameters, options}
        (:func:`~cargo_opt.robots.registry.robot_model`; sweep workers receive it, never the robot)."""

    def parameter_specs(self) -> tuple[ParameterSpec, ...]:
        """Every parameter with its unit, meaning, range and whether it is symbolic (a design parameter)."""

    def parameter_values(self) -> dict[str, Any]:
        """The robot's own value of every parameter."""

    def parameter_vector(self, **values: float) -> np.ndarray:
        """p with the robot's values, then ``values`` applied (KeyError for a name not in p)."""

    def with_parameters(self, **values: Any) -> RobotModel:
        """The same robot with other parameter values (of one family where only symbolic ones change)."""

    def natural_frequency(self, p: np.ndarray) -> float:
        """An actuated robot's natural frequency at p [Hz]: the centre of the optimiser's frequency bounds and of
        its start scan."""

    def period_guess(self, p: np.ndarray) -> float:
        """A gait period to expect at p [s]: the forcing period, or a natural one (bounds, starts, run lengths)."""

    def rest_state(self, p: np.ndarray) -> RestState:
        """The state a run from standstill starts in at p."""

    def gait_start(self, p: np.ndarray, settings: Mapping[str, Any] | None = None) -> GaitStart:
        """A guess of the periodic gait at p (from a settled run, an asymptotic formula, ...)."""

    def orbit_metrics(self, orbit: ShootingResult) -> dict[str, float]:
        """The numbers of a periodic gait a researcher reads (SI units): speed, period, cost of transport, ...

        Every limit's ``metric`` is among them.
        """

    def shooting_options(self) -> ShootingOptions:
        """The orbit solver's settings that suit this robot (nodes, tolerances)."""


class RunningRobot(RobotModel, Protocol):
    """A robot that also runs from standstill under a fixed actuation (Cargo: the paper's protocol).

    The optimiser's start scan and its proof of an optimum by simulation
    need it; a *run* reports ``classification``, ``reason``, ``successful``,
    ``summary`` (``speed`` [m/s], ``tcot``, ``hop_height_min`` [m], ...),
    ``cycles`` (per cycle ``speed`` and ``has_flight``), ``simulation`` and
    ``p``.
    """

    def run_settings(self, **values: Any) -> Any:
        """The settings of a run (Cargo: a :class:`~cargo_opt.models.cargo.paper.protocol.Protocol`)."""

    def run_from_rest(self, p: np.ndarray, settings: Any = None, keep_simulation: bool = False) -> Any:
        """A run from the rest state at p."""

    def runs_from_rest(self, ps: list[np.ndarray], settings: Any = None, keep_simulation: bool = False) -> list:
        """The runs from rest at every p of ``ps``, as :meth:`run_from_rest` gives them one by one (Cargo: in one
        batch, with less work per run)."""

    def settled_guess(self, run: Any, settings: Any, periods: int = 1) -> OrbitGuess:
        """``periods`` forcing periods of a settled run as an orbit guess (ValueError if they do not close)."""

    def actuated(self, p: np.ndarray, amplitude: float, frequency: float) -> np.ndarray:
        """p with the actuator's leading amplitude and its frequency set (a start scan's point)."""
