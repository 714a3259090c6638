"""The stability-margin constraint ρ(M) ≤ ρ_max of the minimum-TCOT NLP, with its exact gradient.

The spectral radius of the monodromy M is a function of the orbit *and* its
first derivatives, so as an NLP row over all unknowns w = (z, a, …) its
gradient would need second derivatives of every node flow in every
direction of z. The row here is instead the reduced function

    ρ̃(a) = ρ(M(z*(a), a)),

with z*(a) the periodic orbit of the NLP's mode sequence at the actuation a
(Newton on the shooting residual c(z, p(a)) = 0 from the NLP's current z).
On the NLP's feasible set, where c = 0 makes z = z*(a) (locally unique),
ρ̃(a) equals ρ(M(z, a)), so the NLP with this row has the same feasible set
and the same optima as with the full one; its gradient is zero in every
unknown but a, and it needs second derivatives only along one direction
per free parameter.

Value: M is the saltation monodromy of the orbit
(:class:`cargo_opt.hybrid.floquet.MonodromyDerivative`: the node intervals'
state-transition matrices and the events' saltation matrices, as
:func:`cargo_opt.hybrid.floquet.floquet` builds it), ρ = max |eig M_r|, M_r
without the translation rows and columns (the Poincaré map's Jacobian: the
forward position's multiplier is 1 by symmetry).

Gradient: dρ̃/da_k is the derivative of ρ along the orbit manifold's
tangent t_k = (dz*/da_k, e_k), dz*/da_k = −c_z⁻¹ c_{a_k} (from the exact
shooting Jacobian). Along t_k, δM_k comes from the second-order variational
equations of every node interval and CasADi's derivative of the saltation
matrices (:class:`~cargo_opt.hybrid.floquet.MonodromyDerivative`), and with
μ the dominant multiplier, v and w its right and left eigenvectors,

    dρ̃/da_k = Re( conj(μ)/|μ| · wᴴ δM_k v / (wᴴ v) ),

exact to the integrator's tolerance (for a complex pair, either member
gives the same). ρ is smooth where its eigenvalue (or complex pair) is
simple; where two multipliers of distinct phase and equal modulus cross it
kinks, as any spectral radius does.

Newton stops at max |c| ≤ ``NEWTON_TOLERANCE``, or, where the shooting
Jacobian is so ill-conditioned (a nearly grazing event) that the
integrator's noise keeps it above, at its best iterate within the shooting
problem's ``max_residual`` (the residual the orbit check accepts). A Newton
failure (an actuation with no nearby orbit, e.g. a line-search trial point
far off) returns NaN, which IPOPT treats as an evaluation error and answers
with a shorter step.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import scipy.linalg

from cargo_opt.hybrid.floquet import MonodromyDerivative
from cargo_opt.hybrid.shooting import ShootingProblem

#: Newton on c(z, p(a)) = 0: target max |c| and iteration limit.
NEWTON_TOLERANCE = 1e-11
NEWTON_ITERATIONS = 12


class StabilityMargin:
    """ρ̃(w) as a CasADi Function of the NLP's unknowns (see the module docs).

    ``shooting`` the NLP's shooting problem, ``p0`` its parameter vector,
    ``free_index`` the positions of a in p and ``a_slice`` in w.
    """

    def __init__(self, shooting: ShootingProblem, p0: np.ndarray, free_index: list[int], a_slice: slice, nw: int):
        self.shooting, self.p0, self.free_index, self.a_slice, self.nw = shooting, p0, free_index, a_slice, nw
        z, p = ca.MX.sym("z", shooting.layout.size), ca.MX.sym("p", shooting.system.np)
        c = shooting.residual(z, p)
        self.jacobians = ca.Function("shooting_jacobians", [z, p], [c, ca.jacobian(c, z), ca.jacobian(c, p)])
        self.monodromy = MonodromyDerivative(shooting)
        self.keep = [i for i in range(shooting.system.nx) if i not in shooting.translation]
        self.last_orbit = None
        self.cache: dict[bytes, tuple[float, np.ndarray]] = {}
        self.function = _Radius(self)

    def parameters(self, a: np.ndarray) -> np.ndarray:
        p = self.p0.copy()
        p[self.free_index] = a
        return p

    def _jacobians(self, z: np.ndarray, p: np.ndarray):
        c, jz, jp = self.jacobians(z, p)
        return np.asarray(c).ravel(), np.asarray(jz), np.asarray(jp)

    def orbit(self, z: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """z*(a) by Newton, with ∂c/∂z and ∂c/∂p there; None if no start converges.

        Starts: the last orbit found moved along its tangents to a (the
        first-order predictor of a continuation step), then z.
        """
        p = self.parameters(a)
        starts = [z]
        if self.last_orbit is not None:
            a_last, z_last, tangents = self.last_orbit
            starts.insert(0, z_last + tangents @ (a - a_last))
        accept = self.shooting.options.max_residual
        for start in starts:
            z_k, best = np.array(start, dtype=float), None
            try:
                for _ in range(NEWTON_ITERATIONS):
                    c, jz, jp = self._jacobians(z_k, p)
                    size = float(np.max(np.abs(c)))
                    if not math.isfinite(size):
                        break
                    if best is None or size < best[0]:
                        best = (size, z_k, jz, jp)
                    elif size > 0.5 * best[0] and best[0] <= accept:
                        break  # stalled at the noise floor of an ill-conditioned Jacobian
                    if size <= NEWTON_TOLERANCE:
                        break
                    z_k = z_k - np.linalg.solve(jz, c)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                pass
            if best is not None and best[0] <= accept:
                return best[1:]
        return None

    def radius(self, m: np.ndarray) -> float:
        """ρ of the Poincaré map: M without the translation rows and columns (their multiplier is 1 by symmetry)."""
        return float(np.max(np.abs(np.linalg.eigvals(m[np.ix_(self.keep, self.keep)]))))

    def radius_and_gradient(self, m: np.ndarray, d_m: np.ndarray) -> tuple[float, np.ndarray]:
        """ρ of M_r and its derivatives along the K directions of d_m (K × nx × nx): Re(conj(μ)/|μ| · wᴴ δM v / wᴴ v)."""
        keep = np.ix_(self.keep, self.keep)
        values, left, right = scipy.linalg.eig(m[keep], left=True, right=True)
        k = int(np.argmax(np.abs(values)))
        mu, w, v = values[k], left[:, k], right[:, k]
        d_mu = np.array([w.conj() @ d[keep] @ v for d in d_m]) / (w.conj() @ v)
        return float(abs(mu)), np.real(np.conj(mu) / abs(mu) * d_mu)

    def evaluate(self, w: np.ndarray) -> tuple[float, np.ndarray]:
        """(ρ̃, dρ̃/da) at w (NaN where the orbit does not re-solve); cached per a."""
        a = w[self.a_slice]
        key = a.tobytes()
        if key in self.cache:
            return self.cache[key]
        found = self.orbit(w[:self.shooting.layout.size], a)
        if found is None:
            result = (math.nan, np.full(a.size, math.nan))
        else:
            z, jz, jp = found
            tangents = np.zeros((z.size + self.p0.size, a.size))
            tangents[:z.size] = -np.linalg.solve(jz, jp[:, self.free_index])
            self.last_orbit = (a.copy(), z, tangents[:z.size])
            tangents[z.size + np.asarray(self.free_index), np.arange(a.size)] = 1.0
            result = self.radius_and_gradient(*self.monodromy(z, self.parameters(a), tangents))
        if len(self.cache) > 64:
            self.cache.clear()
        self.cache[key] = result
        return result


class _Radius(ca.Callback):
    """w → ρ̃ (1 × 1), its Jacobian nonzero in the actuation columns only."""

    def __init__(self, margin: StabilityMargin):
        ca.Callback.__init__(self)
        self.margin = margin
        self._jacobian = None
        self.construct("spectral_radius", {"enable_fd": False})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.margin.nw, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(1, 1)

    def eval(self, args):
        return [self.margin.evaluate(np.asarray(args[0], float).ravel())[0]]

    def has_jacobian(self):
        return True

    def get_jacobian(self, name, inames, onames, opts):
        self._jacobian = _RadiusJacobian(self.margin, name, opts)
        return self._jacobian


class _RadiusJacobian(ca.Callback):
    def __init__(self, margin: StabilityMargin, name: str, opts: dict):
        ca.Callback.__init__(self)
        self.margin = margin
        columns = list(range(margin.nw))[margin.a_slice]
        self.pattern = ca.Sparsity.triplet(1, margin.nw, [0] * len(columns), columns)
        self.construct(name, opts)

    def get_n_in(self):
        return 2  # w and the nominal output (unused)

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.margin.nw, 1) if i == 0 else ca.Sparsity(1, 1)

    def get_sparsity_out(self, i):
        return self.pattern

    def eval(self, args):
        gradient = self.margin.evaluate(np.asarray(args[0], float).ravel())[1]
        return [ca.DM(self.pattern, gradient)]
