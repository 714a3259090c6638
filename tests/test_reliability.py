"""Hostile input that once passed validation and then crashed, or was accepted where it must not be (issue 15).

Each case is one defect found by probing: what it did then is in its
docstring; now every one ends in one line on stderr with exit code 2 before
anything is computed, or in exit code 3 for a computation that failed.
Ctrl-C and the output-folder lock have their own modules
(``test_interrupts.py``, ``test_locks.py``).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from cargo_opt.cli import main
from cargo_opt.exit_codes import ExitCode

REPO = Path(__file__).resolve().parents[1]
OPERATING_POINT = ["--payload", "100", "--amplitude", "18", "--frequency", "2.62"]
MAP = """kind: running_map
payload: 100
grid: {amplitudes: [16, 18], frequencies: [2.6]}
protocol: {cycles: 4, analysed: 2}
execution: {workers: 1}
outputs: {formats: [png]}
"""


def run(capsys, *argv):
    """main(argv) in-process, argparse's own exits included: (exit code, stdout, stderr)."""
    try:
        code = main([str(a) for a in argv])
    except SystemExit as exit:
        code = exit.code
    out, err = capsys.readouterr()
    return code, out, err


def cli(*argv, prefix=(), **kwargs):
    """``python -m cargo_opt argv`` in a subprocess (after ``prefix``, e.g. setpriv), this checkout importable."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([*prefix, sys.executable, "-m", "cargo_opt", *map(str, argv)], env=env, text=True,
                          capture_output=True, timeout=300, stdin=subprocess.DEVNULL, **kwargs)


# --- 2. huge and tiny values ------------------------------------------------------------------------------

@pytest.mark.parametrize("command", ["simulate", "orbit"])
@pytest.mark.parametrize("options, message", [
    (["--frequency", "2.62", "--cycles", "1000000000000"],
     "--cycles: 1000000000000 cycles of 200 samples: at most 1000000 output samples are accepted"),
    (["--frequency", "1e-300"], "the run would last 5e+301 s of simulated time; at most 3600 s are accepted"),
])
def test_a_run_too_large_to_compute_is_refused_before_computing(command, options, message, capsys, monkeypatch):
    """Once a MemoryError or a ValueError traceback (exit 1) after validation. (Each command validates its kind's
    in-memory problem, ``simulation`` or ``orbit``, so the message is the kind's, under the option.)"""
    from cargo_opt.models.cargo.paper import protocol

    monkeypatch.setattr(protocol, "run", lambda *args, **kwargs: pytest.fail("computed"))
    code, _, err = run(capsys, command, "--payload", "100", "--amplitude", "18", *options)
    assert code == ExitCode.INVALID_INPUT
    assert err.startswith("cargo-opt: error: ") and message in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("text, line, key, message", [
    ("protocol: {cycles: 1.0e+12, analysed: 2}\n", 5, "protocol.cycles", "at most 1000000 output samples"),
    ("protocol: {cycles: 50, analysed: 2}\n", 5, "protocol.cycles", "the run would last 5e+301 s"),
])
def test_a_problem_file_asking_for_too_large_a_run_is_refused(text, line, key, message, capsys, tmp_path):
    """``cycles: 1e12`` in a problem file once crashed the solve with a MemoryError."""
    problem = tmp_path / "huge.yaml"
    frequency = "1.0e-300" if "5e+301" in message else "2.6"
    problem.write_text(f"kind: simulation\npayload: 100\namplitude: 18\nfrequency: {frequency}\n{text}")
    code, _, err = run(capsys, "validate", problem)
    assert code == ExitCode.INVALID_INPUT
    assert err.startswith(f"cargo-opt: error: {problem}:{line}: {key}: ") and message in err, err


def test_a_running_map_at_a_tiny_frequency_is_refused(capsys, tmp_path):
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP.replace("frequencies: [2.6]", "frequencies: [2.6, 1.0e-300]"))
    code, _, err = run(capsys, "validate", problem)
    assert code == ExitCode.INVALID_INPUT and f"{problem}:3: grid.frequencies: 4 torque cycles at 1e-300 Hz" in err


# --- 3. an output folder that cannot be written -------------------------------------------------------------

def _without_write_permission():
    """The command prefix that makes this process subject to file permissions (root is not, unless told)."""
    if os.geteuid() != 0:
        return ()
    if shutil.which("setpriv") is None:
        pytest.skip("root without setpriv: permissions cannot be enforced")
    return ("setpriv", "--bounding-set=-dac_override,-dac_read_search")


def test_a_read_only_output_folder_is_refused_before_computing(tmp_path):
    """Once a PermissionError traceback after the whole computation."""
    out = tmp_path / "read_only"
    out.mkdir()
    out.chmod(0o555)
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    try:
        result = cli("solve", problem, "--out", out, prefix=_without_write_permission())
    finally:
        out.chmod(0o755)
    assert result.returncode == ExitCode.INVALID_INPUT, result.stderr
    assert result.stderr == f"cargo-opt: error: cannot write in the output folder {out}: Permission denied\n"
    assert list(out.iterdir()) == []


# --- 4. malformed sweep logs ----------------------------------------------------------------------------------

