"""Walkers stage: passive gait, gait measures, limit cycles and Floquet multipliers, the
angular-momentum budget about a stance foot, and powered periodic gaits."""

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

__all__ = ["GaitError", "HipProfile", "LimitCycle", "PeriodicGaitProblem", "PoincareMap", "PoweredGait",
           "angular_momentum", "centre_of_mass", "continue_gaits", "find_limit_cycle", "gait_summary",
           "limit_cycle_summary", "load_gait", "powered_stride", "section_state", "walk"]
