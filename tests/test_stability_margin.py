"""The stability margin ρ(M) ≤ ρ_max: exact second derivatives of the node flows, the exact gradient of ρ̃, the NLPs.

The second-order node flows are checked against central differences of the
first-order (variational) Jacobians; the margin's gradient against central
differences of re-solved orbits (Richardson-extrapolated, so that the
truncation error is far below the tolerance); the constrained optima at
100 kg by their active rows, the re-solved Floquet multipliers and the
simulator.
"""

import casadi as ca
import numpy as np
import pytest
import scipy.linalg

from cargo_opt.models.cargo.cache import cargo_model
from cargo_opt.models.cargo.paper.protocol import Protocol
from cargo_opt.hybrid import HybridSystem, Mode
from cargo_opt.hybrid.floquet import floquet
from cargo_opt.hybrid.monodromy_derivative import MonodromyDerivative
from cargo_opt.hybrid.node_flows import SecondOrderFlows, clear_flow_caches, flows_for, second_order_flows_for
from cargo_opt.hybrid.shooting import solve_periodic_orbit
from cargo_opt.optimisation.min_tcot import MinTcotOptions, MinTcotProblem
from cargo_opt.optimisation.gait_finder import find_optimum, first_gait

#: Tight integrator tolerances for the difference checks (their noise enters divided by the step).
TIGHT = MinTcotOptions(nodes_per_segment=2, rtol=1e-12, atol=1e-12, max_spectral_radius=0.9)


@pytest.fixture(scope="module")
def sine():
    return cargo_model({})


@pytest.fixture(scope="module")
def start(sine):
    gait, scan = first_gait(sine, 100.0, Protocol(), TIGHT)
    assert gait is not None, scan.tries
    return gait


def _richardson(function, step: float):
    """Central differences of ``function`` at 0 with steps h and h/2, extrapolated: error O(h⁴)."""
    coarse, fine = ((function(h) - function(-h)) / (2 * h) for h in (step, step / 2))
    return (4 * fine - coarse) / 3


def test_second_order_flows_equal_differences_of_first_order_jacobians(sine, start):
    """δS and δx_f along a direction of (x0, p, τ, h) in every mode of the orbit, against the variational flows."""
    system = sine.system
    first = flows_for(system, integrator="compiled", rtol=1e-12, atol=1e-12)
    second = second_order_flows_for(system, rtol=1e-12, atol=1e-12)
    orbit = start.orbit
    taus = orbit.problem.node_times(orbit.durations, orbit.p)
    rng = np.random.default_rng(1)
    for j, mode in enumerate(orbit.sequence.modes):
        x0 = orbit.nodes[j, 0]
        p_aug = np.concatenate([orbit.p, [taus[j, 0], orbit.durations[j] / orbit.problem.layout.nodes]])
        direction = rng.standard_normal(p_aug.size + system.nx) * np.concatenate([
            np.maximum(np.abs(x0), 0.1), np.maximum(np.abs(orbit.p), 1e-2), [0.01, 0.01 * p_aug[-1]]])
        x_end, stm, d_end, d_stm = second.directional(mode, x0, p_aug, direction)
        exact = first.jacobian(mode, x0, p_aug)
        assert np.max(np.abs(stm - exact[:system.nx, :system.nx])) <= 1e-9 * np.max(np.abs(stm))
        assert np.max(np.abs(d_end - exact[:system.nx] @ direction)) <= 1e-9 * np.max(np.abs(d_end))
        central = _richardson(lambda s: first.jacobian(mode, x0 + s * direction[:system.nx],  # noqa: B023 (used here)
                                                       p_aug + s * direction[system.nx:])  # noqa: B023
                              [:system.nx, :system.nx],
                              3e-4)
        assert np.max(np.abs(central - d_stm)) <= 1e-6 * np.max(np.abs(d_stm)), mode
    clear_flow_caches(system)  # the first-order flows forget their values; the second-order ones keep none
    assert not any(first.cache.values()) and not any(first.jacobians.values())


def test_second_order_flows_by_cvodes_where_compilation_is_off(sine, start, monkeypatch):
    """The fallback integrates the same second-order system: the same δS to its tolerance."""
    compiled = second_order_flows_for(sine.system, rtol=1e-10, atol=1e-10)
    monkeypatch.setenv("CARGO_OPT_JIT", "0")
    fallback = SecondOrderFlows(sine.system, 1e-10, 1e-10)
    orbit = start.orbit
    p_aug = np.concatenate([orbit.p, [orbit.t_section, orbit.durations[0]]])
    direction = np.linspace(-1.0, 1.0, sine.system.nx + p_aug.size)
    for ours, theirs in zip(compiled.directional(orbit.sequence.modes[0], orbit.nodes[0, 0], p_aug, direction),
                            fallback.directional(orbit.sequence.modes[0], orbit.nodes[0, 0], p_aug, direction)):
        assert np.max(np.abs(ours - theirs)) <= 1e-7 * max(1.0, np.max(np.abs(ours)))


