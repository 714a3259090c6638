"""The paper's running protocol (Section III-D) and its classification.

Start at rest in the static equilibrium, apply the hip torque for
``cycles`` torque cycles (50), analyse the last ``analysed`` (25). A run is
*successful running* when

1. the mean horizontal COM speed is positive in each analysed cycle,
2. each analysed cycle has flight and every analysed step clears the ground
   by at least ``min_clearance`` (2 mm),
3. the Table II limits hold in all cycles (motor speed, cycle-mean current,
   hip deflection), and
4. the fastest analysed cycle is at most ``max_speed_ratio`` (1.2) times the
   slowest.

Otherwise the paper's labels: *in-place swinging* (1 fails: no forward
motion), *sliding* (forward, never any flight), *unsteady running* (forward,
too little flight or too much speed variation). A run whose motion passes
1, 2 and 4 but breaks a limit is labelled *limits exceeded* (the paper's
grid stops at 55 N m, where the current limit starts to bind); a run whose
simulation failed (Zeno, integrator failure) is labelled *failed* with the
simulator's message.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from cargo_opt.models.cargo.disturbances import DisturbedRun, check_ground, disturbed_run
from cargo_opt.models.cargo.paper.metrics import CycleMetrics, StepMetrics, cycle_metrics, step_metrics
from cargo_opt.hybrid.simulation import SimulationResult, Simulator, simulator_for
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.statics import equilibrium, equilibrium_entries
from cargo_opt.problems.limits import run_size_problem
from cargo_opt.hybrid.shooting import OrbitGuess, sequence_from_simulation
from cargo_opt.robots.interface import GaitStart
from cargo_opt.settings import COUNT, POSITIVE, Bounds, Setting, check_settings
from cargo_opt.time_stepping import DEFAULT_MIN_STEP, DEFAULT_STEP
from cargo_opt.time_stepping import simulator_for as time_stepping_simulator

#: Cycles before the end of the protocol run at which a gait's section is placed.
SECTION_CYCLES_BEFORE_END = 3
#: Simulation methods: the event-driven simulator (cargo_opt.hybrid) or the paper's time stepping.
METHODS = ("event_driven", "time_stepping")

CLASSES = ("successful_running", "in_place_swinging", "sliding", "unsteady_running", "limits_exceeded", "failed")


#: Every setting of :class:`Protocol`: its meaning and bounds (the problem files' ``protocol:`` keys follow).
PROTOCOL_SETTINGS = {
    "cycles": Setting("torque cycles applied from rest (the paper: 50)", COUNT),
    "analysed": Setting("last cycles analysed and classified (the paper: 25)", COUNT),
    "min_clearance": Setting("least foot clearance of every analysed step", Bounds(low=0.0, unit="m")),
    "max_speed_ratio": Setting("fastest/slowest analysed cycle speed at most this", Bounds(low=1.0)),
    "min_speed": Setting("a cycle moves forward when its mean COM speed exceeds this (a round-off floor, so that a "
                         "robot at rest is not counted as moving)", Bounds(low=0.0, unit="m/s")),
    "samples_per_cycle": Setting("output grid points per torque cycle", Bounds(low=2, integer=True)),
    "rtol": Setting("integrator relative tolerance", POSITIVE),
    "atol": Setting("integrator absolute tolerance", POSITIVE),
    "method": Setting("the simulator: event_driven (rtol, atol apply) or time_stepping, the paper's midpoint rule "
                      "with the contact LCP (step, min_step apply)", choices=METHODS),
    "step": Setting("time stepping: the nominal step (the paper: 0.5 ms)", Bounds(low=0.0, low_open=True, unit="s")),
    "min_step": Setting("time stepping: a step whose LCP has no solution is bisected down to this (the paper: "
                        "0.025 ms)", Bounds(low=0.0, low_open=True, unit="s")),
}


#: How far [m] below ``min_clearance`` a step's hop height may be and still clear it: an optimum sits exactly on
#: the hop bound, which a run on its orbit reproduces only to the integrator's tolerance. Far below anything
#: physical; far above that round-off.
CLEARANCE_TOLERANCE = 1e-8


@dataclass(frozen=True)
class Protocol:
    """Settings of the paper's protocol and of the simulator that runs it (each in :data:`PROTOCOL_SETTINGS`)."""

    cycles: int = 50
    analysed: int = 25
    min_clearance: float = 0.002  # [m]
    max_speed_ratio: float = 1.2
    min_speed: float = 1e-6  # [m/s]
    samples_per_cycle: int = 200
    rtol: float = 1e-8
    atol: float = 1e-10
    method: str = "event_driven"
    step: float = DEFAULT_STEP  # [s]
    min_step: float = DEFAULT_MIN_STEP  # [s]

    def __post_init__(self):
        check_settings(self, PROTOCOL_SETTINGS)
        if self.analysed > self.cycles:
            raise ValueError("need 0 < analysed <= cycles")
        if self.min_step > self.step:
            raise ValueError("need 0 < min_step <= step")

    def clearance_margin(self, hop_height: float) -> float:
        """How far [m] a hop height is above the least that clears ``min_clearance`` (to
        :data:`CLEARANCE_TOLERANCE`): at least 0 where it clears."""
        return hop_height - (self.min_clearance - CLEARANCE_TOLERANCE)

    def clears(self, hop_height: float) -> bool:
        """Whether a step's hop height [m] clears ``min_clearance`` (to :data:`CLEARANCE_TOLERANCE`)."""
        return self.clearance_margin(hop_height) >= 0

    def simulator(self, model: CargoModel):
        """The cached simulator of ``model`` with this protocol's method and settings."""
        if self.method == "time_stepping":
            return time_stepping_simulator(model.contact, step=self.step, min_step=self.min_step)
        return simulator_for(model.system, rtol=self.rtol, atol=self.atol)


