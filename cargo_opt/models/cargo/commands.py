"""Cargo's own commands of the command line: ``info``, ``simulate``, ``min-tcot``, ``co-design``, ``robustness``.

The command line (:mod:`cargo_opt.cli`) adds them from the Cargo plugin's
``COMMANDS``; like every command, each is an ``add_<name>(parser)`` that adds
its options and a ``run_<name>(args)`` handler, both importing what they
compute with where they use it (``cargo-opt --help`` loads none of them).
The ``orbit`` command is generic (any robot, ``--model``); Cargo adds its
operating point to it (:func:`add_orbit_options`, :func:`orbit_parameters`).
"""

from __future__ import annotations

import argparse
import sys

from cargo_opt.cli_options import answer, bounded, count, names_among, number, signed_number
from cargo_opt.exit_codes import ExitCode


def _payload(text: str) -> float:
    """argparse type for ``--payload``: a number in the accepted range of ``payload_mass`` [kg]."""
    from cargo_opt.models.cargo.parameters import CargoParameters, ParameterError

    try:
        value = float(text)
        CargoParameters().replace(payload_mass=value)
    except ValueError as err:  # ParameterError is a ValueError too
        reason = err.detail if isinstance(err, ParameterError) else f"expected a number of kg, got {text!r}"
        raise argparse.ArgumentTypeError(reason) from None
    return value


def _parameters(args: argparse.Namespace):
    """The Cargo parameters of ``--parameters FILE`` (Table I without it)."""
    from cargo_opt.models.cargo.parameters import CargoParameters

    return CargoParameters.from_mapping(_overrides(args))


def _overrides(args: argparse.Namespace) -> dict:
    """The checked overrides of ``--parameters FILE`` ({} without it; the problem layer is loaded only for one).

    The hip torque's entries are the commands' own options, so a file that sets them is refused (exit 2).
    """
    if not args.parameters:
        return {}
    from cargo_opt.models.cargo.plugin import torque_values
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.problems.loader import load_parameters

    overrides = load_parameters(args.parameters, "cargo")
    torque = torque_values(overrides)
    if torque:
        raise ProblemError(f"{args.parameters}: {next(iter(torque))}: the hip torque is set by this command's own "
                           "options, not by the parameter file")
    return overrides


def _given(values: dict) -> dict:
    """The entries of ``values`` that were given (not None): the rest keep the problem kind's defaults."""
    return {name: value for name, value in values.items() if value is not None}


#: Where the commands' options go in their kinds' problems (for messages: a mistake names the option).
OPTION_KEYS = {("payload",): "--payload", ("payloads",): "--payloads", ("objective",): "--objective",
               ("amplitude",): "--amplitude", ("frequency",): "--frequency", ("model", "parameters"): "--parameters",
               ("optimisation", "min_hop_height"): "--min-hop-height",
               ("optimisation", "max_spectral_radius"): "--max-spectral-radius",
               ("optimisation", "scenarios"): "--scenarios",
               ("optimisation", "scenario_objective"): "--scenario-objective",
               ("optimisation", "hop_margin"): "--hop-margin",
               **{("protocol", key): f"--{key}" for key in ("cycles", "analysed", "method", "step")},
               ("protocol", "min_step"): "--step"}


def _problem(command: str, kind: str, args: argparse.Namespace, **data):
    """The in-memory problem of ``kind`` that ``cargo-opt command`` computes, validated as a file of that kind."""
    from cargo_opt.problems.loader import command_problem

    return command_problem(f"cargo-opt {command}", kind, {"model": {"parameters": _overrides(args)}, **data},
                           OPTION_KEYS)


