"""The compiled DOP853 integrator (the simulator's default method) against closed forms and CVODES.

Order of accuracy and dense-output error on a harmonic oscillator; integrand
jumps and kinks handled by switching functions (exact integrals, bounded
rejections); the same events, states and metrics as the CVODES path on Cargo
runs, including a run whose interpolated outputs once went wrong and one
that once never ended (a switch just before t_final), with the bound that
ends a step making no progress; the fallback to CVODES without a compiler.
"""

from __future__ import annotations

import functools
import math

import casadi as ca
import numpy as np
import pytest

from cargo_opt.models.cargo.paper.protocol import Protocol, run
from cargo_opt.hybrid import HybridSystem, Mode, Simulator, make_function, simulate, simulator_for
from cargo_opt.hybrid.compiled import CompiledModes, switching_functions
from cargo_opt.hybrid.simulation import simulator
from cargo_opt.models.cargo.statics import equilibrium


def oscillator(quadratures: bool = False, negative_stiffness: float = 1.0) -> HybridSystem:
    """x'' = −x (x > 0), −k x (x < 0, k = negative_stiffness); with quadratures ∫ (2 if x > 0 else −1) dt
    (jumps) and ∫ |ẋ| dt (kinks)."""
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", 1)
    stiffness = 1.0 if negative_stiffness == 1.0 else ca.if_else(x[0] > 0, 1.0, negative_stiffness)
    flow = make_function("flow", t, x, p, ca.vertcat(x[1], -stiffness * x[0]), "xdot")
    rates = make_function("rates", t, x, p, ca.vertcat(ca.if_else(x[0] > 0, 2.0, -1.0), ca.fabs(x[1])), "rates")
    mode = Mode("a", flow, quadratures=rates if quadratures else None)
    name = f"oscillator{'_q' if quadratures else ''}{'' if negative_stiffness == 1.0 else f'_k{negative_stiffness:g}'}"
    return HybridSystem(name, ("x", "v"), ("unused",), np.zeros(1),
                        {"a": mode}, quadrature_names=("signed_time", "path") if quadratures else ())


def test_eighth_order_steps_and_errors_proportional_to_the_tolerance():
    system = oscillator()
    steps, errors = [], []
    for rtol in (1e-10, 1e-11, 1e-12):
        result = simulate(system, [1.0, 0.0], "a", 20.0, rtol=rtol, atol=rtol, output_step=0.01)
        assert result.ok and result.stats["rejected_steps"] == 0
        steps.append(result.stats["steps"])
        errors.append(np.abs(result.x[:, 0] - np.cos(result.t)).max())  # dense output between the steps
        assert errors[-1] < 20 * rtol
    ratios = np.array(steps[1:]) / np.array(steps[:-1])
    assert np.all((ratios > 1.2) & (ratios < 1.45)), ratios  # 10^(1/8) = 1.33 per decade; order 5 gives 1.58
    assert errors[0] > 5 * errors[1] > 25 * errors[2]


def test_dense_output_is_as_accurate_as_the_step_ends():
    system = oscillator()
    coarse = simulate(system, [1.0, 0.0], "a", 20.0, rtol=1e-10, atol=1e-10, output_step=0.5)  # step ends
    fine = simulate(system, [1.0, 0.0], "a", 20.0, rtol=1e-10, atol=1e-10, output_step=0.001)  # interpolated
    assert fine.stats["steps"] == coarse.stats["steps"]  # outputs do not shorten the steps
    error_fine = np.abs(fine.x - np.column_stack([np.cos(fine.t), -np.sin(fine.t)])).max()
    error_coarse = np.abs(coarse.x - np.column_stack([np.cos(coarse.t), -np.sin(coarse.t)])).max()
    assert error_fine < 3 * error_coarse < 3e-9


def test_switching_functions_are_the_arguments_of_the_non_smooth_operations():
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    expr = ca.vertcat(ca.if_else(x[0] > 1, x[1], 2 * x[1]), ca.fabs(x[1] - t) + ca.fmax(x[0], 0.5), ca.sin(x[0]))
    found = switching_functions(expr, ca.vertcat(t, x))
    values = ca.Function("s", [t, x], [ca.vertcat(*found)])(0.3, [2.0, 5.0])
    assert sorted(np.abs(np.asarray(values).ravel()).tolist()) == pytest.approx([1.0, 1.5, 4.7])
    assert switching_functions(ca.sin(x[0]) * x[1], ca.vertcat(t, x)) == []


