"""The CVODES loop: event-driven simulation by CVODES windows driven from Python (methods "adams", "bdf").

The simulator's method without a C compiler (``CARGO_OPT_JIT=0``), and for
stiff flows (``"bdf"``); the compiled driver (:mod:`cargo_opt.hybrid.compiled`)
follows the same rules in C.

* **Flow.** Each mode's vector field is integrated by CVODES with adaptive
  error control (``rtol``/``atol``, on the state and, by CVODES' separate
  quadrature error test, on the quadratures). One integrator call covers a
  *window* of N = points_per_window equal intervals. Time is scaled,
  dx/dσ = h·f(t_s + h·σ, x, p) for σ ∈ [0, N], so that the window start
  t_s [s] and the interval h [s] are plain parameters and one integrator per
  mode serves every window and every location trial; the integrators are
  built on first use and kept by :class:`~cargo_opt.hybrid.simulation.functions.CvodesFunctions`, and called through
  CasADi's buffer interface. CVODES restarts at every call, so fewer, longer
  calls are both faster and more accurate: the first window of a segment
  reaches about 1.1× the mode's last duration (where the event is expected;
  on an output lattice, rounded up to whole lattice intervals that divide
  N), then windows double while nothing happens, up to ``window``.
* **Compiled evaluation.** The right-hand sides, guards and outcome maps of
  a system whose expressions are large (Cargo's) are compiled to
  machine code by gcc and cached on disk across processes
  (:mod:`cargo_opt.hybrid.jit`; see ``CvodesFunctions`` for ``jit``); the
  results are the same floating-point numbers as with CasADi's virtual
  machine.
* **Detection.** The guards of the current mode are evaluated on the whole
  window grid by one mapped CasADi Function call and tested at once in numpy:
  a crossing in a guard's direction between two grid points, or a possible
  dip below zero between two positive grid values (a crossing and re-crossing
  inside one interval), which is checked with the cubic Hermite interpolant
  and confirmed by integrating to its minimum. Guard rates along the flow
  (``HybridSystem.guard_rate``; for force guards far costlier than the values)
  are evaluated only at the few points that need them.
* **Location.** The first crossing is located by safeguarded Newton
  iterations (first guess: the root of the cubic Hermite interpolant of the
  guard on the interval; then Newton with the guard rate, bisection when
  Newton leaves the bracket or stalls), each trial integrating from the last
  grid point, to within ``event_time_tol`` [s]. A final Newton correction
  shorter than 1/1000 of a grid interval is taken by one Runge–Kutta step
  instead of a new integration, so an event usually costs one trial.
* **Jump.** The first admissible outcome is taken, by the rule of
  :meth:`HybridSystem.select_outcome`, from one evaluation of all outcomes'
  admissibility vectors and resets (``CvodesFunctions.outcomes``); its reset
  gives the new state, and the new mode is entered (see
  :func:`~cargo_opt.hybrid.simulation.rules.entry_rule` for which guards
  fire at once on entry).
* **Termination.** ``t_final`` reached, or ``max_events``, or Zeno
  (``zeno_events`` events within ``zeno_window`` seconds), or an integrator
  failure that shorter windows do not cure, or no admissible outcome: the run
  stops with a status and a message naming time and mode, and returns
  everything computed so far.
"""

from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from cargo_opt.hybrid.casadi_errors import last_line
from cargo_opt.hybrid.simulation.hermite import dip_suspects, hermite_dip, hermite_root
from cargo_opt.hybrid.simulation.results import COMPLETED, Event, Segment, SimulationResult
from cargo_opt.hybrid.simulation.rules import RunSettings, Stop, choose_outcome, entry_rule, is_zeno, zeno_message

if TYPE_CHECKING:
    from cargo_opt.hybrid.simulation.simulator import Simulator


@dataclass(frozen=True)
class Point:
    """A state on the current segment: time [s], state, segment quadratures, guard values and rates.

    ``r`` is None until the rates are needed (they can cost far more than the values).
    """

    t: float
    x: np.ndarray
    q: np.ndarray
    g: np.ndarray
    r: np.ndarray | None


