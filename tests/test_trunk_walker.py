"""The trunk walker (amputee_walker_trunk) and AmputeeWalkTrunk-v1.

- quiet standing: the summed vertical ground reaction equals the body's weight, and the
  feet do not drift (Newton's law for a body at rest, and the stick friction);
- a passive collapse balances the energy ledger (E + losses − work constant);
- the env passes Gymnasium's and SB3's env checkers in every action mode, stays finite,
  round-trips its state and pickles, and seeds alike across processes.
The equations themselves are checked against MuJoCo in tests/test_trunk_walker_mujoco.py.
"""

from __future__ import annotations

import json
import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import amputee_gym  # noqa: F401  (registers the envs)
from amputee_gym.env.excitations import EXCITATION_MODES, EXCITATION_RESIDUAL_MODES
from amputee_gym.env.muscles import TRUNK_ACTION_MODES
from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

CONTACTS = ("heel_sound", "ball_sound", "heel_prosthetic", "ball_prosthetic")


def test_quiet_standing_carries_the_body_weight_without_drift():
    """``hips_targets`` with its nominal action: the hips' PD targets at standing, the
    sound knee held, the sound ankle held by its balance element (the shank's angle
    against the world). 10 s: the summed vertical ground reaction equals the weight, and
    the feet do not drift."""
    env = AmputeeWalkTrunkEnv(action_mode="hips_targets", reset_noise_scale=0.0)
    env.reset(seed=0)
    cs = env.cs
    feet = [cs.index(cs.model.element(c).nodes[0], "x") for c in CONTACTS]
    a0 = env.nominal_action()
    for _ in range(50):  # 1 s: settle onto the contacts
        env.step(a0)
    x0 = env.sim.aux()["q"][feet].copy()
    for _ in range(450):
        _, _, term, _, _ = env.step(a0)
        assert not term
    a = env.sim.aux()
    weight = env.total_mass * 9.81
    grf_y = sum(cs.output(a, f"{c}.grf_y") for c in CONTACTS)
    assert grf_y == pytest.approx(weight, rel=5e-3)
    assert np.abs(a["q"][feet] - x0).max() < 1e-3
    assert float(np.abs(a["qd"]).max()) < 1e-2  # at rest


def test_torque_modes_at_zero_torque_fall_and_joint_space_ankles_cannot_balance():
    """The nominal action of ``hips`` (zero hip torques) lets the trunk fold, as Walker2d's
    zero action does; ``body_targets``' ankle target is a joint angle, which cannot hold
    the body up on its compliant feet (physics.md §7): a policy must balance it."""
    for mode in ("hips", "body_targets"):
        env = AmputeeWalkTrunkEnv(action_mode=mode, reset_noise_scale=0.0)
        env.reset(seed=0)
        for _ in range(300):
            _, _, term, _, info = env.step(env.nominal_action())
            if term:
                break
        assert term and "HAT angle" in info["termination"], mode


def test_a_passive_collapse_balances_the_energy_ledger():
    """No muscle acts: the walker folds onto the ground. Until a node other than the
    feet's reaches it, E(t) − E(0) + losses − work stays within 1 % of the losses."""
    env = AmputeeWalkTrunkEnv(action_mode="body", reset_noise_scale=0.0, terminate_when_unhealthy=False,
                              sim_dt=5e-4, control_dt=0.01)
    env.reset(seed=0)
    sim = env.sim
    zero = np.zeros(env.action_space.shape, dtype=np.float32)
    worst, lost = 0.0, 0.0
    for _ in range(400):
        env.step(zero)
        if env.nodes_on_ground():
            break
        lost = sim.state.energy.losses
        worst = max(worst, abs(sim.energy_balance_error()))
    else:
        pytest.fail("the walker did not reach the ground")
    assert lost > 5.0  # a real collapse, joules lost in the contacts and stops
    assert worst < 0.01 * lost


@pytest.mark.parametrize("mode", sorted(TRUNK_ACTION_MODES))
def test_env_checkers_pass_in_every_action_mode(mode):
    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    model = "amputee_walker_muscle" if mode in EXCITATION_MODES + EXCITATION_RESIDUAL_MODES else "amputee_walker_trunk"
    env = AmputeeWalkTrunkEnv(action_mode=mode, model=model)
    gym_check(env, skip_render_check=True)
    sb3_check(AmputeeWalkTrunkEnv(action_mode=mode, model=model), warn=True)
    assert env.action_space.shape == (env.actions.size,)
    assert len(env.observation_names) == env.observation_space.shape[0]


