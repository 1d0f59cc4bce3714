"""Terrain drawn per episode: a mapping that names a kind of ground and its ranges,
from which the trunk env draws a new :class:`~amputee_gym.model.terrain.Terrain` at
every reset (``AmputeeWalkTrunkEnv(terrain={...})``, and the battery's conditions).

Each walkway is level at 0 up to ``flat_until_m`` [m] (at least 0.3 m: the walker
starts standing there) and runs ``length_m`` [m] (default 40). A number is fixed; a
(low, high) pair is drawn uniformly per episode.

| kind | fields | the ground |
|---|---|---|
| ``flat`` | | level |
| ``slope`` | ``angle_deg`` | one grade from ``flat_until_m`` on (+ uphill) |
| ``slopes`` | ``angle_deg``, ``segment_m`` | a grade drawn for each segment of drawn length: slopes that change along the walkway, corners rounded over 0.1 m |
| ``rough`` | ``rms_m``, ``correlation_m`` | a Gaussian rough profile (``Terrain.rough``), a new seed per episode |
| ``step_down`` | ``depth_m``, ``x_m`` | one step down of ``depth_m`` [m] at ``x_m`` [m], the riser 1 cm wide |
| ``mix`` | ``of``, ``weights`` | one of the mappings in ``of`` (each of a kind above), drawn per episode with the probabilities ``weights`` (default equal; numbers >= 0, not all 0, normalised) |

Steps up are not offered: the walker's observations carry no view of the ground ahead,
and a blind walker with 1–2 cm of toe clearance trips on a riser.

The kinds are a registry (:data:`TERRAIN_KINDS`): a new kind is one function that makes
a :class:`~amputee_gym.model.terrain.Terrain` from its drawn fields and one
:func:`register_terrain_kind` call (``docs/extending.md``).
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..model.terrain import Terrain
from ..finite import is_number
from .ranges import as_range

#: a kind's maker: (its fields' drawn values by name, the generator, the level start
#: [m], the walkway's length [m]) -> the episode's Terrain
TerrainMaker = Callable[[Callable[[str], float], np.random.Generator, float, float], Terrain]


@dataclass(frozen=True)
class TerrainKind:
    """A kind of ground: its fields, {field: (low bound, high bound, unit)}, its maker,
    and whether it draws a new profile every episode even when its fields are fixed."""

    fields: dict[str, tuple[float, float, str]]
    make: TerrainMaker
    random: bool = False


#: kind name -> :class:`TerrainKind`
TERRAIN_KINDS: dict[str, TerrainKind] = {}


def register_terrain_kind(name: str, fields: dict[str, tuple[float, float, str]], make: TerrainMaker,
                          random: bool = False) -> None:
    """Enter a kind of ground under ``name``; a name taken, or ``mix``, is refused."""
    if not (isinstance(name, str) and name.isidentifier()) or name == "mix" or name in TERRAIN_KINDS:
        raise ValueError(f"register_terrain_kind({name!r}): give a new kind name (taken: "
                         f"{sorted([*TERRAIN_KINDS, 'mix'])})")
    for k, bounds in fields.items():
        if k in COMMON_FIELDS or not (isinstance(bounds, tuple) and len(bounds) == 3 and bounds[0] <= bounds[1]):
            raise ValueError(f"register_terrain_kind({name!r}): field {k!r} needs (low bound, high bound, unit), "
                             f"and must not be one of the common fields {list(COMMON_FIELDS)}")
    TERRAIN_KINDS[name] = TerrainKind(dict(fields), make, bool(random))


def unregister_terrain_kind(name: str) -> None:
    """Remove the kind ``name`` from the registry."""
    TERRAIN_KINDS.pop(name)


#: fields every kind takes: the level start [m] and the walkway's length [m]
COMMON_FIELDS: dict[str, tuple[float, float, str]] = {"flat_until_m": (0.3, 50.0, "m"), "length_m": (2.0, 500.0, "m")}
DEFAULTS = {"flat_until_m": 0.5, "length_m": 40.0}
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 80


@dataclass(frozen=True)
class TerrainDraw:
    """A validated terrain mapping; :meth:`draw` one episode's terrain."""

    kind: str
    fields: dict[str, tuple[float, float]]  # field -> (low, high); equal for a fixed value

    @classmethod
    def build(cls, spec: Any) -> "TerrainDraw | TerrainMix":
        where = f"terrain={_REPR.repr(spec)}"
        kind = spec.get("kind") if isinstance(spec, dict) else None
        if isinstance(kind, str) and kind == "mix":
            return TerrainMix.build(spec)
        if not (isinstance(kind, str) and kind in TERRAIN_KINDS):
            raise ValueError(f"{where} must be a Terrain, None (level ground) or a mapping with 'kind' one of "
                             f"{list(TERRAIN_KINDS) + ['mix']}")
        kind = spec["kind"]
        allowed = {**TERRAIN_KINDS[kind].fields, **COMMON_FIELDS}
        unknown = sorted(str(k) for k in spec if k != "kind" and k not in allowed)
        missing = [k for k in TERRAIN_KINDS[kind].fields if k not in spec]
        if unknown or missing:
            raise ValueError(f"{where}: kind {kind!r} takes {list(allowed)}; unknown {unknown}, missing {missing}")
        fields = {}
        for k, (lo_ok, hi_ok, unit) in allowed.items():
            v = as_range(spec.get(k, DEFAULTS.get(k)))
            if v is None or not lo_ok <= v[0] <= v[1] <= hi_ok:
                raise ValueError(f"{where}: {k} must be a number or a (low, high) range within "
                                 f"[{lo_ok:g}, {hi_ok:g}] {unit}")
            fields[k] = v
        if kind == "step_down" and fields["x_m"][0] < fields["flat_until_m"][1] + 0.1:
            raise ValueError(f"{where}: x_m must start at least 0.1 m past flat_until_m (the level start)")
        if fields["flat_until_m"][1] + 1.0 > fields["length_m"][0]:
            raise ValueError(f"{where}: length_m must exceed flat_until_m by at least 1 m")
        try:  # the largest walkway the ranges allow, built once: a reset must not be what finds it too large
            TERRAIN_KINDS[kind].make(lambda k: fields[k][1], np.random.default_rng(0), fields["flat_until_m"][0],
                                     fields["length_m"][1])
        except ValueError as e:
            raise ValueError(f"{where}: at the largest of its ranges the walkway cannot be built ({e})") from None
        return cls(kind, fields)

    @property
    def fixed(self) -> bool:
        """Whether every episode gets the same terrain (no range, no random profile)."""
        return not TERRAIN_KINDS[self.kind].random and all(lo == hi for lo, hi in self.fields.values())

    def _value(self, k: str, rng: np.random.Generator) -> float:
        lo, hi = self.fields[k]
        return lo if lo == hi else float(rng.uniform(lo, hi))

    def draw(self, rng: np.random.Generator) -> Terrain:
        """One episode's terrain (its draws from ``rng``: the level start, the length,
        then the kind's own in the order its maker asks for them)."""
        x0, length = self._value("flat_until_m", rng), self._value("length_m", rng)
        return TERRAIN_KINDS[self.kind].make(lambda k: self._value(k, rng), rng, x0, length)


