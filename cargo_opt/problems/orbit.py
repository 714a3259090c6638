"""Problem kind ``orbit``: one gait of a robot as an exact periodic orbit, with its Floquet multipliers.

Keys (besides ``description``, ``outputs``, ``quick``): ``model`` (the
robot by name and its parameters, the gait's operating point among them:
Cargo's payload, torque amplitude and frequency, the walker's slope),
``start`` (the settings of the robot's gait start: Cargo's ``protocol``,
the run from standstill whose settled cycles give the mode sequence and
the guess; the walker's ``gait``, long or short), the ``shooting`` section
(nodes per segment, solver ``newton`` or ``ipopt``, integrator and solver
tolerances, the residual accepted as converged). Solves
:func:`~cargo_opt.analysis.gait.find_gait`; its record is
:class:`~cargo_opt.report.orbit_summary.OrbitRecord` (status, residual, iterations, solver status,
the section state by name, mode sequence, event times, period, the robot's exact metrics and limits,
the multipliers as {real, imag, modulus, kind}, the verdict and margin,
in result.json with the checks and provenance), ``orbit.csv`` and ``orbit.npz`` (one period: t, mode,
state), the figures ``orbit`` (one period) and ``multipliers`` (complex
plane, unit circle) and ``report.md``. Its checks: the residual met its
bound, and the mode sequence is consistent with the hybrid system; the
stability verdict is information, not a check.

A failed solve (no guess from the robot's gait start, or the shooting
solver does not converge) still writes what it has, and the command line
exits with code 3.

The ``floquet`` and ``continuation`` kinds share these keys; this module
holds the kind's entry and keys only, what solves it is in
:mod:`cargo_opt.problems.orbit_solve`.
"""

from __future__ import annotations

from typing import Any

from cargo_opt.hybrid.shooting import SHOOTING_SETTINGS, ShootingOptions
from cargo_opt.problems.limits import MAX_NODES, MAX_SAMPLES_PER_SEGMENT
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Cursor, Key, Spec, settings_section
from cargo_opt.robots.registry import DEFAULT_ROBOT, plugin

#: The ``shooting:`` keys a problem file may set; nodes and samples capped by the input limits.
SHOOTING_KEYS = ("nodes_per_segment", "solver", "rtol", "atol", "tolerance", "max_residual", "max_iterations",
                 "samples_per_segment")
SHOOTING = settings_section(SHOOTING_SETTINGS, ShootingOptions, SHOOTING_KEYS,
                            highs={"nodes_per_segment": MAX_NODES, "samples_per_segment": MAX_SAMPLES_PER_SEGMENT})


class RobotStart(Spec):
    """``start``: the settings of the robot's gait start, checked by the robot's plugin (``start_spec``)."""

    section = True
    expected = "a mapping of the robot's gait-start settings (Cargo: protocol; the walker: gait)"

    def check(self, value: Any, at: Cursor) -> dict[str, Any]:
        model = at.document.data.get("model") if isinstance(at.document.data, dict) else None
        name = (model or {}).get("name", DEFAULT_ROBOT) if isinstance(model, dict) else DEFAULT_ROBOT
        return plugin(robot_file(str(name), at)).start_spec().check(value, at)

    def json_schema(self) -> dict[str, Any]:
        return {"type": ["object", "null"]}


def robot_file(name: str, at: Cursor) -> str:
    """A robot named by a relative ``.py`` path, as the path from the working directory (others unchanged)."""
    from pathlib import Path as _Path

    if name.endswith(".py") and not _Path(name).is_absolute():
        return str((_Path(at.document.file).resolve().parent / name).resolve())
    return name


#: The keys of one gait, shared by the ``orbit``, ``floquet`` and ``continuation`` kinds (and ``model``, common).
GAIT_KEYS = {
    "start": Key(RobotStart(), "the settings of the robot's gait start (Cargo: {protocol: {cycles, analysed, ...}}, "
                 "the run from standstill whose settled cycles give the mode sequence and the guess; the "
                 "simplest walker: {gait: long | short})", default=None),
    "shooting": Key(SHOOTING, "the multiple-shooting solver", default=None),
}


def check_gait(data: dict[str, Any], root: Cursor) -> None:
    """The robot's own check of its gait start at the problem's parameters (e.g. Cargo: the run's size)."""
    robot = plugin(data["model"]["name"])
    if hasattr(robot, "check_start"):
        robot.check_start(data["start"], data["model"]["parameters"], root.child("start"))


KIND = ProblemKind(
    name="orbit",
    summary="one gait as an exact periodic orbit by multiple shooting: residual, mode sequence, exact metrics, "
            "Floquet multipliers, the orbit over one period",
    keys=GAIT_KEYS,
    solve="cargo_opt.problems.orbit_solve:solve",
    record="cargo_opt.report.orbit_summary:OrbitRecord",
    page="cargo_opt.report.page.kinds.gait:orbit_page",
    check=check_gait,
)