def test_a_sweep_log_that_is_a_directory_is_refused(capsys, tmp_path):
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    (tmp_path / "out" / "map.jsonl").mkdir(parents=True)
    code, _, err = run(capsys, "solve", problem, "--out", tmp_path / "out", "--resume")
    assert code == ExitCode.INVALID_INPUT
    assert err == f"cargo-opt: error: {tmp_path / 'out' / 'map.jsonl'} is not a file, so it is not a sweep log: move " \
                  "it aside or write to another folder\n"


def test_bad_lines_in_a_map_log_are_reported_and_recomputed_and_the_finished_points_kept(capsys, tmp_path):
    """Once: a line ``[1,2,3]`` or a ``result`` that is a string crashed ``--resume`` with a traceback, the
    latter after every point was recomputed."""
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    out = tmp_path / "out"
    assert run(capsys, "solve", problem, "--out", out)[0] == 0
    log = out / "map.jsonl"
    header, first, second = log.read_text().splitlines()
    reference = (out / "map.csv").read_bytes()
    broken = json.loads(second)
    broken["result"] = "a string"
    log.write_text("\n".join([header, "[1, 2, 3]", first, json.dumps(broken)]) + "\n")
    code, _, err = run(capsys, "solve", problem, "--out", out, "--resume")
    assert code == 0, err
    assert err.splitlines() == [
        f"{log}:2: not a sweep record (JSON list, expected an object): skipped, its point is computed again",
        f"{log}:4: not a sweep record (status 'ok' with result 'a string'): skipped, its point is computed again"]
    assert (out / "map.csv").read_bytes() == reference
    assert json.loads((out / "result.json").read_text())["record"]["sweep"]["reused"] == 1


def test_resuming_with_a_log_of_other_settings_is_invalid_input(capsys, tmp_path):
    """Once exit code 3 (a failed computation); the log is the user's input."""
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    assert run(capsys, "solve", problem, "--out", tmp_path / "out")[0] == 0
    problem.write_text(MAP.replace("cycles: 4", "cycles: 6"))
    code, _, err = run(capsys, "solve", problem, "--out", tmp_path / "out", "--resume")
    assert code == ExitCode.INVALID_INPUT
    assert "was written by another sweep (context.protocol.cycles is 4 there, 6 now)" in err


# --- 5. a malformed dask address ------------------------------------------------------------------------------

@pytest.mark.parametrize("address", ["notaurl", "tcp://host", "tcp://host:99999", "http://host:8786"])
def test_a_malformed_dask_address_is_refused_with_the_expected_form(address, capsys, tmp_path):
    """``--address notaurl`` was a ValueError traceback (exit 1)."""
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    code, _, err = run(capsys, "solve", problem, "--address", address)
    assert code == ExitCode.INVALID_INPUT
    assert "--address: expected a dask scheduler address [protocol://]host:port" in err
    problem.write_text(MAP.replace("execution: {workers: 1}", f"execution: {{executor: dask, address: '{address}'}}"))
    code, _, err = run(capsys, "validate", problem)
    assert code == ExitCode.INVALID_INPUT
    assert f"{problem}:5: execution.address: expected a dask scheduler address" in err


# --- 6. a failed simulation ---------------------------------------------------------------------------------

def test_simulate_exits_3_when_the_run_failed_as_solve_does(capsys, tmp_path):
    """``simulate`` once exited 0 for the classification ``failed``; ``solve`` of the same setup exits 3."""
    parameters = tmp_path / "damped.yaml"
    parameters.write_text("hip_damping: 1.0e+12\n")
    code, out, err = run(capsys, "simulate", *OPERATING_POINT, "--cycles", "4", "--parameters", parameters, "--json")
    assert code == ExitCode.SOLVE_FAILED
    assert json.loads(out)["classification"] == "failed"
    assert err.startswith("cargo-opt: simulate failed: integrator failed")


# --- 7. validate runs every check that needs no computation ----------------------------------------------

GAIT = "kind: continuation\nmodel: {name: cargo, parameters: {payload_mass: 100, amplitude: 30, frequency: 2.6}}\n"


@pytest.mark.parametrize("text, key, message", [
    (GAIT + "parameter: payload_mass\nto: -50\n", "to", "expected a number in [0, inf) kg, got -50"),
    (GAIT + "parameter: payload_mass\nto: 100\n", "to", "expected a value other than the starting payload_mass"),
])
def test_validate_refuses_the_continuation_targets_that_solve_refuses(text, key, message, capsys, tmp_path):
    """``validate`` once said ok to both; only ``solve`` refused them."""
    problem = tmp_path / "continuation.yaml"
    problem.write_text(text)
    code, _, err = run(capsys, "validate", problem)
    assert code == ExitCode.INVALID_INPUT
    assert err.startswith(f"cargo-opt: error: {problem}:4: {key}: {message}"), err


# --- 9. the smaller ones ---------------------------------------------------------------------------------------

