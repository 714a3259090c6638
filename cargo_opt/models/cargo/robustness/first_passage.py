"""Hops until failure on rough ground: the mean first-passage time (Byl and Tedrake, IJRR 2009).

Rough ground. At the highest point of each flight (the phase of the
orbit's apex, :func:`~cargo_opt.models.cargo.robustness.stride_map.apex_section`)
either the ground's height changes by a normal draw Δh ~ N(0, σ²) and stays
there (kind ``height``), or the friction coefficient of the coming stance is
drawn anew, μ ~ N(μ₀, σ²), never below ``FRICTION_FLOOR`` above tan|γ|
(kind ``friction``). A hop, one torque period, *fails* when the simulation
fails, the foot is not in the air at the apex phase (the hop lost its
timing: the ground would change under the foot), the step up is at least
the foot's clearance there (a trip), the COM moves backwards over the hop,
or the hip leaves its range. The first-passage time is the number of hops
up to the first failing one, that one included. The dynamics depend on y_C
and h only through their difference, so each hop runs on ground Δh above
the previous one from a state relative to that one, and its end state,
shifted by −Δh, is the next state relative to the new ground (x_C, on which
nothing depends, is reset to 0 likewise).

**The section of the chain** is the stroboscopic section in the middle of
the orbit's roll phase. A rolling state is fixed by four numbers,
r = (θ2, θ1, θ̇2, θ̇1) (y_C = R + h, ẏ_C = 0, ẋ_C = −R·θ̇2, x_C
irrelevant), so the chain's states represent every state the section sees
exactly, whatever the nonlinear stride map does in between (at the flight's
apex, where the draws act, the states after a perturbed hop spread over all
seven dimensions, and a grid on the range of the monodromy there misses
part of the clearance's variation). Section states out of roll are counted
(``left_roll``) and represented by their r.

**Markov chain.** Coordinates u = L⁻¹(r − r*), r* the gait's, L Lᵀ the
covariance of the section states met by a pilot simulation of ``pilot``
hops on the same ground (restarted from the gait at each failure): it
places the grid where the hops go, which the linearised map does not for
friction (a low draw lets the foot slip, a response no derivative at the
gait sees). The grid has ``points`` values per
coordinate over ±``reach``, the points within the ball of radius ``reach``
kept. The draws are ``nodes`` cells of equal probability, each at its
centroid (the draw's variance is kept far better than at the cells'
midpoints), of the normal law truncated at the trip, whose probability is
exact. From every grid state the exact stride map is simulated, the leg to
the apex once, the rest once per draw, and the image goes to its nearest
grid point (Ulam's method: linear interpolation between grid points would
spread the chain's probability and inflate its variance), radially onto the
ball when outside it, or to failure. The MFPT from the gait itself (the
grid's centre) solves (I − T) m = 1 on the states the chain reaches from
there; the system-wide value is 1/(1 − λ), λ the largest eigenvalue of T
on them.

**Monte Carlo.** ``runs`` hop sequences from the gait's section state on
independently drawn ground, each until its first failure (at most
``max_hops``; a run that reaches it is counted as censored): the mean and
its 95 % confidence interval, mean ± 1.96·s/√runs. Each sequence draws from
its own random stream (spawned from ``seed``), so that a sequence's ground
does not depend on how long the others last and all of them hop together,
one batch of runs per hop.

The hops are simulated in batches (the chain's grid states
``CHAIN_BATCH`` at a time, their first legs and then all their draws'
second legs; the Monte Carlo sequences one hop at a time), through
:meth:`~cargo_opt.hybrid.simulation.Simulator.run_batch`: the same runs,
with less work per run.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from cargo_opt.hybrid.floquet import moved_section
from cargo_opt.hybrid.shooting import ShootingResult, solve_periodic_orbit
from cargo_opt.hybrid.simulation import simulator_for
from cargo_opt.models.cargo.model import CargoModel
from cargo_opt.models.cargo.robustness.stride_map import apex_section

#: Rough ground kinds: the parameter drawn and its unit.
KINDS = {"height": ("ground_height", "m"), "friction": ("friction_coefficient", "-")}
#: Drawn friction coefficients stay at least this far above tan|γ|.
FRICTION_FLOOR = 1e-3
#: Grid states of the chain whose hops are simulated as one batch of runs (the second legs: this times the draws).
CHAIN_BATCH = 64
#: The rolling state's coordinates, by name.
ROLL_STATES = ("theta2", "theta1", "dtheta2", "dtheta1")


@dataclass(frozen=True)
class RoughGround:
    """Ground that changes at every hop: ``kind`` ("height" or "friction") and the draw's standard deviation σ."""

    kind: str
    sigma: float

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"unknown rough ground {self.kind!r}; known: {', '.join(KINDS)}")
        if not (math.isfinite(self.sigma) and self.sigma > 0):
            raise ValueError(f"the standard deviation of the draws must be positive, got {self.sigma!r}")


