"""Benchmark: one 50-cycle protocol run, cargo_opt against the scipy baseline, at equal accuracy.

The run (issue 3, item 6): payload 100 kg, T_hip = A sin(2π f t) with
A = 30 N m and f = 2.6 Hz, 50 torque cycles from the static equilibrium,
the last 25 analysed (TCOT = mean over the analysed steps, speed = mean COM
speed over the analysed cycles).

* **ours**: ``cargo_opt.models.cargo.paper.protocol.run`` with ``Protocol(rtol, atol)``
  and the default simulator (compiled DOP853, ``cargo_opt.hybrid.compiled``),
  so the time includes the protocol's post-processing (trajectory, step and
  cycle metrics, classification) besides the simulation; both are printed.
  Warm: the simulator of each tolerance has run once before it is timed and
  the JIT cache holds the compiled Functions (no compile time included).
  Cold numbers come from fresh processes (see ``cold_start``): an empty JIT
  cache (compile time included), a filled one, and JIT off.
* **baseline**: ``benchmarks/scipy_baseline.py``'s ``run_protocol`` (plain
  numpy + ``solve_ivp``, DOP853), which returns the same two numbers.

Accuracy is measured against a tight reference: ours at rtol 1e-12. The
baseline at rtol 1e-12 is computed beside it and must agree (speed to ~1e-12;
TCOT to ~1e-7, the baseline's TCOT converging slowly because it integrates
the supply energy from t = 0 under a relative tolerance, so its error
control is relative to the whole run's energy; the self-convergence of both
references is printed). Each simulator is then swept over tolerances
(atol = rtol·1e-2); wall time is the median of ``--repeats`` runs. Reported:
the wall-time ratio at equal tolerances (rtol 1e-8 both) and at matched
accuracy (for each target relative error, the fastest tolerance of each
whose TCOT and speed errors both meet it).

**Batched runs** (issue 22): the same run ``--batch`` times by
``protocol.run_batch`` (``Simulator.run_batch`` underneath: each completed
run's samples and event log as arrays, no event objects; the metrics over
whole columns) against ``protocol.run`` one at a time, interleaved in this
process, with where a batched run's time goes (simulation in C, the static
equilibrium it starts from, the post-processing), and the simulation of a
simulator whose quadratures' switches split the steps
(``quadratures_apart=False``) against the default's; ``--batch-only``
skips the rest.

Run: ``python benchmarks/bench_simulator.py [--repeats 5] [--cpu 1] [--json FILE]``
(about a minute; ``--quick`` for a shorter sweep). Wall times on a
shared virtual machine vary by tens of percent from process to process (on
this one, one vCPU runs CasADi code up to 1.6× slower at times); the runs are
interleaved so that both simulators see the same conditions, and the CPU-time
ratio is printed beside the wall-time one.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import scipy_baseline  # noqa: E402

PAYLOAD, AMPLITUDE, FREQUENCY, CYCLES, ANALYSED = 100.0, 30.0, 2.6, 50, 25
REFERENCE_RTOL = 1e-12
TARGETS = (1e-4, 1e-6)
EQUAL_RTOL = 1e-8


def atol_of(rtol: float) -> float:
    return rtol * 1e-2


# --------------------------------------------------------------------------- one run of each


class Ours:
    """cargo_opt's protocol run; the model is built once (as a sweep worker does)."""

    name = "ours"

    def __init__(self):
        from cargo_opt.models.cargo import CargoModel

        self.model = CargoModel()

    def run(self, rtol: float) -> dict:
        from cargo_opt.models.cargo.paper.protocol import Protocol, run

        cpu, started = time.process_time(), time.perf_counter()
        result = run(self.model, PAYLOAD, AMPLITUDE, FREQUENCY,
                     Protocol(cycles=CYCLES, analysed=ANALYSED, rtol=rtol, atol=atol_of(rtol)), keep_simulation=True)
        wall, cpu = time.perf_counter() - started, time.process_time() - cpu
        if result.simulation is None or not result.simulation.ok:
            raise RuntimeError(f"ours failed at rtol {rtol:g}: {result.reason}")
        stats = result.simulation.stats
        return {"tcot": result.summary["tcot"], "speed": result.summary["speed"], "wall_time": wall, "cpu_time": cpu,
                "simulation_time": stats["wall_time"], "events": stats["events"],
                "integrator_calls": stats["integrator_calls"], "classification": result.classification}


