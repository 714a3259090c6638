"""One periodic gait's unknowns and constraints, added to an :class:`~cargo_opt.optimisation.nlp_layout.NlpLayout`.

The minimum-TCOT NLP of one payload is one :class:`GaitBlocks` and its
TCOT; a co-design NLP is one per payload, sharing the design parameters.
What the blocks are (the module docs of :mod:`cargo_opt.optimisation.min_tcot`
say why):

Unknowns (in this order, tagged with the gait)
    the multiple-shooting unknowns z of
    :class:`~cargo_opt.hybrid.shooting.ShootingProblem` (node states, segment
    durations, shift along the translation coordinate) over the fixed mode
    sequence of a settled gait, the free actuation parameters a (named
    entries), one *apex offset* δ_k [s] per flight segment k, and per node
    interval the integrals of the robot's cost of transport (its supplied
    energy e_{j,i} [J]) and of each of its period-mean limits (Cargo: the
    current charge q_{j,i} [A s]).

Constraints (in this order)
    the shooting residual c(z, p) = 0; per segment, every guard stays on its
    armed side at the interior nodes (each scaled by its largest magnitude
    on the guess), each of the robot's path limits at every node
    (:class:`~cargo_opt.robots.interface.NamedLimit`, normalised to ±1: Cargo's
    motor speed and hip deflection), the node quadratures' definitions; the
    outcome rows at every event with cases; each period-mean limit (Cargo's
    cycle-mean current); positive speed; per flight segment the apex (the
    robot's apex state, Cargo's ẏ_C, = 0), the hop height (its clearance at
    the apex) and the apex inside the segment; the stability margin when
    asked for.

The parameter vector p of the gait is p0 with the free actuation entries
replaced by a and the entries named in ``shared`` by the given expressions
(design unknowns, or NLP parameters θ for sensitivities): the node flows
integrate the sensitivities of exactly these entries.
"""

from __future__ import annotations

import dataclasses
import re

import casadi as ca
import numpy as np

from cargo_opt.hybrid.shooting import OrbitGuess, ShootingProblem
from cargo_opt.optimisation.nlp_layout import ConstraintKind as C, NlpLayout, VariableKind as V
from cargo_opt.optimisation.options import MinTcotOptions
from cargo_opt.optimisation.stability_margin import StabilityMargin
from cargo_opt.robots.interface import LimitKind, RobotModel