@pytest.mark.parametrize("apart", [False, True])
def test_integrand_jumps_and_kinks_are_integrated_exactly_with_few_rejections(apart):
    system = oscillator(quadratures=True)
    t_end = 20.0
    # cos t > 0 on |t − 2πk| < π/2: the time spent there, and ∫|sin t| dt = 2 per half period plus the rest
    positive = sum(max(0.0, min(t_end, 2 * math.pi * k + math.pi / 2) - max(0.0, 2 * math.pi * k - math.pi / 2))
                   for k in range(5))
    half_periods = math.floor(t_end / math.pi)
    exact = {"signed_time": 2 * positive - (t_end - positive),
             "path": 2 * half_periods + (1 - math.cos(t_end - math.pi * half_periods))}
    switches = 6 + 6  # sign changes of x (jumps: π/2 + kπ) and of ẋ (kinks: kπ, k ≥ 1) in 20 s
    errors = []
    for rtol in (1e-10, 1e-12):
        sim = Simulator(system, rtol=rtol, atol=rtol * 1e-2, quadratures_apart=apart)
        result = sim.run([1.0, 0.0], "a", t_end, output_step=0.1)
        assert result.ok
        errors.append(max(abs(result.quadratures[name] / value - 1) for name, value in exact.items()))
        # each step's local error may reach rtol·|q|: the global error stays within steps·rtol
        assert errors[-1] <= result.stats["steps"] * rtol
        if apart:  # the flow is smooth: steps with kinks take their quadratures from the pieces between them
            assert result.stats["quadrature_kinks"] == switches and result.stats["switch_splits"] == 0
            assert result.stats["rejected_steps"] <= 4
        else:
            assert result.stats["switch_splits"] == switches and result.stats["quadrature_kinks"] == 0
            assert result.stats["rejected_steps"] <= 4 * switches  # the splits included
    assert errors[1] < errors[0] / 10


def test_a_kinked_flow_is_stepped_to_its_switches():
    # x'' = −x for x > 0, −4x for x < 0 from (1, 0): a quarter of cos t, then half periods of π/2 (x < 0,
    # amplitude 1/2) and π (x > 0, amplitude 1); the flow kinks at x = 0, so steps end at its switches
    # even with the quadratures apart (which apply to smooth flows only)
    system = oscillator(quadratures=True, negative_stiffness=4.0)
    t_end = 10.0

    def exact(t: float) -> tuple[float, float]:
        if t <= math.pi / 2:
            return math.cos(t), -math.sin(t)
        t = (t - math.pi / 2) % (1.5 * math.pi)
        if t <= math.pi / 2:
            return -0.5 * math.sin(2 * t), -math.cos(2 * t)
        return math.sin(t - math.pi / 2), math.cos(t - math.pi / 2)

    crossings = [math.pi / 2 + 1.5 * math.pi * k + offset for k in range(3) for offset in (0.0, math.pi / 2)]
    crossings = [c for c in crossings if c < t_end]
    negative = sum(min(c + math.pi / 2, t_end) - c for c in crossings[::2])
    sim = Simulator(system, rtol=1e-11, atol=1e-13, quadratures_apart=True)
    result = sim.run([1.0, 0.0], "a", t_end, output_step=0.05)
    assert result.ok
    np.testing.assert_allclose(result.x, [exact(t) for t in result.t], rtol=0, atol=1e-9)
    assert result.quadratures["signed_time"] == pytest.approx(2 * (t_end - negative) - negative, rel=1e-10)
    # every sign change of x (the flow's and the jump integrand's switch) and of v (the |v| kinks, at x's
    # extremes) ends a step
    extremes = [c + math.pi / 4 for c in crossings[::2]] + [c + math.pi / 2 for c in crossings[1::2]]
    assert result.stats["switch_splits"] >= len(crossings) + len([e for e in extremes if e < t_end])
    assert result.stats["quadrature_kinks"] == 0


@pytest.fixture(scope="module")
def cargo_runs(cargo):
    """Two 12-cycle Cargo runs from the equilibrium (100 kg, 30 N m, 2.6 Hz) at rtol 1e-10: DOP853 and CVODES."""
    p = cargo.parameter_vector(payload_mass=100.0, amplitude=30.0, frequency=2.6)
    x0 = equilibrium(cargo, p).state
    return {method: simulate(cargo.system, x0, "roll", 12 / 2.6, p, rtol=1e-10, atol=1e-12, method=method,
                             output_step=1 / 520) for method in ("dop853", "adams")}


