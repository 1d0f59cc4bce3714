"""The checks shared by the env's drawn settings (terrain, randomisation): a finite
number, and a number or (low, high) pair read as a range."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


def is_number(v: Any) -> bool:
    """A finite int or float (numpy's included), not a bool; an int too large for a float is not."""
    if not isinstance(v, (int, float, np.integer, np.floating)) or isinstance(v, (bool, np.bool_)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def as_range(v: Any) -> tuple[float, float] | None:
    """``v`` as (low, high): a number x is (x, x), a pair of finite numbers with low <=
    high is itself; None for anything else."""
    if is_number(v):
        return float(v), float(v)
    if isinstance(v, (tuple, list)) and len(v) == 2 and all(is_number(x) for x in v) and v[0] <= v[1]:
        return float(v[0]), float(v[1])
    return None
