"""The page builders of the result kinds, registered on import (one module per family of kinds).

:mod:`.design` holds the builders of the design-study and co-design kinds,
written against their described result.json ahead of the kinds themselves.
"""

from cargo_opt.report.page.kinds import design, gait, optimum, runs  # noqa: F401  (register the builders)
