"""Benchmark: how the cost of a running map, a design study and a co-design grows with runs, designs and payloads.

Issue 22 (item 4, measured scaling). Three families of cases, each printed as
a table of the case, its time, its time per unit and the ratio of that per-unit
time to the smallest case's (1.00: the cost grows linearly in the units):

- **the 100 kg running map** on one process, for sub-grids of the paper's
  amplitude × frequency grid (Eqs. 18-19; ``--runs``, each an evenly spaced
  amplitudes × frequencies sub-grid of the 56 × 21): through ``running_map``
  with ``Executor(workers=1)`` (one ``protocol.run`` per point, logged), and
  the same runs by ``protocol.run_batch`` in batches of ``sweep.BATCH`` (what
  a pool's worker does per task); the unit is a run. A one-run map and one
  batch first load the model and the compiled libraries, so that no case pays
  for them;
- **the design study** (the ``design_study`` kind through ``cargo-opt solve``
  in a fresh folder, one process: ``execution: {workers: 1}``, capacity capped
  at the largest payload, no co-design step, ρ ≤ 0.95, ``protocol_filter:
  report``) for 1 × 1, 2 × 2 and 3 × 3 designs around Table I at 100 kg and
  2 × 2 designs at 1, 2 and 4 payloads (``--full-grid``: also the shipped
  study's 7 × 7 designs at 100 kg); the unit is a point (design ×
  payload), its time the study's stages as result.json times them (grid,
  repairs, capacity; not the process start, the figures, the reports). Beside
  it: the points' worker time from the logs and the largest peak resident
  memory of the process that computed a point (``worker_peak_rss_mb``) against
  issue 22's 1 GB per worker;
- **the co-design's NLP** (``optimisation.co_design.co_design``, the settings
  of ``problems/co_design.yaml``: from the paper's design, ρ ≤ 0.95, the
  robot's design bounds) for k = 1, 2 and 4 payloads, one process: the joint
  NLP's wall time (its build, IPOPT over every attempt, the gaits re-solved),
  IPOPT's attempts and iterations (summed over the attempts), the time per
  iteration, per payload and per iteration and payload; the unit is an
  iteration. The baselines (the paper's design's optima) and the
  verification are timed beside it. A first k = 1 co-design loads the
  libraries; before each case the node flows' kept integrations are cleared.

Nothing is asserted. Pin it to one core: ``taskset -c 1 python
benchmarks/bench_scaling.py [--runs 24 96 384] [--skip-map] [--skip-study]
[--skip-co-design] [--full-grid] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_design_study import MEMORY_TARGET, solve_problem  # noqa: E402

from cargo_opt.analysis.sweep import BATCH, Executor  # noqa: E402
from cargo_opt.hybrid.node_flows import clear_flow_caches  # noqa: E402
from cargo_opt.models.cargo import CargoParameters  # noqa: E402
from cargo_opt.models.cargo.kinds.co_design_solve import co_design_options  # noqa: E402
from cargo_opt.models.cargo.kinds.min_tcot import kind_model  # noqa: E402
from cargo_opt.models.cargo.paper.protocol import Protocol  # noqa: E402
from cargo_opt.models.cargo.paper.running_map import (MapGrid, paper_grid, run_points, running_map,  # noqa: E402
                                                      sweep_context)
from cargo_opt.optimisation.co_design import co_design  # noqa: E402
from cargo_opt.problems import load_problem  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
PAYLOAD = 100.0  # [kg]
#: Runs of the map cases: each an amplitudes × frequencies sub-grid of the paper's grid.
MAP_RUNS = (24, 96, 384)
#: (amplitudes, frequencies) of a sub-grid of ``runs`` runs.
MAP_SHAPES = {24: (8, 3), 96: (16, 6), 384: (32, 12), 1176: (56, 21)}
#: Design axes around Table I (c = 2276 N m/rad, R = 0.42 m): spring stiffnesses [N m/rad], foot radii [m].
ONE, TWO, THREE = ([2276.0], [0.42]), ([2276.0, 2550.0], [0.42, 0.49]), ([2050.0, 2276.0, 2550.0], [0.35, 0.42, 0.49])
#: (axes, payloads [kg]) of the design-study cases.
STUDY_CASES = ((ONE, (100.0,)), (TWO, (100.0,)), (THREE, (100.0,)), (TWO, (50.0, 100.0)),
               (TWO, (0.0, 50.0, 100.0, 150.0)))
#: Payloads [kg] of the co-design cases.
CO_DESIGN_PAYLOADS = ((100.0,), (50.0, 100.0), (0.0, 50.0, 100.0, 150.0))


def sub_grid(grid: MapGrid, runs: int) -> MapGrid:
    """The evenly spaced amplitudes × frequencies of ``grid`` that make ``runs`` runs (MAP_SHAPES)."""
    def spaced(values, count):
        return tuple(values[i] for i in np.linspace(0, len(values) - 1, count).round().astype(int))

    amplitudes, frequencies = MAP_SHAPES[runs]
    return MapGrid(spaced(grid.amplitudes, amplitudes), spaced(grid.frequencies, frequencies))


def map_cases(runs: tuple[int, ...]) -> list[dict]:
    """Wall time [s] of each map on one process, one run per point (running_map) and batched (run_batch)."""
    parameters, protocol = CargoParameters(), Protocol()
    grid = paper_grid(parameters, PAYLOAD)
    context = json.loads(json.dumps(sweep_context(parameters, PAYLOAD, protocol)))
    cases = []
    with tempfile.TemporaryDirectory() as folder:
        warm = sub_grid(grid, runs[0]).points()[:BATCH]
        running_map(parameters, PAYLOAD, MapGrid((warm[0]["amplitude"],), (warm[0]["frequency"],)), protocol,
                    Path(folder) / "warm.jsonl", Executor(workers=1), progress=False)
        run_points(context, warm)
        for n in runs:
            points = sub_grid(grid, n).points()
            started = time.perf_counter()
            result = running_map(parameters, PAYLOAD, sub_grid(grid, n), protocol, Path(folder) / f"map{n}.jsonl",
                                 Executor(workers=1), progress=False)
            single = time.perf_counter() - started
            started = time.perf_counter()
            for i in range(0, len(points), BATCH):
                run_points(context, points[i:i + BATCH])
            batched = time.perf_counter() - started
            cases.append({"runs": n, "shape": list(MAP_SHAPES[n]), "single_s": single, "batched_s": batched,
                          "classes": result.summary()["classes"]})
    return cases


def shipped_axes() -> tuple[list[float], list[float]]:
    """The spring stiffnesses [N m/rad] and foot radii [m] of the shipped ``problems/design_study.yaml`` (7 × 7)."""
    grid = load_problem(REPO / "problems" / "design_study.yaml").data["grid"]
    return grid["spring_stiffness"], grid["foot_radius"]


def study_problem(axes: tuple[list[float], list[float]], payloads: tuple[float, ...]) -> str:
    """The design_study problem of a case: its spring stiffness and foot radius axes, ``payloads`` [kg]."""
    stiffness, radius = axes
    return (f"kind: design_study\ngrid: {{spring_stiffness: {stiffness}, foot_radius: {radius}}}\n"
            f"payloads: {list(payloads)}\ncapacity: {{cap: {max(payloads):g}}}\nco_design: {{objective: none}}\n"
            "optimisation: {max_spectral_radius: 0.95, protocol_filter: report}\nexecution: {workers: 1}\n"
            "outputs: {formats: [png]}\n")


def study_cases(studies) -> list[dict]:
    """Per design-study case: the study's stage times [s], its points, worker time and worker peak memory [MB]."""
    cases = []
    for axes, payloads in studies:
        with tempfile.TemporaryDirectory() as folder:
            problem, out = Path(folder) / "study.yaml", Path(folder) / "out"
            problem.write_text(study_problem(axes, payloads))
            wall = solve_problem(problem, out)
            result = json.loads((out / "result.json").read_text())
            logged = [json.loads(line) for name in ("design_study.jsonl", "capacity.jsonl")
                      for line in (out / name).read_text().splitlines()[1:]]
        stages = {k: v for k, v in result["provenance"]["timings_s"].items() if k.startswith("study_")}
        sweep = result["record"]["sweep"]
        cases.append({"designs": len(axes[0]) * len(axes[1]), "payloads": list(payloads), "points": sweep["points"],
                      "solve_wall_s": wall, "study_s": sum(stages.values()), "stages_s": stages,
                      "worker_s": sum(r.get("wall_time", 0.0) for r in logged), "logged_points": len(logged),
                      "worker_peak_rss_mb": sweep["worker_peak_rss_mb"],
                      "verified": sum(p["verified"] for d in result["record"]["designs"] for p in d["payloads"]),
                      "checks_failed": [c["name"] for c in result["checks"] if not c["passed"]]})
    return cases