def _flat(value, rng, x0: float, length: float) -> Terrain:
    return Terrain.flat()


def _slope(value, rng, x0: float, length: float) -> Terrain:
    return Terrain.slope(math.radians(value("angle_deg")), x_start_m=-2.0, x_end_m=length, flat_until_m=x0)


def _slopes(value, rng, x0: float, length: float) -> Terrain:
    pts = [(-2.0, 0.0), (x0, 0.0)]
    x, y = x0, 0.0
    while x < length:
        seg = value("segment_m")
        a = math.radians(value("angle_deg"))
        seg = min(seg, length - x)
        x, y = x + seg, y + math.tan(a) * seg
        pts.append((x, y))
    if pts[-1][0] - pts[-2][0] < 1e-6:
        pts.pop()
    return Terrain.polyline(pts, smoothing_m=0.1, dx_m=0.01)


def _rough(value, rng, x0: float, length: float) -> Terrain:
    return Terrain.rough(value("rms_m"), value("correlation_m"), seed=int(rng.integers(2 ** 31)), x_end_m=length,
                         flat_until_m=x0)


def _step_down(value, rng, x0: float, length: float) -> Terrain:
    depth, at = value("depth_m"), value("x_m")
    return Terrain.step(at, -depth, width_m=0.01, x_end_m=max(length, at + 1.0))


