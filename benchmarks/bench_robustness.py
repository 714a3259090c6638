"""Benchmark: one gait's robustness record against the same record by brute-force simulation sweeps.

The gait (issue 20): 100 kg, A = 30 N m, f = 2.6 Hz (``--minimum-tcot``: the
minimum-TCOT gait at 100 kg, found first and not timed).

* **record**: :func:`cargo_opt.models.cargo.robustness.record.robustness_record`,
  the three ranges by continuation with their confirming runs, the four
  largest disturbances by bisection, the gait sensitivity norm with its
  simulated check; one core, one process, the first record of the process
  (the model's libraries loaded from the JIT cache) and a second one.
* **baseline**: the same margins by sweeps of runs started on the gait
  (the record's own runs: ``gait_run`` and the disturbance trials), at a
  resolution of ``1/--steps`` of each margin's distance from the gait: a
  range is swept from the gait's value outwards until both verdicts have
  failed, a disturbance from zero upwards likewise. Its edges are printed
  beside the record's (they agree to one sweep step), and its wall time as a
  ratio to the record's. The record's own resolution is finer (a range's edge
  located on the orbit, a disturbance bisected to 1 %), so the ratio
  understates the saving at equal accuracy.

Run: ``python benchmarks/bench_robustness.py [--steps 50] [--minimum-tcot] [--cpu 0] [--json FILE]`` (the
sweeps dominate). Nothing is asserted: wall times on a shared machine vary by tens of percent.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from cargo_opt.analysis.gait import find_gait
from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.models.cargo.robustness.margins import MEASURES, DisturbanceTrials, MarginOptions
from cargo_opt.models.cargo.robustness.range_parameters import RANGES
from cargo_opt.models.cargo.robustness.record import robustness_record
from cargo_opt.models.cargo.robustness.runs import gait_run, gait_start
from cargo_opt.models.cargo.robustness.verdicts import VERDICTS, run_verdicts


def _sweep(values, judge, start: float) -> tuple[dict, int]:
    """Walk ``values`` in order until both verdicts have failed: the last value each survived (``start`` before
    any), and the number of runs."""
    last, alive, runs = {verdict: start for verdict in VERDICTS}, set(VERDICTS), 0
    for value in values:
        if not alive:
            break
        verdicts = judge(value)
        runs += 1
        for verdict in sorted(alive):
            if verdicts[verdict].survives:
                last[verdict] = value
            else:
                alive.discard(verdict)
    return last, runs


def swept_range(model, gait, name: str, record: dict, steps: int) -> dict:
    """Both verdicts' edges of one range by stepping runs outwards from the gait's value."""
    protocol = Protocol()
    start = gait_start(model, gait.orbit)
    nominal = record["nominal"]

    def judge(value):
        return run_verdicts(model, gait_run(model, gait.p, protocol, start, **{name: value}), protocol,
                            protocol.cycles - protocol.analysed)

    edges, runs = {}, 0
    for end, side in (("lo", 0), ("hi", 1)):
        step = (1.0 if side else -1.0) * abs(record["hopping"][side] - nominal) / steps
        limit = record["search_interval"][side]
        values = itertools.takewhile(lambda v, s=step, end=limit: (v - end) * s < 0,
                                     (nominal + k * step for k in itertools.count(1)))
        edges[end], count = _sweep(values, judge, nominal)
        runs += count
    return {verdict: [edges["lo"][verdict], edges["hi"][verdict]] for verdict in VERDICTS} | {"runs": runs}


def swept_disturbance(trials, key: str, record: dict, steps: int) -> dict:
    """Both verdicts' largest sizes of one disturbance by stepping its size up from zero (a step up only below the
    foot's clearance)."""
    kind, sign, _ = MEASURES[key]
    step = record["hopping"] / steps
    top = trials.at.clearance if kind == "step" and sign > 0 else 1.5 * record["hopping"]
    sizes = itertools.takewhile(lambda size: size < top, (k * step for k in itertools.count(1)))
    last, runs = _sweep(sizes, lambda size: trials(kind, sign * size)[1], 0.0)
    return {**last, "runs": runs}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=50, help="sweep steps per margin's distance (default 50)")
    parser.add_argument("--minimum-tcot", action="store_true", help="the minimum-TCOT gait at 100 kg instead")
    parser.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    parser.add_argument("--cpu", type=int, default=0, help="the one core to run on (default 0; -1: no pinning)")
    args = parser.parse_args()
    if args.cpu >= 0 and hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {args.cpu})
    model = cargo_model({})
    if args.minimum_tcot:
        from cargo_opt.optimisation.gait_finder import find_optimum
        gait, label = find_optimum(model, 100.0).result.gait, "minimum-TCOT gait at 100 kg"
    else:
        label = "100 kg, A = 30 N m, f = 2.6 Hz"
        gait = find_gait(model, payload_mass=100.0, amplitude=30.0, frequency=2.6)
    timings = {}
    started = time.perf_counter()
    record = robustness_record(model, gait, label)
    timings["record (first)"] = time.perf_counter() - started
    started = time.perf_counter()
    robustness_record(model, gait, label)
    timings["record (second)"] = time.perf_counter() - started
    started = time.perf_counter()
    swept = {key: swept_range(model, gait, name, record[key], args.steps) for name, (key, _) in RANGES.items()}
    trials = DisturbanceTrials(model, gait.orbit, gait.stability.spectral_radius, MarginOptions())
    swept.update({key: swept_disturbance(trials, key, record[key], args.steps) for key in MEASURES})
    timings["sweeps (baseline)"] = time.perf_counter() - started
    print(f"robustness record of the {label}, sweeps at 1/{args.steps} of each margin")
    print(f"  {'margin':18s} {'verdict':8s} {'record':>26s} {'sweep':>26s}")
    for key, result in swept.items():
        for verdict in ("success", "hopping"):
            print(f"  {key:18s} {verdict:8s} {record[key][verdict]!s:>26.26s} {result[verdict]!s:>26.26s}")
    for name, seconds in timings.items():
        print(f"  {name:18s} {seconds:7.2f} s")
    print("  record parts: " + ", ".join(f"{k} {v:.2f} s" for k, v in record["timings"].items()))
    ratio = timings["sweeps (baseline)"] / timings["record (second)"]
    print(f"  baseline / record: {ratio:.1f}x ({sum(r['runs'] for r in swept.values())} sweep runs against the "
          f"record's own; budget 30 s for the record: {timings['record (second)']:.1f} s)")
    if args.json:
        Path(args.json).write_text(json.dumps({"timings": timings, "ratio": ratio, "swept": swept,
                                               "record": {k: record[k] for k in swept}}, indent=1, default=float))


if __name__ == "__main__":
    main()
