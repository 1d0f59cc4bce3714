"""The muscle walker (amputee_walker_muscle) in AmputeeWalkTrunk-v1's excitations modes.

- each muscle's moment arm about each joint it spans, from the assembled model's
  kinematics, against Geyer & Herr's path law with Thatte & Geyer's numbers (their
  BodyMechParams.m, lines 114–164) scaled to the body, and its sign against anatomy;
- quiet standing on the muscles alone, under the standing feedback
  (amputee_gym/control/muscle_standing.py): 10 s, the feet drift under 1 mm and the
  vertical ground reaction equals the weight to 0.5 % (Newton's law for a body at rest);
  with the muscles at rest the same body falls;
- the observation's muscle entries, the metabolic reward term and the gait lab's
  metabolic cost of transport, against their definitions;
- 10 000 random steps stay finite (slow).
The env checkers run in tests/test_trunk_walker.py (every action mode).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import amputee_gym  # noqa: F401  (registers the envs)
from amputee_gym.control.muscle_standing import StandingFeedback
from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

import thatte_geyer as TG

MODEL = "amputee_walker_muscle"
#: the trunk walker against Geyer & Herr's body: leg 0.85925 m against 1.0 m
LAMBDA = 0.85925
#: Thatte & Geyer's paths (tests/thatte_geyer.py) on the sound leg, and the residual thigh's
#: hip muscles about the residual hip
PATHS = {**{f"{u}_sound": path for u, path in TG.PATHS.items()},
         **{f"{u}_residual": [("hip_residual", *TG.PATHS[u][0][1:])] for u in ("glu", "hfl", "ham")}}
#: the joint sensors (zero-strength P elements) and the sign that turns their angle
#: (θ_a − θ_b: the hips' and the knee's flexion, the ankle's dorsiflexion) into Thatte &
#: Geyer's (plantarflexion, flexion, extension)
SENSORS = {"ankle": ("ankle_sound_joint", -1), "knee": ("knee_sound_joint", +1), "hip": ("hip_sound_joint", -1),
           "hip_residual": ("hip_residual_joint", -1)}
#: what each muscle does at each joint by anatomy: the sign of dl/dφ in the sensors' own
#: angles (+: the muscle lengthens as the hip or knee flexes, or the ankle dorsiflexes)
ANATOMY = {"sol_sound": {"ankle": +1}, "ta_sound": {"ankle": -1}, "gas_sound": {"ankle": +1, "knee": -1},
           "vas_sound": {"knee": +1}, "ham_sound": {"hip": +1, "knee": -1}, "glu_sound": {"hip": +1},
           "hfl_sound": {"hip": -1}, "glu_residual": {"hip_residual": +1}, "hfl_residual": {"hip_residual": -1},
           "ham_residual": {"hip_residual": +1}}
#: the sound ankle's neutral: the foot flat under a vertical shank (the trunk walker's ankle limit's angle0)
FOOT_THETA = 1.133297
CONTACTS = ("heel_sound", "ball_sound", "heel_prosthetic", "ball_prosthetic")


@pytest.fixture(scope="module")
def env():
    return AmputeeWalkTrunkEnv(model=MODEL, action_mode="excitations", reset_noise_scale=0.0, gait_samples=False)


def _length_gradients(env) -> tuple[dict, dict]:
    """Each muscle's dl_MTU/dφ per joint sensor, from the kernel's lengthening speeds under
    random rates (a least-squares fit, exact for a path of the joint angles), and each
    sensor's angle at the standing start."""
    cs, s = env.cs, env.sim.state
    rng = np.random.default_rng(0)
    rates, speeds = [], []
    for _ in range(24):
        aux = cs.aux(s.z, rng.standard_normal(s.zd.shape), s.p)
        rates.append([cs.output(aux, f"{SENSORS[j][0]}.rate") for j in SENSORS])
        speeds.append([cs.output(aux, f"{m}.lengthening_speed") for m in PATHS])
    coef, *_ = np.linalg.lstsq(np.array(rates), np.array(speeds), rcond=None)
    aux = cs.aux(s.z, s.zd, s.p)
    angles = {j: cs.output(aux, f"{SENSORS[j][0]}.angle") for j in SENSORS}
    return {m: dict(zip(SENSORS, coef[:, k])) for k, m in enumerate(PATHS)}, angles


def test_moment_arms_are_geyers_paths_scaled_with_anatomys_signs(env):
    env.reset(seed=0)
    grads, angles = _length_gradients(env)
    thatte = _thatte_angles(angles)
    for muscle, path in PATHS.items():
        spanned = {j for j, *_ in path}
        for joint, r, phi_max, _ref, rho, sign in path:
            arm = rho * LAMBDA * r * (1.0 if phi_max is None else math.cos(thatte[joint] - math.radians(phi_max)))
            expected = SENSORS[joint][1] * sign * arm  # dl/dφ in the sensor's angle
            assert grads[muscle][joint] == pytest.approx(expected, rel=1e-4), (muscle, joint)  # the file rounds to 1e-6
            assert np.sign(grads[muscle][joint]) == ANATOMY[muscle][joint], (muscle, joint)
        for joint in set(SENSORS) - spanned:
            assert abs(grads[muscle][joint]) < 1e-9, (muscle, joint)  # it spans no other joint


