"""The event rules stated once, and the compiled driver held to them; the driver's build and interface.

``simulation.rules.entry_rule`` (which guards fire, are armed or graze on
entering a mode) and ``system.first_admissible`` (which outcome an event
takes) are the Python statement of the rules; the CVODES loop calls them, and
the compiled driver's own ``rk_entry_rule`` and ``rk_first_admissible`` are
compared with them here on many guard configurations, at and around zero;
its ``rk_guard_values`` (the orbit checks' guards) with the guards' Functions.
The driver compiles without warnings, its status codes come from its header,
and a ctypes mirror out of step with ``rk_call`` is refused at load time.
"""

from __future__ import annotations

import ctypes
import itertools
import shutil

import numpy as np
import pytest

from cargo_opt.hybrid.compiled import CompiledModes, interface, library
from cargo_opt.hybrid.simulation.rules import entry_rule
from cargo_opt.hybrid.system import OUTCOME_TOLERANCE, first_admissible
from cargo_opt.models.bouncing_ball import bouncing_ball

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="the compiled driver needs the C compiler")

TAU, EPS = 1e-9, 1e-9


@pytest.fixture(scope="module")
def driver():
    """A loaded driver library (the bouncing ball's; the rules do not depend on the system)."""
    return CompiledModes(bouncing_ball(9.81, 0.8, 0.01, 3.0)).library


def _c_entry(driver, g, r, directions, tau=TAU, eps=EPS):
    n = len(g)
    dirs = np.ascontiguousarray(directions, dtype=np.intc)
    g, r = np.ascontiguousarray(g, dtype=float), np.ascontiguousarray(r, dtype=float)
    orient, offset = np.zeros(n), np.zeros(n)
    two_sided, armed, grazing = (np.zeros(n, dtype=np.intc) for _ in range(3))
    ip, dp = interface.INT_P, interface.DOUBLE_P
    fire = driver.rk_entry_rule(
        ctypes.c_int(n), dirs.ctypes.data_as(ip), g.ctypes.data_as(dp), r.ctypes.data_as(dp), ctypes.c_double(tau),
        ctypes.c_double(eps), orient.ctypes.data_as(dp), two_sided.ctypes.data_as(ip), armed.ctypes.data_as(ip),
        grazing.ctypes.data_as(ip), offset.ctypes.data_as(dp))
    return orient, two_sided.astype(bool), armed.astype(bool), grazing.astype(bool), offset, None if fire < 0 else fire


def _assert_same_entry(driver, g, r, directions):
    ours = entry_rule(np.asarray(g, float), np.asarray(r, float), np.asarray(directions), TAU, EPS)
    orient, two_sided, armed, grazing, offset, fire = _c_entry(driver, g, r, directions)
    np.testing.assert_array_equal(orient, ours.orientation)
    np.testing.assert_array_equal(two_sided, ours.two_sided)
    np.testing.assert_array_equal(armed, ours.armed)
    np.testing.assert_array_equal(grazing, ours.grazing)
    np.testing.assert_array_equal(offset, ours.offset)
    assert fire == ours.fire


#: Guard values and rates at and around the zero tolerance ε and the look-ahead τ (not on exact ties).
VALUES = [0.0, 0.4 * EPS, -0.4 * EPS, 1.7 * EPS, -1.7 * EPS, 3.3 * EPS, -3.3 * EPS, 2e-6, -2e-6, 0.5, -0.5]
RATES = [0.0, 0.3, -0.3, 1.6, -1.6, 4.1, -4.1, 1e3, -1e3, 1e-12, -1e-12]


def test_the_entry_rule_of_the_driver_is_the_stated_one_at_and_around_zero(driver):
    cases = np.array(list(itertools.product(VALUES, RATES, (-1, 0, 1))))
    # guard by guard (each its own call: fire is then the guard's own verdict) and all at once
    for g, r, direction in cases:
        _assert_same_entry(driver, [g], [r], [int(direction)])
    _assert_same_entry(driver, cases[:, 0], cases[:, 1], cases[:, 2].astype(int))


def test_the_entry_rule_of_the_driver_is_the_stated_one_on_random_guards(driver):
    rng = np.random.default_rng(11)
    for _ in range(300):
        n = int(rng.integers(1, 6))
        scale = 10.0 ** rng.uniform(-11, 0, size=(2, n))
        g, r = rng.choice([-1, 1], size=(2, n)) * scale * np.array([[1.0], [1e3]])
        g[rng.random(n) < 0.2] = 0.0
        _assert_same_entry(driver, g, r, rng.integers(-1, 2, size=n))


