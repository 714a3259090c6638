"""Benchmark: the paper's brute-force search for the least TCOT at one design and payload against the optimiser.

Issues 5 and 19. Side by side in one process:

- **the paper's method**: the running map on the grid of Eqs. 18-19
  (A = 0..55 N m × f = f_nat ± 1 Hz in 0.1 Hz steps, 1176 protocol runs,
  ``analysis.running_map`` on all cores), filtered as the paper does
  (successful running only), its least TCOT;
- **the optimiser**: the gait finder ``optimisation.gait_finder.find_optimum``
  (its starts: the start scan, and away from Table I the path from it; the
  NLP, the orbit re-solve and Floquet analysis, and the simulator's proof,
  with any re-solve the proof asks for), in this process on one core.

Default: the paper's design at 100 kg. ``--design C,R`` (spring stiffness
[N m/rad], foot radius [m]), ``--payload KG`` and ``--max-spectral-radius``
benchmark a design away from Table I (issue 19: seconds, not minutes).

Targets: the optimiser's TCOT_min at most the best successful grid point's,
in at least 60× less wall time (issue 22; issues 5 and 19 asked for 20×). The optimiser runs twice: the first call of
the process also builds the model's CasADi Functions and loads (or, on a new
machine, compiles) the simulator's and the node flows' libraries, the second
is what every further payload of a sweep costs; both ratios are printed. Printed: both TCOTs and their (A, f), both
wall times and their ratio (the optimiser's CPU time beside its wall time), the optimiser's time split into
its stages.
Run: ``python benchmarks/bench_min_tcot.py [--nodes N] [--design C,R] [--payload KG]
[--max-spectral-radius RHO] [--filter refine|report] [--json FILE]``
(a few minutes: the map dominates).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.models.cargo.paper.running_map import paper_grid, running_map
from cargo_opt.analysis.sweep import Executor
from cargo_opt.hybrid.node_flows import clear_flow_caches
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.optimisation.gait_finder import find_optimum
from cargo_opt.optimisation.min_tcot import MinTcotOptions

PAYLOAD = 100.0  # [kg]
TARGET_RATIO = 60.0  # issue 22 (issues 5 and 19: 20)


def brute_force(parameters: CargoParameters, payload: float, protocol: Protocol) -> tuple[float, dict]:
    """Wall time [s] of the paper's grid at ``payload`` and its least successful TCOT with (A, f)."""
    grid = paper_grid(parameters, payload)
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        result = running_map(parameters, payload, grid, protocol, Path(folder) / "map.jsonl",
                             Executor("local"), progress=False)
        elapsed = time.perf_counter() - started
    summary = result.summary()
    return elapsed, {"runs": summary["points"], "successful": summary["classes"]["successful_running"],
                     "tcot_min": summary["tcot_min"]}


def optimiser(parameters: CargoParameters, payload: float, options: MinTcotOptions,
              protocol: Protocol) -> tuple[float, float, dict]:
    """Wall and CPU time [s] of one verified optimum at ``payload`` (model build included) and its record.

    The node flows' kept values and Jacobians are cleared first, so that a
    repeated call integrates as much as the first (as a sweep's next payload does).
    """
    started, cpu = time.perf_counter(), time.process_time()
    model = cargo_model(parameters.as_dict())
    clear_flow_caches(model.system)
    record = find_optimum(model, payload, options, protocol).as_dict()
    return time.perf_counter() - started, time.process_time() - cpu, record


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=MinTcotOptions.nodes_per_segment,
                        help="shooting nodes per segment of the NLP")
    parser.add_argument("--design", help="spring stiffness [N m/rad] and foot radius [m], e.g. 1850,0.49 "
                                         "(default: Table I)")
    parser.add_argument("--payload", type=float, default=PAYLOAD, help="payload [kg] (default 100)")
    parser.add_argument("--max-spectral-radius", type=float, help="the NLP's stability margin (default: none)")
    parser.add_argument("--filter", choices=("refine", "report"), default="refine",
                        help="protocol_filter of the optimum (default refine, as min-tcot)")
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    protocol = Protocol()
    design = {}
    if args.design:
        stiffness, radius = (float(v) for v in args.design.split(","))
        design = {"spring_stiffness": stiffness, "foot_radius": radius}
    parameters = CargoParameters.from_mapping(design)
    payload = args.payload
    options = MinTcotOptions(nodes_per_segment=args.nodes, max_spectral_radius=args.max_spectral_radius,
                             protocol_filter=args.filter)
    cold_s, _, record = optimiser(parameters, payload, options, protocol)
    ours_s, ours_cpu, record = optimiser(parameters, payload, options, protocol)
    grid_s, grid = brute_force(parameters, payload, protocol)
    best = grid["tcot_min"] or {"value": float("nan"), "amplitude": float("nan"), "frequency": float("nan")}
    ratio, cold_ratio = grid_s / ours_s, grid_s / cold_s
    where = ", ".join(f"{k} = {v:g}" for k, v in design.items()) or "Table I"
    print(f"least TCOT at {payload:g} kg, {where}")
    print(f"  paper's grid + filter  TCOT {best['value']:.5f} at A = {best['amplitude']:g} N m, "
          f"f = {best['frequency']:.4f} Hz   ({grid['successful']} of {grid['runs']} runs successful, "
          f"{grid_s:.1f} s on {os.cpu_count()} cores)")
    print(f"  optimiser              TCOT {record['tcot']:.5f} at A = {record['amplitude']:.3f} N m, "
          f"f = {record['frequency']:.4f} Hz   ({ours_s:.2f} s on 1 core, CPU {ours_cpu:.2f} s; {record['status']}; "
          f"the first call "
          f"of the process {cold_s:.2f} s)")
    stages = ", ".join(f"{name} {seconds:.2f} s" for name, seconds in record["timings"].items())
    starts = "; ".join(f"{s.get('label') or s['kind']}: {s['status']}" for s in record["search"]["starts"])
    print(f"    the answer's stages: {stages}; NLP solves: "
          + ", ".join(f"h_min {r['min_hop_height'] * 1e3:.4f} mm: {r['iterations']} iterations"
                      for r in record["refinements"]))
    print(f"    the finder's starts: {starts}")
    print(f"  TCOT: optimiser <= grid: {record['tcot'] <= best['value']} "
          f"({(best['value'] - record['tcot']) / best['value'] * 100:.2f} % lower)")
    for label, value in (("", ratio), (", first call of the process", cold_ratio)):
        print(f"  wall time ratio grid/optimiser{label} {value:.1f}x (target >= {TARGET_RATIO:g}x: "
              f"{'met' if value >= TARGET_RATIO else 'NOT met'})")
    if args.json:
        args.json.write_text(json.dumps({"grid_s": grid_s, "grid": grid, "optimiser_s": ours_s,
                                         "optimiser_first_call_s": cold_s, "optimiser_cpu_s": ours_cpu,
                                         "first_call_ratio": cold_ratio,
                                         "optimum": {k: record[k] for k in ("tcot", "amplitude", "frequency",
                                                                             "status", "timings", "refinements")},
                                         "ratio": ratio}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
