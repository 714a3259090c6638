"""The sweep engine: point order, the JSON-lines log, resume, torn lines, failed points, executors, Ctrl-C.

Toy workers (module level, so that they pickle by name) stand in for the
Cargo runs; the running map's own tests run the real worker.
"""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from cargo_opt.analysis.sweep import Executor, SweepInterrupted, run_sweep
from cargo_opt.analysis.sweep_log import SweepLogError, point_key, read_log

POINTS = [{"x": x, "label": f"p{x}"} for x in range(8)]
CONTEXT = {"scale": 3.0}
CALLS = []
INTERRUPT_AT = None  # Ctrl-C arrives while this point's x is being computed


def square(context, point):
    """A toy worker: a result with a NaN (logged as null) and a failure at x = 5."""
    if point["x"] == INTERRUPT_AT:
        raise KeyboardInterrupt
    CALLS.append(point["x"])
    if point["x"] == 5:
        raise ValueError("five is not allowed")
    return {"y": context["scale"] * point["x"] ** 2, "undefined": float("nan")}


def without_times(records):
    """The records without what a rerun does not reproduce: their wall times and their processes' peak memory."""
    return [{k: v for k, v in r.items() if k not in ("wall_time", "peak_rss_mb")} for r in records]


@pytest.fixture(autouse=True)
def no_calls_yet():
    CALLS.clear()


def test_records_come_in_point_order_with_results_failures_and_one_log_line_each(tmp_path):
    log = tmp_path / "sweep.jsonl"
    result = run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    assert [r["point"] for r in result.records] == POINTS
    assert [r["key"] for r in result.records] == [point_key(p) for p in POINTS]
    assert result.records[2]["result"] == {"y": 12.0, "undefined": None}  # NaN is stored as null
    failed = result.records[5]
    assert failed["status"] == "failed" and failed["result"] is None
    assert failed["error"] == "ValueError: five is not allowed"
    assert [r["point"] for r in result.failed] == [POINTS[5]]
    assert (result.computed, result.reused) == (8, 0)
    lines = log.read_text().splitlines()
    assert json.loads(lines[0]) == {"sweep": "test_sweep:square", "context": CONTEXT, "backend": "compiled"}
    assert len(lines) == 1 + len(POINTS)


def test_each_record_carries_its_process_peak_memory_and_a_log_of_before_it_resumes(tmp_path):
    log = tmp_path / "sweep.jsonl"
    first = run_sweep(square, POINTS[:2], CONTEXT, log, Executor(workers=1))
    assert all(r["peak_rss_mb"] > 0 for r in first.records)  # this process ran them: its peak [MB]
    header, *lines = log.read_text().splitlines()
    older = [{k: v for k, v in json.loads(line).items() if k != "peak_rss_mb"} for line in lines]
    log.write_text("\n".join([header, *map(json.dumps, older)]) + "\n")  # as written before the key existed
    CALLS.clear()
    resumed = run_sweep(square, POINTS[:3], CONTEXT, log, Executor(workers=1))
    assert CALLS == [2] and (resumed.computed, resumed.reused) == (1, 2)
    assert resumed.records[:2] == older and resumed.records[2]["peak_rss_mb"] > 0


def test_an_interrupted_sweep_resumes_with_only_the_missing_points_and_the_same_result(tmp_path, monkeypatch):
    reference = run_sweep(square, POINTS, CONTEXT, tmp_path / "reference.jsonl", Executor(workers=1))
    log = tmp_path / "sweep.jsonl"
    monkeypatch.setattr(sys.modules[__name__], "INTERRUPT_AT", 4)
    with pytest.raises(SweepInterrupted, match="interrupted: 4 of 8 points done and saved in") as stop:
        run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    assert (stop.value.done, stop.value.total) == (4, 8)
    monkeypatch.undo()
    CALLS.clear()
    resumed = run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    assert CALLS == [4, 5, 6, 7]
    assert (resumed.computed, resumed.reused) == (4, 4)
    assert without_times(resumed.records) == without_times(reference.records)
    CALLS.clear()
    again = run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    assert CALLS == [] and again.computed == 0
    assert without_times(again.records) == without_times(reference.records)