def test_the_yaml_merge_key_is_supported(capsys, tmp_path):
    """``<<:`` was reported as a YAML syntax error."""
    problem = tmp_path / "merge.yaml"
    problem.write_text("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.6\n"
                       "protocol: &paper {cycles: 50, analysed: 25}\n"
                       "quick:\n  protocol:\n    <<: *paper\n    cycles: 8\n    analysed: 4\n")
    from cargo_opt.problems import load_problem

    assert load_problem(problem).data["protocol"]["cycles"] == 50
    quick = load_problem(problem, quick=True).data["protocol"]
    assert (quick["cycles"], quick["analysed"]) == (8, 4)
    problem.write_text("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.6\nprotocol:\n  <<: 8\n")
    code, _, err = run(capsys, "validate", problem)
    assert code == ExitCode.INVALID_INPUT and f"{problem}:6: protocol: the merge key << takes a mapping" in err


def test_a_payload_given_twice_is_refused(capsys, tmp_path):
    """``payload: 100`` with ``model.parameters.payload_mass: 50`` ran at 100 kg and recorded 50 kg."""
    problem = tmp_path / "twice.yaml"
    problem.write_text("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.6\n"
                       "model:\n  parameters:\n    payload_mass: 50\n")
    code, _, err = run(capsys, "validate", problem)
    assert code == ExitCode.INVALID_INPUT
    assert err.startswith(f"cargo-opt: error: {problem}:7: model.parameters.payload_mass: the payload is set by "
                          "`payload:` (line 2)")


@pytest.mark.heavy  # a failed simulation's solve in a fresh process
def test_the_first_line_of_a_failed_run_is_its_outcome_not_a_library_warning(tmp_path):
    """A matplotlib UserWarning with a source path was the first stderr line of a failed simulation's solve."""
    problem = tmp_path / "failed.yaml"
    problem.write_text("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.6\n"
                       "model: {parameters: {hip_damping: 1.0e+12}}\nprotocol: {cycles: 4, analysed: 2}\n"
                       "animation: {cycles: 0}\noutputs: {formats: [png]}\n")
    result = cli("solve", problem, "--out", tmp_path / "out")
    assert result.returncode == ExitCode.SOLVE_FAILED
    lines = result.stderr.splitlines()
    assert lines[0].startswith("cargo-opt: solve: 1 of 1 checks FAILED: the simulation ran to the end: NOT MET")
    assert all(line.startswith("cargo-opt: ") for line in lines) and ".py:" not in result.stderr, result.stderr


def test_a_failed_check_is_not_worded_as_its_success(capsys, tmp_path, monkeypatch):
    """After ``max_iterations: 1`` the text read "checks FAILED: 100 kg: optimum found (IPOPT optimal...)"."""
    from cargo_opt.problems.registry import Solved
    from cargo_opt.report.markdown import Check

    check = Check("100 kg: optimum found (IPOPT optimal, orbit re-solved and consistent)", False,
                  "IPOPT: Maximum_Iterations_Exceeded")
    monkeypatch.setattr("cargo_opt.problems.loader.solve", lambda *args, **kwargs: (tmp_path, Solved("", (), (check,))))
    code, _, err = run(capsys, "solve", REPO / "problems" / "min_tcot_100kg.yaml")
    assert code == ExitCode.SOLVE_FAILED
    assert "1 of 1 checks FAILED: 100 kg: optimum found (IPOPT optimal, orbit re-solved and consistent): NOT MET " \
           "(IPOPT: Maximum_Iterations_Exceeded)" in err


# ============================================================================================================
# Issue 23, "Reliability, second pass": one regression test (or a few) per numbered item of the probe. The
# subprocess and interrupt cases are in test_interrupts.py; the generated fuzz per kind in test_fuzz.py.
# ============================================================================================================

def problem_file(tmp_path, text, name="problem.yaml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def refused(capsys, *argv):
    """The one line of a refused command (exit 2), checked to be one line."""
    code, _, err = run(capsys, *argv)
    assert code == ExitCode.INVALID_INPUT, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    return err


# --- 1. an interrupt inside CasADi is no result --------------------------------------------------------------

def test_a_point_whose_computation_was_interrupted_inside_casadi_is_not_logged(tmp_path, monkeypatch):
    """Issue 23, 1: a Ctrl-C inside IPOPT came back as a RuntimeError (or an IPOPT status) and was logged as the
    point's ``failed``/``not_converged`` result, which --resume then reused."""
    from cargo_opt import interrupts
    from cargo_opt.analysis.sweep import Executor, SweepInterrupted, run_sweep

    monkeypatch.setattr(interrupts, "_state", {"signal": None})
    log = tmp_path / "sweep.jsonl"
    with pytest.raises(SweepInterrupted) as stop:
        run_sweep(interrupted_in_casadi, [{"x": 1}, {"x": 2}], {}, log, Executor(workers=1))
    assert stop.value.done == 1
    records = [json.loads(line) for line in log.read_text().splitlines()[1:]]
    assert [r["point"] for r in records] == [{"x": 1}] and records[0]["status"] == "ok"


def interrupted_in_casadi(context, point):
    """A sweep worker whose second point is interrupted the way CasADi reports it: a RuntimeError."""
    from cargo_opt import interrupts

    if point["x"] == 2:
        interrupts.note(2)
        raise RuntimeError("Error in Function::call for 'nlp_g' [MXFunction]: KeyboardInterrupt")
    return {"y": point["x"]}


def test_an_ipopt_solve_interrupted_in_a_callback_raises_keyboard_interrupt(monkeypatch):
    """Issue 23, 1: IPOPT caught the exception of a callback and returned a status, taken for the solve's outcome."""
    import casadi as ca

    from cargo_opt import interrupts
    from cargo_opt.hybrid.node_flows.callbacks import guarded, vector, write
    from cargo_opt.optimisation.nlp_solve import run_ipopt

    monkeypatch.setattr(interrupts, "_state", {"signal": None})
    calls = []

    def square(args, res):
        calls.append(1)
        if len(calls) == 3:
            interrupts.note(2)  # the handler's flag; its KeyboardInterrupt is what CasADi swallows
            raise KeyboardInterrupt
        write(res[0], vector(args[0]) ** 2)

    class Square(ca.Callback):
        def __init__(self):
            ca.Callback.__init__(self)
            self.construct("square", {"enable_fd": True})

        def get_n_in(self):
            return 1

        def get_n_out(self):
            return 1

        def has_eval_buffer(self):
            return True

        def eval_buffer(self, args, res):
            return guarded(self, square, args, res)

    f = Square()
    x = ca.MX.sym("x")
    nlp = {"x": x, "f": (x - 1) ** 2, "g": f(x)}
    options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "error_on_fail": False,
               "ipopt.hessian_approximation": "limited-memory"}
    with pytest.raises(KeyboardInterrupt):
        run_ipopt(nlp, options, {"x0": 3.0}, -10, 10, -100, 100)


