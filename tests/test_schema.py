"""The schema as a product: the shipped JSON Schema and docs/problems.md are the generated ones, the
JSON Schema accepts every shipped problem and rejects the typical mistakes our validator rejects, and
everything follows the registry (a new kind is covered without a hand-written list)."""

import json
from pathlib import Path

import jsonschema
import pytest

from cargo_opt.cli import main
from cargo_opt.problems import ProblemError, ProblemKind, Solved, load_problem, register, registry
from cargo_opt.models.cargo.kinds.keys import PARAMETER_NAMES
from cargo_opt.problems.common import COMMON_KEYS
from cargo_opt.problems.docs import DOCS_FILE, reference_markdown
from cargo_opt.models.cargo.kinds.min_tcot import options_of
from cargo_opt.problems.json_schema import SHIPPED_SCHEMA, kind_schema, problem_schema, schema_text
from cargo_opt.problems.schema import Key, Number, Record, Spec, records_in
from cargo_opt.problems.yaml_reader import read_document

REPO = Path(__file__).resolve().parents[1]
SHIPPED_PROBLEMS = sorted((REPO / "problems").glob("*.yaml"))


def validator(schema=None):
    schema = problem_schema() if schema is None else schema
    jsonschema.Draft7Validator.check_schema(schema)
    return jsonschema.Draft7Validator(schema)


def schema_errors(data, schema=None):
    return [f"{list(e.absolute_path)}: {e.message}" for e in validator(schema).iter_errors(data)]


def key_paths(record: Record, prefix=""):
    """Every key path of a record, nested records included (``protocol.cycles``)."""
    for name, key in record.keys.items():
        yield prefix + name
        for nested in records_in(key.spec):
            yield from key_paths(nested, prefix + name + ".")


# --- the generated files are up to date -----------------------------------------------------------

def test_the_shipped_json_schema_is_the_generated_one():
    assert SHIPPED_SCHEMA.read_text(encoding="utf-8") == schema_text(problem_schema()), (
        f"{SHIPPED_SCHEMA} is out of date with the registered kinds; regenerate it with\n"
        f"  python -m cargo_opt schema --out {SHIPPED_SCHEMA.relative_to(REPO)}")


def test_docs_problems_md_is_the_generated_reference():
    assert (REPO / DOCS_FILE).read_text(encoding="utf-8") == reference_markdown(), (
        f"{DOCS_FILE} is out of date with the registered kinds; regenerate it with\n"
        f"  python -m cargo_opt schema --markdown --out {DOCS_FILE}")


def test_the_package_ships_the_schema_file():
    pyproject = (REPO / "pyproject.toml").read_text()
    assert f'"cargo_opt.problems" = ["{SHIPPED_SCHEMA.name}"]' in pyproject
    assert SHIPPED_SCHEMA.parent == REPO / "cargo_opt" / "problems"


# --- the JSON Schema against the files ------------------------------------------------------------

@pytest.mark.parametrize("path", SHIPPED_PROBLEMS, ids=lambda p: p.stem)
def test_every_shipped_problem_validates_against_the_json_schema(path):
    data = read_document(path).data
    assert schema_errors(data) == []
    assert schema_errors(data, kind_schema(data["kind"])) == []
    load_problem(path)


EDITOR_LINE = f"# yaml-language-server: $schema=../cargo_opt/problems/{SHIPPED_SCHEMA.name}\n"


@pytest.mark.parametrize("path", SHIPPED_PROBLEMS, ids=lambda p: p.stem)
def test_every_shipped_problem_points_editors_at_the_schema(path):
    assert path.read_text().startswith(EDITOR_LINE), f"add this first line to problems/{path.name}: {EDITOR_LINE}"


