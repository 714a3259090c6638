"""The ``orbit`` and ``floquet`` problem kinds and ``cargo-opt orbit``: what they write, and that it is right.

* The quick forms of the shipped problems (the gait at 100 kg, 30 N m,
  2.6 Hz) write the orbit, its multipliers and report; the written orbit
  closes on itself up to the forward shift, its derived columns obey their
  closed forms, its multipliers are the reference gait's, and every
  eigenvector in result.json satisfies M v = μ v.
* The floquet checks are real: with bounds the numbers cannot meet, or a
  simulation too short to converge, they fail and say by how much.
* A failed solve (no running gait at 5 N m; a solver stopped after one
  iteration) writes what it has, names its status and exits 1.
* Mistakes in the kinds' sections are one message with file, line and key.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import result_of
from cargo_opt.cli import main
from cargo_opt.exit_codes import ExitCode

REPO = Path(__file__).resolve().parents[1]
ORBIT_PROBLEM = REPO / "problems" / "orbit_100kg.yaml"
FLOQUET_PROBLEM = REPO / "problems" / "floquet_100kg.yaml"
#: The reference gait (README): its non-trivial, non-zero multipliers and TCOT.
REFERENCE_MULTIPLIERS = [0.2386 + 0.7636j, 0.2386 - 0.7636j, 0.660, 0.222]
REFERENCE_TCOT = 0.2018


def run(capsys, *argv):
    """main(argv) in-process: (exit code, stdout, stderr)."""
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def solve_quick(problem: Path, out: Path) -> tuple[int, str, str]:
    """``cargo-opt solve PROBLEM --quick --out OUT`` in-process, outside pytest's capture."""
    import contextlib
    import io

    stdout, stderr = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(stdout), contextlib.redirect_stderr(stderr):
        code = main(["solve", str(problem), "--quick", "--out", str(out)])
    return code, stdout.getvalue(), stderr.getvalue()


def nontrivial_values(records) -> np.ndarray:
    return np.array([r["real"] + 1j * r["imag"] for r in records if r["kind"] == "nontrivial"])


def solved(tmp_path_factory, problem: Path) -> tuple[Path, str, dict]:
    """The folder, printed summary and result.json of a problem's quick form (solved successfully)."""
    out = tmp_path_factory.mktemp(problem.stem)
    code, stdout, _ = solve_quick(problem, out)
    assert code == 0, stdout
    return out, stdout, result_of(out / "result.json")


@pytest.fixture(scope="module")
def orbit_out(tmp_path_factory):
    return solved(tmp_path_factory, ORBIT_PROBLEM)


@pytest.fixture(scope="module")
def floquet_out(tmp_path_factory):
    return solved(tmp_path_factory, FLOQUET_PROBLEM)


# --------------------------------------------------------------------------- the orbit kind


def test_orbit_kind_writes_the_gait_its_multipliers_and_report(orbit_out):
    out, stdout, result = orbit_out
    for name in ("result.json", "orbit.csv", "orbit.npz", "orbit.png", "orbit.svg", "multipliers.png",
                 "multipliers.svg", "report.md"):
        assert (out / name).stat().st_size > 0, name
    assert (out / "orbit.png").read_bytes().startswith(b"\x89PNG")
    assert result["kind"] == "orbit" and result["status"] == "converged"
    assert result["residual"] <= result["max_residual"] == 1e-10
    assert result["solver"] == "newton" and result["iterations"] >= 1 and result["solver_status"]
    assert result["sequence"]["modes"] == ["roll", "slip_forward", "flight", "slip_forward", "roll"]
    assert [e["kind"] for e in result["sequence"]["events"]] == ["slip_onset_forward", "liftoff", "touchdown",
                                                                  "roll_onset"]
    times = [e["time"] for e in result["sequence"]["events"]]
    assert result["t_section"] < times[0] and np.all(np.diff(times) > 0)
    assert times[-1] < result["t_section"] + result["period"]
    assert result["period"] == pytest.approx(1 / 2.6, abs=1e-12)
    # the multipliers: one trivial 1 (x_C), the reference gait's four, three zeros of the plastic impact
    kinds = [m["kind"] for m in result["multipliers"]]
    assert kinds.count("trivial (translation x_C)") == 1 and kinds.count("zero") == 3
    values = nontrivial_values(result["multipliers"])
    assert np.sort_complex(values) == pytest.approx(np.sort_complex(REFERENCE_MULTIPLIERS), abs=1e-3)
    assert all(m["modulus"] == pytest.approx(abs(m["real"] + 1j * m["imag"])) for m in result["multipliers"])
    assert result["stable"] is True and result["spectral_radius"] == pytest.approx(np.abs(values).max())
    assert result["margin"] == pytest.approx(1 - result["spectral_radius"])
    assert result["metrics"]["tcot"] == pytest.approx(REFERENCE_TCOT, abs=1e-4)
    assert result["metrics"]["speed"] == pytest.approx(result["shift"][0] / result["period"])
    assert result["units"]["metrics"]["speed"] == "m/s"
    assert [c["passed"] for c in result["checks"]] == [True, True]
    report = (out / "report.md").read_text()
    assert "**All 2 checks passed.**" in report
    assert "Stability (information, not a check): stable: spectral radius 0.79" in report
    assert "![orbit.png](orbit.png)" in report and "![multipliers.png](multipliers.png)" in report
    assert "max_hip_deflection = 0.28" in report and "within the limit 0.52" in report
    assert "stable: spectral radius" in stdout and "trivial (translation x_C)" in stdout


