"""Named blocks of a nonlinear program: unknowns, constraints and parameters found by what they are.

An optimiser that slices its decision vector by index arithmetic and finds
its constraints by the text of their labels breaks when a block is added or
renamed. Here every part of the NLP is a :class:`Block` added to an
:class:`NlpLayout` with its *kind* (a :class:`VariableKind` or
:class:`ConstraintKind`), the *gait* it belongs to (a payload's label in a
multi-gait NLP, None for shared parts), the mode and segment it describes,
its bounds and its guess. The layout assembles w, g, their bounds and the
parameter vector θ, and answers questions by kind and tag: the rows of the
hop-height constraints of gait "100 kg", the sum of their multipliers, the
active inequalities, the largest violation per design block. Labels are for
people (reports, messages) and never steer the code.

Several gaits with shared unknowns fit one layout: each gait adds its blocks
under its own ``gait`` tag and takes the shared unknowns (e.g. the design
parameters, kind :attr:`VariableKind.DESIGN`) as expressions.

Sign convention (CasADi's): the Lagrangian is f + λ_gᵀ g + λ_xᵀ w, so a
multiplier λ > 0 belongs to an upper bound and λ < 0 to a lower one, and the
optimal value's derivative in the bound b of a row g ≤ b is −λ.
"""

from __future__ import annotations

import dataclasses
import enum
from dataclasses import dataclass

import casadi as ca
import numpy as np


class VariableKind(enum.Enum):
    """What a block of unknowns is."""

    SHOOTING = "multiple-shooting unknowns (node states, segment durations, shift)"
    ACTUATION = "free actuation parameters"
    APEX_OFFSET = "apex offsets after liftoff [s]"
    NODE_QUADRATURE = "per-node-interval integrals: the supplied energy [J], each period-mean limit's quadrature"
    DESIGN = "shared design parameters"
    EPIGRAPH = "epigraph variable of a worst-case objective"
    RELAXATION = "relaxation of a design block (phase 1)"


class ConstraintKind(enum.Enum):
    """What a block of constraint rows is: its report label, whether it is a design requirement, a sequence boundary.

    *Design* blocks (the robot's named limits, the hop height, the speed, the
    stability margin) are what a designer asks for and what phase 1 relaxes;
    the others are the orbit's physics. *Boundary* blocks keep the mode
    sequence what it is: an active one means the optimum lies where the
    gait would change its sequence.
    """

    SHOOTING = ("shooting residual", False, False)
    GUARD = ("guard stays armed", False, True)
    FIRING_GUARD = ("firing guard stays armed", False, True)
    PATH_LIMIT = ("a named limit along the gait", True, False)
    NODE_QUADRATURE = ("node quadratures", False, False)
    OUTCOME_TAKEN = ("taken outcome admissible", False, True)
    OUTCOME_EXCLUDED = ("earlier outcome inadmissible", False, True)
    MEAN_LIMIT = ("a named limit on a period mean", True, False)
    SPEED = ("positive speed", True, False)
    APEX = ("apex (vertical velocity 0)", False, False)
    HOP_HEIGHT = ("hop height", True, False)
    APEX_INSIDE = ("apex inside its flight segment", False, False)
    STABILITY = ("stability margin", True, False)
    EPIGRAPH = ("epigraph: each gait's objective below the worst", False, False)
    SHARED_ACTUATION = ("a scenario's actuation equals the nominal gait's", False, False)

    def __init__(self, label: str, design: bool, boundary: bool):
        self.label, self.design, self.boundary = label, design, boundary


@dataclass(frozen=True)
class Block:
    """One named block of w (a variable block) or of g (a constraint block).

    ``start``/``size`` its place in the assembled vector (set by the layout,
    read through :meth:`NlpLayout.of`), ``entries`` names of its entries
    where they have names (the actuation's parameters), ``label`` its text
    in reports.
    """

    kind: VariableKind | ConstraintKind
    label: str
    start: int
    size: int
    lower: np.ndarray
    upper: np.ndarray
    gait: str | None = None
    mode: str | None = None
    segment: int | None = None
    limit: str | None = None
    entries: tuple[str, ...] = ()

    @property
    def slice(self) -> slice:
        return slice(self.start, self.start + self.size)

    @property
    def inequality(self) -> bool:
        return not np.all(self.lower == self.upper)

    def matches(self, kind, tags: dict) -> bool:
        kinds = kind if isinstance(kind, tuple) else (kind,)
        return (kind is None or self.kind in kinds) and all(getattr(self, k) == v for k, v in tags.items())


