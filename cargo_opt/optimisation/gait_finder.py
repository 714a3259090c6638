"""The minimum-TCOT gait at one design and payload, whatever the path: several starts, branches, the best verified.

The minimum-TCOT NLP (:mod:`cargo_opt.optimisation.min_tcot`) is local: it
finds the optimum of the mode sequence and the basin its start lies in.
One start is not enough for an answer a designer can rely on: the
protocol run at Eq. 17's f_nat may settle into no gait at all (every
start of a soft spring at 150 kg swings in place), and a start carried
from a neighbouring design may land on another branch of optima than the
one its other neighbours hold. Every command and kind that needs a
minimum-TCOT gait (min-tcot, payload_sweep, design_study with its capacity
search, co_design) asks :func:`find_optimum`, which tries several starts:

1. **Carried optima** handed in by the caller (a neighbouring design's or
   the previous payload's optimum): each carried to this design and
   payload along a straight path with step control
   (:func:`cargo_opt.optimisation.design_path.carry_optimum`: a neighbour
   one grid step away is usually reached in one step).
2. **The path from the anchor**: the optimum at the model's own design
   (Table I unless ``FinderOptions.anchor`` says otherwise), found there by
   the start scan at this payload or, where none settles, at the anchor
   payloads (100 kg), carried along the path in the design parameters and
   the payload. Skipped when the asked point is the anchor.
3. **The start scan** (:mod:`cargo_opt.optimisation.start_scan`): protocol
   runs over amplitude × frequency around f_nat; one NLP per forward mode
   sequence that no good optimum found so far holds (different sequences
   are different branches; the same sequence from another start usually
   returns the same optimum), from its cheapest run. Backward runners are recognised
   and recorded with their orbit, not optimised: the minimum-TCOT problem
   is the paper's, for forward running (its success condition 1).

With ``effort="all"`` (the default) every start is tried and the distinct
optima are kept as **branches** (TCOT, actuation, mode sequence, ρ,
verdict, which starts reached it); they are verified cheapest first until
one is verified by simulation and within the stability margin, and that
one is the answer. With ``effort="first"`` (a study's first pass over its
grid, where neighbours are compared afterwards) the order is carried
optima, the scan stopping at its first forward gait, the anchor path, and
the search ends at the first start whose optimum is verified and within
the margin.

**No gait** is reported only with its evidence (``search``): every start
tried with its NLP status and message (the phase-1 certificate of an
infeasible one), every scan run with its classification, and every path
with its steps and where it ended.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
from dataclasses import dataclass, field
from typing import Any

from cargo_opt.analysis.gait import Gait, solve_gait
from cargo_opt.hybrid.shooting import OrbitGuess
from cargo_opt.robots.interface import RunningRobot
from cargo_opt.optimisation.design_path import PathEnd, PathOptions, at_end, carry_optimum
from cargo_opt.optimisation.min_tcot import MinTcotOptions, MinTcotResult, minimise_tcot
from cargo_opt.optimisation.optimum import PayloadOptimum, optimum_from_start
from cargo_opt.optimisation.start_scan import BACKWARDS, ScanGrid, ScanResult, ScanStart, StartGroup, scan_starts

#: The parameter a path varies besides the design (and the one every minimum-TCOT question is asked at).
PAYLOAD = "payload_mass"
#: Two optima are one branch when their mode sequences agree and TCOT, amplitude and frequency agree to this
#: (relative): the NLP's tolerance is far below it, distinct local optima far above.
SAME_BRANCH = 1e-4
#: Failures ranked by how much they say (an optimum first, a phase-1 certificate next).
FAILURE_ORDER = ("unverified", "infeasible", "inconsistent_orbit", "not_converged", "no_start")


class Effort(str, enum.Enum):
    """How many starts the finder tries (module docs)."""

    ALL = "all"  # every start; the cheapest verified optimum within the margin
    FIRST = "first"  # stop at the first start whose optimum is verified and within the margin


@dataclass(frozen=True)
class FinderOptions:
    """``effort`` (:class:`Effort`); ``scan`` the start scan's grid (None: no scan); ``anchor_path`` whether the
    path from the anchor is tried; ``path`` the step control of carried optima;
    ``max_groups`` forward start groups of the scan solved at most; ``shots_per_group`` runs of a group shot as
    orbits until one converges; ``anchor`` {design parameter: value} the path's origin (None: the robot's
    reference design, Cargo's Table I); ``anchor_payloads`` [kg] tried at the anchor when the asked payload
    gives it no start."""

    effort: str = Effort.ALL.value
    scan: ScanGrid | None = ScanGrid()
    anchor_path: bool = True
    path: PathOptions = PathOptions()
    max_groups: int = 3
    shots_per_group: int = 3
    anchor: tuple[tuple[str, float], ...] | None = None
    anchor_payloads: tuple[float, ...] = (100.0,)

    def __post_init__(self):
        Effort(self.effort)
        if self.max_groups < 1 or self.shots_per_group < 1:
            raise ValueError("max_groups and shots_per_group must be at least 1")

    def anchor_design(self, model: RunningRobot) -> dict[str, float]:
        """The anchor's values of the robot's path parameters: the given ones, the rest its reference design's."""
        given = dict(self.anchor or ())
        return {spec.name: float(given.get(spec.name, spec.reference)) for spec in path_specs(model)}


