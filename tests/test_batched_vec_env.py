"""BatchedVecEnv against stable-baselines3's own DummyVecEnv (same semantics, same bits),
on rough ground drawn per episode, and its refusals. The recorded reference runs are
reproduced through it in tests/test_reference_runs.py."""

import multiprocessing as mp

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from amputee_gym.env.batched_vec_env import BatchedVecEnv


def _trunk(rank):
    def fn():
        import amputee_gym  # noqa: F401

        # rough ground drawn anew at each reset: a job run on a thread with another env's
        # terrain bound would step on the wrong ground
        env = gym.make("AmputeeWalkTrunk-v0", action_mode="body",
                       terrain={"kind": "rough", "rms_m": [0.005, 0.03], "correlation_m": [0.1, 0.5]}).unwrapped
        return Monitor(gym.wrappers.TimeLimit(env, max_episode_steps=12 + 3 * rank))
    return fn


def _hip(rank):
    def fn():
        import amputee_gym  # noqa: F401

        return Monitor(gym.wrappers.TimeLimit(gym.make("AmputeeWalk-v0").unwrapped, max_episode_steps=15 + rank))
    return fn


def _same_steps(batched, dummy, n_steps, scale, seed=0):
    rng = np.random.default_rng(seed)
    resets = 0
    for _ in range(n_steps):
        a = rng.uniform(-scale, scale, (batched.num_envs, *batched.action_space.shape)).astype(np.float32)
        b, d = batched.step(a), dummy.step(a)
        np.testing.assert_array_equal(b[0], d[0])
        np.testing.assert_array_equal(b[1], d[1])
        np.testing.assert_array_equal(b[2], d[2])
        for ib, id_ in zip(b[3], d[3]):
            assert ib.keys() == id_.keys()
            if "terminal_observation" in ib:
                resets += 1
                np.testing.assert_array_equal(ib["terminal_observation"], id_["terminal_observation"])
                assert ib["TimeLimit.truncated"] == id_["TimeLimit.truncated"]
                assert ib["episode"]["r"] == id_["episode"]["r"]
    return resets


@pytest.mark.slow
@pytest.mark.parametrize("threads", [1, 3])
def test_trunk_walker_on_rough_ground_same_bits_as_dummy_vec_env(threads):
    fns = [_trunk(i) for i in range(4)]
    batched, dummy = BatchedVecEnv(fns, threads=threads), DummyVecEnv(fns)
    try:
        for v in (batched, dummy):
            v.seed(3)
        np.testing.assert_array_equal(batched.reset(), dummy.reset())
        assert _same_steps(batched, dummy, 40, 0.5) >= 4
        assert batched.batched_jobs >= 4 * 40 and batched.batch_calls >= 40
        heights = [e.unwrapped.terrain.height(np.array([1.0]))[0] for e in batched.envs]
        assert len(set(heights)) == 4  # four different grounds were in the batch
    finally:
        batched.close()
        dummy.close()


def test_default_env_same_bits_as_dummy_vec_env_with_auto_reset():
    fns = [_hip(i) for i in range(3)]
    batched, dummy = BatchedVecEnv(fns, threads=2), DummyVecEnv(fns)
    try:
        for v in (batched, dummy):
            v.seed(7)
        np.testing.assert_array_equal(batched.reset(), dummy.reset())
        assert _same_steps(batched, dummy, 20, 0.3) >= 3
        assert batched.get_attr("control_dt") == [0.02] * 3
    finally:
        batched.close()
        dummy.close()


def _child_steps(conn):
    v = BatchedVecEnv([_hip(0), _hip(1)], threads=2)
    v.reset()
    v.step(np.zeros((2, 1), dtype=np.float32))
    conn.send("ok")


def test_a_forked_child_starts_its_own_threads():
    # the parent's helper threads do not exist in a child after fork(): the child must
    # start its own rather than wait on the parent's
    v = BatchedVecEnv([_hip(0), _hip(1)], threads=2)
    try:
        v.reset()
        v.step(np.zeros((2, 1), dtype=np.float32))
        ctx = mp.get_context("fork")
        parent, child = ctx.Pipe()
        proc = ctx.Process(target=_child_steps, args=(child,))
        proc.start()
        assert parent.poll(60), "the forked child did not step within 60 s"
        assert parent.recv() == "ok"
        proc.join(10)
        assert proc.exitcode == 0
    finally:
        v.close()


@pytest.mark.parametrize("threads", [0, 65, 1.5, True, "2"])
def test_threads_must_be_a_whole_number_in_range(threads):
    with pytest.raises(ValueError, match="threads="):
        BatchedVecEnv([_hip(0)], threads=threads)


def test_a_wrapper_that_steps_several_times_is_refused_by_name():
    from amputee_gym.env.step_decisions import HeelStrikeDecisions

    def fn():
        import amputee_gym  # noqa: F401

        return HeelStrikeDecisions(gym.wrappers.TimeLimit(gym.make("AmputeeWalk-v0").unwrapped, 50))
    with pytest.raises(ValueError, match="env 0: the wrapper HeelStrikeDecisions"):
        BatchedVecEnv([fn])


def test_an_env_without_step_jobs_is_refused():
    with pytest.raises(ValueError, match="CartPoleEnv has no step_jobs"):
        BatchedVecEnv([lambda: gym.make("CartPole-v1")])


def test_empty_env_fns_are_refused():
    with pytest.raises(ValueError, match="env_fns is empty"):
        BatchedVecEnv([])


@pytest.mark.parametrize("mode", ["NextStep", "SameStep"])
def test_gymnasium_vector_env_same_bits_as_sync_vector_env(mode):
    from gymnasium.vector import SyncVectorEnv

    from amputee_gym.env.batched_vec_env import BatchedVectorEnv

    fns = [_hip(i) for i in range(3)]
    batched = BatchedVectorEnv(fns, threads=2, autoreset_mode=mode)
    sync = SyncVectorEnv(fns, autoreset_mode=mode)
    try:
        ob, _ = batched.reset(seed=5)
        os_, _ = sync.reset(seed=5)
        np.testing.assert_array_equal(ob, os_)
        rng = np.random.default_rng(1)
        ends = 0
        for _ in range(25):
            a = rng.uniform(-0.3, 0.3, (3, 1)).astype(np.float32)
            b, s = batched.step(a), sync.step(a)
            for x, y in zip(b[:4], s[:4]):
                np.testing.assert_array_equal(x, y)
            assert b[4].keys() == s[4].keys()
            if "final_obs" in s[4]:
                np.testing.assert_array_equal(b[4]["_final_obs"], s[4]["_final_obs"])
                for i in np.flatnonzero(s[4]["_final_obs"]):
                    np.testing.assert_array_equal(b[4]["final_obs"][i], s[4]["final_obs"][i])
            ends += int(np.sum(b[2] | b[3]))
        assert ends >= 3
    finally:
        batched.close()
        sync.close()
