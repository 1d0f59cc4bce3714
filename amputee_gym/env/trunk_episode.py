"""The trunk walker's episode bookkeeping beside the simulator's state.

:class:`TrunkEpisode` holds what the episode accumulated: the hip's distance, the work
and dissipation, and the foot contacts' gait events, booked once per control step from
the contact forces (:meth:`TrunkEpisode.track_feet`): heel strikes, step times, each
swing's heights above the ground and its mid-swing clearance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..gait_lab.measures import minimum_toe_clearance

if TYPE_CHECKING:
    from .trunk_body import TrunkBody

#: a contact's normal force above which its foot counts as loaded [N]: the gait
#: lab's threshold for heel strike and toe-off with contact forces
LOAD_THRESHOLD_N = 20.0

def mid_swing_clearance_m(heights_m: tuple[float, ...]) -> float:
    """A swing's mid-swing clearance [m] from the foot's heights above the ground, one
    per control step: the gait lab's minimum toe clearance of those samples (the lowest
    height between the swing's first and last height maxima, Winter 1992), or where the
    coarse samples show fewer than two maxima, the lowest height over the middle half
    of the swing; NaN under four samples."""
    n = len(heights_m)
    if n < 4:
        return float("nan")
    h = np.asarray(heights_m, dtype=float)
    mtc = minimum_toe_clearance(np.arange(n, dtype=float), h, -0.5, n - 0.5)
    return mtc if math.isfinite(mtc) else float(h[n // 4:n - n // 4].min())


@dataclass
class TrunkEpisode:
    """The env's bookkeeping of one episode beside the simulator's state: the hip's
    distance [m], the positive work of the muscles, the hydraulic dissipation and the
    muscles' metabolic energy [J],
    the heel strikes per foot and the time of each foot's last one [s], whether each
    foot was loaded at the last control step, the (previous, new) step times [s] of
    each heel strike in the last control step that ended a second measured step, each
    foot's height [m] above the ground at the control steps of its swing so far, and
    the (foot, mid-swing clearance [m]) of each swing that ended in the last control step."""

    distance: float = 0.0
    positive_work: float = 0.0
    hydraulic_work: float = 0.0
    metabolic_energy: float = 0.0
    heel_strikes: int = 0
    t_heel: tuple[float, float] = (0.0, 0.0)
    loaded: tuple[bool, bool] = (True, True)
    stance_x: float = float("nan")
    step_time_pairs: tuple[tuple[float, float], ...] = ()
    swing_heights: tuple[tuple[float, ...], tuple[float, ...]] = ((), ())
    swing_clearances: tuple[tuple[str, float], ...] = ()

    @property
    def energy_spent(self) -> float:
        """Positive muscle work plus hydraulic dissipation [J]."""
        return self.positive_work + self.hydraulic_work

    def track_feet(self, body: "TrunkBody", aux: dict, loads: dict[str, float], t: float) -> list[float]:
        """Book the control step that ended at ``t`` [s] with ``aux`` and each foot's
        load [N]: heel strikes (a foot loaded again, above :data:`LOAD_THRESHOLD_N`),
        the step times they end, each swing's heights and its mid-swing clearance.
        Returns the step lengths [m] of the step's heel strikes."""
        t_heel, loaded, step_lengths, pairs = list(self.t_heel), list(self.loaded), [], []
        swing, clearances = list(self.swing_heights), []
        for k, f in enumerate(body.contacts):
            now = loads[f] > LOAD_THRESHOLD_N
            if not now:
                swing[k] = swing[k] + (-float(aux["raw"][body.penetration[f]].max()),)
            elif not loaded[k]:
                clearances.append((f, mid_swing_clearance_m(swing[k])))
            if now:
                swing[k] = ()
            if now and not loaded[k]:  # a heel strike: the foot loaded again
                # a step is heel strike to the other foot's heel strike; from the third
                # strike on, the step this one ends and the one before are both measured
                before, this = t_heel[1 - k] - t_heel[k], t - t_heel[1 - k]
                if self.heel_strikes >= 2 and before > 0 and this > 0:
                    pairs.append((before, this))
                t_heel[k] = t
                self.heel_strikes += 1
                x_new = float(aux["q"][body.contact_x[body.contacts[f][0]]])
                if math.isfinite(self.stance_x):
                    step_lengths.append(x_new - self.stance_x)
                self.stance_x = x_new
            loaded[k] = now
        self.t_heel, self.loaded, self.step_time_pairs = tuple(t_heel), tuple(loaded), tuple(pairs)
        self.swing_heights, self.swing_clearances = (swing[0], swing[1]), tuple(clearances)
        return step_lengths