@dataclass
class RunResult:
    """One protocol run: inputs, summary numbers, per-step/per-cycle metrics, classification."""

    payload_mass: float
    amplitude: float
    frequency: float
    classification: str
    reason: str
    summary: dict
    steps: list[StepMetrics]
    cycles: list[CycleMetrics]
    simulation: SimulationResult | None = field(default=None, repr=False)
    wall_time: float = 0.0
    #: The parameter vector the run started with (actuation, design and ground parameters).
    p: np.ndarray | None = field(default=None, repr=False)
    #: The disturbances applied (:mod:`cargo_opt.models.cargo.disturbances`), each a JSON-ready dict.
    disturbances: list[dict] = field(default_factory=list)

    @property
    def successful(self) -> bool:
        return self.classification == "successful_running"

    def as_dict(self) -> dict:
        """JSON-ready summary (no time series)."""
        return {
            "payload_mass": self.payload_mass,
            "amplitude": self.amplitude,
            "frequency": self.frequency,
            "classification": self.classification,
            "reason": self.reason,
            **self.summary,
            "wall_time": self.wall_time,
            **({"disturbances": self.disturbances} if self.disturbances else {}),
        }


def _mean(values) -> float:
    values = [v for v in values if np.isfinite(v)]
    return float(np.mean(values)) if values else float("nan")


def summarise(steps: list[StepMetrics], cycles: list[CycleMetrics], analysed: int) -> dict:
    """Run-level numbers: means over analysed steps (TCOT as Eq. 16), D_c (Eq. 15), limit maxima."""
    last = cycles[-analysed:]
    q3 = [s.q3_touchdown for s in steps]
    q4 = [s.q4_touchdown for s in steps]
    return {
        "tcot": _mean(s.tcot for s in steps),
        "cot_mech": _mean(s.cot_mech for s in steps),
        "speed": float(np.mean([c.speed for c in last])),
        "cyclic_deviation": float(np.std(q3) + np.std(q4)) if len(steps) > 1 else float("nan"),
        "steps_analysed": len(steps),
        "duty_factor": _mean(s.duty_factor for s in steps),
        "hop_height_min": float(min((s.hop_height for s in steps), default=0.0)),
        "liftoff_angle": _mean(s.liftoff_angle for s in steps),
        "rolling_distance": _mean(s.rolling_distance for s in steps),
        "sliding_distance": _mean(s.sliding_distance for s in steps),
        "effective_foot_length": float(max((s.effective_foot_length for s in steps), default=0.0)),
        "peak_spring_torque": float(max((s.peak_spring_torque for s in steps), default=0.0)),
        "peak_spring_energy": float(max((s.peak_spring_energy for s in steps), default=0.0)),
        "hip_energy_per_step": _mean(s.hip_energy for s in steps),
        "positive_work_share": _mean(s.positive_work_share for s in steps),
        "max_mean_abs_current": float(max(c.mean_abs_current for c in cycles)),
        "max_motor_speed": float(max(c.max_motor_speed for c in cycles)),
        "max_hip_deflection": float(max(c.max_hip_deflection for c in cycles)),
    }


