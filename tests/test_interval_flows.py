"""The compiled node-interval flows with variational equations (hybrid/node_flows/compiled.py).

Checked against independent references: the event-driven simulator's
segment ends, CVODES's node integrators, and central finite differences of
the compiled flows' own values (every column, on intervals of every mode of a
gait, including intervals where the supply power jumps).
"""

import casadi as ca
import numpy as np
import pytest

from cargo_opt.models.cargo.paper.protocol import Protocol, run
from cargo_opt.hybrid.node_flows import CompiledFlows, CvodesFlows, flows_for


@pytest.fixture(scope="module")
def flows(cargo):
    return flows_for(cargo.system, integrator="compiled", rtol=1e-10, atol=1e-10)


@pytest.fixture(scope="module")
def segments(cargo):
    """The last six segments of a settled 100 kg gait (slip, roll, flight), with the run's parameters."""
    result = run(cargo, 100.0, 30.0, 2.6, Protocol(), keep_simulation=True)
    return result.p, result.simulation.segments[-6:]


def _interval(p, segment):
    return segment.x_start, np.concatenate([p, [segment.t_start, segment.t_end - segment.t_start]])


def test_compiled_flows_are_cached_per_system_and_settings(cargo, flows):
    assert isinstance(flows, CompiledFlows)
    assert flows_for(cargo.system, integrator="compiled", rtol=1e-10, atol=1e-10) is flows


def test_values_equal_the_simulator_and_cvodes(cargo, flows, segments):
    p, pieces = segments
    cvodes = flows_for(cargo.system, integrator="cvodes", rtol=1e-12, atol=1e-12)
    assert {s.mode for s in pieces} >= {"flight", "roll", "slip_forward"}
    for segment in pieces:
        x0, p_aug = _interval(p, segment)
        out = flows.step(segment.mode)(x0=x0, p=p_aug)
        xf, qf = np.asarray(out["xf"]).ravel(), np.asarray(out["qf"]).ravel()
        assert np.max(np.abs(xf - segment.x_end)) < 1e-8
        assert np.allclose(qf, segment.quadratures, rtol=1e-7, atol=1e-8)
        ref = cvodes.step(segment.mode)(x0=x0, p=p_aug)
        assert np.max(np.abs(xf - np.asarray(ref["xf"]).ravel())) < 1e-8
        assert np.allclose(qf, np.asarray(ref["qf"]).ravel(), rtol=1e-7, atol=1e-8)


def test_jacobian_equals_central_differences_in_every_column(cargo, segments):
    """∂(xf, qf)/∂(x0, p, τ, h), the switch jumps of the supply power included.

    At rtol 1e-12, so that the differences' integration noise (~1e-12 J over
    a step of 1e-6) stays below the bound; without the switch jumps the
    supply energy's τ-derivative was 5 % off.
    """
    p, pieces = segments
    nx = cargo.system.nx
    flows = flows_for(cargo.system, integrator="compiled", rtol=1e-12, atol=1e-12)
    worst = 0.0
    for segment in pieces:
        x0, p_aug = _interval(p, segment)
        p_aug[-1] *= 0.9  # not up to the event, where |I| can kink (differences across a kink are O(step))
        jac = flows.jacobian(segment.mode, x0, p_aug)
        point = np.concatenate([x0, p_aug])
        for k in range(point.size):
            step = 1e-6 * max(1.0, abs(point[k]))
            up, down = point.copy(), point.copy()
            up[k] += step
            down[k] -= step
            fd = (flows.values(segment.mode, up[:nx], up[nx:]) - flows.values(segment.mode, down[:nx], down[nx:])) \
                / (2 * step)
            error = np.max(np.abs(jac[:, k] - fd) / np.maximum(1.0, np.abs(fd)))
            worst = max(worst, error)
            assert error < 1e-4, (segment.mode, k, jac[:, k], fd)
    assert worst > 0  # the comparison ran


def test_state_rows_agree_with_cvodes_forward_sensitivities(cargo, flows, segments):
    """The state's derivatives are exact in both (the flows are smooth inside a mode)."""
    p, pieces = segments
    nx, npar = cargo.system.nx, cargo.system.np
    cvodes = flows_for(cargo.system, integrator="cvodes", rtol=1e-12, atol=1e-12)
    x_sym, p_sym = ca.MX.sym("x0", nx), ca.MX.sym("p", npar + 2)
    for segment in pieces:
        x0, p_aug = _interval(p, segment)
        xf = cvodes.step(segment.mode)(x0=x_sym, p=p_sym)["xf"]
        reference = np.asarray(ca.Function("j", [x_sym, p_sym], [ca.jacobian(xf, ca.vertcat(x_sym, p_sym))])(
            x0, p_aug))
        ours = flows.jacobian(segment.mode, x0, p_aug)[:nx]
        assert np.max(np.abs(ours - reference) / np.maximum(1.0, np.abs(reference))) < 1e-6


