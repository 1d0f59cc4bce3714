"""When an episode of ``AmputeeWalk-v0`` ends as a fall.

The env ends an episode (``terminated``) when, at the end of a control step, any of:

- the hip is below ``fall_height`` × leg length (default 0.6);
- a node that is not a foot is below the ground;
- a knee is flexed past ``max_knee_flexion`` [rad] (default 100°);

or the solver failed. The check is the walkers stage's fall function
(:mod:`amputee_gym.walkers.falls`), which ``walk()`` and the gait searches call too,
each with its own named limits.
"""

from __future__ import annotations

import math
from typing import Any


from ..walkers.falls import FALL_HEIGHT, MAX_KNEE_FLEXION_RAD, FallCheck, FallLimits


def check_fall_limits(fall_height: Any, max_knee_flexion: Any) -> tuple[float, float]:
    """The env's fall thresholds, checked: ``fall_height`` [leg lengths] in (0, 2],
    ``max_knee_flexion`` [rad] in (0, π]."""
    for name, v, hi, unit in (("fall_height", fall_height, 2.0, "leg lengths"),
                              ("max_knee_flexion", max_knee_flexion, math.pi, "rad")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and 0 < v <= hi):
            raise ValueError(f"{name}={v!r} ({unit}) must be a number in (0, {hi:g}]")
    return float(fall_height), float(max_knee_flexion)


def env_fall_check(model, cs, fall_height: float = FALL_HEIGHT,
                   max_knee_flexion: float = MAX_KNEE_FLEXION_RAD) -> FallCheck:
    """The env's fall check: the hip below ``fall_height`` leg lengths, a node that is
    not a foot on the ground, a knee flexed past ``max_knee_flexion`` [rad]."""
    fall_height, max_knee_flexion = check_fall_limits(fall_height, max_knee_flexion)
    return FallCheck(model, cs, FallLimits(hip_height_legs=fall_height, max_knee_flexion_rad=max_knee_flexion,
                                           non_foot_node_on_ground=True))
