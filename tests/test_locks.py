"""One writer per output folder: a second solve into a folder in use is refused, a dead one's lock never blocks.

Two ``cargo-opt solve`` of the same map into one folder once both computed
everything and exited 0, the log ending with every point twice.
"""

import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cargo_opt.cli import main
from cargo_opt.exit_codes import ExitCode
from cargo_opt.problems.folder_lock import LOCK_NAME, locked

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
PROBLEM = REPO / "problems" / "natural_frequency.yaml"
#: A map of several seconds on two workers, so that a second solve starts while the first runs.
MAP = """kind: running_map
payload: 100
grid: {amplitudes: [14, 16, 18, 20], frequencies: [2.5, 2.6]}
protocol: {cycles: 100, analysed: 20}
execution: {workers: 2}
outputs: {formats: [png]}
"""
HOLDER = textwrap.dedent("""
    import sys
    from pathlib import Path
    from cargo_opt.problems.folder_lock import locked
    with locked(Path(sys.argv[1])):
        print("holding", flush=True)
        sys.stdin.read()
""")


def test_a_folder_held_by_another_process_is_refused_naming_it_and_its_pid(capsys, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen([sys.executable, "-c", HOLDER, str(out)], env=ENV, text=True, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE)
    try:
        assert holder.stdout.readline() == "holding\n"
        code = main(["solve", str(PROBLEM), "--out", str(out)])
        err = capsys.readouterr().err
        assert code == ExitCode.INVALID_INPUT
        assert err.startswith(f"cargo-opt: error: the output folder {out} is being written by another cargo-opt, "
                              f"PID {holder.pid} (")
        assert not (out / "result.json").exists()
    finally:
        holder.communicate("", timeout=60)
    assert main(["solve", str(PROBLEM), "--out", str(out)]) == ExitCode.OK  # free again once the holder ended
    assert not (out / LOCK_NAME).exists()


def test_the_lock_file_of_a_dead_process_does_not_block(capsys, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    (out / LOCK_NAME).write_text(f"PID {dead.stdout.strip()} (cargo-opt solve killed -9)\n")
    assert main(["solve", str(PROBLEM), "--out", str(out)]) == ExitCode.OK
    assert not (out / LOCK_NAME).exists()


def test_the_lock_is_exclusive_within_one_process_and_released_on_an_error(tmp_path):
    from cargo_opt.problems import ProblemError

    with locked(tmp_path):
        with pytest.raises(ProblemError, match=f"PID {os.getpid()} "):
            with locked(tmp_path):
                pass
    with pytest.raises(RuntimeError), locked(tmp_path):
        raise RuntimeError("the solve failed")
    with locked(tmp_path):
        assert (tmp_path / LOCK_NAME).read_text().startswith(f"PID {os.getpid()} (cargo-opt")


@pytest.mark.heavy  # two solves of a map in fresh processes
def test_two_concurrent_solves_into_one_folder_never_interleave(tmp_path):
    problem = tmp_path / "map.yaml"
    problem.write_text(MAP)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "cargo_opt", "solve", str(problem), "--out", str(out)]
    first = subprocess.Popen(command, env=ENV, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 120
    while not (out / LOCK_NAME).exists() and first.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    second = subprocess.run(command, env=ENV, text=True, capture_output=True, timeout=300)
    first_out, first_err = first.communicate(timeout=300)
    assert first.returncode == ExitCode.OK, first_err
    assert second.returncode == ExitCode.INVALID_INPUT, second.stderr
    # refused by the lock while the first runs, or by the first's log if it was done by then
    assert "is being written by another cargo-opt, PID" in second.stderr or "earlier solve" in second.stderr
    records = (out / "map.jsonl").read_text().splitlines()[1:]
    keys = [line.split('"point"')[0] for line in records]
    assert len(keys) == len(set(keys)) == 8
