"""The ``report.md`` every solve writes: what was solved, whether its checks passed, tables, figures, provenance.

One writer for every problem kind, so that all reports read alike: the
title and the problem's description, then a verdict line on the solve's own
checks (a check is a pass/fail statement the kind makes about its result:
a sweep without failed points, an orbit whose residual met its bound, an
optimum the simulator confirmed), then the kind's body (paragraphs and
Markdown tables), the figures, and the provenance.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence


@dataclass(frozen=True)
class Check:
    """One pass/fail statement about a result, with the numbers behind it."""

    name: str
    passed: bool
    detail: str = ""

    def as_dict(self) -> dict:
        return {"name": self.name, "passed": bool(self.passed), "detail": self.detail}


def verdict(checks: Sequence[Check]) -> str:
    """One line: every check passed, which failed, or that none apply."""
    if not checks:
        return "No checks apply to this kind of result."
    failed = [c.name for c in checks if not c.passed]
    if not failed:
        return "**The check passed.**" if len(checks) == 1 else f"**All {len(checks)} checks passed.**"
    return f"**{len(failed)} of {len(checks)} checks FAILED:** {', '.join(failed)}."


def embedded_figures(files: Sequence[Path]) -> list[str]:
    """File names to embed in the report: the PNG figures, or the SVG ones when no PNG was written."""
    return [f.name for f in files if f.suffix == ".png"] or [f.name for f in files if f.suffix == ".svg"]


def write_report(directory: Path, title: str, description: str | None, body: Sequence[str],
                 figures: Sequence[str] = (), checks: Sequence[Check] = (),
                 provenance_lines: Sequence[str] = ()) -> Path:
    """Write ``directory/report.md`` and return its path (empty body parts are left out)."""
    marks = "\n".join(f"- {'pass' if c.passed else 'FAIL'}: {c.name}" + (f" ({c.detail})" if c.detail else "")
                      for c in checks)
    parts = [f"# {title}", description or "", verdict(checks), marks, *body,
             *(f"![{name}]({name})" for name in figures)]
    if provenance_lines:
        parts.append("## Provenance\n\n" + "\n".join(f"- {line}" for line in provenance_lines))
    path = Path(directory) / "report.md"
    path.write_text("\n\n".join(part for part in parts if part) + "\n", encoding="utf-8")
    return path
