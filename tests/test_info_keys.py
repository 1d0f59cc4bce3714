"""``info_keys``: a step builds only the per-step info it is asked for.

The full info (``info_keys=None``, the default) is the reference: its entries are pinned
by the recorded reference runs (tests/reference_runs.py). A restricted info is a subset of
it, key for key and value for value, on the same trajectory, and the keys of events and of
an episode's end come on their steps whatever is asked."""

from __future__ import annotations

import numpy as np
import pytest

from amputee_gym.env.amputee_walk import AmputeeWalkEnv
from amputee_gym.env.core import EVENT_INFO_KEYS, INFO_KEYS
from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv


def _walk(env, seed: int, steps: int, act_seed: int = 0):
    """The (obs, reward, terminated, info) of up to ``steps`` steps under seeded random
    actions, from a reset seeded ``seed``; it stops at the episode's end."""
    rng = np.random.default_rng(act_seed)
    env.reset(seed=seed)
    out = []
    for _ in range(steps):
        a = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        obs, r, term, _trunc, info = env.step(a)
        out.append((obs, r, term, info))
        if term:
            break
    return out


CASES = [
    (AmputeeWalkEnv, {"action_mode": "hip+damping"}, 7),
    (AmputeeWalkTrunkEnv, {"action_mode": "body"}, 3),
    (AmputeeWalkTrunkEnv, {"action_mode": "damping", "model": "amputee_walker_muscle"}, 5),
]


@pytest.mark.parametrize("make, kwargs, seed", CASES, ids=["walk-hip+damping", "trunk-body", "muscle-damping"])
@pytest.mark.parametrize("keys", [[], ["distance_m"], ["ground_reaction_N", "cost_of_transport", "reward_terms"]])
def test_a_restricted_info_is_the_full_infos_entries_on_the_same_trajectory(make, kwargs, seed, keys):
    full = _walk(make(gait_samples=True, **kwargs), seed, 120)
    part = _walk(make(gait_samples=True, info_keys=keys, **kwargs), seed, 120)
    assert len(full) == len(part)
    seen_events = False
    for (o1, r1, t1, i1), (o2, r2, t2, i2) in zip(full, part):
        assert np.array_equal(o1, o2) and r1 == r2 and t1 == t2
        expected = {k for k in i1 if k in keys or k in EVENT_INFO_KEYS}
        assert set(i2) == expected, (sorted(i2), sorted(expected))
        for k in expected:
            if isinstance(i1[k], np.ndarray):
                assert np.array_equal(i1[k], i2[k]), k
            elif k != "gait":
                assert i1[k] == i2[k], k
        seen_events |= "events" in i2
    assert seen_events, "the walk had no step with events: the test would not see them kept"
    if full[-1][2]:  # a fall: the reasons and the gait lab's report come on the last step
        assert {"termination", "gait"} <= set(part[-1][3])


def test_the_default_info_keeps_its_keys_and_their_order():
    """``info_keys=None`` builds the whole schema in the order the step always built it (the
    vector envs stack info arrays in the first info's key order): the schema's keys with
    ``cost_of_transport`` last (it comes once the hip has moved), then the task's extras."""
    order = ["reward_terms", "velocity_m_s", "actuator_power_W", "hydraulic_power_W", "distance_m",
             "positive_actuator_work_J", "hydraulic_work_J", "metabolic_power_W", "metabolic_energy_J", "steps",
             "heel_strikes", "ground_reaction_N", "time_s", "cost_of_transport"]
    assert set(order) == set(INFO_KEYS)
    for make, kwargs in ((AmputeeWalkEnv, {}), (AmputeeWalkTrunkEnv, {"action_mode": "damping"})):
        *_, info = _walk(make(gait_samples=False, **kwargs), 4, 60)[-1]
        assert [k for k in info if k not in EVENT_INFO_KEYS] == order + list(make.INFO_EXTRAS), make


def test_every_per_step_key_can_be_asked_for_alone():
    ref = _walk(AmputeeWalkTrunkEnv(gait_samples=False, action_mode="damping"), 11, 60)
    for key in INFO_KEYS:
        got = _walk(AmputeeWalkTrunkEnv(gait_samples=False, action_mode="damping", info_keys=[key]), 11, 60)
        want = [i[key] for *_, i in ref if key in i]
        assert want, key
        vals = [i[key] for *_, i in got if key in i]
        assert len(vals) == len(want) and all(np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b
                                              for a, b in zip(vals, want)), key


@pytest.mark.parametrize("make, keys, fragment", [
    (AmputeeWalkTrunkEnv, "distance_m", "info_keys='distance_m': give a list"),
    (AmputeeWalkTrunkEnv, ["distance"], "info_keys names 'distance', which is not one of its per-step keys"),
    (AmputeeWalkTrunkEnv, ["gait"], "it comes on the steps it concerns"),
    (AmputeeWalkTrunkEnv, ["knee_stop_events"], "AmputeeWalkTrunk-v1: info_keys names 'knee_stop_events'"),
    (AmputeeWalkEnv, [3], "info_keys names 3"),
])
def test_an_info_key_that_the_env_does_not_give_is_refused_naming_it(make, keys, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace("[", r"\[")):
        make(info_keys=keys)


def test_a_training_env_builds_the_monitors_keys_and_its_episode_record_has_them():
    from amputee_gym.training.ppo import TRAINING_INFO_KEYS, make_env_fn

    assert TRAINING_INFO_KEYS == ("distance_m",)
    env = make_env_fn({"id": "AmputeeWalkTrunk-v1", "action_mode": "damping", "gait_samples": False}, 60, 0, 0, None)()
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    for k in range(60):
        _o, _r, term, trunc, info = env.step(a)
        assert set(info) - {"distance_m", "run_steps", "TimeLimit.truncated", "episode", *EVENT_INFO_KEYS} == set(), \
            sorted(info)
        if term or trunc:
            break
    assert trunc and info["distance_m"] > 0.3  # 1.2 s of walking, which the monitor's episode record keeps
    assert info["episode"]["distance_m"] == info["distance_m"]
