"""The ``cargo-opt`` command line: the generic ``orbit``, ``solve``, ``report``, ``validate``, ``list``,
``kinds``, ``schema``, and the built-in robots' own commands (Cargo's ``info``, ``simulate``, ``min-tcot``,
``co-design``: :mod:`cargo_opt.models.cargo.commands`).

Exit codes (:mod:`cargo_opt.exit_codes`): 0 success; 2 bad input (a
problem file, a parameter, an option, an output folder that cannot be
written or that another ``cargo-opt`` is writing, a sweep log of other
settings), reported as one line on stderr without a traceback, before
anything is computed; 3 a computation that failed for valid input (no
standing equilibrium, a simulation that failed, a periodic orbit the solver
did not find) or a solve whose own checks failed, after writing every file;
130 Ctrl-C (at any moment, also while the modules load), and for a sweep
the command that resumes it. Every command's ``--help`` explains it with an
example. ``docs/cli.md`` documents the codes, the input limits and the
output-folder lock.

**Start-up: imports are lazy.** ``cargo-opt --help`` and the commands that
need no model must not pay for CasADi, SciPy or matplotlib, so this module
imports only the standard library and :mod:`cargo_opt.exit_codes` at the top.
Everything else is imported where it is used:

- each subcommand is one :class:`Command` in :data:`GENERIC_COMMANDS` or a
  robot plugin's ``COMMANDS`` (added by :func:`_plugin_commands`): its name, its
  one-line help, an ``add_<name>(parser)`` function that adds its options
  (importing what their defaults and choices come from) and sets its
  ``run_<name>`` handler, which imports what it computes with;
- :func:`build_parser` calls only the ``add_`` function of the command
  on the command line (every one when asked for the whole parser), so the
  top-level ``--help`` imports nothing of the package;
- :func:`main` tells the package's exceptions apart without importing their
  modules (:func:`_loaded`): an error can only come from a module that is loaded.

A new subcommand is a ``run_<name>`` and an ``add_<name>`` function and one
line in :data:`GENERIC_COMMANDS` (or in a robot plugin's ``COMMANDS``).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shlex
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path
from collections.abc import Callable, Sequence

from cargo_opt import __version__, interrupts, quiet
from cargo_opt.cli_options import address, answer, count
from cargo_opt.exit_codes import ExitCode, exit_codes_text

#: The problem files shipped with the repository (one per paper figure or study).
SHIPPED_PROBLEMS = Path(__file__).resolve().parents[1] / "problems"

_FORMATTER = argparse.RawDescriptionHelpFormatter


def _shown(path: Path) -> str:
    """``path`` relative to the working directory when below it (ready to paste into a command)."""
    relative = os.path.relpath(path)
    return path.as_posix() if relative.startswith("..") else relative


# --------------------------------------------------------------------------- the commands

def _function(path: str):
    """The function named ``module:name``."""
    import importlib

    module, name = path.split(":")
    return getattr(importlib.import_module(module), name)


def _plugins() -> dict:
    """The built-in robots' plugins by name (light modules: they load no CasADi)."""
    from cargo_opt.robots.registry import BUILT_IN, plugin

    return {name: plugin(name) for name in BUILT_IN}


