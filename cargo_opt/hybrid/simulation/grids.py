"""Output and detection grids of a simulation run (times in s).

:class:`FreeGrid` (no ``output_step``: every grid point is output) and
:class:`FixedGrid` (an output lattice t0 + k·output_step refined to the
detection step) give the CVODES loop its windows (:meth:`next_window`) and
the compiled driver its detection lattice (:meth:`lattice`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Window:
    """One integrator call: intervals of h [s] from t_s to ``times`` (output flags the output points)."""

    t_s: float
    h: float
    times: np.ndarray
    output: np.ndarray

    @property
    def n(self) -> int:
        return len(self.times)


class FreeGrid:
    """n equal intervals per window, the last window stretched or shrunk to end at t_final.

    Every grid point is output, and so are both sides of every event.
    """

    records_events = True

    def __init__(self, t0: float, t_final: float, n: int, detect_step: float):
        self.t0, self.t_final, self.n, self.detect_step = t0, t_final, n, detect_step

    def lattice(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, output flags) of the compiled integrator: t0 + k·detect_step and t_final, all output."""
        count = max(0, math.ceil((self.t_final - self.t0) / self.detect_step - 1e-9))
        times = self.t0 + self.detect_step * np.arange(1, count + 1)
        times = np.append(times[times < self.t_final], self.t_final)
        return times, np.ones(times.size, dtype=bool)

    def next_window(self, t: float, length: float, at_most: bool = False) -> Window:
        """The window of about ``length`` [s] starting at ``t`` (``at_most``: see FixedGrid)."""
        last = self.t_final - t <= 1.5 * length
        h = (self.t_final - t if last else length) / self.n
        times = t + h * np.arange(1, self.n + 1)
        if last:
            times[-1] = self.t_final
        return Window(t, h, times, np.ones(self.n, dtype=bool))

    def records_start(self, t: float) -> bool:
        """Whether the state at a segment start (t0 or just after an event) is output."""
        return True


class FixedGrid:
    """Windows aligned to the lattice t0 + j·spacing, spacing = output_step/m ≤ the detection step.

    Every m-th lattice point and t_final are output points. Every window has
    n equal intervals. From a lattice point it covers k lattice intervals, k
    the largest divisor of n that fits the requested length and ends before
    the last lattice interval, so that every (n/k)-th grid point is a lattice
    point; off the lattice (after an event), for a request shorter than one
    lattice interval and for the last interval (which ends exactly at
    t_final), it runs to the next lattice point or for the requested length.
    """

    records_events = False

    def __init__(self, t0: float, t_final: float, output_step: float, detect_step: float, n: int):
        self.m = max(1, math.ceil(output_step / detect_step - 1e-9))
        self.spacing = output_step / self.m
        last = max(0, math.floor((t_final - t0) / self.spacing + 1e-9))
        times = t0 + self.spacing * np.arange(last + 1)
        if t_final - times[-1] > 1e-12 * max(1.0, abs(t_final)):
            times = np.append(times, t_final)
        times[-1] = max(t_final, t0)
        self.times = times
        self.n = n
        self.divisors = [k for k in range(1, n + 1) if n % k == 0]
        self.k = np.arange(1, n + 1)
        self.next_start_output = 0  # first lattice index a segment start may still output

    def _is_output(self, j):
        return (j % self.m == 0) | (j == len(self.times) - 1)

    def lattice(self) -> tuple[np.ndarray, np.ndarray]:
        """(times, output flags) of the compiled integrator: the lattice and its output points."""
        return self.times, self._is_output(np.arange(len(self.times)))

    def next_window(self, t: float, length: float, at_most: bool = False) -> Window:
        """The window of about ``length`` [s] starting at ``t`` (t0 ≤ t < t_final).

        Its lattice intervals are rounded up to a divisor of n (see
        :meth:`_divisor`), or down with ``at_most`` (a retry after a failure,
        which must be shorter than the failed window).
        """
        i = int(np.searchsorted(self.times, t, side="right"))  # first lattice point after t
        last = len(self.times) - 1
        aligned = self.times[i - 1] == t and i < last
        intervals = length / self.spacing
        wanted = math.floor(intervals + 1e-9) if at_most else math.ceil(intervals - 1e-9)
        wanted = min(last - i, wanted) if aligned else 0
        k = self.k
        if wanted == 0:
            end = self.times[i] if length >= self.times[i] - t else t + length
            h = (end - t) / self.n
            times = t + h * k
            times[-1] = end
            output = (k == self.n) & (end == self.times[i]) & self._is_output(i)
            return Window(t, h, times, output)
        divisor = max(d for d in self.divisors if d <= wanted) if at_most else self._divisor(wanted, last - i)
        per = self.n // divisor  # grid intervals per lattice interval
        h = self.spacing / per
        times = t + h * k
        on_lattice = k % per == 0
        lattice = i - 1 + k // per
        times[on_lattice] = self.times[lattice[on_lattice]]
        return Window(t, h, times, on_lattice & self._is_output(lattice))

    def _divisor(self, wanted: int, available: int) -> int:
        """Lattice intervals of a window: the smallest divisor of n ≥ wanted (n if none), at most ``available``.

        Rounding up: integrating a few lattice intervals past the expected
        event costs less than the extra window (a CVODES restart) that
        rounding down would need to reach it.
        """
        up = next((d for d in self.divisors if d >= wanted), self.n)
        return up if up <= available else max(d for d in self.divisors if d <= available)

    def records_start(self, t: float) -> bool:
        """Whether t (t0, or an event exactly on the lattice) is an output point not yet output."""
        j = int(np.searchsorted(self.times, t))
        if j < len(self.times) and self.times[j] == t and j >= self.next_start_output and self._is_output(j):
            self.next_start_output = j + 1
            return True
        return False

