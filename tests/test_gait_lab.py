"""The gait lab (amputee_gym/gait_lab): every measure against hand-computed truth on a
synthetic gait, the toe-off rule of feet with contact forces, the passive gait's steps
against the walker's own table, and the env's report and samples leaving its physics
bit for bit as it is."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from amputee_gym.gait_lab import (
    Energetics,
    GaitSamples,
    LegEvents,
    LegSamples,
    MIN_STANCE_S,
    MIN_SWING_S,
    contact_from_force,
    gait_report,
    short_touches,
    symmetry_index,
)
from amputee_gym.gait_lab.cycle import normalise_strides
from amputee_gym.gait_lab.measures import minimum_toe_clearance
from amputee_gym.gait_lab.normative import bands, dimensionless_speed, load_table, speed_class

ROOT = Path(__file__).resolve().parents[1]

# ---------------------------------------------------------------------------------------
# a synthetic gait whose every measure is known by construction
# ---------------------------------------------------------------------------------------
T = np.arange(3001) / 1000.0  # samples every 1 ms over 3 s
HS = {"intact": [0.0, 1.0, 2.0, 3.0], "prosthetic": [0.55, 1.55, 2.55]}
X = {"intact": [0.0, 1.0, 2.0, 3.0], "prosthetic": [0.6, 1.6, 2.6]}
STANCE = {"intact": 0.62, "prosthetic": 0.58}
KNEE = {"intact": (15.0, 60.0), "prosthetic": (5.0, 40.0)}  # peak flexion in stance, swing [deg]
MTC_SHAPE = {"intact": (0.05, 0.04), "prosthetic": (0.05, 0.045)}  # h = c1 u - c2 u^4, u = sin(pi s)
PEAK_FN = {"intact": 800.0, "prosthetic": 600.0}  # [N]
# fore-aft force knots (time after heel strike [s], force [N])
FORE_AFT = {"intact": [(0.0, 0.0), (0.1, -100.0), (0.3, 0.0), (0.5, 150.0), (0.62, 0.0)],
            "prosthetic": [(0.0, 0.0), (0.1, -80.0), (0.3, 0.0), (0.45, 50.0), (0.58, 0.0)]}


def _bump(t, centre, half_width, height):
    """height · cos²(π (t − centre) / (2 half_width)) within half_width of centre: symmetric."""
    u = (t - centre) / half_width
    return np.where(np.abs(u) < 1, height * np.cos(0.5 * np.pi * u) ** 2, 0.0)


def _synthetic():
    legs, samples = {}, {}
    for side in ("intact", "prosthetic"):
        hs, st = HS[side], STANCE[side]
        offs = [t + st for t in hs if t + st < T[-1] and any(h > t + st for h in hs)]
        knee = np.zeros_like(T)
        height = np.zeros_like(T)
        fn = np.zeros_like(T)
        fa = np.zeros_like(T)
        c1, c2 = MTC_SHAPE[side]
        for t0 in hs:
            knee += _bump(T, round(t0 + 0.1, 3), 0.08, KNEE[side][0])
            inside = (T >= t0) & (T <= t0 + st)
            tp = t0 + st / 2  # a symmetric triangle of normal force peaking at mid-stance
            fn[inside] = PEAK_FN[side] * (1 - np.abs(T[inside] - tp) / (st / 2))
            kt, kf = zip(*FORE_AFT[side])
            fa[inside] = np.interp(T[inside] - t0, kt, kf)
        for off in offs:
            knee += _bump(T, round(off + 0.2, 3), 0.15, KNEE[side][1])
            nxt = min(h for h in hs if h > off)
            s = (T - off) / (nxt - off)
            sw = (s > 0) & (s < 1)
            u = np.sin(np.pi * s[sw])
            height[sw] = c1 * u - c2 * u ** 4
        legs[side] = LegEvents(heel_strikes=list(zip(hs, X[side])), toe_offs=offs,
                               stumbles=[1.34] if side == "prosthetic" else [])
        samples[side] = LegSamples(foot_height_m=height, knee_flexion_rad=np.radians(knee),
                                   thigh_angle_rad=np.zeros_like(T), normal_force_N=fn, fore_aft_force_N=fa)
    en = Energetics({"hip": 30.0, "knee": 10.0}, hydraulic_J=5.0, mass_kg=70.0, gravity_m_s2=9.81, distance_m=3.0)
    return legs, GaitSamples(T, samples), en


def _si(i, p):
    return 100.0 * (abs(i) - abs(p)) / (0.5 * (abs(i) + abs(p)))


def test_every_measure_of_a_synthetic_gait_is_exact():
    legs, samples, en = _synthetic()
    rep = gait_report(legs, samples, en)
    approx = lambda v: pytest.approx(v, rel=1e-12, abs=1e-12)  # noqa: E731
    # strikes at 0, 0.55, 1, 1.55, 2, 2.55, 3 s over 0 ... 3 m
    assert rep["speed_m_s"] == approx(1.0)
    assert rep["cadence_steps_min"] == approx(60.0 * 6 / 3.0)
    assert rep["steps"] == {"intact": 3, "prosthetic": 3} and rep["strides"] == {"intact": 3, "prosthetic": 2}
    # a prosthetic step: from the intact strike before it (0.55 s later, 0.6 m on)
    for key, i, p in (("step_time_s", 0.45, 0.55), ("step_length_m", 0.4, 0.6), ("stance_time_s", 0.62, 0.58),
                      ("swing_time_s", 0.38, 0.42), ("stance_pct_of_stride", 62.0, 58.0)):
        assert rep[key]["intact"] == approx(i), key
        assert rep[key]["prosthetic"] == approx(p), key
        assert rep[key]["si_pct"] == approx(_si(i, p)), key
    assert rep["step_time_s"]["si_pct"] == approx(-20.0) and rep["step_length_m"]["si_pct"] == approx(-40.0)
    for key, k in (("peak_knee_flexion_stance_deg", 0), ("peak_knee_flexion_swing_deg", 1)):
        assert rep[key]["intact"] == approx(KNEE["intact"][k]), key
        assert rep[key]["prosthetic"] == approx(KNEE["prosthetic"][k]), key
    # mid-swing minimum of c1 u - c2 u^4 at u = 1: c1 - c2
    assert rep["min_toe_clearance_m"]["intact"] == approx(0.01)
    assert rep["min_toe_clearance_m"]["prosthetic"] == approx(0.005)
    assert rep["min_toe_clearance_m"]["si_pct"] == approx(_si(0.01, 0.005))
    assert rep["swings_with_mtc"] == {"intact": 3, "prosthetic": 2}
    assert rep["stumbles"] == {"intact": 0, "prosthetic": 1}
    g = rep["grf"]
    assert g["peak_normal_force_N"]["intact"] == approx(800.0) and g["peak_normal_force_N"]["prosthetic"] == approx(600.0)
    # triangles of fore-aft force: ½ base × height
    assert g["braking_impulse_Ns"]["intact"] == approx(0.5 * 0.3 * 100) and \
        g["propulsive_impulse_Ns"]["intact"] == approx(0.5 * 0.32 * 150)
    assert g["braking_impulse_Ns"]["prosthetic"] == approx(0.5 * 0.3 * 80) and \
        g["propulsive_impulse_Ns"]["prosthetic"] == approx(0.5 * 0.28 * 50)
    assert g["peak_normal_force_N"]["si_pct"] == approx(_si(800, 600))
    assert rep["positive_work_J"] == {"hip": 30.0, "knee": 10.0}
    assert rep["cost_of_transport_mech"] == approx(40.0 / (70.0 * 9.81 * 3.0))
    assert rep["hydraulic_dissipation_J"] == 5.0


def test_without_samples_the_event_measures_remain_and_the_rest_is_nan():
    legs, _, _ = _synthetic()
    rep = gait_report(legs)
    assert rep["step_time_s"]["intact"] == pytest.approx(0.45, rel=1e-12)
    assert math.isnan(rep["peak_knee_flexion_swing_deg"]["intact"]) and math.isnan(rep["min_toe_clearance_m"]["prosthetic"])
    assert "grf" not in rep and "positive_work_J" not in rep


def test_toe_off_is_where_the_normal_force_falls_below_20_newtons():
    # a stance of 0.62 s: the force rises linearly to 800 N at mid-stance and falls back
    strikes, offs = contact_from_force(T, _synthetic()[1].legs["intact"].normal_force_N)
    rise = 20.0 / 800.0 * 0.31  # [s] from heel contact to 20 N
    assert strikes == pytest.approx([t + rise for t in HS["intact"][:3]], abs=1e-12)
    assert offs == pytest.approx([t + 0.62 - rise for t in HS["intact"][:3]], abs=1e-12)
    # a higher threshold moves both inwards by its share of the ramp
    s2, o2 = contact_from_force(T, _synthetic()[1].legs["intact"].normal_force_N, threshold_N=400.0)
    assert s2[0] == pytest.approx(0.155, abs=1e-12) and o2[0] == pytest.approx(0.62 - 0.155, abs=1e-12)
    with pytest.raises(ValueError, match="threshold_N"):
        contact_from_force(T, T, threshold_N=0.0)


def test_a_swing_foot_that_scuffs_the_ground_above_20_newtons_begins_no_stance():
    # the synthetic stances (0.62 s each) and, 40 ms after the first toe-off, a scuff: a
    # 30 ms touch of 150 N, far above the 20 N threshold but far shorter than a stance
    fn = _synthetic()[1].legs["intact"].normal_force_N.copy()
    scuff = (T > 0.66) & (T < 0.69)
    fn[scuff] = 150.0
    strikes, offs = contact_from_force(T, fn)
    plain_strikes, plain_offs = contact_from_force(T, _synthetic()[1].legs["intact"].normal_force_N)
    assert strikes == pytest.approx(plain_strikes, abs=1e-12) and offs == pytest.approx(plain_offs, abs=1e-12)
    touches = short_touches(T, fn)
    assert len(touches) == 1 and 0.66 <= touches[0] <= 0.661
    # with no floor on a stance's or a swing's length the scuff is a stance of its own,
    # splitting a stride (with the swing's floor alone, it would lengthen the stance before it)
    s0, o0 = contact_from_force(T, fn, min_stance_s=0.0, min_swing_s=0.0)
    assert len(s0) == len(plain_strikes) + 1 and len(o0) == len(plain_offs) + 1
    # a stance just over the floor is kept, one just under it is a touch
    for width, kept in ((MIN_STANCE_S + 0.004, True), (MIN_STANCE_S - 0.004, False)):
        f = np.where((T > 1.7) & (T < 1.7 + width), 100.0, 0.0)
        assert (len(contact_from_force(T, f)[0]) == 1) is kept and (len(short_touches(T, f)) == 1) is not kept
    with pytest.raises(ValueError, match="min_stance_s"):
        contact_from_force(T, fn, min_stance_s=-0.1)


def test_a_stance_whose_force_dips_below_20_newtons_for_a_moment_stays_one_stance():
    # the first synthetic stance (0 to 0.62 s) unloads for 20 ms at 0.40 s: a bounce of the
    # foot, not a toe-off and a heel strike
    base = _synthetic()[1].legs["intact"].normal_force_N
    fn = base.copy()
    fn[(T > 0.40) & (T < 0.42)] = 5.0
    strikes, offs = contact_from_force(T, fn)
    plain_strikes, plain_offs = contact_from_force(T, base)
    assert strikes == pytest.approx(plain_strikes, abs=1e-12) and offs == pytest.approx(plain_offs, abs=1e-12)
    s0, o0 = contact_from_force(T, fn, min_swing_s=0.0)
    assert len(s0) == len(plain_strikes) + 1 and len(o0) == len(plain_offs) + 1
    # a gap just over the floor is a swing
    for gap, swung in ((MIN_SWING_S + 0.004, True), (MIN_SWING_S - 0.004, False)):
        f = np.where(((T > 1.0) & (T < 1.5)) | ((T > 1.5 + gap) & (T < 2.0 + gap)), 100.0, 0.0)
        assert (len(contact_from_force(T, f)[0]) == 2) is swung
    with pytest.raises(ValueError, match="min_swing_s"):
        contact_from_force(T, fn, min_swing_s=float("nan"))


def _square(*spans_s, level=500.0):
    return np.where(np.any([(T >= a) & (T < b) for a, b in spans_s], axis=0), level, 0.0)


def test_a_touch_just_before_a_stance_is_its_landing_and_one_just_after_is_a_stumble():
    # a heel that bounces as it strikes (30 ms on, 20 ms off, then the stance): the stance
    # begins at the first touch
    strikes, offs = contact_from_force(T, _square((0.10, 0.13), (0.15, 0.75)))
    assert strikes == pytest.approx([0.0999], abs=2e-3) and offs == pytest.approx([0.75], abs=2e-3)
    assert short_touches(T, _square((0.10, 0.13), (0.15, 0.75))) == []
    # a swing foot that touches 40 ms after its toe-off: a stumble, and the toe-off stays
    f = _square((0.10, 0.65), (0.69, 0.72))
    assert contact_from_force(T, f)[1] == pytest.approx([0.65], abs=2e-3)
    assert short_touches(T, f) == pytest.approx([0.69], abs=2e-3)


def test_crossings_at_one_instant_pair_in_their_order():
    # a sample exactly at 20 N, then below: an upward and a downward crossing at one time,
    # a touch of no length, which must not take the next span's toe-off for its own
    t = np.arange(8) * 0.05
    f = np.array([0.0, 20.0, 0.0, 0.0, 30.0, 30.0, 30.0, 0.0])
    strikes, offs = contact_from_force(t, f)
    assert len(strikes) == 1 and len(offs) == 1 and strikes[0] == pytest.approx(0.15 + 0.05 * 20 / 30)
    assert short_touches(t, f) == [0.05]


def test_a_swing_without_two_maxima_has_no_minimum_toe_clearance():
    t = np.linspace(0.0, 0.4, 401)
    arc = 0.05 * np.sin(np.pi * t / 0.4)  # one maximum: no mid-swing minimum
    assert math.isnan(minimum_toe_clearance(t, arc, 0.0, 0.4))


def test_symmetry_index_is_on_magnitudes():
    assert symmetry_index(0.6, 0.4) == pytest.approx(40.0)
    assert symmetry_index(-0.6, 0.4) == pytest.approx(40.0)
    assert symmetry_index(0.0, 0.0) == 0.0 and math.isnan(symmetry_index(float("nan"), 1.0))


def test_curves_over_the_gait_cycle_have_the_strides_mean_and_spread():
    # stride k of 1 s: 20 + k degrees × cos(2π φ); the cycle's points fall on the samples
    phase = T % 1.0
    amp = 20.0 + np.floor(T)
    cv = normalise_strides(T, amp * np.cos(2 * np.pi * phase), HS["intact"], [0.62, 1.62, 2.62])
    expect = np.cos(2 * np.pi * cv.pct / 100.0)
    assert cv.strides.shape == (3, 101)
    np.testing.assert_allclose(cv.mean[:-1], 21.0 * expect[:-1], atol=1e-9)
    np.testing.assert_allclose(cv.sd[:-1], np.abs(expect[:-1]), atol=1e-9)  # 20, 21, 22: SD 1
    assert cv.toe_off_pct == pytest.approx(62.0)


# ---------------------------------------------------------------------------------------
# the normative bands
# ---------------------------------------------------------------------------------------
def test_the_normative_table_is_speed_matched_and_agrees_with_textbook_knee_flexion():
    tab = load_table()
    assert "Schwartz" in tab["source"] and "10.1016/j.jbiomech.2008.03.015" in tab["source"]
    assert speed_class(0.17) == "very_slow" and speed_class(0.43) == "free" and speed_class(2.0) == "very_fast"
    assert dimensionless_speed(0.623, 0.85925, 9.81) == pytest.approx(0.623 / math.sqrt(9.81 * 0.85925))
    free = bands(0.43)
    k = free["knee"]
    assert k.pct.shape == (51,) and k.speed_class == "free"
    # Winter (1991): swing knee flexion peaks near 60-65 deg at about 70-75 % of the cycle
    i = int(np.argmax(k.mean))
    assert 55.0 <= k.mean[i] <= 70.0 and 66.0 <= k.pct[i] <= 80.0
    # toe-off near 60 % at free speed; later when slower (longer double support)
    assert free["knee"].foot_off_pct == pytest.approx(59.0)
    assert bands(0.17)["knee"].foot_off_pct > free["knee"].foot_off_pct
    # the thigh swings about ±20 deg about the vertical
    th = free["thigh"].mean
    assert 15.0 <= th.max() <= 35.0 and -25.0 <= th.min() <= -5.0


# ---------------------------------------------------------------------------------------
# the simulated walker
# ---------------------------------------------------------------------------------------
def _rollout(gait_samples: bool, n: int = 300, seed: int = 7):
    from amputee_gym.env import AmputeeWalkEnv

    env = AmputeeWalkEnv(action_mode="hip", slope_deg=2.25, gait_samples=gait_samples)
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    out = {"obs": [obs], "reward": [], "events": []}
    for _ in range(n):
        a = np.clip(env.nominal_action() + rng.uniform(-0.02, 0.02, 1), -1, 1).astype(np.float32)
        obs, r, term, trunc, info = env.step(a)
        out["obs"].append(obs)
        out["reward"].append(r)
        out["events"].append(info.get("events", []))
        if term:
            break
    return env, out


def test_sampling_every_solver_step_leaves_the_physics_bit_for_bit():
    env_on, on = _rollout(True)
    env_off, off = _rollout(False)
    np.testing.assert_array_equal(np.array(on["obs"]), np.array(off["obs"]))
    np.testing.assert_array_equal(np.array(on["reward"]), np.array(off["reward"]))
    assert on["events"] == off["events"]
    assert env_on.gait_report()["samples"] > 10 * len(on["reward"]) and env_off.gait_report()["samples"] == 0
    # the event measures are the same either way
    a, b = env_on.gait_report(), env_off.gait_report()
    assert a["strides"]["prosthetic"] >= 2
    for key in ("speed_m_s", "step_time_s", "step_length_m", "stance_time_s", "swing_time_s", "stumbles"):
        assert json.dumps(a[key]) == json.dumps(b[key]), key
    assert math.isfinite(a["min_toe_clearance_m"]["intact"]) and math.isnan(b["min_toe_clearance_m"]["intact"])


def test_sampled_actuator_work_agrees_with_the_energy_ledger():
    # one actuator (the hip): its positive work from the sampled rates, u (θ̇_socket −
    # θ̇_thigh), against the ledger's from the compiled power expression
    env, out = _rollout(True)
    w = env.gait.actuator_positive_work()["hip"]
    ledger = env.episode.positive_work
    assert ledger > 1.0
    assert w == pytest.approx(ledger, rel=2e-3)


def test_info_gait_comes_at_the_episode_end():
    import gymnasium as gym

    import amputee_gym  # noqa: F401

    env = gym.make("AmputeeWalk-v1", slope_deg=2.25, max_episode_steps=200)
    env.reset(seed=1000)
    for k in range(200):
        _, _, term, trunc, info = env.step(env.unwrapped.nominal_action())
        assert ("gait" in info) == (term or trunc), k
        if term or trunc:
            break
    assert trunc and not term
    rep = info["gait"]
    assert rep["sides"] == ["intact", "prosthetic"] and rep["strides"]["intact"] >= 1
    assert 0.5 < rep["speed_m_s"] < 0.7 and math.isfinite(rep["peak_knee_flexion_swing_deg"]["intact"])
    # on level ground the passive walker falls within about 2.5 s: the env's own report
    env = gym.make("AmputeeWalk-v1", slope_deg=0.0)
    env.reset(seed=1000)
    for k in range(400):
        _, _, term, trunc, info = env.step(env.unwrapped.nominal_action())
        assert ("gait" in info) == term, k
        if term:
            break
    assert term and info["gait"]["sides"] == ["intact", "prosthetic"] and "min_toe_clearance_m" in info["gait"]


def test_a_trunk_env_without_gait_samples_truncates_without_a_report():
    """``gait_samples=False`` keeps no gait record: a time-limit truncation of
    ``gym.make``'s env ends the episode without ``info["gait"]`` (and without an error)."""
    import gymnasium as gym

    import amputee_gym  # noqa: F401

    env = gym.make("AmputeeWalkTrunk-v1", action_mode="body_residual", gait_samples=False, max_episode_steps=5)
    env.reset(seed=0)
    for _ in range(5):
        _, _, term, trunc, info = env.step(np.zeros(4, dtype=np.float32))
    assert trunc and not term and "gait" not in info


