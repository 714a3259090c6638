"""The problem-file layer on its own: line-tracking YAML, specs, the kind registry."""

import pytest

from cargo_opt.problems import ProblemError, ProblemKind, Solved, load_problem, registry, register, solve
from cargo_opt.models.cargo.kinds.keys import PAYLOADS
from cargo_opt.problems.schema import Cursor, Key, Number, Record, describe
from cargo_opt.problems.yaml_reader import parse_document


def check(spec, text):
    """Check the value of key ``v`` in the YAML ``text`` against ``spec``."""
    document = parse_document(text, "t.yaml")
    return spec.check(document.data["v"], Cursor(document, ("v",)))


def test_lines_are_recorded_for_keys_and_list_items():
    document = parse_document("# c\na:\n  b: 1\n  c: [1,\n    2]\n", "t.yaml")
    assert document.data == {"a": {"b": 1, "c": [1, 2]}}
    assert document.line(("a",)) == 2
    assert document.line(("a", "b")) == 3
    assert document.line(("a", "c", 1)) == 5
    assert document.line(("a", "missing")) == 2  # falls back to the parent


@pytest.mark.parametrize("text, payloads", [
    ("v: {start: 0, stop: 200, step: 25}", [0, 25, 50, 75, 100, 125, 150, 175, 200]),
    ("v: {start: 0, stop: 0.3, step: 0.1}", [0, 0.1, 0.2, 0.3]),  # no float drift at the end
    ("v: {start: 10, stop: 35, step: 10}", [10, 20, 30]),  # stop off the grid
    ("v: [100, 0, 12.5]", [100, 0, 12.5]),  # a list is kept in its order
])
def test_payloads_from_a_range_or_a_list(text, payloads):
    assert check(PAYLOADS, text) == payloads


def test_a_range_that_would_explode_is_rejected():
    with pytest.raises(ProblemError, match=r"t.yaml:1: v.step: the range has 2000000001 entries"):
        check(PAYLOADS, "v: {start: 0, stop: 200, step: 1.0e-7}")


def test_numbers_reject_booleans_and_honour_integer_and_open_bounds():
    spec = Number(low=0, low_open=True, integer=True)
    assert check(spec, "v: 3") == 3
    for text in ("v: true", "v: 2.5", "v: 0", "v: .nan"):
        with pytest.raises(ProblemError, match=r"^t.yaml:1: v: expected an integer in \(0, inf\)"):
            check(spec, text)


def test_a_new_kind_plugs_in_through_the_registry(monkeypatch, tmp_path):
    """A later kind (here a toy) registers its keys and solver; loader, defaults, docs and solve follow."""
    monkeypatch.setattr(registry, "_KINDS", dict(registry._KINDS))

    def solve_toy(problem, directory):
        path = directory / "toy.txt"
        path.write_text(str(problem.data["cycles"] * problem.data["torque"]["amplitude"]))
        return Solved(summary="toy done", files=(path,))

    torque = Record({"amplitude": Key(Number(low=0, unit="N m"), "hip torque amplitude", default=20.0)})
    register(ProblemKind(name="toy", summary="a toy kind", solve=solve_toy,
                         keys={"cycles": Key(Number(low=1, integer=True), "torque cycles"),
                               "torque": Key(torque, "hip torque", default=None)}))
    problem_file = tmp_path / "toy.yaml"
    problem_file.write_text("kind: toy\ncycles: 50\n")
    problem = load_problem(problem_file)
    assert problem.data["torque"] == {"amplitude": 20.0}  # an absent section gets its keys' defaults
    assert problem.data["model"] == {"name": "cargo", "parameters": {}, "options": {}}  # the default robot
    directory, solved = solve(problem, tmp_path / "out")
    assert (directory / "toy.txt").read_text() == "1000.0" and solved.summary == "toy done"
    assert "  cycles (required): torque cycles; an integer in [1, inf)" in describe(problem.kind.schema())
    problem_file.write_text("kind: toy\ncycles: 50\ntorque:\n  amplitude: -1\n")
    with pytest.raises(ProblemError, match=r"toy.yaml:4: torque.amplitude: expected a number in \[0, inf\) N m"):
        load_problem(problem_file)
    with pytest.raises(ValueError, match="already registered"):
        register(ProblemKind(name="toy", summary="again", keys={}, solve=solve_toy))
    with pytest.raises(ValueError, match="redefines common keys"):
        register(ProblemKind(name="toy2", summary="clash", keys={"model": Key(Number(), "x")}, solve=solve_toy))
