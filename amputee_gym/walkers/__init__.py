"""Walkers stage: passive gait, gait measures, limit cycles and Floquet multipliers, and
the angular-momentum budget about a stance foot."""

from .gait import (
    GaitError,
    LimitCycle,
    PoincareMap,
    find_limit_cycle,
    gait_summary,
    limit_cycle_summary,
    section_state,
    walk,
)
from .momentum import angular_momentum, centre_of_mass

__all__ = ["GaitError", "LimitCycle", "PoincareMap", "angular_momentum", "centre_of_mass", "find_limit_cycle",
           "gait_summary", "limit_cycle_summary", "section_state", "walk"]