def test_the_env_passive_gait_has_the_passive_tables_steps():
    """The env's gait lab on the passive gait at 2.25° (1 ms steps, no reset noise)
    against ``amputee-gym passive``'s step table (walkers/gait.py): a clinical step of
    the intact side is the table's step in prosthetic stance (it ends with the intact
    heel strike), and the other way round."""
    from amputee_gym.env import AmputeeWalkEnv
    from amputee_gym.walkers.gait import walk
    from amputee_gym.solver import Settings, Simulator

    env = AmputeeWalkEnv(slope_deg=None, reset_noise_scale=0.0, sim_dt=1e-3)
    env.reset(seed=0)
    sim = Simulator(env.cs, Settings(dt=1e-3))
    sim.reset(env.sim.state)  # the CLI's start: the model's placed state on its slope
    table = walk(sim, n_steps=8).steps
    for _ in range(int(round(table[-1].t_end / env.control_dt)) - 2):  # to just before the last strike
        env.step(env.nominal_action())
    rep = env.gait_report()
    by = {leg: [s for s in table[1:] if s.stance == leg] for leg in ("sound", "prosthetic")}
    # the env steps with the compiled runs, the table's walk with the Python step: the
    # paths agree to ~3e-4 relative (the step's forces after an impact are summed apart)
    for side, stance in (("intact", "prosthetic"), ("prosthetic", "sound")):
        assert rep["step_time_s"][side] == pytest.approx(np.mean([s.step_time_s for s in by[stance]]), rel=1e-3)
        assert rep["step_length_m"][side] == pytest.approx(np.mean([s.step_length_m for s in by[stance]]), rel=1e-3)


