"""The running map: the paper's grid, the assembled arrays and summary, resume through the CLI, dask.

Real protocol runs use tiny grids and ``Protocol(cycles=8, analysed=4)``
(about 0.15 s a run); the summary logic is checked on hand-made records.
"""

import csv
import json
import math

import numpy as np
import pytest

from cargo_opt.models.cargo.kinds.running_map_solve import RunningMapRecord
from cargo_opt.models.cargo.paper import protocol
from cargo_opt.models.cargo.paper.protocol import CLASSES, Protocol
from cargo_opt.models.cargo.paper.running_map import (MapGrid, RunningMap, centred_frequencies, paper_grid, run_point,
                                            running_map, sweep_context)
from cargo_opt.analysis.sweep import Executor, SweepResult
from cargo_opt.cli import main
from cargo_opt.models.cargo import CargoParameters
from cargo_opt.problems import ProblemError, load_problem
from cargo_opt.models.cargo.kinds.running_map_solve import map_grid

QUICK = Protocol(cycles=8, analysed=4)
NATURAL = {"eq17": 2.6325, "eq17_with_motor": 2.572, "linearised": 2.601}


def test_the_paper_grid_is_eqs_18_and_19_around_eq17():
    grid = paper_grid(CargoParameters(), 100.0)
    assert grid.amplitudes == tuple(float(a) for a in range(56))
    assert len(grid.frequencies) == 21
    assert grid.frequencies[10] == pytest.approx(2.6325, abs=1e-4)  # Eq. 17 without motor inertia at 100 kg
    assert grid.frequencies[0] == pytest.approx(grid.frequencies[10] - 1.0)
    assert np.allclose(np.diff(grid.frequencies), 0.1)
    with_motor = paper_grid(CargoParameters(), 100.0, centre="eq17_with_motor")
    assert with_motor.frequencies[10] == pytest.approx(2.572, abs=1e-3)
    assert centred_frequencies(2.0, 0.25, 0.1) == (1.8, 1.9, 2.0, 2.1, 2.2)


def _record(amplitude, frequency, classification, **metrics):
    point = {"amplitude": amplitude, "frequency": frequency}
    result = {"payload_mass": 100.0, **point, "classification": classification, "reason": "made up",
              "tcot": None, "speed": 0.0, **metrics, "wall_time": 0.1}
    return {"key": "", "point": point, "status": "ok", "result": result, "error": None, "wall_time": 0.1}


def _synthetic_map():
    """3 amplitudes x 3 frequencies with a successful cone opening towards high A."""
    grid = MapGrid((10.0, 20.0, 30.0), (2.5, 2.6, 2.7))
    ok = "successful_running"
    records = [
        _record(10, 2.5, "in_place_swinging"), _record(10, 2.6, "unsteady_running"), _record(10, 2.7, "sliding"),
        _record(20, 2.5, "sliding"), _record(20, 2.6, ok, tcot=0.16, speed=0.15), _record(20, 2.7, ok, tcot=0.15,
                                                                                          speed=0.16),
        _record(30, 2.5, ok, tcot=0.18, speed=0.30), _record(30, 2.6, ok, tcot=0.17, speed=0.25),
        {"key": "", "point": {"amplitude": 30.0, "frequency": 2.7}, "status": "failed", "result": None,
         "error": "RuntimeError: boom", "wall_time": 0.0},
    ]
    sweep = SweepResult(points=grid.points(), records=records, computed=9, reused=0, wall_time=1.0)
    return RunningMap(100.0, grid, QUICK, NATURAL, NATURAL["eq17"], sweep)


