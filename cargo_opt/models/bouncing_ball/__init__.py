"""Reference hybrid system with closed-form answers: a ball on a vibrating table."""

from cargo_opt.models.bouncing_ball.model import (
    bouncing_ball,
    impact_times,
    period_one_orbits,
)

__all__ = ["bouncing_ball", "impact_times", "period_one_orbits"]