def _thatte_angles(angles: dict) -> dict:
    """Thatte & Geyer's angles [rad] from the joint sensors' (see :data:`SENSORS`)."""
    return {"ankle": -(angles["ankle"] - FOOT_THETA), "knee": angles["knee"], "hip": -angles["hip"],
            "hip_residual": -angles["hip_residual"]}


def test_path_lengths_are_thatte_and_geyers_at_random_poses(env):
    """l_MTU at 30 random poses about standing (each joint ±0.5 rad) against Thatte & Geyer's
    Link formulas, l_opt + l_slack + Σ s ρ r [sin(φ − φ_max) − sin(φ_ref − φ_max)] (or
    s ρ r (φ − φ_ref) at the hip), scaled by λ."""
    env.reset(seed=0)
    cs, s = env.cs, env.sim.state
    rng = np.random.default_rng(1)
    for _ in range(30):
        z = s.z + rng.uniform(-0.5, 0.5, s.z.shape)
        aux = cs.aux(z, s.zd, s.p)
        T = _thatte_angles({j: cs.output(aux, f"{SENSORS[j][0]}.angle") for j in SENSORS})
        for muscle, path in PATHS.items():
            _, l_opt, l_slack = UNITS[muscle]
            length = TG.path_length(l_opt, l_slack, path, T)
            assert cs.output(aux, f"{muscle}.length") == pytest.approx(LAMBDA * length, abs=2e-6), muscle


#: Geyer & Herr's units (tests/thatte_geyer.py): F_max [N], l_opt, l_slack [m]; the residual
#: hamstring's lengths × 34.87/46
UNITS = {**{f"{u}_sound": v for u, v in TG.UNITS.items()}, "glu_residual": TG.UNITS["glu"],
         "hfl_residual": TG.UNITS["hfl"],
         "ham_residual": (TG.UNITS["ham"][0], TG.HAM_CUT * TG.UNITS["ham"][1], TG.HAM_CUT * TG.UNITS["ham"][2])}


def test_units_are_geyers_scaled_to_the_body(env):
    """Forces × 75/80 (the bodies' masses) / ρ (so that the torque on the moment arm ρ r is
    Geyer & Herr's r F), lengths × 0.859 (their legs'), activation τ 10 ms."""
    for el in env.model.elements:
        if el.MUSCLE:
            F, l_opt, l_slack = UNITS[el.name]
            rho = PATHS[el.name][0][4]
            assert el.max_isometric_force == pytest.approx(F * 75.0 / 80.0 / rho, rel=1e-6)
            assert el.optimal_fiber_length == pytest.approx(l_opt * LAMBDA, abs=1e-6)  # the file rounds to 1 µm
            assert el.tendon_slack_length == pytest.approx(l_slack * LAMBDA, abs=1e-6)
            assert el.tau == 0.01
    assert sorted(el.name for el in env.model.elements if el.MUSCLE) == sorted(UNITS)
    assert not any(el.TYPE == "P" and (el.tau_max or el.tau_min) for el in env.model.elements)  # no torque source


def test_the_model_file_is_its_builders():
    import importlib.util
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    spec = importlib.util.spec_from_file_location("build", root / "scripts" / "build_amputee_walker_muscle.py")
    build = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(build)
    assert build.build_text() == (root / "amputee_gym" / "models" / f"{MODEL}.yaml").read_text()


def _foot_x(env) -> np.ndarray:
    q = env.sim.aux()["q"]
    return np.array([q[env.cs.index(env.cs.model.element(c).nodes[0], "x")] for c in CONTACTS])


def _stand(env, policy, seed: int, seconds: float = 10.0) -> dict:
    obs, _ = env.reset(seed=seed)
    x0 = _foot_x(env)
    n = int(round(seconds / env.control_dt))
    fy = []
    for i in range(n):
        obs, _, terminated, _, _ = env.step(policy(obs, env))
        if terminated:
            return {"fell_at_s": (i + 1) * env.control_dt}
        if i >= n - int(round(1.0 / env.control_dt)):  # the last second
            fy.append(sum(f[1] for f in env.ground_reaction().values()))
    return {"drift_m": float(np.abs(_foot_x(env) - x0).max()), "grf_per_weight": float(np.mean(fy)) / env.weight_N}


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_the_muscle_walker_stands_10_s_on_its_muscles(seed):
    env = AmputeeWalkTrunkEnv(model=MODEL, action_mode="excitations", gait_samples=False)  # default start noise
    r = _stand(env, StandingFeedback(env), seed)
    assert "fell_at_s" not in r, r
    assert r["drift_m"] < 1e-3
    assert r["grf_per_weight"] == pytest.approx(1.0, abs=0.005)


def test_at_rest_its_muscles_do_not_hold_it(env):
    rest = np.full(env.action_space.shape, -1.0, dtype=np.float32)  # every excitation 0
    r = _stand(env, lambda obs, e: rest, 0)
    assert "fell_at_s" in r and r["fell_at_s"] < 5.0, r