def _protocol_keys(cycles: int | None, analysed: int | None = None, **given) -> dict:
    """A ``protocol:`` section of the options given; ``analysed`` defaults to half the cycles (the paper's 25 of
    50), the other keys to the kind's (the :class:`~cargo_opt.models.cargo.paper.protocol.Protocol` defaults)."""
    from cargo_opt.models.cargo.paper.protocol import Protocol

    analysed = analysed or max(1, (cycles or Protocol.cycles) // 2)
    return _given({"cycles": cycles, "analysed": analysed, **given})


def run_info(args: argparse.Namespace) -> int:
    from cargo_opt.models.cargo.paper.natural_frequency import analyse_payload
    from cargo_opt.models.cargo import CargoModel
    from cargo_opt.report.jsonfile import dumps
    from cargo_opt.models.cargo.paper.standing import standing_record, standing_text

    parameters = _parameters(args)
    if args.payload is not None:
        parameters = parameters.replace(payload_mass=args.payload)
    analysis = analyse_payload(CargoModel(parameters), parameters.payload_mass)
    print(dumps(standing_record(parameters, analysis)) if args.json else standing_text(parameters, analysis))
    return ExitCode.OK


def add_info(info: argparse.ArgumentParser) -> None:
    info.description = ("Print every model parameter (value, unit, source), the static equilibrium of the standing "
                        "robot (with the paper's coordinates q) and its natural frequencies: Eq. 17 with and without "
                        "the motor inertia, and the full model linearised about the equilibrium.")
    info.epilog = ("examples:\n  cargo-opt info --payload 100\n  cargo-opt info --payload 50 --json\n"
                   "  cargo-opt info --payload 0 --parameters my_robot.yaml   # my_robot.yaml: spring_stiffness: 2000")
    info.add_argument("--payload", type=_payload, metavar="KG",
                      help="payload mass [kg], >= 0 (default: the parameters' payload_mass, 100 kg in Table I)")
    info.add_argument("--parameters", metavar="FILE.yaml",
                      help="YAML mapping of parameter overrides, e.g. 'spring_stiffness: 2000'")
    info.add_argument("--json", action="store_true", help="print one JSON object instead of tables")
    info.set_defaults(handler=run_info)


def run_simulate(args: argparse.Namespace) -> int:
    """One protocol run: the ``simulation`` kind's run of this command's problem, with its ground and disturbances
    (which the kind has no keys for); exit 3 when the simulation itself failed (classification ``failed``)."""
    from cargo_opt.models.cargo.kinds.simulation import protocol_run
    from cargo_opt.models.cargo.paper.protocol import Protocol
    from cargo_opt.models.cargo.paper.run_summary import run_text

    stepped = {} if args.step is None else {"step": args.step, "min_step": min(Protocol.min_step, args.step)}
    section = _protocol_keys(args.cycles, args.analysed, **_given({"method": args.method}), **stepped)
    problem = _problem("simulate", "simulation", args, payload=args.payload, amplitude=args.amplitude,
                       frequency=args.frequency, protocol=section)
    _, protocol, result = refusing_disturbances(protocol_run, problem, disturbances=tuple(args.disturbance),
                                                **_ground(args))
    return answer(args.json, result.as_dict(), lambda: run_text(result, protocol) + _disturbance_lines(result),
                  f"simulate failed: {result.reason}" if result.classification == "failed" else None)


def add_simulate(simulate: argparse.ArgumentParser) -> None:
    from cargo_opt.models.cargo.paper.protocol import METHODS, PROTOCOL_SETTINGS, Protocol

    simulate.description = (
        "Start at rest in the static equilibrium, apply T = A sin(2 pi f t) for the given number of torque cycles, "
        "analyse the last ones (Section III-D) and print the classification, its reason and the summary metrics "
        "(TCOT, speed, cyclic deviation, duty factor, ...). Exit code 3 when the simulation failed.")
    simulate.epilog = ("examples:\n  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62\n"
                       "  cargo-opt simulate --payload 100 --amplitude 18 --frequency 2.62 --cycles 8 --json\n"
                       "  cargo-opt simulate --payload 100 --amplitude 30 --frequency 2.6 --slope 0.02 --friction 0.5\n"
                       "  cargo-opt simulate --payload 100 --amplitude 30 --frequency 2.6 --disturbance step=-0.01@30 "
                       "--disturbance push=0.3@40")
    _add_operating_point(simulate)
    simulate.add_argument("--cycles", type=bounded(PROTOCOL_SETTINGS["cycles"].bounds), metavar="N",
                          help=f"torque cycles from rest (default {Protocol.cycles}, the paper's)")
    simulate.add_argument("--analysed", type=bounded(PROTOCOL_SETTINGS["analysed"].bounds), metavar="N",
                          help="last cycles analysed (default: half of --cycles, the paper's 25 of 50)")
    simulate.add_argument("--method", choices=METHODS,
                          help="the simulator: event-driven (default) or the paper's time stepping (Section III-A)")
    simulate.add_argument("--step", type=bounded(PROTOCOL_SETTINGS["step"].bounds), metavar="SECONDS",
                          help=f"time stepping: the nominal step (default {Protocol.step:g} s, the paper's; bisected "
                               f"down to {Protocol.min_step:g} s or this step, whichever is smaller)")
    simulate.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    simulate.add_argument("--slope", type=signed_number("rad"), metavar="RAD",
                          help="ground slope [rad], uphill positive (default 0; |slope| < atan(friction))")
    simulate.add_argument("--friction", type=number("-"), metavar="MU",
                          help="Coulomb friction coefficient of the ground (default: the parameters', 0.28)")
    simulate.add_argument("--disturbance", type=_disturbance, action="append", default=[], metavar="KIND=SIZE@CYCLE",
                          help="a step of the ground [m] (step=-0.01@30: 10 mm down in the first flight of cycle 30; "
                               "it stays) or a push [m/s] along the ground (push=0.3@30), at the highest point of the "
                               "first flight of that cycle (cycles from 0); repeatable, one per cycle")
    simulate.add_argument("--json", action="store_true",
                          help="print one JSON object (classification, reason, tcot, speed, ...) instead of a table")
    simulate.set_defaults(handler=run_simulate)


def _ground(args: argparse.Namespace) -> dict[str, float]:
    """The model parameters of ``--slope`` and ``--friction`` that were given."""
    given = {"ground_slope": args.slope, "friction_coefficient": args.friction}
    return {name: value for name, value in given.items() if value is not None}


def _disturbance(text: str):
    """argparse type for ``--disturbance``: ``step=DH@K`` [m] or ``push=DV@K`` [m/s]."""
    from cargo_opt.models.cargo.disturbances import Disturbance, DisturbanceError

    try:
        return Disturbance.parse(text)
    except DisturbanceError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def refusing_disturbances(compute, *args, **kwargs):
    """``compute(*args, **kwargs)`` with a disturbance or ground that makes no sense reported as bad input (exit 2)."""
    from cargo_opt.models.cargo.disturbances import DisturbanceError
    from cargo_opt.problems.errors import ProblemError

    try:
        return compute(*args, **kwargs)
    except DisturbanceError as err:
        raise ProblemError(str(err)) from None


def _disturbance_lines(result) -> str:
    """One line per disturbance applied in a run: when, and the clearance there."""
    return "".join(f"\n  {d['disturbance']}: applied at t = {d['time']:.6g} s, foot clearance "
                   f"{d['clearance'] * 1e3:.4g} mm" for d in result.disturbances)


def _scenario(text: str) -> tuple[str, tuple[float, ...]]:
    """argparse type for ``--scenarios NAME=V1,V2,...``: a Cargo parameter (not the torque) and its values (SI),
    each in the parameter's accepted range."""
    from cargo_opt.models.cargo.parameters import CargoParameters, ParameterError
    from cargo_opt.models.cargo.plugin import torque_values

    name, sep, values = text.partition("=")
    name = name.strip()
    if not sep or not values.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=V1,V2,... (e.g. friction_coefficient=0.25,0.28,0.31), "
                                         f"got {text!r}")
    if name not in CargoParameters().as_dict() or torque_values({name: 0.0}):
        raise argparse.ArgumentTypeError(f"{name!r} is not a Cargo parameter a scenario may vary (the torque is "
                                         f"the gait's own)")
    found = []
    for item in values.split(","):
        try:
            value = float(item)
            CargoParameters().replace(**{name: value})
        except ValueError as err:  # ParameterError is a ValueError too
            reason = err.detail if isinstance(err, ParameterError) else f"expected a number, got {item.strip()!r}"
            raise argparse.ArgumentTypeError(f"{name}: {reason}") from None
        found.append(value)
    return name, tuple(found)


