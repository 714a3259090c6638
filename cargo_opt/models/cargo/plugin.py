"""Cargo in the robot registry: built from plain data, its parameters, and the problem kinds only it has.

A problem file's ``model: {name: cargo, parameters: {...}}`` may set any
Cargo parameter (Table I/II and the reconstruction, :class:`CargoParameters`)
and the hip torque's own: ``amplitude`` [N m] and ``frequency`` [Hz] of the
paper's sine, or Fourier coefficients ``sin_k``/``cos_k`` [N m] (naming one
makes the torque the Fourier series up to the highest k, with sin_1 the
amplitude). ``options: {actuation: {profile: ..., ...}}`` names a torque
profile explicitly.
"""

from __future__ import annotations

import re
from typing import Any
from collections.abc import Mapping


#: Problem kinds only Cargo has, by name, with the module of each one's entry (the problem registry imports a
#: kind's module when the kind is first asked for).
KINDS = {name: f"cargo_opt.models.cargo.kinds.{module}" for name, module in (
    ("natural_frequency", "natural_frequency"), ("running_map", "running_map"), ("simulation", "simulation"),
    ("min_tcot", "min_tcot"), ("payload_sweep", "min_tcot"), ("design_study", "design_study"),
    ("co_design", "co_design"), ("robustness", "robustness"))}
#: Cargo's commands of the command line: (name, its line in ``cargo-opt --help``, "module:add_function").
COMMANDS = (
    ("info", "parameters, static equilibrium and natural frequencies at one payload",
     "cargo_opt.models.cargo.commands:add_info"),
    ("simulate", "one run of the paper's protocol at one payload, A and f", "cargo_opt.models.cargo.commands:add_simulate"),
    ("min-tcot", "the minimum-TCOT gait at one payload, verified by simulation",
     "cargo_opt.models.cargo.commands:add_min_tcot"),
    ("co-design", "the spring and foot cheapest over several payloads, one NLP",
     "cargo_opt.models.cargo.commands:add_co_design"),
    ("robustness", "one gait's parameter ranges, largest disturbances and sensitivity norm",
     "cargo_opt.models.cargo.commands:add_robustness"),
)
#: Cargo's options of the generic ``orbit`` command: the function adding them, the one reading them back into
#: parameter overrides and gait-start settings ("module:function"), their names, and the keys of the ``orbit``
#: problem they set (a mistake there names the option).
ORBIT_OPTIONS = {"add": "cargo_opt.models.cargo.commands:add_orbit_options",
                 "read": "cargo_opt.models.cargo.commands:orbit_start",
                 "options": ("payload", "amplitude", "frequency", "cycles"),
                 "keys": {("start", "protocol", "cycles"): "--cycles"}}
#: Highest Fourier harmonic a parameter name may carry.
MAX_HARMONIC = 10
_COEFFICIENT = re.compile(r"(sin|cos)_([1-9][0-9]*)")


def parameter_names() -> tuple[str, ...]:
    """The names an override may use: the Cargo parameters, the sine's amplitude and frequency (and ``sin_k``,
    ``cos_k``)."""
    return tuple(_parameters().describe_names()) + ("amplitude", "frequency")


def accepts(name: str) -> bool:
    """Whether ``name`` is a parameter an override may set."""
    return name in parameter_names() or bool(_COEFFICIENT.fullmatch(str(name)))


def json_schema() -> dict[str, Any]:
    """Every Cargo parameter with its unit, range, meaning, source and default; the torque's, and sin_k/cos_k."""
    schema = _parameters().json_schema()
    schema["properties"].update({
        "amplitude": {"type": "number", "minimum": 0, "description": "hip torque amplitude A [N m] (sin_1 of a "
                      "Fourier torque)"},
        "frequency": {"type": "number", "exclusiveMinimum": 0, "description": "hip torque frequency f [Hz]"}})
    schema["patternProperties"] = {r"^(sin|cos)_([1-9]|10)$": {"type": "number", "description": "a Fourier "
                                                              "coefficient of the hip torque [N m]"}}
    return schema


def describe() -> list[dict[str, Any]]:
    """Every Cargo parameter, then the hip torque's (the sine's amplitude and frequency, the Fourier terms)."""
    defaults = build({}, {}).actuation.defaults()
    return _parameters().describe() + [
        dict(name="amplitude", default=defaults["amplitude"], unit="N m", description="A, hip torque amplitude "
             "(sin_1 of a Fourier torque)", source="actuation", accepted="[0, inf)"),
        dict(name="frequency", default=defaults["frequency"], unit="Hz", description="f, hip torque frequency",
             source="actuation", accepted="(0, inf)"),
        dict(name=f"sin_k, cos_k (k = 1..{MAX_HARMONIC})", default=0.0, unit="N m", description="Fourier "
             "coefficients of the hip torque; naming one makes the torque the series up to the highest k",
             source="actuation", accepted="(-inf, inf)")]


def start_spec():
    """The settings of Cargo's gait start: ``protocol``, the paper's protocol run from standstill."""
    from cargo_opt.models.cargo.kinds.keys import PROTOCOL
    from cargo_opt.problems.schema import Key, Record

    return Record({"protocol": Key(PROTOCOL, "the run from standstill whose settled cycles give the mode sequence "
                                             "and the guess (the paper's protocol, Section III-D)", default=None)},
)