register_terrain_kind("flat", {}, _flat)
register_terrain_kind("slope", {"angle_deg": (-15.0, 15.0, "deg")}, _slope)
register_terrain_kind("slopes", {"angle_deg": (-15.0, 15.0, "deg"), "segment_m": (0.5, 50.0, "m")}, _slopes,
                      random=True)
register_terrain_kind("rough", {"rms_m": (0.0, 0.1, "m"), "correlation_m": (0.01, 5.0, "m")}, _rough, random=True)
register_terrain_kind("step_down", {"depth_m": (0.0, 0.3, "m"), "x_m": (0.5, 100.0, "m")}, _step_down)


@dataclass(frozen=True)
class TerrainMix:
    """A validated ``{"kind": "mix", "of": [mapping, ...], "weights": [w, ...]}``:
    :meth:`draw` picks one of its terrain draws per episode, then draws that."""

    parts: tuple[TerrainDraw, ...]
    probabilities: tuple[float, ...]

    @classmethod
    def build(cls, spec: dict) -> "TerrainMix":
        where = f"terrain={_REPR.repr(spec)}"
        unknown = sorted(str(k) for k in spec if k not in ("kind", "of", "weights"))
        if unknown:
            raise ValueError(f"{where}: kind 'mix' takes ['of', 'weights']; unknown {_REPR.repr(unknown)}")
        of = spec.get("of")
        if not (isinstance(of, (list, tuple)) and 1 <= len(of) <= 64):
            raise ValueError(f"{where}: 'of' must be a list of 1 to 64 terrain mappings")
        parts = []
        for i, o in enumerate(of):
            if not (isinstance(o, dict) and isinstance(o.get("kind"), str) and o["kind"] in TERRAIN_KINDS):
                raise ValueError(f"terrain 'mix', of[{i}]={_REPR.repr(o)} must be a mapping with 'kind' one of "
                                 f"{list(TERRAIN_KINDS)} (not a Terrain, None or another mix)")
            try:
                parts.append(TerrainDraw.build(o))
            except ValueError as e:
                raise ValueError(f"terrain 'mix', of[{i}]: {e}") from None
        parts = tuple(parts)
        w = spec.get("weights", [1.0] * len(parts))
        if not (isinstance(w, (list, tuple)) and len(w) == len(parts) and all(is_number(x) and x >= 0 for x in w)
                and sum(w) > 0):
            raise ValueError(f"{where}: 'weights' must be {len(parts)} numbers >= 0, one per entry of 'of', "
                             "not all 0")
        top = float(max(w))
        scaled = [float(x) / top for x in w]  # at most 1 each: their sum cannot overflow
        return cls(parts, tuple(x / sum(scaled) for x in scaled))

    @property
    def fixed(self) -> bool:
        """Whether every episode gets the same terrain."""
        live = [p for p, q in zip(self.parts, self.probabilities) if q > 0]
        return len(live) == 1 and live[0].fixed

    def draw(self, rng: np.random.Generator) -> Terrain:
        """One episode's terrain: the part drawn from ``rng``, then that part's draws."""
        k = int(rng.choice(len(self.parts), p=self.probabilities)) if len(self.parts) > 1 else 0
        return self.parts[k].draw(rng)
