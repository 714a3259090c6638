"""CasADi Callbacks of the compiled node flows: numeric Functions usable in MX graphs and by IPOPT.

:class:`Step` is one mode's node-interval map (x0, p_aug) → (xf, qf) with
its Jacobian :class:`StepJacobian`; :class:`NumericFunction` wraps any numeric
evaluation without derivatives (samplers, transition matrices).

**Failures are counted, not printed.** A node interval that cannot be
integrated (a Newton trial point of the shooting solver, a line-search point
of IPOPT) raises in ``eval``, by design: CasADi turns the exception into the
error its caller handles (IPOPT shortens its step, the shooting Newton
reports a failed evaluation). CasADi also prints the Python traceback
(through ``sys.excepthook``) and a dump of the Callback's inputs (through
``sys.stderr``) for every such evaluation: 65 tracebacks and 1600 lines on
the stderr of a design study that succeeded. So each Callback evaluation runs
through :func:`guarded` (:class:`GuardedCallback`): the exception is raised unchanged (the callers see
exactly what they saw before), counted in :data:`failures` by type (the
result's provenance reports the counts), and marked, so that the excepthook
installed here prints nothing for it; the input dump that CasADi prints
next is dropped by :mod:`cargo_opt.quiet`. A stop signal (:mod:`cargo_opt.interrupts`)
makes every evaluation raise at once, so that an interrupted solve ends
instead of iterating on.
"""

from __future__ import annotations

import collections
import sys
from typing import TYPE_CHECKING
from collections.abc import Callable

import casadi as ca
import numpy as np

from cargo_opt import interrupts, quiet

if TYPE_CHECKING:
    from cargo_opt.hybrid.node_flows.compiled import CompiledFlows


def vector(buffer: memoryview) -> np.ndarray:
    """A dense Callback input, its buffer's nonzeros as a flat array (a copy: CasADi reuses its buffers)."""
    return np.frombuffer(buffer, dtype=float).copy()


def write(buffer: memoryview | None, values: np.ndarray) -> None:
    """Put ``values`` (a Callback output's nonzeros, column-major) into its buffer (None: an output not asked for)."""
    if buffer is not None:
        np.frombuffer(buffer, dtype=float)[:] = np.ravel(values, order="F")


#: Callback evaluations that raised in this process, by exception type (see the module docstring).
failures: collections.Counter = collections.Counter()
_MARK = "_cargo_opt_callback_inputs"


def guarded(callback: ca.Callback, evaluate: Callable[[list, list], None], args: list, res: list) -> int:
    """``evaluate(args, res)`` for ``callback``'s ``eval_buffer``: an exception is counted, marked quiet and raised
    as it is. The buffer interface (inputs and outputs as memoryviews of CasADi's own arrays) spares each
    evaluation the conversion of every argument and result to and from a DM."""
    try:
        interrupts.check()
        evaluate(args, res)
        return 0
    except BaseException as err:
        if not isinstance(err, KeyboardInterrupt):
            failures[type(err).__name__] += 1
        setattr(err, _MARK, True)
        _install_hook()
        raise


def _quiet_excepthook(kind, value, traceback, previous=None) -> None:
    if not getattr(value, _MARK, False):
        (previous or sys.__excepthook__)(kind, value, traceback)
        return
    quiet.install()  # the input dump that CasADi prints next


def _install_hook() -> None:
    """Make ``sys.excepthook`` quiet for marked exceptions (once; other exceptions go to the hook there was)."""
    hook = sys.excepthook
    if getattr(hook, "_cargo_opt_quiet", False):
        return

    def quiet(kind, value, traceback):
        _quiet_excepthook(kind, value, traceback, hook)

    quiet._cargo_opt_quiet = True
    sys.excepthook = quiet


class GuardedCallback(ca.Callback):
    """A Callback evaluated through CasADi's buffers and :func:`guarded` (counted, quiet failures; a stop signal
    ends it): a subclass defines ``_eval(args, res)``, reading its inputs with :func:`vector` and writing its
    outputs with :func:`write`."""

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, args, res):
        return guarded(self, self._eval, args, res)


class Step(GuardedCallback):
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

    def _eval(self, args, res):
        y = self.flows.values(self.mode, vector(args[0]), vector(args[1]))
        write(res[0], y[:self.flows.nx])
        write(res[1], y[self.flows.nx:])

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = StepJacobian(self.flows, self.mode, name, opts)
        return self._jacobian


class StepJacobian(GuardedCallback):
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

    def _eval(self, args, res):
        nx, flows = self.flows.nx, self.flows
        jac = flows.jacobian(self.mode, vector(args[0]), vector(args[1]))
        columns = [nx + k for k in flows.sensitive] + [nx + flows.np, nx + flows.np + 1]  # the outputs' nonzeros
        for buffer, block in zip(res, (jac[:nx, :nx], jac[:nx, columns], jac[nx:, :nx], jac[nx:, columns])):
            write(buffer, block)


class NumericFunction(GuardedCallback):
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

    def _eval(self, args, res):
        for buffer, value in zip(res, self.evaluate(*(vector(a) for a in args))):
            write(buffer, value)
