"""The reflex person's targets (amputee_gym/gait_lab/targets.py) against truth built by hand:
a vertical force of two humps whose peaks, valley and loading rate are set by construction,
a power whose positive work is an integral done on paper, and a gait whose double-support
periods, stance shares and joint ranges follow from its event times."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from amputee_gym.gait_lab.measures import GaitSamples, LegEvents, LegSamples
from amputee_gym.gait_lab.targets import HUMP_DEPTH_BW, TARGETS, _positive_work, gait_targets, stride_force, targets_table

DT = 1e-4


def _two_humps(t, t0, stance, p1, p2, valley):
    """A stance of ``stance`` s from ``t0``: a linear rise to ``p1`` at 25 % of stance, a fall
    to ``valley`` at 50 %, a rise to ``p2`` at 75 %, and a fall to 0 at toe-off."""
    knots = np.array([0.0, 0.25, 0.5, 0.75, 1.0]) * stance + t0
    return np.interp(t, knots, [0.0, p1, valley, p2, 0.0], left=0.0, right=0.0)


def test_the_vertical_force_of_two_humps_reads_its_peaks_valley_and_loading_rate():
    t = np.arange(0.0, 1.0, DT)
    f = _two_humps(t, 0.1, 0.6, 1.15, 1.08, 0.72)
    r = stride_force(t, f, 0.1, 0.7)
    assert r["first"] == pytest.approx(1.15, abs=1e-9) and r["second"] == pytest.approx(1.08, abs=1e-9)
    assert r["valley"] == pytest.approx(0.72, abs=1e-9) and r["max"] == pytest.approx(1.15, abs=1e-9)
    assert r["two_humps"] == 1.0
    # the first peak is 0.15 s after the strike: 1.15 / 0.15 BW/s
    assert r["rate"] == pytest.approx(1.15 / 0.15, rel=1e-3)


def test_a_force_of_one_hump_or_a_shallow_valley_has_no_two_humps():
    t = np.arange(0.0, 1.0, DT)
    one = np.where((t > 0.1) & (t < 0.7), np.sin(np.pi * (t - 0.1) / 0.6), 0.0)  # peaks at mid-stance
    assert stride_force(t, one, 0.1, 0.7)["two_humps"] == 0.0
    shallow = _two_humps(t, 0.1, 0.6, 1.1, 1.1, 1.1 - 0.5 * HUMP_DEPTH_BW)
    assert stride_force(t, shallow, 0.1, 0.7)["two_humps"] == 0.0
    deep = _two_humps(t, 0.1, 0.6, 1.1, 1.1, 1.1 - 2.0 * HUMP_DEPTH_BW)
    assert stride_force(t, deep, 0.1, 0.7)["two_humps"] == 1.0


def test_positive_work_integrates_only_the_power_generated():
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    p = 3.0 * np.sin(2 * np.pi * t)  # over two periods: 2 x 3 x (1/pi) of positive work
    assert _positive_work(t, p, 0.0, 2.0) == pytest.approx(2 * 3.0 / np.pi, rel=1e-6)


def _tracker(mass_kg=70.0, g=9.81):
    """A tracker of a made-up gait: strides of 1.0 s on both sides, the second side half a
    stride behind; stances of 0.62 s (first) and 0.58 s (second); two-hump forces; the hip
    swinging ±20° (first) and ±15° (second); the knee at 5° at heel strike, 17° at 10 %
    of the stride; the ankle's power 4 sin and the hip's 1 sin over a stride."""
    t = np.arange(0.0, 4.0 + DT / 2, DT)
    W = mass_kg * g
    sides = {"intact": (0.0, 0.62, 20.0), "prosthetic": (0.5, 0.58, 15.0)}
    events, legs, kin = {}, {}, {}
    for side, (phase, stance, hip_amp) in sides.items():
        hs = [phase + k for k in range(4) if phase + k <= 4.0]
        offs = [h + stance for h in hs if h + stance < 4.0]
        events[side] = LegEvents(heel_strikes=[(h, 0.0) for h in hs], toe_offs=offs)
        fn = sum(_two_humps(t, h, stance, 1.2, 1.1, 0.7) for h in hs) * W
        legs[side] = LegSamples(np.zeros_like(t), np.zeros_like(t), np.zeros_like(t), fn, np.zeros_like(t))
        u = (t - phase) % 1.0
        knee = np.interp(u, [0.0, 0.1, 0.3, 0.7, 0.85, 1.0], [5.0, 17.0, 5.0, 5.0, 60.0, 5.0])
        kin[f"hip_{side}"] = {"angle_deg": hip_amp * np.sin(2 * np.pi * u), "power_W_kg": 1.0 * np.sin(2 * np.pi * u)}
        kin[f"knee_{side}"] = {"angle_deg": knee, "power_W_kg": np.zeros_like(t)}
        kin[f"ankle_{side}"] = {"angle_deg": np.zeros_like(t), "power_W_kg": 4.0 * np.sin(2 * np.pi * u)}
    samples = GaitSamples(t, legs)
    return SimpleNamespace(events=events, gait_samples=lambda: samples, joint_curves=lambda m, every=2: (t, kin),
                           sim=SimpleNamespace(model=SimpleNamespace(gravity=g)))


def test_the_targets_of_a_made_up_gait_follow_from_its_event_times():
    out = gait_targets(_tracker(), 70.0, {"trunk_pitch_range_deg": 4.0, "com_vertical_excursion_m": 0.06})
    i, p = out["intact"], out["prosthetic"]
    assert i["stance_pct"]["value"] == pytest.approx(62.0, abs=1e-6) and i["stance_pct"]["met"] is True
    assert p["stance_pct"]["value"] == pytest.approx(58.0, abs=1e-6) and p["stance_pct"]["met"] is True
    assert (p["stance_pct"]["low"], p["stance_pct"]["high"]) == (57.0, 63.0)
    # the intact strike at 1.0 s; the prosthetic toe-off at 0.5 + 0.58 = 1.08 s: 8 %; the
    # prosthetic strike at 1.5 s, the intact toe-off at 1.62 s: 12 %
    assert i["double_support_initial_pct"]["value"] == pytest.approx(8.0, abs=1e-6)
    assert i["double_support_terminal_pct"]["value"] == pytest.approx(12.0, abs=1e-6)
    assert p["double_support_initial_pct"]["value"] == pytest.approx(12.0, abs=1e-6)
    assert p["double_support_terminal_pct"]["value"] == pytest.approx(8.0, abs=1e-6)
    assert i["hip_range_deg"]["value"] == pytest.approx(40.0, abs=1e-3) and i["hip_range_deg"]["met"] is True
    assert p["hip_range_deg"]["value"] == pytest.approx(30.0, abs=1e-3) and p["hip_range_deg"]["met"] is False
    assert i["knee_loading_excursion_deg"]["value"] == pytest.approx(12.0, abs=1e-3)
    assert i["knee_swing_peak_deg"]["value"] == pytest.approx(60.0, abs=1e-3)
    # positive work per stride: ankle 4/pi, hip 1/pi, knee 0: a share of 0.8
    assert i["ankle_work_share"]["value"] == pytest.approx(0.8, rel=1e-6)
    # the ankle's largest power from mid-stance (31 % of the stride) to 10 % after toe-off: 4 sin(2π 0.31)
    assert i["ankle_peak_power_W_kg"]["value"] == pytest.approx(4.0 * np.sin(2 * np.pi * 0.31), rel=1e-4)
    assert i["force_first_peak_BW"]["value"] == pytest.approx(1.2, abs=1e-6)
    assert i["loading_rate_BW_s"]["value"] == pytest.approx(1.2 / (0.25 * 0.62), rel=1e-3)
    assert i["two_humps_share"]["value"] == 1.0 and i["force_valley_BW"]["met"] is True
    assert out["body"]["com_vertical_excursion_m"]["met"] is False and out["body"]["trunk_pitch_range_deg"]["met"]
    # every stride whose toe-off the record holds counts: three per side of four strikes
    assert i["stance_pct"]["strides"] == 3
    lines = targets_table(out)
    assert len(lines) == 2 + len(TARGETS) + 2 and "57–63" in "".join(lines)


def test_a_bad_mass_is_refused():
    with pytest.raises(ValueError, match="mass_kg"):
        gait_targets(_tracker(), float("nan"))
    with pytest.raises(ValueError, match="mass_kg"):
        gait_targets(_tracker(), -1.0)


def test_a_side_without_a_stride_is_nan_and_unjudged():
    tr = _tracker()
    tr.events["prosthetic"] = LegEvents(heel_strikes=[(0.5, 0.0)], toe_offs=[])
    out = gait_targets(tr, 70.0)
    assert math.isnan(out["prosthetic"]["stance_pct"]["value"]) and out["prosthetic"]["stance_pct"]["met"] is None
    assert out["body"]["trunk_pitch_range_deg"]["met"] is None
