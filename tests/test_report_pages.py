"""Result pages without a browser: one page for both twins, the size cap, the embedded data, the registry,
``cargo-opt report``, and the design kinds' builders on synthetic folders (tests/conftest.py)."""

from __future__ import annotations

import html as html_text
import json
import re
from dataclasses import dataclass
from typing import ClassVar

import pytest

from conftest import SHIPPED_PROBLEMS, co_design_result, design_study_result
from cargo_opt.cli import main
from cargo_opt.exit_codes import ExitCode
from cargo_opt.problems import registry as problem_registry
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.report.page import html as page_html
from cargo_opt.report.page.folder import build_page, write_reports
from cargo_opt.report.page.html import DATA_ID, Image, PageTooLarge, embedded_json, fit_html
from cargo_opt.report.page.model import Content, Figure, Page, Section, Table, number, pointer, resolve
from cargo_opt.report.records import Envelope, ResultRecord, quantity

NATURAL_FREQUENCY = next(p for p in SHIPPED_PROBLEMS if p.stem == "natural_frequency")


def embedded(text: str) -> dict:
    """The result.json a report.html carries."""
    match = re.search(rf'<script type="application/json" id="{DATA_ID}">(.*?)</script>', text, re.S)
    return json.loads(match.group(1))


def test_json_pointers_escape_and_resolve_any_key():
    data = {"a/b": [{"c~d": 1.5}]}
    assert pointer("a/b", 0, "c~d") == "/a~1b/0/c~0d"
    assert resolve(data, pointer("a/b", 0, "c~d")) == 1.5


def test_both_twins_show_the_same_checks_tables_and_figures(quick_solve):
    code, _, folder = quick_solve(NATURAL_FREQUENCY)
    assert code == 0
    page = build_page(folder)
    markdown = (folder / "report.md").read_text(encoding="utf-8")
    document = html_text.unescape((folder / "report.html").read_text(encoding="utf-8"))
    tables = [block for section in page.sections for block in section.blocks if isinstance(block, Table)]
    assert tables and page.checks
    for check in page.checks:
        assert f"- {check.line()}" in markdown and check.name in document
    for table in tables:
        for row in table.plain_rows():
            assert "| " + " | ".join(row) + " |" in markdown
            assert all(f">{cell}</td>" in document for cell in row)
    for figure in page.figures:
        assert f"![{figure.stem}.png]({figure.stem}.png)" in markdown and f'id="figure-{figure.stem}"' in document
    assert embedded((folder / "report.html").read_text(encoding="utf-8")) == \
        json.loads((folder / "result.json").read_text(encoding="utf-8"))


def test_figures_come_first_and_tables_after(quick_solve):
    _, _, folder = quick_solve(NATURAL_FREQUENCY)
    markdown = (folder / "report.md").read_text(encoding="utf-8")
    document = (folder / "report.html").read_text(encoding="utf-8")
    assert markdown.index("![") < markdown.index("| ") < markdown.index("## Provenance")
    assert document.index('<section id="checks">') < document.index("<figure") < document.index("<table")


def test_a_7x7x4_design_study_page_stays_under_the_cap(synthetic_folder):
    result = design_study_result(7, 7, (0.0, 50.0, 100.0, 150.0))
    markdown, html = write_reports(synthetic_folder(result))
    assert html.stat().st_size < page_html.MAX_PAGE_BYTES
    assert embedded(html.read_text(encoding="utf-8")) == result
    for figure in build_page(html.parent).figures:  # drawn by the builder, saved for the Markdown twin
        if figure.svg is None:  # the solve's own figures (tcot_min_maps, capacity_map): none in this folder
            continue
        assert (html.parent / f"{figure.stem}.svg").stat().st_size > 0
        assert f"![{figure.stem}.svg]({figure.stem}.svg)" in markdown.read_text(encoding="utf-8")


def test_the_co_design_page_lists_each_payload_with_its_verification(synthetic_folder):
    result = co_design_result()
    markdown, _ = write_reports(synthetic_folder(result))
    text = markdown.read_text(encoding="utf-8")
    compared = ("payloads", "baseline_payloads", "best_grid_payloads")
    assert text.count("| NOT VERIFIED |") == sum(not r["verified"] for key in compared for r in result["record"][key])
    assert "speed [m/s]" in text  # shown because every row carries it
    assert f"| improvement [%] | {100 * result['record']['improvement']:.2f} |" in text
    assert f"**1 of {len(result['checks'])} checks FAILED:**" in text


def _page(figures=(), data=None) -> Page:
    """A page without a folder (for the HTML writer alone)."""
    return Page("Toy", "", [], list(figures), [], [], "", data or {"kind": "toy"})


