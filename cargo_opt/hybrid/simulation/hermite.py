"""Hermite cubics of guard values on one detection interval: first zero, hidden dip, dip suspects.

On an interval of relative position θ ∈ [0, 1] with end values w0, w1 and end
slopes (rate × interval length) m0, m1, the cubic Hermite interpolant is
p(θ) = w0 + m0 θ + b θ² + c θ³ with the coefficients of
:func:`hermite_coefficients`. The CVODES loop locates and detects events
with these; the compiled driver has its own C version of the dip test
(``hermite_dip`` in rk_driver.c).
"""

from __future__ import annotations

import math

import numpy as np

def hermite_coefficients(w0, w1, m0, m1):
    return -3 * w0 - 2 * m0 + 3 * w1 - m1, 2 * w0 + m0 - 2 * w1 + m1


_NINE = np.linspace(0.0, 1.0, 9)


def hermite_root(w0: float, w1: float, m0: float, m1: float) -> float:
    """θ ∈ [0, 1] of the first falling zero of the Hermite cubic going from w0 to w1 ≤ 0.

    Usually w0 > 0: the first sign change among nine equally spaced samples
    is refined by Newton steps kept inside it (bisection otherwise); a cubic
    has at most three zeros, so only two within 1/8 of each other could be
    confused. With w0 ≤ 0 (a guard armed at zero on mode entry, rising
    first) the zero where it falls back may lie arbitrarily close to 0, so
    all real zeros are computed and the first falling one is taken.
    """
    b, c = hermite_coefficients(w0, w1, m0, m1)
    if w0 <= 0:
        roots = np.roots([c, b, m0, w0])
        roots = roots.real[(np.abs(roots.imag) <= 1e-9 * np.abs(roots)) & (roots.real > 0) & (roots.real <= 1)]
        falling = roots[m0 + 2 * b * roots + 3 * c * roots**2 <= 0]
        return float(falling.min()) if falling.size else 0.0
    theta = _NINE
    values = w0 + theta * (m0 + theta * (b + theta * c))
    k = int(np.argmax(values <= 0))
    lo, hi = float(theta[k - 1]), float(theta[k])
    x = lo + values[k - 1] * (hi - lo) / (values[k - 1] - values[k])
    for _ in range(30):
        value, slope = w0 + x * (m0 + x * (b + x * c)), m0 + x * (2 * b + 3 * c * x)
        lo, hi = (x, hi) if value > 0 else (lo, x)
        step = x - value / slope if slope != 0 else lo - 1.0
        following = step if lo < step < hi else 0.5 * (lo + hi)
        if abs(following - x) <= 1e-14:
            return following
        x = following
    return x


def hermite_dip(w0: float, w1: float, m0: float, m1: float) -> float | None:
    """θ ∈ (0, 1) of the minimum of the Hermite cubic if it dips below zero between w0, w1 > 0, else None.

    A dip needs the guard falling at the start (m0 < 0) and rising at the
    end (m1 > 0); p'(θ) = m0 + 2bθ + 3cθ² then has exactly one root in (0, 1).
    """
    if not (w0 > 0 and w1 > 0 and m0 < 0 < m1):
        return None
    b, c = hermite_coefficients(w0, w1, m0, m1)
    disc = math.sqrt(max(4 * b * b - 12 * c * m0, 0.0))
    q = -(2 * b + math.copysign(disc, b)) / 2  # stable quadratic formula; q ≠ 0 as m0 < 0 < m1
    roots = [m0 / q] + ([q / (3 * c)] if c != 0 else [])
    theta = min((r for r in roots if 0 < r < 1), default=0.5)
    return theta if w0 + m0 * theta + b * theta**2 + c * theta**3 < 0 else None


def dip_suspects(w: np.ndarray) -> np.ndarray:
    """Intervals (guards × n) next to a positive discrete minimum of w that could hide a dip below zero.

    ``w`` (guards × (n+1)) holds oriented guard values at the window start
    and its n grid points. A point is a discrete minimum when no neighbour is
    lower (window ends have one neighbour); it is suspect when positive and
    smaller than twice the larger change to a neighbour, so that a dip to zero
    within one interval is plausible. Both intervals next to it are flagged.
    Infinite values (grazing two-sided guards) are never suspect.
    """
    with np.errstate(invalid="ignore"):  # ∞ − ∞
        step = w[:, 1:] - w[:, :-1]
        change = np.abs(step)
        if np.all(w.min(axis=1) >= 2 * change.max(axis=1)):  # the usual case: far from zero everywhere
            return np.zeros(step.shape, dtype=bool)
        minimum = w > 0
        minimum[:, 1:] &= step <= 0  # not above the previous point
        minimum[:, :-1] &= step >= 0  # not above the next one
        if not minimum.any():
            return np.zeros(step.shape, dtype=bool)
        nearby = np.empty(w.shape)
        nearby[:, 0], nearby[:, -1] = change[:, 0], change[:, -1]
        np.maximum(change[:, :-1], change[:, 1:], out=nearby[:, 1:-1])
        suspect = minimum & (w < 2 * nearby)
    return suspect[:, :-1] | suspect[:, 1:]