def test_the_observation_reads_standing():
    env = AmputeeWalkTrunkEnv(reset_noise_scale=0.0)
    obs, _ = env.reset(seed=0)
    o = dict(zip(env.observation_names, obs))
    for j in ("hip_sound", "hip_prosthetic", "knee_sound", "ankle_sound", "ankle_prosthetic", "knee_prosthetic"):
        assert o[f"angle.{j}"] == pytest.approx(0.0, abs=1e-9)  # angles from standing
    assert all(o[f"contact.{c}"] == 1.0 for c in CONTACTS)  # placed 5 mm into the ground
    assert o["hip_height"] == pytest.approx(env.sim.aux()["q"][env.cs.index("hb", "y")], abs=1e-12)
    assert o["ground_slope"] == 0.0


@pytest.mark.slow
def test_ten_thousand_random_steps_stay_finite():
    env = gym.make("AmputeeWalkTrunk-v1", action_mode="body+damping")
    obs, _ = env.reset(seed=1)
    env.action_space.seed(1)
    for _ in range(10_000):
        obs, r, term, trunc, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and np.isfinite(r)
        if term or trunc:
            obs, _ = env.reset()


def test_state_round_trip_and_pickling_replay_exactly():
    env = AmputeeWalkTrunkEnv(action_mode="body")
    env.reset(seed=3)
    rng = np.random.default_rng(3)
    for _ in range(5):
        env.step(rng.uniform(-0.3, 0.3, 4).astype(np.float32))
    saved = env.get_state()
    blob = pickle.dumps(env)
    acts = rng.uniform(-0.3, 0.3, (10, 4)).astype(np.float32)
    ref = [env.step(a)[0] for a in acts]
    env.set_state(saved)
    again = [env.step(a)[0] for a in acts]
    clone = pickle.loads(blob)
    cloned = [clone.step(a)[0] for a in acts]
    for a, b, c in zip(ref, again, cloned):
        assert np.array_equal(a, b) and np.array_equal(a, c)


@pytest.mark.slow
def test_seeding_is_deterministic_across_processes():
    code = ("import json, numpy as np, gymnasium as gym, amputee_gym; "
            "env = gym.make('AmputeeWalkTrunk-v1'); o, _ = env.reset(seed=11); env.action_space.seed(11); "
            "out = [env.step(env.action_space.sample())[0].tolist() for _ in range(5)]; "
            "print(json.dumps([o.tolist()] + out))")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
            for _ in range(2)]
    assert json.loads(runs[0]) == json.loads(runs[1])


def test_render_draws_the_walker_and_its_contact_forces():
    env = AmputeeWalkTrunkEnv(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.shape == (320, 480, 3) and img.dtype == np.uint8
    orange = np.all(img == np.array([220, 90, 0], dtype=np.uint8), axis=-1)
    assert orange.sum() > 20  # the four ground reaction arrows


def test_bad_arguments_name_themselves():
    for kw, frag in (({"action_mode": "legs"}, "action_mode"), ({"sim_dt": 0.02}, "sim_dt"),
                     ({"terrain": "bumpy"}, "terrain"), ({"healthy_hip_height": 2.0}, "healthy_hip_height"),
                     ({"terminate_when_unhealthy": "yes"}, "terminate_when_unhealthy"),
                     ({"reward_weights": {"lead": -1.0}}, "reward_weights")):
        with pytest.raises(ValueError, match=frag):
            AmputeeWalkTrunkEnv(**kw)
    env = AmputeeWalkTrunkEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="NaN"):
        env.step(np.array([0.0, np.nan, 0.0, 0.0]))


def test_the_upright_term_needs_a_trunk():
    with pytest.raises(ValueError, match="trunk_angle_rad"):
        gym.make("AmputeeWalk-v1", reward_weights={"upright": 1.0})
    env = AmputeeWalkTrunkEnv(reward_weights={"upright": 1.0, "forward": 0.0, "energy": 0.0, "alive": 0.0},
                              reset_noise_scale=0.0)
    env.reset(seed=0)
    _, r, *_ = env.step(env.nominal_action())
    assert r == pytest.approx(-env.trunk_angle_rad() ** 2, rel=1e-12)