def check_start(start: Mapping[str, Any], parameters: Mapping[str, Any], at) -> None:
    """The protocol run must be computable at the problem's torque frequency (its size)."""
    from cargo_opt.models.cargo.kinds.keys import check_run_size

    protocol = start["protocol"]
    frequency = float(parameters["frequency"] if "frequency" in parameters else
                      build({}, {}).actuation.defaults()["frequency"])  # a model is built only for the default
    check_run_size(protocol["cycles"], frequency, protocol["samples_per_cycle"], at.child("protocol").child("cycles"),
                   protocol)


def vector_names(parameters: Mapping[str, Any]) -> tuple[str, ...]:
    """The entries of Cargo's parameter vector p with these overrides: the torque's, the design parameters, then
    the ground's (slope, height)."""
    from cargo_opt.models.cargo.cache import actuation_profile
    from cargo_opt.models.cargo.model import SYMBOLIC_PARAMETERS

    return tuple(actuation_profile(profile_for(torque_values(parameters))).parameter_names) + SYMBOLIC_PARAMETERS


def vector_spec(name: str, parameters: Mapping[str, Any]):
    """The spec of p's entry ``name`` with its value under these overrides (None if p has no such entry)."""
    from cargo_opt.models.cargo.cache import actuation_profile
    from cargo_opt.models.cargo.model import GROUND_SPECS
    from cargo_opt.robots.interface import ParameterSpec

    if name not in vector_names(parameters):
        return None
    ground = next((s for s in GROUND_SPECS if s.name == name), None)
    if ground is not None:
        return ground
    values = {**actuation_profile(profile_for(torque_values(parameters))).defaults(),
              **_parameters().from_mapping({k: v for k, v in parameters.items() if k not in torque_values(parameters)})
              .as_dict(), **parameters}
    if profile_for(torque_values(parameters))["profile"] == "fourier" and "amplitude" in parameters:
        values["sin_1"] = parameters["amplitude"]
    spec = next((s for s in _parameters()().specs() if s.name == name), None)
    if spec is not None:
        return ParameterSpec(name, values[name], spec.unit, spec.description, spec.source, spec.low, spec.high, True)
    unit = "Hz" if name == "frequency" else "N m"
    low = 0.0 if name in ("amplitude", "frequency") else None
    return ParameterSpec(name, values[name], unit, f"hip torque {name}", "actuation", low, None, True)


def torque_values(parameters: Mapping[str, Any]) -> dict[str, float]:
    """The torque's parameters among ``parameters`` (amplitude, frequency, sin_k, cos_k)."""
    return {name: value for name, value in parameters.items()
            if name in ("amplitude", "frequency") or _COEFFICIENT.fullmatch(name)}


def profile_for(values: Mapping[str, float]) -> dict[str, Any]:
    """The sine, or the Fourier series up to the highest harmonic named (the amplitude as sin_1)."""
    orders = [int(_COEFFICIENT.fullmatch(name).group(2)) for name in values if _COEFFICIENT.fullmatch(name)]
    return {"profile": "fourier", "harmonics": max(orders)} if orders else {"profile": "sine"}


def build(parameters: Mapping[str, Any], options: Mapping[str, Any]):
    """Cargo with ``parameters`` overrides (the torque's values the defaults of p), ``options.actuation``."""
    values = torque_values(parameters)
    fields = {name: value for name, value in parameters.items() if name not in values}
    profile = dict(options.get("actuation") or profile_for(values))
    if profile["profile"] == "fourier" and "amplitude" in values:
        values["sin_1"] = values.pop("amplitude")
    from cargo_opt.models.cargo.cache import cargo_model

    model = cargo_model(fields, profile)
    return model.with_actuation_values(**values) if values else model


def validate(parameters: Mapping[str, Any] | None, where: str = "") -> dict[str, Any]:
    """The overrides, checked: Cargo parameters by their ranges, the torque's as numbers (amplitude ≥ 0,
    frequency > 0, harmonics up to :data:`MAX_HARMONIC`); a ParameterError naming the key otherwise."""
    parameters = dict(parameters or {})
    values = torque_values(parameters)
    prefix = f"{where}." if where else ""
    if "sin_1" in values and "amplitude" in values:
        raise _parameter_error()(prefix + "sin_1", "sin_1 is the amplitude of a Fourier torque: give `amplitude` or "
                             "`sin_1`, not both")
    for name, value in values.items():
        match = _COEFFICIENT.fullmatch(name)
        if match and int(match.group(2)) > MAX_HARMONIC:
            raise _parameter_error()(prefix + name, f"harmonics up to k = {MAX_HARMONIC} are accepted")
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _parameter_error()(prefix + name, f"expected a number, got {value!r}")
        low_open = name == "frequency"
        if (name in ("amplitude", "frequency")) and (value < 0 or (low_open and value == 0)):
            raise _parameter_error()(prefix + name, f"{value:g} is outside the accepted range "
                                 f"{'(0' if low_open else '[0'}, inf)")
    fields = {name: value for name, value in parameters.items() if name not in values}
    checked = _parameters().from_mapping(fields, where=where).as_dict()
    return {**{name: checked[name] for name in fields}, **{name: float(v) for name, v in values.items()}}


def _parameters():
    """Cargo's parameter structure (imported on use: the registry and ``--help`` load no NumPy)."""
    from cargo_opt.models.cargo.parameters import CargoParameters

    return CargoParameters


def _parameter_error():
    from cargo_opt.robots.parameters import ParameterError

    return ParameterError
