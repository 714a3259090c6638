"""CasADi Callbacks of the compiled node flows: numeric Functions usable in MX graphs and by IPOPT.

:class:`Step` is one mode's node-interval map (x0, p_aug) → (xf, qf) with
its Jacobian :class:`StepJacobian`; :class:`NumericFunction` wraps any numeric
evaluation without derivatives (samplers, transition matrices).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

if TYPE_CHECKING:
    from cargo_opt.hybrid.node_flows.compiled import CompiledFlows


def vector(value: ca.DM) -> np.ndarray:
    """A dense Callback input as a flat array (its nonzeros: faster than ``np.asarray`` of a DM)."""
    return np.array(value.nonzeros())


class Step(ca.Callback):
    """The Callback of one mode's node-interval map (see :class:`CompiledFlows`)."""

    def __init__(self, flows: CompiledFlows, mode: str):
        ca.Callback.__init__(self)
        self.flows, self.mode = flows, mode
        self._jacobian = None
        self.construct(f"compiled_step_{mode}", {"enable_fd": False})

    def get_n_in(self):
        return 2

    def get_n_out(self):
        return 2

    def get_name_in(self, i):
        return ("x0", "p")[i]

    def get_name_out(self, i):
        return ("xf", "qf")[i]

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.flows.nx if i == 0 else self.flows.np + 2, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.flows.nx if i == 0 else self.flows.nq, 1)

    def eval(self, args):
        y = self.flows.values(self.mode, vector(args[0]), vector(args[1]))
        return [y[:self.flows.nx], y[self.flows.nx:]]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = StepJacobian(self.flows, self.mode, name, opts)
        return self._jacobian


class StepJacobian(ca.Callback):
    """∂(xf, qf)/∂(x0, p) of one mode's node-interval map, in CasADi's Jacobian layout."""

    def __init__(self, flows: CompiledFlows, mode: str, name: str, opts: dict):
        ca.Callback.__init__(self)
        self.flows, self.mode = flows, mode
        self.construct(name, opts)

    def get_n_in(self):
        return 4  # x0, p, and the nominal outputs xf, qf (unused)

    def get_n_out(self):
        return 4  # d xf/d x0, d xf/d p, d qf/d x0, d qf/d p

    def get_sparsity_in(self, i):
        return [ca.Sparsity.dense(self.flows.nx, 1), ca.Sparsity.dense(self.flows.np + 2, 1),
                ca.Sparsity(self.flows.nx, 1), ca.Sparsity(self.flows.nq, 1)][i]

    def get_sparsity_out(self, i):
        rows = self.flows.nx if i < 2 else self.flows.nq
        if i % 2 == 0:
            return ca.Sparsity.dense(rows, self.flows.nx)
        columns = list(self.flows.sensitive) + [self.flows.np, self.flows.np + 1]
        return ca.Sparsity.triplet(rows, self.flows.np + 2, [r for _ in columns for r in range(rows)],
                                   [c for c in columns for _ in range(rows)])

    def eval(self, args):
        nx, flows = self.flows.nx, self.flows
        jac = flows.jacobian(self.mode, vector(args[0]), vector(args[1]))
        columns = [nx + k for k in flows.sensitive] + [nx + flows.np, nx + flows.np + 1]
        return [jac[:nx, :nx], ca.DM(self.sparsity_out(1), jac[:nx, columns].ravel(order="F")),
                jac[nx:, :nx], ca.DM(self.sparsity_out(3), jac[nx:, columns].ravel(order="F"))]


class NumericFunction(ca.Callback):
    """A numeric CasADi Function without derivatives: named dense inputs and outputs, evaluated by ``evaluate``."""

    def __init__(self, name: str, inputs: list[tuple[str, int]], outputs: list[tuple[str, tuple[int, int]]],
                 evaluate):
        ca.Callback.__init__(self)
        self.inputs, self.outputs, self.evaluate = inputs, outputs, evaluate
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return len(self.inputs)

    def get_n_out(self):
        return len(self.outputs)

    def get_name_in(self, i):
        return self.inputs[i][0]

    def get_name_out(self, i):
        return self.outputs[i][0]

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.inputs[i][1], 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(*self.outputs[i][1])

    def eval(self, args):
        return self.evaluate(*(vector(a) for a in args))