def failing_condition(model: CargoModel, steps: list[StepMetrics], cycles: list[CycleMetrics],
                      protocol: Protocol) -> tuple[str, str, float, str] | None:
    """The first of the paper's conditions a run breaks: (label, condition, its value, reason); None if none.

    Conditions in the order of the module docs; the value is the worst
    cycle's or step's (speed [m/s], clearance [m], speed ratio, a limit's
    quantity), for "flight" the number of analysed cycles with it.
    """
    last = cycles[-protocol.analysed:]
    speeds = np.array([c.speed for c in last])
    if np.any(speeds <= protocol.min_speed):
        k = int(np.argmin(speeds))
        return "in_place_swinging", "forward speed", float(speeds[k]), (
            f"cycle {last[k].index} has mean forward speed {speeds[k]:.4g} m/s <= {protocol.min_speed:g}")
    flight = [c.has_flight for c in last]
    if not any(flight):
        return "sliding", "flight", 0.0, "forward motion without any flight phase in the analysed cycles"
    if not all(flight):
        missing = [c.index for c in last if not c.has_flight]
        return "unsteady_running", "flight", float(sum(flight)), (
            f"{len(missing)} analysed cycles without flight (first: cycle {missing[0]})")
    low = [s for s in steps if not protocol.clears(s.hop_height)]
    if low:
        lowest = min(s.hop_height for s in low)
        return "unsteady_running", "hop height", lowest, (
            f"{len(low)} steps with foot clearance below {protocol.min_clearance * 1e3:g} mm "
            f"(lowest {lowest * 1e3:.3g} mm)")
    ratio = speeds.max() / speeds.min()
    if ratio > protocol.max_speed_ratio:
        return "unsteady_running", "speed ratio", float(ratio), (
            f"fastest/slowest cycle speed {ratio:.3f} > {protocol.max_speed_ratio}")
    par = model.parameters
    limits = [
        ("cycle-mean |current|", max(c.mean_abs_current for c in cycles), par.max_continuous_current, "A"),
        ("motor speed", max(c.max_motor_speed for c in cycles), par.max_motor_speed, "rad/s"),
        ("hip deflection", max(c.max_hip_deflection for c in cycles), par.max_hip_deflection, "rad"),
    ]
    broken = [(name, value, f"{name} {value:.4g} {unit} > {bound:g}") for name, value, bound, unit in limits
              if value > bound]
    if broken:
        return "limits_exceeded", broken[0][0], float(broken[0][1]), "; ".join(text for _, _, text in broken)
    return None


def classify(model: CargoModel, steps: list[StepMetrics], cycles: list[CycleMetrics],
             protocol: Protocol) -> tuple[str, str]:
    """The paper's label for a run, and the reason, from its metrics."""
    failing = failing_condition(model, steps, cycles, protocol)
    if failing is not None:
        return failing[0], failing[3]
    speeds = np.array([c.speed for c in cycles[-protocol.analysed:]])
    return "successful_running", f"all four conditions hold (speed ratio {speeds.max() / speeds.min():.3f})"


def run(model: CargoModel, payload_mass: float, amplitude: float, frequency: float,
        protocol: Protocol | None = None, simulator: Simulator | None = None, keep_simulation: bool = False,
        disturbances=(), start: tuple[np.ndarray, str] | None = None, **actuation) -> RunResult:
    """Run the paper's protocol for one (payload [kg], A [N m], f [Hz]).

    ``actuation`` overrides further entries of the model's parameter vector
    (e.g. Fourier coefficients, design parameters, or the ground's
    ``ground_slope`` and ``ground_height``). ``amplitude`` is ignored by
    profiles that have no such parameter. ``disturbances`` and ``start``:
    see :func:`run_at`.
    """
    return run_at(model, operating_vector(model, payload_mass, amplitude, frequency, **actuation), protocol, simulator,
                  keep_simulation, disturbances, start)


def operating_vector(model: CargoModel, payload_mass: float, amplitude: float, frequency: float,
                     **actuation) -> np.ndarray:
    """The parameter vector of :func:`run`'s (payload [kg], A [N m], f [Hz]) and ``actuation`` overrides."""
    values = dict(payload_mass=payload_mass, frequency=frequency, **actuation)
    if "amplitude" in model.parameter_names:
        values["amplitude"] = amplitude
    return model.parameter_vector(**values)


