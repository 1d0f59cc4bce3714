"""The gait lab: the clinical measures of a gait and its gait-cycle picture.

:mod:`.measures` computes them from per-leg event streams and per-step samples, for
any walker; :mod:`.walker` reads those from a simulator; :mod:`.cycle` normalises
signals over the gait cycle; :mod:`.normative` holds the able-bodied bands;
:mod:`.plots` draws the picture. ``docs/gait_measures.md`` defines every measure.
"""

from .measures import (
    MIN_STANCE_S,
    MIN_SWING_S,
    TOE_OFF_FORCE_N,
    Energetics,
    GaitSamples,
    LegEvents,
    LegSamples,
    contact_from_force,
    short_touches,
    gait_report,
    symmetry_index,
)
from .walker import WalkerGaitTracker, walker_sides

__all__ = ["MIN_STANCE_S", "MIN_SWING_S", "TOE_OFF_FORCE_N", "Energetics", "GaitSamples", "LegEvents", "LegSamples", "WalkerGaitTracker",
           "contact_from_force", "short_touches", "gait_report", "symmetry_index", "walker_sides"]
