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
     "--cycles 1000000000000 at --frequency 2.62: 2e+14 output samples"),
    (["--frequency", "1e-300"], "the run would last 5e+301 s of simulated time; at most 3600 s are accepted"),
])
def test_a_run_too_large_to_compute_is_refused_before_computing(command, options, message, capsys, monkeypatch):
    """Once a MemoryError or a ValueError traceback (exit 1) after validation."""
    from cargo_opt.analysis import protocol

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
    assert json.loads((out / "result.json").read_text())["sweep"]["reused"] == 1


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

GAIT = "kind: continuation\npayload: 100\namplitude: 30\nfrequency: 2.6\n"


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
    assert err.startswith(f"cargo-opt: error: {problem}:6: {key}: {message}"), err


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
