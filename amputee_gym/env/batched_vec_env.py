"""A stable-baselines3 VecEnv that makes all its envs' compiled control steps in one call.

Each env's step is a generator of ``control_run`` calls (``step_jobs``,
:mod:`amputee_gym.env.job_stepping`). :class:`BatchedVecEnv` starts every env's step,
collects the calls they wait on, and makes them together in one
``control_step.c::control_run_batch`` call, which releases the GIL and spreads them over
``threads`` C threads; it sends each env its call's result and repeats until every step
has finished (a step makes one call, or a few where heel strikes or Python's event logic
intervene). The envs' Python (actions, observations, rewards, infos) runs serially in
this process, between the batched calls; only their compiled work overlaps.

Semantics are SB3's ``DummyVecEnv``'s: auto-reset with ``terminal_observation`` and
``TimeLimit.truncated`` in the info, seeds and options passed on at reset. The
trajectories are those of the same envs stepped one by one, bit for bit (each call's
arithmetic does not depend on the thread that makes it).

The envs may be wrapped by wrappers that call the inner ``step`` once with the action
they are given, or transform it (gymnasium's ``ActionWrapper``); anything else (a
wrapper that steps the env several times per step, say) is refused at construction.
Envs whose simulator the compiled control step does not cover step in Python, as they
would alone.

Requires stable-baselines3 (the ``train`` extra).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from .job_stepping import JobStepping

#: words per job row of control_run_batch (control_step.c's CT_JOBW)
JOB_WORDS = 14
#: the most threads control_run_batch starts (control_step.c's CT_MAXTHREADS)
MAX_THREADS = 64


def _pass_through_wrappers() -> tuple[type, ...]:
    """Library wrapper classes whose ``step`` calls the inner ``step`` once with its own
    action. A wrapper of this project says so itself, with a class attribute
    ``steps_inner_once = True`` in the class that defines its ``step``."""
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, RecordEpisodeStatistics, TimeLimit
    from stable_baselines3.common.monitor import Monitor

    return (TimeLimit, OrderEnforcing, PassiveEnvChecker, RecordEpisodeStatistics, Monitor, gym.ObservationWrapper,
            gym.RewardWrapper)


def _action_chain(env: gym.Env, allowed: tuple[type, ...], index: int) -> list[gym.ActionWrapper]:
    """The action wrappers between ``env`` and its unwrapped env, outermost first; a
    ValueError naming the first wrapper that is neither an action wrapper nor one of
    ``allowed``."""
    chain = []
    e = env
    while isinstance(e, gym.Wrapper):
        if isinstance(e, gym.ActionWrapper):
            chain.append(e)
        elif type(e).step not in {c.step for c in allowed} and not vars(type(e)).get("steps_inner_once", False):
            raise ValueError(
                f"env {index}: the wrapper {type(e).__name__} may step its env other than once per step with the "
                f"action it is given, which BatchedVecEnv cannot batch; wrappers it takes: action wrappers and "
                f"{', '.join(sorted(c.__name__ for c in allowed))}, or a wrapper whose class sets steps_inner_once = True "
                f"(or use DummyVecEnv)")
        e = e.env
    if not isinstance(e, JobStepping):
        raise ValueError(f"env {index}: {type(e).__name__} has no step_jobs() to batch; BatchedVecEnv steps "
                         "AmputeeWalk-v0 and AmputeeWalkTrunk-v0 (or use DummyVecEnv)")
    return chain


def step_together(envs: list, actions: list, threads: int = 1, jobs: np.ndarray | None = None,
                  counts: list[int] | None = None) -> list[tuple]:
    """One ``step(action)`` of each unwrapped env (AmputeeWalk-v0 or -Trunk-v0), their
    compiled control steps made together: every round, the ``control_run`` calls that
    the envs wait on go in one ``control_run_batch`` call per compiled model, on
    ``threads`` C threads. Returns each env's ``(obs, reward, terminated, truncated,
    info)``, as its own ``step`` would. ``jobs``: a scratch array of at least
    ``len(envs)`` rows of :data:`JOB_WORDS` int64 words; ``counts``: [batched calls,
    jobs], incremented."""
    if jobs is None:
        jobs = np.zeros((len(envs), JOB_WORDS), dtype=np.int64)
    ptr = jobs.ctypes.data
    gens, results = {}, [None] * len(envs)
    waiting: list[tuple[int, Any]] = []
    try:
        for i, (env, a) in enumerate(zip(envs, actions)):
            g = gens[i] = env.step_jobs(a)
            try:
                waiting.append((i, next(g)))
            except StopIteration as stop:
                results[i] = stop.value
        while waiting:
            by_lib: dict[int, list[tuple[int, Any]]] = {}
            for i, job in waiting:  # one batched call per compiled model (its own control_run)
                by_lib.setdefault(job[0].control_batch_addr, []).append((i, job))
            waiting = []
            for group in by_lib.values():
                rows = jobs[:len(group)]
                for k, (_i, (cs, args)) in enumerate(group):
                    rows[k, :12] = args
                    rows[k, 12] = cs.terrain_ptr
                group[0][1][0].control_batch_fn(len(group), ptr, int(threads))
                if counts is not None:
                    counts[0] += 1
                    counts[1] += len(group)
                reasons = rows[:, 13].tolist()
                for k, (i, _job) in enumerate(group):
                    try:
                        waiting.append((i, gens[i].send(int(reasons[k]))))
                    except StopIteration as stop:
                        results[i] = stop.value
    except BaseException:
        for g in gens.values():
            g.close()
        raise
    return results


class BatchedVecEnv(DummyVecEnv):
    """``len(env_fns)`` envs in this process, their compiled control steps made in one
    GIL-free call per round on ``threads`` C threads (1: in this thread alone).

    ``env_fns`` as DummyVecEnv's: constructors of the envs, wrapped or not."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], threads: int = 1):
        if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) \
                or not 1 <= int(threads) <= MAX_THREADS:
            raise ValueError(f"threads={threads!r}: give a whole number of C threads from 1 to {MAX_THREADS}")
        if not env_fns:
            raise ValueError("env_fns is empty; give at least one environment constructor")
        super().__init__(env_fns)
        self.threads = int(threads)
        allowed = _pass_through_wrappers()
        try:
            self._actions_through = [_action_chain(e, allowed, i) for i, e in enumerate(self.envs)]
        except ValueError:
            self.close()
            raise
        self._raw: list[Any] = [e.unwrapped for e in self.envs]
        self._jobs = np.zeros((self.num_envs, JOB_WORDS), dtype=np.int64)
        self._counts = [0, 0]

    def _inner_action(self, i: int, action: Any) -> Any:
        for w in self._actions_through[i]:
            action = w.action(action)
        return action

    def _batched_physics(self) -> None:
        """Run every env's step up to its result, the compiled calls made together, and
        leave each result with its env."""
        actions = [self._inner_action(i, self.actions[i]) for i in range(self.num_envs)]
        results = step_together(self._raw, actions, self.threads, self._jobs, self._counts)
        for raw, res in zip(self._raw, results):
            raw.take_ready_step(res)

    @property
    def batch_calls(self) -> int:
        """Batched compiled calls made so far."""
        return self._counts[0]

    @property
    def batched_jobs(self) -> int:
        """``control_run`` calls those batched calls carried."""
        return self._counts[1]

    def step_wait(self) -> VecEnvStepReturn:
        self._batched_physics()
        for i in range(self.num_envs):
            obs, self.buf_rews[i], terminated, truncated, self.buf_infos[i] = self.envs[i].step(self.actions[i])
            if self._raw[i]._ready_step is not None:
                raise RuntimeError(f"env {i}'s wrappers did not step it: BatchedVecEnv needs each wrapper to call "
                                   "the inner step() once per step")
            self.buf_dones[i] = terminated or truncated
            self.buf_infos[i]["TimeLimit.truncated"] = truncated and not terminated
            if self.buf_dones[i]:
                self.buf_infos[i]["terminal_observation"] = obs
                obs, self.reset_infos[i] = self.envs[i].reset()
            self._save_obs(i, obs)
        # each step's info is a fresh dict from its env: a list copy suffices
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos)