def run_orbit(args: argparse.Namespace) -> int:
    """One gait of a robot as a periodic orbit (the ``orbit`` kind's, solved in memory); exit 3 when there is none."""
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.problems.loader import command_problem, load_parameters
    from cargo_opt.problems.orbit_solve import find_problem_gait
    from cargo_opt.report.orbit_summary import cli_record, gait_text
    from cargo_opt.robots.registry import UnknownRobot, plugin

    try:
        own = plugin(args.model)
    except UnknownRobot as err:
        raise ProblemError(f"--model: {err}") from None
    for name, other in _plugins().items():
        given = [f"--{o}" for o in getattr(other, "ORBIT_OPTIONS", {}).get("options", ()) if getattr(args, o, None)
                 is not None]
        if given and other is not own:
            raise ProblemError(f"{', '.join(given)}: options of the {name} robot, not of {args.model}")
    overrides = load_parameters(args.parameters, args.model) if args.parameters else {}
    hooks = getattr(own, "ORBIT_OPTIONS", None)
    overrides, start = _function(hooks["read"])(args, overrides) if hooks else (overrides, {})
    shooting = {key: value for key, value in (("nodes", args.nodes), ("solver", args.solver)) if value is not None}
    options = {("model", "name"): "--model", ("model", "parameters"): "--parameters", ("shooting", "nodes"): "--nodes",
               ("shooting", "solver"): "--solver", **(hooks or {}).get("keys", {})}  # a mistake names the option
    problem = command_problem("cargo-opt orbit", "orbit", {"model": {"name": args.model, "parameters": overrides},
                                                          "start": start, "shooting": shooting}, options)
    robot, gait, _ = find_problem_gait(problem)
    where = robot.name + "".join(f", {k} = {v:g}" for k, v in overrides.items() if isinstance(v, (int, float)))
    return answer(args.json, cli_record(gait, robot), lambda: gait_text(gait, robot, where),
                  None if gait.success else f"orbit failed: {gait.status}: {gait.message}")


def add_orbit(orbit: argparse.ArgumentParser) -> None:
    from cargo_opt.cli_options import bounded
    from cargo_opt.problems.orbit import SHOOTING
    from cargo_opt.robots.registry import DEFAULT_ROBOT

    nodes, solver = SHOOTING.keys["nodes"], SHOOTING.keys["solver"]
    orbit.description = (
        "Find a robot's periodic gait from its gait start (Cargo: the paper's protocol run from standstill, whose "
        "settled cycles give the mode sequence and a guess; the simplest walker: its small-slope asymptotics), "
        "solve the orbit by multiple shooting, its Floquet multipliers from saltation matrices, and print the "
        "status, residual, the state at the section by name, mode sequence, multipliers, stability verdict and "
        "exact per-period metrics. Exit code 3 when there is no orbit.")
    orbit.epilog = ("examples:\n  cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6\n"
                    "  cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6 --nodes 3 --json\n"
                    "  cargo-opt orbit --model simplest_walker --parameters walker.yaml --json   # walker.yaml: "
                    "slope: 0.009\n"
                    "  cargo-opt solve problems/floquet_100kg.yaml   # the same gait with files, figures and checks")
    orbit.add_argument("--model", default=DEFAULT_ROBOT, metavar="NAME", help="the robot: a built-in name, an "
                       f"installed entry point or a .py file (default {DEFAULT_ROBOT})")
    orbit.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of the robot's parameter overrides")
    orbit.add_argument("--nodes", type=bounded(nodes.spec), metavar="N", help=f"{nodes.doc} (default {nodes.default})")
    orbit.add_argument("--solver", choices=solver.spec.choices, help=f"shooting solver (default {solver.default})")
    orbit.add_argument("--json", action="store_true",
                       help="print one JSON object (status, residual, section_state, multipliers, "
                            "floquet_multipliers, stable, spectral_radius, metrics, ...) instead of tables")
    for robot in _plugins().values():
        if getattr(robot, "ORBIT_OPTIONS", None):
            _function(robot.ORBIT_OPTIONS["add"])(orbit)
    orbit.set_defaults(handler=run_orbit)