def test_the_assembled_map_has_arrays_over_a_and_f_and_the_papers_numbers():
    m = _synthetic_map()
    assert m.classification.shape == (3, 3)
    assert m.classification[2, 2] == "failed" and m.reason[2, 2] == "error: RuntimeError: boom"
    assert np.isnan(m.metric("tcot")[0, 0]) and np.isnan(m.metric("tcot")[2, 2])
    assert m.metric("speed")[2, 0] == 0.30
    summary = m.summary()
    assert summary["classes"] == {"successful_running": 4, "in_place_swinging": 1, "sliding": 2,
                                  "unsteady_running": 1, "limits_exceeded": 0, "failed": 1}
    assert set(summary["classes"]) == set(CLASSES)
    assert summary["tcot_min"] == {"value": 0.15, "amplitude": 20.0, "frequency": 2.7}
    assert summary["speed_min"] == {"value": 0.15, "amplitude": 20.0, "frequency": 2.6}
    assert summary["speed_max"] == {"value": 0.30, "amplitude": 30.0, "frequency": 2.5}
    assert summary["tcot_min_per_amplitude"] == [{"amplitude": 20.0, "frequency": 2.7, "value": 0.15},
                                                 {"amplitude": 30.0, "frequency": 2.6, "value": 0.17}]
    assert [p["frequency"] for p in summary["speed_max_per_amplitude"]] == [2.7, 2.5]
    tip = summary["tip"]
    assert tip["amplitude"] == 20.0 and tip["frequencies"] == [2.6, 2.7]
    assert tip["offset_from"]["eq17"] == pytest.approx(2.65 - 2.6325)
    headers, rows = m.rows()
    assert headers[:5] == ["payload_mass", "amplitude", "frequency", "classification", "reason"]
    assert "wall_time" not in headers and "tcot" in headers
    assert rows[8][3] == "failed"


def test_a_map_without_successful_runs_has_an_empty_summary_not_an_error():
    m = _synthetic_map()
    for record in m.sweep.records:
        if record["result"]:
            record["result"]["classification"] = "sliding"
    summary = m.summary()
    assert summary["tcot_min"] is None and summary["tip"] is None and summary["speed_max_per_amplitude"] == []


def test_the_worker_runs_the_protocol_from_plain_data():
    context = json.loads(json.dumps(sweep_context(CargoParameters(), 100.0, QUICK)))
    result = run_point(context, {"amplitude": 18.0, "frequency": 2.62})
    assert result["classification"] in CLASSES and result["amplitude"] == 18.0 and "tcot" in result


MAP_PROBLEM = """\
kind: running_map
payload: 100
grid:
  amplitudes: [16, 18]
  frequencies: [2.52, 2.62]
protocol: {cycles: 8, analysed: 4}
execution: {workers: 1}
outputs: {formats: [png]}
"""


def _files(directory):
    return {name: (directory / name).read_bytes() for name in ("map.csv", "map.npz")}


def test_a_map_stopped_halfway_resumes_with_only_the_missing_runs_and_the_same_files(tmp_path, monkeypatch, capsys):
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP_PROBLEM)
    assert main(["solve", str(problem), "--out", str(tmp_path / "whole")]) == 0
    whole = tmp_path / "whole"
    capsys.readouterr()

    calls = []
    real_run = protocol.run

    def counted(*args, **kwargs):
        calls.append(args[2:4])
        if len(calls) == 3 and interrupt:
            raise KeyboardInterrupt  # Ctrl-C during the third run
        return real_run(*args, **kwargs)

    monkeypatch.setattr(protocol, "run", counted)
    interrupt = True
    halves = tmp_path / "halves"
    assert main(["solve", str(problem), "--out", str(halves)]) == 130
    err = capsys.readouterr().err
    assert f"interrupted: 2 of 4 points done and saved in {halves / 'map.jsonl'}" in err
    assert f"resume with: cargo-opt solve {problem} --out {halves} --resume" in err
    assert main(["solve", str(problem), "--out", str(halves)]) == 2  # no silent restart over a log
    assert "pass --resume to continue it" in capsys.readouterr().err
    with open(halves / "map.jsonl", "a") as stream:  # and a kill tore the last line
        stream.write('{"key": "{\\"amplitude\\":18.0,')
    calls.clear()
    interrupt = False
    assert main(["solve", str(problem), "--out", str(halves), "--resume"]) == 0
    assert calls == [(18.0, 2.52), (18.0, 2.62)]
    assert "2 runs computed, 2 reused from the log" in capsys.readouterr().out
    assert _files(halves) == _files(whole)  # byte for byte: no timings in the CSV and NPZ
    summary = RunningMapRecord.from_json(halves / "result.json").summary
    assert summary == RunningMapRecord.from_json(whole / "result.json").summary


