"""Result pages: one content model per result folder, written as ``report.md`` and as a self-contained
``report.html``.

:mod:`~cargo_opt.report.page.model` is the content (sections, figures,
tables whose numbers point into result.json, checks, provenance, the raw
data); a kind's page builder is named by its registry entry
(:class:`~cargo_opt.problems.registry.ProblemKind`: the generic kinds' in
:mod:`~cargo_opt.report.page.kinds`, a robot's own among its kinds);
:mod:`~cargo_opt.report.page.folder` builds a folder's page and writes both
twins (Markdown by :mod:`cargo_opt.report.markdown`, HTML by
:mod:`~cargo_opt.report.page.html`).
"""
