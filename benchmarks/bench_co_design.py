"""Benchmark: the co-design against the design grid it replaces, same payloads, box and stability margin, one run.

Issue 12, speed target (ratios printed, nothing asserted): **co-design over
4 payloads: an objective no worse than the best design of the 7 × 7 grid,
in ≥ 10× less wall time than that grid study.**

One run of the shipped problem ``problems/design_study.yaml`` (its payloads,
NLP settings and stability margin ``max_spectral_radius``), on a grid of the
``--axis-points`` central values of each of its axes (all of them: the
7 × 7 grid), times

- the grid study (its waves; the payload-capacity search is held at the
  largest payload, as it plays no part in the comparison), on ``--workers``
  local processes;
- the co-design over the same payloads within the grid's box, one process,
  run twice: on its own (from the paper's design, as the ``co_design`` kind
  runs) and as the design study's co-design step (from the best grid design);

and prints the wall times, the ratios grid / co-design, and the objectives
(mean TCOT_min): the paper's design, the best grid design, each co-design,
with each co-design's verification. The study runs in a fresh temporary
folder. Run from the repository root: ``python benchmarks/bench_co_design.py
[--axis-points 3] [--workers 2] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.analysis.sweep import Executor
from cargo_opt.optimisation.co_design import no_higher
from cargo_opt.optimisation.design_study import Capacity, DesignGrid, best_design, design_study, grid_co_design
from cargo_opt.problems import load_problem
from cargo_opt.models.cargo.kinds.design_study_solve import study_grid
from cargo_opt.models.cargo.kinds.min_tcot import kind_model, options_of

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "problems" / "design_study.yaml"
RATIO_TARGET = 10.0  # the grid study's wall time over the co-design's


def central(grid: DesignGrid, points: int) -> DesignGrid:
    """The ``points`` central values of each axis of ``grid`` (all of an axis with fewer)."""
    def middle(values):
        start = max(0, (len(values) - points) // 2)
        return values[start:start + points]

    return DesignGrid(grid.names, tuple(middle(v) for v in grid.values))


def measure(points: int, workers: int) -> dict:
    """Wall times [s] and objectives of the grid study and both co-designs (module docs)."""
    problem = load_problem(SHIPPED)
    data, model = problem.data, kind_model(problem)
    grid = central(study_grid(problem), points)
    payloads = data["payloads"]
    options, protocol = options_of(data), Protocol(**data["protocol"])
    with tempfile.TemporaryDirectory() as folder:
        study = design_study(model, grid, payloads, options, protocol, Path(folder) / "d.jsonl",
                             Path(folder) / "c.jsonl", Executor(workers=workers),
                             Capacity(cap=max(payloads)), progress=False)
    best = best_design(study)
    numbers = {"grid": {"shape": list(grid.shape), "values": [list(v) for v in grid.values], "payloads": payloads,
                        "workers": workers, "wall_s": study.timings["grid"],
                        "max_spectral_radius": options.max_spectral_radius,
                        "best_design": None if best is None else grid.design(best),
                        "best_objective": None if best is None else
                        sum(r["tcot"] for r in study.of_design(best)) / len(payloads)}}
    for name, from_best in (("co_design_alone", False), ("co_design_from_best", True)):
        started = time.perf_counter()
        result, _ = grid_co_design(study, model, options, protocol, data["co_design"]["objective"],
                                   from_best=from_best)
        numbers[name] = {"wall_s": time.perf_counter() - started, "status": result.status, "design": result.design,
                         "objective": result.objective, "baseline_objective": result.baseline_objective,
                         "verified": result.verified, "timings_s": result.timings, "message": result.message}
    return numbers


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--axis-points", type=int, default=7, help="central values of each grid axis (7: all)")
    parser.add_argument("--workers", type=int, default=2, help="processes of the grid study")
    parser.add_argument("--json", type=Path, help="write the numbers to this file")
    args = parser.parse_args()
    numbers = measure(args.axis_points, args.workers)
    grid = numbers["grid"]
    shape = " x ".join(str(n) for n in grid["shape"])
    best = grid["best_design"]
    print(f"grid study {shape} designs x {len(grid['payloads'])} payloads (rho <= {grid['max_spectral_radius']}) on "
          f"{grid['workers']} processes: {grid['wall_s']:.1f} s; best grid design "
          + ("none verified at every payload" if best is None else
             ", ".join(f"{k} = {v:g}" for k, v in best.items()) + f": mean TCOT_min {grid['best_objective']:.5f}"))
    for name, label in (("co_design_alone", "co-design on its own (from the paper's design)"),
                        ("co_design_from_best", "co-design step of the study (from the best grid design)")):
        run = numbers[name]
        design = ", ".join(f"{k} = {v:.5g}" for k, v in run["design"].items())
        against = "" if grid["best_objective"] is None else (
            f", {'no higher' if no_higher(run['objective'], grid['best_objective']) else 'HIGHER'} "
            f"than the best grid design's")
        print(f"{label}: {run['status']}, {design}: mean TCOT_min {run['objective']:.5f} (paper's design "
              f"{run['baseline_objective']:.5f}){against}; "
              f"{'every gait verified' if run['verified'] else 'NOT verified'}"
              f"; {run['wall_s']:.1f} s, grid / co-design {grid['wall_s'] / run['wall_s']:.2f} (target "
              f">= {RATIO_TARGET:g})")
    if args.json:
        args.json.write_text(json.dumps(numbers, indent=2, default=float) + "\n")


if __name__ == "__main__":
    main()
