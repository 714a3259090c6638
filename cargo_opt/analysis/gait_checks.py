"""Does the simulator agree with a shot gait? A long simulation, compared with the orbit at its section.

For a stable gait the event-driven simulator must approach the shooting
solution: at every return to the orbit's section the distance ‖x − x*‖
between the simulated and the orbit's state, translation coordinates
removed (Euclidean, SI units or the robot's own), shrinks like ρⁿ with ρ
the leading multiplier's modulus, and the cost of transport of the last
simulated period (where the robot has one; Cargo: ∫P_supply dt /
(m g Δx_C)) from the simulator's own quadratures equals the orbit's exact
one.

A forced orbit's run starts at the robot's rest state at t = 0 (Cargo's:
the static equilibrium, where the paper's protocol starts) and returns to
the stroboscopic section t = t_section mod T. An autonomous orbit (a
passive walker's step, closed by its heel strike) need not be reachable
from rest: its run starts on the orbit, the section state displaced along
the eigenvector of the leading non-trivial multiplier, and returns to the
section at every recurrence of the orbit's closing event (the state just
after it). Each call of the simulator covers one return, so the compared
states are the simulator's end states, not interpolated ones.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from cargo_opt.analysis.gait import Gait
from cargo_opt.hybrid.simulation import simulate
from cargo_opt.robots.interface import RobotModel
from cargo_opt.settings import POSITIVE, Bounds, Setting, check_settings


#: Distances below this (relative to the orbit state's size) are the integrator's rounding, not a contraction.
ROUNDING = 1e-11

#: The settings of a long simulation and of its check (:class:`LongSimulation`): their meanings and bounds.
LONG_SIMULATION_SETTINGS = {
    "cycles": Setting("periods simulated (from the rest state of a forced orbit's robot, from near an autonomous "
                      "orbit)", Bounds(low=2, integer=True)),
    "rtol": Setting("the simulator's relative tolerance", POSITIVE),
    "atol": Setting("the simulator's absolute tolerance", POSITIVE),
    "distance": Setting("largest accepted distance to the orbit at the last section return (SI units, x_C removed)",
                        POSITIVE),
    "tcot": Setting("largest accepted relative TCOT difference of the last period", POSITIVE),
}


@dataclass(frozen=True)
class LongSimulation:
    """How long [periods] and how tightly a gait is simulated (:func:`long_simulation`), and the largest distance
    to the orbit [SI units] and relative TCOT difference its check accepts; each setting checked against its row
    of :data:`LONG_SIMULATION_SETTINGS`."""

    cycles: int = 100
    rtol: float = 1e-11
    atol: float = 1e-12
    distance: float = 1e-6
    tcot: float = 1e-6

    def __post_init__(self):
        check_settings(self, LONG_SIMULATION_SETTINGS)


@dataclass(frozen=True)
class Convergence:
    """A long simulation from standstill against the orbit, at each return to the section.

    ``cycles`` are the periods since the start at each return (a forced
    orbit's torque cycles, an autonomous orbit's returns), ``distances``
    ‖x − x*‖ there (translation coordinates removed); ``start`` says where
    the run began;
    ``tcot`` is the simulated last period's, ``tcot_orbit`` the orbit's;
    ``rate`` the mean contraction per period over the second half of the
    returns before the distance reaches the integrator's rounding
    (:data:`ROUNDING`), (d_end / d_mid)^(1/n); ``message`` is empty, or says why the
    simulation stopped early.
    """

    cycles: np.ndarray
    distances: np.ndarray
    tcot: float
    tcot_orbit: float
    rate: float
    rtol: float
    atol: float
    message: str = ""
    start: str = "standstill"

    @property
    def ok(self) -> bool:
        return not self.message

    @property
    def distance(self) -> float:
        """The distance at the last return to the section."""
        return float(self.distances[-1]) if self.distances.size else np.inf

    @property
    def tcot_error(self) -> float:
        """|TCOT_sim − TCOT_orbit| / TCOT_orbit of the last period."""
        return abs(self.tcot - self.tcot_orbit) / abs(self.tcot_orbit)


def long_simulation(model: RobotModel, gait: Gait, settings: LongSimulation = LongSimulation(),
                    progress: bool | None = None, displacement: float = 1e-3) -> Convergence:
    """Simulate ``gait`` for about ``settings.cycles`` periods at the settings' tolerances (module docs) and compare
    it with the orbit at each return.

    A forced orbit's run starts at the robot's rest state; an autonomous
    one's at the section state displaced by ``displacement`` (times the
    state's norm, at least 1) along the leading non-trivial eigenvector.
    The cost of transport of a forced orbit's last period is compared where
    the robot has one (NaN otherwise). ``progress``: a bar on stderr (None: only when
    stderr is a terminal).
    """
    if not gait.success:
        raise ValueError("a long simulation needs a converged gait")
    orbit, system, p = gait.orbit, model.system, gait.p
    keep = [i for i in range(system.nx) if i not in orbit.translation]
    cost = model.cost_of_transport
    forward = orbit.translation[0] if orbit.translation else None
    autonomous = orbit.sequence.autonomous
    if autonomous:
        x, mode, t0, start = _displaced_start(gait, displacement)
    else:
        rest = model.rest_state(p)
        x, mode, t0, start = rest.state, rest.mode, 0.0, "standstill"
    first = orbit.t_section % orbit.period
    t_end = first if first > 1e-9 * orbit.period else first + orbit.period
    events = len(orbit.sequence.transitions)
    returns, distances, tcot, message = [], [], np.nan, ""
    disable = (not sys.stderr.isatty()) if progress is None else not progress
    cycles, rtol, atol = settings.cycles, settings.rtol, settings.atol
    for n in tqdm(range(cycles), desc="long simulation", unit="period", file=sys.stderr, disable=disable):
        horizon = t0 + 2.0 * orbit.period if autonomous else t_end
        run = simulate(system, x, mode, horizon, p, t0=t0, rtol=rtol, atol=atol)
        if autonomous and run.ok and len(run.events) < events:
            message = f"no return to the section within two periods after t = {t0:.6g}"
            break
        if not run.ok:
            message = f"the simulation stopped at t = {run.t_final:.6g}: {run.message}"
            break
        end = run.events[events - 1] if autonomous else None
        x_end, t_next = (end.x_after, end.time) if autonomous else (run.x_final, t_end)
        if cost is not None and forward is not None and not autonomous:  # the run ends at the period's end
            tcot = run.quadratures[cost.energy] / (float(cost.weight(p)) * (x_end[forward] - x[forward]))
        x, mode, t0 = x_end, (end.mode_after if autonomous else run.mode_final), t_next
        returns.append(n + 1 if autonomous else t_end / orbit.sequence.forcing_period)
        distances.append(float(np.linalg.norm(x[keep] - orbit.x_section[keep])))
        t_end += orbit.period
    distances = np.array(distances)
    rate = _contraction(distances, ROUNDING * max(1.0, float(np.linalg.norm(orbit.x_section[keep]))))
    return Convergence(np.array(returns), distances, float(tcot), gait.metrics.get("tcot", np.nan), float(rate), rtol,
                       atol, message, start)


def _contraction(distances: np.ndarray, floor: float) -> float:
    """The mean contraction per return over the second half of the returns still above the rounding ``floor``
    (past it the distances are noise): (d_last / d_mid)^(1/n); NaN with fewer than three."""
    above = distances[:int(np.argmax(distances <= floor))] if np.any(distances <= floor) else distances
    if above.size <= 2:
        return np.nan
    half = above.size // 2
    return float((above[-1] / above[half]) ** (1 / (above.size - 1 - half)))


def _displaced_start(gait: Gait, displacement: float) -> tuple[np.ndarray, str, float, str]:
    """The section state moved along the leading non-trivial eigenvector (real part, unit length), its mode and
    time, and the description of the start."""
    orbit, stability = gait.orbit, gait.stability
    nontrivial = [i for i in range(stability.multipliers.size) if i not in stability.trivial]
    vector = np.real(stability.eigenvectors[:, nontrivial[0]]) if nontrivial else np.zeros(orbit.x_section.size)
    norm = np.linalg.norm(vector)
    size = displacement * max(1.0, float(np.linalg.norm(orbit.x_section)))
    x = orbit.x_section + (size / norm) * vector if norm > 0 else orbit.x_section.copy()
    return x, orbit.sequence.modes[0], orbit.t_section, (f"the section state displaced by {size:.2g} along the "
                                                         "leading mode")
