"""The robust gait's keys of a Cargo kind's ``optimisation:`` section: scenarios, their objective, a hop margin.

``scenarios`` maps Cargo parameters of the model's parameter vector (the
payload and the design parameters; the hip torque is the gait's own) to
lists of values [the parameter's unit]; their product is the
set of conditions one torque must serve
(:mod:`~cargo_opt.optimisation.scenarios`). ``scenario_objective``
(``nominal`` or ``worst`` TCOT) and ``hop_margin`` [m] shape that gait and
are refused without scenarios.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from cargo_opt.models.cargo.kinds.keys import parameter_number
from cargo_opt.models.cargo.model import DESIGN_PARAMETERS
from cargo_opt.optimisation.options import ScenarioObjective
from cargo_opt.problems.schema import Cursor, Key, ListOf, Null, Number, OneOf, Record, Text

if TYPE_CHECKING:
    from cargo_opt.optimisation.scenarios import ScenarioOptions

#: The parameters a scenario may vary: those of the model's parameter vector with a Table I entry, but the torque.
SCENARIO_PARAMETERS = DESIGN_PARAMETERS

SCENARIO_KEYS = {
    "scenarios": Key(Record({name: Key(OneOf((Null(), ListOf(parameter_number(name)))),
                                       f"values of {name.replace('_', ' ')} (null: not varied)", default=None)
                             for name in SCENARIO_PARAMETERS}),
                     "a robust gait: one torque whose periodic orbit meets every constraint at each condition of the "
                     "product of these lists (the nominal conditions are always one)", default=None),
    "scenario_objective": Key(Text(tuple(o.value for o in ScenarioObjective)),
                              "with scenarios: minimise the nominal or the worst TCOT (default nominal)", default=None),
    "hop_margin": Key(Number(low=0.0, unit="m"), "with scenarios: added to the NLP's hop bound at every scenario "
                                                 "(default 0)", default=None),
}


def scenario_values(optimisation: dict[str, Any]) -> dict[str, list[float]]:
    """The scenario lists given in a validated ``optimisation`` section (empty: no robust gait)."""
    return {name: values for name, values in (optimisation.get("scenarios") or {}).items() if values is not None}


def check_scenarios(optimisation: dict[str, Any], at: Cursor, refused: tuple[str, ...] = ()) -> None:
    """No parameter of ``refused`` (a kind's own axis), and the shaping keys only with scenarios."""
    given = scenario_values(optimisation)
    for name in given:
        if name in refused:
            raise at.child("scenarios").child(name).error(f"{name}: this kind sets it itself (its own axis); "
                                                          "scenarios vary the other conditions")
    if not given:
        for key in ("scenario_objective", "hop_margin"):
            if optimisation.get(key) is not None:
                raise at.child(key).error("shapes a robust gait: give scenarios too")


def scenario_options(optimisation: dict[str, Any]) -> ScenarioOptions | None:
    """The :class:`ScenarioOptions` of a validated ``optimisation`` section (None without scenarios), imported here:
    the keys need no optimiser, a solve does."""
    from cargo_opt.optimisation.scenarios import ScenarioOptions

    given = scenario_values(optimisation)
    if not given:
        return None
    return ScenarioOptions(tuple((name, tuple(values)) for name, values in given.items()),
                           optimisation["scenario_objective"] or ScenarioObjective.NOMINAL.value,
                           optimisation["hop_margin"] or 0.0)
