"""A result folder's page: read result.json, build the :class:`Page`, write report.md and report.html.

``cargo-opt solve`` calls :func:`write_reports` after a kind has written
its files, and ``cargo-opt report DIR`` calls it on any folder written
earlier, so both give the same pages. Figures are found by stem in the
folder: report.md links ``stem.png`` (else ``.svg``, else ``.gif``);
report.html embeds the file itself (see :mod:`cargo_opt.report.page.html`).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from cargo_opt.problems.errors import ProblemError
from cargo_opt.report.atomic import write_text
from cargo_opt.report.markdown import Check, page_markdown
from cargo_opt.report.page.html import Image, PageTooLarge, fit_html
from cargo_opt.report.page.model import Content, Figure, Page
from cargo_opt.report.records import RecordError

RESULT = "result.json"
#: Figure files a page can show, by suffix, with their media types (in the HTML page's order of preference).
FIGURE_TYPES = {".svg": "image/svg+xml", ".png": "image/png", ".gif": "image/gif"}
#: The order in which report.md picks a figure's file.
MARKDOWN_ORDER = (".png", ".svg", ".gif")


def read_result(folder: Path) -> dict:
    """The folder's parsed result.json (a ProblemError when it is missing or not a JSON object with a kind)."""
    path = Path(folder) / RESULT
    try:
        data = json.loads(path.read_text(encoding="utf-8"), parse_constant=_not_json)
    except FileNotFoundError:
        raise ProblemError(f"{folder}: no {RESULT}: not a result folder of `cargo-opt solve`") from None
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:  # JSONDecodeError is a ValueError
        raise ProblemError(f"{path}: cannot read it as JSON: {err}") from None
    if not isinstance(data, dict) or not isinstance(data.get("kind"), str):
        raise ProblemError(f"{path}: expected a JSON object with a `kind`")
    return data


def check_kind(folder: Path) -> None:
    """A ProblemError when the folder's result.json names a kind that is not a problem kind (``kind: bogus``: a
    hand-edited file, not a result of ``cargo-opt solve``)."""
    from cargo_opt.problems.registry import kind_names

    kind = read_result(folder)["kind"]
    if kind not in kind_names():
        raise ProblemError(f"{Path(folder) / RESULT}: kind {kind!r} is not a problem kind "
                           f"({', '.join(kind_names())})")


def _not_json(word: str):
    """``json.loads``' hook for NaN and infinities, which result.json never holds (it writes null)."""
    raise ValueError(f"{word} is not JSON (a result.json holds null for it)")


def _generic(data: dict, folder: Path) -> Content:
    """A kind without a page (or not a problem kind): every figure of the folder, in name order."""
    stems = sorted({p.stem for p in folder.iterdir() if p.suffix in FIGURE_TYPES})
    return Content(f"Result of kind {data['kind']}", [Figure(stem) for stem in stems])


def _content(data: dict, folder: Path) -> Content:
    """The page content of the kind's registry entry, built from its record read back from ``data`` (a generic
    page for a kind without one)."""
    from cargo_opt.problems.registry import get_kind, kind_names

    kind = get_kind(data["kind"]) if data["kind"] in kind_names() else None
    if kind is None or kind.page is None:
        return _generic(data, folder)
    return kind.part("page")(kind.part("record").from_json(data))


def provenance_lines(record: dict) -> list[str]:
    """A few human-readable lines of a provenance record: input file, overrides, versions and commit, time."""
    v = record["versions"]
    overrides = record["problem"]["data"]["model"]["parameters"]
    changed = ", ".join(f"{k} = {value}" for k, value in overrides.items()) or "none (Table I defaults)"
    total = sum(record["timings_s"].values())
    form = ", quick form" if record["problem"]["quick_form"] else ""
    return [f"problem file: `{record['problem']['file']}` (kind `{record['problem']['kind']}`{form})",
            f"parameter overrides: {changed}",
            f"cargo_opt {v['cargo_opt']} ({v['source_revision'] or 'no git revision'}), casadi {v['casadi']}, "
            f"numpy {v['numpy']}, Python {v['python']}",
            f"created {record['created']}, computed in {total:.2f} s"]