#: Invalid problems (text, what our message says): our validator and the JSON Schema both reject each.
INVALID = {
    "unknown_kind": ("kind: running_mapp\npayload: 100\n", "expected one of"),
    "missing_kind": ("payloads: [0]\n", "required key missing"),
    "unknown_key": ("kind: natural_frequency\npayloads: [0]\npayload_step: 25\n", "unknown key"),
    "missing_required": ("kind: simulation\npayload: 100\namplitude: 18\n", "required key missing"),
    "wrong_type": ("kind: simulation\npayload: heavy\namplitude: 18\nfrequency: 2.6\n", "expected a number"),
    "out_of_range": ("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 0\n", "(0, inf) Hz"),
    "not_an_integer": ("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.6\nprotocol: {cycles: 7.5}\n",
                       "expected an integer"),
    "unknown_parameter": ("kind: natural_frequency\npayloads: [0]\nmodel: {parameters: {stiffness: 1}}\n",
                          "unknown parameter"),
    "parameter_out_of_range": ("kind: natural_frequency\npayloads: [0]\nmodel: {parameters: {gear_efficiency: 2}}\n",
                               "(0, 1]"),
    "point_of_three": ("kind: natural_frequency\npayloads: [0]\nmodel: {parameters: {payload_point: [0, 0, 1]}}\n",
                       "list of 2 numbers"),
    "bad_choice": ("kind: running_map\npayload: 100\nexecution: {executor: slurm}\n", "one of: local, dask"),
    "empty_list": ("kind: natural_frequency\npayloads: []\n", "at least 1 entry"),
    "blank_text": ("kind: natural_frequency\npayloads: [0]\ndescription: '  '\n", "expected a text"),
    "grid_name": ("kind: running_map\npayload: 100\ngrid: fine\n", "paper"),
    "quick_unknown_key": ("kind: natural_frequency\npayloads: [0]\nquick: {cycles: 8}\n", "unknown key"),
    "quick_changes_kind": ("kind: natural_frequency\npayloads: [0]\nquick: {kind: simulation}\n",
                           "cannot change this key"),
    "boolean_number": ("kind: natural_frequency\npayloads: [true]\n", "expected a number"),
}


