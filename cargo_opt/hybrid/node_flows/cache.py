"""The node flows of a system for one set of integrator settings, built once and kept with the system."""

from __future__ import annotations

from cargo_opt.hybrid import jit as _jit
from cargo_opt.hybrid.node_flows.compiled import CompiledFlows
from cargo_opt.hybrid.node_flows.cvodes import CvodesFlows
from cargo_opt.hybrid.node_flows.protocol import NodeFlows
from cargo_opt.hybrid.node_flows.second_order import SecondOrderFlows
from cargo_opt.hybrid.per_system import PerSystemCache
from cargo_opt.hybrid.system import HybridSystem

#: The node flows' integrators: CVODES, or the compiled DOP853 driver with variational equations.
INTEGRATORS = ("cvodes", "compiled")

_FLOWS = PerSystemCache()


def clear_flow_caches(system: HybridSystem) -> None:
    """Forget the values and Jacobians the node flows of ``system`` keep (see ``NodeFlows.clear``)."""
    for flows in _FLOWS.entries(system):
        flows.clear()


def flows_for(system: HybridSystem, *, integrator: str, rtol: float, atol: float, method: str = "adams",
              max_num_steps: int = 20000, sensitivity_parameters: tuple[int, ...] | None = None) -> NodeFlows:
    """The cached node flows of ``system`` with these integrator settings.

    ``integrator`` is one of :data:`INTEGRATORS`; ``method`` ("adams" or
    "bdf") applies to CVODES, ``sensitivity_parameters`` to the compiled
    flows (see :class:`CompiledFlows`). Cached per system object and dropped
    with it (as ``simulation.simulator_for``). ``integrator="compiled"``
    falls back to CVODES, with one warning, where compilation is off
    (``CARGO_OPT_JIT=0``) or fails.
    """
    compiled = integrator == "compiled"
    key = (integrator, rtol, atol, None if compiled else method, max_num_steps,
           sensitivity_parameters if compiled else None)

    def build() -> NodeFlows:
        if compiled and _jit.enabled():
            try:
                return CompiledFlows(system, rtol, atol, max_num_steps, sensitivity_parameters)
            except Exception as err:  # noqa: BLE001 - any failure falls back to CVODES, as the simulator's
                _jit.fallback(f"compiled node flows of {system.name!r}", "CVODES", err)
        return CvodesFlows(system, rtol, atol, method, max_num_steps)

    return _FLOWS.get(system, key, build)


def second_order_flows_for(system: HybridSystem, *, rtol: float, atol: float,
                           max_num_steps: int = 20000) -> SecondOrderFlows:
    """The cached :class:`SecondOrderFlows` of ``system`` with these tolerances (kept and dropped as ``flows_for``)."""
    return _FLOWS.get(system, ("second order", rtol, atol, max_num_steps),
                      lambda: SecondOrderFlows(system, rtol, atol, max_num_steps))
