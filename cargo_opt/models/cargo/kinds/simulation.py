"""Problem kind ``simulation``: one run of the paper's protocol at one (payload, A, f) (e.g. Fig. 4).

Keys (besides ``description``, ``model``, ``outputs``, ``quick``):
``payload`` [kg], ``amplitude`` [N m], ``frequency`` [Hz] of the hip torque
T = A·sin(2π f t), and the ``protocol`` section (cycles, analysed cycles,
clearance, tolerances), and ``animation`` (how many of the last cycles to
animate, 0 for none). Its record is
:class:`~cargo_opt.models.cargo.kinds.simulation_solve.SimulationRecord`
(classification, reason, summary metrics with units). Writes
``result.json``, ``steps.csv`` (per-step metrics of the analysed steps),
``cycles.csv`` (per-cycle metrics of every cycle), the run figures
(``phase_plot``, ``com_path``, ``time_series``, Figs. 4 and 12) and
``run.gif``, an animation of the robot.

This module holds the kind's entry, its keys and the run a problem
describes (:func:`protocol_run`, which ``cargo-opt simulate`` computes too);
the files and figures are written by
:mod:`~cargo_opt.models.cargo.kinds.simulation_solve`.
"""

from __future__ import annotations

from cargo_opt.models.cargo.kinds.keys import (AMPLITUDE, FREQUENCY, PAYLOAD_MASS, PROTOCOL, cargo_check,
                                               cargo_parameters)
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.problems.limits import MAX_FPS
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Key, Number, Record

ANIMATION = Record({
    "cycles": Key(Number(low=0.0), "torque cycles to animate, counted back from the end (0: no animation)",
                  default=2.0),
    "fps": Key(Number(low=1.0, high=MAX_FPS, unit="1/s"), "frames per second of the GIF", default=25.0),
    "slowdown": Key(Number(low=0.1), "playback slower than real time by this factor", default=2.0),
})


def protocol_run(problem, **options):
    """The run a ``simulation`` problem describes: Cargo with the problem's parameters, its protocol, and the run
    at its payload [kg] and hip torque (A [N m], f [Hz]); returns (model, protocol, the
    :class:`~cargo_opt.models.cargo.paper.protocol.RunResult`). ``options`` are further arguments of
    :func:`~cargo_opt.models.cargo.paper.protocol.run` (``keep_simulation``, ``disturbances``, the ground's
    parameters)."""
    from cargo_opt.models.cargo.cache import cargo_model
    from cargo_opt.models.cargo.paper.protocol import run

    data = problem.data
    model, protocol = cargo_model(cargo_parameters(problem).as_dict()), Protocol(**data["protocol"])
    return model, protocol, run(model, data["payload"], data["amplitude"], data["frequency"], protocol, **options)


KIND = ProblemKind(
    name="simulation",
    summary="one run of the paper's protocol: classification, summary, per-step and per-cycle metrics, "
            "run figures (Figs. 4, 12) and an animation",
    keys={
        "payload": Key(PAYLOAD_MASS, "payload mass m_pl [kg]"),
        "amplitude": Key(AMPLITUDE, "hip torque amplitude A_hip"),
        "frequency": Key(FREQUENCY, "hip torque frequency f_hip"),
        "protocol": Key(PROTOCOL, "the paper's running protocol (Section III-D)", default=None),
        "animation": Key(ANIMATION, "the GIF of the robot (run.gif)", default=None),
    },
    solve="cargo_opt.models.cargo.kinds.simulation_solve:solve",
    record="cargo_opt.models.cargo.kinds.simulation_solve:SimulationRecord",
    page="cargo_opt.models.cargo.kinds.pages.runs:simulation_page",
    check=cargo_check(),
)