class Baseline:
    name = "baseline"

    def run(self, rtol: float) -> dict:
        cpu = time.process_time()
        out = scipy_baseline.run_protocol(PAYLOAD, AMPLITUDE, FREQUENCY, CYCLES, ANALYSED, rtol=rtol,
                                          atol=atol_of(rtol))
        return {"tcot": out["tcot"], "speed": out["speed"], "wall_time": out["wall_time"],
                "cpu_time": time.process_time() - cpu, "events": out["events"], "n_rhs": out["n_rhs"]}


def sweep(simulators, rtols: list[float], repeats: int) -> dict[str, list[dict]]:
    """Every (simulator, rtol) run ``repeats`` times, interleaved so that all see the same machine load.

    Ours runs once per tolerance first (building that tolerance's integrators,
    loading the compiled Functions), untimed. Each row: the last run's numbers
    with the median (and min) wall and CPU times.
    """
    for sim in simulators:
        if sim.name == "ours":
            for rtol in rtols:
                sim.run(rtol)
    runs = {(sim.name, rtol): [] for sim in simulators for rtol in rtols}
    for _ in range(repeats):
        for rtol in rtols:
            for sim in simulators:
                runs[sim.name, rtol].append(sim.run(rtol))
    rows = {sim.name: [] for sim in simulators}
    for (name, rtol), done in runs.items():
        row = dict(done[-1], rtol=rtol)
        for key in ("wall_time", "cpu_time", "simulation_time"):
            if key in row:
                row[key] = statistics.median(r[key] for r in done)
        row["wall_time_min"] = min(r["wall_time"] for r in done)
        if "simulation_time" in row:
            row["postprocessing_time"] = statistics.median(r["wall_time"] - r["simulation_time"] for r in done)
        rows[name].append(row)
    return rows


def relative_error(value: float, reference: float) -> float:
    return abs(value / reference - 1.0)


# --------------------------------------------------------------------------- batched runs


def batched(count: int, repeats: int, rtol: float = EQUAL_RTOL) -> dict:
    """Per-run wall time [s] of ``count`` runs by protocol.run_batch against protocol.run, interleaved; medians.

    Also the parts of each, per run: the simulation (Simulator.run_batch,
    arrays; Simulator.run, a SimulationResult with event objects) and the
    protocol's post-processing of its result (``protocol.analyse``). The
    batch solves the static equilibrium once (all its runs share it), the
    single runs once each.
    """
    from cargo_opt.hybrid import Simulator
    from cargo_opt.models.cargo import CargoModel
    from cargo_opt.models.cargo.disturbances import DisturbedRun
    from cargo_opt.models.cargo.paper import protocol as running
    from cargo_opt.models.cargo.statics import equilibrium

    model = CargoModel()
    settings = running.Protocol(cycles=CYCLES, analysed=ANALYSED, rtol=rtol, atol=atol_of(rtol))
    p = running.operating_vector(model, PAYLOAD, AMPLITUDE, FREQUENCY)
    sim = settings.simulator(model)
    split = Simulator(model.system, rtol=sim.rtol, atol=sim.atol, quadratures_apart=False)
    x0 = equilibrium(model, p).state
    run = (x0, "roll", CYCLES / FREQUENCY, p)
    step = 1.0 / (FREQUENCY * settings.samples_per_cycle)
    logged, result = sim.run_batch([run], output_step=step)[0], sim.run(*run, output_step=step)
    split.run(*run, output_step=step)  # its library loaded before the timing

    def analysed(simulated):
        return running.analyse(model, DisturbedRun(simulated, [(simulated.t.size, p)], []), p, settings)

    single, batch = running.run(model, PAYLOAD, AMPLITUDE, FREQUENCY, settings), running.run_batch(model, [p], settings)
    if single.as_dict() | {"wall_time": 0} != batch[0].as_dict() | {"wall_time": 0}:
        raise RuntimeError("the batched run differs from the single one")
    parts = {"single run": lambda: [running.run(model, PAYLOAD, AMPLITUDE, FREQUENCY, settings) for _ in range(count)],
             "batched run": lambda: running.run_batch(model, [p] * count, settings),
             "single: simulation": lambda: [sim.run(*run, output_step=step) for _ in range(count)],
             "batched: simulation": lambda: sim.run_batch([run] * count, output_step=step),
             "single, steps split: sim.": lambda: [split.run(*run, output_step=step) for _ in range(count)],
             "single: post-processing": lambda: [analysed(result) for _ in range(count)],
             "batched: post-processing": lambda: [analysed(logged) for _ in range(count)],
             "static equilibrium": lambda: [equilibrium(model, p) for _ in range(count)]}
    times = {name: [] for name in parts}
    for _ in range(repeats):
        for name, call in parts.items():
            started, cpu = time.perf_counter(), time.process_time()
            call()
            times[name].append(((time.perf_counter() - started) / count, (time.process_time() - cpu) / count))
    out = {name: statistics.median(wall for wall, _ in values) for name, values in times.items()}
    out.update({f"{name} (cpu)": statistics.median(c for _, c in values) for name, values in times.items()})
    out["ratio"] = out["single run"] / out["batched run"]
    out["ratio split/apart"] = out["single, steps split: sim."] / out["single: simulation"]
    out["ratio (cpu)"] = out["single run (cpu)"] / out["batched run (cpu)"]
    return out