def test_the_gait_lab_reads_the_contact_feet(tmp_path):
    """Swinging the hips in antiphase makes the feet leave and load the ground: each
    heel strike the report finds is a rise of that foot's sampled normal force through
    20 N, and the gait-cycle picture is drawn from the same record."""
    from amputee_gym.gait_lab.measures import TOE_OFF_FORCE_N
    from amputee_gym.gait_lab.plots import gait_cycle, gait_cycle_png

    env = AmputeeWalkTrunkEnv(action_mode="hips_targets", reset_noise_scale=0.0, terminate_when_unhealthy=False)
    env.reset(seed=0)
    for k in range(60):
        a = 0.6 * np.sin(2 * np.pi * k * env.control_dt / 0.8)
        env.step(np.array([0.2 + a, 0.2 - a], dtype=np.float32))
    rep = env.gait_report()
    t, ch = env.sim.samples.arrays()
    events = env.gait.events
    for side, leg in (("intact", "sound"), ("prosthetic", "prosthetic")):
        fn = sum(ch[f"{side}.fn{k}"] for k in range(len(env.contacts[leg])))
        for ts, _x in events[side].heel_strikes:
            i = int(np.searchsorted(t, ts))
            assert fn[i - 1] < TOE_OFF_FORCE_N <= fn[i]
        for ts in events[side].toe_offs:
            i = int(np.searchsorted(t, ts))
            assert fn[i - 1] >= TOE_OFF_FORCE_N > fn[i]
    assert sum(len(e.toe_offs) for e in events.values()) >= 1  # a foot left the ground
    assert set(rep["grf"]) >= {"peak_normal_force_N", "braking_impulse_Ns", "propulsive_impulse_Ns"}
    assert rep["samples"] == len(t)
    cycle = gait_cycle(env.gait, rep["speed_m_s"])
    assert set(cycle.curves) == {"intact", "prosthetic"}
    assert gait_cycle_png(cycle, tmp_path / "cycle.png").stat().st_size > 1000


def test_a_state_is_refused_by_an_env_built_otherwise():
    """set_state takes a state of an env built with the same arguments: a push, a
    sensing buffer, randomize draws or a terrain it has no place for is refused, naming it."""
    import dataclasses

    from amputee_gym.model.terrain import Terrain

    full = AmputeeWalkTrunkEnv(action_mode="damping", push=40.0, sensing={"latency_steps": 2},
                               randomize={"body_mass_kg": [70, 80]})
    full.reset(seed=0)
    state = full.get_state()
    bare = AmputeeWalkTrunkEnv(action_mode="damping")
    bare.reset(seed=0)
    # made under other arguments: refused naming the first, counting the others
    with pytest.raises(ValueError, match=r"made under sensing=\{'latency_steps': 2\}, this env has sensing=None "
                                         r"\(and 2 more: \['randomize', 'push'\]\)"):
        bare.set_state(state)
    # a state whose made_under was replaced by hand: its draws still have to fit
    state = dataclasses.replace(state, made_under=bare.get_state().made_under)
    for what in ("a push", "randomize draws", "a sensing buffer"):
        with pytest.raises(ValueError, match=f"set_state: the state has {what} and this env has none"):
            bare.set_state(state)
        state = dataclasses.replace(state, **{"a push": {"push": None}, "randomize draws": {"randomized": ()},
                                              "a sensing buffer": {"sensing": None}}[what])
    hilly = AmputeeWalkTrunkEnv(action_mode="damping", terrain=Terrain.slope(0.05, flat_until_m=0.5))
    hilly.reset(seed=0)
    with pytest.raises(ValueError, match="set_state: the state was made under terrain=None"):
        hilly.set_state(bare.get_state())
    with pytest.raises(ValueError, match="set_state: the state walks on another terrain than this env's"):
        hilly.set_state(dataclasses.replace(bare.get_state(), made_under=hilly.get_state().made_under))
    # arguments that do not shape a state may differ: the reward's weights
    other = AmputeeWalkTrunkEnv(action_mode="damping", reward_weights={"alive": 2.0})
    other.set_state(bare.get_state())
    assert state != full.get_state() and state == state  # states compare by identity
