"""The minimum-TCOT NLP's settings, declared once: type, bounds, description; checks and problem-file keys follow.

Each setting of :class:`MinTcotOptions` has a :class:`~cargo_opt.settings.Setting`
row in :data:`OPTION_TABLE`. ``MinTcotOptions.__post_init__`` checks every
value against its row, and the problem kinds build their ``optimisation:``
keys from the same rows and the dataclass's defaults
(:func:`~cargo_opt.problems.schema.settings_section`), so a bound or a
description is written in one place.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields

from cargo_opt.hybrid.node_flows import INTEGRATORS
from cargo_opt.hybrid.shooting import ShootingOptions
from cargo_opt.robots.interface import RobotModel
from cargo_opt.settings import COUNT, POSITIVE, Bounds, Setting, check_settings


class ProtocolFilter(str, enum.Enum):
    """What a minimum-TCOT optimum does about the paper's 50-cycle filter
    (:func:`cargo_opt.optimisation.optimum.optimum_from_start`)."""

    REFINE = "refine"  # re-solve with the hop bound raised where only the transient's hops fail the filter
    REPORT = "report"  # keep the optimum at min_hop_height; the filter's verdict is reported beside it


class ScenarioObjective(str, enum.Enum):
    """What the robust NLP minimises (the scenarios of :mod:`cargo_opt.optimisation.scenarios`)."""

    NOMINAL = "nominal"  # the nominal gait's TCOT
    WORST = "worst"  # the worst TCOT over the scenarios


class Hessian(str, enum.Enum):
    """IPOPT's Hessian of the Lagrangian."""

    LIMITED_MEMORY = "limited-memory"  # L-BFGS from the exact gradients
    EXACT = "exact"  # second-order sensitivities through every integrator: CVODES only


#: Every numeric or enumerated setting of :class:`MinTcotOptions` (``free``, ``bounds`` and
#: ``sensitivities`` are names, checked against the model when the NLP is built).
OPTION_TABLE = {
    "min_hop_height": Setting("least apex foot clearance of the optimal orbit", Bounds(low=0.0, unit="m")),
    "min_speed": Setting("least mean forward speed of the optimal orbit", Bounds(low=0.0, unit="m/s")),
    "max_spectral_radius": Setting("stability margin rho_max: the NLP constrains the spectral radius of the "
                                   "optimum's monodromy to <= rho_max (null: no margin; rho < 1 is reported "
                                   "either way)", POSITIVE, optional=True),
    "frequency_half_width": Setting("the frequency stays within f_nat (Eq. 17) +- this",
                                    Bounds(low=0.0, low_open=True, unit="Hz")),
    "nodes_per_segment": Setting("shooting nodes per mode segment (path constraints at the interior ones)", COUNT),
    "rtol": Setting("relative tolerance of the node integrators", POSITIVE),
    "atol": Setting("absolute tolerance of the node integrators", POSITIVE),
    "tolerance": Setting("IPOPT's tol", POSITIVE),
    "constraint_tolerance": Setting("IPOPT's constr_viol_tol (max |c| in the shooting units)", POSITIVE),
    "acceptable_tolerance": Setting("IPOPT's acceptable_tol", POSITIVE),
    "max_iterations": Setting("IPOPT iterations at most", COUNT),
    "hessian": Setting("IPOPT's Hessian: limited-memory (L-BFGS) or exact", choices=tuple(h.value for h in Hessian)),
    "integrator": Setting("the node intervals' integrator", choices=INTEGRATORS),
    "protocol_filter": Setting("refine: where the paper's 50-cycle protocol from standstill fails only because its "
                               "transient hops below min_hop_height, re-solve with the hop bound raised until it "
                               "passes (the optimum then passes the paper's filter too); report: keep the optimum at "
                               "min_hop_height and report the filter's verdict beside the long-run verification",
                               choices=tuple(f.value for f in ProtocolFilter)),
}