def test_the_map_writes_its_files_and_figures(tmp_path, capsys):
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP_PROBLEM.replace("formats: [png]", "formats: [png, svg]"))
    assert main(["solve", str(problem), "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "running map at 100 kg: 2 amplitudes (16-18 N m) x 2 frequencies (2.52-2.62 Hz)" in out
    assert "motion pattern" in out
    assert "tip of the successful area" in out or "no successful area" in out
    directory = tmp_path / "out"
    for name in ("map.jsonl", "map.csv", "map.npz", "result.json", "report.md", "patterns.png", "patterns.svg",
                 "tcot.png", "tcot.svg", "speed.png", "speed.svg"):
        assert (directory / name).stat().st_size > 0, name
    with open(directory / "map.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [(float(r["amplitude"]), float(r["frequency"])) for r in rows] == [(16, 2.52), (16, 2.62), (18, 2.52),
                                                                            (18, 2.62)]
    assert all(r["classification"] in CLASSES for r in rows)
    arrays = np.load(directory / "map.npz")
    assert arrays["classification"].shape == (2, 2) and list(arrays["frequency"]) == [2.52, 2.62]
    assert arrays["tcot"].dtype == float and arrays["speed"].shape == (2, 2)
    assert float(rows[3]["speed"]) == arrays["speed"][1, 1]
    result = json.loads((directory / "result.json").read_text())
    record = RunningMapRecord.from_json(result)
    assert record.grid.amplitudes == [16.0, 18.0]
    assert record.sweep == {"runs": 4, "computed": 4, "reused": 0, "failed": [], "executor": "this process",
                            "log": "map.jsonl"}
    units = result["record"]["units"]
    assert units["summary"]["speed"] == "m/s" and units["summary"]["amplitude"] == "N m"
    assert units["grid"] == {"amplitudes": "N m", "frequencies": "Hz", "centre": "Hz"}
    assert record.units() == units
    assert result["provenance"]["problem"]["data"]["protocol"]["cycles"] == 8
    assert math.isclose(record.summary["natural_frequency"]["eq17"], 2.6325, abs_tol=1e-4)
    assert (directory / "patterns.png").read_bytes().startswith(b"\x89PNG")
    assert "![patterns.png](patterns.png)" in (directory / "report.md").read_text()


def test_a_dask_local_cluster_gives_the_same_map_as_this_process(tmp_path):
    pytest.importorskip("distributed")
    grid = MapGrid((16.0, 18.0), (2.52, 2.62))
    serial = running_map(CargoParameters(), 100.0, grid, QUICK, tmp_path / "serial.jsonl", Executor(workers=1))
    dask = running_map(CargoParameters(), 100.0, grid, QUICK, tmp_path / "dask.jsonl", Executor("dask", workers=2))
    assert dask.rows() == serial.rows()
    assert dask.sweep.computed == 4


def test_grid_specs_in_problem_files(tmp_path):
    problem = tmp_path / "p.yaml"
    problem.write_text("kind: running_map\npayload: 100\n")
    grid, centre = map_grid(load_problem(problem))
    assert grid.shape == (56, 21) and centre == pytest.approx(2.6325, abs=1e-4)
    problem.write_text("kind: running_map\npayload: 50\ngrid:\n  amplitudes: {start: 10, stop: 12, step: 1}\n"
                       "  frequencies: {centre: 3.0, half_width: 0.2}\n")
    grid, centre = map_grid(load_problem(problem))
    assert grid.amplitudes == (10.0, 11.0, 12.0) and grid.frequencies == (2.8, 2.9, 3.0, 3.1, 3.2) and centre == 3.0
    problem.write_text("kind: running_map\npayload: 50\ngrid:\n  amplitudes: [20, 10, 20]\n"
                       "  frequencies: {start: 2.0, stop: 2.2, step: 0.1}\n")
    grid, centre = map_grid(load_problem(problem))
    assert grid.amplitudes == (10.0, 20.0) and grid.frequencies == (2.0, 2.1, 2.2) and centre is None
    problem.write_text("kind: running_map\npayload: 50\ngrid:\n  amplitudes: [1]\n  frequencies: {centre: fnat}\n")
    with pytest.raises(ProblemError, match=r"p.yaml:5: grid.frequencies.centre: expected one of: eq17, "):
        load_problem(problem)
    problem.write_text("kind: running_map\npayload: 50\nexecution: {address: tcp://127.0.0.1:8786}\n")
    with pytest.raises(ProblemError, match=r"p.yaml:3: execution.address: an address is only used by"):
        load_problem(problem)
