"""The check shared by the env's drawn settings (terrain, randomisation): a number or a
(low, high) pair read as a range."""

from __future__ import annotations

from typing import Any

from ..finite import is_number


def as_range(v: Any) -> tuple[float, float] | None:
    """``v`` as (low, high): a number x is (x, x), a pair of finite numbers with low <=
    high is itself; None for anything else."""
    if is_number(v):
        return float(v), float(v)
    if isinstance(v, (tuple, list)) and len(v) == 2 and all(is_number(x) for x in v) and v[0] <= v[1]:
        return float(v[0]), float(v[1])
    return None
