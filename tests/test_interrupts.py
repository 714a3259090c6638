"""Ctrl-C at any moment of a running map: exit 130 at once, no traceback, no process left, and a resume that
completes the map exactly.

Ctrl-C in a terminal sends SIGINT to the whole foreground process group:
the command, its forkserver, its worker processes and the resource tracker.
Each case starts ``cargo-opt solve`` as the leader of a new process group,
waits for one moment (the modules loading, the worker processes starting,
some points logged), sends SIGINT to the group, and checks what the user
sees. Before, an interrupt while the workers started gave an
``InvalidStateError`` traceback and "a worker process died" (exit 3), or a
hang in multiprocessing's exit handler with processes left behind; one
during the imports printed a ``KeyboardInterrupt`` traceback.

Timeouts are generous (a loaded 2-core machine) but bounded; the process
group is scanned in ``/proc`` for what is left.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
#: 6 x 4 runs of 100 cycles on two workers: long enough to be interrupted in the middle.
MAP = """kind: running_map
payload: 100
grid: {amplitudes: [14, 16, 18, 20, 22, 24], frequencies: [2.4, 2.5, 2.6, 2.7]}
protocol: {cycles: 100, analysed: 20}
execution: {workers: 2}
outputs: {formats: [png]}
"""
#: [s] the command may take to end after Ctrl-C (it lets the started points finish: one per worker).
AFTER_CTRL_C = 30.0
#: [s] any single wait of these tests at the most.
TIMEOUT = 300.0

pytestmark = [pytest.mark.heavy,  # a minute and more: seven solves of a map in fresh processes
              pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="scans /proc for the process group")]


def group_members(group: int) -> list[int]:
    """PIDs of the live processes of process group ``group`` (zombies excluded), from /proc."""
    members = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            fields = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            members.append(int(entry))
    return members


def forked_workers(group: int) -> int:
    """How many processes of the group run multiprocessing's forkserver code (the server and its workers)."""
    count = 0
    for pid in group_members(group):
        try:
            count += b"forkserver" in Path(f"/proc/{pid}/cmdline").read_bytes()
        except OSError:
            pass
    return count


def solve(problem: Path, out: Path, *options: str) -> subprocess.Popen:
    """``cargo-opt solve`` leading a process group of its own, with Ctrl-C's default action (as in a terminal:
    a test run as a background job of a script would pass on its ignored SIGINT, which the command respects)."""
    return subprocess.Popen([sys.executable, "-m", "cargo_opt", "solve", str(problem), "--out", str(out), *options],
                            cwd=problem.parent, env=ENV, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def wait_for(condition, process: subprocess.Popen) -> None:
    deadline = time.monotonic() + TIMEOUT
    while not condition() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert process.poll() is None, "the solve ended before the moment to interrupt it came"


def log_lines(out: Path) -> int:
    try:
        return len((out / "map.jsonl").read_bytes().splitlines())
    except OSError:
        return 0


#: When to press Ctrl-C: a condition on (process group, output folder), checked every 10 ms.
def loading_casadi(pid: int) -> bool:
    """Whether the process has begun to load CasADi's extension (the package's imports are under way)."""
    try:
        return b"_casadi" in Path(f"/proc/{pid}/maps").read_bytes()
    except OSError:
        return False


MOMENTS = {
    "while the modules load": lambda group, out: loading_casadi(group),
    "while the worker processes start": lambda group, out: forked_workers(group) >= 2,
    "after some points are logged": lambda group, out: log_lines(out) >= 4,
}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The map of an uninterrupted solve: its problem file and map.csv."""
    folder = tmp_path_factory.mktemp("reference")
    problem = folder / "map.yaml"
    problem.write_text(MAP)
    process = solve(problem, folder / "out")
    _, err = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 0, err
    return problem, (folder / "out" / "map.csv").read_bytes()


@pytest.mark.parametrize("moment, presses", [*((moment, 1) for moment in MOMENTS),
                                             ("after some points are logged", 2)])
def test_ctrl_c_ends_the_solve_with_130_and_nothing_left_and_resume_completes_it_exactly(moment, presses, reference,
                                                                                         tmp_path):
    """Once or twice (the second stops at once, the started points unlogged)."""
    problem, expected = reference
    out = tmp_path / "out"
    process = solve(problem, out)
    group = process.pid
    wait_for(lambda: MOMENTS[moment](group, out), process)
    for _ in range(presses):
        os.killpg(group, signal.SIGINT)
        time.sleep(0.05)
    pressed = time.monotonic()
    try:
        _, err = process.communicate(timeout=AFTER_CTRL_C)
    except subprocess.TimeoutExpired:
        os.killpg(group, signal.SIGKILL)
        pytest.fail(f"no exit {AFTER_CTRL_C} s after Ctrl-C {moment}")
    took = time.monotonic() - pressed
    assert process.returncode == 130, err
    assert "Traceback" not in err and "Error" not in err, err
    last = err.strip().splitlines()[-1]
    assert last == "cargo-opt: solve interrupted" or (last.startswith("cargo-opt: interrupted: ")
                                                        and last.endswith(" --resume")), err
    deadline = time.monotonic() + 10
    while group_members(group) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert group_members(group) == [], f"left running {took:.1f} s after Ctrl-C {moment}"
    resumed = solve(problem, out, *(["--resume"] if (out / "map.jsonl").exists() else []))
    _, err = resumed.communicate(timeout=TIMEOUT)
    assert resumed.returncode == 0, err
    assert (out / "map.csv").read_bytes() == expected


# --- issue 23: every kind and command ends the same way, and no interrupted point is logged ----------------------

def command(*words: str, cwd: Path | None = None) -> subprocess.Popen:
    """``cargo-opt WORDS`` leading a process group of its own, with Ctrl-C's default action (see :func:`solve`)."""
    return subprocess.Popen([sys.executable, "-m", "cargo_opt", *map(str, words)], cwd=cwd or REPO, env=ENV,
                            text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                            start_new_session=True, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))