# --- 3. silent wrong results -------------------------------------------------------------------------------

def test_a_co_design_bound_given_alone_applies_and_one_against_the_other_default_is_checked(capsys, tmp_path):
    """Issue 23, 3: ``design: {foot_radius: {high: 0.1}}`` was ignored (answer 0.515 m, exit 0)."""
    from cargo_opt.problems import load_problem
    from cargo_opt.models.cargo.kinds.co_design import design_bounds

    alone = problem_file(tmp_path, "kind: co_design\ndesign: {foot_radius: {high: 0.5}}\n")
    assert design_bounds(load_problem(alone).data) == {"foot_radius": (0.25, 0.5)}
    wrong = problem_file(tmp_path, "kind: co_design\ndesign: {foot_radius: {high: 0.1}}\n")
    err = refused(capsys, "validate", wrong)
    assert f"{wrong}:2: design.foot_radius.high: expected low < high, got low 0.25 and high 0.1" in err


def test_resuming_a_sweep_under_another_simulator_backend_is_refused(capsys, tmp_path, monkeypatch):
    """Issue 23, 3: --resume under another CARGO_OPT_JIT mixed the compiled simulator's runs with the virtual
    machine's, unreported; the log's header now records the backend."""
    problem = problem_file(tmp_path, MAP)
    assert run(capsys, "solve", problem, "--out", tmp_path / "out")[0] == 0
    monkeypatch.setenv("CARGO_OPT_JIT", "0")
    err = refused(capsys, "solve", problem, "--out", tmp_path / "out", "--resume")
    assert "was written by another sweep (backend is 'compiled' there, 'casadi_vm' now)" in err


def test_a_running_map_with_a_failed_run_exits_3_as_simulate_does(capsys, tmp_path):
    """Issue 23, 3: a map point at A = 1e300 N m failed its simulation and the solve exited 0."""
    problem = problem_file(tmp_path, MAP.replace("amplitudes: [16, 18]", "amplitudes: [18, 1.0e+300]"))
    code, _, err = run(capsys, "solve", problem, "--out", tmp_path / "out")
    assert code == ExitCode.SOLVE_FAILED
    assert "every run ran to the end (no simulation failed): NOT MET (1 runs failed, the first at A = 1e+300" in err


@pytest.mark.heavy  # two solves of a map per case
@pytest.mark.parametrize("field, value, reason", [
    ("tcot", "abc", "tcot is 'abc', expected a number or null"),
    ("speed", "NaN", "a NaN or an infinity, which a log never holds"),
    ("classification", None, "a result without classification"),
])
def test_log_records_with_text_or_nan_for_numbers_or_missing_keys_are_recomputed(field, value, reason, capsys,
                                                                                  tmp_path):
    """Issue 23, 3 and 5: fields of "abc" or NaN were copied into map.csv; a record without a key ended in a
    KeyError after map.csv was written."""
    problem = problem_file(tmp_path, MAP)
    out = tmp_path / "out"
    assert run(capsys, "solve", problem, "--out", out)[0] == 0
    reference = (out / "map.csv").read_bytes()
    log = out / "map.jsonl"
    header, first, second = log.read_text().splitlines()
    record = json.loads(second)
    if value is None:
        del record["result"][field]
        line = json.dumps(record)
    else:
        record["result"][field] = 12345.0
        line = json.dumps(record).replace("12345.0", "NaN" if value == "NaN" else json.dumps(value))
    log.write_text("\n".join([header, first, line]) + "\n")
    code, _, err = run(capsys, "solve", problem, "--out", out, "--resume")
    assert code == 0, err
    assert err == f"{log}:3: not a sweep record ({reason}): skipped, its point is computed again\n"
    assert (out / "map.csv").read_bytes() == reference


