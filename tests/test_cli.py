"""The command line: info, solve, validate, list, kinds, how bad input is reported, exit codes, --help.

Most cases call :func:`cargo_opt.cli.main` in-process (fast); a few run the
real ``python -m cargo_opt`` in a subprocess to prove that no traceback
reaches the user and that the exit code is the process's.
"""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import shipped_problem_params

from cargo_opt.cli import build_parser, main
from cargo_opt.exit_codes import MEANINGS, ExitCode

REPO = Path(__file__).resolve().parents[1]
PROBLEM = REPO / "problems" / "natural_frequency.yaml"


def run(capsys, *argv):
    """main(argv) in-process: (exit code, stdout, stderr)."""
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_process(*argv, cwd=REPO):
    """``python -m cargo_opt argv`` in a subprocess, with this checkout importable."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run([sys.executable, "-m", "cargo_opt", *argv], cwd=cwd, env=env, capture_output=True,
                          text=True, timeout=120, stdin=subprocess.DEVNULL)


# --- info -------------------------------------------------------------------

def test_info_json_has_self_explanatory_keys_and_the_eq17_values(capsys):
    code, out, _ = run(capsys, "info", "--payload", "100", "--json")
    assert code == 0
    record = json.loads(out)
    assert set(record) >= {"payload_mass", "parameters", "equilibrium", "natural_frequency", "units"}
    assert record["payload_mass"] == 100.0
    assert record["parameters"]["payload_mass"] == 100.0
    assert record["parameters"]["spring_stiffness"] == 2276.0
    frequency = record["natural_frequency"]
    assert frequency["eq17"] == pytest.approx(2.633, abs=5e-4)
    assert frequency["eq17_with_motor"] == pytest.approx(2.572, abs=5e-4)
    # the full model sits between Eq. 17 with and without motor inertia at 100 kg
    assert frequency["eq17_with_motor"] < frequency["linearised"] < frequency["eq17"]
    assert 0 < frequency["linearised_rocking"] < frequency["linearised"]
    equilibrium = record["equilibrium"]
    assert equilibrium["theta1"] == pytest.approx(-0.022, abs=1e-4)  # the paper's q4*
    assert equilibrium["q_paper"][2] == pytest.approx(1.655, abs=5e-3)  # the paper's q3*
    assert equilibrium["normal_force"] == pytest.approx((19.287 + 13.687 + 100) * 9.81)
    assert record["units"]["natural_frequency"] == "Hz"
    assert record["units"]["parameters"]["spring_stiffness"] == "N m/rad"


def test_info_text_lists_parameters_equilibrium_and_frequencies(capsys):
    code, out, _ = run(capsys, "info", "--payload", "0")
    assert code == 0
    assert "Cargo parameters (payload 0 kg)" in out
    assert "spring_stiffness" in out and "N m/rad" in out
    assert "Static equilibrium at 0 kg" in out and "paper's q" in out
    assert "Natural frequency at 0 kg" in out and "4.466" in out  # Eq. 17 at 0 kg


def test_info_reads_a_parameter_file_and_marks_overrides(capsys, tmp_path):
    parameters = tmp_path / "softer.yaml"
    parameters.write_text("spring_stiffness: 2000\n")
    code, out, _ = run(capsys, "info", "--payload", "100", "--parameters", str(parameters), "--json")
    assert code == 0
    record = json.loads(out)
    assert record["parameters"]["spring_stiffness"] == 2000.0
    assert record["natural_frequency"]["eq17"] == pytest.approx(2.633 * (2000 / 2276) ** 0.5, abs=5e-4)
    code, out, _ = run(capsys, "info", "--parameters", str(parameters))
    assert any("spring_stiffness" in line and "override" in line for line in out.splitlines())


@pytest.mark.parametrize("payload, reason", [("-5", "outside the accepted range"), ("heavy", "expected a number")])
def test_info_rejects_a_bad_payload_in_one_message(payload, reason):
    result = run_process("info", "--payload", payload)
    assert result.returncode == 2
    assert "--payload" in result.stderr and reason in result.stderr
    assert "Traceback" not in result.stderr


# --- solve ------------------------------------------------------------------

def test_solve_writes_table_result_figures_and_report(capsys, tmp_path):
    out_dir = tmp_path / "nf"
    code, out, _ = run(capsys, "solve", str(PROBLEM), "--out", str(out_dir))
    assert code == 0
    for name in ("table.csv", "result.json", "natural_frequency.png", "natural_frequency.svg", "report.md"):
        assert (out_dir / name).stat().st_size > 0, name
    with open(out_dir / "table.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [float(r["payload_mass_kg"]) for r in rows] == [25.0 * i for i in range(9)]
    at_100 = rows[4]
    assert float(at_100["eq17_Hz"]) == pytest.approx(2.633, abs=5e-4)
    assert float(at_100["eq17_with_motor_Hz"]) == pytest.approx(2.572, abs=5e-4)
    from cargo_opt.models.cargo.paper.natural_frequency import NaturalFrequencyRecord

    record = NaturalFrequencyRecord.from_json(out_dir / "result.json")
    assert [row.payload_mass for row in record.rows] == [25.0 * i for i in range(9)]
    result = json.loads((out_dir / "result.json").read_text())
    assert (result["kind"], result["schema_version"]) == ("natural_frequency", NaturalFrequencyRecord.SCHEMA_VERSION)
    assert result["record"]["units"]["rows"]["eq17"] == "Hz"
    provenance = result["provenance"]
    assert provenance["problem"]["text"] == PROBLEM.read_text()
    assert provenance["parameters"]["spring_stiffness"] == 2276.0
    assert provenance["versions"]["casadi"] == "3.8.2"
    assert set(provenance["timings_s"]) == {"analysis", "table_and_figures"}
    assert (out_dir / "natural_frequency.png").read_bytes().startswith(b"\x89PNG")
    report = (out_dir / "report.md").read_text()
    assert "![natural_frequency.png](natural_frequency.png)" in report
    assert "**The check passed.**" in report
    # the printed summary: the table and where it went
    assert "Eq. 17 + motor [Hz]" in out and "2.633" in out
    assert f"wrote {out_dir.as_posix()}/" in out


def test_the_results_page_shows_what_the_natural_frequency_problem_prints(capsys, tmp_path, monkeypatch):
    """docs/results.md's printed table is the problem's output, verbatim (run from a checkout's top level).

    The README's own example, the main job's output, is checked by .ci/run, which runs the main job."""
    (tmp_path / "problems").mkdir()
    (tmp_path / "problems" / PROBLEM.name).write_text(PROBLEM.read_text())
    monkeypatch.chdir(tmp_path)
    code, out, _ = run(capsys, "solve", "problems/natural_frequency.yaml")
    assert code == 0
    results = (REPO / "docs" / "results.md").read_text()
    assert "cargo-opt solve problems/natural_frequency.yaml" in results
    assert f"```\n{out}```" in results


def test_solve_writes_to_results_stem_by_default_and_honours_outputs(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    problem = tmp_path / "light.yaml"
    problem.write_text("kind: natural_frequency\npayloads: [0, 12.5]\noutputs:\n  formats: [pdf]\n")
    code, out, _ = run(capsys, "solve", str(problem))
    assert code == 0
    written = sorted(p.name for p in (tmp_path / "results" / "light").iterdir())
    assert written == ["natural_frequency.pdf", "report.html", "report.md", "result.json", "table.csv"]
    assert "wrote results/light/" in out
    problem.write_text("kind: natural_frequency\npayloads: [0]\noutputs: {directory: elsewhere}\n")
    assert run(capsys, "solve", str(problem))[0] == 0
    assert (tmp_path / "elsewhere" / "table.csv").exists()


def test_a_failed_computation_is_one_message_with_the_solve_failed_code(capsys, monkeypatch):
    import cargo_opt.models.cargo.paper.natural_frequency as analysis

    def no_equilibrium(*args, **kwargs):
        raise RuntimeError("Newton did not converge")

    monkeypatch.setattr(analysis, "equilibrium", no_equilibrium)
    code, out, err = run(capsys, "info", "--payload", "75")
    assert code == ExitCode.SOLVE_FAILED == 3
    assert err.strip() == ("cargo-opt: info failed: no standing equilibrium found at payload 75 kg: "
                           "Newton did not converge")


# --- validate, list, kinds --------------------------------------------------

def test_validate_accepts_the_shipped_problem(capsys):
    code, out, err = run(capsys, "validate", str(PROBLEM))
    assert code == 0 and err == ""
    assert "ok (kind natural_frequency)" in out


def test_list_shows_each_shipped_problem_with_its_description(capsys):
    code, out, _ = run(capsys, "list")
    assert code == 0
    lines = out.splitlines()
    assert len(lines) == len(list((REPO / "problems").glob("*.yaml")))
    line = next(line for line in lines if "natural_frequency.yaml" in line)
    assert "natural frequency against payload" in line


def test_kinds_documents_every_key(capsys):
    code, out, _ = run(capsys, "kinds")
    assert code == 0
    assert out.startswith("orbit:")  # the kinds every robot has, then Cargo's
    for key in ("kind", "description", "model", "parameters", "outputs", "formats", "payloads", "start", "step"):
        assert f"  {key} (" in out


def test_python_dash_m_cargo_opt_runs_the_cli():
    result = run_process("--version")
    assert result.returncode == 0 and result.stdout.startswith("cargo-opt ")


# --- typical mistakes: one message with file, line and key; exit code 2 ------

MISTAKES = {
    "unknown_key": ("kind: natural_frequency\npayloads: [0, 100]\npayload_step: 25\n", 3, "payload_step",
                    "unknown key"),
    "wrong_type": ("kind: natural_frequency\npayloads: {start: 0, stop: lots, step: 25}\n", 2, "payloads.stop",
                   "expected a number"),
    "negative_payload_mass": ("kind: natural_frequency\nmodel:\n  parameters:\n    payload_mass: -3\npayloads: [0]\n",
                              4, "model.parameters.payload_mass", "outside the accepted range [0, inf)"),
    "efficiency_above_one": ("kind: natural_frequency\nmodel:\n  parameters:\n    spring_stiffness: 2000\n"
                             "    gear_efficiency: 1.5\npayloads: [0]\n", 5, "model.parameters.gear_efficiency",
                             "(0, 1]"),
    "unknown_parameter": ("kind: natural_frequency\npayloads: [0]\nmodel:\n  parameters:\n    spring_stifness: 1\n",
                          5, "model.parameters.spring_stifness", "did you mean 'spring_stiffness'"),
    "yaml_syntax": ("kind: natural_frequency\npayloads: [0, 100\n", 3, "", "YAML syntax error"),
    "unknown_kind": ("kind: running_mapp\npayloads: [0]\n", 1, "kind",
                     "expected one of: orbit, floquet, continuation, natural_frequency"),
    "missing_kind": ("description: no kind\npayloads: [0]\n", 1, "kind", "required key missing"),
    "missing_payloads": ("# a comment\nkind: natural_frequency\ndescription: forgot them\n", 2, "payloads",
                         "required key missing"),
    "negative_payload_in_list": ("kind: natural_frequency\npayloads:\n  - 0\n  - -25\n", 4, "payloads[1]",
                                 "expected a number in [0, inf) kg"),
    "range_backwards": ("kind: natural_frequency\npayloads: {start: 100, stop: 0, step: 25}\n", 2, "payloads.stop",
                        "stop ≥ start"),
    "zero_step": ("kind: natural_frequency\npayloads:\n  start: 0\n  stop: 200\n  step: 0\n", 5, "payloads.step",
                  "(0, inf) kg"),
    "duplicate_key": ("kind: natural_frequency\npayloads: [0]\npayloads: [1]\n", 3, "payloads", "duplicate key"),
    "bad_figure_format": ("kind: natural_frequency\npayloads: [0]\noutputs:\n  formats: [png, jpg]\n", 4,
                          "outputs.formats[1]", "one of: png, svg, pdf"),
    "exponent_as_text": ("kind: natural_frequency\npayloads: {start: 0, stop: 2e2, step: 25}\n", 2, "payloads.stop",
                         "write 200.0"),
    "section_not_a_mapping": ("kind: natural_frequency\npayloads: [0]\nmodel: [spring_stiffness]\n", 3, "model",
                              "expected a mapping"),
    "empty_file": ("", 1, "", "empty file"),
    "not_an_integer": ("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.62\nprotocol:\n  cycles: 8.5\n",
                       6, "protocol.cycles", "expected an integer in [1, inf), got 8.5"),
    "unknown_protocol_key": ("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.62\nprotocol:\n"
                             "  cycle: 8\n", 6, "protocol.cycle", "did you mean 'cycles'?"),
    "missing_frequency": ("kind: simulation\npayload: 100\namplitude: 18\n", 1, "frequency",
                          "required key missing: hip torque frequency f_hip (a number in (0, inf) Hz)"),
    "bad_executor": ("kind: running_map\npayload: 100\nexecution:\n  executor: slurm\n", 4, "execution.executor",
                     "expected one of: local, dask, got 'slurm'"),
    "grid_without_frequencies": ("kind: running_map\npayload: 100\ngrid:\n  amplitudes: [18]\n", 3,
                                 "grid.frequencies", "required key missing: hip torque frequencies"),
    "tab_indentation": ("kind: simulation\npayload: 100\n\tamplitude: 18\n", 3, "",
                        "YAML syntax error: while scanning for the next token, found character '\\t'"),
}


@pytest.mark.parametrize("name", MISTAKES)
def test_a_mistake_gives_one_message_with_file_line_and_key(name, capsys, tmp_path):
    text, line, key, expected = MISTAKES[name]
    problem = tmp_path / f"{name}.yaml"
    problem.write_text(text)
    code, out, err = run(capsys, "validate", str(problem))
    assert code == 2
    assert out == ""
    message = err.strip()
    assert "\n" not in message and "Traceback" not in message
    assert message.startswith(f"cargo-opt: error: {problem}:{line}: {key + ': ' if key else ''}")
    assert expected in message


@pytest.mark.parametrize("name", ["unknown_key", "negative_payload_mass", "yaml_syntax"])
def test_solve_in_a_real_process_reports_a_mistake_without_traceback(name, tmp_path):
    text, line, key, expected = MISTAKES[name]
    problem = tmp_path / f"{name}.yaml"
    problem.write_text(text)
    result = run_process("solve", problem.name, cwd=tmp_path)
    assert result.returncode == 2
    assert result.stdout == ""
    assert "Traceback" not in result.stderr
    assert result.stderr.strip().startswith(f"cargo-opt: error: {problem.name}:{line}:")
    assert key in result.stderr and expected in result.stderr
    assert not (tmp_path / "results").exists()  # nothing is written for an invalid problem


def test_a_bad_parameter_file_for_info_is_reported_at_its_line(capsys, tmp_path):
    parameters = tmp_path / "robot.yaml"
    parameters.write_text("# my robot\nspring_stiffness: 2000\nfoot_radius: -0.4\n")
    code, _, err = run(capsys, "info", "--parameters", str(parameters))
    assert code == 2
    assert err.strip().startswith(f"cargo-opt: error: {parameters}:3: foot_radius: -0.4 m is outside")


def test_a_missing_file_is_one_message(capsys, tmp_path):
    code, _, err = run(capsys, "solve", str(tmp_path / "nowhere.yaml"))
    assert code == 2
    expected = f"cargo-opt: error: {tmp_path / 'nowhere.yaml'}: cannot read the file: No such file or directory"
    assert err.strip() == expected


# --- exit codes and help ------------------------------------------------------

MAP = """\
kind: running_map
payload: 100
grid: {amplitudes: [18], frequencies: [2.52, 2.62]}
protocol: {cycles: 4, analysed: 2}
execution: {workers: 1}
outputs: {formats: [png]}
"""


def test_a_failed_check_exits_with_the_solve_failed_code_and_writes_everything(capsys, tmp_path, monkeypatch):
    """A map point whose run raises is a failed check: every file is still written, the exit code is 3."""
    from cargo_opt.models.cargo.paper import protocol

    real_run = protocol.run

    def failing(model, payload, amplitude, frequency, *args, **kwargs):
        if frequency == 2.62:
            raise RuntimeError("CVODES: too much work")
        return real_run(model, payload, amplitude, frequency, *args, **kwargs)

    monkeypatch.setattr(protocol, "run", failing)
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    code, out, err = run(capsys, "solve", str(problem), "--out", str(tmp_path / "out"))
    assert code == ExitCode.SOLVE_FAILED
    assert err.strip().startswith("cargo-opt: solve: 1 of 2 checks FAILED: every grid point was computed: NOT MET "
                                  "(1 of 2 points failed)")
    assert f"see {(tmp_path / 'out').as_posix()}/report.md" in err
    for name in ("map.jsonl", "map.csv", "map.npz", "patterns.png", "result.json", "report.md"):
        assert (tmp_path / "out" / name).exists(), name
    result = json.loads((tmp_path / "out" / "result.json").read_text())
    assert result["checks"][0]["passed"] is False
    assert result["record"]["sweep"]["failed"][0]["error"].endswith("CVODES: too much work")
    assert "checks FAILED" in (tmp_path / "out" / "report.md").read_text()


def test_ctrl_c_outside_a_sweep_exits_130_without_a_traceback(capsys, monkeypatch):
    import cargo_opt.models.cargo.commands as commands

    def interrupted(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(commands, "run_info", interrupted)
    code, _, err = run(capsys, "info")
    assert code == ExitCode.INTERRUPTED == 130
    assert err.strip() == "cargo-opt: info interrupted"


def test_the_exit_codes_are_documented_in_help_and_readme(capsys):
    with pytest.raises(SystemExit) as exit:
        main(["--help"])
    assert exit.value.code == 0
    out = capsys.readouterr().out
    readme = (REPO / "README.md").read_text()
    assert [int(code) for code in MEANINGS] == [0, 1, 2, 3, 130]
    for code, meaning in MEANINGS.items():
        assert f"  {int(code):<3}  {meaning}" in out
        assert f"| {int(code)} | {meaning} |" in readme


def subcommands():
    """Every subcommand of the parser (those other modules add included)."""
    action = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    return action.choices


@pytest.mark.parametrize("name", list(subcommands()))
def test_every_command_explains_itself_with_an_example(name, capsys):
    with pytest.raises(SystemExit) as exit:
        main([name, "--help"])
    assert exit.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith(f"usage: cargo-opt {name}")
    lines = text.splitlines()
    example = next(i for i, line in enumerate(lines) if line.lower().startswith("example"))
    assert any(f"cargo-opt {name}" in line for line in lines[example:]), lines[example:]
    assert len(text.split("\n\n")) >= 3  # usage, a description, the options and the example


def test_the_readme_lists_every_shipped_problem_and_links_the_reference():
    readme = (REPO / "README.md").read_text()
    for problem in sorted((REPO / "problems").glob("*.yaml")):
        assert f"`problems/{problem.name}`" in readme, problem.name
    assert "docs/problems.md" in readme and "yaml-language-server: $schema=" in readme


# --- simulate -----------------------------------------------------------------

def test_simulate_json_has_the_classification_and_the_summary(capsys):
    code, out, _ = run(capsys, "simulate", "--payload", "100", "--amplitude", "18", "--frequency", "2.62",
                       "--cycles", "8", "--json")
    assert code == 0
    record = json.loads(out)
    assert record["classification"] in ("successful_running", "in_place_swinging", "sliding", "unsteady_running",
                                        "limits_exceeded", "failed")
    assert record["reason"] and record["amplitude"] == 18.0 and record["frequency"] == 2.62
    assert {"tcot", "speed", "cyclic_deviation", "duty_factor", "max_mean_abs_current"} <= set(record)


def test_simulate_prints_the_verdict_and_a_table_with_units(capsys):
    code, out, _ = run(capsys, "simulate", "--payload", "100", "--amplitude", "18", "--frequency", "2.62",
                       "--cycles", "6", "--analysed", "2")
    assert code == 0
    assert out.startswith("100 kg, A = 18 N m, f = 2.62 Hz, 6 torque cycles (last 2 analysed): ")
    assert any(line.split()[:1] == ["speed"] and line.rstrip().endswith("m/s") for line in out.splitlines())


@pytest.mark.parametrize("argv, message", [
    (["--frequency", "0"], "--frequency: expected a number in (0, inf) Hz"),
    (["--frequency", "2.6", "--cycles", "0"], "--cycles: expected an integer in [1, inf)"),
    (["--frequency", "2.6", "--cycles", "4", "--analysed", "5"], "--analysed: expected at most cycles = 4, got 5"),
])
def test_simulate_rejects_bad_options_in_one_message(argv, message, capsys):
    try:
        code = main(["simulate", "--payload", "100", "--amplitude", "18", *argv])
    except SystemExit as exit:  # argparse's own checks
        code = exit.code
    assert code == 2
    assert message in capsys.readouterr().err


# --- the quick form, resume and executor options ----------------------------------

@pytest.mark.parametrize("problem", shipped_problem_params(), ids=lambda p: p.stem)
def test_every_shipped_problem_runs_in_its_quick_form(problem, quick_solve):
    code, out, folder = quick_solve(problem)
    assert code == 0
    assert "(quick form)" in out.splitlines()[0]
    result = json.loads((folder / "result.json").read_text())
    assert result["provenance"]["problem"]["quick_form"] is True
    expected = {"natural_frequency": ["table.csv"], "simulation": ["steps.csv", "cycles.csv"],
                "running_map": ["map.jsonl", "map.csv", "map.npz", "patterns.png", "tcot.png", "speed.png"],
                "orbit": ["orbit.csv", "orbit.npz", "orbit.png", "multipliers.png"],
                "floquet": ["floquet.npz", "orbit.csv", "multipliers.png", "convergence.png"],
                "min_tcot": ["table.csv"],
                "payload_sweep": ["sweep.jsonl", "table.csv", "min_tcot_payload.png", "min_tcot_payload.svg"],
                "design_study": ["design_study.jsonl", "capacity.jsonl", "points.csv", "designs.csv",
                                 "design_study.npz", "tcot_min_maps.png", "capacity_map.png"],
                "continuation": ["branch.csv", "branch.npz", "bifurcation.png", "branch_moduli.png",
                                 "branch_multipliers.png"],
                "co_design": ["table.csv", "co_design_tcot.png", "co_design_tcot.svg"],
                "robustness": ["robustness_margins.png", "robustness_margins.svg", "first_passage.png"]}
    for name in expected[result["kind"]] + ["report.md", "report.html"]:
        assert (folder / name).exists(), name
    report = (folder / "report.md").read_text()
    assert all(f"{'pass' if c['passed'] else 'FAIL'}: {c['name']}" in report for c in result["checks"])


def test_the_quick_form_goes_to_its_own_folder_and_its_mistakes_are_reported_at_the_quick_line(capsys, tmp_path,
                                                                                               monkeypatch):
    monkeypatch.chdir(tmp_path)
    problem = tmp_path / "light.yaml"
    problem.write_text("kind: natural_frequency\npayloads: [0, 100]\nquick:\n  payloads: [0]\n")
    assert run(capsys, "solve", str(problem), "--quick")[0] == 0
    assert (tmp_path / "results" / "light_quick" / "table.csv").read_text().count("\n") == 2
    problem.write_text("kind: natural_frequency\npayloads: [0, 100]\nquick:\n  payloads: [-1]\n")
    code, _, err = run(capsys, "validate", str(problem))
    assert code == 2
    assert err.strip().startswith(f"cargo-opt: error: {problem}:4: payloads[0]: expected a number in [0, inf) kg")
    assert err.strip().endswith("(in the quick form)")
    problem.write_text("kind: simulation\npayload: 100\namplitude: 18\nfrequency: 2.6\nprotocol: {analysed: 25}\n"
                       "quick:\n  protocol: {cycles: 8}\n")
    code, _, err = run(capsys, "validate", str(problem))
    assert code == 2 and f"{problem}:5: protocol.analysed: expected at most cycles = 8, got 25" in err
    problem.write_text("kind: natural_frequency\npayloads: [0]\nquick:\n  kind: simulation\n")
    assert "quick.kind: the quick form cannot change this key" in run(capsys, "validate", str(problem))[2]
    problem.write_text("kind: natural_frequency\npayloads: [0]\n")
    code, _, err = run(capsys, "solve", str(problem), "--quick")
    assert code == 2 and "has no quick section" in err


def test_resume_and_executor_options_apply_only_to_sweeps(capsys):
    code, _, err = run(capsys, "solve", str(PROBLEM), "--resume")
    assert code == 2 and "--resume applies to the kinds that log their progress (running_map" in err
    code, _, err = run(capsys, "solve", str(PROBLEM), "--workers", "2")
    assert code == 2 and "apply to sweep kinds, not to natural_frequency" in err


def test_the_exit_codes_lock_and_limits_are_documented_in_docs_cli():
    from cargo_opt.problems import limits
    from cargo_opt.problems.folder_lock import LOCK_NAME

    text = (REPO / "docs" / "cli.md").read_text()
    for code, meaning in MEANINGS.items():
        assert f"| {int(code)} | {meaning} |" in text
    assert LOCK_NAME in text and f"{limits.MAX_SAMPLES:,}" in text and f"{limits.MAX_DURATION:g} s" in text
    assert f"1 to {limits.MAX_WORKERS}" in text and f"1 to {limits.MAX_NODES}" in text


LOADED = """
import contextlib, io, sys
from cargo_opt.cli import main
with contextlib.redirect_stdout(io.StringIO()):
    try:
        main(sys.argv[1:])
    except SystemExit:
        pass
print(" ".join(sorted(m for m in ("casadi", "numpy", "scipy", "matplotlib", "yaml", "tqdm") if m in sys.modules)))
"""


@pytest.mark.parametrize("argv, loaded", [
    (["--help"], ""),
    (["simulate", "--payload", "100", "--amplitude", "18", "--frequency", "2.62", "--cycles", "2"], "casadi numpy"),
])
def test_the_command_line_imports_only_what_the_command_needs(argv, loaded):
    """The start-up budget (benchmarks/bench_startup.py): --help loads no library, simulate neither SciPy nor
    matplotlib nor the problem-file layer (once a warm simulate's cache holds its compiled libraries)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    for _ in range(2):  # the first run may compile the simulator's library (which needs SciPy's tableau)
        result = subprocess.run([sys.executable, "-c", LOADED, *argv], env=env, capture_output=True, text=True,
                                timeout=300)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == loaded


BUILT = """
import json, sys
from cargo_opt.models.cargo.commands import OPTION_KEYS
from cargo_opt.problems.loader import command_problem
kind, data = sys.argv[1], json.loads(sys.argv[2])
problem = command_problem(f"cargo-opt {kind}", kind, data, OPTION_KEYS)
holds = lambda validated, given: (all(holds(validated[k], v) for k, v in given.items()) if isinstance(given, dict)
                                  else validated == given)
assert problem.kind.name == kind and holds(problem.data, data)
ours = [m for m in sys.modules if m.startswith("cargo_opt.")]
print(" ".join(sorted(m for m in ("scipy", "matplotlib", "yaml", "tqdm") if m in sys.modules)))
print(" ".join(sorted(m for m in ours if m.endswith("_solve") or "figures" in m or ".pages" in m or "kinds." in m)))
"""
KINDS = "cargo_opt.models.cargo.kinds."
#: The keys every minimum-TCOT kind (and the design kinds, which take its sections) loads.
MIN_TCOT_KEYS = [KINDS + "keys", KINDS + "min_tcot", KINDS + "scenario_keys"]


@pytest.mark.parametrize("kind, data, loaded", [
    ("simulation", {"payload": 100, "amplitude": 18, "frequency": 2.62, "protocol": {"cycles": 4, "analysed": 2}},
     [KINDS + "keys", KINDS + "simulation"]),
    ("min_tcot", {"payload": 100, "optimisation": {"scenarios": {"friction_coefficient": [0.25, 0.31]}}},
     MIN_TCOT_KEYS),
    ("co_design", {"payloads": [50, 100], "objective": "max", "robustness": {"payloads": [100]},
                   "optimisation": {"scenarios": {"friction_coefficient": [0.25, 0.31]}}},
     [KINDS + "co_design", KINDS + "design_robustness_keys", *MIN_TCOT_KEYS]),
    ("design_study", {"payloads": [0, 100], "grid": {"foot_radius": [0.3, 0.4]}, "robustness": {"payloads": [100]}},
     [KINDS + "design_robustness_keys", KINDS + "design_study", *MIN_TCOT_KEYS]),
])
def test_building_a_problem_imports_its_kinds_keys_not_what_solves_or_draws(kind, data, loaded):
    """A problem built in memory (as ``cargo-opt simulate`` builds its ``simulation`` problem) and validated by its
    kind's schema and checks loads the kind's entry and keys and the shared keys they take, no other kind, and
    nothing that solves (no ``<kind>_solve`` module, no optimiser needing SciPy), writes figures or reads YAML."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    result = subprocess.run([sys.executable, "-c", BUILT, kind, json.dumps(data)], env=env, capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    libraries, kinds = result.stdout.split("\n")[:2]
    assert libraries == ""
    assert kinds.split() == sorted(loaded)


@pytest.mark.parametrize("words, key", [
    (["\x850", "--payload", "100"], "unrecognized arguments"),
    (["--payload", "x\u2028"], "argument --payload"),
    (["--payload", "\x1b[2J"], "argument --payload"),
])
def test_an_error_about_a_word_with_a_line_break_or_control_character_stays_one_line(capsys, words, key):
    """A line separator typed by the user (U+0085, U+2028) or a control sequence is shown escaped."""
    with pytest.raises(SystemExit) as exit:
        main(["simulate", *words, "--amplitude", "18", "--frequency", "2.6"])
    assert exit.value.code == 2
    err = capsys.readouterr().err
    last = err.strip().splitlines()[-1]
    assert last.startswith("cargo-opt") and "error: " + key in last, err
    assert not any(w in err for w in words if not w.isprintable())


def test_unknown_sensitivity_parameters_are_refused_before_any_model_is_built(capsys):
    with pytest.raises(SystemExit) as exit:
        main(["min-tcot", "--payload", "100", "--sensitivities", "spring_stiffness,bogus"])
    assert exit.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("cargo-opt min-tcot: error: argument --sensitivities: expected comma-separated names among")
