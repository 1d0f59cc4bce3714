"""The Gymnasium environment AmputeeWalk-v1."""

import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import amputee_gym  # noqa: F401  (registers the environment)
from amputee_gym.env import ACTION_MODES, AmputeeWalkEnv
from amputee_gym.model import load_model
from amputee_gym.solver import Settings, Simulator
from amputee_gym.walkers import walk


@pytest.mark.parametrize("mode", ACTION_MODES)
def test_gymnasium_and_sb3_checkers_pass(mode):
    from gymnasium.utils.env_checker import check_env
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = AmputeeWalkEnv(action_mode=mode)
    check_env(env, skip_render_check=True)
    sb3_check_env(AmputeeWalkEnv(action_mode=mode), warn=False)


def test_make_with_and_without_import():
    env = gym.make("AmputeeWalk-v1")
    assert env.spec.max_episode_steps == 1000
    code = "import gymnasium as gym; e = gym.make('amputee_gym:AmputeeWalk-v1'); print(e.spec.id)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "AmputeeWalk-v1"


_ROLL = """
import sys, numpy as np, gymnasium as gym, amputee_gym
env = gym.make("AmputeeWalk-v1", action_mode="hip+damping")
obs, _ = env.reset(seed=123)
rng = np.random.default_rng(5)
out = [obs]
for _ in range(60):
    obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, 3).astype(np.float32))
    out.append(obs)
    if term or trunc:
        obs, _ = env.reset()
sys.stdout.write(np.array(out).tobytes().hex())
"""


@pytest.mark.slow
def test_same_seed_and_actions_are_bitwise_identical_also_in_another_process():
    runs = [subprocess.run([sys.executable, "-c", _ROLL], capture_output=True, text=True, check=True).stdout
            for _ in range(2)]
    local: dict = {}
    exec(_ROLL.replace("sys.stdout.write(", "result = ("), local)
    assert runs[0] == runs[1] == local["result"]


@pytest.mark.slow
def test_vectorised_envs_run():
    from stable_baselines3.common.vec_env import SubprocVecEnv

    venv = gym.make_vec("AmputeeWalk-v1", num_envs=2, vectorization_mode="async")
    venv.reset(seed=0)
    for _ in range(200):
        obs, r, term, trunc, info = venv.step(venv.action_space.sample())
    assert obs.shape == (2, 18) and np.all(np.isfinite(obs))
    venv.close()
    sb = SubprocVecEnv([lambda: AmputeeWalkEnv() for _ in range(2)])
    sb.reset()
    for _ in range(200):
        obs, r, done, info = sb.step(np.zeros((2, 1), dtype=np.float32))
    assert obs.shape == (2, 18)
    sb.close()


def _env_heel_strikes(mode, control="compiled"):
    env = AmputeeWalkEnv(action_mode=mode, slope_deg=2.25, reset_noise_scale=0.0, solver={"control": control})
    env.reset(seed=0)
    strikes = []
    a = env.nominal_action()
    assert a[0] == 0.0
    for _ in range(400):
        obs, r, term, trunc, info = env.step(a)
        strikes += [(t, name) for t, kind, name in info.get("events", ()) if kind == "heel_strike"]
        assert not term
    return strikes


def test_zero_torque_nominal_damping_reproduces_the_passive_gait_step_for_step():
    sim = Simulator(load_model("amputee_walker"), Settings(dt=AmputeeWalkEnv().sim.settings.dt))
    sim.reset()
    res = walk(sim, n_steps=10)
    ref = [(st.t_end, "sound" if st.stance == "prosthetic" else "prosthetic") for st in res.steps]
    # hip mode keeps the model's own damping: with the Python event logic the same
    # steps, bitwise; the compiled control step's saddle solves round differently from
    # LAPACK's: the same steps, heel strikes within 1e-9 s over the 7.7 s (the gap grows
    # by about 1e-11 s a step; test_reference_runs.py shows one ulp at a start moving
    # these walks as far)
    strikes = _env_heel_strikes("hip", control="python")[:10]
    assert strikes == ref
    strikes = _env_heel_strikes("hip")[:10]
    assert [n for _, n in strikes] == [n for _, n in ref]
    assert np.abs(np.array([t for t, _ in strikes]) - np.array([t for t, _ in ref])).max() < 1e-9
    # through the damping action the nominal value passes a float32 action (1e-7
    # relative): the same steps, heel strikes within 1e-7 s
    strikes = _env_heel_strikes("hip+damping")[:10]
    assert [n for _, n in strikes] == [n for _, n in ref]
    assert np.abs(np.array([t for t, _ in strikes]) - np.array([t for t, _ in ref])).max() < 1e-7