def _filled(value, size: int) -> np.ndarray:
    return np.broadcast_to(np.asarray(value, float), (size,)).astype(float).copy()


class NlpLayout:
    """The blocks of one NLP, in the order added: w, g, their bounds, the guess and the parameters θ."""

    def __init__(self):
        self.variables: list[Block] = []
        self.constraints: list[Block] = []
        self._symbols: list[ca.MX] = []
        self._guesses: list[np.ndarray] = []
        self._rows: list[ca.MX] = []
        self.parameter_names: list[str] = []
        self._parameters: list[ca.MX] = []
        self.theta0: list[float] = []

    # -- adding

    def add_variable(self, kind: VariableKind, guess, lower=-np.inf, upper=np.inf, *, label: str | None = None,
                     entries: tuple[str, ...] = (), **tags) -> ca.MX:
        """A block of unknowns with its guess and bounds (scalars broadcast); returns its symbol."""
        guess = np.atleast_1d(np.asarray(guess, float)).ravel()
        size = guess.size
        start = sum(b.size for b in self.variables)
        symbol = ca.MX.sym(f"w{len(self.variables)}", size)
        self.variables.append(Block(kind, label or kind.value, start, size, _filled(lower, size), _filled(upper, size),
                                    entries=tuple(entries), **tags))
        self._symbols.append(symbol)
        self._guesses.append(guess)
        return symbol

    def add_constraint(self, kind: ConstraintKind, expr: ca.MX, lower, upper, *, label: str | None = None,
                       **tags) -> Block:
        """A block of rows lower ≤ expr ≤ upper (scalars broadcast)."""
        size = expr.numel()
        block = Block(kind, label or kind.label, sum(b.size for b in self.constraints), size, _filled(lower, size),
                      _filled(upper, size), **tags)
        self.constraints.append(block)
        self._rows.append(expr)
        return block

    def set_lower(self, kind: ConstraintKind, lower, **tags) -> None:
        """Move the lower bound of every constraint block of ``kind`` with the given tags to ``lower`` (the rows stay:
        a re-solve of the same NLP at another bound)."""
        self.constraints = [dataclasses.replace(b, lower=_filled(lower, b.size)) if b.matches(kind, tags) else b
                            for b in self.constraints]

    def set_variable_bounds(self, kind: VariableKind, lower, upper, **tags) -> None:
        """Move the bounds of every unknown block of ``kind`` with the given tags (a re-solve at other bounds)."""
        self.variables = [dataclasses.replace(b, lower=_filled(lower, b.size), upper=_filled(upper, b.size))
                          if b.matches(kind, tags) else b for b in self.variables]

    def set_parameters(self, values: dict[str, float]) -> None:
        """Solve from now on at these values of named parameters θ (the others keep theirs)."""
        self.theta0 = [float(values.get(name, value)) for name, value in zip(self.parameter_names, self.theta0)]

    def add_parameter(self, name: str, value: float) -> ca.MX:
        """A named NLP parameter θ (the NLP is solved at its value; its sensitivities are ∂/∂θ)."""
        symbol = ca.MX.sym(name)
        self.parameter_names.append(name)
        self._parameters.append(symbol)
        self.theta0.append(float(value))
        return symbol

    # -- the assembled NLP

    @property
    def w(self) -> ca.MX:
        return ca.vertcat(*self._symbols)

    @property
    def theta(self) -> ca.MX:
        return ca.vertcat(*self._parameters)

    def g(self) -> ca.MX:
        """All constraint rows, with common subexpressions shared (one integrator call per node interval)."""
        return ca.cse(ca.vertcat(*self._rows))

    def pairs(self) -> list[tuple[Block, ca.MX]]:
        """Every constraint block with its expression, in order (to build a variant of the NLP, e.g. phase 1)."""
        return list(zip(self.constraints, self._rows))

    @property
    def w0(self) -> np.ndarray:
        return np.concatenate(self._guesses)

    @property
    def lbw(self) -> np.ndarray:
        return np.concatenate([b.lower for b in self.variables])

    @property
    def ubw(self) -> np.ndarray:
        return np.concatenate([b.upper for b in self.variables])

    @property
    def lbg(self) -> np.ndarray:
        return np.concatenate([b.lower for b in self.constraints])

    @property
    def ubg(self) -> np.ndarray:
        return np.concatenate([b.upper for b in self.constraints])

    @property
    def nw(self) -> int:
        return sum(b.size for b in self.variables)

    @property
    def ng(self) -> int:
        return sum(b.size for b in self.constraints)

    # -- finding by name

    def find(self, kind, **tags) -> list[Block]:
        """Every block (variables for a VariableKind, constraints otherwise) of ``kind`` with the given tags."""
        first = kind[0] if isinstance(kind, tuple) else kind
        pool = self.variables if isinstance(first, VariableKind) else self.constraints
        return [b for b in pool if b.matches(kind, tags)]

    def one(self, kind, **tags) -> Block:
        """The single block of ``kind`` with the given tags (an error if there is not exactly one)."""
        found = self.find(kind, **tags)
        if len(found) != 1:
            raise KeyError(f"{len(found)} blocks of kind {kind} with {tags}, expected one")
        return found[0]

    def of(self, vector: np.ndarray, kind, **tags) -> np.ndarray:
        """The entries of ``vector`` (w, g or their multipliers) in the single matching block."""
        return np.asarray(vector)[self.one(kind, **tags).slice]

    def multiplier(self, lam_g: np.ndarray, kind: ConstraintKind, **tags) -> float:
        """Sum of the multipliers of every matching constraint block."""
        return float(sum(np.sum(lam_g[b.slice]) for b in self.find(kind, **tags)))

    def violations(self, g: np.ndarray, design: bool = True) -> dict[str, float]:
        """Largest violation per (design) constraint block at the values g (≤ 0: satisfied), by label."""
        return {b.label: float(np.max(np.maximum(b.lower - g[b.slice], g[b.slice] - b.upper)))
                for b in self.constraints if b.kind.design == design}

    def active(self, w: np.ndarray, g: np.ndarray, lam_g: np.ndarray, lam_x: np.ndarray,
               tolerance: float = 1e-6) -> list[dict]:
        """Inequality rows, and bounds of named unknowns, whose multipliers are non-zero (relative to the largest).

        Each entry: ``name`` (its label), ``kind`` (the block kind's name),
        ``gait``, ``value``, ``bound``, ``multiplier``.
        """
        scale = max(1.0, float(np.max(np.abs(lam_g)))) * tolerance
        found = []
        for blocks, values, lams, named in ((self.constraints, g, lam_g, False), (self.variables, w, lam_x, True)):
            for block in blocks:
                if named and not block.entries or not block.inequality:
                    continue
                for k in range(block.size):
                    lam = float(lams[block.start + k])
                    if abs(lam) <= scale:
                        continue
                    bound = block.upper[k] if lam > 0 else block.lower[k]
                    name = (f"bound on {block.entries[k]}" if named else
                            block.label + (f" [{k}]" if block.size > 1 else ""))
                    found.append({"name": name, "kind": block.kind.name, "gait": block.gait,
                                  "value": float(values[block.start + k]), "bound": float(bound), "multiplier": lam})
        return found


def worst_of(layout: NlpLayout, terms: list[tuple[ca.MX, str]], gait: str | None = None) -> ca.MX:
    """The worst of ``terms`` ((objective expression, gait tag), ...) as an epigraph variable t (tagged ``gait``
    where it belongs to one group of gaits) with one row term_k ≤ t per term, started at the worst term at the
    layout's guess."""
    values = ca.vertcat(*[expr for expr, _ in terms])
    start = np.asarray(ca.Function("terms", [layout.w], [values])(layout.w0)).ravel()
    worst = layout.add_variable(VariableKind.EPIGRAPH, [float(np.max(start))], gait=gait)
    for expr, tag in terms:
        layout.add_constraint(ConstraintKind.EPIGRAPH, expr - worst, -np.inf, 0.0, gait=tag)
    return worst


def share_actuation(layout: NlpLayout, gaits) -> None:
    """Rows a_k = a_0 tying every gait's actuation (blocks with ``a`` and ``gait``) to the first's."""
    for g in gaits[1:]:
        layout.add_constraint(ConstraintKind.SHARED_ACTUATION, g.a - gaits[0].a, 0.0, 0.0, gait=g.gait)