def co_design_cases() -> dict:
    """The first co-design of the process (k = 1, loading included), then each k with the kept integrations cleared:
    stage times [s], IPOPT's iterations over every attempt, status."""
    problem = load_problem(REPO / "problems" / "co_design.yaml")
    model, protocol = kind_model(problem), Protocol(**problem.data["protocol"])
    options = co_design_options(problem.data)

    def one(payloads: tuple[float, ...]) -> dict:
        clear_flow_caches(model.system)
        started = time.perf_counter()
        result = co_design(model, dataclasses.replace(options, payloads=payloads), protocol)
        attempts = result.ipopt.get("attempts") or []
        return {"payloads": list(payloads), "wall_s": time.perf_counter() - started, "timings_s": result.timings,
                "iterations": sum(a["iterations"] for a in attempts), "attempts": len(attempts),
                "status": result.status, "message": result.message, "objective": result.objective,
                "verified": result.verified, "max_spectral_radius": result.max_spectral_radius}

    first = one(CO_DESIGN_PAYLOADS[0])
    return {"first_call": first, "cases": [one(payloads) for payloads in CO_DESIGN_PAYLOADS]}


def co_design_row(case: dict) -> tuple:
    """A co-design case's row: k, the NLP's time [s], attempts, iterations, the NLP's time per iteration, per
    payload and per iteration and payload [s], the baselines' and the verification's time [s], the status."""
    k, nlp, iterations = len(case["payloads"]), case["timings_s"]["nlp"], max(1, case["iterations"])
    return (k, nlp, case["attempts"], case["iterations"], nlp / iterations, nlp / k, nlp / iterations / k,
            case["timings_s"]["baseline"], case["timings_s"].get("verification", float("nan")),
            case["status"] + (", verified" if case["verified"] else ""))