def run_min_tcot(args: argparse.Namespace) -> int:
    """The verified minimum-TCOT gait at one payload (the ``min_tcot`` kind's, with this command's sensitivities;
    a robust one with ``--scenarios``); exit 3 unless it is optimal and verified."""
    import dataclasses

    problem = _problem("min-tcot", "min_tcot", args, payload=args.payload,
                       optimisation=_given({"min_hop_height": args.min_hop_height,
                                            "max_spectral_radius": args.max_spectral_radius, **_scenario_keys(args)}))
    from cargo_opt.models.cargo.kinds.min_tcot import kind_model, options_of  # after the kinds' registry has loaded
    from cargo_opt.models.cargo.kinds.scenario_keys import scenario_options
    from cargo_opt.models.cargo.paper.protocol import Protocol

    model, data = kind_model(problem), problem.data
    options = dataclasses.replace(options_of(data), sensitivities=args.sensitivities or ())
    scenarios = scenario_options(data["optimisation"])
    if scenarios is not None:
        return _run_robust(args, model, options, scenarios)
    from cargo_opt.optimisation.gait_finder import find_optimum
    from cargo_opt.models.cargo.kinds.min_tcot_report import search_text, sensitivity_text, summary_text

    optimum = find_optimum(model, data["payload"], options, Protocol(**data["protocol"]))
    record = optimum.as_dict()
    text = summary_text([record]) + f"\n  {record['message']}\n" + search_text(record)
    if "sensitivities" in record:
        text += "\n" + sensitivity_text(record)
    return answer(args.json, record, lambda: text,
                  None if optimum.verified else f"min-tcot: {optimum.status}: {optimum.message}")