def test_a_design_study_cap_below_a_listed_payload_is_refused(capsys, tmp_path):
    """Issue 23, 3: ``cap: 100`` with payloads to 150 kg reported a capacity of 150 kg that "reached the cap"."""
    problem = problem_file(tmp_path, "kind: design_study\ncapacity: {cap: 100}\n")
    err = refused(capsys, "validate", problem)
    assert f"{problem}:2: capacity.cap: expected a cap of at least the largest payload, 150 kg, got 100 kg" in err


# --- 4. limits with gaps -------------------------------------------------------------------------------------

RUN = "kind: {kind}\npayload: 100\namplitude: 30\nfrequency: 2.6\n"
GAIT = "kind: {kind}\nmodel: {{name: cargo, parameters: {{payload_mass: 100, amplitude: 30, frequency: 2.6}}}}\n"


@pytest.mark.parametrize("text, message", [
    (RUN.format(kind="simulation") + "protocol: {method: time_stepping, step: 1.0e-12, min_step: 1.0e-13}\n",
     "protocol.cycles: 50 torque cycles at 2.6 Hz: 1.92e+13 time steps of 1e-12 s"),
    (GAIT.format(kind="floquet") + "long_simulation: {cycles: 1.0e+12}\n",
     "long_simulation.cycles: expected an integer in [2, 100000], got 1e+12"),
    (GAIT.format(kind="orbit") + "shooting: {nodes: 1000}\n", "shooting.nodes: expected an integer in [1, 100]"),
    (GAIT.format(kind="orbit") + "shooting: {samples_per_segment: 1.0e+8}\n",
     "shooting.samples_per_segment: expected an integer in [2, 10000]"),
    (RUN.format(kind="simulation") + "animation: {fps: 1000000}\n", "animation.fps: expected a number in [1, 100]"),
    ("kind: design_study\ngrid: {spring_stiffness: {start: 1000, stop: 10998, step: 1}, "
     "foot_radius: {start: 0.3, stop: 0.6, step: 0.0001}}\n", "grid: 1.2e+08 points (30006999 designs x 4 payloads)"),
    ("kind: running_map\npayload: 100\ngrid: {amplitudes: {start: 0, stop: 9999, step: 1}, "
     "frequencies: {start: 1, stop: 10.999, step: 0.001}}\n", "grid: 1e+08 runs in the grid; at most 100000"),
    ("kind: running_map\npayload: 100\ngrid: {amplitudes: [18], frequencies: {centre: eq17, half_width: 3}}\n",
     "grid.frequencies: the grid centred on 2.633 Hz reaches -0.3675 Hz; expected frequencies > 0"),
    ("kind: running_map\npayload: 100\ngrid: {amplitudes: [18], frequencies: {centre: 0.11, half_width: 0.1}}\n",
     "grid.frequencies: 50 torque cycles at 0.01 Hz: the run would last 5e+03 s of simulated time"),
    ("kind: co_design\npayloads: [100, 100]\n", "payloads: 100 kg is given twice; expected distinct payloads"),
    ("kind: co_design\ndesign: {foot_radius: {low: 0.5, high: 0.4}}\n",
     "design.foot_radius.high: expected low < high, got low 0.5 and high 0.4"),
])
def test_what_solve_cannot_compute_is_refused_by_validate(text, message, capsys, tmp_path):
    """Issue 23, 4 and 5: each was accepted by validate, then ran for minutes, exhausted memory (std::bad_alloc) or
    failed in solve with a ValueError traceback or exit 3."""
    problem = problem_file(tmp_path, text)
    assert message in refused(capsys, "validate", problem)


def test_a_time_stepping_run_with_a_tiny_step_is_refused_on_the_command_line(capsys):
    err = refused(capsys, "simulate", *OPERATING_POINT, "--method", "time_stepping", "--step", "1e-12")
    assert "--cycles: 50 torque cycles at 2.62 Hz: 1.91e+13 time steps of 1e-12 s" in err


# --- 5. tracebacks on input ------------------------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["info", "--payload", "100000"], "cargo-opt: info failed: no standing equilibrium found at payload 100000 kg"),
])
def test_a_payload_far_outside_the_model_is_a_failed_computation_not_a_traceback(argv, message, capsys):
    """Issue 23, 5: ``info --payload 100000`` was a NaN-to-int ValueError traceback (grids.py:80)."""
    code, _, err = run(capsys, *argv)
    assert code == ExitCode.SOLVE_FAILED and err.startswith(message) and len(err.splitlines()) == 1, err


def test_a_payload_whose_runs_cannot_be_computed_is_refused_before_the_optimiser_starts(capsys):
    """``min-tcot --payload 1e9``: Eq. 17 puts the start scan's and the verification's runs near 0.001 Hz, 13 h of
    simulated time; refused (exit 2) with the payload named instead of an integrator's traceback."""
    code, _, err = run(capsys, "min-tcot", "--payload", "1e9")
    assert code == ExitCode.INVALID_INPUT and len(err.splitlines()) == 1, err
    assert "--payload: 1e+09 kg: the protocol runs of the start scan and the verification near Eq. 17's" in err