def test_second_order_flows_refuse_a_flow_with_switches():
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x"), ca.SX.sym("p")
    flow = ca.Function("f", [t, x, p], [-ca.fabs(x) * p])
    system = HybridSystem("kinked", ("x",), ("p",), np.array([1.0]), {"only": Mode("only", flow)})
    with pytest.raises(ValueError, match="switch"):
        SecondOrderFlows(system, 1e-10, 1e-10)


def test_the_saltation_monodromy_is_floquets(start):
    orbit = start.orbit
    derivative = MonodromyDerivative(orbit.problem)
    z = np.concatenate([orbit.nodes.ravel(), orbit.durations, orbit.shift])
    m = derivative(z, orbit.p)
    assert np.max(np.abs(m - floquet(orbit).monodromy)) <= 1e-8 * np.max(np.abs(m))
    left, right = np.ones(m.shape[0]), np.arange(m.shape[0], dtype=float)
    assert not np.any(derivative.gradient(z, orbit.p, left, right, np.zeros((z.size + orbit.p.size, 1))))


def test_the_margin_gradient_is_the_eigenvector_contraction_of_differences_of_the_monodromy(sine, start):
    """Off the orbit, ∂ρ/∂e = Re(conj(μ)/|μ| · wᴴ δM_e v / wᴴ v), δM_e by differences of M along every unknown.

    The contraction along the factors must give what the full derivative
    δM of every unknown gives; δM_e here by Richardson-extrapolated central
    differences of M itself (first-order node flows only).
    """
    problem = MinTcotProblem(sine, start.orbit.as_guess(), start.p, TIGHT)
    margin = problem.stability
    rng = np.random.default_rng(3)
    w = problem.w0 + 1e-3 * rng.standard_normal(problem.w0.size) * np.maximum(np.abs(problem.w0), 1e-2)
    rho, gradient = margin.evaluate(w)
    z, p = w[:problem.nz], margin.parameters(w[margin.a_slice])
    keep = np.ix_(margin.keep, margin.keep)
    values, left, right = scipy.linalg.eig(margin.monodromy(z, p)[keep], left=True, right=True)
    k = int(np.argmax(np.abs(values)))
    mu, left, right = values[k], left[:, k].conj(), right[:, k]
    assert rho == pytest.approx(abs(mu), rel=1e-14)
    zp, expected = np.concatenate([z, p]), []
    for column, unit in enumerate(margin.units.T):
        scale = max(abs(w[margin.columns[column]]), 0.1)
        d_m = _richardson(lambda s: margin.monodromy((zp + s * unit)[:problem.nz],  # noqa: B023 (called at once)
                                                     (zp + s * unit)[problem.nz:]),  # noqa: B023
                          3e-3 * scale)[keep]
        expected.append(np.real(np.conj(mu) / abs(mu) * (left @ d_m @ right) / (left @ right)))
    expected = np.array(expected)
    assert np.max(np.abs(gradient - expected)) <= 1e-8 * np.max(np.abs(expected))


def _gradient_check(model, guess, p, options):
    """The margin at an exact orbit: (ρ, its exact dρ̃/da along the orbit manifold, differences of re-solved orbits).

    The exact gradient over (z, a) is projected on the manifold's tangents
    (dz*/da = −c_z⁻¹ c_a); the differences are of the Floquet spectral radius
    (saltation matrices of the first-order flows) of orbits re-solved by the
    shooting solver at a ± h, Richardson-extrapolated.
    """
    problem = MinTcotProblem(model, guess, p, options)
    margin, shooting = problem.stability, problem.shooting
    solve = lambda q: solve_periodic_orbit(model.system, q, guess, options=shooting.options)  # noqa: E731
    orbit = solve(p)
    assert orbit.success, orbit.message
    w = problem.w0.copy()
    w[:problem.nz] = orbit.z
    rho, gradient = margin.evaluate(w)
    assert np.isfinite(rho) and np.all(np.isfinite(gradient))
    z, q = ca.MX.sym("z", problem.nz), ca.MX.sym("p", p.size)
    c = shooting.residual(z, q)
    jz, jp = (np.asarray(j) for j in ca.Function("j", [z, q], [ca.jacobian(c, z), ca.jacobian(c, q)])(orbit.z, p))
    exact = gradient[:problem.nz] @ -np.linalg.solve(jz, jp[:, problem.free_index]) + gradient[problem.nz:]
    differences = []
    for index in problem.free_index:
        unit = np.zeros(p.size)
        unit[index] = max(1.0, abs(p[index]))
        differences.append(_richardson(lambda s: floquet(solve(p + s * unit)).spectral_radius,  # noqa: B023 (at once)
                                       2e-4) / unit[index])
    return rho, floquet(orbit).spectral_radius, exact, np.array(differences), (problem, w, gradient)


