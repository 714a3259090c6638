"""The ``cargo-opt`` command line: ``info``, ``simulate``, ``min-tcot``, ``solve``, ``validate``, ``list``, ``kinds``.

Exit codes: 0 success; 2 bad input (a problem file, a parameter, an
option), reported as one line on stderr without a traceback; 1 a
computation that failed for valid input (e.g. no standing equilibrium for
the given parameters, a sweep log that belongs to another problem); 130 a
sweep stopped by Ctrl-C, with the command that resumes it.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
from pathlib import Path
from typing import Sequence

from cargo_opt import __version__
from cargo_opt.analysis.model_cache import cargo_model
from cargo_opt.analysis.natural_frequency import AnalysisError, analyse_payload
from cargo_opt.analysis.protocol import Protocol, run
from cargo_opt.analysis.sweep import EXECUTORS, SweepError, SweepInterrupted
from cargo_opt.models.cargo import CargoModel, CargoParameters, ParameterError
from cargo_opt.problems import ProblemError, kinds, load_parameters, load_problem, solve
from cargo_opt.problems.schema import describe
from cargo_opt.report.jsonfile import dumps
from cargo_opt.report.run_summary import run_text
from cargo_opt.report.standing import standing_record, standing_text

#: The problem files shipped with the repository (one per paper figure or study).
SHIPPED_PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

_FORMATTER = argparse.RawDescriptionHelpFormatter


def _payload(text: str) -> float:
    """argparse type for ``--payload``: a number in the accepted range of ``payload_mass`` [kg]."""
    try:
        value = float(text)
        CargoParameters().replace(payload_mass=value)
    except ValueError as err:  # ParameterError is a ValueError too
        reason = err.detail if isinstance(err, ParameterError) else f"expected a number of kg, got {text!r}"
        raise argparse.ArgumentTypeError(reason) from None
    return value


def _positive_int(text: str) -> int:
    """argparse type for counts (``--workers``, ``--cycles``): an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a whole number of at least 1, got {text!r}")
    return value


def _number(unit: str, positive: bool = False):
    """argparse type for a non-negative (or positive) number in ``unit``."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not math.isfinite(value) or value < 0 or (positive and value == 0):
            bound = "> 0" if positive else ">= 0"
            raise argparse.ArgumentTypeError(f"expected a number {bound} of {unit}, got {text!r}")
        return value
    return parse


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when below it (ready to paste into a command)."""
    relative = os.path.relpath(path)
    return path.as_posix() if relative.startswith("..") else relative


def run_info(args: argparse.Namespace) -> int:
    parameters = load_parameters(args.parameters) if args.parameters else CargoParameters()
    if args.payload is not None:
        parameters = parameters.replace(payload_mass=args.payload)
    analysis = analyse_payload(CargoModel(parameters), parameters.payload_mass)
    print(dumps(standing_record(parameters, analysis)) if args.json else standing_text(parameters, analysis))
    return 0