@dataclass(frozen=True)
class Carried:
    """An optimum from elsewhere: its orbit and actuation at ``origin`` (design values and payload), a label."""

    label: str
    origin: PathEnd
    guess: OrbitGuess = field(repr=False)
    actuation: dict = field(default_factory=dict)


@dataclass
class _Candidate:
    """One start's NLP optimum at the target, with the model it was solved with and where it came from."""

    start: dict
    result: MinTcotResult
    model: RunningRobot


def path_specs(model: RunningRobot) -> list:
    """The parameters a path may vary: the robot's design parameters but the payload and the actuation's."""
    actuated = set(model.actuator.parameters)
    return [spec for spec in model.parameter_specs() if spec.design and spec.name != PAYLOAD
            and spec.name not in actuated]


def design_of(model: RunningRobot) -> dict[str, float]:
    """The model's values of the parameters a path may vary."""
    return {spec.name: float(spec.default) for spec in path_specs(model)}


def path_design(model: RunningRobot, parameters: dict) -> dict[str, float]:
    """The values of the parameters a path may vary, from a parameter mapping (the model's own where it is
    silent)."""
    return {name: float(parameters.get(name, value)) for name, value in design_of(model).items()}


def carried_from(model: RunningRobot, record: dict | None, parameters: dict, label: str) -> Carried | None:
    """A logged optimum (a record with ``orbit`` and ``actuation``) at ``parameters`` as a start to carry.

    ``parameters``: the parameter mapping the record was solved at (its
    design; the model's values where it is silent). None unless the record
    is optimal and holds its orbit.
    """
    if not record or not record.get("optimal") or record.get("orbit") is None:
        return None
    return Carried(label, PathEnd(path_design(model, parameters), float(record["payload_mass"])),
                   OrbitGuess.from_record(record["orbit"]), dict(record["actuation"]))


def find_optimum(model: RunningRobot, payload_mass: float, options: MinTcotOptions | None = None,
                 protocol: Any = None, carried: tuple[Carried, ...] = (),
                 hint: dict | None = None, finder: FinderOptions | None = None) -> PayloadOptimum:
    """The verified minimum-TCOT gait of ``model`` at ``payload_mass`` [kg] from several starts (module docs).

    ``hint`` {amplitude [N m], frequency [Hz]}, e.g. a neighbour's optimal
    actuation, is the scan's first run.
    """
    options = options or MinTcotOptions()
    protocol = protocol or model.run_settings()
    finder = finder or FinderOptions()
    search = _Search(model, payload_mass, options, protocol, finder)
    try:
        search.run(carried, hint)
    except _Found:
        pass
    return search.answer()


class _Found(Exception):
    """A good optimum under ``effort="first"``: the search ends."""


