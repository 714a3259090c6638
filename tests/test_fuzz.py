"""Fuzzing the problem-file layer: no input ends in a traceback or a hang.

Random YAML structures (nested mappings, lists and odd scalars, random keys, real and made-up
kinds), random values put into the real keys of the shipped problems, random YAML-ish text and
random bytes go through :func:`~cargo_opt.problems.load_problem` and through ``cargo-opt validate``.
Every outcome must be a valid problem or one :class:`ProblemError` (exit code 2) whose message is one
line naming the file; never another exception. Each example runs under a time limit (SIGALRM), so a
hang fails the test instead of stalling it. Where our validator accepts a file, the shipped JSON
Schema must accept it too (an editor must never flag a valid file).

The flags of ``simulate``, ``orbit`` and ``min-tcot`` are fuzzed the same way
(random selections of their options with good, odd, huge, tiny and junk
values, junk words among them), in-process with the computation replaced by
a stand-in: every example ends in exit 0 (``--help``), one message with exit
2, or the computation reached with input it can compute (finite, within the
documented limits). A few real short simulations of odd operating points
end in a result or a failed run (exit 0 or 3).
"""

import contextlib
import io
import json
import math
from types import SimpleNamespace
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
from cargo_opt.problems.yaml_reader import read_document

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


@pytest.mark.heavy  # 150 examples: about 5 s on 2 cores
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


@pytest.mark.heavy  # 150 examples: about 5 s on 2 cores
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


# --- the command line's flags -------------------------------------------------------------------------------

#: Texts for option values: good numbers, edges, huge and tiny ones, words, shell-ish junk.
VALUE_TEXTS = ["0", "1", "2", "2.62", "18", "100", "-1", "-0", "1e-300", "1e300", "1e12", "1000000000000",
               "5e-324", "nan", "inf", "-inf", "", " ", "1,5", "0x10", "1_000", "2.6Hz", "ten", "é", "--", "-",
               "9" * 400, "1e999", "newton", "ipopt", "euler"]
plausible = st.floats(0.01, 200).map(lambda x: f"{x:.3g}") | st.integers(1, 20).map(str)
odd_text = st.one_of(st.sampled_from(VALUE_TEXTS), st.floats().map(repr), st.integers().map(str),
                     st.text(alphabet=st.characters(blacklist_characters="\x00"), max_size=8))
values_text = st.one_of(plausible, plausible, odd_text)  # two in three plausible, so that many reach the end
#: Each command's options (a flag, or an option whose value is drawn), as the CLI defines them.
FLAGS = {
    "simulate": ["--payload", "--amplitude", "--frequency", "--cycles", "--analysed", "--parameters", "--json"],
    "orbit": ["--payload", "--amplitude", "--frequency", "--nodes", "--solver", "--cycles", "--parameters", "--json"],
    "min-tcot": ["--payload", "--min-hop-height", "--max-spectral-radius", "--parameters", "--json"],
}
SWITCHES = {"--json", "--help"}
#: A valid call of each command, which the random options then change.
REQUIRED = {"simulate": ["--payload", "100", "--amplitude", "18", "--frequency", "2.6"],
            "orbit": ["--payload", "100", "--amplitude", "30", "--frequency", "2.6"],
            "min-tcot": ["--payload", "100"]}
#: What each command computes with, replaced in these examples: reaching it means the input passed every check.
COMPUTES = {"simulate": "cargo_opt.models.cargo.paper.protocol.run",
            "orbit": "cargo_opt.problems.orbit_solve.find_gait",
            "min-tcot": "cargo_opt.optimisation.gait_finder.find_optimum"}
CLI_FUZZ = {"simulate": 400, "orbit": 300, "min-tcot": 300}


class Reached(BaseException):
    """The stand-in computation was called: the arguments it got are kept for the checks."""

    def __init__(self, args, kwargs):
        super().__init__("reached the computation")
        self.args_, self.kwargs = args, kwargs


def stand_in(*args, **kwargs):
    raise Reached(args, kwargs)


@st.composite
def command_lines(draw, command: str, parameter_files: dict[str, Path]):
    """``command`` with a random selection of its options (some values odd), junk words among them."""
    words = [command, *(draw(st.sampled_from([[], REQUIRED[command]])))]  # half of them start from a valid call
    flags = st.sampled_from(FLAGS[command] * 8 + ["--help", "--bogus"])  # --help and unknown ones now and then
    for flag in draw(st.lists(flags, max_size=4)):
        words.append(flag)
        if flag == "--parameters":
            words.append(str(parameter_files[draw(st.sampled_from(sorted(parameter_files)))]))
        elif flag not in SWITCHES and draw(st.integers(0, 9)):  # now and then the value is missing
            words.append(draw(values_text))
    if draw(st.integers(0, 9)) == 0:
        words.insert(draw(st.integers(1, len(words))), draw(values_text))
    return words


