"""The ``cargo-opt`` command line: ``info``, ``solve``, ``validate``, ``list``, ``kinds``.

Exit codes: 0 success; 2 bad input (a problem file, a parameter, an
option), reported as one line on stderr without a traceback; 1 a
computation that failed for valid input (e.g. no standing equilibrium for
the given parameters).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Sequence

from cargo_opt import __version__
from cargo_opt.analysis.natural_frequency import AnalysisError, analyse_payload
from cargo_opt.models.cargo import CargoModel, CargoParameters, ParameterError
from cargo_opt.problems import ProblemError, kinds, load_parameters, load_problem, solve
from cargo_opt.problems.schema import describe
from cargo_opt.report.jsonfile import dumps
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


def run_solve(args: argparse.Namespace) -> int:
    problem = load_problem(args.file)
    directory, solved = solve(problem, args.out)
    print(f"{args.file}: {problem.description or problem.kind.summary}")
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

    solve_cmd = commands.add_parser(
        "solve", formatter_class=_FORMATTER, help="solve a problem file and write its results",
        description="Validate and solve a YAML problem file, print a short summary and write the results "
                    "(tables, figures, result.json with provenance, report.md) into one folder.",
        epilog="example:\n  cargo-opt solve problems/natural_frequency.yaml\n"
               "  -> results/natural_frequency/{table.csv, result.json, natural_frequency.png, "
               "natural_frequency.svg, report.md}")
    solve_cmd.add_argument("file", metavar="FILE", help="problem file (YAML)")
    solve_cmd.add_argument("--out", metavar="DIR",
                           help="output folder (default: the file's outputs.directory, else results/<file stem>/)")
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
    except AnalysisError as err:
        print(f"cargo-opt: {args.command} failed: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
