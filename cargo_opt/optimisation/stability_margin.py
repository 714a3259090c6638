"""The stability-margin constraint ρ(M) ≤ ρ_max of the minimum-TCOT NLP, with its exact gradient.

The row is the spectral radius of the monodromy M as a function of the
NLP's own unknowns, ρ(M(z, a)): z the multiple-shooting unknowns (node
states, segment durations), a the free parameters. M is the saltation
monodromy built on z itself (:class:`cargo_opt.hybrid.monodromy_derivative.MonodromyDerivative`:
every node interval's state-transition matrix from its node, the events'
saltation matrices at the times the durations give), so on the NLP's
feasible set (c(z, p(a)) = 0: z is the orbit) it is the orbit's Floquet
monodromy, and no orbit is re-solved at the NLP's iterates (an inner Newton
would fail at trial points far off the orbit, and its NaN ends IPOPT's
line search). ρ = max |eig M_r|, M_r without the translation rows and
columns (the Poincaré map's Jacobian: the forward position's multiplier is 1
by symmetry).

Gradient: with μ the dominant multiplier, v and w its right and left
eigenvectors, the derivative along a unit vector e of (z, a) is

    ∂ρ/∂e = Re( conj(μ)/|μ| · wᴴ δM_e v / (wᴴ v) ),

computed without forming δM: :meth:`MonodromyDerivative.gradient
<cargo_opt.hybrid.monodromy_derivative.MonodromyDerivative.gradient>` differentiates
wᴴ M v factor by factor, with the second-order variational equations of
each node interval along v carried to it (and along the parameters a moves)
and CasADi's derivative of the saltation matrices, so its cost does not grow
with the number of unknowns. M itself needs the first-order node flows only
(the shooting problem's, which keep the NLP's own evaluations). Exact to the
integrator's tolerance (for a complex pair, either member gives the same).
Along the orbit manifold's tangent t_k = (dz*/da_k, e_k) it is the
derivative of the reduced function ρ̃(a) = ρ(M(z*(a), a)). ρ is smooth
where its eigenvalue (or complex pair) is simple; where two multipliers of
distinct phase and equal modulus cross it kinks, as any spectral radius
does. A node interval the integrator cannot finish (a trial point far off)
gives NaN, which IPOPT treats as an evaluation error and answers with a
shorter step.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import scipy.linalg

from cargo_opt.hybrid.monodromy_derivative import MonodromyDerivative
from cargo_opt.hybrid.node_flows.callbacks import GuardedCallback, vector, write
from cargo_opt.hybrid.shooting import ShootingProblem


class StabilityMargin:
    """ρ(M(z, a)) as a CasADi Function of the NLP's unknowns w (see the module docs).

    ``shooting`` the NLP's shooting problem (z = w[:its size]), ``p0`` its
    parameter vector, ``free_index`` the positions of a in p and ``a_slice``
    in w, ``nw`` the size of w; ``name`` the Function's, unique per NLP
    (``ca.cse`` takes two Functions of one name for the same Function, so two
    gaits' margins need two names).
    """

    def __init__(self, shooting: ShootingProblem, p0: np.ndarray, free_index: list[int], a_slice: slice, nw: int,
                 name: str = "spectral_radius"):
        self.shooting, self.p0, self.free_index, self.a_slice, self.nw = shooting, p0, free_index, a_slice, nw
        self.monodromy = MonodromyDerivative(shooting)
        self.keep = [i for i in range(shooting.system.nx) if i not in shooting.translation]
        nz, na = shooting.layout.size, len(free_index)
        #: the unit vectors of (z, a) as directions of (z, p)
        self.units = np.zeros((nz + p0.size, nz + na))
        self.units[:nz, :nz] = np.eye(nz)
        self.units[nz + np.asarray(free_index, int), nz + np.arange(na)] = 1.0
        #: the parameters those directions move (the free ones), whose sensitivities the gradient's factors need
        self.moved = self.monodromy.moved(self.units, nz)
        self.columns = list(range(nz)) + list(range(nw))[a_slice]
        self.cache: dict[tuple[bytes, bool], tuple[float, np.ndarray]] = {}
        self.function = _Radius(self, name)

    def parameters(self, a: np.ndarray) -> np.ndarray:
        p = self.p0.copy()
        p[self.free_index] = a
        return p

    def radius_and_gradient(self, z: np.ndarray, p: np.ndarray, gradient: bool = True) -> tuple[float, np.ndarray]:
        """ρ of M_r at (z, p) and, when asked, ∂ρ/∂(z, a) = Re(conj(μ)/|μ| · wᴴ δM v / wᴴ v) (see the module docs).

        Without the gradient the second array is empty.
        """
        factors = None
        if gradient:  # the factors with the events' derivatives, for M and its gradient both
            factors = self.monodromy.factors(z, p, self.moved)
            m = self.monodromy.product(factors)
        else:
            m = self.monodromy(z, p)
        keep = np.ix_(self.keep, self.keep)
        values, left, right = scipy.linalg.eig(m[keep], left=True, right=True)
        k = int(np.argmax(np.abs(values)))
        mu, w, v = values[k], left[:, k], right[:, k]
        if not gradient:
            return float(abs(mu)), np.zeros(0)
        nx = m.shape[0]
        row, column = np.zeros(nx, complex), np.zeros(nx, complex)  # wᴴ and v, zero in the translation indices
        row[self.keep], column[self.keep] = w.conj(), v
        d_mu = self.monodromy.gradient(z, p, row, column, self.units, factors) / (w.conj() @ v)
        return float(abs(mu)), np.real(np.conj(mu) / abs(mu) * d_mu)

    def evaluate(self, w: np.ndarray, gradient: bool = True) -> tuple[float, np.ndarray]:
        """(ρ, ∂ρ/∂(z, a)) at w, NaN where a node interval fails; cached per w (the gradient only when asked)."""
        key = (w.tobytes(), gradient)
        if key not in self.cache:
            z, p = w[:self.shooting.layout.size], self.parameters(w[self.a_slice])
            try:
                result = self.radius_and_gradient(z, p, gradient)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                result = (math.nan, np.full(self.units.shape[1] if gradient else 0, math.nan))
            if len(self.cache) > 64:
                self.cache.clear()
            self.cache[key] = result
        return self.cache[key]


class _Radius(GuardedCallback):
    """w → ρ (1 × 1), its Jacobian nonzero in the columns of z and a."""

    def __init__(self, margin: StabilityMargin, name: str):
        ca.Callback.__init__(self)
        self.margin = margin
        self._jacobian = None
        self.construct(name, {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.margin.nw, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def _eval(self, args, res):
        write(res[0], self.margin.evaluate(vector(args[0]), gradient=False)[0])

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _RadiusJacobian(self.margin, name, opts)
        return self._jacobian


class _RadiusJacobian(GuardedCallback):
    def __init__(self, margin: StabilityMargin, name: str, opts: dict):
        ca.Callback.__init__(self)
        self.margin = margin
        self.pattern = ca.Sparsity.triplet(1, margin.nw, [0] * len(margin.columns), margin.columns)
        self.construct(name, opts)

    def get_n_in(self):
        return 2  # w and the nominal output (unused)

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.margin.nw, 1) if i == 0 else ca.Sparsity(1, 1)

    def get_sparsity_out(self, i):
        return self.pattern

    def _eval(self, args, res):
        write(res[0], self.margin.evaluate(vector(args[0]))[1])  # the nonzeros: the columns of z and a, in order
