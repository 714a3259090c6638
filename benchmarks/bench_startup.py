"""Benchmark: how fast the command line starts, as ratios to importing CasADi and NumPy on the same machine.

Issue 11, item 7. Targets: ``cargo-opt --help`` at most 2× and a warm
``cargo-opt simulate`` (its compiled libraries already in the JIT cache) at
most 4× the wall time of ``python -c "import casadi, numpy"``, the least any
command that computes must pay. The three commands run as fresh processes,
interleaved round by round so that a change of the machine's load touches
all three alike; the medians over the rounds and their ratios are printed.
Times on a shared machine are noisy: compare the ratios, not the seconds.

Run: ``python benchmarks/bench_startup.py [--rounds N]`` from the checkout
(its ``cargo_opt`` is the one timed).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SIMULATE = ["simulate", "--payload", "100", "--amplitude", "18", "--frequency", "2.62"]
COMMANDS = {
    "import casadi, numpy": [sys.executable, "-c", "import casadi, numpy"],
    "cargo-opt --help": [sys.executable, "-m", "cargo_opt", "--help"],
    "cargo-opt simulate (warm)": [sys.executable, "-m", "cargo_opt", *SIMULATE],
}
#: The most each command may take, as a multiple of the baseline (the issue's targets).
TARGETS = {"cargo-opt --help": 2.0, "cargo-opt simulate (warm)": 4.0}


def wall_time(command: list[str], env: dict) -> float:
    """Seconds from start to exit of ``command`` (output discarded; a failure stops the benchmark)."""
    started = time.perf_counter()
    subprocess.run(command, env=env, cwd=REPO, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7, help="rounds of the three commands (default 7)")
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    wall_time(COMMANDS["cargo-opt simulate (warm)"], env)  # warm: the JIT cache holds its libraries afterwards
    times: dict[str, list[float]] = {name: [] for name in COMMANDS}
    for _ in range(args.rounds):
        for name, command in COMMANDS.items():
            times[name].append(wall_time(command, env))
    baseline = statistics.median(times["import casadi, numpy"])
    print(f"median of {args.rounds} rounds (fresh processes, interleaved)")
    for name, values in times.items():
        median = statistics.median(values)
        ratio = median / baseline
        target = f"  target <= {TARGETS[name]:g}x: {'met' if ratio <= TARGETS[name] else 'NOT met'}" \
            if name in TARGETS else ""
        print(f"  {name:<28} {median:6.3f} s  {ratio:5.2f}x{target}")


if __name__ == "__main__":
    main()