def test_the_walks_own_events_give_the_passive_table_exactly():
    from amputee_gym.gait_lab import WalkerGaitTracker
    from amputee_gym.model.loader import load_model
    from amputee_gym.solver import Settings, Simulator
    from amputee_gym.walkers.gait import gait_summary, walk

    model = load_model("amputee_walker")
    sim = Simulator(model, Settings(dt=1e-3))
    sim.reset(slope=model.slope)
    tracker = WalkerGaitTracker(sim, samples=False)
    tracker.reset_streams(sim.state, model.slope)
    res = walk(sim, n_steps=6)
    tracker.on_events(sim.events)
    rep = tracker.report()
    summ = gait_summary(sim, res, model.slope)
    # the table's first step starts at the walk's start, not at a heel strike: the
    # gait lab counts from the first strike
    for side, stance in (("intact", "prosthetic"), ("prosthetic", "sound")):
        steps = [s for s in summ["steps"][1:] if s["stance"] == stance]
        assert rep["step_time_s"][side] == pytest.approx(np.mean([s["step_time_s"] for s in steps]), rel=1e-12)
        assert rep["step_length_m"][side] == pytest.approx(np.mean([s["step_length_m"] for s in steps]), rel=1e-12)
    # the report's step-time SI (intact − prosthetic steps) has the table's (sound −
    # prosthetic stance) sign turned: an intact step is a step in prosthetic stance
    assert rep["step_time_s"]["si_pct"] == pytest.approx(-summ["asymmetry"]["step_time"], rel=2e-2)


@pytest.mark.slow
def test_evaluate_plots_the_gait_cycle_and_reports_the_gait_lab(tmp_path):
    out = tmp_path / "res.json"
    r = subprocess.run([sys.executable, str(ROOT / "train" / "evaluate.py"), "passive", "--slope", "2.25",
                        "--episodes", "2", "--seconds", "6", "--plots", str(tmp_path / "plots"), "--json", str(out)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "gait lab: passive" in r.stdout and "minimum toe clearance [mm]" in r.stdout
    from PIL import Image

    img = Image.open(tmp_path / "plots" / "gait_cycle.png")
    assert img.size == (720, 504)
    curves = json.loads((tmp_path / "plots" / "gait_cycle.json").read_text())
    assert curves["normative"]["knee"]["speed_class"] == "very_slow"
    assert len(curves["curves"]["prosthetic"]["knee"]["mean_deg"]) == 101
    res = json.loads(out.read_text())
    g = res["summary"]["gait"]
    assert g["strides"]["intact"] >= 2 and g["step_time_s"]["si_pct"] > 10  # the intact steps are the longer
    assert all("gait" in e for e in res["episodes"])
