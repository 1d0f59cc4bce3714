"""The one check of a number a user gives (a model file, an env argument, a config): a
finite int or float, numpy's included, and not a bool."""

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