class CvodesRun:
    """State and logs of one simulation run (see the module docstring for the algorithm).

    Guards are handled through their oriented values w = orientation·g, armed
    and grazing as :mod:`~cargo_opt.hybrid.simulation.rules` states.
    """

    #: Failing windows are retried 8× shorter down to this many event tolerances.
    MIN_FAILING_WINDOW = 100
    #: First window of a segment: this times the mode's last duration (clamped to [window/16, window]).
    LENGTH_FACTOR = 1.1

    def __init__(self, sim: Simulator, grid, settings: RunSettings, p: np.ndarray):
        self.sim, self.system, self.grid, self.settings, self.p = sim, sim.system, grid, settings, p
        self.functions = sim.functions
        self.nq = len(self.system.quadrature_names)
        self.pz = np.concatenate([p, [0.0, 0.0]])  # integrator parameters: p, t_s, h
        self.out_t, self.out_x, self.out_mode, self.out_q = [], [], [], []
        self.events: list[Event] = []
        self.segments: list[Segment] = []
        self.recent_events: deque[float] = deque(maxlen=max(1, settings.zeno_events))
        self.q_done = np.zeros(self.nq)  # quadratures of the completed segments
        self.durations: dict[str, float] = {}  # last duration [s] of each mode, to size windows
        self.stats = {"windows": 0, "location_steps": 0, "retries": 0}

    # -- driver

    def execute(self, t0: float, x0: np.ndarray, mode: str, t_final: float) -> SimulationResult:
        """Run to t_final or to the first stop; always returns a result."""
        wall = time.perf_counter()
        status, message = COMPLETED, f"reached t_final = {t_final:.12g} s"
        try:
            self._cascade(self._begin(mode, t0, x0))
            while self.point.t < t_final:
                self._advance()
        except Stop as stop:
            status, message = stop.status, str(stop)
        self._close_segment()
        self.stats.update(events=len(self.events), wall_time=time.perf_counter() - wall,
                          integrator_calls=self.stats["windows"] + self.stats["location_steps"])
        return self._result(status, message)

    def _advance(self):
        """Integrate one window; accept it up to its first event and apply that event."""
        start = self.point
        window, X, Q, G = self._integrate_window(start)
        Q = start.q[:, None] + Q
        hit = self._first_crossing(start, window.times, X, Q, G)
        accepted = window.n if hit is None else hit[0]
        self._record(window.times[:accepted], X[:, :accepted], Q[:, :accepted], window.output[:accepted])
        if hit is None:
            self.point = Point(window.times[-1], X[:, -1], Q[:, -1], G[:, -1], None)
            self._accept_guards(G)
            span = window.times[-1] - start.t  # shorter than asked when aligning to the output grid
            remaining = self.length - span  # of the stretch asked for (where the event is expected)
            self.length = min(self.settings.window, remaining if remaining > 0.05 * span else 2 * span)
            return
        _, left, candidates = hit
        self.point = left  # the last accepted point, should the location fail
        point, index = self._locate_first(left, candidates)
        if self.grid.records_events:
            self._record([point.t], point.x[:, None], point.q[:, None], [True])
        self._cascade(index, point)

    # -- integration

    def _integrate_window(self, start: Point):
        """(window, X, Q, G) of the next window, 8× shorter after each integrator failure.

        A mode's flow may be singular beyond its own guards (a slip mode past
        liftoff, say), where a window would otherwise fail before the event
        that ends the mode is seen. The run stops once a window shorter than
        MIN_FAILING_WINDOW event tolerances fails: the flow itself is singular
        there, as close as that.
        """
        length, retry = self.length, False
        while True:
            window = self.grid.next_window(start.t, length, at_most=retry)
            span = window.times[-1] - start.t
            try:
                X, Q = self._integrate(start, window.h, window.n)
            except Stop:
                if span <= self.MIN_FAILING_WINDOW * self.settings.event_time_tol:
                    raise
                self.stats["retries"] += 1
                length, retry = span / 8, True
                continue
            self.stats["windows"] += 1
            G = self.functions.evaluator("guards", self.mode, window.n)(window.times, X, self.p)[0]
            return window, X, Q, G

    def _integrate(self, start: Point, h: float, n: int):
        """States X (nx × n) and quadratures Q since start (nq × n) at start.t + k·h [s], k = 1..n.

        The integrator is called on its own, not inside an MX Function with
        the guards, because CasADi prints the inputs of a failing nested call
        to stderr, which would be noise for the failures that retries with
        shorter windows expect.
        """
        self.pz[-2:] = start.t, h
        try:
            X, Q = self.functions.evaluator("flow", self.mode, n)(start.x, self.pz)
        except RuntimeError as err:
            reason = last_line(err)
            hint = " (if the flow is stiff, try method='bdf')" if self.sim.method == "adams" else ""
            end = start.t + n * h
            raise Stop("integrator_failure", f"integrator failed in mode {self.mode!r} on [{start.t:.12g}, "
                                              f"{end:.12g}] s: {reason}{hint}") from None
        return X, Q if Q.size else np.zeros((self.nq, X.shape[1]))

    def _step_to(self, start: Point, t: float) -> Point:
        """The point at time ``t`` [s] > start.t, with guard rates, integrating from ``start``."""
        self.stats["location_steps"] += 1
        X, Q = self._integrate(start, t - start.t, 1)  # one interval: only its end is needed
        g, r = self.functions.evaluator("guards", self.mode, rates=True)(t, X[:, -1], self.p)
        return Point(t, X[:, -1], start.q + Q[:, -1], g.ravel(), r.ravel())

    def _nudge(self, point: Point, t: float) -> Point:
        """The point moved along the flow to time ``t`` [s] (close to point.t) by one Runge–Kutta step."""
        x, dq = self.functions.evaluator("nudge", self.mode)(point.t, point.x, self.p, t - point.t)
        g = self.functions.evaluator("guards", self.mode)(t, x, self.p)[0]
        return Point(t, x.ravel(), point.q + dq.ravel(), g.ravel(), None)

    def _with_rates(self, *points: Point) -> list[Point]:
        """The points with their guard rates, evaluated in one call for those that lack them."""
        missing = [k for k, pt in enumerate(points) if pt.r is None]
        if not missing:
            return list(points)
        fun = self.functions.evaluator("guards", self.mode, len(missing), rates=True)
        rates = fun([points[k].t for k in missing], np.column_stack([points[k].x for k in missing]), self.p)[1]
        points = list(points)
        for column, k in enumerate(missing):
            pt = points[k]
            points[k] = Point(pt.t, pt.x, pt.q, pt.g, rates[:, column])
        return points

    # -- segments, mode entry and jumps

    def _w(self, values: np.ndarray) -> np.ndarray:
        """Guard values (one row per guard) oriented to fire when going from > 0 to ≤ 0."""
        return self.orientation[:, None] * values if values.ndim == 2 else self.orientation * values

    def _begin(self, mode: str, t: float, x: np.ndarray) -> int | None:
        """Open a segment in ``mode`` at (t, x); return the guard that fires at once, if any (the entry rule)."""
        self.mode = mode
        g, r = (v.ravel() for v in self.functions.evaluator("guards", mode, 1, rates=True)(t, x, self.p))
        self.point = Point(t, x, np.zeros(self.nq), g, r)
        self.segment_start = (t, x)
        window = self.settings.window
        expected = self.LENGTH_FACTOR * self.durations.get(mode, window)
        self.length = min(window, max(window / 16, expected))
        if self.grid.records_start(t):
            self._record([t], x[:, None], np.zeros((self.nq, 1)), [True])
        entry = entry_rule(g, r, self.functions.directions(mode)[1], 10 * self.settings.event_time_tol,
                           self.settings.guard_zero_tol)
        self.orientation, self.two_sided = entry.orientation, entry.two_sided
        self.armed, self.grazing = entry.armed, entry.grazing
        self.grazing_offset = entry.offset
        self.offset = self.grazing_offset  # added to w for detection (not location)
        self.grazing_exit = np.full(g.size, np.iinfo(np.int64).max)  # see _detection_w
        return entry.fire

    def _cascade(self, index: int | None, point: Point | None = None):
        """Apply guard ``index``'s event at ``point`` (default: the current point), then any it triggers."""
        while index is not None:
            index = self._apply(index, self.point if point is None else point)
            point = None

    def _apply(self, index: int, point: Point) -> int | None:
        """Close the segment at ``point``, apply guard ``index``'s outcome, open the next segment."""
        self.point = point
        guard = self.system.modes[self.mode].guards[index]
        outcome, x_plus = self._select_outcome(index, guard, point)
        self._close_segment()
        self.events.append(Event(point.t, guard.kind, index, self.mode, outcome.target,
                                 outcome.name, point.x, x_plus))
        fires = self._begin(outcome.target, point.t, x_plus)
        self._check_event_limits(point.t)
        return fires

    def _select_outcome(self, index: int, guard, point: Point):
        """(outcome, post-event state), see :func:`choose_outcome`."""
        return choose_outcome(self.functions, self.mode, index, point.t, point.x, self.p)

    def _check_event_limits(self, t: float):
        """Stop on Zeno (zeno_events events within zeno_window seconds) or after max_events."""
        recent = self.recent_events
        recent.append(t)
        if is_zeno(list(recent), self.settings.zeno_events, self.settings.zeno_window):
            raise Stop("zeno", zeno_message(list(recent), self.events[-1]))
        if len(self.events) >= self.settings.max_events:
            raise Stop("max_events", f"max_events = {self.settings.max_events} reached at t = {t:.12g} s")

    # -- detection and location

    def _first_crossing(self, start: Point, times: np.ndarray, X, Q, G):
        """(k, left point, [(guard, post-crossing point)]) for the first interval with a crossing, or None.

        Interval k runs from grid point k−1 (the window start for k = 0) to
        grid point k, so k also counts the grid points before it. A sign
        change in a guard's direction counts, and so does a dip below zero
        between two positive values: intervals next to a positive discrete
        minimum of a guard that is small against the neighbouring changes are
        tested with the cubic Hermite interpolant (which needs the rates at
        both ends), and a predicted dip is confirmed by integrating to it.
        """
        if G.shape[0] == 0:
            return None
        w = self._detection_w(np.hstack([start.g[:, None], G]))
        crossed = w[:, 1:] < 0  # an exact zero (a quantised gap, say) is a touch, not a crossing
        suspect = dip_suspects(w)
        if not (crossed.any() or suspect.any()):
            return None
        armed = np.logical_or.accumulate(np.hstack([self.armed[:, None], w[:, 1:] > 0]), axis=1)[:, :-1]
        crossed &= armed
        suspect &= armed
        if start.r is not None:  # known to rise at the start: no dip in the first interval
            suspect[:, 0] &= self.orientation * start.r < 0
        for k in np.flatnonzero((crossed | suspect).any(axis=0)):
            self.offset = np.where(k + 1 >= self.grazing_exit, 0.0, self.grazing_offset)
            left = start if k == 0 else Point(times[k - 1], X[:, k - 1], Q[:, k - 1], G[:, k - 1], None)
            right = Point(times[k], X[:, k], Q[:, k], G[:, k], None)
            left, right = self._with_rates(left, right)
            candidates = [(i, right) for i in np.flatnonzero(crossed[:, k])]
            for i in np.flatnonzero(suspect[:, k] & ~crossed[:, k]):
                probe = self._probe_dip(i, left, right)
                if probe is not None:
                    candidates.append((i, probe))
            if candidates:
                return k, left, candidates
        return None

    def _detection_w(self, raw: np.ndarray) -> np.ndarray:
        """Oriented guard values plus detection offsets on a window (guards × points, the first its start).

        A grazing guard keeps the offset ε (∞ if two-sided) up to the first
        point where it is past +ε (outside [−ε, ε] if two-sided, whose
        orientation is then the sign there); ``grazing_exit`` keeps that index
        (beyond the window while it is still grazing).
        """
        eps = self.settings.guard_zero_tol
        self.grazing_exit = np.full(raw.shape[0], raw.shape[1])
        w = self._w(raw) + self.grazing_offset[:, None]
        for i in np.flatnonzero(self.grazing):
            oriented = self.orientation[i] * raw[i]
            outside = np.flatnonzero(np.abs(oriented) > eps if self.two_sided[i] else oriented > eps)
            if outside.size:
                j = self.grazing_exit[i] = outside[0]
                if oriented[j] < 0:
                    self.orientation[i] = -self.orientation[i]
                w[i, j:] = self.orientation[i] * raw[i, j:]
        return w

    def _accept_guards(self, G: np.ndarray):
        """After an event-free window: arm the guards that were positive, end the grazing that ended."""
        left = self.grazing_exit <= G.shape[1]
        self.grazing &= ~left
        self.grazing_offset = np.where(left, 0.0, self.grazing_offset)
        self.offset = self.grazing_offset
        self.armed |= (self._w(G) > 0).any(axis=1)

    def _probe_dip(self, i: int, left: Point, right: Point) -> Point | None:
        """The point at the Hermite minimum of guard i between left and right if it is past zero there."""
        o, span = self.orientation[i], right.t - left.t
        offset = self.offset[i]
        theta = hermite_dip(o * left.g[i] + offset, o * right.g[i] + offset, o * left.r[i] * span,
                             o * right.r[i] * span)
        if theta is None:
            return None
        probe = self._step_to(left, left.t + theta * span)
        return probe if o * probe.g[i] + offset < 0 else None

    def _locate_first(self, left: Point, candidates):
        """(point, guard index) of the earliest located crossing among ``candidates``."""
        def chord_root(candidate):
            i, right = candidate
            w0, w1 = max(self._w(left.g)[i], 0.0), self._w(right.g)[i]
            return left.t + w0 * (right.t - left.t) / (w0 - w1) if w0 > w1 else right.t

        best = None
        for i, right in sorted(candidates, key=chord_root):
            if best is not None:
                if self._w(best[0].g)[i] >= 0:
                    continue  # guard i has not crossed yet at the earliest crossing found so far
                right = best[0]
            best = (self._locate(i, left, right), i)
        return best

    def _locate(self, i: int, left: Point, right: Point) -> Point:
        """The point at guard i's crossing in (left.t, right.t], within event_time_tol [s].

        Safeguarded Newton (as Numerical Recipes' rtsafe) on the bracket
        [lo, hi], lo before the crossing and hi after it. The first trial is
        the root of the cubic Hermite interpolant of the guard on the bracket;
        then Newton steps from the latest point with the guard rate, replaced
        by bisection when they leave the bracket or do not halve the step
        before last. It returns the latest point once the Newton step from it
        is shorter than tol/2 (that close to the crossing, on either side), or
        the post-crossing end once the bracket is shorter than tol. Every
        trial integrates from ``left`` (a fresh CVODES start, the main cost);
        a Newton step shorter than 1/1000 of the interval is instead taken by
        :meth:`Simulator.nudge` from the latest point, accepted when the guard
        is then within tol/2 of its crossing.
        """
        tol = self.settings.event_time_tol
        o = self.orientation[i]
        lo, hi = left.t, right
        latest = right
        step_before_last = step = np.inf
        for iteration in range(200):
            w, rate = o * latest.g[i], o * latest.r[i]
            newton = latest.t - w / rate if rate < 0 else np.nan  # w falls through zero at the crossing
            if w == 0 or abs(newton - latest.t) <= 0.5 * tol:
                return latest
            if abs(newton - latest.t) <= 1e-3 * (right.t - left.t):
                nudged = self._nudge(latest, newton)
                if abs(o * nudged.g[i]) <= 0.5 * tol * abs(rate):
                    return nudged
            if hi.t - lo <= tol:
                return hi
            if iteration == 0:
                span = hi.t - lo
                candidate = lo + span * hermite_root(o * left.g[i], w, o * left.r[i] * span, rate * span)
            elif (iteration < 100 and lo < newton < hi.t
                  and abs(newton - latest.t) <= 0.5 * abs(step_before_last)):
                candidate = newton
            else:
                candidate = lo + 0.5 * (hi.t - lo)
            margin = 0.25 * min(tol, hi.t - lo)
            candidate = min(max(candidate, lo + margin), hi.t - margin)
            step_before_last, step = step, candidate - latest.t
            latest = self._step_to(left, candidate)
            if o * latest.g[i] <= 0:
                hi = latest
            else:
                lo = candidate
        return hi

    # -- logs

    def _close_segment(self):
        t_start, x_start = self.segment_start
        point = self.point
        self.segments.append(Segment(self.mode, t_start, point.t, x_start, point.x, point.q))
        self.durations[self.mode] = point.t - t_start
        self.q_done = self.q_done + point.q

    def _record(self, times, X, Q, mask):
        """Append the flagged grid points; Q holds the quadratures since the segment start."""
        mask = np.asarray(mask, dtype=bool)
        count = int(mask.sum())
        if count:
            self.out_t.append(np.asarray(times)[mask])
            self.out_x.append(X[:, mask].T)
            self.out_q.append(self.q_done + Q[:, mask].T)
            self.out_mode += [self.mode] * count

    def _result(self, status: str, message: str) -> SimulationResult:
        final = self.segments[-1]
        names = self.system.quadrature_names
        return SimulationResult(
            t=np.concatenate(self.out_t), x=np.concatenate(self.out_x), mode=self.out_mode,
            q=np.concatenate(self.out_q), events=self.events, segments=self.segments,
            t_final=final.t_end, x_final=final.x_end, mode_final=final.mode, quadrature_names=names,
            quadratures=dict(zip(names, self.q_done.tolist())), status=status, message=message, stats=self.stats)