def table(title: str, header: tuple[str, ...], rows: list[tuple], unit_index: int) -> None:
    """Print ``rows`` under ``title`` with a last column: each row's per-unit time (``row[unit_index]``) over the
    first row's."""
    print(f"\n{title}")
    print("  " + " | ".join(header) + " | ratio")
    for row in rows:
        cells = [f"{c:.3g}" if isinstance(c, float) else str(c) for c in row]
        print("  " + " | ".join(cells) + f" | {row[unit_index] / rows[0][unit_index]:.2f}")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, nargs="+", default=list(MAP_RUNS), choices=sorted(MAP_SHAPES),
                        help="runs of the map cases")
    parser.add_argument("--skip-map", action="store_true")
    parser.add_argument("--skip-study", action="store_true")
    parser.add_argument("--skip-co-design", action="store_true")
    parser.add_argument("--full-grid", action="store_true",
                        help="also the shipped study's 7 x 7 designs at 100 kg (its worker's memory after 49 designs)")
    parser.add_argument("--json", type=Path, help="write the numbers to this file")
    args = parser.parse_args(argv)
    numbers = {}
    if not args.skip_map:
        numbers["map"] = cases = map_cases(tuple(args.runs))
        table(f"running map at {PAYLOAD:g} kg, one process, one run per point (running_map, logged)",
              ("runs", "amplitudes x frequencies", "time [s]", "per run [ms]"),
              [(c["runs"], "x".join(map(str, c["shape"])), c["single_s"], 1e3 * c["single_s"] / c["runs"])
               for c in cases], 3)
        table(f"the same runs by protocol.run_batch, batches of {BATCH}",
              ("runs", "time [s]", "per run [ms]"),
              [(c["runs"], c["batched_s"], 1e3 * c["batched_s"] / c["runs"]) for c in cases], 2)
    if not args.skip_study:
        studies = STUDY_CASES + (((shipped_axes(), (PAYLOAD,)),) if args.full_grid else ())
        numbers["design_study"] = cases = study_cases(studies)
        table("design study, one process (the study's stages: grid, repairs, capacity)",
              ("designs", "payloads", "points", "time [s]", "per point [s]", "worker per point [s]",
               "peak worker memory [MB]", "verified"),
              [(c["designs"], len(c["payloads"]), c["points"], c["study_s"], c["study_s"] / c["points"],
                c["worker_s"] / c["points"], c["worker_peak_rss_mb"], c["verified"]) for c in cases], 4)
        peak = max((c["worker_peak_rss_mb"] for c in cases if c["worker_peak_rss_mb"] is not None), default=None)
        if peak is not None:
            print(f"  largest peak resident memory of a worker: {peak:.0f} MB, {peak / MEMORY_TARGET:.2f}x the "
                  f"{MEMORY_TARGET:g} MB (1 GB) target")
        for c in cases:
            if c["checks_failed"]:
                print(f"  {c['designs']} designs x {len(c['payloads'])} payloads: failed checks: "
                      + ", ".join(c["checks_failed"]))
    if not args.skip_co_design:
        numbers["co_design"] = done = co_design_cases()
        first = done["first_call"]
        print(f"\nco-design, first call of the process (k = 1, loading included): {first['wall_s']:.1f} s")
        table("co-design's joint NLP from the paper's design, one process",
              ("k", "NLP [s]", "attempts", "iterations", "per iteration [s]", "per payload [s]",
               "per iteration and payload [s]", "baselines [s]", "verification [s]", "status"),
              [co_design_row(c) for c in done["cases"]], 4)
    if args.json:
        args.json.write_text(json.dumps(numbers, indent=2, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
