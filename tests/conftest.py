"""Shared fixtures: one Cargo model per test session (building it takes ~0.3 s)."""

import casadi as ca
import numpy as np
import pytest

from cargo_opt.models.cargo import CargoModel, CargoParameters


@pytest.fixture(scope="session")
def cargo() -> CargoModel:
    """The Cargo model with the paper's parameters (100 kg payload by default)."""
    return CargoModel(CargoParameters())


def integrate_flow(flow: ca.Function, x0, p, duration: float, samples: int = 201, tol: float = 1e-13):
    """Integrate one smooth flow (t, x, p) -> ẋ with cvodes at tight tolerances.

    Returns (times, states) with states of shape (samples, nx). Used by the
    physics tests independently of the hybrid simulator.
    """
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", flow.size1_in(1))
    pp = ca.SX.sym("p", flow.size1_in(2))
    grid = np.linspace(0.0, duration, samples)
    solver = ca.integrator("test_flow", "cvodes", {"t": t, "x": x, "p": pp, "ode": flow(t, x, pp)},
                           0.0, grid[1:], {"abstol": tol, "reltol": tol, "max_num_steps": 200000})
    states = np.asarray(solver(x0=x0, p=p)["xf"]).T
    return grid, np.vstack([np.asarray(x0, float), states])