class _Search:
    """The state of one :func:`find_optimum` call: candidates, the scan, the paths, the evidence."""

    def __init__(self, model, payload_mass, options, protocol, finder):
        self.model, self.payload, self.options, self.protocol, self.finder = \
            model, float(payload_mass), options, protocol, finder
        self.first = Effort(finder.effort) is Effort.FIRST
        self.target = PathEnd(design_of(model), self.payload)
        self.started = time.perf_counter()
        self.candidates: list[_Candidate] = []
        self.verified: dict[int, PayloadOptimum] = {}
        self.starts: list[dict] = []
        self.paths: list[dict] = []
        self.scan: ScanResult | None = None
        self.backward: list[dict] = []
        self.anchor_done = False
        #: time [s] in the start scan's runs and in shooting its groups' runs as orbits
        self.timings = {"start_scan": 0.0, "start_shots": 0.0}

    # -- the starts

    def run(self, carried: tuple[Carried, ...], hint: dict | None) -> None:
        for item in carried:
            self._carry(item, "carried")
        if self.first:
            self._scan(hint)
            self._anchor_path()
        else:
            if not self._at_anchor():
                self._anchor_path()
            self._scan(hint)
            if not any(c.result.success for c in self.candidates):
                self._anchor_path()

    def _at_anchor(self) -> bool:
        return at_end(PathEnd(self.finder.anchor_design(self.model), self.payload), self.target)

    def _carry(self, item: Carried, kind: str) -> bool:
        """The NLP at the target from ``item``, carried along its path (one step when it is near).

        True when its optimum is verified and within the margin.
        """
        path = carry_optimum(self.model, item.origin, (item.guess, item.actuation), self.target, self.options,
                             self.finder.path)
        self.paths.append({"kind": kind, "label": item.label, **path.as_dict()})
        start = {"kind": kind, "label": item.label, "from": item.origin.as_dict(), "path_solves": len(path.steps)}
        if not path.success:
            failure = path.failure
            if failure is not None and path.steps and path.steps[-1]["fraction"] >= 1.0:
                self._add(start, failure)  # the target's own outcome (a certificate, an NLP that did not converge)
            else:
                self._tried(start, path.steps[-1]["status"] if path.steps else "not_converged", path.message)
            return False
        result = path.result  # the path's last solve: this point's NLP but for the margin and sensitivities
        if self.options.max_spectral_radius is not None or self.options.sensitivities:
            # warm from that optimum; where it lies outside the margin, the NLP with the margin row starts from
            # the orbit the last step started from (a neighbour's optimum, held to the margin, near its branch)
            guess, actuation = path.start
            p0 = self.model.parameter_vector(payload_mass=self.payload, **actuation)
            result = minimise_tcot(self.model, guess, p0, self.options, warm=result)
        self._add(start, result)
        return result.success and self._verify(len(self.candidates) - 1).good

    def _anchor_path(self) -> None:
        """An optimum at the anchor design, found there by the start scan, carried to the target.

        Runs once, and only while it can still matter (``effort="first"``:
        no good optimum yet). The anchor's optimum is sought at this payload,
        then at the anchor payloads, until one carried here is verified and
        within the margin (a path may end on a branch that fails its check
        where a path from another payload does not); the scan at the target
        itself is not repeated.
        """
        if self.anchor_done or not self.finder.anchor_path or (self.first and self._good_found()):
            return
        self.anchor_done = True
        design = self.finder.anchor_design(self.model)
        anchor_model = self.model.with_parameters(**design)
        options = dataclasses.replace(self.options, sensitivities=())
        tried = []
        for payload in dict.fromkeys((self.payload,) + tuple(self.finder.anchor_payloads)):
            if at_end(PathEnd(design, payload), self.target):
                continue
            gait, scan = first_gait(anchor_model, payload, self.protocol, self.options, self.finder.scan)
            if gait is None:
                tried.append(f"{payload:g} kg: no start ({_scan_summary(scan)})")
                continue
            result = minimise_tcot(anchor_model, gait.orbit.as_guess(), gait.p, options)
            if not result.success:
                tried.append(f"{payload:g} kg: {result.status}: {result.message}")
                continue
            if self._carry(Carried(f"the anchor design at {payload:g} kg", PathEnd(design, payload),
                                   result.gait.orbit.as_guess(), dict(result.actuation)), "anchor path"):
                return
            tried.append(f"{payload:g} kg: carried here, {self.starts[-1]['status']}")
        if tried:
            self._tried({"kind": "anchor path", "label": "the anchor design", "from": {"design": design}},
                        "no_start", "no optimum at the anchor design to carry: " + "; ".join(tried))

    def _scan(self, hint: dict | None) -> None:
        """The start scan here; one NLP per forward mode sequence no optimum holds yet."""
        if self.finder.scan is None or (self.first and self._good_found()):
            return
        first = (float(hint["amplitude"]), float(hint["frequency"])) if hint else None
        started = time.perf_counter()
        self.scan = scan = scan_starts(self.model, self.payload, self.protocol, self.finder.scan, first,
                                       stop_at_first=self.first)
        self.timings["start_scan"] += time.perf_counter() - started
        held = {c.result.sequence for i, c in enumerate(self.candidates) if c.result.success and self._verify(i).good}
        if not scan.forward():
            self._tried({"kind": "scan", "label": "the start scan"}, "no_start",
                        f"no forward gait: {_scan_summary(scan)}")
        for group in scan.forward()[:self.finder.max_groups]:
            if group.sequence in held:
                self.starts.append({"kind": "scan", "sequence": group.sequence, "status": "skipped",
                                    "message": "a good optimum of this mode sequence was found already"})
                continue
            gait, start, position = self._shoot(group)
            if gait is None:
                self._tried({"kind": "scan", "sequence": group.sequence}, "no_start",
                            f"no run of the group shoots to an orbit with flight ({start})")
                continue
            result = minimise_tcot(self.model, gait.orbit.as_guess(), gait.p, self.options)
            self._add(start, result)
            if result.status == "not_converged":
                # IPOPT's path is sensitive to its start (a change in the last digits of the orbit can decide
                # between converging and stalling): once more from the group's next run that shoots
                gait, start, _ = self._shoot(group, skip=position + 1)
                if gait is not None:
                    self._add(start, minimise_tcot(self.model, gait.orbit.as_guess(), gait.p, self.options))
        for group in scan.backward():
            gait, start, _ = self._shoot(group)
            if gait is not None:
                self.backward.append({**start, "tcot": abs(gait.metrics["tcot"]), "speed": gait.metrics["speed"],
                                      "spectral_radius": gait.stability.spectral_radius})

    def _shoot(self, group: StartGroup, skip: int = 0) -> tuple[Gait | None, dict | str, int]:
        started = time.perf_counter()
        try:
            return shoot_group(self.model, [group], self.options, self.finder.shots_per_group, skip)
        finally:
            self.timings["start_shots"] += time.perf_counter() - started

    # -- candidates and the answer

    def _tried(self, start: dict, status: str, message: str, tcot: float | None = None) -> None:
        self.starts.append({**start, "status": status, "tcot": tcot, "message": message})

    def _add(self, start: dict, result: MinTcotResult) -> None:
        self._tried(start, result.status, result.message, result.tcot if result.success else None)
        candidate = _Candidate(start, result, self.model)
        self.candidates.append(candidate)
        if self.first and result.success:
            optimum = self._verify(len(self.candidates) - 1)
            if optimum.good:
                raise _Found

    def _verify(self, index: int) -> PayloadOptimum:
        if index not in self.verified:
            c = self.candidates[index]
            self.verified[index] = optimum_from_start(c.model, self.payload, c.result.gait.orbit.as_guess(),
                                                      c.result.p, self.options, self.protocol, c.start,
                                                      solved=c.result)
        return self.verified[index]

    def _good_found(self) -> bool:
        return any(o.good for o in self.verified.values())

    def branches(self) -> list[list[int]]:
        """The optimal candidates grouped into branches (same sequence, TCOT and actuation), the cheapest first."""
        groups: list[list[int]] = []
        for index in sorted((i for i, c in enumerate(self.candidates) if c.result.success),
                            key=lambda i: self.candidates[i].result.tcot):
            for group in groups:
                if _same_branch(self.candidates[group[0]].result, self.candidates[index].result):
                    group.append(index)
                    break
            else:
                groups.append([index])
        return groups

    def answer(self) -> PayloadOptimum:
        branches = self.branches()
        chosen = None
        for group in branches:  # cheapest first: verify until one is good
            optimum = self._verify(group[0])
            if optimum.good:
                chosen = optimum
                break
        if chosen is None:
            chosen = self._failure(branches)
        chosen.branches = [self._branch(group) for group in branches] + [
            {**b, "direction": BACKWARDS, "optimised": False} for b in self.backward]
        chosen.timings = {**self.timings, **chosen.timings}
        chosen.search = {"effort": self.finder.effort, "starts": self.starts, "paths": self.paths,
                         "scan": None if self.scan is None else {"tries": self.scan.tries}}
        chosen.wall_time = time.perf_counter() - self.started
        return chosen

    def _failure(self, branches: list[list[int]]) -> PayloadOptimum:
        """No good optimum: the most telling outcome (a verified-failing optimum, a certificate, ...) with evidence."""
        if branches:
            return self._verify(branches[0][0])
        failed = [c for c in self.candidates if not c.result.success]
        if failed:
            c = min(failed, key=lambda c: FAILURE_ORDER.index(c.result.status)
                    if c.result.status in FAILURE_ORDER else len(FAILURE_ORDER))
            f_nat = self._f_nat()
            message = f"{c.result.message} (from {c.start.get('label') or c.start['kind']}; every start tried: " \
                      f"{_evidence(self.starts)})"
            return PayloadOptimum(self.payload, c.result.status, message, f_nat, c.result, None, c.start,
                                  max_spectral_radius=self.options.max_spectral_radius)
        f_nat = self._f_nat()
        return PayloadOptimum(self.payload, "no_start", "no start to solve from: " + _evidence(self.starts), f_nat,
                              max_spectral_radius=self.options.max_spectral_radius)

    def _f_nat(self) -> float:
        return self.model.natural_frequency(self.model.parameter_vector(payload_mass=self.payload))

    def _branch(self, group: list[int]) -> dict:
        """A branch in brief: its optimum, its verdict when verified, which starts reached it."""
        result = self.candidates[group[0]].result
        optimum = self.verified.get(group[0])
        return {"tcot": result.tcot, "actuation": dict(result.actuation),
                "amplitude": result.actuation.get("amplitude"), "frequency": result.actuation.get("frequency"),
                "sequence": result.sequence, "spectral_radius": result.spectral_radius,
                "speed": result.metrics.get("speed"), "direction": "forwards", "optimised": True,
                "status": optimum.status if optimum else "not verified (a cheaper branch is the answer)",
                "verified": optimum.verified if optimum else None,
                "within_margin": optimum.within_margin if optimum else None,
                "found_by": [self.candidates[i].start.get("label") or self.candidates[i].start["kind"]
                             for i in group]}


