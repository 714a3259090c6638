"""When phase 1 of a minimum-TCOT solve has stalled: IPOPT's iteration callback that ends it.

Phase 1 (:meth:`~cargo_opt.optimisation.min_tcot.MinTcotProblem.least_violation`)
minimises Σσ, the relaxations of the design rows, for one of two answers: a
start that meets the design rows, or a certificate (Σσ* > 0 at a solution)
that none exists on this mode sequence. With a limited-memory Hessian it
can spend up to its iteration limit on neither:

* at σ = 0 each relaxed row and its bound σ ≥ 0 are active together, a
  degenerate point where IPOPT goes on converging multipliers while the
  other rows creep towards their tolerance;
* where the violation is hard to reduce (the margin row's spectral radius
  is not smooth), Σσ can fall by a fraction of a percent over hundreds of
  iterations, reaching neither zero nor a certificate.

In both, the NLP that follows a phase 1 without a certificate, started
from its last point, does the rest (it has its objective's curvature to go
on). :class:`PhaseOneStop` ends phase 1 once the least Σσ so far has
fallen by no more than :data:`STALL_FRACTION` of itself over
:data:`STALL_WINDOW` iterations; IPOPT then returns ``User_Requested_Stop``
at that iterate. A phase 1 that converges, with or without a certificate,
is left alone: the NLP's path from a nearby but different start can end
elsewhere (its iterations are sensitive to their start).
"""

from __future__ import annotations

import casadi as ca

from cargo_opt.hybrid.node_flows.callbacks import GuardedCallback, vector, write

#: Iterations over which a Σσ that hardly falls counts as stalled.
STALL_WINDOW = 25
#: Fall of the least Σσ over STALL_WINDOW iterations, relative to its value, at or below which phase 1 stalls.
STALL_FRACTION = 0.01
#: Σσ below which the relative fall is measured against this instead (the σ's are relative violations).
SIGMA_FLOOR = 1e-8

#: Position of the objective among an iteration callback's inputs (nlpsol's outputs).
_F = ca.nlpsol_out().index("f")


class PhaseOneStop(GuardedCallback):  # guarded: a Ctrl-C in it is no SystemError
    """IPOPT's iteration callback for phase 1 of ``nx`` unknowns and ``ng`` rows: stop when Σσ stalls.

    After the solve, ``stalled`` says whether it ended so.
    """

    def __init__(self, nx: int, ng: int):
        ca.Callback.__init__(self)
        self.nx, self.ng = nx, ng
        self.least: list[float] = []  # the least Σσ up to each iteration
        self.stalled = False
        self.construct("phase_one_stop", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "stop"

    def get_sparsity_in(self, i):
        size = {"f": 1, "x": self.nx, "lam_x": self.nx, "g": self.ng, "lam_g": self.ng}
        name = ca.nlpsol_out(i)
        return ca.Sparsity.dense(size[name]) if name in size else ca.Sparsity(0, 0)

    def _eval(self, args, res):
        f = float(vector(args[_F])[0])
        self.least.append(min(f, self.least[-1]) if self.least else f)
        if len(self.least) > STALL_WINDOW:
            before, now = self.least[-1 - STALL_WINDOW], self.least[-1]
            self.stalled = before - now <= STALL_FRACTION * max(abs(before), SIGMA_FLOOR)
        write(res[0], float(self.stalled))
