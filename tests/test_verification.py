"""The simulator's proof of an optimum: (a) the paper's 50-cycle protocol, (b) a run as long as ρ asks."""

import math

import pytest

from cargo_opt.analysis.model_cache import cargo_model
from cargo_opt.analysis.protocol import Protocol
from cargo_opt.optimisation.min_tcot import MinTcotOptions
from cargo_opt.optimisation.optimum import optimise_payload
from cargo_opt.optimisation.verification import COMPARED_CYCLES, MAX_CYCLES, STATE_TOLERANCE, cycle_deviations, \
    long_run_cycles

OPTIONS = MinTcotOptions(nodes_per_segment=2)


def test_the_long_run_lasts_as_many_cycles_as_the_spectral_radius_needs():
    protocol = Protocol()
    needed, cycles, capped = long_run_cycles(0.97, 1.0, protocol)
    assert 0.97 ** needed == pytest.approx(STATE_TOLERANCE)  # the deviation shrinks to the tolerance
    assert cycles == math.ceil(needed) + protocol.analysed and not capped
    assert long_run_cycles(0.5, 1.0, protocol)[1] == protocol.cycles  # never shorter than the paper's protocol
    assert long_run_cycles(0.999, 1.0, protocol)[1:] == (MAX_CYCLES, True)


def test_a_weakly_attracting_optimum_is_verified_by_the_long_run():
    """0 kg: ρ ≈ 0.97, so 50 cycles from standstill are far from the orbit, the long run settles onto it."""
    model = cargo_model({})
    optimum = optimise_payload(model, 0.0, OPTIONS)
    ver = optimum.verification
    assert optimum.stable and 0.9 < optimum.result.spectral_radius < 1
    assert optimum.verified and ver.verified, optimum.message
    long = ver.long_run
    assert long.cycles > Protocol().cycles and long.cycles >= long.needed_cycles and not long.capped
    assert long.comparison.state_deviation <= STATE_TOLERANCE and long.comparison.tcot_error <= 0.005
    # every cycle's deviation: the compared ones are the verdict's, and they shrink at the rate ρ
    deviations = cycle_deviations(model, long.comparison.run, optimum.result.gait.orbit, optimum.result.p,
                                  Protocol(cycles=long.cycles))
    assert len(deviations) == long.cycles
    assert deviations[-COMPARED_CYCLES:] == pytest.approx(long.comparison.deviations, rel=1e-9)
    rate = (deviations[-1] / deviations[-COMPARED_CYCLES]) ** (1 / (COMPARED_CYCLES - 1))
    assert rate == pytest.approx(optimum.result.spectral_radius, rel=0.05)
    # the paper's filter is reported separately; after 50 cycles the run is still off the orbit
    assert not ver.protocol_passes and ver.protocol_reasons
    assert ver.state_deviation > long.comparison.state_deviation
    record = optimum.as_dict()
    assert record["verified"] and record["protocol_passes"] is False
    assert record["verification_cycles"] == long.cycles == record["verification"]["long_run"]["cycles"]


@pytest.mark.heavy
def test_an_unstable_optimum_is_not_verified_and_says_its_spectral_radius():
    """The unconstrained Fourier optimum at 100 kg is cheaper than the sine's but unstable (ρ > 1)."""
    model = cargo_model({}, {"profile": "fourier", "harmonics": 3})
    optimum = optimise_payload(model, 100.0, MinTcotOptions(nodes_per_segment=2, max_iterations=100))
    assert optimum.optimal, optimum.message
    rho = optimum.result.spectral_radius
    assert rho > 1 and not optimum.stable
    assert optimum.status == "unverified" and not optimum.verification.verified
    assert optimum.verification.long_run.cycles == 0
    assert f"spectral radius {rho:.4g}" in optimum.message
