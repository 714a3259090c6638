"""Batched protocol runs (issue 22, item 1) give the single-run path's numbers, point for point."""

import dataclasses
import json
import math

import numpy as np
import pytest

from cargo_opt.analysis.sweep import Executor, evaluate_batch
from cargo_opt.hybrid.simulation import LoggedRun, SimulationResult
from cargo_opt.models.cargo import CargoModel, CargoParameters
from cargo_opt.models.cargo.paper import protocol
from cargo_opt.models.cargo.paper.running_map import MapGrid, run_point, run_points, running_map, sweep_context
from cargo_opt.models.cargo.statics import equilibrium

#: The batched and the single path share the simulation and the metrics; any difference would be a bug, so the
#: tolerance is round-off's at most (both give the same bits today).
RELATIVE = 1e-12
#: A small map at 100 kg: 6 amplitudes [N m] × 4 frequencies [Hz] around f_nat, every motion pattern but sliding.
AMPLITUDES = (10.0, 20.0, 30.0, 40.0, 50.0, 55.0)
FREQUENCIES = (2.43, 2.53, 2.63, 2.73)


@pytest.fixture(scope="module")
def model():
    return CargoModel()


def _same(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key, value in a.items():
        if key == "wall_time":
            continue
        other = b[key]
        if isinstance(value, float) and isinstance(other, float):
            if math.isnan(value) or math.isnan(other):
                assert math.isnan(value) and math.isnan(other), key
            else:
                assert other == pytest.approx(value, rel=RELATIVE, abs=0.0), key
        else:
            assert value == other, key


def test_a_batched_map_gives_the_single_runs_classifications_and_numbers_point_for_point():
    context = json.loads(json.dumps(sweep_context(CargoParameters(), 100.0, protocol.Protocol())))
    points = MapGrid(AMPLITUDES, FREQUENCIES).points()
    single = [run_point(context, point) for point in points]
    batched = run_points(context, points)
    assert len(batched) == len(points)
    for one, other in zip(single, batched):
        _same(one, other)
    classes = {r["classification"] for r in single}
    assert {"successful_running", "in_place_swinging", "unsteady_running"} <= classes  # the map has variety


def test_simulator_batches_return_the_runs_arrays_and_stopped_runs_as_results(model):
    sim = protocol.Protocol().simulator(model)
    runs = []
    for amplitude, frequency in ((30.0, 2.6), (45.0, 2.53)):
        p = protocol.operating_vector(model, 100.0, amplitude, frequency)
        runs.append((equilibrium(model, p).state, "roll", 8 / frequency, p))
    batched = sim.run_batch(runs, output_step=[1 / 520, 1 / 506])
    for (x0, mode, t_final, p), step, logged in zip(runs, (1 / 520, 1 / 506), batched):
        single = sim.run(x0, mode, t_final, p, output_step=step)
        assert isinstance(logged, LoggedRun) and single.ok
        for name in ("t", "x", "q"):
            assert np.array_equal(getattr(single, name), getattr(logged, name))
        assert list(single.mode) == list(logged.mode)
        for field in dataclasses.fields(single.log):
            assert np.array_equal(getattr(single.log, field.name), getattr(logged.log, field.name)), field.name
    stopped = sim.run_batch(runs[:1], output_step=1 / 520, max_events=5)[0]
    alone = sim.run(*runs[0], output_step=1 / 520, max_events=5)
    assert isinstance(stopped, SimulationResult) and stopped.status == alone.status == "max_events"
    assert stopped.message == alone.message


def test_batched_runs_from_their_own_start_times_equal_the_runs_alone(model):
    """Short runs from t0 > 0 (the hops of a rough-ground chain), without an output grid: every sample, the end,
    and the event log built on first use, bit for bit."""
    sim = protocol.Protocol().simulator(model)
    p = protocol.operating_vector(model, 100.0, 30.0, 2.6)
    standing = sim.run(equilibrium(model, p).state, "roll", 6.0, p, output_step=0.01)
    starts = [(x, mode, float(t)) for x, mode, t in zip(standing.x[::40], standing.mode[::40], standing.t[::40])]
    batched = sim.run_batch([(x, mode, t + 0.3, p) for x, mode, t in starts], t0=[t for *_, t in starts])
    for (x, mode, t), logged in zip(starts, batched):
        alone = sim.run(x, mode, t + 0.3, p, t0=t)
        assert isinstance(logged, LoggedRun) and alone.ok
        for name in ("t", "x", "q", "x_final"):
            assert np.array_equal(getattr(alone, name), getattr(logged, name)), name
        assert logged.mode_final == alone.mode_final and list(logged.mode) == list(alone.mode)
        for field in dataclasses.fields(alone.log):
            assert np.array_equal(getattr(alone.log, field.name), getattr(logged.log, field.name)), field.name
    assert len({mode for _, mode, _ in starts}) >= 3 and sum(run.log.event_time.size for run in batched) >= len(starts)


def test_runs_that_cannot_start_are_failed_runs_in_a_batch_as_alone(model):
    ps = [protocol.operating_vector(model, 100.0, 30.0, 2.6), protocol.operating_vector(model, 100.0, 30.0, 1e-6)]
    quick = protocol.Protocol(cycles=4, analysed=2)
    batched = protocol.run_batch(model, ps, quick)
    for p, result in zip(ps, batched):
        _same(protocol.run_at(model, p, quick).as_dict(), result.as_dict())
    assert batched[1].classification == "failed" and "cannot be computed" in batched[1].reason


def test_a_local_pool_runs_the_map_in_batches_with_the_same_records(tmp_path):
    quick = protocol.Protocol(cycles=8, analysed=4)
    grid = MapGrid((16.0, 18.0, 30.0), (2.52, 2.62, 2.72))
    alone = running_map(CargoParameters(), 100.0, grid, quick, tmp_path / "alone.jsonl", Executor("local", 1))
    pooled = running_map(CargoParameters(), 100.0, grid, quick, tmp_path / "pool.jsonl", Executor("local", 2))
    for one, other in zip(alone.runs, pooled.runs):
        _same(one, other)


def _doubled(context, point):
    if point["x"] == 2:
        raise ValueError("two is refused")
    return {"y": 2 * point["x"]}


def _doubled_batch(context, points):
    return [_doubled(context, point) for point in points]


_doubled.batch = _doubled_batch


def test_a_batch_gives_one_record_per_point_and_one_that_raises_is_evaluated_point_by_point():
    records = evaluate_batch(_doubled, {}, [{"x": 1}, {"x": 3}])
    assert [r["result"] for r in records] == [{"y": 2}, {"y": 6}] and {r["status"] for r in records} == {"ok"}
    records = evaluate_batch(_doubled, {}, [{"x": 1}, {"x": 2}])
    assert [r["status"] for r in records] == ["ok", "failed"] and "two is refused" in records[1]["error"]


def _same_guess(a, b) -> None:
    assert a.sequence == b.sequence and a.t_section == b.t_section
    assert np.array_equal(a.states, b.states) and np.array_equal(a.durations, b.durations)


def test_a_kept_batched_run_gives_the_single_runs_gait_guesses(model):
    """The start scan cuts its guesses from batched runs: a LoggedRun and a SimulationResult are read alike."""
    settings = protocol.Protocol()
    p = protocol.operating_vector(model, 100.0, 30.0, 2.6)
    single = protocol.run_at(model, p, settings, keep_simulation=True)
    batched = protocol.run_batch(model, [p], settings, keep_simulation=True)[0]
    assert isinstance(single.simulation, SimulationResult) and isinstance(batched.simulation, LoggedRun)
    for periods in (1, 2):
        _same_guess(protocol.gait_guess(single, 2.6, settings, periods),
                    protocol.gait_guess(batched, 2.6, settings, periods))


def test_an_autonomous_orbit_is_cut_alike_from_a_batched_run():
    from conftest import kicked_hopper

    from cargo_opt.hybrid.shooting import sequence_from_simulation
    from cargo_opt.hybrid.simulation import Simulator

    system = kicked_hopper()
    sim = Simulator(system)
    x0 = np.array([0.3, 0.2, 0.1, 0.5])
    logged = sim.run_batch([(x0, "flight", 10.0, system.parameters())], output_step=0.01)[0]
    single = sim.run(x0, "flight", 10.0, system.parameters(), output_step=0.01)
    assert isinstance(logged, LoggedRun)
    for periods in (1, 2):
        _same_guess(sequence_from_simulation(single, 2.0, periods), sequence_from_simulation(logged, 2.0, periods))


def test_the_start_scan_by_one_batch_equals_the_scan_run_by_run(model, monkeypatch):
    from cargo_opt.optimisation.start_scan import scan_starts

    settings = protocol.Protocol()
    batched = scan_starts(model, 100.0, settings)
    monkeypatch.setattr(model, "runs_from_rest", lambda ps, s, keep_simulation: [
        model.run_from_rest(q, s, keep_simulation=keep_simulation) for q in ps])
    alone = scan_starts(model, 100.0, settings)
    assert len(batched.tries) == 40 and batched.groups
    assert json.dumps(batched.tries) == json.dumps(alone.tries)
    assert [g.key for g in batched.groups] == [g.key for g in alone.groups]
    for group, other in zip(batched.groups, alone.groups):
        assert [(s.amplitude, s.frequency, s.tcot) for s in group.starts] == \
            [(s.amplitude, s.frequency, s.tcot) for s in other.starts]
        for start, twin in zip(group.starts, other.starts):
            _same_guess(start.guess, twin.guess)
