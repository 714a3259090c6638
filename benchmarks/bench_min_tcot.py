"""Benchmark: the paper's brute-force search for the least TCOT at 100 kg against the optimiser.

Issue 5, item 4. Side by side in one process:

- **the paper's method**: the running map on the grid of Eqs. 18-19
  (A = 0..55 N m × f = f_nat ± 1 Hz in 0.1 Hz steps, 1176 protocol runs,
  ``analysis.running_map`` on all cores), filtered as the paper does
  (successful running only), its least TCOT;
- **the optimiser**: ``optimisation.optimum.optimise_payload`` (start search
  by protocol runs, the NLP, the orbit re-solve and Floquet analysis, and the
  simulator's proof, with any re-solve the proof asks for), in this process
  on one core.

Targets: the optimiser's TCOT_min at most the best successful grid point's,
in at least 20× less wall time. The optimiser runs twice: the first call of
the process also builds the model's CasADi Functions and loads (or, on a new
machine, compiles) the simulator's and the node flows' libraries, the second
is what every further payload of a sweep costs; both ratios are printed. Printed: both TCOTs and their (A, f), both
wall times and their ratio, the optimiser's time split into its stages.
Run: ``python benchmarks/bench_min_tcot.py [--nodes N] [--json FILE]``
(a few minutes: the map dominates).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from cargo_opt.analysis.model_cache import cargo_model
from cargo_opt.analysis.protocol import Protocol
from cargo_opt.analysis.running_map import paper_grid, running_map
from cargo_opt.analysis.sweep import Executor
from cargo_opt.hybrid.node_flows import clear_flow_caches
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.optimum import optimise_payload

PAYLOAD = 100.0  # [kg]
TARGET_RATIO = 20.0


def brute_force(protocol: Protocol) -> tuple[float, dict]:
    """Wall time [s] of the paper's grid at PAYLOAD and its least successful TCOT with (A, f)."""
    grid = paper_grid(CargoParameters(), PAYLOAD)
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        result = running_map(CargoParameters(), PAYLOAD, grid, protocol, Path(folder) / "map.jsonl",
                             Executor("local"), progress=False)
        elapsed = time.perf_counter() - started
    summary = result.summary()
    return elapsed, {"runs": summary["points"], "successful": summary["classes"]["successful_running"],
                     "tcot_min": summary["tcot_min"]}


def optimiser(options: MinTcotOptions, protocol: Protocol) -> tuple[float, dict]:
    """Wall time [s] of one verified optimum at PAYLOAD (model build included) and its record.

    The node flows' kept values and Jacobians are cleared first, so that a
    repeated call integrates as much as the first (as a sweep's next payload does).
    """
    started = time.perf_counter()
    model = cargo_model({})
    clear_flow_caches(model.system)
    record = optimise_payload(model, PAYLOAD, options, protocol).as_dict()
    return time.perf_counter() - started, record


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, default=MinTcotOptions.nodes_per_segment,
                        help="shooting nodes per segment of the NLP")
    parser.add_argument("--json", type=Path, help="also write the numbers to this JSON file")
    args = parser.parse_args(argv)
    protocol = Protocol()
    options = MinTcotOptions(nodes_per_segment=args.nodes)
    cold_s, record = optimiser(options, protocol)
    ours_s, record = optimiser(options, protocol)
    grid_s, grid = brute_force(protocol)
    best = grid["tcot_min"]
    ratio, cold_ratio = grid_s / ours_s, grid_s / cold_s
    print(f"least TCOT at {PAYLOAD:g} kg")
    print(f"  paper's grid + filter  TCOT {best['value']:.5f} at A = {best['amplitude']:g} N m, "
          f"f = {best['frequency']:.4f} Hz   ({grid['successful']} of {grid['runs']} runs successful, "
          f"{grid_s:.1f} s on {os.cpu_count()} cores)")
    print(f"  optimiser              TCOT {record['tcot']:.5f} at A = {record['amplitude']:.3f} N m, "
          f"f = {record['frequency']:.4f} Hz   ({ours_s:.2f} s on 1 core; {record['status']}; the first call "
          f"of the process {cold_s:.2f} s)")
    stages = ", ".join(f"{name} {seconds:.1f} s" for name, seconds in record["timings"].items())
    print(f"    stages: {stages}; NLP solves: "
          + ", ".join(f"h_min {r['min_hop_height'] * 1e3:.4f} mm: {r['iterations']} iterations"
                      for r in record["refinements"]))
    print(f"  TCOT: optimiser <= grid: {record['tcot'] <= best['value']} "
          f"({(best['value'] - record['tcot']) / best['value'] * 100:.2f} % lower)")
    for label, value in (("", ratio), (", first call of the process", cold_ratio)):
        print(f"  wall time ratio grid/optimiser{label} {value:.1f}x (target >= {TARGET_RATIO:g}x: "
              f"{'met' if value >= TARGET_RATIO else 'NOT met'})")
    if args.json:
        args.json.write_text(json.dumps({"grid_s": grid_s, "grid": grid, "optimiser_s": ours_s,
                                         "optimiser_first_call_s": cold_s, "first_call_ratio": cold_ratio,
                                         "optimum": {k: record[k] for k in ("tcot", "amplitude", "frequency",
                                                                             "status", "timings", "refinements")},
                                         "ratio": ratio}, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
