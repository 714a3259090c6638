"""Result pages: one content model per result folder, written as ``report.md`` and as a self-contained
``report.html``.

:mod:`~cargo_opt.report.page.model` is the content (sections, figures,
tables whose numbers point into result.json, checks, provenance, the raw
data); :mod:`~cargo_opt.report.page.registry` holds one page builder per
result kind (:mod:`~cargo_opt.report.page.kinds`);
:mod:`~cargo_opt.report.page.folder` builds a folder's page and writes both
twins (Markdown by :mod:`cargo_opt.report.markdown`, HTML by
:mod:`~cargo_opt.report.page.html`).
"""