class GaitBlocks:
    """The blocks of one periodic gait (see the module docs); ``tcot``, ``period``, ``shift`` as expressions.

    ``gait`` tags every block (e.g. ``"100 kg"``); ``shared`` {parameter
    name: MX} the entries of p that other parts of the NLP own.
    """

    def __init__(self, layout: NlpLayout, model: RobotModel, guess: OrbitGuess, p0: np.ndarray,
                 options: MinTcotOptions, gait: str, shared: dict[str, ca.MX] | None = None):
        self.layout, self.model, self.options, self.gait = layout, model, options, gait
        self.system = model.system
        self.p0 = np.asarray(p0, float)
        self.shared = dict(shared or {})
        names = model.parameter_names
        self.free = options.free_parameters(model)
        actuated = model.actuator.parameters
        unknown = [n for n in self.free if n not in actuated]
        if unknown:
            raise ValueError(f"free parameters {unknown} are not actuation parameters ({', '.join(actuated)})")
        missing = [n for n in self.shared if n not in names or n in self.free]
        if missing:
            raise ValueError(f"shared parameters {missing} are not model parameters outside the free actuation "
                             f"({', '.join(n for n in names if n not in self.free)})")
        self.free_index = [names.index(n) for n in self.free]
        self.shooting = ShootingProblem(self.system, guess, self.p0, self.system.translation_invariant,
                                        options.shooting_options(model, tuple(self.shared)))
        seq = self.shooting.sequence
        self.flights = [j for j, mode in enumerate(seq.modes) if mode == model.flight.mode]
        if not self.flights:
            raise ValueError(f"the mode sequence has no flight segment, so no hop height: {seq.describe()}")
        self.nz = self.shooting.layout.size
        #: the hop-height row is (clearance − h_min) / hop_scale, relative like the normalised limits [m]
        self.hop_scale = max(options.min_hop_height, 1e-3)
        self._build()

    def tags(self, **more) -> dict:
        return {"gait": self.gait, **more}

    def p_of(self, a: ca.MX) -> ca.MX:
        """The full parameter vector with the free actuation entries a and the shared entries."""
        names = self.model.parameter_names
        entries = [ca.MX(float(v)) for v in self.p0]
        for k, index in enumerate(self.free_index):
            entries[index] = a[k]
        for name, expr in self.shared.items():
            entries[names.index(name)] = expr
        return ca.vertcat(*entries)

    # -- building

    def _build(self) -> None:
        sh, lay, system, model, layout = self.shooting, self.shooting.layout, self.system, self.model, self.layout
        seq, opts, n = sh.sequence, self.options, self.shooting.layout.nodes
        qnames = system.quadrature_names
        path_limits = [lim for lim in model.limits if lim.kind is LimitKind.PATH]
        mean_limits = [lim for lim in model.limits if lim.kind is LimitKind.MEAN]
        #: the quadratures summed per node interval: the cost's energy, then each mean limit's
        picked = [qnames.index(name) for name in
                  (model.cost_of_transport.energy, *(lim.quadrature for lim in mean_limits))]
        width = len(picked)
        lower_z = np.full(self.nz, -np.inf)
        lower_z[lay.durations] = 0.0
        z = layout.add_variable(V.SHOOTING, sh.z0, lower_z, np.inf, **self.tags())
        a = layout.add_variable(V.ACTUATION, self.p0[self.free_index], *self.actuation_bounds(), entries=self.free,
                                **self.tags())
        apex = layout.add_variable(V.APEX_OFFSET, [self._apex_guess(j) for j in self.flights], 0.0, np.inf,
                                   **self.tags())
        aux = layout.add_variable(V.NODE_QUADRATURE, self._quadrature_guess(picked), **self.tags())
        self.z, self.a = z, a
        p = self.p = self.p_of(a)
        h = z[lay.durations]
        shift = z[lay.shift][0]
        self.period = period = sh.period(p)
        starts = sh.section_time(p) + ca.vertcat(0, ca.cumsum(h))
        energy = ca.sum1(aux[0::width])
        self.shift = shift
        self.tcot = energy / (model.cost_of_transport.weight(p) * shift)

        # the shooting residual, inlined so that its integrator calls are shared (cse) with the ones below
        layout.add_constraint(C.SHOOTING, sh.residual.call([z, p], True, False)[0], 0.0, 0.0, **self.tags())
        nodes0 = sh.z0[:lay.durations.start].reshape(lay.segments, lay.nodes, lay.nx)
        taus0 = sh.node_times(sh.z0[lay.durations], self.p0)
        quadrature_rows = []
        for j, mode in enumerate(seq.modes):
            tags = self.tags(mode=mode, segment=j)
            tau = [starts[j] + i * h[j] / n for i in range(n)]
            firing = seq.transitions[j].guard_index if j < len(seq.transitions) else None
            for gi, guard in enumerate(system.modes[mode].guards):
                if n < 2:
                    break
                sign = -guard.direction if guard.direction else 1.0
                scale = max(1e-6, max(abs(float(guard.function(taus0[j, i], nodes0[j, i], self.p0)))
                                      for i in range(1, n)))
                expr = ca.vertcat(*[sign * guard.function(tau[i], z[lay.node(j, i)], p) / scale for i in range(1, n)])
                kind = C.FIRING_GUARD if gi == firing else C.GUARD
                what = "firing guard" if gi == firing else "guard"
                layout.add_constraint(kind, expr, 0.0, np.inf,
                                      label=f"{what} {guard.kind} stays armed in segment {j} ({mode})", **tags)
            for limit in path_limits:
                values = ca.vertcat(*[limit.value(tau[i], z[lay.node(j, i)], p) for i in range(n)])
                layout.add_constraint(C.PATH_LIMIT, (values - limit.reference) / limit.bound, -1.0, 1.0,
                                      label=f"{limit.label} limit in segment {j}", limit=limit.name, **tags)
            step = sh.flows.step(mode)
            for i in range(n):
                qf = step(x0=z[lay.node(j, i)], p=ca.vertcat(p, tau[i], h[j] / n))["qf"]
                k = width * (j * n + i)
                quadrature_rows.append(aux[k:k + width] - qf[picked])
        layout.add_constraint(C.NODE_QUADRATURE, ca.vertcat(*quadrature_rows), 0.0, 0.0,
                              label="node quadratures (" + ", ".join(qnames[i].replace("_", " ") for i in picked) + ")",
                              **self.tags())
        self._add_outcomes(z, p, starts, h)
        for k, limit in enumerate(mean_limits, 1):
            integral = ca.sum1(aux[k::width])
            layout.add_constraint(C.MEAN_LIMIT, integral / period / limit.bound, -np.inf, 1.0,
                                  label=f"{limit.label} limit", limit=limit.name, **self.tags())
        layout.add_constraint(C.SPEED, shift - opts.min_speed * period, 0.0, np.inf, **self.tags())
        flight = model.flight
        vertical = system.state_names.index(flight.apex_state)
        for k, j in enumerate(self.flights):
            tags = self.tags(mode=flight.mode, segment=j)
            x_apex = sh.flows.step(flight.mode)(x0=z[lay.node(j, 0)], p=ca.vertcat(p, starts[j], apex[k]))["xf"]
            gap = flight.clearance(starts[j] + apex[k], x_apex, p)
            layout.add_constraint(C.APEX, x_apex[vertical], 0.0, 0.0,
                                  label=f"apex of flight segment {j} (vertical foot velocity 0)", **tags)
            layout.add_constraint(C.HOP_HEIGHT, (gap - opts.min_hop_height) / self.hop_scale, 0.0, np.inf,
                                  label=f"hop height (apex clearance, flight segment {j})", **tags)
            layout.add_constraint(C.APEX_INSIDE, h[j] - apex[k], 0.0, np.inf,
                                  label=f"apex inside flight segment {j}", **tags)
        self.stability = None
        if opts.max_spectral_radius is not None:
            names = self.model.parameter_names
            varying = ca.vertcat(z, a, *self.shared.values())
            index = self.free_index + [names.index(name) for name in self.shared]
            self.stability = StabilityMargin(sh, self.p0, index, slice(self.nz, varying.numel()), varying.numel(),
                                             "spectral_radius_" + re.sub(r"\W+", "_", self.gait).strip("_"))
            layout.add_constraint(C.STABILITY, self.stability.function(varying), -np.inf, opts.max_spectral_radius,
                                  label="stability margin (spectral radius of the monodromy)", **self.tags())

    def _add_outcomes(self, z, p, starts, h) -> None:
        """Admissibility of the taken outcome, inadmissibility of the earlier ones, at every event with cases."""
        sh, lay, system = self.shooting, self.shooting.layout, self.system
        seq, n = sh.sequence, lay.nodes
        for j, transition in enumerate(seq.transitions):
            guard = system.modes[seq.modes[j]].guards[transition.guard_index]
            taken = seq.outcome_index(system, j)
            cases = [(i, o) for i, o in enumerate(guard.outcomes[:taken + 1]) if o.admissible is not None]
            if not cases:
                continue
            step = sh.flows.step(seq.modes[j])
            tau = starts[j] + (n - 1) * h[j] / n
            x_end = step(x0=z[lay.node(j, n - 1)], p=ca.vertcat(p, tau, h[j] / n))["xf"]
            x_end0 = np.asarray(step(x0=sh.z0[lay.node(j, n - 1)], p=np.concatenate(
                [self.p0, [float(sh.node_times(sh.z0[lay.durations], self.p0)[j, n - 1]),
                           sh.z0[lay.durations][j] / n]]))["xf"]).ravel()
            t_event0 = float(sh.section_time(self.p0) + np.sum(sh.z0[lay.durations][:j + 1]))
            for index, outcome in cases:
                values0 = np.asarray(outcome.admissible(t_event0, x_end0, self.p0)).ravel()
                scale = max(1e-6, float(np.max(np.abs(values0))))
                expr = outcome.admissible(starts[j + 1], x_end, p) / scale
                label = outcome.name
                tags = self.tags(mode=seq.modes[j], segment=j)
                if index == taken:
                    self.layout.add_constraint(C.OUTCOME_TAKEN, expr, 0.0, np.inf,
                                               label=f"outcome {label} admissible at event {j} ({transition.kind})",
                                               **tags)
                else:
                    k = int(np.argmin(values0))
                    self.layout.add_constraint(C.OUTCOME_EXCLUDED, expr[k], -np.inf, 0.0,
                                               label=f"outcome {label} inadmissible at event {j} ({transition.kind})",
                                               **tags)

    # -- the guess and the bounds

    def _quadrature_guess(self, picked: list[int]) -> np.ndarray:
        """Each node interval's picked quadratures integrated on the guess."""
        sh, lay = self.shooting, self.shooting.layout
        z0 = sh.z0
        nodes0 = z0[:lay.durations.start].reshape(lay.segments, lay.nodes, lay.nx)
        taus0, h0 = sh.node_times(z0[lay.durations], self.p0), z0[lay.durations] / lay.nodes
        return np.concatenate([np.asarray(sh.flows.step(mode)(x0=nodes0[j, i], p=np.concatenate(
            [self.p0, [taus0[j, i], h0[j]]]))["qf"]).ravel()[picked]
            for j, mode in enumerate(sh.sequence.modes) for i in range(lay.nodes)])

    def move_to(self, p0: np.ndarray) -> None:
        """Solve from now on at p0's values of the shared entries that are NLP parameters θ (e.g. the payload of a
        continuation), the free actuation's default bounds following them (the frequency window around f_nat)."""
        names = self.model.parameter_names
        theta = {name: float(p0[names.index(name)]) for name in self.layout.parameter_names if name in self.shared}
        moved = self.p0.copy()  # not in place: p0 may be the caller's array
        for name, value in theta.items():
            moved[names.index(name)] = value
        self.p0 = moved
        self.layout.set_parameters(theta)
        self.layout.set_variable_bounds(V.ACTUATION, *self.actuation_bounds(), **self.tags())

    def actuation_bounds(self) -> tuple[list[float], list[float]]:
        """The free actuation's lower and upper bounds in ``free``'s order (:meth:`default_bounds`; none where it
        names none)."""
        defaults = self.default_bounds()
        bounds = [defaults.get(name, (-np.inf, np.inf)) for name in self.free]
        return [b[0] for b in bounds], [b[1] for b in bounds]

    def default_bounds(self) -> dict[str, tuple[float, float]]:
        """Bounds of the free actuation: an amplitude ≥ 0, the frequency within the robot's natural frequency (at
        p0) ± the half width, the options' own."""
        f_nat = self.model.natural_frequency(self.p0)
        half = self.options.frequency_half_width
        frequency = self.model.actuator.frequency
        bounds = {"amplitude": (0.0, np.inf), frequency: (max(0.05, f_nat - half), f_nat + half)}
        bounds.update({name: (low, high) for name, low, high in self.options.bounds})
        return bounds

    def _apex_guess(self, j: int) -> float:
        """Time after the flight segment's start [s] of its highest node on the guess."""
        sh, lay = self.shooting, self.shooting.layout
        nodes = sh.z0[:lay.durations.start].reshape(lay.segments, lay.nodes, lay.nx)[j]
        h = sh.z0[lay.durations][j]
        sampler = sh.flows.sampler(self.model.flight.mode, 50)
        tau = float(sh.node_times(sh.z0[lay.durations], self.p0)[j, 0])
        x = np.asarray(sampler(x0=nodes[0], p=np.concatenate([self.p0, [tau, h]]))["xf"])
        clearance = np.array([float(self.model.flight.clearance(tau + h * (k + 1) / 50, x[:, k], self.p0))
                              for k in range(x.shape[1])])
        return float(h * (1 + int(np.argmax(clearance))) / 50)

    # -- reading a solution

    def parameters_at(self, w: np.ndarray, shared: dict[str, float] | None = None) -> np.ndarray:
        """The gait's full parameter vector at the NLP point w (with the shared entries' values)."""
        names = self.model.parameter_names
        p = self.p0.copy()
        p[self.free_index] = self.layout.of(w, V.ACTUATION, gait=self.gait)
        for name, value in (shared or {}).items():
            p[names.index(name)] = value
        return p

    def actuation_at(self, w: np.ndarray) -> dict[str, float]:
        """The free actuation {name: value} at w."""
        return dict(zip(self.free, map(float, self.layout.of(w, V.ACTUATION, gait=self.gait))))

    def orbit_guess_at(self, w: np.ndarray, p: np.ndarray) -> OrbitGuess:
        """The gait's orbit at w as a guess for the shooting solver at the parameters p."""
        sh = self.shooting
        parts = sh.unpack(self.layout.of(w, V.SHOOTING, gait=self.gait))
        period = float(sh.period(p))
        seq = dataclasses.replace(sh.sequence, forcing_period=period / sh.sequence.periods)
        return OrbitGuess(seq, float(sh.section_time(p)), parts["nodes"][:, 0, :], parts["durations"])