def _with_execution(problem, args: argparse.Namespace):
    """``problem`` with the ``--executor/--workers/--address`` options applied to its ``execution`` section."""
    from cargo_opt.problems.errors import ProblemError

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
    from cargo_opt.analysis.sweep import SweepInterrupted
    from cargo_opt.problems.loader import load_problem, solve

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
        details = "; ".join(f"{c.name}: NOT MET" + (f" ({c.detail})" if c.detail else "") for c in failed)
        print(f"cargo-opt: solve: {len(failed)} of {len(solved.checks)} checks FAILED: {details}; see "
              f"{_shown(directory)}/report.md", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    return ExitCode.OK


def add_solve(solve_cmd: argparse.ArgumentParser) -> None:
    from cargo_opt.analysis.executor import EXECUTORS
    from cargo_opt.problems.limits import MAX_WORKERS

    solve_cmd.description = (
        "Validate and solve a YAML problem file, print a short summary and write the results (tables, figures, "
        "result.json with provenance, report.md and report.html) into one folder. A sweep (running_map) logs every "
        "finished run in the folder as it goes; if it is stopped (Ctrl-C, a kill), --resume continues it, computing "
        "only the missing runs. Without --resume an existing log is never overwritten: the solve stops and says so. "
        "One solve at a time writes a folder: a second one is refused (exit 2) while the first runs. Exit code 3: the "
        "solver failed or one of the solve's checks did (everything computed is still written, report.md lists the "
        "checks); 2: the file is invalid or the folder cannot be written; 130: Ctrl-C.")
    solve_cmd.epilog = (
        "examples:\n  cargo-opt solve problems/natural_frequency.yaml\n"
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
    solve_cmd.add_argument("--workers", type=count(MAX_WORKERS), metavar="N",
                           help="sweeps: worker processes (default: all cores; 1 runs in this process)")
    solve_cmd.add_argument("--address", type=address, metavar="URL",
                           help="sweeps: dask scheduler address, e.g. tcp://10.0.0.5:8786 (implies --executor dask; "
                                "without it dask starts a LocalCluster)")
    solve_cmd.set_defaults(handler=run_solve)


def run_report(args: argparse.Namespace) -> int:
    """Write a result folder's report.html and report.md anew (or FILE.html and FILE.md with --out)."""
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.report.page.folder import check_kind, missing_figures, write_reports
    from cargo_opt.report.page.html import PageTooLarge

    if not Path(args.directory).is_dir():
        raise ProblemError(f"{args.directory}: no such folder")
    check_kind(Path(args.directory))
    try:
        markdown, html = write_reports(Path(args.directory), Path(args.out) if args.out else None)
    except PageTooLarge as err:
        print(f"cargo-opt: report: {err}; report.md is written", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    except OSError as err:
        raise ProblemError(f"cannot write the report: {err.strerror or err}: {err.filename}") from None
    print(f"wrote {_shown(html)} ({html.stat().st_size / 1000:.0f} kB) and {_shown(markdown)}")
    missing = missing_figures(Path(args.directory))
    if missing:
        print(f"cargo-opt: report: {len(missing)} figures have no file in {args.directory} and are left out: "
              f"{', '.join(missing)}", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    return ExitCode.OK


def add_report(report_cmd: argparse.ArgumentParser) -> None:
    report_cmd.description = (
        "Build the page of a result folder written by `cargo-opt solve` (from its result.json and figures): a "
        "pass/fail line per check, the figures, the tables, provenance and the raw data, as report.html (one file: "
        "figures, style and result.json inside, no network; opens offline and can be mailed) and its Markdown twin "
        "report.md. `solve` writes both already; this rebuilds them.")
    report_cmd.epilog = ("examples:\n  cargo-opt report results/payload_sweep\n"
                         "  cargo-opt report results/payload_sweep --out sweep.html   # also writes sweep.md")
    report_cmd.add_argument("directory", metavar="DIR", help="a result folder (with result.json)")
    report_cmd.add_argument("--out", metavar="FILE.html",
                            help="write the page here (and its Markdown twin as FILE.md) instead of into DIR")
    report_cmd.set_defaults(handler=run_report)


def run_validate(args: argparse.Namespace) -> int:
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.problems.loader import load_problem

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


def add_validate(validate: argparse.ArgumentParser) -> None:
    validate.description = ("Check problem files against the schema of their kind, and every other check that "
                            "needs no computation (e.g. a continuation's targets against its start); each mistake "
                            "is reported with file, line, key and what was expected. Exit code 2 if any file is "
                            "invalid.")
    validate.epilog = "example:\n  cargo-opt validate problems/*.yaml"
    validate.add_argument("files", nargs="+", metavar="FILE", help="problem files (YAML)")
    validate.set_defaults(handler=run_validate)


def run_list(args: argparse.Namespace) -> int:
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.problems.loader import load_problem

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


def add_list(list_cmd: argparse.ArgumentParser) -> None:
    list_cmd.description = "List problem files, one line each with its description."
    list_cmd.epilog = "examples:\n  cargo-opt list\n  cargo-opt list my_problems/"
    list_cmd.add_argument("directory", nargs="?", default=str(SHIPPED_PROBLEMS), metavar="DIR",
                          help="folder of problem files (default: the repository's problems/)")
    list_cmd.set_defaults(handler=run_list)


def run_kinds(args: argparse.Namespace) -> int:
    from cargo_opt.problems.registry import kinds
    from cargo_opt.problems.schema import describe

    for kind in kinds():
        print(f"{kind.name}: {kind.summary}")
        print("\n".join(describe(kind.schema())))
    return ExitCode.OK


def add_kinds(kinds_cmd: argparse.ArgumentParser) -> None:
    kinds_cmd.description = ("For each problem kind, every key a problem file may have: whether it is required, "
                             "its default, its meaning and the accepted values.")
    kinds_cmd.epilog = ("example:\n  cargo-opt kinds\n\nThe full reference, with every Cargo parameter: "
                        "docs/problems.md (cargo-opt schema --markdown).")
    kinds_cmd.set_defaults(handler=run_kinds)


def run_schema(args: argparse.Namespace) -> int:
    from cargo_opt.problems.docs import reference_markdown
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.problems.json_schema import kind_schema, problem_schema, schema_text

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


def add_schema(schema_cmd: argparse.ArgumentParser) -> None:
    from cargo_opt.problems.json_schema import SHIPPED_SCHEMA
    from cargo_opt.problems.registry import kind_names

    schema_cmd.description = (
        "Print the JSON Schema (draft-07) of problem files, generated from the specs that `validate` applies: every "
        f"kind, or one with --kind. The package ships it as cargo_opt/problems/{SHIPPED_SCHEMA.name}; editors that "
        "use the YAML language server validate and complete a problem file whose first line is "
        "'# yaml-language-server: $schema=PATH' (PATH relative to the file). --markdown prints the reference of "
        "every key instead (docs/problems.md).")
    schema_cmd.epilog = (
        "examples:\n  cargo-opt schema --out cargo-opt.schema.json\n"
        "  cargo-opt schema --kind running_map\n"
        "  cargo-opt schema --markdown --out docs/problems.md   # regenerate the reference\n"
        f"  cargo-opt schema --out cargo_opt/problems/{SHIPPED_SCHEMA.name}   # regenerate the shipped schema")
    schema_cmd.add_argument("--kind", choices=kind_names(), help="only this kind (default: every kind)")
    schema_cmd.add_argument("--markdown", action="store_true",
                            help="the Markdown reference (keys, units, ranges, defaults, meanings) instead of JSON")
    schema_cmd.add_argument("--out", metavar="FILE", help="write to FILE instead of printing")
    schema_cmd.set_defaults(handler=run_schema)


# --------------------------------------------------------------------------- the parser

@dataclass(frozen=True)
class Command:
    """One subcommand: its name, its line in ``cargo-opt --help``, and the function that adds its options."""

    name: str
    help: str
    add: Callable[[argparse.ArgumentParser], None]


def _plugin_commands() -> tuple[Command, ...]:
    """The built-in robots' own commands (their plugins' ``COMMANDS``), added when the command is asked for."""
    return tuple(Command(name, help_line, lambda parser, path=path: _function(path)(parser))
                 for robot in _plugins().values() for name, help_line, path in getattr(robot, "COMMANDS", ()))


#: Every generic subcommand, in the order ``cargo-opt --help`` lists them after the robots' own.
GENERIC_COMMANDS = (
    Command("orbit", "one gait of a robot as an exact periodic orbit: multipliers, stability, metrics", add_orbit),
    Command("solve", "solve a problem file and write its results", add_solve),
    Command("report", "write a result folder's report as one self-contained HTML page", add_report),
    Command("validate", "check problem files without solving them", add_validate),
    Command("list", "list the shipped problem files with their descriptions", add_list),
    Command("kinds", "describe the problem kinds and their keys", add_kinds),
    Command("schema", "print the JSON Schema of problem files (for editors), or their Markdown reference", add_schema),
)


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose error message is one printable line, whatever the user typed.

    A word with a control or line-separator character (e.g. U+0085, which
    terminals and ``str.splitlines`` take as a line break) is shown escaped,
    so the message stays the one line ``cargo-opt: error: ...``, printed
    without argparse's usage block.
    """

    def error(self, message: str):
        """One line, ``PROG: error: MESSAGE (see PROG --help)``, and exit 2: argparse's usage block before it
        buried the one line that says what is wrong."""
        shown = "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
        self.exit(ExitCode.INVALID_INPUT, f"{self.prog}: error: {shown} (see {self.prog} --help)\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``cargo-opt`` parser; with ``command``, only that subcommand's options are added (and imported).

    ``command`` None: every subcommand's (the whole parser); a word that names none (``""``): none, the
    top-level parser that ``cargo-opt --help`` and a mistyped command need.
    """
    parser = _Parser(
        prog="cargo-opt", formatter_class=_FORMATTER,
        description="Optimal design and periodic-orbit analysis of the Cargo one-legged hopper.",
        epilog="examples:\n  cargo-opt solve problems/natural_frequency.yaml\n  cargo-opt info --payload 100\n"
               "  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62\n"
               "  cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6\n"
               "  cargo-opt list\n\nRun 'cargo-opt COMMAND --help' for each command's options.\n\n"
               f"exit codes:\n{exit_codes_text()}")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subcommands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for spec in _plugin_commands() + GENERIC_COMMANDS:
        sub = subcommands.add_parser(spec.name, formatter_class=_FORMATTER, help=spec.help)
        if command is None or command == spec.name:
            spec.add(sub)
    return parser


def _command_of(argv: Sequence[str]) -> str | None:
    """The subcommand named in ``argv``: its first word that is not an option (the top level has no valued ones)."""
    return next((word for word in argv if not word.startswith("-")), None)


def _loaded(module: str, name: str) -> tuple[type, ...]:
    """``module.name`` if ``module`` is loaded, else nothing: an exception of a module not imported cannot occur."""
    found = getattr(sys.modules.get(module), name, None)
    return (found,) if found is not None else ()


def _exit_now(code: int) -> None:
    """End the process with ``code`` now, stop signals ignored meanwhile, its output flushed (see :func:`main`)."""
    interrupts.ignore()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(code)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the :class:`~cargo_opt.exit_codes.ExitCode` (argparse exits 2 by itself).

    Python warnings raised meanwhile (e.g. matplotlib's about a degenerate
    axis of a failed run's figure) are printed after the command's outcome,
    one line each without the source path: the first line on stderr is
    the outcome, not a library's aside.

    ``argv`` None is the process's own command line: then SIGINT, SIGTERM and SIGHUP stop the command alike
    (:mod:`cargo_opt.interrupts`: a flag that survives CasADi), and a ``KeyboardInterrupt``
    ends the process at once with code 130 (``os._exit``, after flushing its
    output): one that landed in code run through ``PyRun_String`` (some
    extension modules' imports do) makes CPython end by re-raising SIGINT
    even though it was handled here, and a further Ctrl-C must not reach the
    interpreter's own clean-up. An interrupted sweep ends normally instead
    (its Ctrl-C never was a ``KeyboardInterrupt`` in foreign code): it has
    ended its worker processes, and the normal exit releases the pool's
    semaphores, which the resource tracker would otherwise report as leaked.
    """
    words = sys.argv[1:] if argv is None else list(argv)
    command = _command_of(words)
    if argv is None:
        interrupts.install()
        quiet.install()
    with warnings.catch_warnings(record=True) as caught:  # the filters stay as they are; only the display moves
        code = _run(words, command, own_process=argv is None)
    for message in dict.fromkeys(f"cargo-opt: warning: {w.category.__name__}: {w.message}" for w in caught):
        _say(" ".join(message.split()))
    if code == ExitCode.INTERRUPTED and argv is None:
        interrupts.ignore()  # the process is ending: a further Ctrl-C must not interfere
    return code


def _run(words: list[str], command: str | None, own_process: bool) -> int:
    """Parse ``words`` and run the command; the exit code, its reason printed on stderr (see :func:`main`)."""
    try:
        _check_encodable(words)
        args = build_parser(command or "").parse_args(words)
        code = args.handler(args)
        if code != ExitCode.INTERRUPTED:
            interrupts.check()  # a stop that CasADi took for an error of its own must not end as a result
        sys.stdout.flush()  # a full or closed stdout is reported here, not by the interpreter's exit
        return code
    except KeyboardInterrupt:
        return _interrupted(command, own_process)
    except _Refused:
        return ExitCode.INVALID_INPUT
    except Exception as err:
        if interrupts.requested() is not None:  # e.g. CasADi's RuntimeError around an interrupted callback
            return _interrupted(command, own_process)
        if isinstance(err, _loaded("cargo_opt.problems.errors", "ProblemError")
                      + _loaded("cargo_opt.analysis.sweep_log", "SweepLogError")):
            _say(f"cargo-opt: error: {err}")
            return ExitCode.INVALID_INPUT
        failures = (_loaded("cargo_opt.models.cargo.paper.natural_frequency", "AnalysisError")
                    + _loaded("cargo_opt.analysis.sweep_log", "SweepError"))
        if isinstance(err, failures):
            _say(f"cargo-opt: {command} failed: {err}")
            return ExitCode.SOLVE_FAILED
        if isinstance(err, OSError) and _output_error(err):
            return ExitCode.SOLVE_FAILED
        raise


def _check_encodable(words: list[str]) -> None:
    """Exit 2 (before anything is made) for a word of the command line that is not UTF-8 text: bytes that no
    file of the results (result.json, the lock file, report.md) could record, e.g. ``--out $'\\xff'``."""
    for word in words:
        try:
            word.encode("utf-8")
        except UnicodeEncodeError:
            _say(f"cargo-opt: error: '{_printable(word)}' is not UTF-8 text; expected file and folder names in UTF-8")
            raise _Refused from None


def _printable(word: str) -> str:
    """A word that is not UTF-8 text, printable: undecodable bytes as \\xNN, other lone surrogates as \\uNNNN."""
    try:
        return word.encode("utf-8", "surrogateescape").decode("ascii", "backslashreplace")
    except UnicodeEncodeError:  # a surrogate that stands for no byte (U+D800-U+DC7F)
        return word.encode("ascii", "backslashreplace").decode("ascii")


class _Refused(Exception):
    """Input refused with its message already printed (exit 2)."""


def _say(line: str) -> None:
    """Print one line on stderr; a closed or full stderr is no reason for a traceback."""
    with contextlib.suppress(OSError, ValueError):
        print(line, file=sys.stderr, flush=True)


def _interrupted(command: str | None, own_process: bool) -> int:
    """Exit code 130 after one line on stderr; in the process's own run, the process ends here (see :func:`main`)."""
    signum = interrupts.requested()
    by = f" by {interrupts.name(signum)}" if interrupts.name(signum) else ""
    _say(f"cargo-opt: {command or 'start-up'} interrupted{by}")
    if own_process:
        _exit_now(ExitCode.INTERRUPTED)
    return ExitCode.INTERRUPTED


def _output_error(err: OSError) -> bool:
    """Report an output that cannot be written (disk full, file too large, no permission, a closed pipe) in one
    line; False for an OSError that is not about output (a bug: it keeps its traceback)."""
    import errno

    if err.errno not in (errno.ENOSPC, errno.EFBIG, errno.EACCES, errno.EPERM, errno.EROFS, errno.EPIPE,
                         errno.EDQUOT, errno.EIO, errno.EBADF):
        return False
    if err.errno == errno.EPIPE:  # stdout read by a program that stopped reading (`| head -1`): nothing more to say
        with contextlib.suppress(OSError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    where = f": {err.filename}" if err.filename else (": standard output" if err.errno in (errno.EPIPE, errno.EBADF)
                                                      else "")
    _say(f"cargo-opt: cannot write the output: {err.strerror or err}{where}")
    return True


if __name__ == "__main__":
    raise SystemExit(main())
