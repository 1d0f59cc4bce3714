"""The envs' typed argument records (amputee_gym/env/config.py): the constructors take
exactly their fields, a training config's env is checked through them when it is read,
base configs merge at any depth, and the docs' argument tables are theirs."""

from __future__ import annotations

import dataclasses
import inspect
from pathlib import Path

import pytest

from amputee_gym.env import AmputeeWalkEnv, AmputeeWalkTrunkEnv
from amputee_gym.env.config import ENV_CONFIGS, argument_table, check_env_arguments
from amputee_gym.training.run_config import ConfigError, check_config, load_config, merge_configs

ROOT = Path(__file__).resolve().parents[1]
CLASSES = {"AmputeeWalk-v1": AmputeeWalkEnv, "AmputeeWalkTrunk-v1": AmputeeWalkTrunkEnv}


@pytest.mark.parametrize("env_id", list(ENV_CONFIGS))
def test_the_constructor_takes_the_record_s_fields_in_order_with_its_defaults(env_id):
    params = [p for p in inspect.signature(CLASSES[env_id].__init__).parameters.values()
              if p.name != "self" and p.kind is not inspect.Parameter.VAR_KEYWORD]
    fields = dataclasses.fields(ENV_CONFIGS[env_id])
    assert [p.name for p in params] == [f.name for f in fields]
    for p, f in zip(params, fields):
        assert p.default == f.default, f"{env_id}.{f.name}: the constructor's default {p.default!r}, the record's " \
                                       f"{f.default!r}"
        assert f.metadata["doc"], f"{env_id}.{f.name} has no meaning in its record"


@pytest.mark.parametrize("env_id", list(ENV_CONFIGS))
def test_the_docs_argument_table_is_the_record_s(env_id):
    assert argument_table(env_id) in (ROOT / "docs" / "environments.md").read_text(), (
        f"docs/environments.md lacks {env_id}'s argument table; paste argument_table({env_id!r})")


def _cfg(**env):
    return {"name": "x", "env": env, "ppo": {}}


@pytest.mark.parametrize("env, message", [
    ({"slope": 2.0}, "env: unknown argument(s) ['slope'] of AmputeeWalk-v1; valid: model, action_mode, slope_deg"),
    ({"id": "AmputeeWalkTrunk-v1", "slope_deg": 2.0}, "unknown argument(s) ['slope_deg'] of AmputeeWalkTrunk-v1"),
    ({"id": "AmputeeWalk-v7"}, "env.id: env id='AmputeeWalk-v7'; valid: ['AmputeeWalk-v1', 'AmputeeWalkTrunk-v1']"),
    ({"action_mode": "hips"}, "env.action_mode='hips'; valid: ('hip', 'damping', 'hip+damping')"),
    ({"reward_weights": {"forwrd": 1.0}}, "env.reward_weights: unknown term 'forwrd'"),
    ({"damping_bounds": [10, 5]}, "env.damping_bounds=[10, 5] must be two finite numbers with 0 <= low < high"),
    ({"control_dt": 0.021}, "env: control_dt=0.021 s must be a whole number of sim_dt=0.002 s steps"),
    ({"id": "AmputeeWalkTrunk-v1", "sim_dt": 0.008}, "sim_dt=0.008 s must lie in [1e-05, 0.005] s"),
    ({"id": "AmputeeWalkTrunk-v1", "target_speed_m_s": -1}, "env.target_speed_m_s=-1 must be a speed in (0, 5]"),
    ({"id": "AmputeeWalkTrunk-v1", "push": {"impulse_Ns": 40, "when": 3}}, "env.push={'impulse_Ns': 40, 'when': 3}: unknown keys ['when']"),
    ({"id": "AmputeeWalkTrunk-v1", "terrain": {"kind": "hills"}}, "env.terrain"),
    ({"id": "AmputeeWalkTrunk-v1", "observation": "eyes"}, "env.observation='eyes'; valid: ('full', 'knee_sensors')"),
    ({"id": "AmputeeWalkTrunk-v1", "action_mode": "damping", "residual_fraction": 0.2},
     "residual_fraction=0.2 applies to action_mode='body_residual' and the"),
    ({"id": "AmputeeWalkTrunk-v1", "reward_weights": {"speed_tracking": 1.0}},
     "reward_weights['speed_tracking'] needs a commanded speed"),
    ({"reward_weights": {"upright": 1.0}}, "reward_weights['upright']: this env has no trunk_angle_rad()"),
    ({"id": "AmputeeWalkTrunk-v1", "randomize": {"mass": [60, 80]}}, "unknown keys ['mass']; valid: ['body_mass_kg'"),
    ({"id": "AmputeeWalkTrunk-v1", "sensing": {"latency_steps": 2.0}}, "latency_steps must be a whole number"),
    ({"id": "AmputeeWalkTrunk-v1", "sensing": {"delay": 2}}, "unknown keys ['delay']; valid: noise_std, latency_steps"),
])
def test_a_config_s_env_is_checked_when_it_is_read(env, message):
    with pytest.raises(ConfigError) as exc:
        check_config(_cfg(**env))
    assert message in str(exc.value)


