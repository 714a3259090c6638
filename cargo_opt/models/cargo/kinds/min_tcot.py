"""Problem kinds ``min_tcot`` (one payload) and ``payload_sweep``: minimum-TCOT gaits by optimisation.

``min_tcot`` keys (besides ``description``, ``model``, ``outputs``,
``quick``): ``payload`` [kg]; ``optimisation`` (``min_hop_height`` [m],
``max_spectral_radius``, ``frequency_half_width`` [Hz], ``nodes_per_segment``,
``hessian``, ``max_iterations``, ``protocol_filter``, and for a robust gait
``scenarios``, ``scenario_objective``, ``hop_margin``:
:mod:`~cargo_opt.models.cargo.kinds.scenario_keys`); ``actuation``
(``profile: sine`` or ``fourier`` with ``harmonics``); ``protocol`` (the
verifying run). Writes ``result.json`` (the optimum, IPOPT's measures, the
simulator's verdict, checks, provenance; with scenarios the robust gait
beside the nominal optimum), ``table.csv`` and ``report.md``.

``payload_sweep`` adds ``payloads`` (a list or a ``{start, stop, step}``
range, default 0-200 kg in 25 kg steps) instead of ``payload``, and writes
``sweep.jsonl`` (the resumable log, one line per finished payload),
``table.csv``, ``result.json`` (rows, the largest payload with a verified
stable gait), the Fig. 9-style figure ``min_tcot_payload.<format>`` and
``report.md``. An existing ``sweep.jsonl`` is never overwritten:
``cargo-opt solve --resume`` continues it.

This module holds the two kinds' entries, their keys and the model and
options a problem describes (:func:`kind_model`, :func:`options_of`, which
``cargo-opt min-tcot`` and ``co-design`` use too); the optimisation and its
files are :mod:`~cargo_opt.models.cargo.kinds.min_tcot_solve`.
"""

from __future__ import annotations

from cargo_opt.models.cargo.actuation import PROFILES
from cargo_opt.models.cargo.kinds.keys import (PAYLOAD_MASS, PAYLOADS, PROTOCOL, cargo_check, cargo_parameters,
                                             check_verifiable)
from cargo_opt.models.cargo.kinds.scenario_keys import SCENARIO_KEYS, check_scenarios
from cargo_opt.optimisation.options import OPTION_TABLE, MinTcotOptions
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Key, Number, Record, Text, settings_section

#: The ``optimisation:`` keys a problem file may set (each from its row of the options' table).
OPTIMISATION_KEYS = ("min_hop_height", "max_spectral_radius", "frequency_half_width", "nodes_per_segment", "hessian",
                     "max_iterations", "protocol_filter")


def optimisation_section(defaults: dict | None = None, without: tuple[str, ...] = ()) -> Record:
    """The ``optimisation:`` section of a kind that sets its own ``defaults`` {key: value}, leaving out ``without``
    (keys, meanings and bounds from ``OPTION_TABLE``, the other defaults from :class:`MinTcotOptions`)."""
    return settings_section(OPTION_TABLE, MinTcotOptions, tuple(n for n in OPTIMISATION_KEYS if n not in without),
                            defaults=defaults)


OPTIMISATION = optimisation_section()

ACTUATION = Record({
    "profile": Key(Text(tuple(PROFILES)), "the hip torque profile: sine (A, f) or fourier (f and coefficients)",
                   default="sine"),
    "harmonics": Key(Number(low=1, integer=True), "fourier: number of harmonics", default=3),
})


def actuation_of(data: dict) -> dict:
    """The torque profile of a validated ``actuation`` section (the model option of :func:`kind_model`)."""
    spec = data["actuation"]
    return {"profile": "sine"} if spec["profile"] == "sine" else {"profile": "fourier",
                                                                   "harmonics": spec["harmonics"]}


def options_of(data: dict) -> MinTcotOptions:
    """The NLP's options of a validated problem (its ``optimisation`` section but the robust gait's keys)."""
    return MinTcotOptions(**{name: value for name, value in data["optimisation"].items() if name not in SCENARIO_KEYS})


def kind_model(problem):
    """The Cargo model of a minimum-TCOT kind: the problem's parameters and its ``actuation`` section's profile."""
    from cargo_opt.models.cargo.cache import cargo_model

    return cargo_model(cargo_parameters(problem).as_dict(), actuation_of(problem.data))


COMMON = {
    "optimisation": Key(OPTIMISATION, "the NLP's settings", default=None),
    "actuation": Key(ACTUATION, "the hip torque profile whose parameters are optimised", default=None),
    "protocol": Key(PROTOCOL, "the paper's protocol of the verifying run (Section III-D)", default=None),
}

KIND = ProblemKind(
    name="min_tcot",
    summary="the minimum-TCOT gait at one payload as a nonlinear program (IPOPT), verified by simulation; with "
            "scenarios the robust gait",
    keys={"payload": Key(PAYLOAD_MASS, "payload mass m_pl [kg]"), **COMMON,
          "optimisation": Key(Record({**OPTIMISATION.keys, **SCENARIO_KEYS}), "the NLP's settings, and the robust "
                              "gait's scenarios", default=None)},
    solve="cargo_opt.models.cargo.kinds.min_tcot_solve:solve_one",
    record="cargo_opt.models.cargo.kinds.min_tcot_solve:MinTcotRecord",
    page="cargo_opt.models.cargo.kinds.pages.optimum:min_tcot_page",
    check=cargo_check(lambda data, root: (check_verifiable(data, root),
                                          check_scenarios(data["optimisation"], root.child("optimisation")))),
)

SWEEP_KIND = ProblemKind(
    name="payload_sweep",
    summary="minimum-TCOT gaits against payload (Fig. 9 by optimisation), warm-started and resumable",
    keys={"payloads": Key(PAYLOADS, "payload masses [kg] (default 0-200 in 25 kg steps)", default=None), **COMMON},
    solve="cargo_opt.models.cargo.kinds.min_tcot_solve:solve_sweep",
    record="cargo_opt.models.cargo.kinds.min_tcot_solve:PayloadSweepRecord",
    page="cargo_opt.models.cargo.kinds.pages.optimum:payload_sweep_page",
    check=cargo_check(check_verifiable),
    resumable=True,
)