def shoot_group(model: RunningRobot, groups: list[StartGroup], options: MinTcotOptions,
                shots: int = 3, skip: int = 0) -> tuple[Gait | None, dict | str, int]:
    """The first run of ``groups`` (their first ``shots`` runs each, the first ``skip`` of them left out) that
    shoots to a periodic orbit with flight.

    Returns the gait, its start record and its position in its group, or None, why none did and -1.
    """
    why = "no gait in the scan" if skip == 0 else "no further run of the group"
    for group in groups:
        for position in range(skip, min(shots, len(group.starts))):
            run_start = group.starts[position]
            gait = solve_gait(model, run_start.guess, run_start.p, options.shooting_options(model))
            if gait.success and "flight" in gait.orbit.sequence.modes:
                return gait, _scan_start(run_start, group.direction), position
            why = f"A = {run_start.amplitude:g} N m, f = {run_start.frequency:.4g} Hz: {gait.message}"
    return None, why, -1


def first_gait(model: RunningRobot, payload_mass: float, protocol: Any, options: MinTcotOptions,
               grid: ScanGrid | None = None) -> tuple[Gait | None, ScanResult]:
    """The first forward gait of a start scan at ``payload_mass`` [kg] as a periodic orbit, and the scan."""
    scan = scan_starts(model, payload_mass, protocol, grid, stop_at_first=True)
    gait, _, _ = shoot_group(model, scan.forward()[:1], options)
    return gait, scan


