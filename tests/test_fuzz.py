"""Fuzzing the problem-file layer: no input ends in a traceback or a hang.

Random YAML structures (nested mappings, lists and odd scalars, random keys, real and made-up
kinds), random values put into the real keys of the shipped problems, random YAML-ish text and
random bytes go through :func:`~cargo_opt.problems.load_problem` and through ``cargo-opt validate``.
Every outcome must be a valid problem or one :class:`ProblemError` (exit code 2) whose message is one
line naming the file; never another exception. Each example runs under a time limit (SIGALRM), so a
hang fails the test instead of stalling it. Where our validator accepts a file, the shipped JSON
Schema must accept it too (an editor must never flag a valid file).
"""

import contextlib
import io
import math
import signal
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cargo_opt.cli import main
from cargo_opt.problems import ProblemError, load_problem, registry
from cargo_opt.problems.json_schema import problem_schema
from cargo_opt.problems.schema import records_in
from cargo_opt.problems.source import read_document

REPO = Path(__file__).resolve().parents[1]
SHIPPED = {path.stem: read_document(path).data for path in sorted((REPO / "problems").glob("*.yaml"))}

#: Seconds one example may take before it counts as a hang.
TIME_LIMIT = 5.0
FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])

pytestmark = pytest.mark.skipif(not hasattr(signal, "SIGALRM"), reason="the hang guard needs SIGALRM")


class Hang(BaseException):
    """An example ran past :data:`TIME_LIMIT` (a BaseException, so no ``except Exception`` swallows it)."""


@contextlib.contextmanager
def time_limit(seconds: float = TIME_LIMIT):
    def expire(signum, frame):
        raise Hang(f"no outcome after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def real_keys():
    """Every key name a problem file may use (from the registered kinds, nested sections included)."""
    names = set()

    def walk(spec):
        for record in records_in(spec):
            names.update(record.keys)
            for key in record.keys.values():
                walk(key.spec)

    for kind in registry.kinds():
        walk(kind.schema())
    return sorted(names)


KEYS = real_keys()
KINDS = list(registry.kind_names())

odd_floats = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -0.0, 5e-324, 1e-300])
scalars = st.one_of(
    st.none(), st.booleans(),
    st.integers(), st.integers(min_value=10 ** 300, max_value=10 ** 400), st.integers(-3, 300),
    st.floats(allow_nan=True, allow_infinity=True), odd_floats,
    st.text(max_size=12), st.sampled_from(KINDS + ["", " ", "paper", "eq17", "local", "dask", "png", "1e3", "~",
                                                   "yes", "null", ".nan", "\n", "a\nb", "é", "\u2028"]),
)
keys = st.one_of(st.sampled_from(KEYS + ["kind", "quick"]), st.text(max_size=8))
values = st.recursive(scalars, lambda children: st.one_of(st.lists(children, max_size=4),
                                                          st.dictionaries(keys, children, max_size=4)),
                      max_leaves=20)
documents = st.one_of(
    values,
    st.dictionaries(keys, values, max_size=6),
    st.builds(lambda kind, rest: {"kind": kind, **rest}, st.sampled_from(KINDS) | st.text(max_size=6),
              st.dictionaries(keys, values, max_size=6)),
)


def mutate(data, path, action, value):
    """A copy of ``data`` with the entry at ``path`` replaced by ``value``, deleted, or given a sibling."""
    if not path:
        return value
    data = dict(data) if isinstance(data, dict) else list(data)
    head, rest = path[0], path[1:]
    if rest:
        data[head] = mutate(data[head], rest, action, value)
    elif action == "replace":
        data[head] = value
    elif action == "delete":
        del data[head]
    elif isinstance(data, dict):
        data[f"{head}_extra"] = value
    else:
        data.append(value)
    return data


def paths(data, prefix=()):
    """Every key path into ``data`` (mapping keys and list indices)."""
    items = data.items() if isinstance(data, dict) else enumerate(data) if isinstance(data, list) else ()
    for key, value in items:
        yield prefix + (key,)
        yield from paths(value, prefix + (key,))


@st.composite
def mutated_problems(draw):
    """A shipped problem with one entry replaced by a random value, deleted, or given a random sibling."""
    data = SHIPPED[draw(st.sampled_from(sorted(SHIPPED)))]
    path = draw(st.sampled_from(list(paths(data))))
    return mutate(data, path, draw(st.sampled_from(["replace", "replace", "delete", "add"])), draw(values))


#: Pieces of YAML text: single characters and tokens, joined at random.
TOKENS = list("kind:aqp 0123456789.-+e_[]{},#&*!|>'\"%@`?\n\t\\") + KINDS + [
    "\n  ", ": ", "- ", "&a ", "*a", "!!float ", "!!int ", "!!binary ", "!!python/object ", "---\n", "...\n",
    "\x00", "\x85", "\ufeff", "\ud800"]
yaml_text = st.lists(st.sampled_from(TOKENS), max_size=40).map("".join)

SCHEMA = jsonschema.Draft7Validator(problem_schema())


def outcome(path: Path):
    """Load ``path`` under the time limit: the problem, or the ProblemError (anything else propagates)."""
    with time_limit():
        try:
            return load_problem(path)
        except ProblemError as err:
            return err


