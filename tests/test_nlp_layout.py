"""The named NLP layout: blocks found by kind and tag, multipliers and active sets by name, options by their table.

A toy NLP with a known solution stands in for the gait NLP, so that what the
layout reports can be checked against the KKT conditions worked by hand.
"""

import dataclasses

import casadi as ca
import numpy as np
import pytest

from cargo_opt.optimisation.nlp_layout import ConstraintKind, NlpLayout, VariableKind
from cargo_opt.optimisation.nlp_solve import solve_layout
from cargo_opt.optimisation.options import OPTION_TABLE, MinTcotOptions

IPOPT = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12}


def _two_gaits(bound: float):
    """min Σ_k (a_k − d)² + d² s.t. a_k ≥ bound, one shared d: two 'gaits' with a shared 'design'."""
    layout = NlpLayout()
    d = layout.add_variable(VariableKind.DESIGN, [0.0], entries=("d",))
    objective = d ** 2
    for gait in ("light", "heavy"):
        a = layout.add_variable(VariableKind.ACTUATION, [0.0], -10.0, 10.0, entries=("a",), gait=gait)
        layout.add_constraint(ConstraintKind.HOP_HEIGHT, a, bound, np.inf, gait=gait)
        layout.add_constraint(ConstraintKind.SHOOTING, a - a, 0.0, 0.0, gait=gait)
        objective += (a - d) ** 2
    return layout, objective


def test_blocks_are_found_by_kind_and_tag_and_their_multipliers_satisfy_the_kkt_conditions():
    bound = 1.0
    layout, objective = _two_gaits(bound)
    raw = solve_layout(layout, objective, layout.g(), IPOPT, {"x0": layout.w0})
    w, lam_g = raw["w"], raw["lam_g"]
    # by hand: a_k = bound (active), d = 2·bound/3, df/da_k = 2(a_k − d) = 2·bound/3 = −λ_k (lower bound: λ < 0)
    assert layout.of(w, VariableKind.DESIGN) == pytest.approx([2 * bound / 3])
    for gait in ("light", "heavy"):
        assert layout.of(w, VariableKind.ACTUATION, gait=gait) == pytest.approx([bound])
        assert layout.multiplier(lam_g, ConstraintKind.HOP_HEIGHT, gait=gait) == pytest.approx(-2 * bound / 3)
    # the optimal value's slope in the bound, −Σλ, against re-solving at a shifted bound
    step = 1e-4
    shifted, objective_shifted = _two_gaits(bound + step)
    again = solve_layout(shifted, objective_shifted, shifted.g(), IPOPT, {"x0": shifted.w0})
    slope = -layout.multiplier(lam_g, ConstraintKind.HOP_HEIGHT)
    assert (again["f"] - raw["f"]) / step == pytest.approx(slope, rel=1e-3)
    g = np.asarray(ca.Function("g", [layout.w], [layout.g()])(w)).ravel()
    active = layout.active(w, g, lam_g, raw["lam_x"])
    assert sorted((a["kind"], a["gait"]) for a in active) == [("HOP_HEIGHT", "heavy"), ("HOP_HEIGHT", "light")]
    assert len(layout.find(ConstraintKind.SHOOTING)) == 2 and layout.find(ConstraintKind.STABILITY) == []
    with pytest.raises(KeyError):
        layout.one(VariableKind.ACTUATION)  # two gaits: the tag is needed


def test_a_moved_bound_re_solves_the_same_rows_with_the_kept_ipopt_function():
    layout, objective = _two_gaits(1.0)
    g, solvers = layout.g(), {}
    solve_layout(layout, objective, g, IPOPT, {"x0": layout.w0}, solvers)
    layout.set_lower(ConstraintKind.HOP_HEIGHT, 1.5, gait="heavy")
    assert [b.lower[0] for b in layout.find(ConstraintKind.HOP_HEIGHT)] == [1.0, 1.5]
    moved = solve_layout(layout, objective, g, IPOPT, {"x0": layout.w0}, solvers)
    assert len(solvers) == 1  # the same options: IPOPT's Function built once
    # by hand: a_light = 1, a_heavy = 1.5, d = (1 + 1.5)/3
    assert layout.of(moved["w"], VariableKind.ACTUATION, gait="heavy") == pytest.approx([1.5])
    assert layout.of(moved["w"], VariableKind.DESIGN) == pytest.approx([2.5 / 3])


def test_every_setting_is_checked_against_its_table_row():
    for name, row in OPTION_TABLE.items():
        bad = "no such choice" if row.choices else (row.bounds.low - 1 if row.bounds.low is not None else None)
        if bad is None:
            continue
        with pytest.raises(ValueError, match=name):
            dataclasses.replace(MinTcotOptions(), **{name: bad})
    with pytest.raises(ValueError, match="integer"):
        MinTcotOptions(nodes_per_segment=2.5)
    assert MinTcotOptions(max_spectral_radius=None).max_spectral_radius is None
