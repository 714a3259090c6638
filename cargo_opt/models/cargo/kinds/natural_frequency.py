"""Problem kind ``natural_frequency``: Eq. 17 and the linearised model against payload (Fig. 8).

Keys (besides ``description``, ``model``, ``outputs``): ``payloads``, a
list of payload masses [kg] or a ``{start, stop, step}`` range. Its record
is :class:`~cargo_opt.models.cargo.paper.natural_frequency.NaturalFrequencyRecord` (a row per payload). Writes
``table.csv``, ``result.json`` (the record, checks and provenance),
``natural_frequency.<format>`` and ``report.md`` into the output folder.
The payload table is computed and written by
:mod:`~cargo_opt.models.cargo.kinds.natural_frequency_solve`.
"""

from __future__ import annotations

from cargo_opt.models.cargo.kinds.keys import PAYLOADS, cargo_check
from cargo_opt.problems.registry import ProblemKind
from cargo_opt.problems.schema import Key

KIND = ProblemKind(
    name="natural_frequency",
    summary="natural frequency of the standing robot against payload: Eq. 17 and the linearised model (Fig. 8)",
    keys={"payloads": Key(PAYLOADS, "payload masses to analyse [kg]")},
    solve="cargo_opt.models.cargo.kinds.natural_frequency_solve:solve",
    record="cargo_opt.models.cargo.paper.natural_frequency:NaturalFrequencyRecord",
    page="cargo_opt.models.cargo.kinds.pages.runs:natural_frequency_page",
    check=cargo_check(),
)