def _scenario_keys(args: argparse.Namespace) -> dict:
    """The ``optimisation:`` keys of a robust gait that ``--scenarios``, ``--scenario-objective`` and
    ``--hop-margin`` give (the kind checks them); a parameter listed twice is refused (exit 2)."""
    from cargo_opt.problems.errors import ProblemError

    names = [name for name, _ in args.scenarios or ()]
    repeated = sorted({name for name in names if names.count(name) > 1})
    if repeated:
        raise ProblemError(f"--scenarios: {', '.join(repeated)} given twice (one list per parameter)")
    return {"scenarios": {name: list(values) for name, values in args.scenarios} if args.scenarios else None,
            "scenario_objective": args.scenario_objective, "hop_margin": getattr(args, "hop_margin", None)}


def _run_robust(args: argparse.Namespace, model, options, scenarios) -> int:
    """``min-tcot --scenarios``: the robust gait over the product of the scenario lists."""
    from cargo_opt.models.cargo.kinds.min_tcot_report import robust_text
    from cargo_opt.optimisation.scenarios import robust_optimum
    from cargo_opt.problems.errors import ProblemError

    if args.sensitivities:
        raise ProblemError("--sensitivities: not available for a robust gait (--scenarios)")
    robust = robust_optimum(model, args.payload, scenarios, options)
    record = robust.as_dict()
    return answer(args.json, record, lambda: robust_text(record),
                  None if robust.verified else f"min-tcot: robust gait: {robust.status}: {robust.message}")


