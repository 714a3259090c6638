"""Benchmark: the design study's cost per warm-started optimum and for the shipped 7 × 7 × 4 study.

Speed targets (ratios printed, nothing asserted):

- **one warm-started minimum-TCOT solve inside a design study**, including
  its verification: the median worker wall time (from the study's own log)
  of the points continued from a neighbouring design's optimum, in a
  ``--small`` × ``--small`` study around Table I (factors 1 ± 0.1 k) at
  100 kg on one process, against 0.5 s;
- **the shipped study** ``problems/design_study.yaml`` end to end (7 × 7
  designs × 4 payloads with the stability margin, the repairs, the payload
  capacity of every design and the co-design step), on the file's workers,
  against 5 min (issue 22): the stages as the solve times them.

For both, the largest peak resident memory of a process that computed a
point (result.json's ``record.sweep.worker_peak_rss_mb``, from the logs)
against issue 22's 1 GB per worker.

Both run ``cargo-opt solve`` in a fresh temporary folder (no log to
resume), so what is timed is the product's own path. Run from the
repository root: ``python benchmarks/bench_design_study.py [--small 3]
[--skip-full] [--json FILE]``.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SHIPPED = REPO / "problems" / "design_study.yaml"
PAYLOAD = 100.0  # [kg]
SOLVE_TARGET = 0.5  # [s]
STUDY_TARGET = 300.0  # [s]
MEMORY_TARGET = 1024.0  # [MB] peak resident memory of one worker process (1 GB)


def solve_problem(problem: Path, out: Path) -> float:
    """Wall time [s] of ``cargo-opt solve problem --out out`` (its failure raised with its stderr)."""
    started = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "cargo_opt", "solve", str(problem), "--out", str(out)],
                          capture_output=True, text=True)
    if done.returncode not in (0, 3):  # 3: a check failed, the numbers are still written
        raise SystemExit(f"cargo-opt solve {problem} failed (exit {done.returncode}):\n{done.stderr}")
    return time.perf_counter() - started


def warm_solves(size: int) -> dict:
    """The worker wall times [s] of the points a ``size`` × ``size`` study at PAYLOAD continued from a neighbour."""
    factors = [round(1 + 0.1 * (k - size // 2), 6) for k in range(size)]
    with tempfile.TemporaryDirectory() as folder:
        problem = Path(folder) / "small.yaml"
        problem.write_text("kind: design_study\n"
                           f"grid: {{spring_stiffness: {[round(2276 * f, 6) for f in factors]}, "
                           f"foot_radius: {[round(0.42 * f, 6) for f in factors]}}}\n"
                           f"payloads: [{PAYLOAD:g}]\ncapacity: {{cap: {PAYLOAD:g}}}\nco_design: {{objective: none}}\n"
                           "execution: {workers: 1}\n")
        solve_problem(problem, Path(folder) / "out")
        lines = (Path(folder) / "out" / "design_study.jsonl").read_text().splitlines()[1:]
        sweep = json.loads((Path(folder) / "out" / "result.json").read_text())["record"]["sweep"]
    entries = [json.loads(line) for line in lines]
    continued = [e for e in entries if e["status"] == "ok" and e["result"].get("stage") != "seed"]
    wall = [e["wall_time"] for e in continued]
    stages = {stage: statistics.median(e["result"]["timings"].get(stage, 0.0) for e in continued)
              for stage in ("nlp", "verification")}
    return {"continued": len(continued), "median_s": statistics.median(wall), "min_s": min(wall),
            "max_s": max(wall), "median_stages_s": stages,
            "verified": sum(bool(e["result"].get("verified")) for e in continued),
            "worker_peak_rss_mb": sweep["worker_peak_rss_mb"]}


def shipped_study() -> dict:
    """Wall time [s] of the shipped study end to end, with the stages its result.json times."""
    with tempfile.TemporaryDirectory() as folder:
        wall = solve_problem(SHIPPED, Path(folder) / "out")
        result = json.loads((Path(folder) / "out" / "result.json").read_text())
    record = result["record"]
    return {"designs": len(record["designs"]), "payloads": len(record["grid"]["payloads"]), "wall_s": wall,
            "worker_peak_rss_mb": record["sweep"]["worker_peak_rss_mb"],
            "stages_s": result["provenance"]["timings_s"],
            "checks_failed": [c["name"] for c in result["checks"] if not c["passed"]]}


def memory_line(numbers: dict) -> str:
    """The printed line of a study's largest worker peak memory against MEMORY_TARGET."""
    peak = numbers["worker_peak_rss_mb"]
    if peak is None:
        return "  peak resident memory of a worker: not in the logs"
    return (f"  peak resident memory of a worker: {peak:.0f} MB, {peak / MEMORY_TARGET:.2f}x the "
            f"{MEMORY_TARGET:g} MB (1 GB) target")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--small", type=int, default=3, help="designs per axis of the warm-solve study")
    parser.add_argument("--skip-full", action="store_true", help="only the warm-solve measurement")
    parser.add_argument("--json", type=Path, help="write the numbers to this file")
    args = parser.parse_args()
    numbers = {"warm_solve": warm_solves(args.small)}
    warm = numbers["warm_solve"]
    print(f"warm-started solve in a design study ({warm['continued']} designs continued from a neighbour at "
          f"{PAYLOAD:g} kg, one process): median {warm['median_s']:.3f} s (min {warm['min_s']:.3f}, max "
          f"{warm['max_s']:.3f}); {warm['verified']} verified; median stages "
          + ", ".join(f"{k} {v:.3f} s" for k, v in warm["median_stages_s"].items())
          + f"; {warm['median_s'] / SOLVE_TARGET:.2f}x the {SOLVE_TARGET} s target")
    print(memory_line(warm))
    if not args.skip_full:
        numbers["shipped_study"] = full = shipped_study()
        print(f"shipped study, {full['designs']} designs x {full['payloads']} payloads end to end: "
              f"{full['wall_s']:.1f} s "
              "(" + ", ".join(f"{k} {v:.1f} s" for k, v in full["stages_s"].items()) + "); "
              f"{full['wall_s'] / STUDY_TARGET:.2f}x the {STUDY_TARGET:g} s target"
              + (f"; failed checks: {', '.join(full['checks_failed'])}" if full["checks_failed"] else ""))
        print(memory_line(full))
    if args.json:
        args.json.write_text(json.dumps(numbers, indent=2) + "\n")


if __name__ == "__main__":
    main()
