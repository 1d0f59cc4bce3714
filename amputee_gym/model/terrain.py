"""Terrain: the ground's height y(x) as run-time data (physics.md §9.3).

A :class:`Terrain` is a profile of heights on a uniform grid, which the compiled
kernels interpolate with a C¹ cubic (``equations/terrain.c``). It is never compiled
into a model's equations: a new slope, step or rough-ground seed costs no rebuild,
only :meth:`~amputee_gym.solver.simulator.Simulator.set_terrain`.

Contact elements measure their penetration along the terrain's normal, to first
order; a step's riser is a smoothed step of stated width, steep enough that it stops
a toe rather than lifting it. Models on terrain use vertical gravity.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..finite import is_number

#: the most grid points a terrain may have (2 km at 1 cm)
MAX_TERRAIN_POINTS = 200_000


class TerrainError(ValueError):
    """A terrain description is invalid; the message names the field and what would be valid."""


def _finite(name: str, v: float, lo: float = -math.inf, hi: float = math.inf, unit: str = "") -> float:
    if not is_number(v) or not lo <= v <= hi:
        rng = f" in [{lo:g}, {hi:g}]" if (math.isfinite(lo) or math.isfinite(hi)) else ""
        raise TerrainError(f"terrain {name} = {v!r} must be a finite number{rng}{(' ' + unit) if unit else ''}")
    return float(v)


@dataclass(frozen=True)
class Terrain:
    """Heights ``y`` [m] at ``x0 + i·dx`` [m]; level beyond the two ends.

    Build one with :meth:`flat`, :meth:`slope`, :meth:`polyline`, :meth:`step` or
    :meth:`rough`."""

    x0: float
    dx: float
    y: tuple[float, ...]
    #: the heights as an array, for evaluation
    _Y: np.ndarray = field(init=False, repr=False, compare=False, hash=False)

    def __post_init__(self) -> None:
        for name in ("x0", "dx"):
            v = getattr(self, name)
            if isinstance(v, np.floating):
                object.__setattr__(self, name, float(v))
        _finite("x0", self.x0, -1e6, 1e6, "m")
        _finite("dx", self.dx, 1e-4, 10.0, "m")
        y = self.y
        if isinstance(y, (str, bytes)) or not hasattr(y, "__len__"):
            raise TerrainError(f"terrain y = {y!r:.40} must be a sequence of heights [m]")
        if len(y) > MAX_TERRAIN_POINTS:
            raise TerrainError(f"terrain has {len(y)} points; at most {MAX_TERRAIN_POINTS}")
        try:
            heights = tuple(float(v) for v in y)
        except (TypeError, ValueError):
            raise TerrainError("terrain heights must be numbers [m]") from None
        if not all(math.isfinite(v) and abs(v) <= 1e3 for v in heights):
            raise TerrainError("terrain heights must be finite numbers within ±1000 m")
        object.__setattr__(self, "y", heights)
        object.__setattr__(self, "_Y", np.array(heights, dtype=float))

    # ---- constructors ---------------------------------------------------------------------
    @classmethod
    def flat(cls, height_m: float = 0.0) -> "Terrain":
        """Level ground at ``height_m``."""
        return cls(0.0, 1.0, (_finite("height_m", height_m, -1e3, 1e3, "m"),))

    @classmethod
    def _grid(cls, x_start_m: float, x_end_m: float, dx_m: float) -> np.ndarray:
        _finite("x_start_m", x_start_m, -1e6, 1e6, "m")
        _finite("x_end_m", x_end_m, -1e6, 1e6, "m")
        _finite("dx_m", dx_m, 1e-4, 10.0, "m")
        if not x_end_m > x_start_m:
            raise TerrainError(f"terrain x_end_m = {x_end_m} must exceed x_start_m = {x_start_m}")
        n = int(math.floor((x_end_m - x_start_m) / dx_m + 1e-9)) + 1
        if n > MAX_TERRAIN_POINTS:
            raise TerrainError(f"terrain of {n} points ({x_start_m}..{x_end_m} m at {dx_m} m); at most "
                               f"{MAX_TERRAIN_POINTS}: use a coarser dx_m or a shorter walkway")
        return x_start_m + dx_m * np.arange(max(n, 2))

    @classmethod
    def slope(cls, angle_rad: float, x_start_m: float = -2.0, x_end_m: float = 50.0,
              dx_m: float = 0.05, flat_until_m: float | None = None) -> "Terrain":
        """A plane rising at ``angle_rad`` (downhill for negative angles) through (0, 0), or,
        with ``flat_until_m``, level at 0 up to that x [m] and rising from there."""
        a = _finite("angle_rad", angle_rad, -1.0, 1.0, "rad")
        x = cls._grid(x_start_m, x_end_m, dx_m)
        if flat_until_m is None:
            y = math.tan(a) * x
        else:
            x0 = _finite("flat_until_m", flat_until_m, -1e6, 1e6, "m")
            y = math.tan(a) * np.maximum(x - x0, 0.0)
        return cls(float(x[0]), float(dx_m), tuple(y.tolist()))

    @classmethod
    def polyline(cls, points: list[tuple[float, float]], smoothing_m: float = 0.01, dx_m: float = 0.0025) -> "Terrain":
        """Straight pieces through ``points`` [(x, y) in m, x increasing], each corner
        rounded over ``smoothing_m`` [m] (a moving average of that width)."""
        if not isinstance(points, (list, tuple)) or len(points) < 2:
            raise TerrainError("terrain polyline needs a list of at least two (x, y) points [m]")
        try:
            xs = [_finite(f"points[{i}].x", float(p[0]), -1e6, 1e6, "m") for i, p in enumerate(points)]
            ys = [_finite(f"points[{i}].y", float(p[1]), -1e3, 1e3, "m") for i, p in enumerate(points)]
        except (TypeError, IndexError, KeyError, ValueError) as exc:
            if isinstance(exc, TerrainError):
                raise
            raise TerrainError("terrain polyline points must be (x, y) pairs of numbers [m]") from None
        if any(b <= a for a, b in zip(xs, xs[1:])):
            raise TerrainError("terrain polyline x values must increase strictly")
        w = _finite("smoothing_m", smoothing_m, 0.0, 1.0, "m")
        x = cls._grid(xs[0], xs[-1], dx_m)
        y = np.interp(x, xs, ys)
        k = int(round(w / dx_m))
        if k >= 1:
            from scipy.signal import fftconvolve  # scipy.signal takes a second to import: only where needed

            pad = np.concatenate([np.full(k, y[0]), y, np.full(k, y[-1])])
            kernel = np.ones(2 * k + 1) / (2 * k + 1)
            y = fftconvolve(pad, kernel, mode="valid")
        return cls(float(x[0]), float(dx_m), tuple(y.tolist()))

    @classmethod
    def step(cls, x_m: float, height_m: float, width_m: float = 0.01, x_start_m: float = -2.0,
             x_end_m: float = 20.0) -> "Terrain":
        """Level ground at 0 up to ``x_m``, then at ``height_m`` (negative: a step down),
        the riser smoothed over ``width_m`` [m]."""
        x = _finite("x_m", x_m, -1e6, 1e6, "m")
        hgt = _finite("height_m", height_m, -1.0, 1.0, "m")
        w = _finite("width_m", width_m, 1e-3, 1.0, "m")
        if not (x_start_m < x - w / 2 and x + w / 2 < x_end_m):
            raise TerrainError(f"terrain step at x_m = {x} m (width {w} m) must lie inside x_start_m = {x_start_m} m "
                               f"and x_end_m = {x_end_m} m")
        return cls.polyline([(x_start_m, 0.0), (x - w / 2, 0.0), (x + w / 2, hgt), (x_end_m, hgt)],
                            smoothing_m=w / 4, dx_m=min(w / 8, 0.01))

    @classmethod
    def rough(cls, rms_m: float, correlation_m: float, seed: int, x_start_m: float = -2.0, x_end_m: float = 50.0,
              dx_m: float = 0.01, flat_until_m: float = 1.0) -> "Terrain":
        """Rough ground: a stationary Gaussian profile with RMS height ``rms_m`` [m] and
        Gaussian autocorrelation of length ``correlation_m`` [m] (white noise filtered by
        a Gaussian kernel), drawn from ``seed``; level at 0 before ``flat_until_m`` [m],
        blended in over one correlation length."""
        r = _finite("rms_m", rms_m, 0.0, 0.5, "m")
        lc = _finite("correlation_m", correlation_m, 1e-3, 10.0, "m")
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise TerrainError(f"terrain seed = {seed!r} must be a non-negative integer")
        x = cls._grid(x_start_m, x_end_m, dx_m)
        rng = np.random.default_rng(int(seed))
        # a Gaussian kernel exp(−2 s²/lc²) turns white noise into a profile whose
        # autocorrelation is exp(−s²/lc²)
        from scipy.signal import fftconvolve

        half = int(math.ceil(3 * lc / dx_m))
        s = dx_m * np.arange(-half, half + 1)
        kernel = np.exp(-2 * s ** 2 / lc ** 2)
        noise = rng.standard_normal(len(x) + 2 * half)
        y = fftconvolve(noise, kernel, mode="valid")
        y *= r / max(float(np.std(y)), 1e-300)
        blend = np.clip((x - flat_until_m) / lc, 0.0, 1.0)
        return cls(float(x[0]), float(dx_m), tuple((y * blend).tolist()))

    # ---- evaluation -----------------------------------------------------------------------
    def buffer(self) -> np.ndarray:
        """The kernels' form: [n, x0, dx, y_0 … y_(n-1)]."""
        return np.array([float(len(self.y)), self.x0, self.dx, *self.y], dtype=float)

    def height(self, x_m: np.ndarray | float) -> np.ndarray:
        """y(x) [m], with the kernels' interpolation (for drawing and observations)."""
        return self._eval(np.asarray(x_m, dtype=float))[0]

    def slope_at(self, x_m: np.ndarray | float) -> np.ndarray:
        """dy/dx at x, with the kernels' interpolation."""
        return self._eval(np.asarray(x_m, dtype=float))[1]

    def _eval(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = len(self.y)
        if n < 2:  # level ground
            return np.full_like(x, self.y[0] if n else 0.0), np.zeros_like(x)
        Y = self._Y
        u = (x - self.x0) / self.dx
        i = np.clip(np.floor(u).astype(int), 0, n - 2)
        s = np.clip(u - i, 0.0, 1.0)
        y0, y1 = Y[i], Y[i + 1]
        m0 = np.where(i > 0, 0.5 * (y1 - Y[np.maximum(i - 1, 0)]), 0.0)
        m1 = np.where(i + 2 < n, 0.5 * (Y[np.minimum(i + 2, n - 1)] - y0), 0.0)
        s2, s3 = s * s, s * s * s
        y = (2 * s3 - 3 * s2 + 1) * y0 + (s3 - 2 * s2 + s) * m0 + (-2 * s3 + 3 * s2) * y1 + (s3 - s2) * m1
        dy = ((6 * s2 - 6 * s) * y0 + (3 * s2 - 4 * s + 1) * m0 + (-6 * s2 + 6 * s) * y1 + (3 * s2 - 2 * s) * m1) / self.dx
        outside = (u <= 0) | (u >= n - 1)
        y = np.where(u <= 0, Y[0], np.where(u >= n - 1, Y[-1], y))
        return y, np.where(outside, 0.0, dy)


__all__ = ["Terrain", "TerrainError", "MAX_TERRAIN_POINTS"]