def run_cli(words: list[str]):
    """``main(words)`` under the time limit: (exit code or the Reached stand-in call, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with time_limit(), contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(words)
        except SystemExit as exit:  # argparse: --help, usage errors
            code = exit.code
        except Reached as call:
            code = call
    return code, out.getvalue(), err.getvalue()


def check_reached(command: str, call: Reached) -> None:
    """What reaches the computation is computable: finite values within the documented limits."""
    from cargo_opt.problems.limits import MAX_DURATION, MAX_NODES, MAX_SAMPLES

    numbers = [a for a in call.args_ if isinstance(a, float)]
    assert all(math.isfinite(n) and n >= 0 for n in numbers), call.args_
    protocol = call.kwargs.get("protocol") or next((a for a in call.args_ if hasattr(a, "samples_per_cycle")), None)
    if protocol is not None:
        assert protocol.cycles * protocol.samples_per_cycle <= MAX_SAMPLES
        if command == "simulate":  # run(model, payload, A, f, protocol); min-tcot's frequency is the optimiser's
            frequency = call.args_[3]
            assert frequency > 0 and protocol.cycles / frequency <= MAX_DURATION
    if command == "orbit":
        assert 1 <= call.kwargs["options"].nodes_per_segment <= MAX_NODES
        robot, protocol = call.args_[0], call.kwargs["start"]["protocol"]
        frequency = robot.parameters["frequency"]
        assert frequency > 0 and protocol["cycles"] / frequency <= MAX_DURATION
        assert protocol["cycles"] * protocol["samples_per_cycle"] <= MAX_SAMPLES


@pytest.fixture(scope="module")
def parameter_files(tmp_path_factory):
    """Parameter files for ``--parameters``: valid, invalid, not YAML, a folder, missing."""
    folder = tmp_path_factory.mktemp("parameters")
    files = {"valid": "spring_stiffness: 2000\n", "unknown": "spring_stifness: 2000\n",
             "negative": "payload_mass: -1\n", "not_yaml": "a: [\n", "list": "- 1\n", "empty": ""}
    paths = {name: folder / f"{name}.yaml" for name in files}
    for name, text in files.items():
        paths[name].write_text(text)
    return {**paths, "folder": folder, "missing": folder / "missing.yaml"}


@pytest.mark.parametrize("command", CLI_FUZZ)
def test_random_flags_end_in_exit_0_2_or_3_never_a_traceback(command, parameter_files):
    """Every example: exit 0 (--help), 2 with one message, or the computation reached with computable input."""
    from unittest import mock

    @settings(max_examples=CLI_FUZZ[command], deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(words=command_lines(command, parameter_files))
    def example(words):
        robot = lambda name, parameters, options: SimpleNamespace(name=name, parameters=parameters)  # noqa: E731
        with mock.patch("cargo_opt.models.cargo.cache.cargo_model", lambda *a, **k: None), \
                mock.patch("cargo_opt.models.cargo.kinds.min_tcot.kind_model", lambda problem: None), \
                mock.patch("cargo_opt.robots.registry.robot_model", robot), mock.patch(COMPUTES[command], stand_in):
            code, out, err = run_cli(words)
        assert "Traceback" not in err, (words, err)
        if isinstance(code, Reached):
            check_reached(command, code)
        elif code == 0:
            assert out.startswith(f"usage: cargo-opt {command}"), (words, out)
        else:
            assert code == 2, (words, code, err)
            last = err.strip().splitlines()[-1]
            assert last.startswith(("cargo-opt: error: ", f"cargo-opt {command}: error: ")), (words, err)

    example()


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(payload=st.floats(0, 300), amplitude=st.floats(0, 80) | st.sampled_from([0.0, 1e6]),
       frequency=st.floats(0.2, 20) | st.sampled_from([1e3, 1e6]), cycles=st.integers(1, 3))
def test_real_short_simulations_end_in_exit_0_or_3(payload, amplitude, frequency, cycles):
    """The computation itself, on short runs of odd operating points: a result (0) or a failed run (3)."""
    words = ["simulate", "--payload", repr(payload), "--amplitude", repr(amplitude), "--frequency", repr(frequency),
             "--cycles", str(cycles), "--json"]
    with time_limit(60.0):
        code, out, err = run_cli(words)
    assert code in (0, 3) and "Traceback" not in err, (words, err)
    failed = json.loads(out)["classification"] == "failed"
    assert failed == (code == 3), (words, out)


# --- issue 23: per kind, validate accepts only what solve can start ---------------------------------------------

#: The shipped file of each kind, the seed of its fuzz.
SEEDS = {"natural_frequency": "natural_frequency", "running_map": "fig5_7_running_map_100kg",
         "simulation": "fig4_phase_plot", "orbit": "orbit_100kg", "floquet": "floquet_100kg",
         "min_tcot": "min_tcot_100kg", "payload_sweep": "payload_sweep", "continuation": "continuation_payload_100kg",
         "design_study": "design_study", "co_design": "co_design", "robustness": "robustness_100kg"}
#: What each kind's solve computes with, replaced by the stand-in: reaching it means solve could start.
KIND_COMPUTES = {
    "natural_frequency": ["cargo_opt.models.cargo.kinds.natural_frequency_solve.payload_sweep"],
    "running_map": ["cargo_opt.models.cargo.kinds.running_map_solve.running_map"],
    "simulation": ["cargo_opt.models.cargo.paper.protocol.run"],
    "orbit": ["cargo_opt.problems.orbit_solve.find_gait"],
    "floquet": ["cargo_opt.problems.orbit_solve.find_gait"],
    "continuation": ["cargo_opt.problems.orbit_solve.find_gait"],
    "min_tcot": ["cargo_opt.models.cargo.kinds.min_tcot_solve.find_optimum"],
    "payload_sweep": ["cargo_opt.models.cargo.kinds.min_tcot_solve.payload_sweep"],
    "design_study": ["cargo_opt.models.cargo.kinds.design_study_solve.design_study"],
    "co_design": ["cargo_opt.models.cargo.kinds.co_design_solve.co_design"],
    "robustness": ["cargo_opt.models.cargo.kinds.robustness_solve.robustness_gait"],
}
#: Numbers at the edges: zero, negatives, tiny and huge values, the shipped ones' neighbours.
EDGE_NUMBERS = st.sampled_from([0, -1, 1, 2, 3, 0.5, 0.1, 1e-12, 1e-300, 1e12, 1e300, 25, 100, 150, 200, 1000,
                                10 ** 6, 0.25, 0.7, 2276]) | st.floats(-1e3, 1e4) | st.integers(-5, 10 ** 7)
#: Keys a file may add that the shipped ones leave out (a bound given alone, a centred grid, a time-stepping run).
EXTRA_ENTRIES = {
    "co_design": [("design", {"foot_radius": {"high": 0.5}}), ("design", {"spring_stiffness": {"low": 3000}}),
                  ("payloads", [100, 150])],
    "design_study": [("capacity", {"cap": 100}), ("grid", {"foot_radius": {"start": 0.3, "stop": 0.5, "step": 0.05}})],
    "running_map": [("grid", {"amplitudes": [18], "frequencies": {"centre": 1.0, "half_width": 0.5}}),
                    ("protocol", {"method": "time_stepping", "step": 1e-6})],
    "simulation": [("protocol", {"method": "time_stepping", "step": 1e-6}), ("animation", {"fps": 50})],
    "floquet": [("long_simulation", {"cycles": 1000})],
    "robustness": [("rough_ground", {"friction": [0.02], "chain": {"points": 5}})],
}


def numeric_paths(data, prefix=()):
    """The key paths of every number in ``data`` (quick section included)."""
    for path in paths(data, prefix):
        value = data
        for key in path:
            value = value[key]
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            yield path


@st.composite
def kind_variants(draw, kind: str):
    """The kind's shipped file with a few numbers set to edge values, perhaps an entry added or replaced."""
    data = SHIPPED[SEEDS[kind]]
    for _ in range(draw(st.integers(1, 3))):
        numbers = list(numeric_paths(data))
        if numbers:
            data = mutate(data, draw(st.sampled_from(numbers)), "replace", draw(EDGE_NUMBERS))
    extras = EXTRA_ENTRIES.get(kind, [])
    if extras and draw(st.booleans()):
        key, value = draw(st.sampled_from(extras))
        data = {**data, key: value}
    if draw(st.booleans()):
        numbers = list(numeric_paths(data))
        data = mutate(data, draw(st.sampled_from(numbers)), "replace", draw(values)) if numbers else data
    return data, draw(st.booleans())  # and whether to solve the quick form