def print_batched(numbers: dict, count: int, repeats: int) -> None:
    print(f"\nBatched runs ({count} runs per call, median of {repeats}, rtol {EQUAL_RTOL:g}; per run, "
          "wall (CPU) time):")
    for name, value in numbers.items():
        if not name.startswith("ratio") and not name.endswith("(cpu)"):
            print(f"  {name:26s} {value * 1e3:7.2f} ms ({numbers[name + ' (cpu)'] * 1e3:6.2f} ms)")
    print(f"  ratio split/apart        {numbers['ratio split/apart']:7.2f}x   (the simulation with the quadratures' "
          "switches splitting the steps, against them integrated apart: the default)")
    print(f"  ratio single/batched     {numbers['ratio']:7.2f}x ({numbers['ratio (cpu)']:.2f}x)   (target: one run "
          f"<= 10 ms warm with its metrics: {numbers['batched run'] * 1e3 / 10:.2f} of it)")


# --------------------------------------------------------------------------- cold start (fresh processes)

COLD_PROBE = """
import json, time
started = time.perf_counter()
from cargo_opt.models.cargo.paper.protocol import Protocol, run
from cargo_opt.models.cargo import CargoModel
from cargo_opt.hybrid import jit
model = CargoModel()
built = time.perf_counter()
result = run(model, {payload}, {amplitude}, {frequency}, Protocol(rtol={rtol}, atol={atol}))
first = time.perf_counter()
run(model, {payload}, {amplitude}, {frequency}, Protocol(rtol={rtol}, atol={atol}))
second = time.perf_counter()
print(json.dumps({{"imports_and_model": built - started, "first_run": first - built, "second_run": second - first,
                  "jit": jit.stats, "tcot": result.summary["tcot"]}}))
"""


def cold_start(rtol: float = EQUAL_RTOL) -> dict:
    """First and second run in fresh processes: empty JIT cache, filled cache, JIT off."""
    code = COLD_PROBE.format(payload=PAYLOAD, amplitude=AMPLITUDE, frequency=FREQUENCY, rtol=rtol, atol=atol_of(rtol))
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for label, env in (("empty JIT cache", {"CARGO_OPT_JIT_CACHE": cache}),
                           ("filled JIT cache", {"CARGO_OPT_JIT_CACHE": cache}),
                           ("JIT off", {"CARGO_OPT_JIT": "0"})):
            proc = subprocess.run([sys.executable, "-c", code], env={**os.environ, **env}, capture_output=True,
                                  text=True, timeout=600)
            if proc.returncode != 0:
                raise RuntimeError(f"cold-start probe failed ({label}): {proc.stderr[-2000:]}")
            out[label] = json.loads(proc.stdout.strip().splitlines()[-1])
    return out


# --------------------------------------------------------------------------- report


