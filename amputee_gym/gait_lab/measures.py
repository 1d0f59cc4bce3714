"""The clinical measures of a gait, from per-leg event streams and per-step samples.

Model-independent: the inputs are, per leg, the located heel strikes (time [s] and
where the foot landed along the ground [m]), the toe-offs [s] and the swing-foot
contacts [s] (:class:`LegEvents`); optionally the samples after every solver step
(:class:`GaitSamples`: the foot's height [m], the knee's flexion and the thigh's angle
from the vertical [rad], and, for a walker whose feet have contact forces, the normal
and the fore-aft ground reaction force [N]); and the work of each actuator
(:class:`Energetics`). :func:`gait_report` returns the measures that a clinical gait
lab reports; ``docs/gait_measures.md`` defines each, with its sources.

The legs are named by their side: ``intact`` and ``prosthetic`` for an amputee walker
(its leg labelled ``prosthetic`` is the prosthetic side), else the walker's own leg
labels. Symmetry indices are Robinson's SI = (I − P) / (½ (I + P)) × 100 [%] on
magnitudes, I the first side (intact) and P the second (prosthetic).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: the normal force [N] below which a foot with contact forces is off the ground
TOE_OFF_FORCE_N = 20.0
#: a foot with contact forces that carries TOE_OFF_FORCE_N for less than this [s] touched
#: the ground in swing (a stumble), not a stance: the reflex gaits' scuffs last 20-80 ms, their
#: shortest stance 0.57 s (docs/results.md §19)
MIN_STANCE_S = 0.1
#: a foot with contact forces off the ground for less than this [s] bounced within its stance,
#: and did not swing: the reflex gaits' bounces last about 20 ms, their shortest swing 0.25 s
MIN_SWING_S = 0.1


@dataclass
class LegEvents:
    """One leg's located events: heel strikes as (t [s], x [m] where the foot landed,
    along the ground), toe-offs [s] and swing-foot contacts (stumbles) [s]."""

    heel_strikes: list[tuple[float, float]] = field(default_factory=list)
    toe_offs: list[float] = field(default_factory=list)
    stumbles: list[float] = field(default_factory=list)


@dataclass
class LegSamples:
    """One leg's values after each solver step: the foot's height above the ground
    [m]; the knee's flexion and the thigh's angle from the vertical (forward +) [rad],
    None for a leg without them; the ground's normal and fore-aft force on the foot
    [N] (fore-aft + forward, − braking), None for feet without contact forces."""

    foot_height_m: np.ndarray
    knee_flexion_rad: np.ndarray | None = None
    thigh_angle_rad: np.ndarray | None = None
    normal_force_N: np.ndarray | None = None
    fore_aft_force_N: np.ndarray | None = None


@dataclass
class GaitSamples:
    """The samples of every leg at the solver steps' end times ``t_s`` [s] (increasing)."""

    t_s: np.ndarray
    legs: dict[str, LegSamples]


@dataclass
class Energetics:
    """The episode's positive work per actuator [J], the hydraulic dissipation [J], the
    walker's mass [kg], gravity [m/s²], the distance walked [m] and, for a walker with
    muscles, their metabolic energy [J] (None without muscles)."""

    positive_work_J: dict[str, float]
    hydraulic_J: float
    mass_kg: float
    gravity_m_s2: float
    distance_m: float
    metabolic_J: float | None = None


#: the share of a stance, from heel strike, in which its loading-response knee flexion
#: peak is looked for (the first half: up to mid-stance)
LOADING_SHARE = 0.5

def symmetry_index(intact: float, prosthetic: float) -> float:
    """SI = (|I| − |P|) / (½ (|I| + |P|)) × 100 [%]; 0 when both are 0, NaN when either is NaN."""
    a, b = abs(intact), abs(prosthetic)
    if not (math.isfinite(a) and math.isfinite(b)):
        return float("nan")
    m = 0.5 * (a + b)
    return 100.0 * (a - b) / m if m > 0 else 0.0