@dataclass(frozen=True)
class ChainOptions:
    """The chain's grid and draws (module docs)."""

    points: int = 9
    reach: float = 3.5
    nodes: int = 7
    pilot: int = 400
    seed: int = 0


def roll_section(model: CargoModel, orbit: ShootingResult) -> ShootingResult:
    """The orbit shot again with its section in the middle of its roll phase (module docs); RuntimeError
    without a roll phase or when the re-cut orbit does not converge."""
    modes, durations = orbit.sequence.modes, orbit.durations
    starts = np.concatenate([[0.0], np.cumsum(durations)])
    rolls = [j for j, mode in enumerate(modes) if mode == "roll"]
    if not rolls:
        raise RuntimeError(f"the gait has no roll phase to place the chain's section in: {orbit.sequence.describe()}")
    last = len(modes) - 1
    phases = [(starts[j], durations[j]) for j in rolls]
    if len(modes) > 1 and rolls[0] == 0 and rolls[-1] == last:  # one roll phase through the section
        phases = [(starts[last], durations[last] + durations[0])] + [q for j, q in zip(rolls, phases)
                                                                      if j not in (0, last)]
    start, length = max(phases, key=lambda q: q[1])
    offset = ((start + length / 2) / orbit.period) % 1.0
    cut = orbit if offset == 0.0 else solve_periodic_orbit(model.system, orbit.p, moved_section(orbit, offset),
                                                           translation=orbit.translation, options=orbit.problem.options)
    if not cut.success or cut.sequence.modes[0] != "roll":
        raise RuntimeError(f"the orbit cut in its roll phase did not converge in roll: {cut.message}")
    return cut


