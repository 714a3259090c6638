"""Replay the reproductions of issue 23 ("Reliability, second pass") and count what the probe counted.

    python benchmarks/reliability_probe.py

Each case is one command of the issue's items 3-6 and 8 (the interrupts of
items 1, 2 and 7 are ``benchmarks/interrupt_probe.py``), run in a fresh
process with a time limit. Its outcome is classified as the probe did: a
Python traceback, a hang (no exit within the limit), a silent wrong result
(exit 0 where the input cannot be computed or the computation failed), more
than one line on stderr, or as promised (the expected exit code and one line).
It prints one line per case and the counts. Not a test: ``tests/test_reliability.py``
holds each case as a regression test.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
LIMIT = 300.0
GAIT = "payload: 100\namplitude: 30\nfrequency: 2.6\n"
MAP = ("kind: running_map\npayload: 100\ngrid: {amplitudes: [16, 18], frequencies: [2.6]}\n"
       "protocol: {cycles: 4, analysed: 2}\nexecution: {workers: 1}\noutputs: {formats: [png]}\n")

#: (name, problem file text or None, command words with {file} and {dir}, expected exit code)
CASES = [
    ("co-design bound given alone", "kind: co_design\ndesign: {foot_radius: {high: 0.1}}\n", ["validate", "{file}"], 2),
    ("co-design low > high", "kind: co_design\ndesign: {foot_radius: {low: 0.5, high: 0.4}}\n",
     ["validate", "{file}"], 2),
    ("co-design repeated payloads", "kind: co_design\npayloads: [100, 100]\n", ["validate", "{file}"], 2),
    ("design study cap 100", "kind: design_study\ncapacity: {cap: 100}\n", ["validate", "{file}"], 2),
    ("design grid 9999 x 9999", "kind: design_study\ngrid: {spring_stiffness: {start: 1000, stop: 10998, step: 1}, "
     "foot_radius: {start: 0.3, stop: 1.2998, step: 0.0001}}\n", ["validate", "{file}"], 2),
    ("map grid 10000 x 10000", "kind: running_map\npayload: 100\ngrid: {amplitudes: {start: 0, stop: 9999, step: 1},"
     " frequencies: {start: 1, stop: 10.999, step: 0.001}}\n", ["validate", "{file}"], 2),
    ("centred grid reaching f <= 0", "kind: running_map\npayload: 100\ngrid: {amplitudes: [18], frequencies: "
     "{centre: eq17, half_width: 3}}\n", ["validate", "{file}"], 2),
    ("8000 s of simulated time", "kind: running_map\npayload: 100\ngrid: {amplitudes: [18], frequencies: "
     "{centre: 0.10625, half_width: 0.1}}\n", ["validate", "{file}"], 2),
    ("time stepping step 1e-12 (file)", "kind: simulation\n" + GAIT +
     "protocol: {method: time_stepping, step: 1.0e-12, min_step: 1.0e-13}\n", ["validate", "{file}"], 2),
    ("floquet long simulation 1e12 cycles", "kind: floquet\n" + GAIT + "long_simulation: {cycles: 1.0e+12}\n",
     ["validate", "{file}"], 2),
    ("orbit nodes 1000 in a file", "kind: orbit\n" + GAIT + "shooting: {nodes: 1000}\n", ["validate", "{file}"], 2),
    ("samples_per_segment 1e8", "kind: orbit\n" + GAIT + "shooting: {samples_per_segment: 1.0e+8}\n",
     ["validate", "{file}"], 2),
    ("animation fps 1e6", "kind: simulation\n" + GAIT + "animation: {fps: 1000000}\n", ["validate", "{file}"], 2),
    ("description with a lone surrogate", 'kind: natural_frequency\ndescription: "\\ud800"\n',
     ["validate", "{file}"], 2),
    ("list with a lone surrogate", 'kind: natural_frequency\ndescription: "\\ud800"\n', ["list", "{dir}"], 2),
    ("a FIFO as the problem file", "FIFO", ["validate", "{file}"], 2),
    ("/dev/zero as the problem file", None, ["validate", "/dev/zero"], 2),
    ("time stepping --step 1e-12", None, ["simulate", "--payload", "100", "--amplitude", "18", "--frequency", "2.62",
                                          "--method", "time_stepping", "--step", "1e-12"], 2),
    ("info --payload 100000", None, ["info", "--payload", "100000"], 3),
    ("min-tcot --payload 1e9", None, ["min-tcot", "--payload", "1e9"], 2),
    ("min-tcot --payload 1e5 (a node interval the integrator cannot take)", None, ["min-tcot", "--payload", "1e5"], 3),
    ("non-UTF-8 --out", MAP, ["solve", "{file}", "--out", b"{dir}/out\xff"], 2),
    ("a symlink loop as map.jsonl", MAP, ["solve", "{file}", "--out", "{dir}/loop"], 2),
    ("a failed map point (A = 1e300)", MAP.replace("[16, 18]", "[18, 1.0e+300]"),
     ["solve", "{file}", "--out", "{dir}/failed"], 3),
    ("report --out an existing folder", None, ["report", "{dir}/result", "--out", "{dir}/rep.html"], 2),
    ("report --out /dev/null", None, ["report", "{dir}/result", "--out", "/dev/null"], 2),
    ("report of kind: bogus", None, ["report", "{dir}/bogus"], 2),
    ("report of a result.json with NaN", None, ["report", "{dir}/nan"], 2),
    ("an argparse error", None, ["simulate", "--payload", "x"], 2),
    ("kinds | head -1", None, ["kinds", "|head"], 3),
    ("kinds > /dev/full", None, ["kinds", ">full"], 3),
]


def prepare(folder: Path) -> None:
    """The folders the report cases read, and the loop the symlink case needs."""
    (folder / "result").mkdir()
    (folder / "result" / "result.json").write_text('{"kind": "natural_frequency"}')
    (folder / "rep.html").mkdir()
    (folder / "bogus").mkdir()
    (folder / "bogus" / "result.json").write_text('{"kind": "bogus"}')
    (folder / "nan").mkdir()
    (folder / "nan" / "result.json").write_text('{"kind": "natural_frequency", "x": NaN}')
    (folder / "loop").mkdir()
    (folder / "loop" / "map.jsonl").symlink_to(folder / "loop" / "map.jsonl")


def run_case(name: str, text: str | None, words: list, expected: int, folder: Path) -> tuple[str, str]:
    case = folder / name.replace(" ", "_").replace("/", "_")
    case.mkdir()
    file = case / "problem.yaml"
    if text == "FIFO":
        os.mkfifo(file)
    elif text is not None:
        file.write_text(text)
    argv = []
    for word in words:
        if isinstance(word, bytes):
            argv.append(word.replace(b"{dir}", os.fsencode(case)))
        else:
            argv.append(word.replace("{file}", str(file)).replace("{dir}", str(folder if "report" in words
                                                                                 or "loop" in word else case)))
    stdout = subprocess.PIPE
    if "|head" in argv:  # a reader gone before the first line (as `| head -1` once it has its line)
        read, stdout = os.pipe()
        os.close(read)
    elif ">full" in argv:
        stdout = open("/dev/full", "w")
    command = [sys.executable, "-m", "cargo_opt", *(w for w in argv if w not in ("|head", ">full"))]
    try:
        result = subprocess.run(command, env=ENV, stdout=stdout, stderr=subprocess.PIPE, text=True, timeout=LIMIT,
                                stdin=subprocess.DEVNULL, errors="replace")
    except subprocess.TimeoutExpired:
        return "hang", f"no exit in {LIMIT:g} s"
    finally:
        if stdout is not subprocess.PIPE:
            os.close(stdout) if isinstance(stdout, int) else stdout.close()
    code = result.returncode
    if words[0] == "list":  # list reports each file on stdout, an invalid one as INVALID
        return ("as promised", f"exit {code}: INVALID on stdout") if code == expected and "INVALID" in (
            result.stdout or "") and not result.stderr else ("other exit code", f"exit {code}: {result.stderr}")
    lines = result.stderr.strip().splitlines()
    if "Traceback" in result.stderr:
        return "traceback", lines[-1] if lines else ""
    if code == 0 and expected != 0:
        return "silent wrong result", "exit 0"
    if len(lines) != 1:
        return "noisy", f"exit {code}, {len(lines)} lines on stderr"
    if code != expected:
        return "other exit code", f"exit {code}, expected {expected}: {lines[0]}"
    return "as promised", f"exit {code}: {lines[0][:110]}"


def main() -> int:
    counts: dict[str, int] = {}
    with tempfile.TemporaryDirectory() as temporary:
        folder = Path(temporary)
        prepare(folder)
        for name, text, words, expected in CASES:
            outcome, detail = run_case(name, text, words, expected, folder)
            counts[outcome] = counts.get(outcome, 0) + 1
            print(f"  {'ok ' if outcome == 'as promised' else 'BAD'} {name}: {outcome}: {detail}", flush=True)
        shutil.rmtree(folder, ignore_errors=True)
    print(f"{len(CASES)} reproductions: " + ", ".join(f"{counts.get(k, 0)} {k}" for k in (
        "traceback", "hang", "silent wrong result", "noisy", "other exit code", "as promised")))
    return 0 if counts.get("as promised", 0) == len(CASES) else 1


if __name__ == "__main__":
    raise SystemExit(main())