def test_a_compiled_and_casadi_outcome_disagreement_is_a_failed_run(cargo):
    """Issue 23, 5: ``min-tcot --payload 1e9`` ended in "AssertionError: compiled and CasADi outcome choices
    disagree"; such a run is now a failed run (its protocol start search reports it)."""
    from cargo_opt.models.cargo.paper.protocol import run as protocol_run
    from cargo_opt.models.cargo.statics import eq17_frequency

    result = protocol_run(cargo, 1e9, 25.0, eq17_frequency(cargo.parameters, 1e9))
    assert result.classification == "failed"


def test_text_that_cannot_be_written_is_refused_in_validate_and_list(capsys, tmp_path):
    """Issue 23, 5: ``description: "\\ud800"`` crashed after computing, and in ``cargo-opt list``."""
    folder = tmp_path / "problems"
    folder.mkdir()
    problem = problem_file(folder, 'kind: natural_frequency\ndescription: "\\ud800"\n')
    err = refused(capsys, "validate", problem)
    assert f"{problem}:2: description: expected text that can be written as UTF-8, got the lone surrogate U+D800" in err
    code, out, err = run(capsys, "list", folder)
    assert code == ExitCode.INVALID_INPUT and "INVALID: expected text that can be written as UTF-8" in out, err


@pytest.mark.parametrize("kind", ["fifo", "device", "folder"])
def test_a_problem_file_that_is_not_a_regular_file_is_refused_without_hanging(kind, capsys, tmp_path):
    """Issue 23, 5: a FIFO as the problem file hung ``validate``; /dev/zero ended in a MemoryError."""
    path = {"fifo": tmp_path / "fifo.yaml", "device": Path("/dev/zero"), "folder": tmp_path}[kind]
    if kind == "fifo":
        os.mkfifo(path)
    err = refused(capsys, "validate", path)
    assert err.startswith(f"cargo-opt: error: {path}"), err


def test_a_non_utf8_output_folder_is_refused_before_anything_is_made(tmp_path):
    """Issue 23, 5: non-UTF-8 bytes in ``--out`` ended in a UnicodeEncodeError traceback (the lock file's note)."""
    out = os.fsencode(tmp_path) + b"/out\xff"
    result = subprocess.run([sys.executable, "-m", "cargo_opt", "solve",
                             str(REPO / "problems" / "natural_frequency.yaml"),
                             "--quick", "--out", out], capture_output=True, text=True, timeout=120,
                            env=dict(os.environ, PYTHONPATH=str(REPO)))
    assert result.returncode == ExitCode.INVALID_INPUT, result.stderr
    assert result.stderr == f"cargo-opt: error: '{tmp_path}/out\\xff' is not UTF-8 text; expected file and folder " \
                            "names in UTF-8\n"
    assert list(tmp_path.iterdir()) == []


def test_a_result_json_with_nan_or_a_bogus_kind_is_refused_by_report(capsys, tmp_path):
    """Issue 23, 5 and 6: NaN in result.json was a traceback of ``report``; ``kind: bogus`` exited 0."""
    (tmp_path / "result.json").write_text('{"kind": "natural_frequency", "x": NaN}')
    assert "NaN is not JSON" in refused(capsys, "report", tmp_path)
    (tmp_path / "result.json").write_text('{"kind": "bogus"}')
    assert "kind 'bogus' is not a problem kind" in refused(capsys, "report", tmp_path)


def test_a_sweep_log_that_is_a_symlink_loop_is_refused(capsys, tmp_path):
    """Issue 23, 5: a symlink loop as map.jsonl ended in an OSError traceback."""
    problem = problem_file(tmp_path, MAP)
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "map.jsonl").symlink_to(tmp_path / "out" / "map.jsonl")
    assert "is a symbolic link that leads to no file" in refused(capsys, "solve", problem, "--out", tmp_path / "out")


# --- 6. tracebacks on output ---------------------------------------------------------------------------------

@pytest.mark.heavy  # two commands in fresh processes that load every kind
def test_a_closed_or_full_stdout_ends_in_one_line(tmp_path):
    """Issue 23, 6: ``cargo-opt kinds | head -1`` was a BrokenPipeError traceback; stdout to /dev/full too."""
    env = dict(os.environ, PYTHONPATH=str(REPO))
    read, write = os.pipe()
    os.close(read)  # a reader that stopped reading before the first line (as `| head -1` after its line)
    try:
        piped = subprocess.run([sys.executable, "-m", "cargo_opt", "kinds"], stdout=write, stderr=subprocess.PIPE,
                               text=True, env=env, timeout=120)
    finally:
        os.close(write)
    assert piped.returncode == ExitCode.SOLVE_FAILED
    assert piped.stderr == "cargo-opt: cannot write the output: Broken pipe: standard output\n", piped.stderr
    with open("/dev/full", "w") as full:
        result = subprocess.run([sys.executable, "-m", "cargo_opt", "kinds"], stdout=full, stderr=subprocess.PIPE,
                                text=True, env=env, timeout=120)
    assert result.returncode == ExitCode.SOLVE_FAILED
    assert result.stderr == "cargo-opt: cannot write the output: No space left on device\n", result.stderr


