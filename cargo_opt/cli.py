"""The ``cargo-opt`` command line: ``info``, ``simulate``, ``orbit``, ``min-tcot``, ``solve``, ``report``, ``validate``,
``list``, ``kinds``, ``schema``.

Exit codes (:mod:`cargo_opt.exit_codes`): 0 success; 2 bad input (a
problem file, a parameter, an option), reported as one line on stderr
without a traceback; 3 a computation that failed for valid input (no
standing equilibrium for the given parameters, a sweep log that belongs to
another problem, a periodic orbit the solver did not find) or a solve whose
own checks failed, after writing every file; 130 Ctrl-C, and for a sweep the
command that resumes it. Every command's ``--help`` explains it with an example.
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
from cargo_opt.analysis.gait import find_gait
from cargo_opt.analysis.protocol import Protocol, run
from cargo_opt.analysis.sweep import EXECUTORS, SweepError, SweepInterrupted
from cargo_opt.exit_codes import ExitCode, exit_codes_text
from cargo_opt.hybrid.shooting import SOLVERS, ShootingOptions
from cargo_opt.models.cargo import CargoModel, CargoParameters, ParameterError
from cargo_opt.problems import ProblemError, kinds, load_parameters, load_problem, solve
from cargo_opt.problems.docs import reference_markdown
from cargo_opt.problems.json_schema import SHIPPED_SCHEMA, kind_schema, problem_schema, schema_text
from cargo_opt.problems.registry import kind_names
from cargo_opt.problems.schema import describe
from cargo_opt.report.jsonfile import dumps
from cargo_opt.report.orbit_summary import cli_record, gait_text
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
    return ExitCode.OK


def run_simulate(args: argparse.Namespace) -> int:
    parameters = load_parameters(args.parameters) if args.parameters else CargoParameters()
    analysed = args.analysed or max(1, args.cycles // 2)
    if analysed > args.cycles:
        raise ProblemError(f"--analysed {analysed} exceeds --cycles {args.cycles}")
    protocol = Protocol(cycles=args.cycles, analysed=analysed)
    result = run(cargo_model(parameters.as_dict()), args.payload, args.amplitude, args.frequency, protocol)
    print(dumps(result.as_dict()) if args.json else run_text(result, protocol))
    return ExitCode.OK


def run_orbit(args: argparse.Namespace) -> int:
    parameters = load_parameters(args.parameters) if args.parameters else CargoParameters()
    protocol = Protocol(cycles=args.cycles, analysed=max(1, args.cycles // 2))
    model = cargo_model(parameters.as_dict())
    gait = find_gait(model, args.payload, args.amplitude, args.frequency, protocol=protocol,
                     options=ShootingOptions(nodes_per_segment=args.nodes, solver=args.solver))
    print(dumps(cli_record(gait, model.parameter_names)) if args.json
          else gait_text(gait, args.amplitude, args.frequency))
    if not gait.success:
        print(f"cargo-opt: orbit failed: {gait.status}: {gait.message}", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    return ExitCode.OK


def run_min_tcot(args: argparse.Namespace) -> int:
    """The verified minimum-TCOT gait at one payload; exit 3 unless it is optimal and verified."""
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
        return ExitCode.SOLVE_FAILED
    return ExitCode.OK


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
        return ExitCode.INTERRUPTED
    print(f"{args.file}: {problem.description or problem.kind.summary}" + (" (quick form)" if args.quick else ""))
    print(solved.summary)
    print(f"wrote {_shown(directory)}/: {', '.join(f.name for f in solved.files)}")
    if solved.failure:
        print(f"cargo-opt: solve failed: {solved.failure}", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    failed = solved.failed_checks
    if failed:
        details = "; ".join(f"{c.name}" + (f" ({c.detail})" if c.detail else "") for c in failed)
        print(f"cargo-opt: solve: {len(failed)} of {len(solved.checks)} checks FAILED: {details}; see "
              f"{_shown(directory)}/report.md", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    return ExitCode.OK


def run_report(args: argparse.Namespace) -> int:
    """Write a result folder's report.html and report.md anew (or FILE.html and FILE.md with --out)."""
    from cargo_opt.report.page.folder import write_reports
    from cargo_opt.report.page.html import PageTooLarge

    if not Path(args.directory).is_dir():
        raise ProblemError(f"{args.directory}: no such folder")
    try:
        markdown, html = write_reports(Path(args.directory), Path(args.out) if args.out else None)
    except PageTooLarge as err:
        print(f"cargo-opt: report: {err}; report.md is written", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    except OSError as err:
        raise ProblemError(f"cannot write the report: {err.strerror or err}: {err.filename}") from None
    print(f"wrote {_shown(html)} ({html.stat().st_size / 1000:.0f} kB) and {_shown(markdown)}")
    return ExitCode.OK


def run_validate(args: argparse.Namespace) -> int:
    status = ExitCode.OK
    for file in args.files:
        try:
            problem = load_problem(file)
        except ProblemError as err:
            print(f"cargo-opt: error: {err}", file=sys.stderr)
            status = ExitCode.INVALID_INPUT
        else:
            print(f"{file}: ok (kind {problem.kind.name})")
    return status


def run_list(args: argparse.Namespace) -> int:
    files = sorted(Path(args.directory).glob("*.yaml"))
    if not files:
        raise ProblemError(f"no problem files (*.yaml) in {args.directory}")
    status = ExitCode.OK
    width = max(len(_shown(f)) for f in files)
    for file in files:
        try:
            problem = load_problem(file)
        except ProblemError as err:
            print(f"{_shown(file):{width}}  INVALID: {err.detail}")
            status = ExitCode.INVALID_INPUT
        else:
            print(f"{_shown(file):{width}}  {problem.description or problem.kind.summary}")
    return status


def run_kinds(args: argparse.Namespace) -> int:
    for kind in kinds():
        print(f"{kind.name}: {kind.summary}")
        print("\n".join(describe(kind.schema())))
    return ExitCode.OK


def run_schema(args: argparse.Namespace) -> int:
    if args.markdown:
        text = reference_markdown(args.kind)
    else:
        text = schema_text(kind_schema(args.kind) if args.kind else problem_schema())
    if args.out is None:
        sys.stdout.write(text)
        return ExitCode.OK
    try:
        Path(args.out).write_text(text, encoding="utf-8")
    except OSError as err:
        raise ProblemError(f"--out {args.out}: cannot write the file: {err.strerror or err}") from None
    print(f"wrote {args.out}")
    return ExitCode.OK


def _add_operating_point(command: argparse.ArgumentParser) -> None:
    """The required ``--payload``, ``--amplitude`` and ``--frequency`` of one operating point."""
    command.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    command.add_argument("--amplitude", type=_number("N m"), required=True, metavar="NM",
                         help="hip torque amplitude A [N m]")
    command.add_argument("--frequency", type=_number("Hz", positive=True), required=True, metavar="HZ",
                         help="hip torque frequency f [Hz]")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="cargo-opt", formatter_class=_FORMATTER,
        description="Optimal design and periodic-orbit analysis of the Cargo one-legged hopper.",
        epilog="examples:\n  cargo-opt solve problems/natural_frequency.yaml\n  cargo-opt info --payload 100\n"
               "  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62\n"
               "  cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6\n"
               "  cargo-opt list\n\nRun 'cargo-opt COMMAND --help' for each command's options.\n\n"
               f"exit codes:\n{exit_codes_text()}")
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
    _add_operating_point(simulate)
    simulate.add_argument("--cycles", type=_positive_int, default=Protocol.cycles, metavar="N",
                          help=f"torque cycles from rest (default {Protocol.cycles}, the paper's)")
    simulate.add_argument("--analysed", type=_positive_int, metavar="N",
                          help="last cycles analysed (default: half of --cycles, the paper's 25 of 50)")
    simulate.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    simulate.add_argument("--json", action="store_true",
                          help="print one JSON object (classification, reason, tcot, speed, ...) instead of a table")
    simulate.set_defaults(handler=run_simulate)

    orbit = commands.add_parser(
        "orbit", formatter_class=_FORMATTER, help="one gait as an exact periodic orbit: multipliers, stability, TCOT",
        description="Run the paper's protocol from standstill; from its settled cycles take the gait's mode "
                    "sequence and a guess, solve the periodic orbit by multiple shooting, its Floquet multipliers "
                    "from saltation matrices, and print the status, residual, mode sequence, multipliers, "
                    "stability verdict and exact per-period metrics (TCOT, speed, ...). Exit code 3 when there is "
                    "no orbit (the protocol run does not settle into running, or the solver does not converge).",
        epilog="examples:\n  cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6\n"
               "  cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6 --nodes 3 --json\n"
               "  cargo-opt solve problems/floquet_100kg.yaml   # the same gait with files, figures and checks")
    _add_operating_point(orbit)
    orbit.add_argument("--nodes", type=_positive_int, default=ShootingOptions.nodes_per_segment, metavar="N",
                       help=f"shooting nodes per segment (default {ShootingOptions.nodes_per_segment})")
    orbit.add_argument("--solver", choices=SOLVERS, default=ShootingOptions.solver,
                       help=f"shooting solver (default {ShootingOptions.solver})")
    orbit.add_argument("--cycles", type=_positive_int, default=Protocol.cycles, metavar="N",
                       help=f"torque cycles of the protocol run that gives the guess (default {Protocol.cycles})")
    orbit.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    orbit.add_argument("--json", action="store_true",
                       help="print one JSON object (status, residual, multipliers, stable, spectral_radius, tcot, "
                            "speed, period, sequence, ...) instead of tables")
    orbit.set_defaults(handler=run_orbit)

    min_tcot = commands.add_parser(
        "min-tcot", formatter_class=_FORMATTER, help="the minimum-TCOT gait at one payload, verified by simulation",
        description="Minimise TCOT over the hip torque (A, f) and the periodic orbit (multiple shooting) with IPOPT, "
                    "subject to the hybrid, periodicity and Table II constraints, a minimum hop height and positive "
                    "speed; then re-solve the orbit, compute its Floquet multipliers and run the paper's protocol "
                    "from standstill at the optimum. Exit code 0 only for an optimum the simulator verified; 3 for "
                    "an infeasible, failed or unverified one (with IPOPT's status).",
        epilog="examples:\n  cargo-opt min-tcot --payload 100\n  cargo-opt min-tcot --payload 100 --json\n"
               "  cargo-opt min-tcot --payload 100 --parameters limits.yaml   # limits.yaml: max_continuous_current: 0.5")
    min_tcot.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    min_tcot.add_argument("--min-hop-height", type=_number("m"), default=0.002, metavar="M",
                          help="least apex foot clearance [m] (default 0.002, the paper's filter)")
    min_tcot.add_argument("--max-spectral-radius", type=_number("-", positive=True), metavar="RHO",
                          help="stability margin: constrain the spectral radius of the optimum's monodromy to <= RHO")
    min_tcot.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    min_tcot.add_argument("--json", action="store_true",
                          help="print one JSON object (tcot, amplitude, frequency, verified, ipopt, ...)")
    min_tcot.set_defaults(handler=run_min_tcot)

    solve_cmd = commands.add_parser(
        "solve", formatter_class=_FORMATTER, help="solve a problem file and write its results",
        description="Validate and solve a YAML problem file, print a short summary and write the results "
                    "(tables, figures, result.json with provenance, report.md and report.html) into one folder. A sweep "
                    "(running_map) logs every finished run in the folder as it goes; if it is stopped "
                    "(Ctrl-C, a kill), --resume continues it, computing only the missing runs. Without "
                    "--resume an existing log is never overwritten: the solve stops and says so. Exit code 3: the "
                    "solver failed or one of the solve's checks did (everything computed is still written, "
                    "report.md lists the checks); 2: the file is invalid; 130: Ctrl-C.",
        epilog="examples:\n  cargo-opt solve problems/natural_frequency.yaml\n"
               "  -> results/natural_frequency/{table.csv, result.json, natural_frequency.png, "
               "natural_frequency.svg, report.md, report.html}\n"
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

    report_cmd = commands.add_parser(
        "report", formatter_class=_FORMATTER, help="write a result folder's report as one self-contained HTML page",
        description="Build the page of a result folder written by `cargo-opt solve` (from its result.json and "
                    "figures): a pass/fail line per check, the figures, the tables, provenance and the raw data, as "
                    "report.html (one file: figures, style and result.json inside, no network; opens offline and "
                    "can be mailed) and its Markdown twin report.md. `solve` writes both already; this rebuilds them.",
        epilog="examples:\n  cargo-opt report results/payload_sweep\n"
               "  cargo-opt report results/payload_sweep --out sweep.html   # also writes sweep.md")
    report_cmd.add_argument("directory", metavar="DIR", help="a result folder (with result.json)")
    report_cmd.add_argument("--out", metavar="FILE.html",
                            help="write the page here (and its Markdown twin as FILE.md) instead of into DIR")
    report_cmd.set_defaults(handler=run_report)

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
        epilog="example:\n  cargo-opt kinds\n\nThe full reference, with every Cargo parameter: docs/problems.md "
               "(cargo-opt schema --markdown).")
    kinds_cmd.set_defaults(handler=run_kinds)

    schema_cmd = commands.add_parser(
        "schema", formatter_class=_FORMATTER, help="print the JSON Schema of problem files (for editors), or their "
                                                   "Markdown reference",
        description="Print the JSON Schema (draft-07) of problem files, generated from the specs that `validate` "
                    "applies: every kind, or one with --kind. The package ships it as "
                    f"cargo_opt/problems/{SHIPPED_SCHEMA.name}; editors that use the YAML language server validate "
                    "and complete a problem file whose first line is '# yaml-language-server: $schema=PATH' (PATH "
                    "relative to the file). --markdown prints the reference of every key instead (docs/problems.md).",
        epilog="examples:\n  cargo-opt schema --out cargo-opt.schema.json\n"
               "  cargo-opt schema --kind running_map\n"
               "  cargo-opt schema --markdown --out docs/problems.md   # regenerate the reference\n"
               f"  cargo-opt schema --out cargo_opt/problems/{SHIPPED_SCHEMA.name}   # regenerate the shipped schema")
    schema_cmd.add_argument("--kind", choices=kind_names(), help="only this kind (default: every kind)")
    schema_cmd.add_argument("--markdown", action="store_true",
                            help="the Markdown reference (keys, units, ranges, defaults, meanings) instead of JSON")
    schema_cmd.add_argument("--out", metavar="FILE", help="write to FILE instead of printing")
    schema_cmd.set_defaults(handler=run_schema)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the :class:`~cargo_opt.exit_codes.ExitCode` (argparse exits 2 by itself)."""
    args = build_parser().parse_args(argv)
    try:
        return args.handler(args)
    except ProblemError as err:
        print(f"cargo-opt: error: {err}", file=sys.stderr)
        return ExitCode.INVALID_INPUT
    except (AnalysisError, SweepError) as err:
        print(f"cargo-opt: {args.command} failed: {err}", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    except KeyboardInterrupt:
        print(f"cargo-opt: {args.command} interrupted", file=sys.stderr)
        return ExitCode.INTERRUPTED


if __name__ == "__main__":
    raise SystemExit(main())
