"""Walkers stage: passive gait, gait measures, limit cycles and Floquet multipliers, the
fall checks, the angular-momentum budget about a stance foot, and powered periodic gaits."""

from .falls import ENV_FALL_LIMITS, WALK_FALL_LIMITS, FallCheck, FallLimits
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
from .powered import HipProfile, PeriodicGaitProblem, PoweredGait, continue_gaits, load_gait, powered_stride

__all__ = ["ENV_FALL_LIMITS", "FallCheck", "FallLimits", "GaitError", "HipProfile", "LimitCycle",
           "PeriodicGaitProblem", "PoincareMap", "PoweredGait", "WALK_FALL_LIMITS", "angular_momentum",
           "centre_of_mass", "continue_gaits", "find_limit_cycle", "gait_summary", "limit_cycle_summary",
           "load_gait", "powered_stride", "section_state", "walk"]
