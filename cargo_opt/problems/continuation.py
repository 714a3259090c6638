"""Problem kind ``continuation``: a gait followed in one parameter, with its bifurcations.

Keys: those of the ``orbit`` kind for the starting gait (``model`` with the
gait's parameters, ``start``, ``shooting``), then ``parameter``, the robot
parameter to continue in (any entry of its parameter vector: Cargo's
torque amplitude [N m] or frequency [Hz] or Fourier coefficients, its
payload_mass [kg], spring_stiffness [N m/rad], foot_radius [m],
hip_damping, friction_coefficient; the walker's slope [rad]), ``to``, the
value to continue to, or a list of two, one below and one above the
starting value, to continue both ways, and the ``continuation`` section
(steps and limits of :class:`~cargo_opt.hybrid.continuation.ContinuationOptions`,
its defaults). The starting gait is found as by the ``orbit`` kind, then
:func:`~cargo_opt.hybrid.continuation.continue_orbit` follows it towards each
target (pseudo-arclength through folds; stability changes, folds and
mode-sequence changes located; past a sequence change the new sequence is
re-detected by simulation).

Writes ``result.json`` (the starting gait; per direction its status,
message, points — parameter, exact metrics, spectral radius, stability,
multipliers, mode sequence, residual — events, each with a one-phrase
``what``, and ``bifurcations``, each with its ``kind`` (period_doubling,
saddle_node, neimark_sacker) and ``parameter_value``; the checks;
provenance), ``branch.csv`` (one row per point),
``branch.npz`` (the same per point, with every multiplier), the figures
``bifurcation`` (the robot's speed and cost of transport, or its period,
against the parameter), ``branch_moduli``
(|μ| along the branch) and ``branch_multipliers`` (the complex plane) and
``report.md`` with the events as a table: what happens where. Its checks:
the starting gait was found (residual and sequence), and every point of
the branch meets the residual bound with a consistent mode sequence. A
direction that ends before its target (the gait stops existing, or turns
into a motion of another period) is a result, reported as information; a
starting gait that cannot be found is a failure (exit 3).

``parameter`` and ``to`` are checked against the robot's parameters (its
plugin's accepted range) and the starting value when the file is loaded,
so by ``cargo-opt validate`` too, as one message with file, line and key.

This module holds the kind's entry and keys; the branch is computed and
written by :mod:`cargo_opt.problems.continuation_solve`.
"""

from __future__ import annotations

from typing import Any

from cargo_opt.hybrid.continuation_options import CONTINUATION_SETTINGS, ContinuationOptions
from cargo_opt.problems.limits import MAX_CONTINUATION_POINTS
from cargo_opt.problems.orbit import GAIT_KEYS, check_gait
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, Number, Spec, Text, settings_section
from cargo_opt.robots.interface import ParameterSpec
from cargo_opt.robots.registry import plugin


def parameter_spec(data: dict[str, Any]) -> ParameterSpec | None:
    """The continued parameter's spec (unit, range, the starting value) from the robot's plugin; None if the
    robot's parameter vector has no entry of that name."""
    return plugin(data["model"]["name"]).vector_spec(data["parameter"], data["model"]["parameters"])


def parameter_unit(data: dict[str, Any]) -> str:
    """The unit of the continued parameter for labels (empty for ratios, written "-" in the parameter tables)."""
    unit = parameter_spec(data).unit
    return "" if unit == "-" else unit


class Targets(Spec):
    """``to``: one number, or a list of two different numbers; normalised to a list."""

    expected = "a number, or a list of two numbers (one below, one above the starting value: both ways)"

    def check(self, value: Any, at: Cursor) -> list[float]:
        if not isinstance(value, list):
            return [Number().check(value, at)]
        if len(value) != 2:
            raise at.error(f"expected {self.expected}, got a list of {len(value)}")
        targets = [Number().check(v, at.child(i)) for i, v in enumerate(value)]
        if targets[0] == targets[1]:
            raise at.child(1).error(f"expected a value other than the first, {targets[0]:g}")
        return targets

    def json_schema(self) -> dict[str, Any]:
        return {"anyOf": [{"type": "number"},
                          {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2}]}


def _steps(values: dict[str, Any], at: Cursor) -> dict[str, Any]:
    if values["step"] < values["min_step"]:
        raise at.child("step").error(f"expected at least min_step = {values['min_step']:g}, got {values['step']:g}")
    if values["step"] > values["max_step"]:
        raise at.child("step").error(f"expected at most max_step = {values['max_step']:g}, got {values['step']:g}")
    return values


#: The ``continuation:`` keys a problem file may set (the rest keep the defaults of ContinuationOptions).
CONTINUATION_KEYS = ("step", "min_step", "max_step", "max_points", "redetect_periods")
CONTINUATION = settings_section(CONTINUATION_SETTINGS, ContinuationOptions, CONTINUATION_KEYS,
                                highs={"max_points": MAX_CONTINUATION_POINTS}, convert=_steps)


# --------------------------------------------------------------------------- input the schema cannot check


def check_targets(data: dict[str, Any], root: Cursor) -> None:
    """``parameter`` among the robot's, ``to`` against its range and the starting value (the kind's check)."""
    check_gait(data, root)
    spec = parameter_spec(data)
    if spec is None:
        Text(plugin(data["model"]["name"]).vector_names(data["model"]["parameters"])).check(
            data["parameter"], root.child("parameter"))  # raises: the choices, and the closest one
    targets, start, name, unit = data["to"], float(spec.default), data["parameter"], parameter_unit(data)
    at = root.child("to")
    number = Number(low=spec.low, high=spec.high, unit=spec.unit)
    for i, target in enumerate(targets):
        here = at.child(i) if len(targets) == 2 else at
        number.check(target, here)
        if target == start:
            raise here.error(f"expected a value other than the starting {name} = {start:g} {unit}".rstrip())
    if len(targets) == 2 and (targets[0] - start) * (targets[1] - start) > 0:
        raise at.error(f"expected one value below and one above the starting {name} = {start:g} {unit}".rstrip()
                       + f" to continue both ways, got {targets[0]:g} and {targets[1]:g}")


KIND = ProblemKind(
    name="continuation",
    summary="one gait followed in a parameter (payload, stiffness, amplitude, ...) through folds: stability "
            "changes, folds and mode-sequence changes located, the bifurcation diagram",
    keys={
        **GAIT_KEYS,
        "parameter": Key(Text(), "the robot parameter to continue in (an entry of its parameter vector)"),
        "to": Key(Targets(), "the value to continue to, or [below, above] the start to continue both ways"),
        "continuation": Key(CONTINUATION, "steps and limits of the pseudo-arclength continuation", default=None),
    },
    solve="cargo_opt.problems.continuation_solve:solve",
    record="cargo_opt.problems.continuation_solve:ContinuationRecord",
    page="cargo_opt.report.page.kinds.gait:continuation_page",
    check=check_targets,
)
