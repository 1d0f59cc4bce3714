"""When a walker has fallen: named thresholds, and one checker compiled for a model.

A fall is judged from the absolute positions q (x, y, θ per node, as
``cs.positions`` gives them). Heights are in leg lengths (the model's
``walker.leg_length_m``), so one set of limits serves every walker. The measures:

- the hip node's height (``walker.hip_node``);
- the highest node's height (a walker whose every node is low has fallen, whatever
  its hip does);
- a node that is not a foot below the ground (y < 0);
- each knee's flexion, the thigh's angle minus the shank's [rad], for the legs with a
  knee (a second segment with an axis).

Each caller keeps its own limits: :func:`~.gait.walk` the highest node at half a leg
length (:data:`WALK_FALL_LIMITS`); the env and the powered-gait search the hip at
0.6 leg lengths, no node but a foot on the ground, and the knees flexed at most 100°
(:data:`ENV_FALL_LIMITS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..finite import is_number
from ..model.model import Model, ModelError

#: the most knee flexion [rad] before the env counts a fall
MAX_KNEE_FLEXION_RAD = math.radians(100.0)
#: the least hip height [leg lengths] before the env counts a fall
FALL_HEIGHT = 0.6
#: the least height of the highest node [leg lengths] before walk() counts a fall
WALK_FALL_HEIGHT = 0.5

#: the reasons :meth:`FallCheck.reason` gives, one per measure
HIP_REASON = "hip below the fall height"
KNEE_REASON = "knee flexed past the limit"


def _number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


@dataclass(frozen=True)
class FallLimits:
    """The thresholds of a fall; None (or False) leaves a measure unchecked.

    ``hip_height_legs``: the least hip height [leg lengths]; ``highest_node_height_legs``:
    the least height of the highest node [leg lengths]; ``max_knee_flexion_rad``: the
    most flexion of any knee [rad]; ``non_foot_node_on_ground``: whether a node that is
    not a foot below the ground is a fall."""

    hip_height_legs: float | None = None
    highest_node_height_legs: float | None = None
    max_knee_flexion_rad: float | None = None
    non_foot_node_on_ground: bool = False

    def __post_init__(self) -> None:
        for key in ("hip_height_legs", "highest_node_height_legs"):
            v = getattr(self, key)
            if v is not None and not (is_number(v) and v >= 0):
                raise ValueError(f"FallLimits.{key} = {v!r} must be a finite number >= 0 (leg lengths), or None")
        k = self.max_knee_flexion_rad
        if k is not None and not (_number(k) and k > 0):
            raise ValueError(f"FallLimits.max_knee_flexion_rad = {k!r} must be a number > 0 (rad), or None")
        if not isinstance(self.non_foot_node_on_ground, bool):
            raise ValueError(f"FallLimits.non_foot_node_on_ground = {self.non_foot_node_on_ground!r} must be a bool")


#: the env's limits, which the powered-gait search holds its gaits to as well
ENV_FALL_LIMITS = FallLimits(hip_height_legs=FALL_HEIGHT, max_knee_flexion_rad=MAX_KNEE_FLEXION_RAD,
                             non_foot_node_on_ground=True)
#: walk()'s limit: the highest node at half a leg length
WALK_FALL_LIMITS = FallLimits(highest_node_height_legs=WALK_FALL_HEIGHT)


@dataclass
class FallIndices:
    """Where the fall measures sit in the absolute positions q: per leg with a knee
    (keyed by its foot's name), the thigh's and shank's angle indices; the y indices of
    the nodes that are not feet, and those nodes' names; the y indices of all nodes;
    the hip node and its x and y indices."""

    knees: dict[str, tuple[int, int]]
    non_foot_y: np.ndarray
    non_foot_nodes: tuple[str, ...]
    node_y: np.ndarray
    hip_node: str
    hip_x: int
    hip_y: int


def fall_indices(model: Model, cs) -> FallIndices:
    """The :class:`FallIndices` of ``model`` (a walker) compiled as ``cs``."""
    w = model.walker
    if w is None:
        raise ModelError(f"{model.source}: model {model.name!r} has no walker: section; a fall check needs its "
                         "legs, hip node and leg length")
    knees = {}
    for leg in w.legs:
        if leg.shank is not None:
            knees[leg.foot] = (cs.index(model.element(leg.thigh).nodes[1], "theta"),
                               cs.index(model.element(leg.shank).nodes[1], "theta"))
    feet = {f.node for f in model.feet}
    non_foot = tuple(n for n in model.nodes if n not in feet)
    return FallIndices(
        knees=knees, non_foot_y=np.array([cs.index(n, "y") for n in non_foot], dtype=int), non_foot_nodes=non_foot,
        node_y=np.array([cs.index(n, "y") for n in model.nodes], dtype=int), hip_node=w.hip_node,
        hip_x=cs.index(w.hip_node, "x"), hip_y=cs.index(w.hip_node, "y"))


def _in_legs(x: float) -> str:
    return "half a leg length" if x == 0.5 else f"{x:g} leg lengths"


class FallCheck:
    """``limits`` compiled for ``model`` (a walker) as ``cs``: :meth:`reason` says
    whether, and why, a configuration q is a fall.

    The heights in metres: ``hip_min_m``, ``highest_min_m`` (None where unchecked)."""

    def __init__(self, model: Model, cs, limits: FallLimits):
        self.limits = limits
        self.indices = ix = fall_indices(model, cs)
        L = model.walker.leg_length_m
        self.hip_min_m = None if limits.hip_height_legs is None else limits.hip_height_legs * L
        self.highest_min_m = None if limits.highest_node_height_legs is None else \
            limits.highest_node_height_legs * L
        self.max_knee_flexion_rad = limits.max_knee_flexion_rad
        self._hip_y = ix.hip_y
        self._node_y = ix.node_y
        self._ground = ix.non_foot_y if limits.non_foot_node_on_ground and ix.non_foot_y.size else None
        self._knees = list(ix.knees.values()) if limits.max_knee_flexion_rad is not None else []
        self._highest_reason = None if limits.highest_node_height_legs is None else \
            f"fell: the walker's highest point dropped below {_in_legs(limits.highest_node_height_legs)}"

    def reason(self, q: np.ndarray) -> str | None:
        """Why ``q`` (absolute positions) is a fall, or None. Checked in this order: the
        hip, the highest node, a non-foot node on the ground, the knees."""
        if self.hip_min_m is not None and q[self._hip_y] < self.hip_min_m:
            return HIP_REASON
        if self.highest_min_m is not None and float(q[self._node_y].max()) < self.highest_min_m:
            return self._highest_reason
        if self._ground is not None:
            y = q[self._ground]
            if y.min() < 0.0:
                low = np.flatnonzero(y < 0.0)
                return f"node {self.indices.non_foot_nodes[low[0]]} touched the ground"
        for a, b in self._knees:
            if q[a] - q[b] > self.max_knee_flexion_rad:
                return KNEE_REASON
        return None
