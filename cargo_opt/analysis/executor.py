"""Where a sweep's points run: this process, local processes or a dask cluster (:class:`Executor`), and the check
of a dask scheduler's address.

Standard library only, apart from the sweep itself (:mod:`cargo_opt.analysis.sweep`): the problem files'
``execution`` section and the command line's ``--executor``/``--address`` options are checked without loading the
machinery that runs the points.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

EXECUTORS = ("local", "dask")


#: The form of a dask scheduler address: ``[protocol://]host:port`` (e.g. ``tcp://10.0.0.5:8786``).
_ADDRESS = re.compile(r"((tcp|tls|ucx|ws|wss)://)?(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):[0-9]{1,5}")


def address_problem(address: str) -> str:
    """Why ``address`` is not a dask scheduler address ("" when it is one)."""
    if _ADDRESS.fullmatch(address) and 0 < int(address.rsplit(":", 1)[1]) < 65536:
        return ""
    return (f"expected a dask scheduler address [protocol://]host:port with a port in 1..65535, e.g. "
            f"tcp://10.0.0.5:8786, got {address!r}")


@dataclass(frozen=True)
class Executor:
    """Where points are evaluated: ``kind`` local or dask; ``workers`` (None: all cores); dask ``address``."""

    kind: str = "local"
    workers: int | None = None
    address: str | None = None

    def __post_init__(self):
        if self.kind not in EXECUTORS:
            raise ValueError(f"executor must be one of {', '.join(EXECUTORS)}, got {self.kind!r}")
        if self.workers is not None and self.workers < 1:
            raise ValueError(f"workers must be at least 1, got {self.workers}")
        if self.address is not None and self.kind != "dask":
            raise ValueError("an address is only used by the dask executor")
        if self.address is not None and address_problem(self.address):
            raise ValueError(address_problem(self.address))

    @property
    def worker_count(self) -> int:
        return self.workers or os.cpu_count() or 1

    def describe(self) -> str:
        if self.kind == "dask":
            if self.address:
                return f"dask scheduler at {self.address}"
            return f"dask LocalCluster of {self.worker_count} processes"
        return "this process" if self.worker_count == 1 else f"{self.worker_count} local processes"
