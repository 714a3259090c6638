"""The saltation monodromy of a forced shooting problem on its own unknowns, and the exact gradient of l·M·r.

What the stability margin of the optimiser needs (:mod:`cargo_opt.optimisation.stability_margin`):
M as a function of the multiple-shooting unknowns z and the parameters p,
evaluated without re-solving the orbit (the product of the node intervals'
state-transition matrices and the events' saltation matrices,
:mod:`cargo_opt.hybrid.floquet` on a solved orbit), and the derivative of
one contraction l·M·r along any directions of (z, p), exact through the
second-order variational equations of the node flows.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from cargo_opt.hybrid.buffers import Evaluator
from cargo_opt.hybrid.node_flows import CompiledFlows, flows_for, second_order_flows_for
from cargo_opt.hybrid.shooting import ShootingProblem
from cargo_opt.hybrid.system import saltation_function


class MonodromyDerivative:
    """The saltation monodromy M(z, p) of a forced shooting problem, and the exact gradient of l·M·r.

    M = Φ_{S−1} Ξ_{S−2} ⋯ Ξ_0 Φ_0 as :func:`monodromy_matrix`, every factor
    evaluated at the unknowns z (node states, durations) and parameters p:
    Φ_j the product of segment j's node-interval state-transition matrices S
    from its nodes' states and times, Ξ_j the saltation matrix at the end of
    the segment's last node interval and the event time the durations give.
    On a solved orbit M equals :func:`monodromy_from_jacobian` of the
    shooting Jacobian up to the integrator's error; off it, M is this
    product (no orbit is re-solved). The values (M, end states, S) come from
    the shooting problem's own first-order node flows, which keep what the
    NLP evaluated at the same points, so M needs no integration of its own
    there.

    :meth:`gradient` differentiates the scalar l·M·r for fixed (complex)
    vectors l and r along directions (δz, δp) without forming δM. Writing
    M = F_K ⋯ F_1 (the S and Ξ factors in order), r_k = F_k ⋯ F_1 r and
    l_k = l F_K ⋯ F_{k+1},

        δ(l M r) = Σ_k l_k δF_k r_{k−1},

    and each term is the local gradient of l_k F_k r_{k−1} over the factor's
    inputs, chained through their dependence on the directions. For a node
    interval S(x0, p, τ, h), with T = ∂²x_f/∂x0² (symmetric in its two lower
    indices) and δS_d the second-order variational derivative along d
    (:class:`~cargo_opt.hybrid.node_flows.SecondOrderFlows`):

    - x0: l δS_d r = (l δS_r)·d, one run along r (two for a complex r: its
      real and imaginary parts), whatever the number of directions;
    - p_k: l δS_{p_k} r, one run along each parameter the directions move;
    - h: l f_x(τ+h, x_f) S r (the end of the interval moves along the flow);
    - τ: the h term − (l δS_r)·f(τ, x0) − l S f_x(τ, x0) r (moving the start
      time moves the start point back along the flow, x0 ↦ x0 − f δτ).

    For an event, l ∂Ξ/∂(t, x⁻, p) r from CasADi's Jacobian of the symbolic
    saltation matrix, with x⁻ moving as the first-order Jacobian of the last
    node interval ∂x_f/∂(x0, p, τ, h) gives. The first-order flows must
    carry the sensitivities of the parameters the directions move: the
    shooting problem's when they do (the optimiser's: its free parameters),
    otherwise node flows of every parameter.
    """

    def __init__(self, problem: ShootingProblem):
        if problem.sequence.autonomous:
            raise ValueError("MonodromyDerivative handles forced orbits (a stroboscopic section) only")
        self.problem = problem
        system, seq = problem.system, problem.sequence
        opts = problem.options
        self.second = second_order_flows_for(system, rtol=opts.rtol, atol=opts.atol,
                                             max_num_steps=opts.max_num_steps)
        p = ca.MX.sym("p", system.np)
        section = ca.MX(problem.section_time(p))  # a constant where the system names no forcing frequency
        self.section = _evaluator("section_time", [p], [section, ca.jacobian(section, p)])
        # SX, called through buffers: these small Functions are called once per factor, their call time matters
        t, x, p = system.symbols()
        #: per event, Ξ alone (for M) and (Ξ, ∂vec Ξ/∂(t, x⁻, p)) (for the gradient: several times dearer to call)
        self.saltations, self.saltation_derivatives = [], []
        for j, transition in enumerate(seq.transitions):
            value = saltation_function(system, seq.modes[j], transition.guard_index, problem.outcomes[j])(t, x, p)
            self.saltations.append(_evaluator(f"saltation_{j}", [t, x, p], [value]))
            self.saltation_derivatives.append(_evaluator(f"saltation_derivative_{j}", [t, x, p], [
                value, ca.jacobian(ca.vec(value), ca.vertcat(t, x, p))]))
        self.rates = {}
        for name, mode in system.modes.items():
            f = mode.flow(t, x, p)
            self.rates[name] = _evaluator(f"flow_and_jacobian_{name}", [t, x, p], [f, ca.jacobian(f, x)])
        self._by_cvodes: dict[str, ca.Function] = {}

    def _first_order_flows(self, parameters) -> object:
        """Node flows whose Jacobians hold the sensitivities of ``parameters``: the problem's own where they do."""
        flows, opts = self.problem.flows, self.problem.options
        if isinstance(flows, CompiledFlows) and not set(parameters) <= set(flows.sensitive):
            flows = flows_for(self.problem.system, integrator="compiled", rtol=opts.rtol, atol=opts.atol,
                              max_num_steps=opts.max_num_steps)
        return flows

    def _node(self, flows, mode: str, x0: np.ndarray, p_aug: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_f, ∂x_f/∂(x0, p, τ, h) (nx × (nx + np + 2))) of one node interval by first-order node flows.

        A negative interval is refused (as the second-order flows of the
        gradient do), so that value and gradient fail together.
        """
        nx = self.problem.system.nx
        if not p_aug[-1] >= 0:
            raise ValueError(f"node interval of negative length {p_aug[-1]!r} s")
        if isinstance(flows, CompiledFlows):
            return flows.values(mode, x0, p_aug)[:nx], flows.jacobian(mode, x0, p_aug)[:nx]
        if mode not in self._by_cvodes:  # CVODES node flows: CasADi's forward sensitivities of their step
            x, q = ca.MX.sym("x0", nx), ca.MX.sym("p_aug", p_aug.size)
            xf = flows.step(mode)(x0=x, p=q)["xf"]
            self._by_cvodes[mode] = ca.Function(f"node_jacobian_{mode}", [x, q],
                                                [xf, ca.jacobian(xf, ca.vertcat(x, q))])
        xf, jac = self._by_cvodes[mode](x0, p_aug)
        return np.asarray(xf).ravel(), np.asarray(jac)

    def factors(self, z: np.ndarray, p: np.ndarray, parameters=(), derivatives: bool = True) -> list[tuple]:
        """Every factor of M in order, as ("node", mode, x0, p_aug, x_f, ∂x_f/∂(x0, p, τ, h)) or ("event", j, t, x⁻, Ξ,
        ∂vec Ξ/∂(t, x⁻, p)); the node flows' Jacobians hold the sensitivities of ``parameters``. Without
        ``derivatives`` (M alone) the events' ∂vec Ξ are None."""
        problem = self.problem
        lay, seq = problem.layout, problem.sequence
        flows = self._first_order_flows(parameters)
        durations = z[lay.durations]
        start = float(self.section(p)[0].item())
        factors = []
        for j, mode in enumerate(seq.modes):
            h = durations[j] / lay.nodes
            for i in range(lay.nodes):
                x0, p_aug = z[lay.node(j, i)], np.concatenate([p, [start + i * h, h]])
                x_end, jac = self._node(flows, mode, x0, p_aug)
                factors.append(("node", mode, x0, p_aug, x_end, jac))
            start += durations[j]
            if j < len(seq.transitions):
                if derivatives:
                    xi, d_xi = self.saltation_derivatives[j](start, x_end, p)
                else:
                    xi, d_xi = self.saltations[j](start, x_end, p)[0], None
                factors.append(("event", j, start, x_end, xi, d_xi))
        return factors

    @staticmethod
    def _matrix(factor) -> np.ndarray:
        return factor[5][:, :factor[2].size] if factor[0] == "node" else factor[4]

    def product(self, factors: list[tuple]) -> np.ndarray:
        """M, the product of :meth:`factors` (the last one leftmost)."""
        m = np.eye(self.problem.system.nx)
        for factor in factors:
            m = self._matrix(factor) @ m
        return m

    def __call__(self, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """M (nx × nx) at the unknowns z and parameters p (first-order node flows only)."""
        return self.product(self.factors(z, p, derivatives=False))

    @staticmethod
    def moved(directions: np.ndarray, nz: int) -> np.ndarray:
        """The indices of the parameters that directions ((nz + np) × K) move."""
        return np.flatnonzero(np.any(np.asarray(directions)[nz:] != 0, axis=1))

    def gradient(self, z: np.ndarray, p: np.ndarray, left: np.ndarray, right: np.ndarray,
                 directions: np.ndarray, factors: list[tuple] | None = None) -> np.ndarray:
        """δ(l·M·r) along each column (δz, δp) of ``directions`` ((nz + np) × K), l = ``left``, r = ``right``.

        l and r are fixed vectors of length nx (complex allowed); the result
        is the complex vector of the K derivatives (see the class docs).
        ``factors``: this point's :meth:`factors` for the parameters
        :meth:`moved` by the directions, where the caller has them already.
        """
        problem = self.problem
        lay, npar = problem.layout, p.size
        directions = np.asarray(directions, float).reshape(lay.size + npar, -1)
        d_z, d_p = directions[:lay.size], directions[lay.size:]
        moved = self.moved(directions, lay.size)
        factors = factors if factors is not None else self.factors(z, p, moved)
        matrices = [self._matrix(factor) for factor in factors]
        rights = [np.asarray(right, complex)]
        for matrix in matrices:
            rights.append(matrix @ rights[-1])
        lefts = [np.asarray(left, complex)]
        for matrix in reversed(matrices):
            lefts.append(lefts[-1] @ matrix)
        lefts.reverse()  # lefts[k + 1] multiplies factor k from the left, rights[k] from the right
        _, d_section = self.section(p)
        d_durations = d_z[lay.durations]
        d_start = (d_section @ d_p).ravel()
        result = np.zeros(directions.shape[1], complex)
        node, previous = 0, None
        for k, factor in enumerate(factors):
            left, r = lefts[k + 1], rights[k]
            if factor[0] == "node":
                j, i = divmod(node, lay.nodes)
                node += 1
                d_h = d_durations[j] / lay.nodes
                rows = np.vstack([d_z[lay.node(j, i)], d_p, d_start + i * d_h, d_h])
                result += self._node_gradient(factor, left, r, moved) @ rows
                previous = (factor[5], rows)
                if i == lay.nodes - 1:
                    d_start = d_start + d_durations[j]
            else:
                weights = np.kron(r, left)  # l_a r_b at vec index a + nx·b (column-major, as ca.vec)
                jac, rows = previous
                result += (weights @ factor[5]) @ np.vstack([d_start, jac @ rows, d_p])
        return result

    def _node_gradient(self, factor, left: np.ndarray, r: np.ndarray, moved: np.ndarray) -> np.ndarray:
        """The gradient of l S r over one node interval's inputs (x0, p, τ, h), complex (see the class docs)."""
        _, mode, x0, p_aug, x_end, jac = factor
        nx = x0.size
        p, tau, h = p_aug[:-2], p_aug[-2], p_aug[-1]
        stm = jac[:, :nx]

        def second(direction):
            return self.second.directional(mode, x0, p_aug, direction)[3]

        def state(vector):
            return second(np.concatenate([vector, np.zeros(p_aug.size)]))

        d_stm = state(r.real) + (1j * state(r.imag) if np.any(r.imag) else 0)
        local = np.zeros(nx + p_aug.size, complex)
        local[:nx] = left @ d_stm
        for k in moved:
            unit = np.zeros(nx + p_aug.size)
            unit[nx + k] = 1.0
            local[nx + k] = left @ second(unit) @ r
        f_start, fx_start = self.rates[mode](tau, x0, p)
        fx_end = self.rates[mode](tau + h, x_end, p)[1]
        local[-1] = left @ fx_end @ (stm @ r)
        local[-2] = local[-1] - local[:nx] @ f_start.ravel() - left @ stm @ (fx_start @ r)
        return local


def _evaluator(name: str, inputs: list, outputs: list) -> Evaluator:
    """The Function ``name`` of ``inputs`` → ``outputs`` (made dense), evaluated through buffers."""
    function = ca.Function(name, inputs, [ca.densify(output) for output in outputs])
    return Evaluator(function, tuple(function.name_in()), tuple(function.name_out()))