def test_a_page_over_the_cap_takes_each_figures_smallest_file_then_refuses():
    figure = Figure("big", "a figure")
    large, small = Image(figure, "image/svg+xml", b"<svg/>" * 2000), Image(figure, "image/png", b"\x89PNG" * 10)
    page = _page([figure])
    preferred = fit_html(page, [[large, small]], cap=10**6)
    assert "data:image/svg+xml" in preferred
    smallest = fit_html(page, [[large, small]], cap=len(preferred.encode()) - 1)
    assert "data:image/png" in smallest and "data:image/svg+xml" not in smallest
    with pytest.raises(PageTooLarge, match="over the"):
        fit_html(page, [[large, small]], cap=len(smallest.encode()) - 1)


def test_no_string_in_the_data_can_close_its_script_element():
    data = {"kind": "toy", "note": "</script><script>alert(1)</script> <!-- x"}
    document = fit_html(_page(data=data), [])
    assert document.count("</script>") == 1 and "<script>alert" not in document
    assert embedded(document) == data
    assert json.loads(embedded_json(data)) == data


@dataclass(frozen=True)
class ToyRecord(ResultRecord):
    KIND: ClassVar[str] = "toy"

    x: float = quantity("m", "a length")


def toy_page(record: ToyRecord) -> Content:
    return Content("Toy result", [Figure("toy_plot", "a toy plot")],
                   [Section("Numbers", [Table(["x"], [[number(record, "/x", "{:.2f}")]])])])


def test_a_kinds_page_is_its_registry_entrys_and_a_kind_without_one_still_gets_a_page(monkeypatch, synthetic_folder):
    """The page comes from the kind's entry (its record read back, its page function); a kind with no page, or a
    result of no known kind, gets the generic page: its checks and every figure of the folder."""
    monkeypatch.setattr(problem_registry, "_KINDS", dict(problem_registry._KINDS))
    unsolved = lambda problem, folder: pytest.fail("not solved here")  # noqa: E731
    problem_registry.register(ProblemKind("toy", "a toy kind", {}, unsolved, record=ToyRecord, page=toy_page))
    problem_registry.register(ProblemKind("plain", "a kind without a page", {}, unsolved))
    folder = synthetic_folder(Envelope("toy", ToyRecord(1.234)).to_json())
    (folder / "toy_plot.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="10" height="10"/>')
    markdown, html = write_reports(folder)
    assert "## Numbers" in markdown.read_text() and "| 1.23 |" in markdown.read_text()
    assert 'data-pointer="/record/x"' in html.read_text() and "toy_plot" in html.read_text()
    for kind in ("plain", "unknown_kind"):
        other = synthetic_folder({"kind": kind})
        (other / "a.png").write_bytes(b"\x89PNG")
        assert [f.stem for f in build_page(other).figures] == ["a"]
        assert build_page(other).title.startswith(f"Result of kind {kind}")


def test_report_rebuilds_a_folder_and_writes_elsewhere_with_out(quick_solve, tmp_path, capsys):
    _, _, folder = quick_solve(NATURAL_FREQUENCY)
    before = (folder / "report.html").read_text(encoding="utf-8")
    assert main(["report", str(folder)]) == ExitCode.OK
    assert (folder / "report.html").read_text(encoding="utf-8") == before
    out = tmp_path / "mail" / "nf.html"
    out.parent.mkdir()
    assert main(["report", str(folder), "--out", str(out)]) == ExitCode.OK
    assert out.read_text(encoding="utf-8") == before
    links = re.findall(r"!\[[^]]*\]\(([^)]+)\)", out.with_suffix(".md").read_text())
    assert links and all((out.parent / link).is_file() for link in links)
    capsys.readouterr()
    assert main(["report", str(tmp_path / "missing")]) == ExitCode.INVALID_INPUT
    assert main(["report", str(tmp_path / "mail")]) == ExitCode.INVALID_INPUT
    assert "no result.json" in capsys.readouterr().err


def test_a_solve_whose_page_exceeds_the_cap_fails_after_writing_report_md(monkeypatch, tmp_path, capsys):
    problem = tmp_path / "light.yaml"
    problem.write_text("kind: natural_frequency\npayloads: [0]\n")
    assert main(["solve", str(problem), "--out", str(tmp_path / "out")]) == ExitCode.OK
    assert (tmp_path / "out" / "report.html").exists()
    monkeypatch.setattr(page_html, "MAX_PAGE_BYTES", 1000)  # solved again into the same folder, over a smaller cap
    assert main(["solve", str(problem), "--out", str(tmp_path / "out")]) == ExitCode.SOLVE_FAILED
    assert "report.html not written: the page would take" in capsys.readouterr().err
    assert (tmp_path / "out" / "report.md").exists() and not (tmp_path / "out" / "report.html").exists()


def test_a_result_its_builder_cannot_read_is_one_clear_error(synthetic_folder, capsys):
    result = co_design_result()
    del result["record"]["design"]
    folder = synthetic_folder(result)
    assert main(["report", str(folder)]) == ExitCode.INVALID_INPUT
    err = capsys.readouterr().err
    assert "not the result.json the co_design page reads (RecordError: CoDesignRecord: no 'design')" in err
