"""``python -m cargo_opt``: the same as the ``cargo-opt`` command."""

from cargo_opt.cli import main

raise SystemExit(main())