def fastest_meeting(rows: list[dict], target: float) -> dict | None:
    ok = [r for r in rows if max(r["tcot_error"], r["speed_error"]) <= target]
    return min(ok, key=lambda r: r["wall_time"]) if ok else None


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="timed runs per tolerance (median reported)")
    parser.add_argument("--cpu", type=int, help="pin this process (and the cold-start probes) to this CPU")
    parser.add_argument("--rtols", type=str, default="1e-5,1e-6,1e-7,1e-8,1e-9,1e-10,1e-11",
                        help="comma-separated relative tolerances of the sweep (atol = rtol·1e-2)")
    parser.add_argument("--quick", action="store_true", help="sweep 1e-6, 1e-8, 1e-10 only, 1 repeat, no cold start")
    parser.add_argument("--no-cold", action="store_true", help="skip the fresh-process cold-start measurements")
    parser.add_argument("--json", type=Path, help="write all numbers to this file")
    parser.add_argument("--batch", type=int, default=24, help="runs per batched call (default 24)")
    parser.add_argument("--batch-only", action="store_true", help="only the batched against single runs")
    args = parser.parse_args(argv)
    if args.cpu is not None:
        os.sched_setaffinity(0, {args.cpu})  # inherited by the cold-start probes
    batch = batched(args.batch, max(1, args.repeats))
    print_batched(batch, args.batch, max(1, args.repeats))
    if args.batch_only:
        if args.json:
            args.json.write_text(json.dumps({"batched": batch}, indent=2))
        return {"batched": batch}
    rtols = [1e-6, 1e-8, 1e-10] if args.quick else [float(v) for v in args.rtols.split(",")]
    repeats = 1 if args.quick else max(1, args.repeats)
    if EQUAL_RTOL not in rtols:
        rtols.append(EQUAL_RTOL)
    rtols.sort(reverse=True)

    print(f"Cargo protocol run: {PAYLOAD:g} kg, A = {AMPLITUDE:g} N m, f = {FREQUENCY:g} Hz, "
          f"{CYCLES} cycles, last {ANALYSED} analysed; atol = rtol·1e-2; "
          f"wall time = median of {repeats} runs, interleaved, on this machine ({os.cpu_count()} cores)")
    ours, baseline = Ours(), Baseline()

    # reference
    print(f"\nReference (rtol {REFERENCE_RTOL:g}; self-convergence against rtol {REFERENCE_RTOL * 10:g}):")
    references = {}
    for sim in (ours, baseline):
        tight, looser = sim.run(REFERENCE_RTOL), sim.run(REFERENCE_RTOL * 10)
        references[sim.name] = {"tcot": tight["tcot"], "speed": tight["speed"], "wall_time": tight["wall_time"],
                                "tcot_self": relative_error(looser["tcot"], tight["tcot"]),
                                "speed_self": relative_error(looser["speed"], tight["speed"])}
        r = references[sim.name]
        print(f"  {sim.name:9s} TCOT {r['tcot']:.12f}  speed {r['speed']:.12f} m/s   "
              f"(self-convergence: TCOT {r['tcot_self']:.1e}, speed {r['speed_self']:.1e})")
        r["looser"] = {"tcot": looser["tcot"], "speed": looser["speed"]}
    ref = references["ours"]
    base = references["baseline"]
    agree = {"tcot": relative_error(base["tcot"], ref["tcot"]), "speed": relative_error(base["speed"], ref["speed"]),
             "tcot_baseline_looser": relative_error(base["looser"]["tcot"], ref["tcot"])}
    print(f"  baseline vs ours at rtol {REFERENCE_RTOL:g}: TCOT differs by {agree['tcot']:.1e} (relative), speed by "
          f"{agree['speed']:.1e}; the baseline's TCOT at rtol {REFERENCE_RTOL * 10:g} by "
          f"{agree['tcot_baseline_looser']:.1e}")
    print(f"  errors below are against ours at rtol {REFERENCE_RTOL:g} (self-converged)")

    # sweep
    rows = sweep((ours, baseline), rtols, repeats)
    for row in rows["ours"] + rows["baseline"]:
        row.update(tcot_error=relative_error(row["tcot"], ref["tcot"]),
                   speed_error=relative_error(row["speed"], ref["speed"]))

    print("\nTolerance sweep (warm; ours = protocol.run = simulation + post-processing; wall time, "
          "median; ratio = baseline/ours in wall (CPU) time):")
    print(f"  {'rtol':>7} | {'ours [s]':>8} {'(sim':>6} {'post)':>6} {'TCOT err':>9} {'speed err':>9} | "
          f"{'baseline [s]':>12} {'TCOT err':>9} {'speed err':>9} | {'ratio':>11}")
    for a, b in zip(rows["ours"], rows["baseline"]):
        print(f"  {a['rtol']:7.0e} | {a['wall_time']:8.3f} {a['simulation_time']:6.3f} {a['postprocessing_time']:6.3f} "
              f"{a['tcot_error']:9.1e} {a['speed_error']:9.1e} | {b['wall_time']:12.3f} {b['tcot_error']:9.1e} "
              f"{b['speed_error']:9.1e} | {b['wall_time'] / a['wall_time']:4.1f}x "
              f"({b['cpu_time'] / a['cpu_time']:.1f}x)")

    summary = {}
    equal = [(a, b) for a, b in zip(rows["ours"], rows["baseline"]) if a["rtol"] == EQUAL_RTOL][0]
    summary["equal_tolerance"] = {"rtol": EQUAL_RTOL, "ours": equal[0]["wall_time"], "baseline": equal[1]["wall_time"],
                                  "ratio": equal[1]["wall_time"] / equal[0]["wall_time"],
                                  "ratio_cpu": equal[1]["cpu_time"] / equal[0]["cpu_time"],
                                  "ratio_simulation_only": equal[1]["wall_time"] / equal[0]["simulation_time"]}
    print("\nWall-time ratio (baseline / ours; > 1: ours faster by that factor):")
    e = summary["equal_tolerance"]
    print(f"  equal tolerances (rtol {EQUAL_RTOL:g} both):   ours {e['ours']:.3f} s, baseline {e['baseline']:.3f} s  "
          f"-> {e['ratio']:.1f}x (CPU time {e['ratio_cpu']:.1f}x; ours' simulation alone: "
          f"{e['ratio_simulation_only']:.1f}x)")
    summary["matched_accuracy"] = {}
    for target in TARGETS:
        a, b = fastest_meeting(rows["ours"], target), fastest_meeting(rows["baseline"], target)
        entry = {"target": target, "ours_rtol": a and a["rtol"], "ours": a and a["wall_time"],
                 "baseline_rtol": b and b["rtol"], "baseline": b and b["wall_time"],
                 "ratio": (b["wall_time"] / a["wall_time"]) if a and b else None,
                 "ratio_cpu": (b["cpu_time"] / a["cpu_time"]) if a and b else None}
        summary["matched_accuracy"][f"{target:g}"] = entry
        if a and b:
            print(f"  matched accuracy {target:.0e} (TCOT and speed): ours rtol {a['rtol']:.0e} {a['wall_time']:.3f} "
                  f"s, "
                  f"baseline rtol {b['rtol']:.0e} {b['wall_time']:.3f} s  -> {entry['ratio']:.1f}x "
                  f"(CPU time {entry['ratio_cpu']:.1f}x)")
        else:
            missing = " and ".join(n for n, r in (("ours", a), ("baseline", b)) if r is None)
            print(f"  matched accuracy {target:.0e}: no swept tolerance of {missing} meets it")

    cold = None
    if not (args.quick or args.no_cold):
        cold = cold_start()
        print(f"\nCold start, fresh processes (ours, rtol {EQUAL_RTOL:g}; first run includes building and loading "
              "or compiling the Functions):")
        for label, c in cold.items():
            j = c["jit"]
            jit_note = (f"compiled {j['compiled']} Functions in {j['compile_time']:.1f} s" if j["compiled"] else
                        f"loaded {j['loaded']} compiled Functions" if j["loaded"] else "no compiled Functions")
            print(f"  {label:17s} imports+model {c['imports_and_model']:.2f} s, first run {c['first_run']:.2f} s, "
                  f"second run {c['second_run']:.3f} s ({jit_note})")

    result = {"run": {"payload_mass": PAYLOAD, "amplitude": AMPLITUDE, "frequency": FREQUENCY, "cycles": CYCLES,
                      "analysed": ANALYSED}, "repeats": repeats, "reference": references,
              "reference_agreement": agree, "sweep": rows, "summary": summary, "cold_start": cold, "batched": batch}
    if args.json:
        args.json.write_text(json.dumps(result, indent=2))
        print(f"\nwrote {args.json}")
    return result


if __name__ == "__main__":
    main()