@pytest.mark.parametrize("name", INVALID)
def test_a_mistake_is_rejected_by_our_validator_and_by_the_json_schema(name, tmp_path):
    text, message = INVALID[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    with pytest.raises(ProblemError, match=r"^" + str(path).replace("\\", "\\\\") + ":") as error:
        load_problem(path)
    assert message in str(error.value)
    assert schema_errors(read_document(path).data), f"the JSON Schema accepts {name}"


def test_cross_key_rules_are_only_ours_and_documented(tmp_path):
    """The schema may accept what only a rule across keys rejects; the docs say so."""
    path = tmp_path / "backwards.yaml"
    path.write_text("kind: natural_frequency\npayloads: {start: 100, stop: 0, step: 25}\n")
    with pytest.raises(ProblemError, match="stop ≥ start"):
        load_problem(path)
    assert schema_errors(read_document(path).data) == []
    assert "only `cargo-opt validate` checks" in reference_markdown()


def test_the_schema_carries_units_ranges_defaults_and_descriptions():
    schema = problem_schema()
    cargo, walker = (rule["then"]["properties"]["parameters"] for rule in schema["definitions"]["model"]["allOf"])
    model = cargo["properties"]
    assert set(model) == set(PARAMETER_NAMES) | {"amplitude", "frequency"} and "sin_1" not in model
    assert list(cargo["patternProperties"]) == [r"^(sin|cos)_([1-9]|10)$"]
    assert walker["properties"]["slope"]["type"] == "number" and "rad" in walker["properties"]["slope"]["description"]
    stiffness = model["spring_stiffness"]
    assert stiffness["type"] == "number" and stiffness["exclusiveMinimum"] == 0.0 and stiffness["default"] == 2276.0
    assert "N m/rad" in stiffness["description"] and "Table I" in stiffness["description"]
    assert model["gear_efficiency"]["maximum"] == 1.0 and model["payload_point"]["maxItems"] == 2
    simulation = kind_schema("simulation")
    assert simulation["properties"]["kind"] == {"const": "simulation", "description": simulation["properties"]["kind"]
                                                ["description"]}
    assert simulation["required"] == ["kind", "payload", "amplitude", "frequency"]
    cycles = simulation["properties"]["protocol"]["properties"]["cycles"]
    assert cycles["type"] == "integer" and cycles["minimum"] == 1 and cycles["default"] == 50
    assert "torque cycles" in cycles["description"]
    assert simulation["properties"]["frequency"]["description"].endswith("a number in (0, inf) Hz")
    assert simulation["additionalProperties"] is False
    assert set(simulation["properties"]["quick"]["propertyNames"]["enum"]) == set(simulation["properties"]) - {
        "kind", "quick"}


def test_every_key_of_every_registered_kind_is_in_the_schema_and_the_docs():
    docs = reference_markdown()
    schema = problem_schema()
    clauses = {clause["if"]["properties"]["kind"]["const"]: clause["then"] for clause in schema["allOf"]}
    assert list(clauses) == list(registry.kind_names()) == schema["properties"]["kind"]["enum"]
    for kind in registry.kinds():
        assert f"### `{kind.name}`" in docs and kind.summary in docs
        for path in key_paths(Record(dict(kind.keys))):
            assert f"| `{path}` |" in docs, (kind.name, path)
        assert set(clauses[kind.name]["properties"]) == {"kind", *COMMON_KEYS, *kind.keys}
    for path in key_paths(Record(COMMON_KEYS)):
        assert f"| `{path}` |" in docs
    for name in PARAMETER_NAMES:
        assert f"| `{name}` |" in docs


def test_a_new_kind_with_a_custom_spec_is_covered_without_a_list_of_kinds(monkeypatch, tmp_path):
    monkeypatch.setattr(registry, "_KINDS", dict(registry._KINDS))

    class Odd(Spec):
        """A spec without its own JSON Schema: the schema must accept anything there, never reject."""

        expected = "an odd number"

        def check(self, value, at):
            if not isinstance(value, int) or value % 2 == 0:
                raise at.error(f"expected {self.expected}")
            return value

    register(ProblemKind(name="toy", summary="a toy kind", solve=lambda problem, folder: Solved("", ()),
                         keys={"odd": Key(Odd(), "an odd count"),
                               "section": Key(Record({"x": Key(Number(high=1.0), "x", default=0.5)}), "a section",
                                              default=None)}))
    toy = kind_schema("toy")
    assert toy["properties"]["odd"] == {"description": "an odd count; an odd number"}
    assert toy["properties"]["section"]["properties"]["x"] == {"type": "number", "maximum": 1.0, "default": 0.5,
                                                              "description": "x; a number in (-inf, 1]"}
    assert schema_errors({"kind": "toy", "odd": 3}) == []
    assert schema_errors({"kind": "toy", "odd": 3, "section": {"x": 2}}) != []
    assert "### `toy`" in reference_markdown() and "| `section.x` | default `0.5` |" in reference_markdown()
    assert reference_markdown("toy").startswith("### `toy`")


# --- the schema command ---------------------------------------------------------------------------

def test_the_schema_command_prints_writes_and_selects_a_kind(capsys, tmp_path):
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == problem_schema()
    assert main(["schema", "--kind", "running_map", "--out", str(tmp_path / "map.json")]) == 0
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'map.json'}"
    assert json.loads((tmp_path / "map.json").read_text()) == kind_schema("running_map")
    assert main(["schema", "--markdown", "--kind", "simulation"]) == 0
    assert capsys.readouterr().out.startswith("### `simulation`")
    assert main(["schema", "--out", str(tmp_path / "missing" / "s.json")]) == 2
    assert "--out" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit:
        main(["schema", "--kind", "nope"])
    assert exit.value.code == 2


def test_a_setting_that_may_be_off_accepts_null_and_the_kinds_defaults_hold(tmp_path):
    """``max_spectral_radius: null`` switches the margin off even where the kind's default is on (co-design 0.95)."""
    for kind, extra in (("design_study", ""), ("co_design", ""), ("min_tcot", "payload: 100\n")):
        off, default = tmp_path / f"{kind}_off.yaml", tmp_path / f"{kind}.yaml"
        off.write_text(f"kind: {kind}\n{extra}optimisation: {{max_spectral_radius: null}}\n")
        default.write_text(f"kind: {kind}\n{extra}")
        assert options_of(load_problem(off).data).max_spectral_radius is None
        expected = {"design_study": None, "co_design": 0.95, "min_tcot": None}[kind]
        assert options_of(load_problem(default).data).max_spectral_radius == expected
        assert options_of(load_problem(default).data).protocol_filter == (
            "report" if kind == "design_study" else "refine")