def assert_valid_or_one_message(path: Path, data=None):
    result = outcome(path)
    if isinstance(result, ProblemError):
        message = str(result)
        assert message.startswith(f"{path}:") or message.startswith(f"{path}: "), message
        assert "\n" not in message and "\r" not in message and "Traceback" not in message, message
    elif data is not None:  # accepted by us: the JSON Schema must accept it too
        errors = [e.message for e in SCHEMA.iter_errors(read_document(path).data)]
        assert errors == [], (yaml.safe_dump(data), errors)
    return result


def dump(data) -> str:
    return yaml.safe_dump(data, allow_unicode=True, sort_keys=False)


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")


@FUZZ
@given(data=documents)
def test_random_structures_are_valid_or_one_problem_error(data, folder):
    path = folder / "random.yaml"
    path.write_text(dump(data), encoding="utf-8")
    assert_valid_or_one_message(path, data)


@FUZZ
@given(data=mutated_problems())
def test_random_values_in_the_real_keys_of_shipped_problems(data, folder):
    path = folder / "mutated.yaml"
    path.write_text(dump(data), encoding="utf-8")
    assert_valid_or_one_message(path, data)


@FUZZ
@given(text=yaml_text)
def test_malformed_yaml_text_is_one_problem_error(text, folder):
    path = folder / "text.yaml"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    assert_valid_or_one_message(path)


@FUZZ
@given(raw=st.binary(max_size=60) | st.builds(lambda b: b"kind: natural_frequency\npayloads: [" + b + b"]\n",
                                               st.binary(max_size=8)))
def test_random_bytes_are_one_problem_error(raw, folder):
    path = folder / "bytes.yaml"
    path.write_bytes(raw)
    assert_valid_or_one_message(path)


@FUZZ
@given(data=documents | mutated_problems())
def test_the_validate_command_exits_0_or_2_with_one_line(data, folder):
    path = folder / "cli.yaml"
    path.write_text(dump(data), encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    with time_limit(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", str(path)])
    if code == 0:
        assert out.getvalue().startswith(f"{path}: ok (kind ") and err.getvalue() == ""
    else:
        assert code == 2
        lines = err.getvalue().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"cargo-opt: error: {path}:"), err.getvalue()


#: Inputs that once ended in a traceback or a hang, with what the message now says.
ODD = {
    "empty": (b"", "empty file"),
    "only_a_marker": (b"---\n", "empty file"),
    "not_utf8": (b"kind: natural_frequency\npayloads: [\xff\xfe]\n", "cannot read the file"),
    "nul": (b"kind: natural_frequency\x00\n", "unacceptable character #x0000"),
    "nan": (b"kind: natural_frequency\npayloads: [.nan]\n", "got nan"),
    "overflowing_float": (b"kind: natural_frequency\npayloads: [1.0e+999]\n", "got inf"),
    "huge_int": (b"kind: natural_frequency\npayloads: [1" + b"0" * 400 + b"]\n", "expected a number"),
    "huge_int_parameter": (b"kind: natural_frequency\npayloads: [0]\nmodel: {parameters: {spring_stiffness: 1"
                           + b"0" * 400 + b"}}\n", "beyond the floating-point range"),
    "int_too_long_to_read": (b"kind: natural_frequency\npayloads: [" + b"9" * 5000 + b"]\n", "cannot read"),
    "bad_float_tag": (b"kind: natural_frequency\npayloads: [!!float abc]\n", "cannot read 'abc' as float"),
    "bad_timestamp_tag": (b"kind: natural_frequency\npayloads: [!!timestamp x]\n", "as timestamp"),
    "empty_float_tag": (b"kind: natural_frequency\npayloads: [!!float ]\n", "cannot read '' as float"),
    "bad_bool_tag": (b"kind: natural_frequency\npayloads: [!!bool maybe]\n", "cannot read 'maybe' as bool"),
    "python_tag": (b"kind: !!python/object:os.system x\n", "YAML syntax error"),
    "self_alias": (b"kind: natural_frequency\npayloads: &a [*a]\n", "contains it"),
    "alias_bomb": (b"a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + b"".join(
        b"%c: &%c [%s]\n" % (c, c, b", ".join([b"*%c" % (c - 1)] * 10)) for c in range(ord("b"), ord("h"))),
        "expands to more than"),
    "deep_nesting": (b"kind: natural_frequency\npayloads: " + b"[" * 3000 + b"]" * 3000 + b"\n", "nested too deeply"),
    "tiny_step": (b"kind: natural_frequency\npayloads: {start: 0, stop: 100, step: 1.0e-320}\n", "at most 10000"),
    "tiny_centred_step": (b"kind: running_map\npayload: 100\ngrid: {amplitudes: [1], frequencies: {centre: eq17, "
                          b"step: 1.0e-300}}\n", "at most 10000"),
    "key_with_a_line_break": (b'kind: natural_frequency\npayloads: [0]\n"a\\nb": 1\n', "['a\\nb']: unknown key"),
    "mapping_as_key": (b"kind: natural_frequency\n? {a: 1}\n: 2\n", "keys must be names, got a mapping"),
    "set": (b"kind: natural_frequency\npayloads: !!set {1, 2}\n", "payloads"),
}


@pytest.mark.parametrize("name", ODD)
def test_odd_inputs_end_in_one_message(name, tmp_path):
    raw, expected = ODD[name]
    path = tmp_path / f"{name}.yaml"
    path.write_bytes(raw)
    result = assert_valid_or_one_message(path)
    assert isinstance(result, ProblemError), name
    assert expected in str(result), str(result)


def test_the_hang_guard_fires():
    with pytest.raises(Hang), time_limit(0.05):
        while True:
            sys.stdout.flush()