def test_cargo_events_states_and_quadratures_agree_with_cvodes(cargo_runs):
    ours, cvodes = cargo_runs["dop853"], cargo_runs["adams"]
    assert ours.ok and cvodes.ok and len(ours.events) > 30
    assert [(e.kind, e.mode_before, e.mode_after) for e in ours.events] == \
        [(e.kind, e.mode_before, e.mode_after) for e in cvodes.events]
    np.testing.assert_allclose(ours.event_times(), cvodes.event_times(), rtol=0, atol=1e-8)
    np.testing.assert_array_equal(ours.t, cvodes.t)
    np.testing.assert_allclose(ours.x, cvodes.x, rtol=0, atol=1e-6)  # every output sample, interpolated
    scale = np.abs(cvodes.q).max(axis=0)
    charge = ours.quadrature_names.index("current_charge")
    others = [k for k in range(len(scale)) if k != charge]
    np.testing.assert_allclose(ours.q[:, others] / scale[others], cvodes.q[:, others] / scale[others], rtol=0,
                               atol=1e-7)
    # ∫|I| dt: CVODES's value moves by ~2e-7 (relative) with the output grid at any tolerance (its
    # windows restart there, and the kinks of |I| are left to its error test); DOP853's does not
    np.testing.assert_allclose(ours.q[:, charge] / scale[charge], cvodes.q[:, charge] / scale[charge], rtol=0,
                               atol=1e-6)
    assert ours.stats["integrator_calls"] == 1 and ours.stats["quadrature_kinks"] > 0


def test_quadratures_apart_agree_with_quadratures_under_the_error_control(cargo):
    # Cargo's flows are smooth, its integrands kinked. With its quadratures apart, a step with a kink
    # (located on its interpolant) has the state alone under the error control and its quadratures from
    # their pieces between the kinks; against the default (steps split at every kink), the same events and
    # states, fewer steps, and quadratures about as accurate at the same tolerance: within ten times it, or
    # within twice the default's error (∫|I| dt, off by more in both)
    p = cargo.parameter_vector(payload_mass=100.0, amplitude=30.0, frequency=2.6)
    x0 = equilibrium(cargo, p).state

    def run(rtol: float, apart: bool = False):
        sim = Simulator(cargo.system, rtol=rtol, atol=rtol * 1e-2, quadratures_apart=apart)
        return sim.run(x0, "roll", 6 / 2.6, p, output_step=1 / 520)

    rtol = 1e-10
    apart, controlled, reference = run(rtol, apart=True), run(rtol), run(1e-13)
    assert apart.stats["quadrature_kinks"] > 0 and apart.stats["switch_splits"] == 0
    assert controlled.stats["switch_splits"] > 0 and controlled.stats["quadrature_kinks"] == 0
    assert apart.stats["steps"] < controlled.stats["steps"]
    np.testing.assert_allclose(apart.event_times(), controlled.event_times(), rtol=0, atol=1e-9)
    np.testing.assert_allclose(apart.x, controlled.x, rtol=0, atol=1e-8)
    scale = np.abs(reference.q).max(axis=0)
    error_apart, error_controlled = (np.abs(r.q - reference.q).max(axis=0) / scale for r in (apart, controlled))
    assert np.all(error_apart <= np.maximum(2 * error_controlled, 10 * rtol)), (error_apart, error_controlled)


def test_outputs_do_not_change_the_computed_trajectory(cargo):
    p = cargo.parameter_vector(payload_mass=100.0, amplitude=30.0, frequency=2.6)
    x0 = equilibrium(cargo, p).state
    coarse, fine = (simulate(cargo.system, x0, "roll", 0.6, p, rtol=1e-10, atol=1e-12, output_step=step)
                    for step in (0.05, 1 / 5200))
    assert coarse.quadratures == fine.quadratures
    np.testing.assert_array_equal(coarse.event_times(), fine.event_times())
    np.testing.assert_array_equal(coarse.x_final, fine.x_final)


def test_runs_through_the_shared_workspace_equal_runs_with_buffers_of_their_own(cargo, monkeypatch):
    """The simulator's runs reuse one set of buffers: a short run, a long one that grows them (with its event rows),
    then the short one again give the very numbers of runs that each make their own."""
    from cargo_opt.hybrid.compiled.session import Workspace
    from cargo_opt.hybrid.simulation import compiled_loop

    sim = simulator_for(cargo.system, rtol=1e-10, atol=1e-12)
    p = cargo.parameter_vector(payload_mass=100.0, amplitude=30.0, frequency=2.6)
    x0 = equilibrium(cargo, p).state
    cases = [(0.3, 0.05), (2.0, 1 / 5200), (0.3, 0.05)]
    shared = [sim.run(x0, "roll", t, p, output_step=step) for t, step in cases]
    assert compiled_loop.shared_workspace(sim.compiled_modes(), 50) is compiled_loop.shared_workspace(
        sim.compiled_modes(), 50)
    monkeypatch.setattr(compiled_loop, "shared_workspace", Workspace)  # a new workspace for every run
    alone = [sim.run(x0, "roll", t, p, output_step=step) for t, step in cases]
    for a, b in zip(shared, alone):
        assert a.quadratures == b.quadratures and a.mode_final == b.mode_final and len(a.events) == len(b.events)
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.event_times(), b.event_times())
    assert len(shared[1].events) > 0 and len(shared[1].t) > len(shared[0].t)  # the long run grew the buffers
    np.testing.assert_array_equal(shared[0].x, shared[2].x)