def run_at(model: CargoModel, p: np.ndarray, protocol: Protocol | None = None, simulator: Simulator | None = None,
           keep_simulation: bool = False, disturbances=(), start: tuple[np.ndarray, str] | None = None) -> RunResult:
    """Run the paper's protocol at the parameter vector p (payload, actuation, design and ground in it).

    ``disturbances`` (:class:`~cargo_opt.models.cargo.disturbances.Disturbance`)
    are applied in the flights of their cycles
    (:mod:`cargo_opt.models.cargo.disturbances`); a slope outside the
    friction cone or a disturbance that makes no sense raises
    :class:`~cargo_opt.models.cargo.disturbances.DisturbanceError`.
    ``start`` = (state, mode) at t = 0 replaces the paper's start at rest in
    the static equilibrium, e.g. for a run that begins on a gait. A run
    beyond :func:`~cargo_opt.problems.limits.run_size_problem`'s bounds (too
    many samples, more than an hour of simulated time) is a failed run that
    says why, not one that never ends.
    """
    protocol = protocol or Protocol()
    started = time.perf_counter()
    prepared = _prepare(model, p, protocol, start, started)
    if isinstance(prepared, RunResult):
        return prepared
    start, duration, output_step, frequency = prepared
    sim = simulator or protocol.simulator(model)
    if disturbances:
        disturbed = disturbed_run(model, sim, *start, duration, p, output_step, frequency, disturbances)
    else:
        result = sim.run(*start, duration, p, output_step=output_step)
        disturbed = DisturbedRun(result, [(result.t.size, p)], [])
    return analyse(model, disturbed, p, protocol, keep_simulation, started)


def run_batch(model: CargoModel, ps, protocol: Protocol | None = None, starts=None,
              keep_simulation: bool = False) -> list[RunResult]:
    """The paper's protocol at every parameter vector of ``ps`` (payload, actuation, design and ground in each).

    The same RunResults as :func:`run_at` one p at a time (without
    disturbances), with less work per run: the runs go through
    :meth:`~cargo_opt.hybrid.simulation.Simulator.run_batch`, whose
    completed runs come back as arrays without event objects, and the
    metrics are computed over whole columns. ``starts``: None (each run
    from rest in its static equilibrium) or one (state, mode) or None per p.
    ``keep_simulation``: each result keeps its run, a completed one as its
    :class:`~cargo_opt.hybrid.simulation.LoggedRun` (:func:`gait_guess`
    cuts a guess from either).
    """
    protocol = protocol or Protocol()
    ps = [np.asarray(p, float) for p in ps]
    starts = [None] * len(ps) if starts is None else list(starts)
    if len(starts) != len(ps):
        raise ValueError(f"{len(ps)} parameter vectors but {len(starts)} starts")
    if protocol.method != "event_driven":  # the time stepping has no batched runs
        return [run_at(model, p, protocol, keep_simulation=keep_simulation, start=start)
                for p, start in zip(ps, starts)]
    out: list[RunResult | None] = []
    standing: dict = {}
    pending = []  # (index, p, started, start, duration, output_step) of the runs to simulate
    for p, start in zip(ps, starts):
        started = time.perf_counter()
        prepared = _prepare(model, p, protocol, start, started, standing)
        out.append(prepared if isinstance(prepared, RunResult) else None)
        if not isinstance(prepared, RunResult):
            pending.append((len(out) - 1, p, started, *prepared[:3]))
    results = protocol.simulator(model).run_batch([(*start, duration, p) for _, p, _, start, duration, _ in pending],
                                                  output_step=[step for *_, step in pending])
    for (index, p, started, *_), result in zip(pending, results):
        out[index] = analyse(model, DisturbedRun(result, [(result.t.size, p)], []), p, protocol, keep_simulation,
                             started)
    return out


def _prepare(model: CargoModel, p: np.ndarray, protocol: Protocol, start, started: float, standing=None):
    """A run's start, duration [s], output step [s] and frequency [Hz], or the failed RunResult of a run that cannot
    start (no standing start, too large to compute); raises DisturbanceError for a ground outside the cone.

    ``standing``: a dict of the static equilibria already found (see :func:`_standing_state`), or None.
    """
    check_ground(model, p)
    if start is None:
        try:
            start = (_standing_state(model, p, standing), "roll")
        except RuntimeError as err:  # a slope on which the robot cannot stand: nothing to run from
            return RunResult(*_operating_point(model, p), "failed", f"no standing start: {err}", {}, [], [], None,
                             time.perf_counter() - started, p)
    frequency = float(p[model.parameter_names.index("frequency")])
    too_large = run_size_problem(protocol.cycles, frequency, protocol.samples_per_cycle)
    if too_large:  # e.g. Eq. 17's frequency of an absurd payload: hours of simulated time that never finish
        return RunResult(*_operating_point(model, p), "failed", f"the run cannot be computed: {too_large}", {}, [],
                         [], None, time.perf_counter() - started, p)
    return start, protocol.cycles / frequency, 1.0 / (frequency * protocol.samples_per_cycle), frequency


