"""The code's shape: no module of the package over MAX_LINES lines (issue 21: cli.py was 750), and ruff's checks
(pyproject.toml's [tool.ruff]) pass over the package, the tests, the benchmarks and the notebooks."""

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "cargo_opt"
#: The most lines a module of the package may have: past it, a module has more than one job.
MAX_LINES = 600


def test_no_module_is_over_the_line_budget():
    sizes = {path.relative_to(PACKAGE.parent): len(path.read_text(encoding="utf-8").splitlines())
             for path in PACKAGE.rglob("*.py")}
    assert {str(path): lines for path, lines in sizes.items() if lines > MAX_LINES} == {}


def test_ruff_finds_nothing():
    checked = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "cargo_opt", "tests", "benchmarks",
                              "docs", "notebooks"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert checked.returncode == 0, checked.stdout + checked.stderr


def test_every_benchmark_and_probe_imports():
    """A benchmark is run by hand, not by the tests, so nothing else notices when the package renames a name it
    imports (bench_design_study.py did): each is imported (its main not run) in a fresh interpreter."""
    script = ("import importlib.util, pathlib, sys\n"
              "for path in sorted(pathlib.Path('benchmarks').glob('*.py')):\n"
              "    sys.path.insert(0, str(path.parent))\n"
              "    spec = importlib.util.spec_from_file_location(path.stem, path)\n"
              "    spec.loader.exec_module(importlib.util.module_from_spec(spec))\n")
    done = subprocess.run([sys.executable, "-c", script], cwd=REPO, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