def test_casadi_jacobian_through_the_callbacks(cargo, flows, segments):
    """CasADi's AD of an MX graph over the step Functions uses their Jacobians (chain rule over two intervals)."""
    p, pieces = segments
    first, second = pieces[0], pieces[1]
    nx = cargo.system.nx
    x_sym = ca.MX.sym("x0", nx)
    end = flows.step(first.mode)(x0=x_sym, p=_interval(p, first)[1])["xf"]
    after = flows.step(second.mode)(x0=end, p=_interval(p, second)[1])["xf"]
    jac = np.asarray(ca.Function("j", [x_sym], [ca.jacobian(after, x_sym)])(first.x_start))
    mid = flows.values(first.mode, *_interval(p, first))[:nx]
    chain = flows.jacobian(second.mode, mid, _interval(p, second)[1])[:nx, :nx] \
        @ flows.jacobian(first.mode, *_interval(p, first))[:nx, :nx]
    assert np.allclose(jac, chain, rtol=1e-10, atol=1e-12)


def test_sampler_and_transition_matrix(cargo, flows, segments):
    p, pieces = segments
    segment = pieces[3]
    x0, p_aug = _interval(p, segment)
    samples = np.asarray(flows.sampler(segment.mode, 4)(x0=x0, p=p_aug)["xf"])
    assert samples.shape == (cargo.system.nx, 4)
    assert np.max(np.abs(samples[:, -1] - segment.x_end)) < 1e-8
    out = flows.transition_matrix(segment.mode)(x0=x0, p_aug=p_aug)
    assert np.allclose(np.asarray(out["stm"]), flows.jacobian(segment.mode, x0, p_aug)[:cargo.system.nx,
                                                                                        :cargo.system.nx])


def test_samples_of_an_interval_come_from_one_run_and_equal_cvodes(cargo, flows, segments):
    """Orbit samples: one run over the node interval, the samples from its dense output; the last is the node
    flow's own value to the bit, every one CVODES's at tight tolerances to the integrator's accuracy."""
    p, pieces = segments
    cvodes = flows_for(cargo.system, integrator="cvodes", rtol=1e-12, atol=1e-12)
    nx = cargo.system.nx
    for segment in pieces:
        x0, p_aug = _interval(p, segment)
        samples = flows.samples(segment.mode, x0, p_aug, 25)
        assert samples.shape == (nx, 25)
        assert np.array_equal(samples[:, -1], flows.values(segment.mode, x0, p_aug)[:nx])
        reference = np.asarray(cvodes.sampler(segment.mode, 25)(x0=x0, p=p_aug)["xf"])
        assert np.max(np.abs(samples - reference)) < 1e-8


def test_a_negative_interval_is_integrated_backwards(cargo, flows, segments):
    """Trial points past a sequence boundary have negative durations: forward then backward returns to the start."""
    p, pieces = segments
    x0, p_aug = _interval(p, pieces[3])
    end = flows.values(pieces[3].mode, x0, p_aug)[:cargo.system.nx]
    back = p_aug.copy()
    back[-2], back[-1] = p_aug[-2] + p_aug[-1], -p_aug[-1]
    assert np.max(np.abs(flows.values(pieces[3].mode, end, back)[:cargo.system.nx] - x0)) < 1e-8
    jac = flows.jacobian(pieces[3].mode, end, back)
    assert np.allclose(jac[:cargo.system.nx, :cargo.system.nx],
                       np.linalg.inv(flows.jacobian(pieces[3].mode, x0, p_aug)[:cargo.system.nx, :cargo.system.nx]),
                       rtol=1e-6, atol=1e-8)


def test_without_compilation_the_node_flows_are_cvodes(cargo, monkeypatch):
    monkeypatch.setenv("CARGO_OPT_JIT", "0")
    flows = flows_for(cargo.system, integrator="compiled", rtol=1e-9, atol=1e-9)
    assert isinstance(flows, CvodesFlows)