def _same_branch(a: MinTcotResult, b: MinTcotResult) -> bool:
    if a.sequence != b.sequence or not math.isclose(a.tcot, b.tcot, rel_tol=SAME_BRANCH):
        return False
    return all(math.isclose(a.actuation[k], b.actuation.get(k, math.nan), rel_tol=SAME_BRANCH, abs_tol=1e-9)
               for k in a.actuation)


def _scan_start(start: ScanStart, direction: str) -> dict:
    return {"kind": "scan", "label": f"scan A = {start.amplitude:g} N m, f = {start.frequency:.4g} Hz",
            "amplitude": start.amplitude, "frequency": start.frequency, "classification": start.classification,
            "direction": direction, "run_tcot": start.tcot}


def _scan_summary(scan: ScanResult) -> str:
    """The scan's runs counted by classification, and its backward gaits."""
    counts: dict[str, int] = {}
    for t in scan.tries:
        counts[t["classification"]] = counts.get(t["classification"], 0) + 1
    backward = sum(len(g.starts) for g in scan.backward())
    return (f"{len(scan.tries)} runs: " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
            + (f" ({backward} of them backward runners)" if backward else ""))


def _evidence(starts: list[dict]) -> str:
    """Every start in brief: its label, status and the first clause of its message (the whole is in ``search``)."""
    return "; ".join(f"{s.get('label') or s['kind']}: {s['status']} ({s['message'].split(';')[0]})"
                     for s in starts) or "no start was tried"