@dataclass(frozen=True)
class MinTcotOptions:
    """Settings of the minimum-TCOT NLP (each checked against its :data:`OPTION_TABLE` row).

    ``min_hop_height`` [m] the apex clearance bound; ``min_speed`` [m/s] the
    least mean forward speed; ``max_spectral_radius`` ρ_max, the stability
    margin constrained in the NLP (None: none; ρ < 1 is reported either way); ``free`` the actuation
    parameters optimised (None: all of the torque profile's); ``bounds``
    {name: (low, high)} overriding the default bounds of free parameters;
    ``frequency_half_width`` [Hz] the default frequency bound around f_nat
    (Eq. 17); ``nodes_per_segment`` shooting nodes per segment (path
    constraints sit at its interior nodes); ``rtol``/``atol`` of the node
    integrators; ``tolerance`` IPOPT's tol and ``constraint_tolerance`` its
    constr_viol_tol (max |c| in the shooting units); IPOPT stops early at an
    *acceptable* point after 3 iterations with dual infeasibility ≤
    ``acceptable_tolerance`` and constraint violation ≤ 10·constraint_tolerance
    (the integrators' noise floor at rtol 1e-10 keeps it from the tight
    targets at some payloads; the orbit check afterwards holds the residual
    to 1e-8 either way, re-solving by Newton where it does not); ``max_iterations``; ``hessian``
    ``"limited-memory"`` or ``"exact"`` (:class:`Hessian`); ``integrator`` of the node intervals
    (``ShootingOptions.integrator``: ``"compiled"`` or ``"cvodes"``);
    ``sensitivities`` the model parameters θ (by name) by which the optimum is
    differentiated after the solve (:mod:`cargo_opt.optimisation.sensitivities`):
    they enter the NLP as parameters and the node flows integrate their
    sensitivities too. ``protocol_filter`` (:class:`ProtocolFilter`) is
    not the NLP's but its verification's: whether ``optimum_from_start``
    raises the hop bound until the paper's 50-cycle filter passes as well
    (``"refine"``, the default: the answer compares with the paper's
    filtered grid search) or reports that filter's verdict beside the
    optimum at ``min_hop_height`` (``"report"``: every optimum is the NLP's
    at the same constraints, as the co-design's are).

    Two nodes per segment by default: TCOT_min agrees with four nodes to
    about 1e-8 at 100 kg at less cost, and the consistency checks of the
    optimum's orbit run on a fine grid anyway.
    """

    min_hop_height: float = 0.002
    min_speed: float = 1e-6
    max_spectral_radius: float | None = None
    free: tuple[str, ...] | None = None
    bounds: tuple[tuple[str, float, float], ...] = ()
    frequency_half_width: float = 1.0
    nodes_per_segment: int = 2
    rtol: float = 1e-10
    atol: float = 1e-10
    tolerance: float = 1e-8
    constraint_tolerance: float = 1e-9
    acceptable_tolerance: float = 1e-6
    max_iterations: int = 300
    hessian: str = Hessian.LIMITED_MEMORY.value
    integrator: str = "compiled"
    sensitivities: tuple[str, ...] = ()
    protocol_filter: str = ProtocolFilter.REFINE.value

    def __post_init__(self):
        check_settings(self, OPTION_TABLE)
        if self.hessian == Hessian.EXACT and self.integrator == "compiled":
            raise ValueError('hessian="exact" needs second derivatives of the node flows: use integrator="cvodes"')

    @classmethod
    def from_dict(cls, values: dict) -> MinTcotOptions:
        """The options from their ``dataclasses.asdict`` form (e.g. read back from JSON)."""
        values = {key: value for key, value in values.items() if key in {f.name for f in fields(cls)}}
        if values.get("free") is not None:
            values["free"] = tuple(values["free"])
        values["bounds"] = tuple(tuple(b) for b in values.get("bounds", ()))
        values["sensitivities"] = tuple(values.get("sensitivities", ()))
        return cls(**values)

    def free_parameters(self, model: RobotModel) -> tuple[str, ...]:
        """The optimised actuation parameters (``free``, or all of the torque profile's)."""
        return tuple(self.free or model.actuator.parameters)

    def shooting_options(self, model: RobotModel, extra: tuple[str, ...] = ()) -> ShootingOptions:
        """The orbit solver's settings for this NLP: its nodes and tolerances; sensitivities of the free actuation only.

        (Every orbit the optimiser solves is at fixed values of the other
        parameters, so their sensitivities need not be integrated; the
        ``sensitivities`` parameters and ``extra`` ones, e.g. a co-design's
        shared design, are differentiated too.)
        """
        names = model.parameter_names
        wanted = self.free_parameters(model) + tuple(self.sensitivities) + tuple(extra)
        return ShootingOptions(nodes_per_segment=self.nodes_per_segment, rtol=self.rtol, atol=self.atol,
                               tolerance=self.constraint_tolerance * 1e-1, max_residual=self.constraint_tolerance * 10,
                               integrator=self.integrator,
                               sensitivity_parameters=tuple(sorted({names.index(n) for n in wanted if n in names})))
