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