class Hops:
    """Hops of one gait on rough ground: section (in roll) → apex phase (the draw) → section (module docs)."""

    def __init__(self, model: CargoModel, orbit: ShootingResult, ground: RoughGround):
        self.model, self.ground = model, ground
        self.section = roll_section(model, orbit)
        apex = apex_section(model, orbit)
        self.t0, self.period, self.p = self.section.t_section, self.section.period, self.section.p
        self.t_apex = self.t0 + ((apex.t_section - self.t0) / self.period % 1.0) * self.period
        names, states = model.parameter_names, model.system.state_names
        self.index = names.index(KINDS[ground.kind][0])
        self.nominal = float(self.p[self.index])
        self.floor = math.tan(abs(float(self.p[names.index("ground_slope")]))) + FRICTION_FLOOR
        self.radius = float(self.p[names.index("foot_radius")])
        self.ground_level = self.radius + float(self.p[names.index("ground_height")])
        self.state_index = {name: states.index(name) for name in states}
        self.roll = [states.index(name) for name in ROLL_STATES]
        par = model.parameters
        self.hip_offset = par.hip_angle_offset - par.spring_rest_angle
        self.hip_limit = par.max_hip_deflection
        self.sim = simulator_for(model.system, rtol=1e-8, atol=1e-10)
        self.start = self.section.x_section.copy()
        self.start[self.state_index["x_C"]] = 0.0

    def rolling(self, r: np.ndarray) -> np.ndarray:
        """The rolling state (x_C = 0, on the ground) of roll coordinates r."""
        x = np.zeros(len(self.state_index))
        x[self.roll] = r
        x[self.state_index["y_C"]] = self.ground_level
        x[self.state_index["dx_C"]] = -self.radius * r[ROLL_STATES.index("dtheta2")]
        return x

    def to_apex(self, starts: list[tuple[np.ndarray, str]]) -> list:
        """The first legs of hops from (state, mode) each, to the apex phase, as one batch of runs: each leg's
        run, or its failure (a str)."""
        runs = self.sim.run_batch([(x, mode, self.t_apex, self.p) for x, mode in starts], t0=self.t0)
        return [("simulation" if not run.ok else "no flight at the apex phase" if run.mode_final != "flight"
                 else run) for run in runs]

    def clearance(self, leg) -> float:
        """The foot's clearance [m] at the end of the first leg."""
        return float(leg.x_final[self.state_index["y_C"]] - self.ground_level)

    def com(self, states: np.ndarray) -> np.ndarray:
        """The forward position [m] of the robot's centre of mass at each state (a row of ``states``)."""
        states = np.asarray(states, float).reshape(-1, len(self.state_index))
        if not len(states):
            return np.zeros(0)
        return np.asarray(self.model.total_com(0.0, states.T, self.p))[0]  # mapped over the columns

    def finish(self, legs: list[tuple[object, float, float]]) -> list[tuple[tuple[np.ndarray, str] | None, str | None]]:
        """The second legs, as one batch of runs, each from (its hop's first leg, a draw (Δh [m] or μ), the
        :meth:`com` at the hop's start): ((next state, its mode), None) or (None, the failure) each."""
        out: list = [None] * len(legs)
        pending, runs = [], []
        for k, (leg, draw, _) in enumerate(legs):
            p = self.p.copy()
            if self.ground.kind == "height":
                if draw >= self.clearance(leg):
                    out[k] = (None, "trip")
                    continue
                p[self.index] = self.nominal + draw
            else:
                p[self.index] = max(draw, self.floor)
            pending.append(k)
            runs.append((leg.x_final, "flight", self.t0 + self.period, p))
        done = []
        for k, run in zip(pending, self.sim.run_batch(runs, t0=self.t_apex)):
            if run.ok:
                done.append((k, run))
            else:
                out[k] = (None, "simulation")
        ends = np.array([run.x_final for _, run in done]).reshape(-1, len(self.state_index))
        if self.ground.kind == "height":  # relative to the new ground
            ends[:, self.state_index["y_C"]] -= [legs[k][1] for k, _ in done]
        travel = self.com(ends) - [legs[k][2] for k, _ in done]
        ends[:, self.state_index["x_C"]] = 0.0
        for (k, run), x_next, moved in zip(done, ends, travel):
            deflection = max(self._deflection(legs[k][0].x), self._deflection(run.x))
            out[k] = ((None, "forward speed") if moved <= 0 else (None, "hip deflection")
                      if deflection > self.hip_limit else ((x_next, run.mode_final), None))
        return out

    def _deflection(self, x: np.ndarray) -> float:
        return float(np.abs(self.hip_offset + x[:, self.state_index["theta1"]]
                            - x[:, self.state_index["theta2"]]).max())

    def hops(self, starts: list[tuple[np.ndarray, str]], draws: list[float]
             ) -> list[tuple[tuple[np.ndarray, str] | None, str | None]]:
        """Whole hops from (state, mode) each with its draw, as two batches of runs: ((next state, its mode),
        None) or (None, the failure) each."""
        legs = self.to_apex(starts)
        out: list = [(None, leg) if isinstance(leg, str) else None for leg in legs]
        going = [k for k, leg in enumerate(legs) if not isinstance(leg, str)]
        coms = self.com([starts[k][0] for k in going])
        for k, end in zip(going, self.finish([(legs[k], draws[k], com) for k, com in zip(going, coms)])):
            out[k] = end
        return out

    def draw(self, rng: np.random.Generator) -> float:
        """One draw of the ground: Δh [m] or μ."""
        return self.nominal * (self.ground.kind == "friction") + rng.normal(0.0, self.ground.sigma)


