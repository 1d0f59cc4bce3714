"""How human a gait is: each measure of a gait report against a published reference.

:func:`human_likeness` gives, for each measure it can judge, the value, the reference
range (the mean ± 2 SD of the source's group), the source and whether the value lies
inside. Two kinds of reference:

- **transfemoral and adult** scalars, each read in its source
  (``data/gait_references.json``, which says where): the preferred speed of
  transfemoral amputees, the prosthetic limb's peak vertical force and swing knee
  flexion on a hydraulic knee (Segal et al. 2006, Mauch SNS), the minimum toe
  clearance (Winter 1992), and that the intact side's stance is the longer
  (Petersen et al. 2010);
- **able-bodied, speed-matched** curves of Schwartz et al. (2008): children, binned
  by dimensionless speed v/√(g l) (``data/schwartz2008_sagittal.json``), for the
  intact side: its stance per cent of the stride (the foot-off event), its peak
  vertical force (the larger of the curve's two peaks, against the report's largest
  force in stance), its peak knee flexion in the first half of stance (loading
  response) and in swing. Their SD is between walks at each per cent of the cycle; a
  peak's range is the mean ± 2 SD at the mean curve's peak.

:func:`able_bodied_likeness` judges a walker of two intact legs (the able-bodied twin) leg
by leg on the able-bodied rows, and its speed against the able-bodied controls' preferred
speed in PubMed 26450911's abstract (1.52 ± 0.1 m/s).

Every row is always given; one whose value is NaN (no swing with a clearance, say), or
whose reference needs a speed the gait does not have, reports ``inside: None``.
``docs/gait_measures.md`` lists the references and what they are not (children, one
knee type, abstracts).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from .normative import dimensionless_speed, load_table, speed_class

REFERENCE_FILE = "gait_references.json"
#: the half-width of a reference range, in standard deviations
BAND_SD = 2.0


@lru_cache(maxsize=1)
def load_references() -> dict:
    """The packaged scalar references (``data/gait_references.json``)."""
    text = resources.files("amputee_gym.gait_lab").joinpath("data", REFERENCE_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def _row(value: float, low: float, high: float, unit: str, source: str, what: str) -> dict[str, Any]:
    judged = math.isfinite(value) and not (math.isnan(low) or math.isnan(high))
    inside = bool(low <= value <= high) if judged else None
    return {"value": float(value), "low": float(low), "high": float(high), "unit": unit, "source": source,
            "reference": what, "inside": inside}


def _scalar(key: str, value: float, scale: float = 1.0) -> dict[str, Any]:
    refs = load_references()
    r = refs["references"][key]
    lo, hi = r["mean"] - BAND_SD * r["sd"], r["mean"] + BAND_SD * r["sd"]
    return _row(value * scale, lo, hi, r["unit"], refs["sources"][r["source"]]["citation"], r["what"])


def _curve_peak(curve: dict, pct: np.ndarray, lo_pct: float, hi_pct: float) -> tuple[float, float]:
    """(mean, SD) at the mean curve's largest value within [lo_pct, hi_pct] of the cycle."""
    mean, sd = np.asarray(curve["mean"], dtype=float), np.asarray(curve["sd"], dtype=float)
    idx = np.flatnonzero((pct >= lo_pct) & (pct <= hi_pct))
    k = idx[int(np.argmax(mean[idx]))]
    return float(mean[k]), float(sd[k])


def _speed_matched(v_hat: float) -> tuple[dict, np.ndarray, str, str]:
    tab = load_table()
    name = speed_class(v_hat, tab)
    src = (f"{tab['source'].split(' Values')[0]} Able-bodied children, the {name.replace('_', ' ')} class of "
           f"dimensionless speed (this gait's: {v_hat:.3f})")
    return tab["speed_classes"][name], np.asarray(tab["pct"], dtype=float), name, src


