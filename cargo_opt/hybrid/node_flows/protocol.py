"""What a node flow is: the flow map of each mode over one node interval, as CasADi Functions."""

from __future__ import annotations

from typing import Protocol

import casadi as ca


class NodeFlows(Protocol):
    """The node-interval flows of one system's modes (both implementations: CVODES, compiled).

    A node interval starts at τ [s] and lasts h [s]; its Functions take the
    start state x0 and p_aug = (p, τ, h), so that τ and h are plain inputs
    (event times and durations are unknowns of the shooting problem).
    """

    def step(self, mode: str) -> ca.Function:
        """(x0, p_aug) → (xf, qf): the state after the interval and the system's quadratures over it."""

    def sampler(self, mode: str, n: int = 1) -> ca.Function:
        """(x0, p) → xf: the states (nx × n) at τ + h·k/n, k = 1 … n (p: the augmented parameters)."""

    def transition_matrix(self, mode: str) -> ca.Function:
        """(x0, p_aug) → (xf, stm): the end state and its Jacobian ∂xf/∂x0."""

    def clear(self) -> None:
        """Forget any values and Jacobians kept from earlier evaluations."""