def test_the_outcome_rule_of_the_driver_is_the_stated_one(driver):
    rng = np.random.default_rng(5)
    for _ in range(500):
        sizes = rng.integers(0, 4, size=int(rng.integers(1, 5)))
        blocks = [None if size == 0 else rng.normal(0.0, 3 * OUTCOME_TOLERANCE, size) for size in sizes]
        for block in blocks:
            if block is not None and rng.random() < 0.1:
                block[0] = np.nan  # not admissible, in either
        flat = np.ascontiguousarray(np.concatenate([b for b in blocks if b is not None] or [np.zeros(1)]))
        counts = np.ascontiguousarray(sizes, dtype=np.intc)
        chosen = driver.rk_first_admissible(ctypes.c_int(len(sizes)), counts.ctypes.data_as(interface.INT_P),
                                            flat.ctypes.data_as(interface.DOUBLE_P), ctypes.c_double(OUTCOME_TOLERANCE))
        expected = first_admissible(blocks)
        assert (None if chosen < 0 else chosen) == expected, (sizes, blocks)


def test_the_driver_compiles_without_warnings(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("CARGO_OPT_JIT_CACHE", str(tmp_path))
    with caplog.at_level("WARNING", logger="cargo_opt.hybrid.jit"):
        CompiledModes(bouncing_ball(9.81, 0.7, 0.02, 2.0))
    assert "-Wall" in library.DRIVER_WARNINGS and "-Wextra" in library.DRIVER_WARNINGS
    assert not caplog.records, [r.getMessage() for r in caplog.records]


def test_the_status_codes_come_from_the_header():
    assert interface.STATUS["REACHED"] == interface.REACHED == 0
    assert {"LOG_FULL", "NO_OUTCOME", "ZENO", "MAX_EVENTS", "STEP_TOO_SMALL", "NO_PROGRESS"} <= set(interface.STATUS)
    assert f"{interface.STATUS['ZENO']}" in interface.DRIVER_HEADER.read_text()


def test_the_ctypes_mirror_matches_the_library_and_a_wrong_one_is_refused(driver, monkeypatch):
    assert interface.library_layout(driver) == interface.mirror_layout()
    interface.check_layout(driver)
    fields = list(interface.RkCall._fields_)
    fields[3], fields[4] = fields[4], fields[3]  # two fields swapped

    class Swapped(ctypes.Structure):
        _fields_ = fields

    monkeypatch.setattr(interface, "RkCall", Swapped)
    with pytest.raises(RuntimeError, match="rk_call layout"):
        interface.check_layout(driver)


def test_a_guard_clearly_past_zero_at_entry_fires_whatever_its_rate(driver):
    """A mode entered clearly outside a one-sided guard's side (a stance mode with λ_N < 0) is left at once,
    even with the guard on its way back; at zero it is armed instead, and a two-sided guard never fires."""
    for g, r, direction in itertools.product((-0.5, -2e-6, 0.0), (0.0, 4.1, 1e3), (-1, 1)):
        value, rate = -direction * g, -direction * r  # oriented: w = g, ẇ = r
        _assert_same_entry(driver, [value], [rate], [direction])
        fire = entry_rule(np.array([value]), np.array([rate]), np.array([direction]), TAU, EPS).fire
        assert fire == (0 if g < 0 and abs(g) > EPS + abs(r) * TAU else None), (g, r, direction)
    assert entry_rule(np.array([-0.5]), np.array([1e3]), np.array([0]), TAU, EPS).fire is None


def test_the_compiled_guard_values_equal_the_guard_functions_along_a_run(cargo):
    """An orbit's samples are checked against its guards by the simulator's compiled code: the same values as the
    guards' CasADi Functions (to round-off) in every mode, on the states of a run through every mode."""
    from cargo_opt.hybrid.simulation import simulator_for
    from cargo_opt.models.cargo.paper.protocol import Protocol, run

    result = run(cargo, 100.0, 30.0, 2.6, Protocol(cycles=8, analysed=4), keep_simulation=True)
    sim, p = result.simulation, result.p
    compiled = simulator_for(cargo.system).compiled_modes()
    modes = np.asarray(sim.mode)
    assert set(modes) >= {"flight", "roll", "slip_forward"}
    for mode in set(modes):
        t, x = sim.t[modes == mode], sim.x[modes == mode]
        values = compiled.guard_values(mode, t, x, p)
        for index, guard in enumerate(cargo.system.modes[mode].guards):
            reference = np.asarray(guard.function.map(t.size)(t[None, :], x.T, p)).ravel()
            # to round-off on the guard's own scale, as the orbit checks' tolerance is (a friction guard μN − |T|
            # cancels near zero)
            scale = max(1.0, float(np.max(np.abs(reference))))
            assert np.max(np.abs(values[:, index] - reference)) <= 1e-12 * scale, (mode, guard.kind)