@pytest.mark.slow  # 2-4 s: out of the fast tier
def test_long_random_rollouts_stay_finite():
    rng = np.random.default_rng(0)
    total = 0
    for mode, slope in (("hip", (1.0, 4.0)), ("damping", 2.25), ("hip+damping", (0.0, 3.0))):
        env = AmputeeWalkEnv(action_mode=mode, slope_deg=slope, randomize={"hat_mass": 0.1, "damping": 0.3})
        obs, _ = env.reset(seed=int(rng.integers(1 << 30)))
        n = 0
        while n < 3334:
            obs, r, term, trunc, info = env.step(rng.uniform(-1, 1, env.action_space.shape).astype(np.float32))
            assert np.all(np.isfinite(obs)) and np.isfinite(r)
            n += 1
            if term or trunc:
                obs, _ = env.reset()
        total += n
    assert total >= 10_000


def test_energy_term_is_zero_without_work_and_grows_with_it():
    terms = {}
    for torque in (0.0, 0.3, 0.8):
        env = AmputeeWalkEnv(action_mode="hip+damping", slope_deg=2.25, reset_noise_scale=0.0)
        env.reset(seed=0)
        e = 0.0
        for _ in range(10):
            _, _, _, _, info = env.step(np.array([torque, -1.0, -1.0], dtype=np.float32))  # no damping
            e += info["reward_terms"]["energy"]
        terms[torque] = -e
    assert terms[0.0] == 0.0
    assert 0.0 < terms[0.3] < terms[0.8]


def test_state_round_trip_pickle_and_bad_actions():
    env = AmputeeWalkEnv(action_mode="hip")
    env.reset(seed=3)
    for _ in range(5):
        env.step(np.array([0.2], dtype=np.float32))
    snap = env.get_state()
    a = [env.step(np.array([0.1], dtype=np.float32))[0] for _ in range(5)]
    env.set_state(snap)
    b = [env.step(np.array([0.1], dtype=np.float32))[0] for _ in range(5)]
    assert np.array_equal(np.array(a), np.array(b))
    env.set_state(snap)
    clone = pickle.loads(pickle.dumps(env))
    c = [clone.step(np.array([0.1], dtype=np.float32))[0] for _ in range(5)]
    assert np.array_equal(np.array(a), np.array(c))
    with pytest.raises(ValueError, match="NaN or infinity"):
        env.step(np.array([np.nan], dtype=np.float32))
    with pytest.raises(ValueError, match="needs"):
        env.step(np.zeros(3, dtype=np.float32))


def test_reset_from_a_given_state_and_bad_reset_options():
    """``options={"state": s}`` starts the episode at ``s`` (here a state one step into
    the default start, with no reset noise), and the returned observation is its own;
    set_state returns the same observation for the same state."""
    env = AmputeeWalkEnv(action_mode="hip", slope_deg=0.0, reset_noise_scale=0.0)
    env.reset(seed=0)
    for _ in range(30):
        obs_ref = env.step(np.zeros(1, dtype=np.float32))[0]
    s = env.sim.state.copy()
    stance = [f for f in env.foot_names if f in s.active]
    assert len(stance) == 1
    obs, _ = env.reset(seed=1, options={"state": s})
    assert np.array_equal(env.sim.state.z, s.z) and np.allclose(env.sim.state.zd, s.zd, atol=1e-12)
    assert np.allclose(obs[:8], obs_ref[:8], atol=1e-12)  # the segments' angles and rates
    with pytest.raises(ValueError, match="'start'.*valid: 'state'"):
        env.reset(seed=0, options={"start": s})
    with pytest.raises(ValueError, match="give a simulator State"):
        env.reset(seed=0, options={"state": s.z})
    with pytest.raises(ValueError, match="single stance"):
        env.reset(seed=0, options={"state": env.sim.make_state(s.z, s.zd, s.p, frozenset())})