def test_eval_env_is_checked_over_env():
    with pytest.raises(ConfigError, match=r"eval_env\.slope_deg=\[3, 1\]: slopes must lie in \[-10, 10\] degrees"):
        check_config({**_cfg(slope_deg=2.0), "eval_env": {"slope_deg": [3, 1]}})


def test_every_shipped_training_config_reads():
    for path in sorted((ROOT / "configs" / "train").glob("*.yaml")):
        load_config(path)


def test_a_base_merges_at_any_depth_and_a_mapping_of_another_kind_replaces(tmp_path):
    base = {"env": {"reward_weights": {"forward": 1.0, "energy": 1.0, "alive": 0.5},
                    "terrain": {"kind": "rough", "rms_m": 0.02}}, "ppo": {"policy_kwargs": {"net_arch": [64, 64]}}}
    over = {"env": {"reward_weights": {"alive": 2.0}, "terrain": {"kind": "slope", "slope_deg": 3.0}},
            "ppo": {"policy_kwargs": {"log_std_init": -1.0}}}
    got = merge_configs(base, over)
    assert got["env"]["reward_weights"] == {"forward": 1.0, "energy": 1.0, "alive": 2.0}
    assert got["env"]["terrain"] == {"kind": "slope", "slope_deg": 3.0}
    assert got["ppo"]["policy_kwargs"] == {"net_arch": [64, 64], "log_std_init": -1.0}
    (tmp_path / "base.yaml").write_text("name: b\nenv: {reward_weights: {forward: 1.0, alive: 0.5}}\nppo: {}\n")
    (tmp_path / "run.yaml").write_text("base: base.yaml\nname: r\nenv: {reward_weights: {alive: 2.0}}\n")
    assert load_config(tmp_path / "run.yaml")["env"]["reward_weights"] == {"forward": 1.0, "alive": 2.0}


def test_a_sweep_may_set_the_trunk_walker_s_own_arguments():
    from amputee_gym.training.sweep import check_key

    check_key("env.target_speed_m_s", "AmputeeWalkTrunk-v1")
    check_key("env.push.impulse_Ns", "AmputeeWalkTrunk-v1")
    with pytest.raises(SystemExit, match="env.target_speed_m_s is not an argument of AmputeeWalk-v1"):
        check_key("env.target_speed_m_s")


def test_the_check_accepts_what_the_env_accepts():
    """Every default, given explicitly, passes the check, and builds the env."""
    for env_id, cls in ENV_CONFIGS.items():
        kwargs = {f.name: f.default for f in dataclasses.fields(cls)}
        assert check_env_arguments({"id": env_id, **kwargs}) == env_id
        CLASSES[env_id](**kwargs)


@pytest.mark.parametrize("env_id", list(ENV_CONFIGS))
def test_the_record_s_measures_are_the_env_s(env_id):
    """Each record names the measures its env has, which the config check uses to refuse
    a weight on a term that reads one the env lacks."""
    from amputee_gym.env.rewards import REWARD_TERMS

    reads = {r for t in REWARD_TERMS.values() for r in t.reads}
    have = {r for r in reads if callable(getattr(CLASSES[env_id], r, None))}
    assert set(ENV_CONFIGS[env_id].MEASURES) == have


def test_a_config_that_drops_a_base_weight_sets_it_to_zero():
    cfg = load_config(ROOT / "experiments" / "configs" / "trunk_damping_survival.yaml")
    assert cfg["env"]["reward_weights"] == {"forward": 0.2, "energy": 0.0, "alive": 1.0, "step_symmetry": 0.0}