def _draw_cells(limit: float, nodes: int, sigma: float, centre: float) -> tuple[np.ndarray, np.ndarray]:
    """Draws at the centroids of ``nodes`` equal-probability cells of N(centre, σ²) below centre + σ·limit, and
    each cell's probability."""
    from scipy.stats import (
        norm,  # here, not at the top: SciPy is most of the command line's start-up
    )
    mass = float(norm.cdf(limit))
    edges = norm.ppf(mass * np.arange(nodes + 1) / nodes)
    density = norm.pdf(edges)
    cell = mass / nodes
    return centre + sigma * (density[:-1] - density[1:]) / cell, np.full(nodes, cell)


class _Whitening:
    """The chain's coordinates (module docs): u = L⁻¹(r − r*), L Lᵀ the covariance of the section states of a
    pilot simulation on the same ground (restarted from the gait at each failure)."""

    def __init__(self, hops: Hops, pilot: int, seed: int):
        rng = np.random.default_rng(seed)
        x, mode, states = hops.start, "roll", []
        for _ in range(pilot):
            end, failure = hops.hops([(x, mode)], [hops.draw(rng)])[0]
            x, mode = (hops.start, "roll") if failure is not None else end
            if failure is None:
                states.append(x[hops.roll])
        self.centre = hops.start[hops.roll]
        if len(states) < 2 * len(ROLL_STATES):
            raise RuntimeError(f"the pilot simulation fails too often to scale the chain ({len(states)} of {pilot} "
                               "hops survive): the ground is too rough for this gait")
        covariance = np.cov(np.array(states).T)
        covariance += 1e-12 * np.trace(covariance) * np.eye(len(ROLL_STATES))
        self.whiten = np.linalg.cholesky(covariance)


def chain_mfpt(model: CargoModel, orbit: ShootingResult, ground: RoughGround, options: ChainOptions | None = None
               ) -> dict:
    """The chain's record (module docs): ``mfpt`` from the gait, ``system_mfpt``, the grid and what it met."""
    import scipy.sparse
    import scipy.sparse.linalg
    options = options or ChainOptions()
    hops = Hops(model, orbit, ground)
    linear = _Whitening(hops, options.pilot, options.seed)
    n, reach = options.points, options.reach
    axis = np.linspace(-reach, reach, n)
    step = axis[1] - axis[0]
    lattice = np.array(list(itertools.product(range(n), repeat=len(ROLL_STATES))))
    grid = axis[lattice]
    inside = np.sum(grid**2, axis=1) <= reach**2 * (1 + 1e-12)
    grid, lattice = grid[inside], lattice[inside]
    where = {tuple(k): i for i, k in enumerate(lattice)}

    def nearest(u: np.ndarray) -> int:
        radius = float(np.linalg.norm(u))
        u = u * (reach / radius) if radius > reach else u
        key = tuple(np.clip(np.rint((u + reach) / step).astype(int), 0, n - 1))
        found = where.get(key)
        return found if found is not None else int(np.argmin(np.sum((grid - u) ** 2, axis=1)))

    size = len(grid)
    rows, columns, values = [], [], []
    failure = np.zeros(size)
    met: dict[str, int] = {}
    left_roll = 0
    for chunk in range(0, size, CHAIN_BATCH):  # the grid states' hops in batches of runs
        indices = range(chunk, min(size, chunk + CHAIN_BATCH))
        states = [hops.rolling(linear.centre + linear.whiten @ grid[i]) for i in indices]
        coms = hops.com(states)
        seconds = []  # (grid state, draw's probability) of each second leg, and the leg's arguments
        for i, leg, com in zip(indices, hops.to_apex([(x, "roll") for x in states]), coms):
            if isinstance(leg, str):
                failure[i], met[leg] = 1.0, met.get(leg, 0) + 1
                continue
            limit = hops.clearance(leg) / ground.sigma if ground.kind == "height" else math.inf
            draws, probability = _draw_cells(limit, options.nodes, ground.sigma,
                                             hops.nominal * (ground.kind == "friction"))
            failure[i] += 1.0 - probability.sum()
            seconds += [((i, chance), (leg, float(draw), com)) for draw, chance in zip(draws, probability)]
        for ((i, chance), _), (end, reason) in zip(seconds, hops.finish([leg for _, leg in seconds])):
            if reason is not None:
                failure[i] += chance
                met[reason] = met.get(reason, 0) + 1
                continue
            left_roll += end[1] != "roll"
            rows.append(i)
            columns.append(nearest(np.linalg.solve(linear.whiten, end[0][hops.roll] - linear.centre)))
            values.append(chance)
    import scipy.sparse.csgraph
    transitions = scipy.sparse.csr_matrix((values, (rows, columns)), shape=(size, size))
    centre = int(np.argmin(np.sum(grid**2, axis=1)))
    reached = np.sort(scipy.sparse.csgraph.breadth_first_order(transitions, centre, return_predecessors=False))
    transitions = transitions[reached][:, reached]
    start = int(np.searchsorted(reached, centre))
    times = scipy.sparse.linalg.spsolve(scipy.sparse.identity(len(reached), format="csc") - transitions.tocsc(),
                                        np.ones(len(reached)))
    largest = (scipy.sparse.linalg.eigs(transitions, k=1, which="LM", return_eigenvectors=False)[0].real
               if len(reached) > 2 else float(transitions.max()))
    finite = bool(np.all(np.isfinite(times)) and largest < 1)
    return {"mfpt": float(times[start]) if finite else math.inf,
            "system_mfpt": float(1.0 / (1.0 - largest)) if finite else math.inf,
            "status": "solved" if finite else "a closed set of states without failure is reachable: the MFPT is "
                                              "unbounded",
            "states": size, "reached": len(reached), "points": n, "reach": reach, "nodes": options.nodes,
            "hops_simulated": size * (1 + options.nodes), "failures_met": met, "left_roll": int(left_roll),
            "failure_per_hop_at_gait": float(failure[centre])}