@pytest.mark.parametrize("kind", [pytest.param(kind, marks=pytest.mark.heavy) if kind == "co_design" else kind
                                  for kind in sorted(SEEDS)])  # co_design: 7 s (its model parameters per example)
def test_validate_accepts_only_what_solve_can_start(kind, tmp_path):
    """Issue 23: co-design ``low > high`` and repeated payloads passed ``validate`` and then raised a ValueError
    in ``solve``. Per kind, every variant that loads must reach the kind's computation, with the computation
    replaced by a stand-in; a variant that does not load is one ProblemError."""
    from unittest import mock

    from cargo_opt.problems.loader import solve

    assert registry.kind_names() == tuple(KINDS) and set(SEEDS) == set(KINDS)
    counter = iter(range(10 ** 6))

    @settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
    @given(variant=kind_variants(kind))
    def example(variant):
        data, quick = variant
        path = tmp_path / f"{kind}.yaml"
        path.write_text(dump(data))
        with time_limit():
            try:
                problem = load_problem(path, quick=quick and "quick" in data)
            except ProblemError as err:
                assert "\n" not in str(err)
                return
            patches = [mock.patch(target, stand_in) for target in KIND_COMPUTES[kind]]
            patches.append(mock.patch("cargo_opt.robots.registry.robot_model", lambda *a, **k: mock.MagicMock()))
            with contextlib.ExitStack() as stack:
                for patch in patches:
                    stack.enter_context(patch)
                with pytest.raises(Reached):
                    solve(problem, tmp_path / f"out{next(counter)}")

    example()