@pytest.mark.heavy  # a solve in a fresh process under a file-size limit
def test_a_file_size_limit_ends_in_one_line_and_no_half_written_file(tmp_path):
    """Issue 23, 6: ``ulimit -f`` (EFBIG) and a full disk (ENOSPC) ended in tracebacks after half-writing files."""
    import resource

    out = tmp_path / "out"

    def limited():
        resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))

    result = subprocess.run([sys.executable, "-m", "cargo_opt", "solve", REPO / "problems" / "natural_frequency.yaml",
                             "--quick", "--out", out], capture_output=True, text=True, timeout=300,
                            env=dict(os.environ, PYTHONPATH=str(REPO)), preexec_fn=limited)
    assert result.returncode == ExitCode.SOLVE_FAILED, result.stderr
    assert result.stderr.startswith("cargo-opt: cannot write the output: File too large: "), result.stderr
    assert len(result.stderr.splitlines()) == 1 and "Traceback" not in result.stderr
    assert not [p.name for p in out.iterdir() if p.name.endswith(".tmp")]
    if (out / "result.json").exists():
        json.loads((out / "result.json").read_text())  # whole, or not there


@pytest.mark.heavy  # two solves in fresh processes
def test_a_read_only_map_csv_in_a_writable_folder_is_replaced(tmp_path):
    """Issue 23, 6: a read-only map.csv inside a writable folder was a PermissionError traceback after the map."""
    problem = problem_file(tmp_path, MAP)
    out = tmp_path / "out"
    assert cli("solve", problem, "--out", out).returncode == 0
    reference = (out / "map.csv").read_bytes()
    (out / "map.csv").chmod(0o444)
    result = cli("solve", problem, "--out", out, "--resume", prefix=_without_write_permission())
    assert result.returncode == 0, result.stderr
    assert (out / "map.csv").read_bytes() == reference


def test_report_refuses_a_folder_or_a_device_as_out_before_writing(capsys, tmp_path):
    """Issue 23, 6: ``report --out`` to an existing folder exited 2 but wrote ``rep.md``; ``--out /dev/null``
    created ``/dev/null.md``."""
    folder = tmp_path / "result"
    folder.mkdir()
    (folder / "result.json").write_text('{"kind": "natural_frequency"}')
    (tmp_path / "rep.html").mkdir()
    assert "rep.html exists and is not a file" in refused(capsys, "report", folder, "--out", tmp_path / "rep.html")
    assert not (tmp_path / "rep.md").exists()
    assert "expected a file name ending in .html" in refused(capsys, "report", folder, "--out", "/dev/null")
    assert not Path("/dev/null.md").exists()


def test_report_exits_3_when_a_figure_has_no_file(quick_solve, capsys, tmp_path):
    """Issue 23, 6: a missing figure exited 0."""
    _, _, solved = quick_solve(REPO / "problems" / "natural_frequency.yaml")
    folder = tmp_path / "copy"
    shutil.copytree(solved, folder)
    for figure in folder.glob("*.png"):
        figure.unlink()
    for figure in folder.glob("*.svg"):
        figure.unlink()
    code, _, err = run(capsys, "report", folder)
    assert code == ExitCode.SOLVE_FAILED and "figures have no file" in err, err


# --- 7. Ctrl-C while the command line loads --------------------------------------------------------------------

def test_ctrl_c_while_the_command_line_loads_ends_with_130_and_one_line():
    """Issue 23, 7: Ctrl-C in the first 0.1 s gave a KeyboardInterrupt traceback. The stop signals are blocked
    from the entry point's first line until the handlers are installed: a SIGINT pending from the start (the
    process starts with it blocked and receives it at once) is delivered to the handlers, deterministically."""
    def blocked():
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
        signal.signal(signal.SIGINT, signal.SIG_DFL)

    process = subprocess.Popen([sys.executable, "-c", "import os, signal; os.kill(os.getpid(), signal.SIGINT); "
                                "from cargo_opt.__main__ import entry; raise SystemExit(entry())", "kinds"],
                               env=dict(os.environ, PYTHONPATH=str(REPO)), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, preexec_fn=blocked)
    out, err = process.communicate(timeout=120)
    assert process.returncode == ExitCode.INTERRUPTED, err
    assert err == "cargo-opt: start-up interrupted\n" and out == ""


# --- 8. a successful run is quiet --------------------------------------------------------------------------------

def test_a_failing_node_flow_callback_is_counted_and_not_printed(capfd):
    """Issue 23, 8: every node-flow Callback that raised printed a traceback and an input dump (65 tracebacks,
    1600 lines on a successful design study's stderr). The caller still sees the same error."""
    import casadi as ca

    from cargo_opt.hybrid.node_flows import callbacks

    def fails(x, p):
        raise ValueError("the node interval cannot be integrated")

    f = callbacks.NumericFunction("failing_flow", [("x0", 3), ("p", 2)], [("xf", (3, 1))], fails)
    x, p = ca.MX.sym("x", 3), ca.MX.sym("p", 2)
    g = ca.Function("g", [x, p], [f(x, p) * 2])
    before = callbacks.failures["ValueError"]
    for _ in range(3):
        with pytest.raises(RuntimeError, match="failing_flow"):
            g([1, 2, 3], [4, 5])
    print("after", file=sys.stderr)
    assert capfd.readouterr().err == "after\n"
    assert callbacks.failures["ValueError"] == before + 3