def test_the_observation_ends_in_each_muscles_state(env):
    obs, _ = env.reset(seed=0)
    obs, *_ = env.step(np.zeros(env.action_space.shape, dtype=np.float32))  # every excitation 0.5
    p, aux = env.sim.state.p, env.sim.aux()
    o = dict(zip(env.observation_names, obs))
    for el in env.model.elements:
        if not el.MUSCLE:
            continue
        cs = env.cs
        assert o[f"muscle.{el.name}.activation"] == p[cs.param(f"{el.name}.activation")]
        assert p[cs.param(f"{el.name}.excitation")] == 0.5
        assert o[f"muscle.{el.name}.fiber_length"] == pytest.approx(
            p[cs.param(f"{el.name}.fiber_length")] / el.optimal_fiber_length, rel=1e-12)
        assert o[f"muscle.{el.name}.force"] == pytest.approx(
            cs.output(aux, f"{el.name}.tendon_force") / el.max_isometric_force, rel=1e-12)
        # one 20 ms step of τ = 10 ms from ~0 toward 0.5: a = 0.5 (1 − e^-2) from a₀ = 0.01
        a0 = el.activation
        assert o[f"muscle.{el.name}.activation"] == pytest.approx(0.5 + (a0 - 0.5) * math.exp(-2.0), rel=1e-9)


def test_the_metabolic_term_and_cost_of_transport_are_the_ledgers():
    env = AmputeeWalkTrunkEnv(model=MODEL, action_mode="excitations", gait_samples=True,
                              reward_weights={"forward": 0.0, "energy": 0.0, "alive": 0.0, "metabolic": 1.0})
    obs, _ = env.reset(seed=0)
    policy = StandingFeedback(env)
    e_start = env.sim.state.energy.metabolic
    total = 0.0
    for _ in range(25):
        e0 = env.sim.state.energy.metabolic
        obs, reward, _, _, info = env.step(policy(obs, env))
        spent = env.sim.state.energy.metabolic - e0
        assert spent > 0.0
        assert reward == pytest.approx(-spent / (env.control_dt * env.weight_N), rel=1e-12)
        assert info["metabolic_power_W"] == pytest.approx(spent / env.control_dt, rel=1e-12)
        total += spent
    assert info["metabolic_energy_J"] == pytest.approx(total, rel=1e-12)
    assert total == pytest.approx(env.sim.state.energy.metabolic - e_start, rel=1e-12)
    rep = env.gait_report()
    d = env.episode.distance
    assert rep["metabolic_energy_J"] == pytest.approx(total, rel=1e-12)
    assert rep["cost_of_transport_metabolic_J_kg_m"] == pytest.approx(total / (env.body_mass_kg * d), rel=1e-12)
    assert rep["cost_of_transport_metabolic"] == pytest.approx(
        total / (env.body_mass_kg * env.model.gravity * d), rel=1e-12)


def test_a_muscle_walker_refuses_the_torque_modes_and_a_torque_walker_the_excitations():
    with pytest.raises(ValueError, match="driven by its muscles; valid: .*excitations"):
        AmputeeWalkTrunkEnv(model=MODEL, action_mode="body")
    with pytest.raises(ValueError, match="has no muscle elements"):
        AmputeeWalkTrunkEnv(action_mode="excitations")
    with pytest.raises(ValueError, match=r"reward_weights\['metabolic'\]: model 'amputee_walker_trunk' has no muscles"):
        AmputeeWalkTrunkEnv(reward_weights={"metabolic": 1.0})


@pytest.mark.slow
def test_10000_random_steps_stay_finite():
    env = AmputeeWalkTrunkEnv(model=MODEL, action_mode="excitations+damping", gait_samples=False)
    env.action_space.seed(0)
    obs, _ = env.reset(seed=0)
    episodes = 1
    for _ in range(10_000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.all(np.isfinite(obs)) and math.isfinite(reward)
        assert info.get("termination") != "non-finite state"
        if terminated or truncated:
            obs, _ = env.reset()
            episodes += 1
    assert episodes > 1


def test_a_restored_episode_reports_its_whole_metabolic_energy():
    """After ``set_state`` in a fresh env the gait report counts the episode's metabolic
    energy from its start, as the distance it divides by does."""
    kw = {"model": MODEL, "action_mode": "excitations", "gait_samples": True}
    first, second = AmputeeWalkTrunkEnv(**kw), AmputeeWalkTrunkEnv(**kw)
    obs, _ = first.reset(seed=0)
    policy = StandingFeedback(first)
    for _ in range(10):
        obs, *_ = first.step(policy(obs, first))
    spent = first.episode.metabolic_energy
    second.reset(seed=1)
    obs = second.set_state(first.get_state())
    policy = StandingFeedback(second)
    for _ in range(5):
        obs, *_ = second.step(policy(obs, second))
    assert second.episode.metabolic_energy > spent > 0.0
    assert second.gait_report()["metabolic_energy_J"] == pytest.approx(second.episode.metabolic_energy, rel=1e-12)