def build_page(folder: Path) -> Page:
    """The page of a result folder: the kind's content plus checks, provenance and data (a ProblemError when
    the builder finds keys missing or of another type)."""
    folder = Path(folder)
    data = read_result(folder)
    try:
        content = _content(data, folder)
    except (KeyError, IndexError, TypeError, RecordError) as err:
        raise ProblemError(f"{folder / RESULT}: not the result.json the {data['kind']} page reads "
                           f"({type(err).__name__}: {err}); was it written by another version?") from None
    record = data.get("provenance") or {}
    problem = record.get("problem", {})
    name = Path(problem["file"]).name if "file" in problem else folder.name
    return Page(title=f"{content.title} ({name})", description=(problem.get("data") or {}).get("description") or "",
                checks=[Check(**c) for c in data.get("checks", [])], figures=list(content.figures),
                sections=list(content.sections), provenance=provenance_lines(record) if record else [],
                inputs=problem.get("text", ""), data=data)


def _files(folder: Path, figure: Figure) -> dict[str, Path]:
    """The figure's files in the folder, by suffix."""
    return {suffix: folder / f"{figure.stem}{suffix}" for suffix in FIGURE_TYPES
            if (folder / f"{figure.stem}{suffix}").is_file()}


def _markdown_names(folder: Path, page: Page) -> dict[str, str]:
    """Figure stem -> the file report.md shows (figures without a file are left out)."""
    names = {}
    for figure in page.figures:
        files = _files(folder, figure)
        suffix = next((s for s in MARKDOWN_ORDER if s in files), None)
        if suffix is not None:
            names[figure.stem] = files[suffix].name
    return names


def _images(folder: Path, page: Page) -> list[list[Image]]:
    """Per figure with a file, its candidate encodings in the HTML page's order of preference."""
    candidates = []
    for figure in page.figures:
        files = _files(folder, figure)
        if files:
            candidates.append([Image(figure, FIGURE_TYPES[s], files[s].read_bytes()) for s in FIGURE_TYPES
                               if s in files])
    return candidates


def missing_figures(folder: Path) -> list[str]:
    """The stems of the figures the folder's page shows that have no file in the folder."""
    folder = Path(folder)
    return [figure.stem for figure in build_page(folder).figures if figure.svg is None and not _files(folder, figure)]


def report_paths(folder: Path, html: Path | None = None) -> tuple[Path, Path]:
    """(report.md, report.html) of ``folder``, or ``html``'s ``.md`` twin and ``html``; a ProblemError, before
    anything is written, for a target that is not a file to write (a folder, ``/dev/null``) or lies in no folder."""
    html = Path(html) if html is not None else Path(folder) / "report.html"
    if html.suffix != ".html":
        raise ProblemError(f"--out {html}: expected a file name ending in .html (its Markdown twin is FILE.md)")
    markdown = html.with_suffix(".md")
    for path in (html, markdown):
        if path.exists() and not path.is_file():
            raise ProblemError(f"--out {html}: {path} exists and is not a file")
        if not path.parent.is_dir():
            raise ProblemError(f"--out {html}: no folder {path.parent}")
    return markdown, html


def write_reports(folder: Path, html: Path | None = None) -> tuple[Path, Path]:
    """Write ``report.md`` and ``report.html`` (or ``html`` and its ``.md`` twin) of ``folder``; returns both.

    Figures a builder drew are saved first as ``stem.svg`` in the folder, so
    that both twins show them. Raises
    :class:`~cargo_opt.report.page.html.PageTooLarge` (after writing
    report.md, and removing the HTML page of an earlier run) when the page
    cannot be kept under the cap.
    """
    folder = Path(folder)
    markdown, html = report_paths(folder, html)
    page = build_page(folder)
    for figure in page.figures:
        if figure.svg is not None:
            write_text(folder / f"{figure.stem}.svg", figure.svg)
    relative = "" if markdown.parent.resolve() == folder.resolve() else f"{_relative(folder, markdown.parent)}/"
    names = {stem: relative + name for stem, name in _markdown_names(folder, page).items()}
    write_text(markdown, page_markdown(page, names))
    try:
        text = fit_html(page, _images(folder, page))
    except PageTooLarge:
        html.unlink(missing_ok=True)  # an earlier run's page would no longer be this result's
        raise
    write_text(html, text)
    return markdown, html


def _relative(folder: Path, start: Path) -> str:
    """``folder`` relative to ``start`` (POSIX form, for links)."""
    return Path(os.path.relpath(folder.resolve(), start.resolve())).as_posix()
