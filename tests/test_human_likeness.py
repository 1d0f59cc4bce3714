"""The gait lab's human-likeness section: its references against the numbers read in
their sources, its ranges and judgements against hand computation, its curve measures
against their definitions, and the clinical sheet on a walked episode."""

import dataclasses
import math

import numpy as np
import pytest

from amputee_gym.gait_lab.cycle import CYCLE_PCT, CycleCurves
from amputee_gym.gait_lab.human_likeness import able_bodied_likeness, human_likeness, load_references, summary
from amputee_gym.gait_lab.normative import load_table
from amputee_gym.gait_lab.sheet import JointCycles, _bands, able_bodied_curve_likeness, curve_likeness

LEG_M, G = 0.85925, 9.81


# ---------------------------------------------------------------------------------------
# the references, spot-checked against their sources
# ---------------------------------------------------------------------------------------
def test_schwartz_2008_as_read_in_its_spreadsheet():
    """Read in the supplementary spreadsheet of Schwartz et al. (2008), 'Free' class
    unless named: sheet, row (the cycle per cent) and value."""
    c = load_table()["speed_classes"]
    free, at = c["free"], lambda pct: int(pct // 2)  # noqa: E731
    assert free["knee_flexion_deg"]["mean"][at(0)] == 5.5537           # Joint Rotations row 462
    assert free["knee_flexion_deg"]["mean"][at(72)] == 59.1317         # row 498
    assert free["hip_flexion_deg"]["mean"][at(0)] == 35.8264           # row 309
    assert free["ankle_dorsiflexion_deg"]["mean"][at(62)] == -18.5495  # row 646
    assert free["grf_vertical_BW"]["mean"][at(14)] == 1.097            # Ground Reaction Forces row 61
    assert free["grf_fore_aft_BW"]["mean"][at(50)] == 0.1759           # row 28
    assert free["ankle_plantarflexor_moment_Nm_kg"]["mean"][at(48)] == 1.2261  # Joint Moments row 231
    assert free["ankle_plantarflexor_moment_Nm_kg"]["sd"][at(48)] == pytest.approx(0.239, abs=1e-3)
    assert free["ankle_power_W_kg"]["mean"][at(54)] == 2.8001          # Joint Power row 132, its peak
    assert c["fast"]["ankle_power_W_kg"]["mean"][at(52)] == 3.4357
    # Cycle Events: foot off and double support [% of the cycle], mean and SD
    assert free["cycle_events_pct"]["foot_off_pct"] == {"mean": 59.0, "sd": 2.0}
    assert free["cycle_events_pct"]["double_support_pct"] == {"mean": 19.0, "sd": 2.0}
    assert c["very_slow"]["cycle_events_pct"]["foot_off_pct"] == {"mean": 68.0, "sd": 5.0}


def test_the_transfemoral_and_adult_numbers_as_read_in_their_abstracts():
    r = load_references()["reported"]
    seg = r["segal2006"]  # Segal et al. (2006), abstract
    assert seg["speed_mauch_sns_m_s"] == [1.21, 0.1] and seg["speed_c_leg_m_s"] == [1.30, 0.1]
    assert seg["peak_swing_knee_flexion_mauch_sns_deg"] == [64.41, 5.8]
    assert seg["peak_swing_knee_flexion_c_leg_deg"] == [55.2, 6.5]
    assert seg["peak_swing_knee_flexion_controls_deg"] == [56.0, 3.4]
    assert seg["peak_vertical_force_prosthetic_mauch_sns_pct_bw"] == [100.3, 7.5]
    assert seg["peak_vertical_force_prosthetic_c_leg_pct_bw"] == [96.3, 4.7]
    pm = r["pmid26450911"]  # Prosthet Orthot Int 2016, abstract
    assert pm["preferred_speed_floor_transfemoral_m_s"] == [1.22, 0.2]
    assert pm["preferred_speed_floor_controls_m_s"] == [1.52, 0.1]
    assert pm["vo2max_share_transfemoral_pct"] == [54] and pm["vo2max_share_controls_pct"] == [31]
    assert r["winter1992"]["minimum_toe_clearance_mm"] == [12.9, 4.5]  # two numbers: all the source gives


def test_each_judging_reference_is_a_reported_number_of_its_source():
    refs = load_references()
    rep = refs["reported"]
    pairs = {"speed_m_s": rep["pmid26450911"]["preferred_speed_floor_transfemoral_m_s"],
             "speed_m_s_controls": rep["pmid26450911"]["preferred_speed_floor_controls_m_s"],
             "peak_vertical_force_prosthetic_BW": [v / 100 for v in
                                                   rep["segal2006"]["peak_vertical_force_prosthetic_mauch_sns_pct_bw"]],
             "peak_knee_flexion_swing_prosthetic_deg": rep["segal2006"]["peak_swing_knee_flexion_mauch_sns_deg"],
             "min_toe_clearance_mm": rep["winter1992"]["minimum_toe_clearance_mm"]}
    for key, (mean, sd) in pairs.items():
        r = refs["references"][key]
        assert (r["mean"], r["sd"]) == pytest.approx((mean, sd)), key
        assert r["source"] in refs["sources"]


# ---------------------------------------------------------------------------------------
# the scalar judgements
# ---------------------------------------------------------------------------------------
def _report(**over):
    rep = {"sides": ["intact", "prosthetic"], "speed_m_s": 1.1,
           "stance_pct_of_stride": {"intact": 60.0, "prosthetic": 58.0},
           "stance_time_s": {"intact": 0.70, "prosthetic": 0.66},
           "peak_knee_flexion_stance_deg": {"intact": 38.0, "prosthetic": 2.0},
           "peak_knee_flexion_loading_deg": {"intact": 18.0, "prosthetic": 0.5},
           "peak_knee_flexion_swing_deg": {"intact": 60.0, "prosthetic": 64.0},
           "min_toe_clearance_m": {"intact": 0.013, "prosthetic": 0.030},
           "grf": {"peak_normal_force_N": {"intact": 1.1 * 700.0, "prosthetic": 1.3 * 700.0}}}
    rep.update(over)
    return rep


def test_the_ranges_are_the_sources_mean_plus_minus_two_sd():
    h = human_likeness(_report(), LEG_M, 700.0, G)
    assert (h["speed_m_s"]["low"], h["speed_m_s"]["high"]) == pytest.approx((0.82, 1.62))
    assert (h["min_toe_clearance_intact_mm"]["low"], h["min_toe_clearance_intact_mm"]["high"]) == pytest.approx(
        (3.9, 21.9))
    assert (h["peak_vertical_force_prosthetic_BW"]["low"], h["peak_vertical_force_prosthetic_BW"]["high"]) == \
        pytest.approx((0.853, 1.153))
    assert (h["peak_knee_flexion_swing_prosthetic_deg"]["low"],
            h["peak_knee_flexion_swing_prosthetic_deg"]["high"]) == pytest.approx((52.81, 76.01))
    # 1.1 m/s on a 0.859 m leg is v/√(gl) = 0.379: Schwartz's 'free' class (0.372-0.482), foot off 59 +- 2 %
    assert 1.1 / math.sqrt(G * LEG_M) == pytest.approx(0.379, abs=1e-3)
    assert (h["stance_pct_intact"]["low"], h["stance_pct_intact"]["high"]) == (55.0, 63.0)
    assert "free class" in h["stance_pct_intact"]["source"]


def test_the_judgements_follow_the_values():
    h = human_likeness(_report(), LEG_M, 700.0, G)
    inside = {k for k, r in h.items() if r["inside"]}
    outside = {k for k, r in h.items() if r["inside"] is False}
    assert {"speed_m_s", "stance_pct_intact", "min_toe_clearance_intact_mm", "peak_knee_flexion_swing_intact_deg",
            "peak_knee_flexion_loading_intact_deg", "peak_knee_flexion_swing_prosthetic_deg",
            "stance_time_intact_minus_prosthetic_s"} <= inside
    assert {"peak_vertical_force_prosthetic_BW", "min_toe_clearance_prosthetic_mm"} <= outside  # 1.3 BW, 30 mm
    assert h["peak_vertical_force_intact_BW"]["value"] == pytest.approx(1.1)
    assert summary(h)["inside"] == len(inside) and summary(h)["outside"] == len(outside)
    # equal stance on both sides is no longer the transfemoral asymmetry once the prosthetic is the longer
    h2 = human_likeness(_report(stance_time_s={"intact": 0.60, "prosthetic": 0.66}), LEG_M, 700.0, G)
    assert h2["stance_time_intact_minus_prosthetic_s"]["inside"] is False
    # no clearance measured: not judged
    h3 = human_likeness(_report(min_toe_clearance_m={"intact": float("nan"), "prosthetic": 0.01}), LEG_M, 700.0, G)
    assert h3["min_toe_clearance_intact_mm"]["inside"] is None
    # no speed: every row is still there, the speed-matched ones unjudged
    h4 = human_likeness(_report(speed_m_s=float("nan")), LEG_M, 700.0, G)
    assert set(h4) == set(h) and h4["stance_pct_intact"]["inside"] is None
    assert h4["peak_knee_flexion_loading_intact_deg"]["value"] == 18.0
    with pytest.raises(ValueError, match="leg_length_m"):
        human_likeness(_report(), 0.0, 700.0)


def test_a_twin_is_judged_leg_by_leg_on_the_able_bodied_rows():
    """Two intact legs (sides right and left): each leg's values against the ranges of the
    speed-matched class (free at 1.1 m/s: foot off 59 +- 2 %) and the clearance's; no
    transfemoral row."""
    rep = {"sides": ["right", "left"], "speed_m_s": 1.1,
           "stance_pct_of_stride": {"right": 60.0, "left": 54.0},
           "stance_time_s": {"right": 0.70, "left": 0.66},
           "peak_knee_flexion_loading_deg": {"right": 18.0, "left": 40.0},
           "peak_knee_flexion_swing_deg": {"right": 60.0, "left": 61.0},
           "min_toe_clearance_m": {"right": 0.013, "left": 0.030},
           "grf": {"peak_normal_force_N": {"right": 1.1 * 700.0, "left": 2.0 * 700.0}}}
    h = able_bodied_likeness(rep, LEG_M, 700.0, G)
    assert set(h) == {"speed_m_s"} | {f"{m}_{s}{u}" for s in ("right", "left") for m, u in (
        ("stance_pct", ""), ("peak_vertical_force", "_BW"), ("peak_knee_flexion_loading", "_deg"),
        ("peak_knee_flexion_swing", "_deg"), ("min_toe_clearance", "_mm"))}
    assert (h["stance_pct_right"]["low"], h["stance_pct_right"]["high"]) == (55.0, 63.0)
    assert h["stance_pct_right"]["inside"] and h["stance_pct_left"]["inside"] is False  # 54 % below 55
    assert h["peak_vertical_force_left_BW"]["value"] == pytest.approx(2.0)
    assert h["peak_vertical_force_left_BW"]["inside"] is False and h["peak_vertical_force_right_BW"]["inside"]
    assert h["peak_knee_flexion_loading_left_deg"]["inside"] is False
    assert h["min_toe_clearance_left_mm"]["value"] == pytest.approx(30.0)
    assert h["min_toe_clearance_left_mm"]["inside"] is False  # above 21.9 mm
    assert (h["speed_m_s"]["low"], h["speed_m_s"]["high"]) == pytest.approx((1.32, 1.72))  # the controls'
    assert h["speed_m_s"]["inside"] is False  # 1.1 m/s, below the controls' preferred speed
    with pytest.raises(ValueError, match="two sides"):
        able_bodied_likeness({"sides": ["one"]}, LEG_M, 700.0, G)


def test_a_twins_push_off_is_judged_on_each_leg():
    on, off = _cycles(0.0), _cycles(3.0)  # the right leg on the band's mean, the left 3 SD off
    cycles = dataclasses.replace(on, curves={"right": on.curves["intact"], "left": off.curves["intact"]})
    like = able_bodied_curve_likeness(cycles)
    assert "peak_ankle_power_intact_W_kg" not in like
    assert like["peak_ankle_power_right_W_kg"]["inside"] is True
    assert like["peak_ankle_power_left_W_kg"]["inside"] is False
    assert set(like["curves"]) == {"right", "left"}


def test_the_speed_matched_references_are_the_tables_peaks():
    """At free speed (v/√(gl) 0.43): the knee's loading-response peak lies in the first
    half of stance, its swing peak after foot off, read off the table's curves."""
    free = load_table()["speed_classes"]["free"]
    knee = np.array(free["knee_flexion_deg"]["mean"])
    pct = np.arange(0, 101, 2)
    v = 0.43 * math.sqrt(G * LEG_M)
    h = human_likeness(_report(speed_m_s=v), LEG_M, 700.0, G)
    lr = h["peak_knee_flexion_loading_intact_deg"]
    k = int(np.argmax(np.where(pct <= 59 / 2, knee, -np.inf)))
    assert 8.0 <= knee[k] <= 25.0 and 8 <= pct[k] <= 20  # the stance flexion wave, about 15 % of the cycle
    assert (lr["low"] + lr["high"]) / 2 == pytest.approx(knee[k])
    sw = h["peak_knee_flexion_swing_intact_deg"]
    assert (sw["low"] + sw["high"]) / 2 == pytest.approx(knee.max())


# ---------------------------------------------------------------------------------------
# the curve measures
# ---------------------------------------------------------------------------------------
def _cycles(offset_sd: float) -> JointCycles:
    """Every curve of both sides at the band's mean plus ``offset_sd`` of its SD."""
    bands, name, foot_off = _bands(0.43)
    curves = {}
    for side in ("intact", "prosthetic"):
        per = {}
        for key, b in bands.items():
            y = np.interp(CYCLE_PCT, b.pct, b.mean + offset_sd * b.sd)
            per[key] = CycleCurves(CYCLE_PCT, np.stack([y, y]), y, np.zeros_like(y), 60.0)
        curves[side] = per
    return JointCycles(curves, bands, name, 1.25, 0.43, foot_off)


def test_a_gait_on_the_band_mean_is_inside_everywhere_with_a_zero_profile_score():
    like = curve_likeness(_cycles(0.0))
    for rows in like["curves"].values():
        for key, r in rows.items():
            assert r["inside_band_pct"] == 100.0 and r["rms"] == pytest.approx(0.0, abs=1e-9), key
        assert rows["force.vertical"]["correlation"] == pytest.approx(1.0)
    assert like["gait_profile_score_sagittal_deg"] == {"intact": pytest.approx(0.0, abs=1e-9),
                                              "prosthetic": pytest.approx(0.0, abs=1e-9)}
    assert like["peak_ankle_power_intact_W_kg"]["inside"] is True


def test_a_gait_three_sd_off_is_outside_everywhere_and_its_score_is_the_rms_of_the_offsets():
    cyc = _cycles(3.0)
    like = curve_likeness(cyc)
    # each Gait Variable Score is the RMS of 3 SD over the cycle; the profile score their RMS
    gvs = [math.sqrt(np.mean((3.0 * cyc.bands[f"{j}.angle_deg"].sd) ** 2)) for j in ("hip", "knee", "ankle")]
    assert like["gait_profile_score_sagittal_deg"]["intact"] == pytest.approx(math.sqrt(np.mean(np.square(gvs))))
    for key in ("hip.angle_deg", "knee.angle_deg", "ankle.moment_Nm_kg"):
        b = cyc.bands[key]
        expect = 100.0 * np.mean(np.abs(3.0 * b.sd) <= 2.0 * b.sd)  # 0 where the SD is not 0
        assert like["curves"]["intact"][key]["inside_band_pct"] == pytest.approx(expect)
    assert like["peak_ankle_power_intact_W_kg"]["inside"] is False


# ---------------------------------------------------------------------------------------
# on a walked episode
# ---------------------------------------------------------------------------------------
def test_the_scripted_persons_report_and_sheet(tmp_path):
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv
    from amputee_gym.gait_lab.sheet import joint_cycles, sheet_png

    env = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=1.1)
    env.reset(seed=2)
    for _ in range(300):
        env.step(env.nominal_action())
    rep = env.gait_report(kinetics=True)
    h = rep["human_likeness"]
    assert {"speed_m_s", "peak_ankle_power_intact_W_kg", "gait_profile_score_sagittal_deg", "curves"} <= set(h)
    assert set(h["curves"]) == {"intact", "prosthetic"} and h["curves"]["intact"]["knee.angle_deg"]["strides"] >= 3
    # without kinetics the scalar judgements only, the same values
    plain = env.gait_report()["human_likeness"]
    assert "curves" not in plain and plain["speed_m_s"] == h["speed_m_s"]
    cyc = joint_cycles(env.gait, rep, env.body_mass_kg)
    png = sheet_png(cyc, tmp_path / "sheet.png", "test")
    assert png.stat().st_size > 20_000
    # the signs of walking, whatever the controller: the intact hip is flexed at heel
    # strike and extended before toe-off, the knee flexes in swing, the ankle's moment
    # in late stance is plantarflexor, the vertical force is up and carries about the
    # body's weight on average over stance
    c = cyc.curves["intact"]
    pct = c["hip.angle_deg"].pct
    assert c["hip.angle_deg"].mean[0] > 10.0 and c["hip.angle_deg"].mean[pct < 55].min() < c["hip.angle_deg"].mean[0]
    assert c["knee.angle_deg"].mean[(pct > 60) & (pct < 85)].max() > 30.0
    assert c["ankle.moment_Nm_kg"].mean[(pct > 35) & (pct < 50)].mean() > 0.2
    stance = pct < 50
    assert 0.7 < c["force.vertical"].mean[stance].mean() < 1.3
    assert c["force.heel_vertical"].mean[:5].max() > c["force.ball_vertical"].mean[:5].max()  # heel first