def add_min_tcot(min_tcot: argparse.ArgumentParser) -> None:
    min_tcot.description = (
        "Minimise TCOT over the hip torque (A, f) and the periodic orbit (multiple shooting) with IPOPT, subject to "
        "the hybrid, periodicity and Table II constraints, a minimum hop height and positive speed; then re-solve "
        "the orbit, compute its Floquet multipliers and run the paper's protocol from standstill at the optimum. "
        "Exit code 0 only for an optimum the simulator verified; 3 for an infeasible, failed or unverified one "
        "(with IPOPT's status).")
    min_tcot.epilog = ("examples:\n  cargo-opt min-tcot --payload 100\n  cargo-opt min-tcot --payload 100 --json\n"
                       "  cargo-opt min-tcot --payload 100 --parameters limits.yaml   # limits.yaml: "
                       "max_continuous_current: 0.5\n  cargo-opt min-tcot --payload 100 --sensitivities --json\n"
                       "  cargo-opt min-tcot --payload 100 --scenarios friction_coefficient=0.25,0.28,0.31 "
                       "--scenarios payload_mass=95,100,105 --json")
    min_tcot.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    from cargo_opt.optimisation.options import OPTION_TABLE, MinTcotOptions

    min_tcot.add_argument("--min-hop-height", type=bounded(OPTION_TABLE["min_hop_height"].bounds), metavar="M",
                          help=f"least apex foot clearance [m] (default {MinTcotOptions.min_hop_height:g}, the "
                               "paper's filter)")
    min_tcot.add_argument("--max-spectral-radius", type=bounded(OPTION_TABLE["max_spectral_radius"].bounds),
                          metavar="RHO",
                          help="stability margin: constrain the spectral radius of the optimum's monodromy to <= RHO")
    min_tcot.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    from cargo_opt.models.cargo.model import DESIGN_PARAMETERS

    min_tcot.add_argument("--sensitivities", nargs="?", type=names_among(DESIGN_PARAMETERS),
                          const=("spring_stiffness", "foot_radius"), metavar="NAMES",
                          help="also the optimum's derivatives dTCOT_min, dA, df by the model parameters NAMES "
                               "(comma-separated; default spring_stiffness,foot_radius), from the solved NLP")
    min_tcot.add_argument("--scenarios", action="append", type=_scenario, metavar="NAME=V1,V2,...",
                          help="a robust gait: one torque (A, f) whose periodic orbit meets every constraint at "
                               "each value of the Cargo parameter NAME (SI units); repeat for several parameters "
                               "(their product; the nominal conditions are always one scenario)")
    min_tcot.add_argument("--scenario-objective", choices=("nominal", "worst"),
                          help="with --scenarios: minimise the nominal TCOT (default) or the worst over them")
    min_tcot.add_argument("--hop-margin", type=number("m"), metavar="M",
                          help="with --scenarios: every scenario's hop at least --min-hop-height + M [m]")
    min_tcot.add_argument("--json", action="store_true",
                          help="print one JSON object (tcot, amplitude, frequency, verified, ipopt, ...; "
                               "sensitivities, amplitude_sensitivities, frequency_sensitivities; with "
                               "--scenarios: scenarios, one record per scenario with its own verified, "
                               "nominal_tcot, price_of_robustness)")
    min_tcot.set_defaults(handler=run_min_tcot)


def _payload_list(text: str) -> tuple[float, ...]:
    """argparse type for ``--payloads``: comma-separated payload masses [kg], each in the accepted range."""
    return tuple(_payload(item) for item in text.split(","))


def run_co_design(args: argparse.Namespace) -> int:
    """The co-designed spring and foot over the payloads (the ``co_design`` kind's, with this command's scenarios);
    exit 3 unless solved and every gait verified."""
    problem = _problem("co-design", "co_design", args, **_given({"payloads": args.payloads and list(args.payloads),
                                                                 "objective": args.objective}),
                       optimisation=_given({"max_spectral_radius": args.max_spectral_radius, **_scenario_keys(args)}))
    from cargo_opt.models.cargo.kinds.co_design_solve import co_design_options  # after the kinds' registry has loaded
    from cargo_opt.models.cargo.kinds.co_design_report import summary_text
    from cargo_opt.models.cargo.kinds.design_records import CoDesignRecord
    from cargo_opt.models.cargo.kinds.min_tcot import kind_model
    from cargo_opt.models.cargo.paper.protocol import Protocol
    from cargo_opt.optimisation.co_design import co_design

    options = co_design_options(problem.data)
    record = co_design(kind_model(problem), options, Protocol(**problem.data["protocol"])).as_dict()
    return answer(args.json, record, lambda: summary_text(CoDesignRecord.of(record)),
                  None if record["verified"] else f"co-design: {record['status']}: {record['message']}")