def test_bad_constructor_arguments_name_the_fault():
    with pytest.raises(ValueError, match="action_mode='legs'"):
        AmputeeWalkEnv(action_mode="legs")
    with pytest.raises(ValueError, match=r"no hydraulic \(O\) element"):
        AmputeeWalkEnv(model="compass_gait", action_mode="damping")
    with pytest.raises(ValueError, match="whole number"):
        AmputeeWalkEnv(control_dt=0.0155)


def test_rgb_array_render():
    env = AmputeeWalkEnv(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (320, 480, 3) and img.dtype == np.uint8
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 3  # not blank


def test_impact_term_charges_carnots_energy_loss_of_each_heel_strike():
    # independent of the simulator's own T- - T+: a plastic impact loses the kinetic energy
    # of the velocity jump (Carnot's theorem), 1/2 (Phi dz)^T diag(m) (Phi dz) in absolute
    # coordinates, with the pre- and post-impact velocities caught at the impact
    # (the spy sits on the Python event logic's impact; test_control_step.py checks
    # that the compiled one books the same losses)
    w = 2.0
    env = AmputeeWalkEnv(slope_deg=2.25, reset_noise_scale=0.0, reward_weights={"impact": w},
                         solver={"control": "python"})
    env.reset(seed=0)
    sim, cs = env.sim, env.cs
    caught = []
    impact = sim.impact

    def spy(s, new_active):
        z, zd_minus, p = s.z.copy(), s.zd.copy(), s.p.copy()
        out, loss = impact(s, new_active)
        dq = cs.phi_jacobian(z, p) @ (out.zd - zd_minus)
        caught.append(0.5 * float(dq @ (cs.masses * dq)))
        return out, loss

    sim.impact = spy
    weight = env.total_mass * env.model.gravity
    paid, expected = [], []
    for _ in range(120):
        n = len(caught)
        _, _, term, _, info = env.step(np.zeros(1, dtype=np.float32))
        assert not term
        paid.append(info["reward_terms"]["impact"])
        expected.append(-w * sum(caught[n:]) / (weight * env.control_dt))
    assert sum(1 for e in expected if e < 0) >= 2  # at least two heel strikes seen
    np.testing.assert_allclose(paid, expected, rtol=1e-6, atol=1e-12)
    with pytest.raises(ValueError, match=r"reward_weights\['impact'\] = -1.0"):
        AmputeeWalkEnv(reward_weights={"impact": -1.0})
    with pytest.raises(TypeError, match=r"'impact_loss_weight' is not an argument of AmputeeWalk-v1: the reward weights are reward_weights=\{'impact'"):
        AmputeeWalkEnv(impact_loss_weight=1.0)


def test_lead_term_pays_the_centre_of_mass_lead_over_the_stance_foot():
    # on level ground -M_g/(m g) is x_G - x_foot; the centre of mass is checked against
    # the compiled potential in tests/test_momentum.py
    from amputee_gym.walkers.momentum import centre_of_mass

    w = 3.0
    env = AmputeeWalkEnv(action_mode="hip", slope_deg=0.0, reset_noise_scale=0.0, reward_weights={"lead": w})
    env.reset(seed=0)
    sim, cs = env.sim, env.cs
    seen = 0
    for k in range(60):
        _, _, term, _, info = env.step(np.array([0.3 * np.sin(k / 5)], dtype=np.float32))
        s = sim.state
        pinned = [f for f in env.model.feet if f.name in s.active]
        if len(pinned) == 1:
            x_foot = cs.positions(s.z, s.p)[cs.index(pinned[0].node, "x")]
            assert abs(info["reward_terms"]["lead"] - w * (centre_of_mass(sim, s)[0] - x_foot)) < 1e-12
            seen += 1
        else:
            assert info["reward_terms"]["lead"] == 0.0
        if term:
            break
    assert seen >= 20
    with pytest.raises(ValueError, match=r"reward_weights\['lead'\] = -1.0"):
        AmputeeWalkEnv(reward_weights={"lead": -1.0})
    with pytest.raises(TypeError, match=r"'lead_reward_weight' is not an argument of AmputeeWalk-v1: the reward weights are reward_weights=\{'lead'"):
        AmputeeWalkEnv(lead_reward_weight=1.0)


def test_step_length_term_pays_the_square_of_the_geometric_step_length():
    # independent of the env's bookkeeping: the step length is read off the two feet's
    # positions in the simulator's state just after each heel strike
    w = 10.0
    env = AmputeeWalkEnv(slope_deg=2.25, reset_noise_scale=0.0, reward_weights={"step_length": w})
    env.reset(seed=0)
    sim, cs = env.sim, env.cs
    feet = {f.name: cs.index(f.node, "x") for f in env.model.feet}
    paid, expected = [], []
    for _ in range(120):
        n_ev = len(sim.events)
        _, _, term, _, info = env.step(np.zeros(1, dtype=np.float32))
        assert not term
        paid.append(info["reward_terms"]["step_length"])
        e = 0.0
        for ev in sim.events[n_ev:]:
            if ev.kind == "heel_strike":
                q = cs.aux(ev.state.z, ev.state.zd, ev.state.p)["q"]
                other = next(n for n in feet if n != ev.name)
                e += w * (q[feet[ev.name]] - q[feet[other]]) ** 2
        expected.append(e)
    assert sum(1 for e in expected if e > 0) >= 2  # at least two heel strikes seen
    np.testing.assert_allclose(paid, expected, rtol=1e-9, atol=1e-12)
    # the passive gait's steps are 0.470-0.486 m (docs/results.md), so each payment is w L^2 of those
    assert all(w * 0.46 ** 2 < e < w * 0.50 ** 2 for e in expected if e > 0)
    with pytest.raises(ValueError, match=r"reward_weights\['step_length'\] = -1.0"):
        AmputeeWalkEnv(reward_weights={"step_length": -1.0})
    with pytest.raises(TypeError, match=r"'step_length_reward_weight' is not an argument of AmputeeWalk-v1: the reward weights are reward_weights=\{'step_length'"):
        AmputeeWalkEnv(step_length_reward_weight=1.0)


def test_blas_is_limited_to_one_thread_unless_told_otherwise():
    from threadpoolctl import threadpool_info

    AmputeeWalkEnv()
    blas = [i for i in threadpool_info() if i["user_api"] == "blas"]
    assert blas and all(i["num_threads"] == 1 for i in blas)
    with pytest.raises(ValueError, match="blas_threads=0"):
        AmputeeWalkEnv(blas_threads=0)


def test_ground_reaction_is_an_array_per_foot_and_events_appear_when_they_happen():
    env = AmputeeWalkEnv(slope_deg=2.25, reset_noise_scale=0.0)
    env.reset(seed=0)
    m_g = env.total_mass * 9.81
    seen_events = 0
    for _ in range(60):
        _, _, _, _, info = env.step(np.zeros(1, dtype=np.float32))
        grf = info["ground_reaction_N"]
        assert grf.shape == (len(env.foot_names), 2)
        stance = [i for i, n in enumerate(env.foot_names) if n in env.sim.state.active]
        for i in range(len(env.foot_names)):
            if i not in stance:
                assert np.all(grf[i] == 0.0)
        # in single stance the normal force carries the body: between 0 and a few m g
        if len(stance) == 1:
            assert 0.0 < grf[stance[0], 1] < 3.0 * m_g
        seen_events += "events" in info
        if "events" in info:
            assert info["events"] and all(len(e) == 3 for e in info["events"])
    assert 0 < seen_events < 60


def test_action_noise_is_gaussian_of_its_std_and_reproducible():
    """``action_noise``: N(0, σ²) on each entry before the clip, from the env's generator."""
    env = AmputeeWalkEnv(action_mode="hip", slope_deg=0.0, action_noise=0.1, gait_samples=False)
    draws = []
    for seed in (3, 3):
        env.reset(seed=seed)
        got = []
        for _ in range(200):
            _, _, terminated, _, _ = env.step(np.zeros(1, dtype=np.float32))
            got.append(float(env.last_action[0]))
            if terminated:
                env.reset()
        draws.append(got)
    assert draws[0] == draws[1]  # the same seed, the same noise
    x = np.array(draws[0])
    assert abs(x.mean()) < 3 * 0.1 / np.sqrt(len(x))
    assert x.std() == pytest.approx(0.1, rel=0.15)  # 200 draws: the std's standard error is 5 %
    quiet = AmputeeWalkEnv(action_mode="hip", slope_deg=0.0, gait_samples=False)
    quiet.reset(seed=3)
    quiet.step(np.array([0.3], dtype=np.float32))
    assert quiet.last_action[0] == pytest.approx(0.3)
    for bad in (-0.1, 1.5, float("nan"), "0.1"):
        with pytest.raises(ValueError, match="action_noise="):
            AmputeeWalkEnv(action_noise=bad)