def run_simulate(args: argparse.Namespace) -> int:
    parameters = load_parameters(args.parameters) if args.parameters else CargoParameters()
    analysed = args.analysed or max(1, args.cycles // 2)
    if analysed > args.cycles:
        raise ProblemError(f"--analysed {analysed} exceeds --cycles {args.cycles}")
    protocol = Protocol(cycles=args.cycles, analysed=analysed)
    result = run(cargo_model(parameters.as_dict()), args.payload, args.amplitude, args.frequency, protocol)
    print(dumps(result.as_dict()) if args.json else run_text(result, protocol))
    return 0


def run_min_tcot(args: argparse.Namespace) -> int:
    """The verified minimum-TCOT gait at one payload; exit 1 unless it is optimal and verified."""
    from cargo_opt.optimisation.min_tcot import MinTcotOptions
    from cargo_opt.optimisation.optimum import optimise_payload
    from cargo_opt.report.min_tcot import summary_text

    parameters = load_parameters(args.parameters) if args.parameters else CargoParameters()
    options = MinTcotOptions(min_hop_height=args.min_hop_height, max_spectral_radius=args.max_spectral_radius)
    optimum = optimise_payload(cargo_model(parameters.as_dict()), args.payload, options)
    record = optimum.as_dict()
    print(dumps(record) if args.json else summary_text([record]) + f"\n  {record['message']}")
    if not optimum.verified:
        print(f"cargo-opt: min-tcot: {optimum.status}: {optimum.message}", file=sys.stderr)
        return 1
    return 0


def _with_execution(problem, args: argparse.Namespace):
    """``problem`` with the ``--executor/--workers/--address`` options applied to its ``execution`` section."""
    given = {key: value for key, value in (("executor", args.executor), ("workers", args.workers),
                                           ("address", args.address)) if value is not None}
    if not given:
        return problem
    if "execution" not in problem.kind.keys:
        raise ProblemError(f"--executor, --workers and --address apply to sweep kinds, not to {problem.kind.name}")
    execution = {**problem.data["execution"], **given}
    if args.address is not None and args.executor is None:
        execution["executor"] = "dask"
    if execution["address"] is not None and execution["executor"] != "dask":
        raise ProblemError("--address is only used by the dask executor")
    return problem.with_data(execution=execution)


def _resume_command(args: argparse.Namespace) -> str:
    """The ``cargo-opt solve`` command that continues an interrupted one."""
    options = [(name, getattr(args, name)) for name in ("out", "executor", "workers", "address")]
    parts = ["cargo-opt", "solve", args.file, *(["--quick"] if args.quick else []),
             *(item for name, value in options if value is not None for item in (f"--{name}", str(value))), "--resume"]
    return shlex.join(parts)


def run_solve(args: argparse.Namespace) -> int:
    problem = _with_execution(load_problem(args.file, quick=args.quick), args)
    try:
        directory, solved = solve(problem, args.out, resume=args.resume)
    except SweepInterrupted as stop:
        print(f"cargo-opt: {stop}; resume with: {_resume_command(args)}", file=sys.stderr)
        return 130
    print(f"{args.file}: {problem.description or problem.kind.summary}" + (" (quick form)" if args.quick else ""))
    print(solved.summary)
    print(f"wrote {_shown(directory)}/: {', '.join(f.name for f in solved.files)}")
    return 0


def run_validate(args: argparse.Namespace) -> int:
    status = 0
    for file in args.files:
        try:
            problem = load_problem(file)
        except ProblemError as err:
            print(f"cargo-opt: error: {err}", file=sys.stderr)
            status = 2
        else:
            print(f"{file}: ok (kind {problem.kind.name})")
    return status


def run_list(args: argparse.Namespace) -> int:
    files = sorted(Path(args.directory).glob("*.yaml"))
    if not files:
        raise ProblemError(f"no problem files (*.yaml) in {args.directory}")
    status = 0
    width = max(len(_shown(f)) for f in files)
    for file in files:
        try:
            problem = load_problem(file)
        except ProblemError as err:
            print(f"{_shown(file):{width}}  INVALID: {err.detail}")
            status = 2
        else:
            print(f"{_shown(file):{width}}  {problem.description or problem.kind.summary}")
    return status


def run_kinds(args: argparse.Namespace) -> int:
    for kind in kinds():
        print(f"{kind.name}: {kind.summary}")
        print("\n".join(describe(kind.schema())))
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cargo-opt", formatter_class=_FORMATTER,
        description="Optimal design and periodic-orbit analysis of the Cargo one-legged hopper.",
        epilog="examples:\n  cargo-opt solve problems/natural_frequency.yaml\n  cargo-opt info --payload 100\n"
               "  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62\n"
               "  cargo-opt list\n\nRun 'cargo-opt COMMAND --help' for each command's options.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    info = commands.add_parser(
        "info", formatter_class=_FORMATTER, help="parameters, static equilibrium and natural frequencies at one payload",
        description="Print every model parameter (value, unit, source), the static equilibrium of the standing "
                    "robot (with the paper's coordinates q) and its natural frequencies: Eq. 17 with and without "
                    "the motor inertia, and the full model linearised about the equilibrium.",
        epilog="examples:\n  cargo-opt info --payload 100\n  cargo-opt info --payload 50 --json\n"
               "  cargo-opt info --payload 0 --parameters my_robot.yaml   # my_robot.yaml: spring_stiffness: 2000")
    info.add_argument("--payload", type=_payload, metavar="KG",
                      help="payload mass [kg], >= 0 (default: the parameters' payload_mass, 100 kg in Table I)")
    info.add_argument("--parameters", metavar="FILE.yaml",
                      help="YAML mapping of parameter overrides, e.g. 'spring_stiffness: 2000'")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    info.set_defaults(handler=run_info)

    simulate = commands.add_parser(
        "simulate", formatter_class=_FORMATTER, help="one run of the paper's protocol at one payload, A and f",
        description="Start at rest in the static equilibrium, apply T = A sin(2 pi f t) for the given number of "
                    "torque cycles, analyse the last ones (Section III-D) and print the classification, its "
                    "reason and the summary metrics (TCOT, speed, cyclic deviation, duty factor, ...).",
        epilog="examples:\n  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62\n"
               "  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62 --cycles 8 --json")
    simulate.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    simulate.add_argument("--amplitude", type=_number("N m"), required=True, metavar="NM",
                          help="hip torque amplitude A [N m]")
    simulate.add_argument("--frequency", type=_number("Hz", positive=True), required=True, metavar="HZ",
                          help="hip torque frequency f [Hz]")
    simulate.add_argument("--cycles", type=_positive_int, default=Protocol.cycles, metavar="N",
                          help=f"torque cycles from rest (default {Protocol.cycles}, the paper's)")
    simulate.add_argument("--analysed", type=_positive_int, metavar="N",
                          help="last cycles analysed (default: half of --cycles, the paper's 25 of 50)")
    simulate.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    simulate.add_argument("--json", action="store_true",
                          help="print one JSON object (classification, reason, tcot, speed, ...) instead of a table")
    simulate.set_defaults(handler=run_simulate)

    min_tcot = commands.add_parser(
        "min-tcot", formatter_class=_FORMATTER, help="the minimum-TCOT gait at one payload, verified by simulation",
        description="Minimise TCOT over the hip torque (A, f) and the periodic orbit (multiple shooting) with IPOPT, "
                    "subject to the hybrid, periodicity and Table II constraints, a minimum hop height and positive "
                    "speed; then re-solve the orbit, compute its Floquet multipliers and run the paper's protocol "
                    "from standstill at the optimum. Exit code 0 only for an optimum the simulator verified; 1 for "
                    "an infeasible, failed or unverified one (with IPOPT's status).",
        epilog="examples:\n  cargo-opt min-tcot --payload 100\n  cargo-opt min-tcot --payload 100 --json\n"
               "  cargo-opt min-tcot --payload 100 --parameters limits.yaml   # limits.yaml: max_continuous_current: 0.5")
    min_tcot.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    min_tcot.add_argument("--min-hop-height", type=_number("m"), default=0.002, metavar="M",
                          help="least apex foot clearance [m] (default 0.002, the paper's filter)")
    min_tcot.add_argument("--max-spectral-radius", type=_number("-", positive=True), metavar="RHO",
                          help="stability margin: flag optima whose spectral radius exceeds RHO (post-check)")
    min_tcot.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    min_tcot.add_argument("--json", action="store_true",
                          help="print one JSON object (tcot, amplitude, frequency, verified, ipopt, ...)")
    min_tcot.set_defaults(handler=run_min_tcot)

    solve_cmd = commands.add_parser(
        "solve", formatter_class=_FORMATTER, help="solve a problem file and write its results",
        description="Validate and solve a YAML problem file, print a short summary and write the results "
                    "(tables, figures, result.json with provenance, report.md) into one folder. A sweep "
                    "(running_map) logs every finished run in the folder as it goes; if it is stopped "
                    "(Ctrl-C, a kill), --resume continues it, computing only the missing runs. Without "
                    "--resume an existing log is never overwritten: the solve stops and says so.",
        epilog="examples:\n  cargo-opt solve problems/natural_frequency.yaml\n"
               "  -> results/natural_frequency/{table.csv, result.json, natural_frequency.png, "
               "natural_frequency.svg, report.md}\n"
               "  cargo-opt solve problems/fig5_7_running_map_100kg.yaml --workers 2\n"
               "  cargo-opt solve problems/fig5_7_running_map_100kg.yaml --resume\n"
               "  cargo-opt solve problems/fig5_7_running_map_100kg.yaml --executor dask --address tcp://host:8786\n"
               "  cargo-opt solve problems/fig4_phase_plot.yaml --quick   # the file's quick section, in seconds")
    solve_cmd.add_argument("file", metavar="FILE", help="problem file (YAML)")
    solve_cmd.add_argument("--out", metavar="DIR",
                           help="output folder (default: the file's outputs.directory, else results/<file stem>/, "
                                "results/<file stem>_quick/ with --quick)")
    solve_cmd.add_argument("--quick", action="store_true",
                           help="solve the file's quick form (its `quick:` section applied: fewer cycles, a tiny grid)")
    solve_cmd.add_argument("--resume", action="store_true",
                           help="continue a sweep from the log in the output folder (map.jsonl)")
    solve_cmd.add_argument("--executor", choices=EXECUTORS,
                           help="sweeps: local processes (default) or a dask cluster (overrides execution.executor)")
    solve_cmd.add_argument("--workers", type=_positive_int, metavar="N",
                           help="sweeps: worker processes (default: all cores; 1 runs in this process)")
    solve_cmd.add_argument("--address", metavar="URL",
                           help="sweeps: dask scheduler address, e.g. tcp://10.0.0.5:8786 (implies --executor dask; "
                                "without it dask starts a LocalCluster)")
    solve_cmd.set_defaults(handler=run_solve)

    validate = commands.add_parser(
        "validate", formatter_class=_FORMATTER, help="check problem files without solving them",
        description="Check problem files against the schema of their kind; each mistake is reported with "
                    "file, line, key and what was expected. Exit code 2 if any file is invalid.",
        epilog="example:\n  cargo-opt validate problems/*.yaml")
    validate.add_argument("files", nargs="+", metavar="FILE", help="problem files (YAML)")
    validate.set_defaults(handler=run_validate)

    list_cmd = commands.add_parser(
        "list", formatter_class=_FORMATTER, help="list the shipped problem files with their descriptions",
        description="List problem files, one line each with its description.",
        epilog="examples:\n  cargo-opt list\n  cargo-opt list my_problems/")
    list_cmd.add_argument("directory", nargs="?", default=str(SHIPPED_PROBLEMS), metavar="DIR",
                          help="folder of problem files (default: the repository's problems/)")
    list_cmd.set_defaults(handler=run_list)

    kinds_cmd = commands.add_parser(
        "kinds", formatter_class=_FORMATTER, help="describe the problem kinds and their keys",
        description="For each problem kind, every key a problem file may have: whether it is required, "
                    "its default, its meaning and the accepted values.",
        epilog="example:\n  cargo-opt kinds")
    kinds_cmd.set_defaults(handler=run_kinds)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (bad input: 2, failed computation: 1)."""
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except ProblemError as err:
        print(f"cargo-opt: error: {err}", file=sys.stderr)
        return 2
    except (AnalysisError, SweepError) as err:
        print(f"cargo-opt: {args.command} failed: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
