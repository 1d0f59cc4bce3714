"""One decision per walking step: the training wrapper and the evaluation's held policy."""

import gymnasium as gym
import numpy as np
import pytest

from amputee_gym.env import AmputeeWalkEnv
from amputee_gym.env.step_decisions import HeelStrikeDecisions, hold_until_heel_strike

KW = dict(action_mode="damping", slope_deg=2.25)


def _actions(n=200):
    return np.random.default_rng(4).uniform(-1, 1, size=(n, 2)).astype(np.float32)


def test_a_decision_lasts_from_heel_strike_to_heel_strike():
    """Against the raw env stepped by hand: each decision ends on the control step whose
    events hold a heel strike, and the rewards add up."""
    acts = _actions()
    wrapped = HeelStrikeDecisions(gym.wrappers.TimeLimit(AmputeeWalkEnv(**KW), max_episode_steps=300))
    raw = AmputeeWalkEnv(**KW)
    wrapped.reset(seed=11)
    raw.reset(seed=11)
    k, control = 0, 0
    while True:
        obs_w, r_w, term, trunc, info = wrapped.step(acts[k])
        total, n = 0.0, 0
        while True:
            obs_r, r, t_r, _, inf_r = raw.step(acts[k])
            total, n = total + r, n + 1
            control += 1
            if t_r or control == 300 or any(e[1] == "heel_strike" for e in inf_r.get("events", ())):
                break
        assert info["control_steps"] == n and r_w == pytest.approx(total, rel=1e-12, abs=1e-12)
        np.testing.assert_array_equal(obs_w, obs_r)
        k += 1
        if term or trunc:
            break
    assert control == 300 or term
    # one decision per step, and one for the stretch from the last strike to the end
    assert k == inf_r["heel_strikes"] + 1 and k >= 5


def test_the_held_policy_repeats_what_the_wrapper_holds():
    """The evaluation's control-rate held policy and the training wrapper give the same
    walk with the same sequence of decisions."""
    acts = _actions()
    calls = {"n": 0}

    def per_decision(obs, env):
        calls["n"] += 1
        return acts[calls["n"] - 1]

    raw = AmputeeWalkEnv(**KW)
    held = hold_until_heel_strike(per_decision)
    obs, _ = raw.reset(seed=3)
    for _ in range(250):
        obs, _, term, _, info_raw = raw.step(held(obs, raw))
        if term:
            break
    wrapped = HeelStrikeDecisions(gym.wrappers.TimeLimit(AmputeeWalkEnv(**KW), max_episode_steps=250))
    wrapped.reset(seed=3)
    k = 0
    while True:
        _, _, term, trunc, info = wrapped.step(acts[k])
        k += 1
        if term or trunc:
            break
    assert calls["n"] == k
    assert info["distance_m"] == info_raw["distance_m"] and info["heel_strikes"] == info_raw["heel_strikes"]
    # a new episode starts with a new decision
    obs, _ = raw.reset(seed=3)
    held(obs, raw)
    assert calls["n"] == k + 1


def test_mean_decisions_average_the_held_rewards():
    """heel_strike_mean: each decision's reward is the mean over its control steps (the
    sum wrapper's reward over its control_steps), on the same walk."""
    acts = _actions()
    envs = [HeelStrikeDecisions(gym.wrappers.TimeLimit(AmputeeWalkEnv(**KW), max_episode_steps=200), mean=m)
            for m in (False, True)]
    for e in envs:
        e.reset(seed=2)
    for k in range(6):
        (_, r_sum, t1, tr1, i1), (_, r_mean, t2, tr2, i2) = (e.step(acts[k]) for e in envs)
        assert i1["control_steps"] == i2["control_steps"] and (t1, tr1) == (t2, tr2)
        assert r_mean == pytest.approx(r_sum / i1["control_steps"], rel=1e-12)
        if t1 or tr1:
            break


def test_max_hold_is_checked():
    with pytest.raises(ValueError, match="max_hold"):
        HeelStrikeDecisions(AmputeeWalkEnv(**KW), max_hold=0)


# -- the hip swing controller -----------------------------------------------------------
from amputee_gym.env.step_decisions import SWING_PARAMS, HipSwingActions, swing_action  # noqa: E402


def _swing(target, kp=100.0, kd=10.0, push=0.0):
    vals = (target, kp, kd, push)
    return np.array([2 * (v - lo) / (hi - lo) - 1 for v, (_, lo, hi) in zip(vals, SWING_PARAMS)], dtype=np.float32)


def test_swing_torque_is_the_pd_law_on_the_swing_thigh():
    env = AmputeeWalkEnv(action_mode="hip", slope_deg=0.0)
    w = HipSwingActions(env)
    obs = np.zeros(env.observation_space.shape)
    i = env.obs_index
    obs[i("angle.thigh_sound")], obs[i("angle.socket")] = 0.10, -0.05  # [rad]
    obs[i("rate.thigh_sound")], obs[i("rate.socket")] = 0.3, 1.1  # [rad/s]
    obs[i("time_since_heel_strike")] = 0.3  # after the push
    obs[i("stance.sound")] = 1.0  # sound foot in stance: the prosthetic thigh swings, + torque drives it
    tau = 80.0 * (0.4 - (-0.05 - 0.10)) - 5.0 * (1.1 - 0.3)
    a = swing_action(_swing(0.4, 80.0, 5.0, 20.0), obs, w.swing, w.n_action)
    assert a[0] == pytest.approx(min(tau, 60.0) / 60.0, rel=1e-6)
    obs[i("stance.sound")], obs[i("stance.prosthetic")] = 0.0, 1.0  # the sound thigh swings, against +
    obs[i("time_since_heel_strike")] = 0.05  # the push is on
    tau = 30.0 * (0.4 - (0.10 + 0.05)) - 5.0 * (0.3 - 1.1) + 20.0
    a = swing_action(_swing(0.4, 30.0, 5.0, 20.0), obs, w.swing, w.n_action)
    assert a[0] == pytest.approx(-tau / 60.0, rel=1e-6)


def test_a_larger_swing_target_lands_the_foot_farther_ahead():
    """Foot placement: the first step's length grows with the target angle."""
    lengths = []
    for target in (0.2, 0.4, 0.6):
        w = HipSwingActions(AmputeeWalkEnv(action_mode="hip", slope_deg=2.25))
        w.reset(seed=0)
        for _ in range(80):
            _, _, term, _, info = w.step(_swing(target))
            if any(e[1] == "heel_strike" for e in info.get("events", ())) or term:
                break
        assert not term
        lengths.append(info["distance_m"])
    assert lengths[0] < lengths[1] < lengths[2]
    assert lengths[2] - lengths[0] > 0.08  # [m]


def test_swing_controller_needs_a_hip_torque():
    with pytest.raises(ValueError, match="hip torque"):
        HipSwingActions(AmputeeWalkEnv(action_mode="damping", slope_deg=2.25))
