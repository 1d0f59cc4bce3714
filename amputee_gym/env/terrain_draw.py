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
"""

from __future__ import annotations

import math
import reprlib
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.terrain import Terrain
from ..finite import is_number
from .ranges import as_range

#: kind -> {field: (low bound, high bound, unit)}
TERRAIN_KINDS: dict[str, dict[str, tuple[float, float, str]]] = {
    "flat": {},
    "slope": {"angle_deg": (-15.0, 15.0, "deg")},
    "slopes": {"angle_deg": (-15.0, 15.0, "deg"), "segment_m": (0.5, 50.0, "m")},
    "rough": {"rms_m": (0.0, 0.1, "m"), "correlation_m": (0.01, 5.0, "m")},
    "step_down": {"depth_m": (0.0, 0.3, "m"), "x_m": (0.5, 100.0, "m")},
}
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
        allowed = {**TERRAIN_KINDS[kind], **COMMON_FIELDS}
        unknown = sorted(str(k) for k in spec if k != "kind" and k not in allowed)
        missing = [k for k in TERRAIN_KINDS[kind] if k not in spec]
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
        return cls(kind, fields)

    @property
    def fixed(self) -> bool:
        """Whether every episode gets the same terrain (no range, no random profile)."""
        return self.kind not in ("rough", "slopes") and all(lo == hi for lo, hi in self.fields.values())

    def _value(self, k: str, rng: np.random.Generator) -> float:
        lo, hi = self.fields[k]
        return lo if lo == hi else float(rng.uniform(lo, hi))

    def draw(self, rng: np.random.Generator) -> Terrain:
        """One episode's terrain (its draws from ``rng``, in the fields' order)."""
        x0, length = self._value("flat_until_m", rng), self._value("length_m", rng)
        if self.kind == "flat":
            return Terrain.flat()
        if self.kind == "slope":
            return Terrain.slope(math.radians(self._value("angle_deg", rng)), x_start_m=-2.0, x_end_m=length,
                                 flat_until_m=x0)
        if self.kind == "slopes":
            pts = [(-2.0, 0.0), (x0, 0.0)]
            x, y = x0, 0.0
            while x < length:
                seg = self._value("segment_m", rng)
                a = math.radians(self._value("angle_deg", rng))
                seg = min(seg, length - x)
                x, y = x + seg, y + math.tan(a) * seg
                pts.append((x, y))
            if pts[-1][0] - pts[-2][0] < 1e-6:
                pts.pop()
            return Terrain.polyline(pts, smoothing_m=0.1, dx_m=0.01)
        if self.kind == "rough":
            return Terrain.rough(self._value("rms_m", rng), self._value("correlation_m", rng),
                                 seed=int(rng.integers(2 ** 31)), x_end_m=length, flat_until_m=x0)
        depth, at = self._value("depth_m", rng), self._value("x_m", rng)
        return Terrain.step(at, -depth, width_m=0.01, x_end_m=max(length, at + 1.0))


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
