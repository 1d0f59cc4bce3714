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

import numpy as np

from ..walkers.gait import FALL_HEIGHT, MAX_KNEE_FLEXION_RAD, fall_indices


def check_fall_limits(fall_height: Any, max_knee_flexion: Any) -> tuple[float, float]:
    """The env's fall thresholds, checked: ``fall_height`` [leg lengths] in (0, 2],
    ``max_knee_flexion`` [rad] in (0, π]."""
    for name, v, hi, unit in (("fall_height", fall_height, 2.0, "leg lengths"),
                              ("max_knee_flexion", max_knee_flexion, math.pi, "rad")):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and 0 < v <= hi):
            raise ValueError(f"{name}={v!r} ({unit}) must be a number in (0, {hi:g}]")
    return float(fall_height), float(max_knee_flexion)


class FallDetector:
    """The env's fall check on absolute positions q [m, rad]."""

    def __init__(self, model, cs, leg_length_m: float, fall_height: float = FALL_HEIGHT,
                 max_knee_flexion: float = MAX_KNEE_FLEXION_RAD):
        fall_height, max_knee_flexion = check_fall_limits(fall_height, max_knee_flexion)
        idx = fall_indices(model, cs)
        self.model = model
        self.hip_node, self.hip_x = idx.hip_node, idx.hip_x
        self.fall_height_m = fall_height * leg_length_m
        self.max_knee_flexion_rad = max_knee_flexion
        self._knees = list(idx.knees.values())
        self._non_foot_y = idx.non_foot_y

    def reason(self, q: np.ndarray) -> str | None:
        """Why the walker at ``q`` has fallen, or None."""
        if q[self.hip_x + 1] < self.fall_height_m:
            return "hip below the fall height"
        y = q[self._non_foot_y]
        if y.min() < 0.0:
            low = np.flatnonzero(y < 0.0)
            return f"node {self.model.nodes[self._non_foot_y[low[0]] // 3]} touched the ground"
        for a, b in self._knees:
            if q[a] - q[b] > self.max_knee_flexion_rad:
                return "knee flexed past the limit"
        return None