def interrupted(process: subprocess.Popen, signum: int = signal.SIGINT, group: bool = True) -> str:
    """Send ``signum`` (to the group, as Ctrl-C, or to the command alone, as ``kill``) and check the promise: exit
    130, one line on stderr, no traceback, no process of the group left. Returns the line."""
    (os.killpg if group else os.kill)(process.pid, signum)
    try:
        _, err = process.communicate(timeout=AFTER_CTRL_C)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        pytest.fail(f"no exit {AFTER_CTRL_C} s after {signal.Signals(signum).name}")
    assert process.returncode == 130, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    deadline = time.monotonic() + 10
    while group_members(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert group_members(process.pid) == []
    return err.strip()


def untimed(value):
    """``value`` without its timings (``wall_time``, ``solve_time``, ``timings``) and its process's peak memory
    (``peak_rss_mb``): what a rerun reproduces."""
    if isinstance(value, dict):
        return {k: untimed(v) for k, v in value.items()
                if not (k.endswith("_time") or k in ("timings", "peak_rss_mb"))}
    return [untimed(v) for v in value] if isinstance(value, list) else value


def records(log: Path) -> dict[str, dict]:
    """The log's records by key, without their timings."""
    lines = log.read_text().splitlines()[1:] if log.exists() else []
    return {r["key"]: untimed(r) for r in map(json.loads, lines)}


#: The payload sweep of the probe: 0-200 kg, at most 100 IPOPT iterations per payload (about 12 s).
PAYLOAD_SWEEP = ("kind: payload_sweep\npayloads: {start: 0, stop: 200, step: 25}\n"
                 "optimisation: {max_iterations: 100}\noutputs: {formats: [png]}\n")


@pytest.fixture(scope="module")
def sweep_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep_reference")
    problem = folder / "sweep.yaml"
    problem.write_text(PAYLOAD_SWEEP)
    process = command("solve", problem, "--out", folder / "out")
    _, err = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 0, err
    return problem, (folder / "out" / "table.csv").read_bytes(), records(folder / "out" / "sweep.jsonl")


@pytest.mark.parametrize("payloads_logged", [3])  # one moment: a resume costs the rest of the sweep
def test_a_payload_sweep_interrupted_inside_ipopt_logs_only_finished_payloads_and_resumes_exactly(
        payloads_logged, sweep_reference, tmp_path):
    """Issue 23, 1: SIGINT 4-6 s into this sweep ran it to the end (exit 0), or logged the payload being solved as
    ``failed`` (a RuntimeError ending in KeyboardInterrupt) or ``not_converged``, which later payloads warm-started
    from and --resume reused: a table.csv other than an uninterrupted run's."""
    problem, expected, reference = sweep_reference
    out = tmp_path / "out"
    process = command("solve", problem, "--out", out)
    wait_for(lambda: len(records(out / "sweep.jsonl")) >= payloads_logged, process)
    time.sleep(0.5)  # into the next payload's NLP
    line = interrupted(process)
    assert line.startswith("cargo-opt: interrupted: ") and " of 9 points done" in line, line
    logged = records(out / "sweep.jsonl")
    assert logged and all(logged[key] == reference[key] for key in logged)  # finished points only, as computed
    resumed = command("solve", problem, "--out", out, "--resume")
    _, err = resumed.communicate(timeout=TIMEOUT)
    assert resumed.returncode == 0, err
    assert (out / "table.csv").read_bytes() == expected


@pytest.fixture(scope="module")
def duration():
    """The wall time [s] of one uninterrupted run of ``cargo-opt WORDS`` here, measured once per command: the
    moments to interrupt at are fractions of it (a fixed moment can come after the end on a fast machine)."""
    measured = {}

    def of(words: tuple[str, ...]) -> float:
        if words not in measured:
            started = time.perf_counter()
            command(*words).communicate(timeout=TIMEOUT)
            measured[words] = time.perf_counter() - started
        return measured[words]
    return of


@pytest.mark.parametrize("words, fraction", [
    (("min-tcot", "--payload", "100"), 0.35),
    (("min-tcot", "--payload", "100"), 0.65),
    (("co-design", "--payloads", "100,150"), 0.4),
])
def test_min_tcot_and_co_design_interrupted_inside_ipopt_exit_130(words, fraction, duration):
    """Issue 23, 1: ``min-tcot --payload 100`` with SIGINT at 0.7-1.8 s exited 130, 0, 3
    (NonIpopt_Exception_Thrown), 1 with a traceback, or -2; ``co-design`` likewise. (The 20 repetitions of each
    that the issue asks for: ``python benchmarks/interrupt_probe.py min-tcot 20`` and ``co-design 20``.)"""
    after = fraction * duration(words)
    process = command(*words)
    time.sleep(after)
    assert process.poll() is None, "ended before the moment to interrupt it came"
    assert interrupted(process) == f"cargo-opt: {words[0]} interrupted"


@pytest.fixture(scope="module")
def design_reference(tmp_path_factory):
    folder = tmp_path_factory.mktemp("design_reference")
    process = command("solve", REPO / "problems" / "design_study.yaml", "--quick", "--out", folder / "out")
    _, err = process.communicate(timeout=TIMEOUT)
    assert process.returncode == 0, err
    return (folder / "out" / "designs.csv").read_bytes()


@pytest.mark.parametrize("phase, log", [("grid", "design_study.jsonl"), ("capacity", "capacity.jsonl")])
def test_a_design_study_interrupted_in_its_grid_or_capacity_phase_resumes_exactly(phase, log, design_reference,
                                                                                  tmp_path):
    """Issue 23, 1: the design study (its grid and its capacity search) ends like the running map."""
    out = tmp_path / "out"
    process = command("solve", REPO / "problems" / "design_study.yaml", "--quick", "--out", out)
    wait_for(lambda: len(records(out / log)) >= 1, process)
    interrupted(process)
    resumed = command("solve", REPO / "problems" / "design_study.yaml", "--quick", "--out", out, "--resume")
    _, err = resumed.communicate(timeout=TIMEOUT)
    assert resumed.returncode == 0, err
    assert (out / "designs.csv").read_bytes() == design_reference


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_or_sighup_to_the_command_alone_ends_it_like_ctrl_c_and_ends_its_workers(signum, reference,
                                                                                         tmp_path):
    """Issue 23, 2: SIGTERM to the main process orphaned its forkserver, resource tracker and workers."""
    problem, expected = reference
    out = tmp_path / "out"
    process = solve(problem, out)
    wait_for(lambda: log_lines(out) >= 3, process)
    line = interrupted(process, signum, group=False)
    assert line.startswith("cargo-opt: interrupted: ") and line.endswith(" --resume"), line
    resumed = solve(problem, out, "--resume")
    _, err = resumed.communicate(timeout=TIMEOUT)
    assert resumed.returncode == 0, err
    assert (out / "map.csv").read_bytes() == expected


def test_sigkill_of_the_command_leaves_no_worker_behind(reference, tmp_path):
    """Issue 23, 2: after SIGKILL of the main process, 2 workers, the forkserver and the resource tracker were alive
    under PID 1 76 s later, holding the caller's stdout. They now die with their parent (PR_SET_PDEATHSIG)."""
    problem, _ = reference
    out = tmp_path / "out"
    process = solve(problem, out)
    wait_for(lambda: log_lines(out) >= 3, process)
    os.kill(process.pid, signal.SIGKILL)
    process.communicate(timeout=AFTER_CTRL_C)  # the pipes close once every process holding them has ended
    deadline = time.monotonic() + 10
    while group_members(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert group_members(process.pid) == []