def test_the_margin_gradient_equals_differences_of_re_solved_orbits_for_the_sine(sine, start):
    rho, floquet_rho, exact, central, _ = _gradient_check(sine, start.orbit.as_guess(), start.p, TIGHT)
    assert rho == pytest.approx(floquet_rho, abs=1e-9)
    # each entry to 1e-5 of itself, above the differences' noise floor (1e-8 of the largest entry: dρ/dA is
    # four thousand times smaller than dρ/df here, and Richardson differences of re-solved orbits carry ~1e-9)
    np.testing.assert_allclose(exact, central, rtol=1e-5, atol=1e-8 * np.max(np.abs(central)))


def test_the_margin_gradient_off_the_orbit_equals_differences(sine, start):
    """Away from c = 0 the row is still ρ(M(z, a)) and its gradient over every unknown is exact."""
    problem = MinTcotProblem(sine, start.orbit.as_guess(), start.p, TIGHT)
    margin = problem.stability
    rng = np.random.default_rng(2)
    w = problem.w0 + 1e-3 * rng.standard_normal(problem.w0.size) * np.maximum(np.abs(problem.w0), 1e-2)
    direction = np.zeros(w.size)
    direction[margin.columns] = rng.standard_normal(len(margin.columns)) * np.maximum(np.abs(w[margin.columns]), 1e-2)
    rho, gradient = margin.evaluate(w)
    central = _richardson(lambda s: margin.evaluate(w + s * direction, gradient=False)[0], 1e-4)
    assert gradient @ direction[margin.columns] == pytest.approx(central, rel=1e-6)


def fourier_parameters(sine, start, fourier, extra: dict) -> np.ndarray:
    """The sine orbit's parameters for the Fourier model: sin_1 = A, the frequency and the rest kept, plus ``extra``."""
    values = dict(zip(sine.parameter_names, start.p))
    values["sin_1"] = values.pop("amplitude")
    values.update(extra)
    return np.array([values.get(name, 0.0) for name in fourier.parameter_names])


@pytest.mark.heavy
def test_the_margin_gradient_equals_differences_of_re_solved_orbits_for_a_fourier_torque(sine, start):
    """The sine's orbit as the start of a 3-harmonic series with small extra harmonics (no derivative vanishes).

    The differences' noise is absolute (the derivatives in the higher
    harmonics are a thousandth of the frequency's), hence the tolerance
    relative to the largest component.
    """
    model = cargo_model({}, {"profile": "fourier", "harmonics": 3})
    p = fourier_parameters(sine, start, model, {"cos_1": 1.0, "sin_2": 0.5, "cos_2": -0.5, "sin_3": 0.3, "cos_3": 0.2})
    _, _, exact, central, _ = _gradient_check(model, start.orbit.as_guess(), p, TIGHT)
    assert np.max(np.abs(exact - central)) <= 1e-6 * np.max(np.abs(central))


@pytest.mark.heavy
def test_the_sine_under_a_margin_of_0_83_at_100_kg_is_active_converged_and_verified(sine):
    """The free optimum's ρ is about 0.854: ρ ≤ 0.83 binds, IPOPT converges, the simulator proves the gait."""
    optimum = find_optimum(sine, 100.0, MinTcotOptions(max_spectral_radius=0.83), Protocol())
    result = optimum.result
    assert optimum.status == "verified", optimum.message
    assert result.ipopt["return_status"] == "Solve_Succeeded"
    assert any(a["name"].startswith("stability margin") for a in result.active)
    assert result.spectral_radius == pytest.approx(0.83, abs=1e-6)  # the re-solved orbit's Floquet multipliers
    assert result.tcot <= 0.1528


@pytest.mark.heavy
def test_a_fourier_torque_under_a_margin_of_0_9_at_100_kg_solves_and_is_verified():
    """The free 3-harmonic optimum is no orbit (its touchdown needs a pulling contact); under ρ ≤ 0.9 the NLP
    from the start search converges and the gait runs."""
    model = cargo_model({}, {"profile": "fourier", "harmonics": 3})
    optimum = find_optimum(model, 100.0, MinTcotOptions(max_spectral_radius=0.9), Protocol())
    result = optimum.result
    assert optimum.status == "verified", optimum.message
    assert result.ipopt["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert result.spectral_radius <= 0.9 + 1e-6