def _standing_state(model: CargoModel, p: np.ndarray, standing: dict | None) -> np.ndarray:
    """The static equilibrium's state at p, taken from ``standing`` (a dict, filled here) when runs share it.

    The state is a function of the entries
    :func:`~cargo_opt.models.cargo.statics.equilibrium_entries` names
    alone, so a run whose entries equal another's gets that run's state,
    bit for bit (a map at one payload solves for it once).
    """
    if standing is None:
        return equilibrium(model, p).state
    key = tuple(p[equilibrium_entries(model)])
    if key not in standing:
        standing[key] = equilibrium(model, p).state
    return standing[key]


def _operating_point(model: CargoModel, p: np.ndarray) -> tuple[float, float, float]:
    """(payload [kg], A [N m], f [Hz]) of p (a Fourier torque's A is its sin_1)."""
    names = model.parameter_names
    amplitude = float(p[names.index("amplitude")]) if "amplitude" in names else float(p[names.index("sin_1")])
    return float(p[names.index("payload_mass")]), amplitude, float(p[names.index("frequency")])


def analyse(model: CargoModel, disturbed: DisturbedRun, p: np.ndarray, protocol: Protocol,
            keep_simulation: bool = False, started: float | None = None) -> RunResult:
    """The RunResult of a simulated protocol run at p (the parameters it started with).

    ``started`` (a ``time.perf_counter()`` reading) dates the wall time.
    """
    payload_mass, amplitude, frequency = _operating_point(model, p)
    started = time.perf_counter() if started is None else started
    result = disturbed.result
    keep = result if keep_simulation else None
    if not result.ok:
        return RunResult(payload_mass, amplitude, frequency, "failed", result.message, {}, [], [], keep,
                         time.perf_counter() - started, p, disturbed.applied)
    traj = disturbed.trajectory(model)
    t_from = (protocol.cycles - protocol.analysed) / frequency
    steps = step_metrics(model, result, traj, p, t_from)
    cycles = cycle_metrics(model, result, traj, p, frequency, protocol.cycles)
    label, reason = classify(model, steps, cycles, protocol)
    return RunResult(payload_mass, amplitude, frequency, label, reason, summarise(steps, cycles, protocol.analysed),
                     steps, cycles, keep, time.perf_counter() - started, p, disturbed.applied)


def gait_guess(run_result: RunResult, frequency: float, protocol: Protocol, periods: int = 1) -> OrbitGuess:
    """``periods`` torque periods of a settled protocol run, cut at a grid time a few cycles before its end.

    The section is the output-grid time nearest to
    (cycles − SECTION_CYCLES_BEFORE_END) periods, moved along the grid while it
    coincides with an event.
    """
    sim = run_result.simulation
    period = 1.0 / frequency
    target = (protocol.cycles - SECTION_CYCLES_BEFORE_END - (periods - 1)) * period
    order = np.argsort(np.abs(sim.t - target))
    last_error = None
    for index in order[:20]:
        try:
            return sequence_from_simulation(sim, float(sim.t[index]), periods, period)
        except ValueError as err:  # the section hits an event: try the next grid time
            last_error = err
    raise ValueError(f"no section near t = {target:.6g} s: {last_error}")


def settled_start(model: CargoModel, p: np.ndarray, settings=None) -> GaitStart:
    """The start of an orbit solve at p: one torque period of the protocol's run, when it settles into running.

    ``settings``: a :class:`Protocol`, a problem file's ``start`` section
    ({protocol: {...}}), or None (the paper's). The run is kept with the
    start (``details["run"]``).
    """
    if isinstance(settings, Protocol):
        protocol = settings
    else:
        protocol = Protocol(**((settings or {}).get("protocol") or {}))
    result = run_at(model, p, protocol, keep_simulation=True)
    if not result.successful:
        return GaitStart(None, result.p, "not_running", f"{result.classification}: {result.reason}", {"run": result})
    return GaitStart(gait_guess(result, result.frequency, protocol), result.p, details={"run": result})
