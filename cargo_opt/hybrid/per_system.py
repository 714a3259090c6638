"""Objects built for one hybrid system (simulators, node flows), kept as long as the system lives."""

from __future__ import annotations

import weakref
from typing import Callable, Hashable, TypeVar

from cargo_opt.hybrid.system import HybridSystem

T = TypeVar("T")


class PerSystemCache:
    """A cache keyed by system object and settings; a system's entries are dropped with it.

    A system must not be changed after its first use: the entries are built
    from it once (:meth:`get`).
    """

    def __init__(self):
        self._entries: dict[int, dict[Hashable, object]] = {}

    def get(self, system: HybridSystem, key: Hashable, build: Callable[[], T]) -> T:
        """The entry of ``system`` under ``key``, built by ``build()`` on first use."""
        if id(system) not in self._entries:
            self._entries[id(system)] = {}
            weakref.finalize(system, self._entries.pop, id(system), None)
        entries = self._entries[id(system)]
        if key not in entries:
            entries[key] = build()
        return entries[key]

    def entries(self, system: HybridSystem) -> list:
        """Everything kept for ``system`` so far."""
        return list(self._entries.get(id(system), {}).values())
