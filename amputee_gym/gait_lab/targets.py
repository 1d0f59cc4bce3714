"""The reflex person's targets, measured stride by stride (``docs/gait_measures.md``).

The human-likeness report (:mod:`.human_likeness`, :mod:`.sheet`) judges a gait against
published bands. The reflex person has, besides, a set of acceptance targets
(``docs/gait_measures.md``, the reflex person's targets) that no band gives directly: the shape of the
vertical force, the loading rate, the ankle's share of the leg's positive work, double
support, the hip's range. :func:`gait_targets` measures each of them on every stride of a
:class:`~.contact_walker.ContactGaitTracker`'s record, from the samples of every solver
step, and gives the mean over the strides beside the target.

Per stride of a side (a heel strike to its next, with the toe-off between them):

- **the vertical force** (the foot's summed normal force per body weight) in stance: its
  first peak (the largest in the first half of stance), its second (the largest in the
  second half), the valley (the least between the two), the largest, and whether it has
  two humps: the valley at least :data:`HUMP_DEPTH_BW` below both peaks, and neither peak
  on the half's border;
- **the loading rate** [BW/s]: the first peak over the time from the heel strike to it;
- **the ankle's push-off**: the ankle's peak power [W/kg] and its positive work over the
  stride as a share of the hip's, knee's and ankle's positive work together;
- **timing**: stance per cent of the stride; the double-support periods, from this heel
  strike to the other foot's toe-off and from the other's heel strike to this toe-off, each
  per cent of the stride (the first NaN where the record holds no event of the other foot
  before the strike, so that whether it stood then is unknown);
- **shape**: the knee's flexion from the heel strike to its peak in the first half of
  stance (the loading excursion) [deg], its peak in swing [deg], the hip's range of motion
  over the stride [deg].

The body's path (the trunk's pitch and the centre of mass's excursion per stride) is the
sheet's (:func:`~.sheet.joint_cycles`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .measures import LegEvents

#: a vertical force has two humps when its valley lies at least this far below both peaks [BW]
HUMP_DEPTH_BW = 0.05

#: per measure: (unit, low, high) of the reflex person's target (None: unbounded there)
TARGETS: dict[str, tuple[str, float | None, float | None]] = {
    "force_first_peak_BW": ("BW", 1.0, 1.3),
    "force_second_peak_BW": ("BW", 1.0, 1.3),
    "force_valley_BW": ("BW", 0.6, 0.9),
    "force_max_BW": ("BW", None, 1.4),
    "two_humps_share": ("share of strides", 1.0, None),
    "loading_rate_BW_s": ("BW/s", None, 15.0),
    "ankle_peak_power_W_kg": ("W/kg", 2.0, None),
    "ankle_work_share": ("share of the leg's positive work", 0.30, None),
    "stance_pct": ("% of stride", 60.0, 66.0),
    "double_support_initial_pct": ("% of stride", 8.0, None),
    "double_support_terminal_pct": ("% of stride", 8.0, None),
    "knee_loading_excursion_deg": ("deg", 8.0, 20.0),
    "knee_swing_peak_deg": ("deg", 50.0, 65.0),
    "hip_range_deg": ("deg", 35.0, 50.0),
}
#: the prosthetic side's stance target differs (the intact stance is the longer)
PROSTHETIC_STANCE_PCT = (57.0, 63.0)
#: the body's path, per stride
BODY_TARGETS = {"trunk_pitch_range_deg": ("deg", None, 6.0), "com_vertical_excursion_m": ("m", 0.02, 0.05)}


def meets(value: float, low: float | None, high: float | None) -> bool | None:
    """Whether ``value`` lies within [low, high] (a None bound is open); None for NaN."""
    if not math.isfinite(value):
        return None
    return (low is None or value >= low) and (high is None or value <= high)


def _row(value: float, unit: str, low: float | None, high: float | None, strides: int | None = None) -> dict[str, Any]:
    row = {"value": float(value), "unit": unit, "low": low, "high": high, "met": meets(float(value), low, high)}
    if strides is not None:
        row["strides"] = strides
    return row


def stride_force(t: np.ndarray, fn_BW: np.ndarray, t0: float, t_off: float) -> dict[str, float]:
    """The vertical-force measures of one stance from ``t0`` (heel strike) to ``t_off``
    (toe-off) [s], on the samples ``fn_BW`` [BW] at ``t`` [s] (module docstring)."""
    w = (t >= t0) & (t <= t_off)
    ts, f = t[w], fn_BW[w]
    nan = float("nan")
    if len(f) < 5:
        return {"first": nan, "second": nan, "valley": nan, "max": nan, "two_humps": nan, "rate": nan}
    half = ts <= 0.5 * (t0 + t_off)
    i1 = int(np.argmax(np.where(half, f, -np.inf)))
    i2 = int(np.argmax(np.where(~half, f, -np.inf)))
    valley = float(np.min(f[i1:i2 + 1])) if i2 > i1 else nan
    split = int(np.flatnonzero(half)[-1])  # the first half's last sample
    inner = 0 < i1 < split and split + 1 < i2 < len(f) - 1
    humps = bool(inner and math.isfinite(valley) and valley <= min(f[i1], f[i2]) - HUMP_DEPTH_BW)
    dt = ts[i1] - t0
    return {"first": float(f[i1]), "second": float(f[i2]), "valley": valley, "max": float(np.max(f)),
            "two_humps": float(humps), "rate": float(f[i1] / dt) if dt > 0 else nan}


def _positive_work(t: np.ndarray, power: np.ndarray, t0: float, t1: float) -> float:
    w = (t >= t0) & (t <= t1)
    p = np.maximum(power[w], 0.0)
    return float(np.sum(0.5 * (p[1:] + p[:-1]) * np.diff(t[w]))) if w.sum() > 1 else float("nan")


def _initial_double_support(other: LegEvents | None, t0: float, t_off: float) -> float:
    """How long [s] the other foot stays on the ground after this heel strike at ``t0`` (NaN
    where the record does not say whether it was on the ground then: no event of it before)."""
    if other is None:
        return float("nan")
    strike = max((h for h, _ in other.heel_strikes if h < t0), default=None)
    off = max((o for o in other.toe_offs if o < t0), default=None)
    if strike is None and off is None:
        return float("nan")
    if strike is None or (off is not None and off > strike):  # in swing at t0
        return 0.0
    return min(min((o for o in other.toe_offs if t0 <= o), default=t_off), t_off) - t0


def gait_targets(tracker, mass_kg: float, body_path: dict[str, float] | None = None,
                 every: int = 2) -> dict[str, Any]:
    """The reflex person's targets on the record of ``tracker`` (a
    :class:`~.contact_walker.ContactGaitTracker` with ``kinetics``), forces per the
    weight of ``mass_kg`` [kg], powers per kg of it: per side, each measure of
    :data:`TARGETS` as ``{value, unit, low, high, met, strides}`` (the mean over the
    side's strides), and the body's path (``body_path``, the sheet's) against
    :data:`BODY_TARGETS`. A side without a whole stride has NaN values, ``met`` None."""
    if not (math.isfinite(mass_kg) and mass_kg > 0):
        raise ValueError(f"mass_kg={mass_kg!r} must be a positive mass [kg]")
    events = tracker.events
    gs = tracker.gait_samples()
    weight = mass_kg * tracker.sim.model.gravity
    t_k, kin = tracker.joint_curves(mass_kg, every)
    sides = list(events)
    out: dict[str, Any] = {}
    for side in sides:
        ev = events[side]
        others = [events[s] for s in sides if s != side]
        other = others[0] if others else None
        hs = [h for h, _ in ev.heel_strikes]
        fn = np.asarray(gs.legs[side].normal_force_N) / weight
        per: dict[str, list[float]] = {k: [] for k in TARGETS}
        for t0, t1 in zip(hs, hs[1:]):
            offs = [o for o in ev.toe_offs if t0 < o < t1]
            if not offs or t0 < gs.t_s[0] or t1 > gs.t_s[-1]:
                continue
            to, T = offs[0], t1 - t0
            f = stride_force(gs.t_s, fn, t0, to)
            per["force_first_peak_BW"].append(f["first"])
            per["force_second_peak_BW"].append(f["second"])
            per["force_valley_BW"].append(f["valley"])
            per["force_max_BW"].append(f["max"])
            per["two_humps_share"].append(f["two_humps"])
            per["loading_rate_BW_s"].append(f["rate"])
            pw = {j: kin[f"{j}_{side}"]["power_W_kg"] for j in ("hip", "knee", "ankle")}
            late = (t_k >= t0 + 0.5 * (to - t0)) & (t_k <= to + 0.1 * T)
            per["ankle_peak_power_W_kg"].append(float(np.max(pw["ankle"][late])) if late.any() else float("nan"))
            work = {j: _positive_work(t_k, pw[j], t0, t1) for j in pw}
            total = sum(work.values())
            per["ankle_work_share"].append(work["ankle"] / total if total > 0 else float("nan"))
            per["stance_pct"].append(100.0 * (to - t0) / T)
            per["double_support_initial_pct"].append(_initial_double_support(other, t0, to) / T * 100.0)
            o_hs = [h for h, _ in (other.heel_strikes if other else []) if t0 < h <= to]
            per["double_support_terminal_pct"].append(100.0 * (to - o_hs[-1]) / T if o_hs else 0.0)
            knee, hip = kin[f"knee_{side}"]["angle_deg"], kin[f"hip_{side}"]["angle_deg"]
            st = (t_k >= t0) & (t_k <= t0 + 0.5 * (to - t0))
            sw = (t_k >= to) & (t_k <= t1)
            stride = (t_k >= t0) & (t_k <= t1)
            per["knee_loading_excursion_deg"].append(
                float(np.max(knee[st]) - np.interp(t0, t_k, knee)) if st.any() else float("nan"))
            per["knee_swing_peak_deg"].append(float(np.max(knee[sw])) if sw.any() else float("nan"))
            per["hip_range_deg"].append(float(np.ptp(hip[stride])) if stride.any() else float("nan"))
        rows = {}
        for key, (unit, low, high) in TARGETS.items():
            if key == "stance_pct" and side == "prosthetic":
                low, high = PROSTHETIC_STANCE_PCT
            vals = [v for v in per[key] if math.isfinite(v)]
            rows[key] = _row(float(np.mean(vals)) if vals else float("nan"), unit, low, high, len(vals))
        out[side] = rows
    path = body_path or {}
    out["body"] = {k: _row(float(path.get(k, float("nan"))), u, lo, hi) for k, (u, lo, hi) in BODY_TARGETS.items()}
    return out


def targets_table(targets: dict[str, Any]) -> list[str]:
    """:func:`gait_targets`' result as the lines of a Markdown table: measure, each side's
    value and whether it is met, and the target."""
    sides = [s for s in targets if s != "body"]
    lines = ["| measure | " + " | ".join(sides) + " | target |", "|---|" + "---|" * len(sides) + "---|"]

    def fmt(r):
        mark = {True: "met", False: "missed", None: "-"}[r["met"]]
        return f"{r['value']:.3g} ({mark})"

    def rng(r):
        if r["low"] is not None and r["high"] is not None:
            return f"{r['low']:g}–{r['high']:g} {r['unit']}"
        return (f"≥ {r['low']:g} {r['unit']}" if r["low"] is not None else f"≤ {r['high']:g} {r['unit']}")

    for key in TARGETS:
        cells = [targets[s][key] for s in sides]
        target = " / ".join(dict.fromkeys(rng(c) for c in cells))
        lines.append(f"| {key} | " + " | ".join(fmt(c) for c in cells) + f" | {target} |")
    for key, r in targets["body"].items():
        lines.append(f"| {key} | {fmt(r)} |" + " |" * (len(sides) - 1) + f" {rng(r)} |")
    return lines