def test_a_run_whose_outputs_once_broke_matches_cvodes(cargo):
    # 52 N m, 2.4325 Hz: a jumping switching function once let a step restart 6 ms late, and an output
    # sample before that step was extrapolated (motor speed 6.8e7 rad/s, "limits exceeded")
    frequency = 2.432514053736
    protocol = Protocol(cycles=16, analysed=8)
    results = {method: run(cargo, 100.0, 52.0, frequency, protocol,
                           simulator=simulator_for(cargo.system, rtol=protocol.rtol, atol=protocol.atol,
                                                   method=method)) for method in ("dop853", "adams")}
    ours, cvodes = results["dop853"].summary, results["adams"].summary
    assert results["dop853"].classification == results["adams"].classification
    for key in ("max_motor_speed", "max_mean_abs_current", "max_hip_deflection", "tcot", "speed"):
        assert ours[key] == pytest.approx(cvodes[key], rel=1e-5), key


#: A standstill-protocol state of the 100 kg, 30 N m, 2.6 Hz gait at the start of its sixth torque period (the
#: fifth one-period run of the simulation that once hung), exactly (hexadecimal floats).
STALL_STATE = [float.fromhex(v) for v in (
    "0x1.33ae4e3c255e8p-9", "0x1.ae147ae147adbp-2", "0x1.b19fd6ac577c8p-3", "-0x1.5abe9f6c540adp-8",
    "0x1.9fe8c6efd9abcp-3", "-0x1.7a9a96228f4cfp-49", "-0x1.ef214e5a7d1a2p-2", "-0x1.8d9df3d4ccdb4p-2")]
STALL_T0 = float.fromhex("0x1.ec4ec4ec4ec54p+0")  # [s] ≈ 1.923 = 5 / 2.6


def stall_run(cargo, **options):
    """One torque period from STALL_STATE; its t_final, t0 + 1/f, lies 3 ulps after a torque switch at 6/f.

    The steps split at the quadratures' switches (the loop below needs a split).
    """
    p = cargo.parameter_vector(payload_mass=100.0, amplitude=30.0, frequency=2.6)
    sim = Simulator(cargo.system, rtol=1e-11, atol=1e-12, quadratures_apart=False, **options)
    return sim.run(STALL_STATE, "roll", STALL_T0 + 1 / 2.6, p, t0=STALL_T0)


def test_a_switch_within_the_minimum_step_of_t_final_ends_the_run(cargo):
    # the switch was split off the last step, the step stretched back to t_final over it, the switch found
    # again: an endless loop in the C call
    ours, cvodes = stall_run(cargo), stall_run(cargo, method="adams")
    assert ours.stats["switch_splits"] > 0
    assert ours.ok and cvodes.ok, (ours.message, cvodes.message)
    assert ours.t_final == cvodes.t_final == STALL_T0 + 1 / 2.6
    assert [(e.kind, e.mode_after) for e in ours.events] == [(e.kind, e.mode_after) for e in cvodes.events]
    np.testing.assert_allclose(ours.event_times(), cvodes.event_times(), rtol=0, atol=1e-8)
    np.testing.assert_allclose(ours.x_final, cvodes.x_final, rtol=0, atol=1e-7)
    assert ours.mode_final == cvodes.mode_final


def test_a_step_that_makes_no_progress_ends_the_run_with_a_failure(cargo, monkeypatch):
    # the driver compiled without the t_final rule above (its macro RK_SPLIT_AT_T_FINAL): the bound on
    # attempts per step stops the loop
    monkeypatch.setattr(simulator, "CompiledModes", functools.partial(CompiledModes, defines=("RK_SPLIT_AT_T_FINAL",)))
    result = stall_run(cargo, method="dop853")
    assert not result.ok and result.status == "integrator_failure"
    assert "no progress" in result.message and "'roll'" in result.message
    assert STALL_T0 < result.t_final < STALL_T0 + 1 / 2.6


def test_without_a_compiler_the_simulator_falls_back_to_cvodes(monkeypatch):
    monkeypatch.setenv("CARGO_OPT_JIT", "0")
    sim = Simulator(oscillator())
    assert sim.method == "adams" and sim.compiled_modes() is None
    assert sim.run([1.0, 0.0], "a", 1.0).ok
    assert Simulator(oscillator(), jit=False).method == "adams"
