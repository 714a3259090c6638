"""The stability-margin constraint ρ(M) ≤ ρ_max of the minimum-TCOT NLP.

The spectral radius of the monodromy M is a function of the orbit *and* its
first derivatives, so as an NLP row over all unknowns w = (z, a, …) its
gradient would need second derivatives of every node flow. The row here is
instead the reduced function

    ρ̃(a) = ρ(M(z*(a), a)),

with z*(a) the periodic orbit of the NLP's mode sequence at the actuation a
(Newton on the shooting residual c(z, p(a)) = 0 from the NLP's current z).
On the NLP's feasible set, where c = 0 makes z = z*(a) (locally unique),
ρ̃(a) equals ρ(M(z, a)), so the NLP with this row has the same feasible set
and the same optima as with the full one; its gradient is zero in every
unknown but a.

Value: M from the shooting Jacobian at z*(a)
(:func:`cargo_opt.hybrid.floquet.monodromy_from_jacobian`, the saltation
monodromy without extra integration), ρ = max |eig M_r|, M_r without the
translation rows and columns (the Poincaré map's Jacobian, as
:func:`cargo_opt.hybrid.floquet.floquet` reduces it: the forward position's
multiplier is 1 by symmetry).

Gradient: dρ̃/da_k is the derivative of ρ along the orbit manifold's tangent
t_k = (dz*/da_k, e_k), dz*/da_k = −c_z⁻¹ c_{a_k} (exact, from the same
Jacobian); the second derivatives of the flow that dM/dt_k needs come from a
central difference of the exact Jacobian along t_k (two Jacobian evaluations
per free parameter, no orbit re-solve), so the gradient is second-order
accurate in the step, not exact. ρ is smooth where its eigenvalue (or
complex pair) is simple; where two multipliers of equal modulus cross it
kinks, as any spectral radius does.

A Newton failure (an actuation with no nearby orbit, e.g. a line-search
trial point far off) returns NaN, which IPOPT treats as an evaluation error
and answers with a shorter step.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from cargo_opt.hybrid.floquet import monodromy_from_jacobian
from cargo_opt.hybrid.shooting import ShootingProblem

#: Newton on c(z, p(a)) = 0: target max |c| and iteration limit.
NEWTON_TOLERANCE = 1e-11
NEWTON_ITERATIONS = 12
#: Relative step of the central differences along the manifold's tangents.
TANGENT_STEP = 1e-5


class StabilityMargin:
    """ρ̃(w) as a CasADi Function of the NLP's unknowns (see the module docs).

    ``shooting`` the NLP's shooting problem, ``p0`` its parameter vector,
    ``free_index`` the positions of a in p and ``a_slice`` in w; ``name``
    the Function's, unique per NLP (``ca.cse`` takes two Functions of one
    name for the same Function, so two gaits' margins need two names).
    """

    def __init__(self, shooting: ShootingProblem, p0: np.ndarray, free_index: list[int], a_slice: slice, nw: int,
                 name: str = "spectral_radius"):
        self.shooting, self.p0, self.free_index, self.a_slice, self.nw = shooting, p0, free_index, a_slice, nw
        z, p = ca.MX.sym("z", shooting.layout.size), ca.MX.sym("p", shooting.system.np)
        c = shooting.residual(z, p)
        self.jacobians = ca.Function("shooting_jacobians", [z, p], [c, ca.jacobian(c, z), ca.jacobian(c, p)])
        self.last_orbit = None
        self.cache: dict[bytes, tuple[float, np.ndarray]] = {}
        self.function = _Radius(self, name)

    def parameters(self, a: np.ndarray) -> np.ndarray:
        p = self.p0.copy()
        p[self.free_index] = a
        return p

    def _jacobians(self, z: np.ndarray, p: np.ndarray):
        c, jz, jp = self.jacobians(z, p)
        return np.asarray(c).ravel(), np.asarray(jz), np.asarray(jp)

    def orbit(self, z: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """z*(a) by Newton from z (then from the last orbit found), with ∂c/∂z and ∂c/∂p there; None if neither converges."""
        p = self.parameters(a)
        starts = [z] + ([self.last_orbit] if self.last_orbit is not None else [])
        for start in starts:
            z_k = np.array(start, dtype=float)
            try:
                for _ in range(NEWTON_ITERATIONS):
                    c, jz, jp = self._jacobians(z_k, p)
                    if not np.all(np.isfinite(c)):
                        break
                    if np.max(np.abs(c)) <= NEWTON_TOLERANCE:
                        self.last_orbit = z_k
                        return z_k, jz, jp
                    z_k = z_k - np.linalg.solve(jz, c)
            except (RuntimeError, ValueError, np.linalg.LinAlgError):
                continue
        return None

    def radius(self, jz: np.ndarray) -> float:
        """ρ of the Poincaré map: M without the translation rows and columns (their multiplier is 1 by symmetry)."""
        keep = [i for i in range(self.shooting.system.nx) if i not in self.shooting.translation]
        m = monodromy_from_jacobian(self.shooting, jz)[np.ix_(keep, keep)]
        return float(np.max(np.abs(np.linalg.eigvals(m))))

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
            gradient = np.zeros(a.size)
            for k, index in enumerate(self.free_index):
                step = TANGENT_STEP * max(1.0, abs(a[k]))
                dz = -np.linalg.solve(jz, jp[:, index])
                e = np.zeros(a.size)
                e[k] = 1.0
                sides = []
                for sign in (1.0, -1.0):
                    _, jz_side, _ = self._jacobians(z + sign * step * dz, self.parameters(a + sign * step * e))
                    sides.append(self.radius(jz_side))
                gradient[k] = (sides[0] - sides[1]) / (2 * step)
            result = (self.radius(jz), gradient)
        if len(self.cache) > 64:
            self.cache.clear()
        self.cache[key] = result
        return result


class _Radius(ca.Callback):
    """w → ρ̃ (1 × 1), its Jacobian nonzero in the actuation columns only."""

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