def human_likeness(report: dict, leg_length_m: float, body_weight_N: float,
                   gravity_m_s2: float = 9.81) -> dict[str, dict[str, Any]]:
    """The measures of ``report`` (:func:`~.measures.gait_report`, with sides
    ``intact`` and ``prosthetic``) against their references: measure -> {value, low,
    high, unit, source, reference, inside}. ``leg_length_m`` [m] matches the
    able-bodied curves' speed class; ``body_weight_N`` [N] scales the forces."""
    if not (leg_length_m > 0 and body_weight_N > 0):
        raise ValueError(f"leg_length_m={leg_length_m!r} and body_weight_N={body_weight_N!r} must be positive")
    nan = float("nan")
    side = lambda key, s: report.get(key, {}).get(s, nan)  # noqa: E731
    out: dict[str, dict[str, Any]] = {}
    v = report.get("speed_m_s", nan)
    out["speed_m_s"] = _scalar("speed_m_s", v)
    grf = report.get("grf", {}).get("peak_normal_force_N", {})
    matched = (("stance_pct_intact", side("stance_pct_of_stride", "intact"), "% of stride"),
               ("peak_vertical_force_intact_BW", grf.get("intact", nan) / body_weight_N, "BW"),
               ("peak_knee_flexion_loading_intact_deg", side("peak_knee_flexion_loading_deg", "intact"), "deg"),
               ("peak_knee_flexion_swing_intact_deg", side("peak_knee_flexion_swing_deg", "intact"), "deg"))
    if math.isfinite(v) and v > 0:
        c, pct, _name, src = _speed_matched(dimensionless_speed(v, leg_length_m, gravity_m_s2))
        fo = c["cycle_events_pct"]["foot_off_pct"]
        f_m, f_sd = _curve_peak(c["grf_vertical_BW"], pct, 0.0, fo["mean"])
        l_m, l_sd = _curve_peak(c["knee_flexion_deg"], pct, 0.0, fo["mean"] / 2)
        s_m, s_sd = _curve_peak(c["knee_flexion_deg"], pct, fo["mean"], 100.0)
        refs = ((fo["mean"], fo["sd"], f"foot off at {fo['mean']:g} +- {fo['sd']:g} % of the cycle"),
                (f_m, f_sd, f"the vertical force's larger peak in stance, {f_m:.3f} +- {f_sd:.3f} BW"),
                (l_m, l_sd, f"peak knee flexion in the first half of stance, {l_m:.1f} +- {l_sd:.1f} deg"),
                (s_m, s_sd, f"peak knee flexion in swing, {s_m:.1f} +- {s_sd:.1f} deg"))
        for (key, value, unit), (m, sd, what) in zip(matched, refs):
            out[key] = _row(value, m - BAND_SD * sd, m + BAND_SD * sd, unit, src, what)
    else:  # no speed, no class: the rows stay, unjudged
        for key, value, unit in matched:
            out[key] = _row(value, nan, nan, unit, "Schwartz et al. (2008), speed-matched: no speed to match",
                            "speed-matched")
    out["peak_vertical_force_prosthetic_BW"] = _scalar("peak_vertical_force_prosthetic_BW",
                                                       grf.get("prosthetic", nan) / body_weight_N)
    out["peak_knee_flexion_swing_prosthetic_deg"] = _scalar("peak_knee_flexion_swing_prosthetic_deg",
                                                            side("peak_knee_flexion_swing_deg", "prosthetic"))
    for s in ("intact", "prosthetic"):
        out[f"min_toe_clearance_{s}_mm"] = _scalar("min_toe_clearance_mm", side("min_toe_clearance_m", s), 1000.0)
    refs = load_references()
    r = refs["references"]["stance_time_intact_longer"]
    a, b = side("stance_time_s", "intact"), side("stance_time_s", "prosthetic")
    diff = a - b
    out["stance_time_intact_minus_prosthetic_s"] = {
        "value": float(diff), "low": 0.0, "high": float("inf"), "unit": "s",
        "source": refs["sources"][r["source"]]["citation"], "reference": r["what"],
        "inside": None if not math.isfinite(diff) else bool(diff >= 0.0)}
    return out


def relabel_sides(tree: Any, names: dict[str, str]) -> Any:
    """``tree`` (a gait report, or a part of one) with its side keys renamed by ``names``
    wherever a mapping is keyed by every one of them, and in its ``sides`` list."""
    if isinstance(tree, dict):
        keyed = set(names) <= set(tree)
        return {(names.get(k, k) if keyed else k): (relabel_sides(v, names) if k != "sides" else
                                                    [names.get(x, x) for x in v]) for k, v in tree.items()}
    return tree


def able_bodied_likeness(report: dict, leg_length_m: float, body_weight_N: float,
                         gravity_m_s2: float = 9.81) -> dict[str, dict[str, Any]]:
    """A two-legged walker without a prosthesis (the able-bodied twin) judged leg by leg
    against the able-bodied, speed-matched rows of :func:`human_likeness` and the
    clearance: each of its ``sides`` stands in for the intact side, its rows keyed with
    the side's name in place of ``intact``; the speed against able-bodied controls'
    preferred speed. The transfemoral rows (the speed of amputees, the prosthetic limb's, the
    stance asymmetry) have no meaning here and are left out."""
    sides = list(report.get("sides", []))
    if len(sides) != 2:
        raise ValueError(f"able_bodied_likeness: a report of two sides, got {sides}")
    out: dict[str, dict[str, Any]] = {"speed_m_s": _scalar("speed_m_s_controls", report.get("speed_m_s", float("nan")))}
    for side in sides:
        other = sides[1 - sides.index(side)]
        rows = human_likeness(relabel_sides(report, {side: "intact", other: "prosthetic"}), leg_length_m,
                              body_weight_N, gravity_m_s2)
        out.update({k.replace("intact", side): v for k, v in rows.items() if "intact" in k and "prosthetic" not in k})
    return out


def summary(rows: dict[str, dict[str, Any]]) -> dict[str, int]:
    """How many measures lie inside, outside, and could not be judged."""
    vals = [r["inside"] for r in rows.values()]
    return {"inside": sum(v is True for v in vals), "outside": sum(v is False for v in vals),
            "not_judged": sum(v is None for v in vals)}