def add_co_design(co: argparse.ArgumentParser) -> None:
    co.description = (
        "Minimise the mean (or worst) TCOT_min over the payloads in one NLP whose unknowns are the spring stiffness "
        "and foot radius (0.5-2x Table I, 0.25-0.7 m) and one periodic gait per payload, under every constraint of "
        "min-tcot and a stability margin; then verify every gait by simulation at the co-designed robot. Exit code "
        "0 only when solved and every gait is verified; 3 otherwise.")
    co.epilog = ("examples:\n  cargo-opt co-design --payloads 0,50,100,150\n"
                 "  cargo-opt co-design --payloads 100,150 --objective max --json\n"
                 "  cargo-opt co-design --payloads 50,100 --scenarios friction_coefficient=0.25,0.31")
    from cargo_opt.optimisation.design_options import MAX_SPECTRAL_RADIUS, PAYLOADS, Objective
    from cargo_opt.optimisation.options import OPTION_TABLE

    co.add_argument("--payloads", type=_payload_list, metavar="KG,KG,...",
                    help=f"payload masses [kg] (default {','.join(f'{m:g}' for m in PAYLOADS)})")
    co.add_argument("--objective", choices=tuple(o.value for o in Objective),
                    help=f"minimise the mean or the worst TCOT_min over the payloads (default {Objective.MEAN.value})")
    co.add_argument("--max-spectral-radius", type=bounded(OPTION_TABLE["max_spectral_radius"].bounds), metavar="RHO",
                    help=f"stability margin of every gait (default {MAX_SPECTRAL_RADIUS:g})")
    co.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    co.add_argument("--scenarios", action="append", type=_scenario, metavar="NAME=V1,V2,...",
                    help="robust gaits: every payload's one torque must also hold at each value of the Cargo "
                         "parameter NAME other than the payload (repeat for several: their product)")
    co.add_argument("--scenario-objective", choices=("nominal", "worst"),
                    help="with --scenarios: each payload's term is its nominal TCOT (default) or its worst")
    co.add_argument("--json", action="store_true",
                    help="print one JSON object (design, objective, baseline_objective, improvement, payloads; "
                         "with --scenarios each payload's scenarios)")
    co.set_defaults(handler=run_co_design)


def add_orbit_options(orbit: argparse.ArgumentParser) -> None:
    """Cargo's options of the generic ``orbit`` command: its operating point and the protocol run of its guess."""
    from cargo_opt.models.cargo.paper.protocol import PROTOCOL_SETTINGS, Protocol

    group = orbit.add_argument_group("cargo (--model cargo, the default)")
    group.add_argument("--payload", type=_payload, metavar="KG", help="payload mass [kg], >= 0")
    group.add_argument("--amplitude", type=number("N m"), metavar="NM", help="hip torque amplitude A [N m]")
    group.add_argument("--frequency", type=number("Hz", positive=True), metavar="HZ",
                       help="hip torque frequency f [Hz]")
    group.add_argument("--cycles", type=bounded(PROTOCOL_SETTINGS["cycles"].bounds), metavar="N",
                       help=f"torque cycles of the protocol run that gives the guess (default {Protocol.cycles})")


#: The options :func:`add_orbit_options` adds, with the parameter each sets.
ORBIT_VALUES = {"payload": "payload_mass", "amplitude": "amplitude", "frequency": "frequency"}


def orbit_start(args: argparse.Namespace, overrides: dict) -> tuple[dict, dict]:
    """The parameter overrides and gait-start settings of ``cargo-opt orbit`` for Cargo (exit 2 without an
    operating point: payload, amplitude and frequency, from the options or the parameter file); the ``orbit``
    problem checks them (the protocol run's size among them)."""
    from cargo_opt.problems.errors import ProblemError

    values = {**overrides, **{name: getattr(args, option) for option, name in ORBIT_VALUES.items()
                              if getattr(args, option) is not None}}
    missing = [f"--{option}" for option, name in ORBIT_VALUES.items() if name not in values]
    if missing:
        raise ProblemError(f"cargo-opt orbit: the cargo robot's operating point needs {', '.join(missing)} (or "
                           "the same entries in --parameters)")
    return values, {"protocol": _protocol_keys(args.cycles)}


def _add_operating_point(command: argparse.ArgumentParser) -> None:
    """The required ``--payload``, ``--amplitude`` and ``--frequency`` of one operating point."""
    command.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    command.add_argument("--amplitude", type=number("N m"), required=True, metavar="NM",
                         help="hip torque amplitude A [N m]")
    command.add_argument("--frequency", type=number("Hz", positive=True), required=True, metavar="HZ",
                         help="hip torque frequency f [Hz]")




