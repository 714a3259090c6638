"""Problem-file keys of Cargo's own kinds: Cargo parameters as numbers, payloads, the hip torque, the protocol.

Ranges come from :class:`~cargo_opt.models.cargo.parameters.CargoParameters`,
and the protocol's keys from its settings' rows
(:data:`~cargo_opt.models.cargo.paper.protocol.PROTOCOL_SETTINGS`) and the
defaults of :class:`~cargo_opt.models.cargo.paper.protocol.Protocol`, never
restated.
"""

from __future__ import annotations

import dataclasses
from typing import Any
from collections.abc import Callable

from cargo_opt.models.cargo.paper.protocol import PROTOCOL_SETTINGS, Protocol
from cargo_opt.models.cargo.parameters import CargoParameters, eq17_frequency
from cargo_opt.problems.common import number_range
from cargo_opt.problems.limits import MAX_SAMPLES, run_size_problem
from cargo_opt.problems.schema import Cursor, ListOf, Number, OneOf, settings_section
from cargo_opt.robots.parameters import bounds


_PARAMETER_FIELDS = {f.name: f for f in dataclasses.fields(CargoParameters)}
PARAMETER_NAMES = tuple(_PARAMETER_FIELDS)


def parameter_number(name: str) -> Number:
    """A :class:`Number` spec with the unit and accepted range of Cargo parameter ``name``."""
    return Number(**dataclasses.asdict(bounds(_PARAMETER_FIELDS[name].metadata)))


PAYLOAD_MASS = parameter_number("payload_mass")
PAYLOADS = OneOf((ListOf(PAYLOAD_MASS), number_range(PAYLOAD_MASS)))
#: The sine hip torque T = A·sin(2π f t): amplitude [N m] and frequency [Hz].
AMPLITUDE = Number(low=0.0, unit="N m")
FREQUENCY = Number(low=0.0, low_open=True, unit="Hz")

def check_run_size(cycles: int, frequency: float, samples_per_cycle: int, at: Cursor,
                   protocol: dict[str, Any] | None = None) -> None:
    """Raise ``at.error`` when the protocol run cannot be computed (see :func:`run_size_problem`); with the
    run's ``protocol`` section, a time-stepping run's count of steps is bounded too."""
    problem = run_size_problem(cycles, frequency, samples_per_cycle, _time_step(protocol))
    if problem:
        raise at.error(f"{cycles} torque cycles at {frequency:g} Hz: {problem}")


def _time_step(protocol: dict[str, Any] | None) -> float | None:
    """The nominal step [s] of a ``protocol:`` section's run by time stepping (None: event-driven, or no section)."""
    return protocol["step"] if protocol is not None and protocol.get("method") == "time_stepping" else None


def check_verifiable(data: dict[str, Any], root: Cursor) -> None:
    """Raise at the payload (``payload`` or an entry of ``payloads``) whose protocol runs near Eq. 17's natural
    frequency cannot be computed (:func:`run_size_problem`): the optimiser's start scan and its verification run
    there, so an optimum at that payload could be neither started nor verified."""
    key = "payload" if "payload" in data else "payloads"
    payloads = data.get(key)
    if payloads is None:
        return
    parameters, protocol = CargoParameters.from_mapping(data["model"]["parameters"]), data["protocol"]
    for i, payload in enumerate(payloads if isinstance(payloads, list) else [payloads]):
        frequency = eq17_frequency(parameters, payload)
        problem = run_size_problem(protocol["cycles"], frequency, protocol["samples_per_cycle"], _time_step(protocol))
        if problem:
            at = root.child(key) if key == "payload" else root.child(key).child(i)
            raise at.error(f"{payload:g} kg: the protocol runs of the start scan and the verification near Eq. 17's "
                           f"natural frequency {frequency:.3g} Hz cannot be computed: {problem}")


def _protocol(values: dict[str, Any], at: Cursor) -> dict[str, Any]:
    if values["analysed"] > values["cycles"]:
        raise at.child("analysed").error(f"expected at most cycles = {values['cycles']}, got {values['analysed']}")
    if values["cycles"] * values["samples_per_cycle"] > MAX_SAMPLES:
        raise at.child("cycles").error(f"{values['cycles']} cycles of {values['samples_per_cycle']} samples: "
                                       f"at most {MAX_SAMPLES} output samples are accepted")
    if values["min_step"] > values["step"]:
        raise at.child("min_step").error(f"expected at most step = {values['step']:g} s, got {values['min_step']:g}")
    return values


#: The ``protocol:`` keys: every setting of :class:`Protocol` but its round-off floor ``min_speed``.
PROTOCOL = settings_section(PROTOCOL_SETTINGS, Protocol, tuple(n for n in PROTOCOL_SETTINGS if n != "min_speed"),
                            convert=_protocol)


def cargo_parameters(problem) -> CargoParameters:
    """A Cargo kind's parameters: Table I with ``model.parameters`` applied (:func:`cargo_check` keeps the hip
    torque's entries out of them: the kind's own keys set the torque)."""
    return CargoParameters.from_mapping(problem.data["model"]["parameters"])


def cargo_check(kind_check: Callable[[dict[str, Any], Cursor], None] | None = None):
    """The check of a Cargo kind: its robot is Cargo, ``model.parameters`` sets no hip-torque entry (the kind's
    keys do), a protocol run at the kind's frequency is computable, then the kind's own ``kind_check``."""
    from cargo_opt.models.cargo.plugin import torque_values

    def check(data: dict[str, Any], root: Cursor) -> None:
        model = root.child("model")
        if data["model"]["name"] != "cargo":
            raise model.child("name").error(f"this kind is Cargo's: expected cargo, got {data['model']['name']!r}")
        torque = torque_values(data["model"]["parameters"])
        if torque:
            raise model.child("parameters").child(next(iter(torque))).error(
                "the hip torque is set by this kind's own keys, not by model.parameters")
        if "frequency" in data and "protocol" in data:
            protocol = data["protocol"]
            check_run_size(protocol["cycles"], data["frequency"], protocol["samples_per_cycle"],
                           root.child("protocol").child("cycles"), protocol)
        if kind_check is not None:
            kind_check(data, root)

    return check
