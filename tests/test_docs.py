"""The project stands alone: no file points outside it, and every link of the README and of
docs/ leads to a file the repository holds."""

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
OUTSIDE = re.compile(r"shared/(design|data|seed|hooks)\b")
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md")), REPO / "benchmarks" / "README.md"]


def _tracked_text_files() -> list[Path]:
    names = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True, check=True).stdout
    files = [REPO / name for name in names.split()]
    return [f for f in files if f.suffix in {".py", ".md", ".yaml", ".toml", ".ipynb", ".c", ".h", ""} and f.is_file()]


def test_no_file_refers_to_notes_outside_the_repository():
    offenders = [str(f.relative_to(REPO)) for f in _tracked_text_files()
                 if f != Path(__file__) and OUTSIDE.search(f.read_text(errors="replace"))]
    assert not offenders, offenders


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_leads_to_a_file_of_the_repository(page):
    links = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text())
    missing = [link for link in links if "://" not in link and not (page.parent / link).exists()]
    assert not missing, missing