def test_a_torn_last_line_is_dropped_and_its_point_recomputed(tmp_path):
    log = tmp_path / "sweep.jsonl"
    run_sweep(square, POINTS[:3], CONTEXT, log, Executor(workers=1))
    with open(log, "a") as stream:  # a kill in the middle of writing the record of x = 3
        stream.write('{"key": "{\\"label\\":\\"p3\\",\\"x\\":3}", "point": {"x": 3, "lab')
    assert set(read_log(log, json.loads(log.read_text().splitlines()[0]))) == {point_key(p) for p in POINTS[:3]}
    assert log.read_text().endswith("\n")  # truncated to the last complete record
    CALLS.clear()
    result = run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    assert CALLS == [3, 4, 5, 6, 7]
    assert all(json.loads(line) for line in log.read_text().splitlines())
    assert [r["point"] for r in result.records] == POINTS


def test_a_log_of_another_sweep_or_not_a_log_is_refused_as_invalid_input(tmp_path):
    log = tmp_path / "sweep.jsonl"
    run_sweep(square, POINTS[:2], CONTEXT, log, Executor(workers=1))
    with pytest.raises(SweepLogError, match=r"another sweep \(context.scale is 3.0 there, 4.0 now\)"):
        run_sweep(square, POINTS, {"scale": 4.0}, log, Executor(workers=1))
    header = log.read_text().splitlines()[0]
    log.write_text("[1, 2, 3]\n")
    with pytest.raises(SweepLogError, match=r"sweep.jsonl:1: not the header of a sweep log"):
        run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    log.unlink()
    log.mkdir()
    with pytest.raises(SweepLogError, match=r"sweep.jsonl is not a file"):
        run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    assert header.startswith('{"sweep": ')


#: Lines that are not records, each with what the report says about it.
BAD_LINES = {
    "not json": "not JSON",
    "[1, 2, 3]": "JSON list, expected an object",
    '{"key": "x"}': "no point, status, result, error",
    "": "not JSON",
    "\xff": "not UTF-8",
}


def test_bad_lines_of_a_log_are_reported_with_file_and_line_skipped_and_their_points_recomputed(tmp_path, capsys):
    log = tmp_path / "sweep.jsonl"
    run_sweep(square, POINTS[:3], CONTEXT, log, Executor(workers=1))
    header, *records = log.read_bytes().splitlines()
    wrong = json.loads(records[1])
    wrong["result"] = "a string"  # valid JSON, the right keys, a result that is not a mapping
    bad = [line.encode("latin-1") for line in BAD_LINES] + [json.dumps(wrong).encode()]
    log.write_bytes(b"\n".join([header, records[0], *bad, records[2]]) + b"\n")
    CALLS.clear()
    capsys.readouterr()
    result = run_sweep(square, POINTS[:3], CONTEXT, log, Executor(workers=1))
    assert CALLS == [1]  # the point whose only record was bad; the good lines are kept
    assert result.reused == 2 and without_times(result.records)[1]["result"] == {"y": 3.0, "undefined": None}
    err = capsys.readouterr().err.splitlines()
    expected = [*BAD_LINES.values(), "status 'ok' with result 'a string'"]
    assert len(err) == len(expected)
    for number, (line, reason) in enumerate(zip(err, expected), 3):
        assert line.startswith(f"{log}:{number}: not a sweep record (") and reason in line, line
        assert line.endswith("skipped, its point is computed again")
    assert run_sweep(square, POINTS[:3], CONTEXT, log, Executor(workers=1)).computed == 0


def test_points_outside_the_current_list_stay_in_the_log_and_are_ignored(tmp_path):
    log = tmp_path / "sweep.jsonl"
    run_sweep(square, POINTS, CONTEXT, log, Executor(workers=1))
    CALLS.clear()
    smaller = run_sweep(square, POINTS[2:4] + [{"x": 9, "label": "p9"}], CONTEXT, log, Executor(workers=1))
    assert CALLS == [9] and [r["point"]["x"] for r in smaller.records] == [2, 3, 9]
    assert len(log.read_text().splitlines()) == 1 + 9


def test_the_worker_must_be_importable_by_name_and_points_unique(tmp_path):
    with pytest.raises(ValueError, match="module-level function"):
        run_sweep(lambda context, point: {}, POINTS, CONTEXT, tmp_path / "a.jsonl")
    with pytest.raises(ValueError, match="duplicate points"):
        run_sweep(square, [{"x": 1}, {"x": 1}], CONTEXT, tmp_path / "b.jsonl")


def test_executor_settings_are_checked():
    assert Executor(workers=1).describe() == "this process"
    assert Executor("dask", workers=2).describe() == "dask LocalCluster of 2 processes"
    with pytest.raises(ValueError, match="one of local, dask"):
        Executor("threads")
    with pytest.raises(ValueError, match="only used by the dask executor"):
        Executor("local", address="tcp://127.0.0.1:8786")