def crossings(t: np.ndarray, f: np.ndarray, level: float) -> tuple[list[float], list[float]]:
    """(upward, downward) times [s] at which the samples ``f`` cross ``level``, by linear
    interpolation between the samples at ``t``: upward where f goes from below level
    to at or above it, downward from at or above to below."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(f, dtype=float) - level
    up, down = [], []
    for i in range(1, len(f)):
        a, b = f[i - 1], f[i]
        if a < 0 <= b or a >= 0 > b:
            tc = t[i - 1] + (t[i] - t[i - 1]) * (0.0 - a) / (b - a) if b != a else t[i]
            (up if b >= 0 else down).append(float(tc))
    return up, down


def contact_from_force(t: np.ndarray, normal_force_N: np.ndarray, threshold_N: float = TOE_OFF_FORCE_N,
                       min_stance_s: float = MIN_STANCE_S,
                       min_swing_s: float = MIN_SWING_S) -> tuple[list[float], list[float]]:
    """(heel strikes, toe-offs) [s] of a foot with contact forces: where its normal force
    rises to ``threshold_N`` and where it falls below it (20 N, :data:`TOE_OFF_FORCE_N`).
    A span above it shorter than ``min_stance_s`` [s] is a swing foot's touch
    (:func:`short_touches`), and left out, unless a stance follows it within ``min_swing_s``
    [s]: then it is that stance's landing (the foot bounced as it struck), and the stance
    begins with it. Two spans less than ``min_swing_s`` apart are one stance (the foot
    bounced within it). 0 for either keeps every span as it is. A stance that ends in a
    short span after a short gap reads that span as a touch (a known limit: the touch of a
    foot dragged after its toe-off and the last unloading of its stance look alike)."""
    strikes, offs, _ = _spans(t, normal_force_N, threshold_N, min_stance_s, min_swing_s)
    return strikes, offs


def short_touches(t: np.ndarray, normal_force_N: np.ndarray, threshold_N: float = TOE_OFF_FORCE_N,
                  min_stance_s: float = MIN_STANCE_S, min_swing_s: float = MIN_SWING_S) -> list[float]:
    """The start times [s] of the spans above ``threshold_N`` [N] that end within
    ``min_stance_s`` [s] and are no stance's landing: the touches :func:`contact_from_force`
    leaves out (``min_swing_s`` as there)."""
    return _spans(t, normal_force_N, threshold_N, min_stance_s, min_swing_s)[2]


def _spans(t, f, threshold_N: float, min_stance_s: float,
           min_swing_s: float) -> tuple[list[float], list[float], list[float]]:
    if not (math.isfinite(threshold_N) and threshold_N > 0):
        raise ValueError(f"threshold_N={threshold_N!r} must be a positive force [N]")
    for name, v in (("min_stance_s", min_stance_s), ("min_swing_s", min_swing_s)):
        if not (math.isfinite(v) and v >= 0):
            raise ValueError(f"{name}={v!r} must be a duration [s] of 0 or more")
    t = np.asarray(t, dtype=float)
    g = np.asarray(f, dtype=float) - threshold_N
    # the spans above the level in sample order (so that crossings at one instant pair
    # right): from an upward crossing, or the samples' start, to the downward one after it,
    # or the samples' end (None)
    spans: list[list[float | None]] = [[None, None]] if len(g) and g[0] >= 0 else []
    for i in range(1, len(g)):
        a, b = g[i - 1], g[i]
        if a < 0 <= b or a >= 0 > b:
            tc = float(t[i - 1] + (t[i] - t[i - 1]) * (0.0 - a) / (b - a)) if b != a else float(t[i])
            if b >= 0:
                spans.append([tc, None])
            else:
                spans[-1][1] = tc
    def is_short(sp):
        return sp[0] is not None and sp[1] is not None and sp[1] - sp[0] < min_stance_s
    # a short touch that the next stance follows within min_swing_s is that stance's landing
    # (the foot bounced as it struck); any other is a swing foot's touch (a stumble)
    kept: list[list[float | None]] = []
    short: list[float] = []
    for sp in reversed(spans):
        if not is_short(sp):
            kept.insert(0, list(sp))
        elif kept and sp[1] is not None and kept[0][0] is not None and kept[0][0] - sp[1] < min_swing_s:
            kept[0][0] = sp[0]
        else:
            short.insert(0, sp[0])
    # two stances less than min_swing_s apart are one (the foot bounced within its stance)
    merged: list[list[float | None]] = []
    for sp in kept:
        if merged and merged[-1][1] is not None and sp[0] is not None and sp[0] - merged[-1][1] < min_swing_s:
            merged[-1][1] = sp[1]
        else:
            merged.append(sp)
    return ([u for u, _ in merged if u is not None], [d for _, d in merged if d is not None], short)


def _vertex(t: np.ndarray, y: np.ndarray, i: int) -> float:
    """The extreme value of the parabola through samples i−1, i, i+1 (the sample itself
    at an end, or where the three are collinear)."""
    if i <= 0 or i >= len(y) - 1:
        return float(y[i])
    t0, t1, t2 = t[i - 1] - t[i], 0.0, t[i + 1] - t[i]
    y0, y1, y2 = y[i - 1], y[i], y[i + 1]
    # y = a τ² + b τ + c through (t0, y0), (0, y1), (t2, y2)
    den = t0 * t2 * (t0 - t2)
    if den == 0:
        return float(y1)
    a = (t2 * (y0 - y1) - t0 * (y2 - y1)) / den
    b = (t0 * t0 * (y2 - y1) - t2 * t2 * (y0 - y1)) / den
    if a == 0:
        return float(y1)
    tau = -b / (2 * a)
    if not t0 <= tau <= t2:  # the discrete extreme's own neighbourhood only
        return float(y1)
    return float(y1 + b * tau + a * tau * tau)


def _window(t: np.ndarray, t0: float, t1: float) -> np.ndarray:
    """Indices of the samples with t0 < t < t1 (open: the events' own instants excluded)."""
    return np.flatnonzero((t > t0) & (t < t1))


def peak(t: np.ndarray, y: np.ndarray, t0: float, t1: float) -> float:
    """The largest value of ``y`` in (t0, t1), refined by the parabola through the
    largest sample and its neighbours; NaN where no sample falls inside."""
    idx = _window(t, t0, t1)
    if idx.size == 0:
        return float("nan")
    i = int(idx[np.argmax(y[idx])])
    return _vertex(t, y, i)


def minimum_toe_clearance(t: np.ndarray, h: np.ndarray, t_off: float, t_strike: float) -> float:
    """The minimum toe clearance [m] of one swing from ``t_off`` to ``t_strike``: the
    lowest foot height between the first local maximum after toe-off and the last one
    before heel strike (Winter 1992's mid-swing minimum), refined by a parabola; NaN
    when the swing has fewer than two local maxima (no mid-swing minimum)."""
    idx = _window(t, t_off, t_strike)
    if idx.size < 3:
        return float("nan")
    y = h[idx]
    inner = np.arange(1, len(y) - 1)
    is_max = (y[inner] > y[inner - 1]) & (y[inner] >= y[inner + 1])
    maxima = inner[is_max]
    if maxima.size < 2:
        return float("nan")
    a, b = int(maxima[0]), int(maxima[-1])
    if b - a < 2:
        return float("nan")
    j = a + 1 + int(np.argmin(y[a + 1:b]))
    return _vertex(t, h, int(idx[j]))


def impulses(t: np.ndarray, f: np.ndarray, t0: float, t1: float) -> tuple[float, float]:
    """(negative, positive) impulse [N·s] of force ``f`` over [t0, t1]: the trapezoidal
    integrals of its negative and positive parts, with each sign change located by
    linear interpolation (exact for piecewise-linear forces). Samples outside the
    interval are not used; the ends are interpolated."""
    t = np.asarray(t, dtype=float)
    f = np.asarray(f, dtype=float)
    inside = np.flatnonzero((t > t0) & (t < t1))
    ts = [t0] + [float(t[i]) for i in inside] + [t1]
    fs = [float(np.interp(t0, t, f))] + [float(f[i]) for i in inside] + [float(np.interp(t1, t, f))]
    neg = pos = 0.0
    for (ta, fa), (tb, fb) in zip(zip(ts, fs), zip(ts[1:], fs[1:])):
        if fa * fb < 0:  # split at the zero crossing
            tc = ta + (tb - ta) * fa / (fa - fb)
            parts = ((ta, fa, tc, 0.0), (tc, 0.0, tb, fb))
        else:
            parts = ((ta, fa, tb, fb),)
        for xa, ya, xb, yb in parts:
            area = 0.5 * (xb - xa) * (ya + yb)
            if ya + yb < 0:
                neg += area
            else:
                pos += area
    return neg, pos


@dataclass
class _Leg:
    """A leg's phases: strides (HS, next HS), stances (HS, toe-off) and swings
    (toe-off, next HS), each complete within the record."""

    strides: list[tuple[float, float]]
    stances: list[tuple[float, float]]
    swings: list[tuple[float, float]]


def _phases(ev: LegEvents) -> _Leg:
    hs = sorted(t for t, _ in ev.heel_strikes)
    offs = sorted(ev.toe_offs)
    strides, stances, swings = [], [], []
    for t0, t1 in zip(hs, hs[1:]):
        strides.append((t0, t1))
    for k, t0 in enumerate(hs):
        t_next = hs[k + 1] if k + 1 < len(hs) else math.inf
        off = next((o for o in offs if t0 < o < t_next), None)
        if off is None:
            continue
        stances.append((t0, off))
        if math.isfinite(t_next):
            swings.append((off, t_next))
    return _Leg(strides, stances, swings)


def _steps(legs: dict[str, LegEvents], side: str) -> list[tuple[float, float]]:
    """(step time [s], step length [m]) of each step of ``side``: from the latest heel
    strike of another leg to this leg's heel strike, when no strike of this leg lies
    between (the legs alternate)."""
    strikes = sorted((t, x, s) for s, ev in legs.items() for t, x in ev.heel_strikes)
    out = []
    for (t0, x0, s0), (t1, x1, s1) in zip(strikes, strikes[1:]):
        if s1 == side and s0 != side:
            out.append((t1 - t0, x1 - x0))
    return out


def _mean(xs: list[float]) -> float:
    xs = [x for x in xs if math.isfinite(x)]
    return float(np.mean(xs)) if xs else float("nan")


def _pair(values: dict[str, float], sides: tuple[str, ...]) -> dict[str, float]:
    """{side: value, ..., "si_pct": SI of the first side against the second}."""
    out = {s: float(values[s]) for s in sides}
    out["si_pct"] = symmetry_index(values[sides[0]], values[sides[1]]) if len(sides) == 2 else float("nan")
    return out


def gait_report(legs: dict[str, LegEvents], samples: GaitSamples | None = None,
                energetics: Energetics | None = None) -> dict:
    """The gait's measures (see the module docstring and ``docs/gait_measures.md``):
    speed [m/s], cadence [steps/min]; per side step length [m], step, stance and swing
    time [s], stance [% of stride], peak knee flexion in stance, in its first half
    (loading response, :data:`LOADING_SHARE`) and in swing [deg],
    minimum toe clearance [m], stumbles; with their symmetry indices [%]; the positive
    work of each actuator [J], the mechanical cost of transport and the hydraulic
    dissipation [J]; and, where the samples have contact forces, per side the peak
    normal force [N] and the braking and propulsive impulses [N·s]. Measures that the
    inputs cannot give are NaN. ``legs`` in side order: intact (first) and prosthetic."""
    sides = tuple(legs)
    phases = {s: _phases(ev) for s, ev in legs.items()}
    strikes = sorted((t, x) for ev in legs.values() for t, x in ev.heel_strikes)
    rep: dict = {"sides": list(sides)}
    if len(strikes) >= 2 and strikes[-1][0] > strikes[0][0]:
        dt = strikes[-1][0] - strikes[0][0]
        rep["speed_m_s"] = (strikes[-1][1] - strikes[0][1]) / dt
        rep["cadence_steps_min"] = 60.0 * (len(strikes) - 1) / dt
    else:
        rep["speed_m_s"] = rep["cadence_steps_min"] = float("nan")
    steps = {s: _steps(legs, s) for s in sides}
    rep["steps"] = {s: len(steps[s]) for s in sides}
    rep["strides"] = {s: len(phases[s].strides) for s in sides}
    rep["step_length_m"] = _pair({s: _mean([L for _, L in steps[s]]) for s in sides}, sides)
    rep["step_time_s"] = _pair({s: _mean([T for T, _ in steps[s]]) for s in sides}, sides)
    stance = {s: _mean([b - a for a, b in phases[s].stances]) for s in sides}
    swing = {s: _mean([b - a for a, b in phases[s].swings]) for s in sides}
    rep["stance_time_s"] = _pair(stance, sides)
    rep["swing_time_s"] = _pair(swing, sides)
    stride = {s: _mean([b - a for a, b in phases[s].strides]) for s in sides}
    rep["stance_pct_of_stride"] = _pair({s: 100.0 * stance[s] / stride[s] if stride[s] > 0 else float("nan")
                                         for s in sides}, sides)
    rep["stumbles"] = {s: len(legs[s].stumbles) for s in sides}
    nan_pair = {s: float("nan") for s in sides}
    knee_st, knee_sw, mtc, mtc_n = dict(nan_pair), dict(nan_pair), dict(nan_pair), {s: 0 for s in sides}
    knee_lr = dict(nan_pair)
    grf = None
    if samples is not None:
        t = np.asarray(samples.t_s, dtype=float)
        for s in sides:
            ls = samples.legs.get(s)
            if ls is None:
                continue
            ph = phases[s]
            if ls.knee_flexion_rad is not None:
                k = np.degrees(np.asarray(ls.knee_flexion_rad, dtype=float))
                knee_st[s] = _mean([peak(t, k, a, b) for a, b in ph.stances])
                knee_lr[s] = _mean([peak(t, k, a, a + LOADING_SHARE * (b - a)) for a, b in ph.stances])
                knee_sw[s] = _mean([peak(t, k, a, b) for a, b in ph.swings])
            h = np.asarray(ls.foot_height_m, dtype=float)
            m = [minimum_toe_clearance(t, h, a, b) for a, b in ph.swings]
            mtc[s] = _mean(m)
            mtc_n[s] = sum(1 for v in m if math.isfinite(v))
        if all(samples.legs.get(s) is not None and samples.legs[s].normal_force_N is not None for s in sides):
            grf = {"peak_normal_force_N": {}, "braking_impulse_Ns": {}, "propulsive_impulse_Ns": {}}
            for s in sides:
                ls, ph = samples.legs[s], phases[s]
                fn = np.asarray(ls.normal_force_N, dtype=float)
                grf["peak_normal_force_N"][s] = _mean([peak(t, fn, a, b) for a, b in ph.stances])
                if ls.fore_aft_force_N is not None:
                    imp = [impulses(t, ls.fore_aft_force_N, a, b) for a, b in ph.stances]
                    grf["braking_impulse_Ns"][s] = _mean([-n for n, _ in imp])
                    grf["propulsive_impulse_Ns"][s] = _mean([p for _, p in imp])
                else:
                    grf["braking_impulse_Ns"][s] = grf["propulsive_impulse_Ns"][s] = float("nan")
            grf = {k: _pair(v, sides) for k, v in grf.items()}
    rep["peak_knee_flexion_stance_deg"] = _pair(knee_st, sides)
    rep["peak_knee_flexion_loading_deg"] = _pair(knee_lr, sides)
    rep["peak_knee_flexion_swing_deg"] = _pair(knee_sw, sides)
    rep["min_toe_clearance_m"] = _pair(mtc, sides)
    rep["swings_with_mtc"] = mtc_n
    if grf is not None:
        rep["grf"] = grf
    if energetics is not None:
        e = energetics
        weight_d = e.mass_kg * e.gravity_m_s2 * e.distance_m
        total = float(sum(e.positive_work_J.values()))
        rep["positive_work_J"] = {k: float(v) for k, v in e.positive_work_J.items()}
        rep["cost_of_transport_mech"] = total / weight_d if e.distance_m > 1e-9 else float("nan")
        rep["hydraulic_dissipation_J"] = float(e.hydraulic_J)
        rep["hydraulic_per_weight_distance"] = e.hydraulic_J / weight_d if e.distance_m > 1e-9 else float("nan")
        if e.metabolic_J is not None:
            moved = e.distance_m > 1e-9
            rep["metabolic_energy_J"] = float(e.metabolic_J)
            rep["cost_of_transport_metabolic_J_kg_m"] = (e.metabolic_J / (e.mass_kg * e.distance_m) if moved
                                                         else float("nan"))
            rep["cost_of_transport_metabolic"] = e.metabolic_J / weight_d if moved else float("nan")
    return rep