def run_robustness(args: argparse.Namespace) -> int:
    """The robustness record of one gait; exit 3 when there is no gait to measure."""
    from cargo_opt.models.cargo.cache import cargo_model
    from cargo_opt.models.cargo.robustness.first_passage import rough_ground
    from cargo_opt.models.cargo.robustness.record import robustness_gait, robustness_record
    from cargo_opt.models.cargo.robustness.text import robustness_text
    from cargo_opt.problems.errors import ProblemError
    from cargo_opt.report.jsonfile import dumps

    if (args.amplitude is None) != (args.frequency is None):
        raise ProblemError("--amplitude and --frequency go together (without both: the minimum-TCOT gait)")
    model = cargo_model(_parameters(args).as_dict())
    gait, source, failure = robustness_gait(model, args.payload, args.amplitude, args.frequency)
    if gait is None:
        print(f"cargo-opt: robustness: no gait to measure ({source}): {failure}", file=sys.stderr)
        return ExitCode.SOLVE_FAILED
    record = robustness_record(model, gait, source)
    record["rough_ground"] = [rough_ground(model, gait.orbit, ground, args.runs) for ground in args.rough_ground]
    print(dumps(record) if args.json else robustness_text(record))
    return ExitCode.OK


def add_robustness(robust: argparse.ArgumentParser) -> None:
    robust.description = (
        "Measure how robust one gait is with its torque held fixed: the ranges of friction, payload and slope over "
        "which it keeps running (continuation of its periodic orbit), the largest step down, step up and pushes "
        "forwards and backwards it survives (simulation and bisection), each two ways: 'success' (the paper's four "
        "conditions still hold) and 'hopping' (the robot still hops forward), with the condition that ends it and "
        "the runs just inside and outside that confirm it; and the gait sensitivity norm for a step of the ground. "
        "Without --amplitude and --frequency the gait is the minimum-TCOT gait at the payload. Exit code 3 when "
        "there is no gait.")
    robust.epilog = ("examples:\n  cargo-opt robustness --payload 100\n"
                     "  cargo-opt robustness --payload 100 --amplitude 30 --frequency 2.6 --json\n"
                     "  cargo-opt robustness --payload 100 --amplitude 30 --frequency 2.6 --rough-ground height=0.004")
    robust.add_argument("--payload", type=_payload, required=True, metavar="KG", help="payload mass [kg], >= 0")
    robust.add_argument("--amplitude", type=number("N m"), metavar="NM", help="hip torque amplitude A [N m]")
    robust.add_argument("--frequency", type=number("Hz", positive=True), metavar="HZ",
                        help="hip torque frequency f [Hz]")
    robust.add_argument("--rough-ground", type=_rough_ground, action="append", default=[], metavar="KIND=SIGMA",
                        help="also the mean number of hops to failure on ground whose height (height=SIGMA [m]) or "
                             "friction (friction=SIGMA) is drawn anew in every hop, by a Markov chain on the stride "
                             "map and by Monte Carlo; repeatable")
    robust.add_argument("--runs", type=count(), default=200, metavar="N",
                        help="Monte Carlo runs of each --rough-ground (default 200)")
    robust.add_argument("--parameters", metavar="FILE.yaml", help="YAML mapping of parameter overrides")
    robust.add_argument("--json", action="store_true",
                        help="print one JSON object: friction_range, payload_range, slope_range, max_step_down, "
                             "max_step_up, max_push_forward, max_push_backward (each with success, hopping, "
                             "limiting_condition, confirmation), gait_sensitivity_norm, rough_ground, gait, timings")
    robust.set_defaults(handler=run_robustness)


def _rough_ground(text: str):
    """argparse type for ``--rough-ground``: ``height=SIGMA`` [m] or ``friction=SIGMA``."""
    from cargo_opt.models.cargo.robustness.first_passage import KINDS, RoughGround

    kind, _, sigma = text.partition("=")
    try:
        return RoughGround(kind.strip(), float(sigma))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected KIND=SIGMA with KIND among {', '.join(KINDS)} and SIGMA > 0, "
                                         f"e.g. height=0.004, got {text!r}") from None