def test_the_written_orbit_closes_and_its_columns_obey_their_closed_forms(cargo, orbit_out):
    out, _, result = orbit_out
    with open(out / "orbit.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    t = np.array([float(r["t_s"]) for r in rows])
    assert t[0] == pytest.approx(result["t_section"]) and t[-1] == pytest.approx(t[0] + result["period"], abs=1e-12)
    assert np.all(np.diff(t) >= 0)
    column = {name: np.array([float(r[name]) for r in rows]) for name in rows[0] if name not in ("t_s", "mode")}
    states = ["x_C_m", "y_C_m", "theta2_rad", "theta1_rad", "dx_C_m_per_s", "dy_C_m_per_s", "dtheta2_rad_per_s",
              "dtheta1_rad_per_s"]
    first, last = np.array([column[s][0] for s in states]), np.array([column[s][-1] for s in states])
    assert last[0] - first[0] == pytest.approx(result["shift"][0], abs=1e-9)  # forward shift along x_C
    np.testing.assert_allclose(last[1:], first[1:], atol=1e-8)  # periodic in everything else
    radius = result["parameters"]["foot_radius"]
    np.testing.assert_allclose(column["foot_clearance_m"], column["y_C_m"] - radius, atol=1e-12)
    modes = np.array([r["mode"] for r in rows])
    sampled, apex = column["foot_clearance_m"][modes == "flight"].max(), result["metrics"]["hop_height"]
    assert sampled <= apex + 1e-12 and apex - sampled < 1e-5  # the hop height is the apex between two samples
    assert np.abs(column["foot_clearance_m"][modes != "flight"]).max() < 1e-9
    stiffness = result["parameters"]["spring_stiffness"]
    np.testing.assert_allclose(column["spring_torque_Nm"], -stiffness * column["hip_deflection_rad"], atol=1e-9)
    np.testing.assert_allclose(column["motor_speed_rad_per_s"], cargo.parameters.gear_ratio * column[
        "hip_rate_rad_per_s"], rtol=1e-12)
    assert np.abs(column["hip_deflection_rad"]).max() == pytest.approx(result["metrics"]["max_hip_deflection"])
    arrays = np.load(out / "orbit.npz")
    np.testing.assert_array_equal(arrays["t"], t)
    assert list(arrays["mode"]) == list(modes)
    assert list(arrays["event_kinds"]) == [e["kind"] for e in result["sequence"]["events"]]
    for k, index in enumerate(arrays["event_index"]):  # pre-reset sample of each event, in the mode before it
        assert arrays["t"][index] == pytest.approx(arrays["event_times"][k], abs=1e-12)
        assert arrays["mode"][index] == result["sequence"]["modes"][k]
        assert arrays["mode"][index + 1] == result["sequence"]["modes"][k + 1]


@pytest.mark.heavy
def test_a_fourier_torque_reaches_the_orbit_and_its_files(capsys, tmp_path, orbit_out):
    """With a second harmonic the written hip torque is the Fourier series, and the gait changes."""
    problem = tmp_path / "fourier.yaml"
    problem.write_text("kind: orbit\nmodel: {name: cargo, parameters: {payload_mass: 100, amplitude: 30, "
                       "frequency: 2.6, cos_2: 3.0}}\n"
                       "start: {protocol: {cycles: 30, analysed: 15}}\noutputs: {formats: [png]}\n")
    code, _, _ = run(capsys, "solve", problem, "--out", tmp_path / "out")
    assert code == 0
    result = result_of(tmp_path / "out" / "result.json")
    assert result["status"] == "converged"
    assert {k: result["parameters"][k] for k in ("sin_1", "cos_1", "sin_2", "cos_2")} == {
        "sin_1": 30.0, "cos_1": 0.0, "sin_2": 0.0, "cos_2": 3.0}
    arrays = np.load(tmp_path / "out" / "orbit.npz")
    phase = 2 * np.pi * 2.6 * arrays["t"]
    np.testing.assert_allclose(arrays["hip_torque"], 30 * np.sin(phase) + 3 * np.cos(2 * phase), atol=1e-9)
    sine = orbit_out[2]["metrics"]["tcot"]
    assert abs(result["metrics"]["tcot"] - sine) > 1e-3  # 3 N m of second harmonic is not nothing


# --------------------------------------------------------------------------- the floquet kind


def test_floquet_kind_runs_the_checks_of_the_issue(floquet_out):
    out, stdout, result = floquet_out
    for name in ("floquet.npz", "multipliers.png", "convergence.png", "orbit.csv", "report.md"):
        assert (out / name).stat().st_size > 0, name
    checks = {c["name"]: c for c in result["checks"]}
    assert len(checks) == 7 and all(c["passed"] for c in checks.values()), checks
    floquet = result["floquet"]
    assert floquet["finite_differences"]["matrix_error"] <= 1e-5
    assert floquet["finite_differences"]["multiplier_distance"] <= 1e-5
    assert floquet["finite_differences"]["problems"] == []
    assert floquet["sections"]["offsets"] == [0.5] and floquet["sections"]["max_distance"] <= 1e-8
    moved = floquet["sections"]["results"][0]
    assert moved["status"] == "converged"
    assert moved["t_section"] == pytest.approx(result["t_section"] + 0.5 * result["period"])
    long = floquet["long_simulation"]
    assert long["cycles"] == 80 and long["distance"] <= 1e-6 and long["tcot_error"] <= 1e-6
    assert long["tcot_orbit"] == result["metrics"]["tcot"]
    assert long["rate"] == pytest.approx(result["spectral_radius"], abs=0.05)  # the approach goes like ρⁿ
    assert "pass: a long simulation from standstill converges" in stdout


def test_floquet_eigenvectors_in_result_json_satisfy_the_eigen_equation(floquet_out):
    out, _, result = floquet_out
    floquet = result["floquet"]
    monodromy = np.array(floquet["monodromy"])
    assert monodromy.shape == (8, 8) and floquet["state_names"][0] == "x_C"
    for record in floquet["multipliers"]:
        mu = record["real"] + 1j * record["imag"]
        vector = np.array(record["eigenvector"]["real"]) + 1j * np.array(record["eigenvector"]["imag"])
        np.testing.assert_allclose(monodromy @ vector, mu * vector, atol=1e-9 * np.abs(monodromy).max())
    arrays = np.load(out / "floquet.npz")
    np.testing.assert_array_equal(arrays["monodromy"], monodromy)
    np.testing.assert_allclose(arrays["nontrivial"], np.linalg.eigvals(arrays["poincare_jacobian"])[
        np.argsort(-np.abs(np.linalg.eigvals(arrays["poincare_jacobian"])), kind="stable")], atol=1e-12)
    assert np.abs(arrays["fd_jacobian"] - monodromy).max() <= 1e-5 * np.abs(monodromy).max()
    assert arrays["section_multipliers"].shape == (1, 7)


def test_the_floquet_checks_fail_when_their_bounds_cannot_be_met(capsys, tmp_path):
    problem = tmp_path / "strict.yaml"
    problem.write_text("kind: floquet\nmodel: "
                       "{name: cargo, parameters: {payload_mass: 100, amplitude: 30, frequency: 2.6}}\n"
                       "finite_differences: {bound: 1.0e-12}\nsections: {offsets: [0.5], bound: 1.0e-15}\n"
                       "long_simulation: {cycles: 20}\noutputs: {formats: [png]}\n")
    code, out, err = run(capsys, "solve", problem, "--out", tmp_path / "out")
    assert code == ExitCode.SOLVE_FAILED  # the orbit was found, but checks failed: every file is still written
    assert "5 of 7 checks FAILED" in err
    result = result_of(tmp_path / "out" / "result.json")
    passed = {c["name"].split(" (")[0]: c["passed"] for c in result["checks"]}
    assert list(passed.values()) == [True, True, False, False, False, False, False]
    failed = [c for c in result["checks"] if not c["passed"]]
    assert "max |M − M_fd| / max |M| = " in failed[0]["detail"]
    assert "after 20 torque cycles" in failed[3]["detail"] and "more cycles would get closer" in failed[3]["detail"]
    assert result["floquet"]["long_simulation"]["distance"] > 1e-6
    assert result["floquet"]["long_simulation"]["tcot_error"] > 1e-6
    assert "**5 of 7 checks FAILED:**" in (tmp_path / "out" / "report.md").read_text()
    assert out.count("FAIL: ") == 5


def test_plot_multipliers_draws_many_labelled_sets(tmp_path):
    """A branch of twelve points (continuation's use): one colour per point, trivial and zero ones apart."""
    from cargo_opt.report.orbit_figures import MultiplierSet, plot_multipliers

    sets = [MultiplierSet(f"A = {a} N m", np.array([1.0, 0.6 * np.exp(1j * a / 10), 0.6 * np.exp(-1j * a / 10), 0.0]),
                          trivial=(0,), zero=(3,)) for a in range(12)]
    sets.append(MultiplierSet.nontrivial("finite differences", np.array([0.5, 1.2, 1e-12]), zero_count=1))
    paths = plot_multipliers(sets, tmp_path / "branch", ["png", "svg"], "a branch")
    assert [p.name for p in paths] == ["branch.png", "branch.svg"]
    assert paths[0].read_bytes().startswith(b"\x89PNG") and b"unit circle" in paths[1].read_bytes()
    assert sets[-1].zero == (2,)


# --------------------------------------------------------------------------- failures


def test_no_running_gait_is_a_clear_status_and_exit_code_1(capsys, tmp_path):
    problem = tmp_path / "weak.yaml"
    problem.write_text(ORBIT_PROBLEM.read_text().replace("amplitude: 30", "amplitude: 5"))
    code, out, err = run(capsys, "solve", problem, "--out", tmp_path / "out")
    assert code == ExitCode.SOLVE_FAILED
    assert err.strip().startswith("cargo-opt: solve failed: no periodic orbit: not_running: ")
    result = result_of(tmp_path / "out" / "result.json")
    assert result["status"] == "not_running" and result["residual"] is None and result["multipliers"] == []
    assert result["checks"] == [{"name": "the protocol run settles into running (it supplies the guess)",
                                 "passed": False, "detail": result["message"]}]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["report.html", "report.md", "result.json"]
    assert "wrote " in out


def test_a_solver_that_stops_early_writes_what_it_has_and_exits_1(capsys, tmp_path):
    problem = tmp_path / "stopped.yaml"
    problem.write_text("kind: orbit\nmodel: "
                       "{name: cargo, parameters: {payload_mass: 100, amplitude: 30, frequency: 2.6}}\n"
                       "shooting: {max_iterations: 1, max_residual: 1.0e-13}\noutputs: {formats: [png]}\n")
    code, _, err = run(capsys, "solve", problem, "--out", tmp_path / "out")
    assert code == ExitCode.SOLVE_FAILED and "no periodic orbit: not_converged: newton stopped (" in err
    result = result_of(tmp_path / "out" / "result.json")
    assert result["status"] == "not_converged" and result["iterations"] == 1
    assert result["residual"] > result["max_residual"]
    assert result["checks"][0]["passed"] is False and result["multipliers"] == []
    assert (tmp_path / "out" / "orbit.csv").exists() and (tmp_path / "out" / "orbit.png").exists()
    assert not (tmp_path / "out" / "multipliers.png").exists()


# --------------------------------------------------------------------------- cargo-opt orbit


def test_cli_orbit_json_has_the_documented_keys(capsys):
    code, out, _ = run(capsys, "orbit", "--payload", 100, "--amplitude", 30, "--frequency", 2.6, "--json")
    assert code == 0
    record = json.loads(out)
    assert {"status", "residual", "multipliers", "stable", "spectral_radius", "tcot", "speed", "period",
            "sequence"} <= set(record)
    assert record["status"] == "converged" and record["residual"] <= 1e-10 and record["stable"] is True
    assert all(set(m) >= {"real", "imag", "modulus"} for m in record["multipliers"]) and len(record["multipliers"]) == 8
    assert record["tcot"] == pytest.approx(REFERENCE_TCOT, abs=1e-4)
    assert record["speed"] == record["metrics"]["speed"] and record["period"] == pytest.approx(1 / 2.6)
    assert record["sequence"]["modes"][0] == record["sequence"]["modes"][-1]


def test_cli_orbit_with_nodes_gives_the_same_multipliers(capsys):
    code, out, _ = run(capsys, "orbit", "--payload", 100, "--amplitude", 30, "--frequency", 2.6, "--nodes", 3,
                       "--json")
    assert code == 0
    values = nontrivial_values(json.loads(out)["multipliers"])
    assert np.sort_complex(values) == pytest.approx(np.sort_complex(REFERENCE_MULTIPLIERS), abs=1e-3)


def test_cli_orbit_without_a_gait_exits_1_with_the_reason(capsys):
    code, out, err = run(capsys, "orbit", "--payload", 100, "--amplitude", 5, "--frequency", 2.6, "--json")
    assert code == ExitCode.SOLVE_FAILED
    record = json.loads(out)
    assert record["status"] == "not_running" and record["multipliers"] == [] and record["stable"] is None
    assert err.strip() == f"cargo-opt: orbit failed: not_running: {record['message']}"


def test_cli_orbit_help_has_an_example(capsys):
    with pytest.raises(SystemExit):
        main(["orbit", "--help"])
    assert "cargo-opt orbit --payload 100 --amplitude 30 --frequency 2.6" in capsys.readouterr().out


# --------------------------------------------------------------------------- mistakes


#: A problem whose model parameters are a block, so that a case may add parameters (indented) or keys.
MISTAKE_HEAD = "kind: {kind}\nmodel:\n  name: cargo\n  parameters:\n    payload_mass: 100\n    amplitude: 30\n" \
               "    frequency: 2.6\n"


@pytest.mark.parametrize("kind, text, line, key, expected", [
    ("orbit", "shooting:\n  solver: newtn\n", 9, "shooting.solver", "did you mean 'newton'"),
    ("orbit", "shooting: {nodes: 0}\n", 8, "shooting.nodes", "expected an integer in [1, 100]"),
    ("orbit", "kind_of_check: 1\n", 8, "kind_of_check", "unknown key"),
    ("orbit", "    sin_1: 2\n", 8, "model.parameters.sin_1", "sin_1 is the amplitude"),
    ("orbit", "    cos_11: 2\n", 8, "model.parameters.cos_11", "harmonics up to k = 10"),
    ("orbit", "    cos_2: big\n", 8, "model.parameters.cos_2", "expected a number"),
    ("orbit", "    payload: 100\n", 8, "model.parameters.payload", "did you mean 'payload_mass'"),
    ("floquet", "finite_differences:\n  enabled: 1\n", 9, "finite_differences.enabled", "expected true or false"),
    ("floquet", "sections: {offsets: [0.5, 1.0]}\n", 8, "sections.offsets[1]", "[0, 1)"),
    ("floquet", "long_simulation: {cycles: 1}\n", 8, "long_simulation.cycles", "[2, 100000]"),
])
def test_mistakes_are_one_message_at_their_line(capsys, tmp_path, kind, text, line, key, expected):
    problem = tmp_path / "bad.yaml"
    problem.write_text(MISTAKE_HEAD.format(kind=kind) + text)
    code, _, err = run(capsys, "validate", problem)
    assert code == 2
    assert err.strip().startswith(f"cargo-opt: error: {problem}:{line}: {key}: ") and expected in err, err


def test_the_shipped_files_validate(capsys):
    code, out, _ = run(capsys, "validate", ORBIT_PROBLEM, FLOQUET_PROBLEM)
    assert code == 0 and "ok (kind orbit)" in out and "ok (kind floquet)" in out