def monte_carlo_mfpt(model: CargoModel, orbit: ShootingResult, ground: RoughGround, runs: int = 200,
                     max_hops: int = 5000, seed: int = 1) -> dict:
    """The Monte Carlo record (module docs): mean hops to failure, its 95 % interval, failures by reason."""
    hops = Hops(model, orbit, ground)
    generators = [np.random.default_rng(stream) for stream in np.random.SeedSequence(seed).spawn(runs)]
    at, counts, reasons, censored = [(hops.start, "roll")] * runs, [0] * runs, {}, 0
    going = list(range(runs))
    while going:  # every run still going hops once, the hops as one batch
        draws = [hops.draw(generators[k]) for k in going]
        ends = hops.hops([at[k] for k in going], draws)
        still = []
        for k, (end, failure) in zip(going, ends):
            counts[k] += 1
            if failure is not None:
                reasons[failure] = reasons.get(failure, 0) + 1
            elif counts[k] >= max_hops:
                censored += 1
            else:
                at[k] = end
                still.append(k)
        going = still
    counts = np.array(counts, float)
    mean, half = float(counts.mean()), 1.96 * float(counts.std(ddof=1)) / math.sqrt(runs)
    return {"mfpt": mean, "ci95": [mean - half, mean + half], "runs": runs, "censored": censored,
            "max_hops": max_hops, "failures": reasons, "seed": seed}


def rough_ground(model: CargoModel, orbit: ShootingResult, ground: RoughGround, runs: int = 200,
                 options: ChainOptions | None = None) -> dict:
    """The chain's MFPT and its Monte Carlo check on the same ground: both records and whether the chain's value
    lies in the Monte Carlo interval."""
    chain = chain_mfpt(model, orbit, ground, options)
    record = {"kind": ground.kind, "sigma": ground.sigma, "unit": KINDS[ground.kind][1], "chain": chain}
    if runs:
        check = monte_carlo_mfpt(model, orbit, ground, runs)
        record["monte_carlo"] = check
        record["chain_within_ci"] = bool(check["ci95"][0] <= chain["mfpt"] <= check["ci95"][1])
    return record
