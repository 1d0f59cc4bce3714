"""Solver stage: HHT-alpha with Newton-Raphson, unilateral constraints, foot contact."""

from .hht import Settings, SingularSystemError, SolverError, StepStats, hht_step
from .simulator import Event, Simulator
from .start import CorrectorError, consistent_accelerations, plastic_impact
from .state import EnergyLedger, State

__all__ = ["Settings", "SingularSystemError",
           "SolverError", "StepStats", "hht_step", "Event", "Simulator", "CorrectorError",
           "consistent_accelerations", "plastic_impact", "EnergyLedger", "State"]
