"""A CasADi error told in one line: the failing call's own message, not the chain of calls it was nested in."""

import casadi as ca
import pytest

from cargo_opt.hybrid.casadi_errors import last_line


class _Failing(ca.Callback):
    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("failing", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def eval(self, arg):
        raise ValueError("slip_forward interval from t = 7.8 s: the compiled integrator stopped")


def test_a_nested_casadi_error_is_told_by_its_innermost_message_alone():
    inner = _Failing()
    x = ca.MX.sym("x")
    outer = ca.Function("outer", [x], [2 * inner(x)])
    with pytest.raises(RuntimeError) as caught:
        outer(1.0)
    assert len(str(caught.value).splitlines()) > 2  # CasADi's chain: a line per nested call and source frame
    assert last_line(caught.value) == "slip_forward interval from t = 7.8 s: the compiled integrator stopped"


def test_an_empty_message_is_told_by_the_error_type():
    assert last_line(RuntimeError("")) == "RuntimeError"
    assert last_line(OSError("gcc: not found\n")) == "gcc: not found"


def test_a_shooting_solve_that_fails_inside_a_node_flow_reports_that_message_alone():
    from types import SimpleNamespace

    from cargo_opt.hybrid.shooting.problem import ShootingOptions
    from cargo_opt.hybrid.shooting.solve import _solve_newton

    inner = _Failing()
    z, p = ca.MX.sym("z"), ca.MX.sym("p")
    problem = SimpleNamespace(options=ShootingOptions(), z0=[0.5], residual=ca.Function("residual", [z, p],
                                                                                        [z - inner(p)]))
    run = _solve_newton(problem, [1.0])
    assert run.status == "error: slip_forward interval from t = 7.8 s: the compiled integrator stopped"