def test_a_local_process_pool_gives_the_same_records_as_one_process(tmp_path):
    serial = run_sweep(square, POINTS, CONTEXT, tmp_path / "serial.jsonl", Executor(workers=1))
    pooled = run_sweep(square, POINTS, CONTEXT, tmp_path / "pooled.jsonl", Executor(workers=2))
    assert without_times(pooled.records) == without_times(serial.records)
    assert CALLS == list(range(8))  # the pool's calls happened in the worker processes, not here


def children(record):
    """A binary tree of points: each finished point x lets 2x + 1 and 2x + 2 start, up to x = 14."""
    x = record["point"]["x"]
    return [{"x": c, "label": f"p{c}"} for c in (2 * x + 1, 2 * x + 2) if c < 15]


def test_followed_points_start_from_finished_ones_once_each_and_resume_from_the_log(tmp_path, monkeypatch):
    """From one point, ``follow`` adds every point of the tree as its parent finishes (in this process, in a pool);
    an interrupted sweep resumes computing only the points missing from the log, its own followers included."""
    reference = run_sweep(square, POINTS[:1], CONTEXT, tmp_path / "reference.jsonl", Executor(workers=1),
                          follow=children, total=15)
    assert [r["point"]["x"] for r in reference.records] == list(range(15)) == CALLS
    assert reference.computed == 15 and reference.records[5]["status"] == "failed"
    CALLS.clear()
    pooled = run_sweep(square, POINTS[:1], CONTEXT, tmp_path / "pooled.jsonl", Executor(workers=2), follow=children)
    assert sorted(without_times(pooled.records), key=lambda r: r["point"]["x"]) == without_times(reference.records)
    log = tmp_path / "sweep.jsonl"
    monkeypatch.setattr(sys.modules[__name__], "INTERRUPT_AT", 6)
    with pytest.raises(SweepInterrupted):
        run_sweep(square, POINTS[:1], CONTEXT, log, Executor(workers=1), follow=children)
    monkeypatch.undo()
    CALLS.clear()
    resumed = run_sweep(square, POINTS[:1], CONTEXT, log, Executor(workers=1), follow=children)
    assert sorted(CALLS) == list(range(6, 15)) and (resumed.computed, resumed.reused) == (9, 6)
    assert sorted(without_times(resumed.records), key=lambda r: r["point"]["x"]) == without_times(reference.records)


def test_followed_points_reach_a_dask_cluster_too(tmp_path):
    reference = run_sweep(square, POINTS[:1], CONTEXT, tmp_path / "reference.jsonl", Executor(workers=1),
                          follow=children)
    dask = run_sweep(square, POINTS[:1], CONTEXT, tmp_path / "dask.jsonl", Executor("dask", workers=2),
                     follow=children)
    assert sorted(without_times(dask.records), key=lambda r: r["point"]["x"]) == without_times(reference.records)


SLOW_SWEEP = """
import sys, time
from cargo_opt.analysis.sweep import Executor, SweepInterrupted, run_sweep

def slow(context, point):
    time.sleep(context["seconds"])
    return {"x": point["x"]}

if __name__ == "__main__":
    try:
        result = run_sweep(slow, [{"x": x} for x in range(int(sys.argv[2]))], {"seconds": 0.1}, sys.argv[1],
                           Executor(workers=2))
    except SweepInterrupted as stop:
        print(stop)
        sys.exit(130)
    print(f"computed {result.computed}, reused {result.reused}")
"""


def test_ctrl_c_in_a_real_process_keeps_the_finished_points_and_a_resume_completes(tmp_path):
    script = tmp_path / "slow_sweep.py"
    script.write_text(textwrap.dedent(SLOW_SWEEP))
    log = tmp_path / "slow.jsonl"
    process = subprocess.Popen([sys.executable, str(script), str(log), "30"], cwd=tmp_path, text=True,
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True,
                               preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # as in a terminal
    deadline = time.monotonic() + 60
    while (not log.exists() or len(log.read_text().splitlines()) < 3) and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGINT)  # what Ctrl-C in a terminal does: the whole process group
    out, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    saved = len(log.read_text().splitlines()) - 1
    assert 2 <= saved < 30
    assert out.strip() == f"interrupted: {saved} of 30 points done and saved in {log}"
    assert "Traceback" not in err
    finished = subprocess.run([sys.executable, str(script), str(log), "30"], cwd=tmp_path, text=True,
                              capture_output=True, timeout=60)
    assert finished.returncode == 0, finished.stderr
    assert finished.stdout.strip() == f"computed {30 - saved}, reused {saved}"