def test_a_bad_log_line_is_reported_once_however_often_the_log_is_read(capsys, tmp_path):
    """Issue 23, 8: the payload sweep reads its log once per payload: one bad line was reported 9 times."""
    from cargo_opt.analysis.sweep_log import _header, read_log

    log = tmp_path / "sweep.jsonl"
    header = _header(interrupted_in_casadi, {})
    log.write_text(json.dumps(header) + "\n[1, 2]\n")
    for _ in range(3):
        read_log(log, header)
    assert len(capsys.readouterr().err.splitlines()) == 1


def test_an_argparse_error_is_one_line_without_the_usage_block(capsys):
    """Issue 23, 8: argparse printed its usage block before the one-line error."""
    err = refused(capsys, "simulate", "--payload", "x")
    assert err == "cargo-opt simulate: error: argument --payload: expected a number of kg, got 'x' (see cargo-opt " \
                  "simulate --help)\n"


def test_a_parameters_file_gets_the_yaml_number_hint(capsys, tmp_path):
    """Issue 23, 8: ``--parameters`` lacked the "YAML reads 1e3 as text" hint that problem files get."""
    parameters = problem_file(tmp_path, "spring_stiffness: 1e3\n", "robot.yaml")
    assert "(YAML reads 1e3 as text; write 1000.0 or 1.0e+03)" in refused(capsys, "info", "--parameters", parameters)


def test_the_co_design_summary_says_lower_for_a_lower_tcot():
    """Issue 23, 8: the summary said "(+8.43 %)" for a TCOT 8.43 % lower."""
    from dataclasses import replace

    from conftest import co_design_record

    from cargo_opt.models.cargo.kinds.co_design_report import headline

    record = replace(co_design_record(), improvement=0.0843, design={"foot_radius": 0.5}, objective_kind="mean",
                     objective=0.1, baseline_objective=0.109)
    assert headline(record).endswith("(8.43 % lower)")


def test_the_quick_forms_describe_themselves():
    """Issue 23, 8: the quick design study's description still said "7 x 7 around Table I at 0-150 kg"."""
    from cargo_opt.problems import load_problem

    for name in ("design_study", "payload_sweep", "co_design", "natural_frequency"):
        full, quick = (load_problem(REPO / "problems" / f"{name}.yaml", quick=q).description for q in (False, True))
        assert quick != full and "quick form" in quick, name


def test_casadi_input_dumps_are_dropped_and_other_lines_pass_at_once():
    """Issue 23, 8: CasADi's dumps of a failed evaluation's inputs (``Function shooting_residual (0x...)``, one
    ``Input K (...)`` line per input, written in pieces) filled a successful design study's stderr."""
    import io

    from cargo_opt import quiet

    target = io.StringIO()
    stream = quiet._Filter(target)
    before = quiet.counts["casadi_input_dumps"]
    for piece in ["Function ", "shooting_residual", " (", "0x5620d7d4faa0", ")", "\n", "Input ", "0", " (z): [1, 2]\n",
                  "Input 1 (p): [3]\n", "\r 45%|####  | 9/20", "the outcome\n",
                  "CasADi - 2026 WARNING(\"KeyboardInterruptException\") [ipopt_nlp.cpp:132]\n", "Input 2 stays\n"]:
        stream.write(piece)
    stream.flush()
    assert target.getvalue() == "\r 45%|####  | 9/20the outcome\nInput 2 stays\n"
    assert quiet.counts["casadi_input_dumps"] == before + 1


def test_a_payload_sweep_record_with_text_for_a_number_is_not_reused():
    """Issue 23, 3: the payload sweep's table copies its log's numbers as the running map's did."""
    from cargo_opt.optimisation.payload_sweep import optimum_point

    point = {"payload_mass": 100.0, "warm_start": None}
    good = {"payload_mass": 100.0, "status": "optimal", "message": "", "verified": True, "optimal": True,
            "tcot": 0.15, "stable": True}
    assert optimum_point.check_result(point, good) == ""
    assert optimum_point.check_result(point, {**good, "tcot": "abc"}) == "tcot is 'abc', expected a number or null"
    assert optimum_point.check_result(point, {**good, "verified": "yes"}) == "verified is 'yes', expected true or false"
    assert optimum_point.check_result(point, {**good, "payload_mass": 125.0}) == "an optimum at another payload"


def noisy_point(context, point):
    """A sweep worker whose point makes CasADi print two input dumps (counted by the filter)."""
    from cargo_opt import quiet

    quiet.counts["casadi_input_dumps"] += 2
    return {"y": 1}


def test_what_a_point_kept_off_stderr_is_in_its_record_and_in_the_provenance(tmp_path):
    """Issue 23, 8: the noise is counted in the result's provenance, also for points of worker processes."""
    from cargo_opt.analysis import sweep
    from cargo_opt.problems.provenance import solver_noise

    before = sweep.computed_noise.get("casadi_input_dumps", 0)
    result = sweep.run_sweep(noisy_point, [{"x": 1}], {}, tmp_path / "log.jsonl", sweep.Executor(workers=1))
    assert result.records[0]["stderr_dropped"] == {"casadi_input_dumps": 2}
    assert solver_noise()["sweep_points"]["casadi_input_dumps"] == before + 2
