"""Node flows: each mode's flow map over one node interval of a shooting problem, with its derivatives.

One protocol, :class:`NodeFlows`, two implementations:
:class:`CompiledFlows` (default; the compiled DOP853 driver integrating the
variational equations, exact Jacobians across integrand jumps) and
:class:`CvodesFlows` (CVODES with CasADi's forward sensitivities; the
fallback without a compiler). :func:`flows_for` returns the cached flows of a
system for one set of integrator settings.
"""

from cargo_opt.hybrid.node_flows.cache import INTEGRATORS, clear_flow_caches, flows_for
from cargo_opt.hybrid.node_flows.compiled import CompiledFlows
from cargo_opt.hybrid.node_flows.cvodes import CvodesFlows
from cargo_opt.hybrid.node_flows.protocol import NodeFlows

__all__ = ["INTEGRATORS", "CompiledFlows", "CvodesFlows", "NodeFlows", "clear_flow_caches", "flows_for"]
