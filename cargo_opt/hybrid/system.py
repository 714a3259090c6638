"""Model-agnostic description of a hybrid dynamical system.

A hybrid system here is a set of *modes*, each with one smooth vector field
(its *flow*) and a list of *guards*. A guard is a scalar function of time,
state and parameters; the mode is left when a guard crosses zero in its
declared direction (scipy's ``solve_ivp`` event convention: ``direction = -1``
fires on a falling crossing, ``+1`` on a rising one, ``0`` on both). A
one-sided guard also bounds its mode's domain (g ≥ 0 for ``-1``, g ≤ 0 for
``+1``): a mode entered clearly on the other side is left at once through
it (:func:`cargo_opt.hybrid.simulation.rules.entry_rule`), as a contact
mode entered with a pulling normal force must be.
Crossing a guard applies one of its *outcomes*: a reset map ``x+ = R(t, x-, p)``
and the mode entered. Where the physics needs a case distinction at the
event (an impact ending in roll or in slip, a stick/slip switch), a guard
lists several outcomes, each with an *admissibility* function whose entries
must all be non-negative at the event for the outcome to hold; the first
admissible outcome is taken, which is the enumeration of LCP cases the Cargo
paper uses, written generically.

Every function has the signature ``(t, x, p) -> value`` with ``t`` a scalar,
``x`` the state (column vector) and ``p`` the parameter vector, so that the
event-driven simulator, the multiple-shooting solver and the saltation
matrices all consume the same CasADi ``Function`` objects and can never
disagree about the physics. Time derivatives of guards along the flow and
the Jacobians the saltation matrix needs are generated here, once, by CasADi.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

#: Names of the three inputs every function of a hybrid system takes.
SIGNATURE = ("t", "x", "p")
#: Admissibility entries down to −OUTCOME_TOLERANCE count as non-negative (rounding at the event).
OUTCOME_TOLERANCE = 1e-10


def make_function(name: str, t: ca.SX, x: ca.SX, p: ca.SX, expr: ca.SX, out: str) -> ca.Function:
    """Wrap ``expr(t, x, p)`` as a CasADi Function with the hybrid signature."""
    return ca.Function(name, [t, x, p], [expr], list(SIGNATURE), [out])


@dataclass(frozen=True)
class Outcome:
    """One possible result of crossing a guard.

    ``reset`` maps the state just before the event to the state just after;
    ``admissible`` (optional) returns a vector that is element-wise
    non-negative exactly when this outcome is the physically consistent one.
    """

    target: str
    reset: ca.Function
    admissible: ca.Function | None = None
    label: str = ""

    @property
    def name(self) -> str:
        """How events and transitions name this outcome: its label, or its target mode when unlabelled."""
        return self.label or self.target


@dataclass(frozen=True)
class Guard:
    """A zero-crossing that ends the current mode.

    ``kind`` names the event for logs and metrics (``touchdown``, ``liftoff``,
    ``slip_onset``, ``roll_onset``, ...); ``direction`` follows scipy.
    """

    kind: str
    function: ca.Function
    outcomes: tuple[Outcome, ...]
    direction: int = -1

    def __post_init__(self):
        if self.direction not in (-1, 0, 1):
            raise ValueError(f"guard {self.kind!r}: direction must be -1, 0 or +1")
        if not self.outcomes:
            raise ValueError(f"guard {self.kind!r}: needs at least one outcome")


@dataclass(frozen=True)
class Mode:
    """One smooth phase of motion: its vector field and the guards that end it."""

    name: str
    flow: ca.Function
    guards: tuple[Guard, ...] = ()
    #: Extra named outputs evaluated along the flow (contact forces, ...).
    outputs: ca.Function | None = None
    #: Integrands (t, x, p) -> rates of the system's quadratures (energy
    #: flows, power, ...), integrated alongside the state; one entry per
    #: ``HybridSystem.quadrature_names``. None means all zero in this mode.
    quadratures: ca.Function | None = None


@dataclass
class HybridSystem:
    """A hybrid system: modes, flows, guards and resets over one state space.

    ``translation_invariant`` lists state indices along which the dynamics are
    invariant (a forward position); periodic orbits are periodic modulo a
    shift in those coordinates, which the shooting solver must be told.
    ``forcing_frequency`` names the parameter that sets the frequency f [Hz]
    of a periodic forcing (Cargo's hip torque, a vibrating table), or is None
    when the system is autonomous or its forcing has no such parameter. With
    it a forced orbit's period 1/f follows p, so the shooting residual can be
    differentiated in f (continuation, optimisation over the frequency).

    ``family`` is the system this one was derived from by
    :meth:`with_defaults` (None for an original): systems of one family have
    the same modes, functions and names and differ at most in their default
    parameters, so the objects built per system (node flows, compiled
    libraries; :class:`~cargo_opt.hybrid.per_system.PerSystemCache`) serve
    the whole family.
    """

    name: str
    state_names: tuple[str, ...]
    parameter_names: tuple[str, ...]
    default_parameters: np.ndarray
    modes: dict[str, Mode]
    translation_invariant: tuple[int, ...] = ()
    #: Names of the quantities integrated along the flow (see Mode.quadratures).
    quadrature_names: tuple[str, ...] = ()
    forcing_frequency: str | None = None
    #: Derived, built on first use: guard rate dg/dt along each mode's flow, saltation matrices.
    _guard_rates: dict[tuple[str, int], ca.Function] = field(default_factory=dict, repr=False)
    _saltations: dict[tuple, ca.Function] = field(default_factory=dict, repr=False)
    family: HybridSystem | None = field(default=None, repr=False, compare=False)

    def __post_init__(self):
        self.default_parameters = np.asarray(self.default_parameters, dtype=float).ravel()
        if self.default_parameters.size != len(self.parameter_names):
            raise ValueError("default_parameters must have one value per parameter name")
        for mode in self.modes.values():
            for guard in mode.guards:
                for outcome in guard.outcomes:
                    if outcome.target not in self.modes:
                        raise ValueError(
                            f"mode {mode.name!r}, guard {guard.kind!r}: unknown target {outcome.target!r}"
                        )
        if self.forcing_frequency is not None and self.forcing_frequency not in self.parameter_names:
            raise ValueError(f"{self.name}: forcing frequency {self.forcing_frequency!r} is not a parameter")

    def with_defaults(self, default_parameters) -> HybridSystem:
        """This system with other default parameters: the same modes and derived functions, one family."""
        return dataclasses.replace(self, default_parameters=np.array(default_parameters, dtype=float),
                                   _guard_rates=self._guard_rates, _saltations=self._saltations,
                                   family=self.family or self)

    @property
    def nx(self) -> int:
        """State dimension."""
        return len(self.state_names)

    @property
    def np(self) -> int:
        """Parameter dimension."""
        return len(self.parameter_names)

    def parameters(self, **overrides: float) -> np.ndarray:
        """Default parameter vector with named entries replaced."""
        p = self.default_parameters.copy()
        for key, value in overrides.items():
            if key not in self.parameter_names:
                raise KeyError(f"{self.name}: unknown parameter {key!r}; known: {', '.join(self.parameter_names)}")
            p[self.parameter_names.index(key)] = value
        return p

    def forcing_period(self, p):
        """Forcing period 1/f [s] at parameters p (numeric or symbolic); None without ``forcing_frequency``."""
        if self.forcing_frequency is None:
            return None
        return 1.0 / p[self.parameter_names.index(self.forcing_frequency)]

    def symbols(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """Fresh symbols (t, x, p) of this system's dimensions."""
        return ca.SX.sym("t"), ca.SX.sym("x", self.nx), ca.SX.sym("p", self.np)

    def guard_rate(self, mode: str, index: int) -> ca.Function:
        """dg/dt = ∂g/∂t + ∂g/∂x · f along the flow of ``mode`` for its guard ``index``."""
        key = (mode, index)
        if key not in self._guard_rates:
            m = self.modes[mode]
            g = m.guards[index].function
            t, x, p = self.symbols()
            gx = g(t, x, p)
            rate = ca.jacobian(gx, t) + ca.mtimes(ca.jacobian(gx, x), m.flow(t, x, p))
            self._guard_rates[key] = make_function(f"{mode}_{m.guards[index].kind}_rate", t, x, p, rate, "rate")
        return self._guard_rates[key]

    def select_outcome(self, guard: Guard, t: float, x: np.ndarray, p: np.ndarray,
                       tol: float = OUTCOME_TOLERANCE) -> Outcome:
        """The outcome of ``guard`` taken at (t, x, p): the first admissible one (:func:`first_admissible`).

        Raises ``RuntimeError`` when none is admissible (an inconsistent
        contact problem), naming the guard and the violations.
        """
        values = [None if o.admissible is None else np.asarray(o.admissible(t, x, p)).ravel() for o in guard.outcomes]
        chosen = first_admissible(values, tol)
        if chosen is None:
            raise RuntimeError(f"guard {guard.kind!r}: no admissible outcome at t={t:.9g} "
                               f"({outcome_violations(guard, values)})")
        return guard.outcomes[chosen]


def first_admissible(admissibility, tol: float = OUTCOME_TOLERANCE) -> int | None:
    """The outcome rule: the index of the first outcome whose admissibility entries are all ≥ −tol, or None.

    ``admissibility`` holds each outcome's values in order (None for an
    outcome without an admissibility function, which always holds). Every
    outcome choice follows this rule: the simulators' (the compiled driver's
    ``rk_first_admissible`` is tested against it), the shooting solver's
    consistency checks (with a tolerance relative to the values) and
    :meth:`HybridSystem.select_outcome`.
    """
    return next((index for index, values in enumerate(admissibility) if is_admissible(values, tol)), None)


def is_admissible(values: np.ndarray | None, tol: float = OUTCOME_TOLERANCE) -> bool:
    """Whether one outcome holds: all its admissibility entries ≥ −tol (None, no admissibility: it always does)."""
    return values is None or bool(np.all(values >= -tol))


def outcome_violations(guard: Guard, admissibility) -> str:
    """The smallest admissibility entry of each of ``guard``'s outcomes that has them, for messages."""
    return "; ".join(f"{o.name}: min {values.min():.3e}"
                     for o, values in zip(guard.outcomes, admissibility) if values is not None)


def saltation_function(system: HybridSystem, mode_before: str, guard_index: int, outcome: Outcome) -> ca.Function:
    """Saltation matrix Ξ(t, x⁻, p) of one transition, as a CasADi Function (nx × nx).

    Ξ = DR + (f⁺(t, R) − DR·f⁻ − ∂R/∂t)·∇gᵀ / (∇g·f⁻ + ∂g/∂t), with R the
    outcome's reset, g the guard, f⁻ the flow of ``mode_before`` at x⁻ and f⁺
    the flow of the outcome's mode at x⁺ = R(t, x⁻, p) (Kong et al., 2023,
    arXiv 2306.06862, Eq. 8, with time-dependent guard and reset). It maps
    state perturbations across the event; it is undefined (infinite) at a
    grazing event, where the denominator vanishes. Built once per transition
    and kept on the system (a Floquet analysis needs one per event).
    """
    key = (mode_before, guard_index, outcome.target, outcome.label, id(outcome.reset))
    if key not in system._saltations:
        system._saltations[key] = _saltation_function(system, mode_before, guard_index, outcome)
    return system._saltations[key]


def _saltation_function(system: HybridSystem, mode_before: str, guard_index: int, outcome: Outcome) -> ca.Function:
    t, x, p = system.symbols()
    guard = system.modes[mode_before].guards[guard_index]
    reset = outcome.reset(t, x, p)
    g = guard.function(t, x, p)
    dr_dx, dg_dx = ca.jacobian(reset, x), ca.jacobian(g, x)
    f_minus = system.modes[mode_before].flow(t, x, p)
    f_plus = system.modes[outcome.target].flow(t, reset, p)
    rate = ca.mtimes(dg_dx, f_minus) + ca.jacobian(g, t)
    jump = f_plus - ca.mtimes(dr_dx, f_minus) - ca.jacobian(reset, t)
    return make_function(f"saltation_{mode_before}_{guard.kind}_{outcome.target}", t, x, p,
                         dr_dx + ca.mtimes(jump, dg_dx) / rate, "saltation")


def saltation_matrix(
    system: HybridSystem,
    mode_before: str,
    guard_index: int,
    outcome: Outcome,
    t: float,
    x_before: np.ndarray,
    p: np.ndarray,
) -> np.ndarray:
    """Numeric saltation matrix of one event (see :func:`saltation_function`).

    Raises ``RuntimeError`` at a grazing event (guard rate ≈ 0).
    """
    guard = system.modes[mode_before].guards[guard_index]
    rate = float(np.asarray(system.guard_rate(mode_before, guard_index)(t, x_before, p)).item())
    if abs(rate) < 1e-12:
        raise RuntimeError(f"grazing event {guard.kind!r} at t={t:.9g}: saltation matrix undefined")
    return np.asarray(saltation_function(system, mode_before, guard_index, outcome)(t, x_before, p))
