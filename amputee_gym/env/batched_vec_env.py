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
``TimeLimit.truncated`` in the info, seeds and options passed on at reset.
:class:`BatchedVectorEnv` is the same for Gymnasium's vector API: a ``SyncVectorEnv``
with any of its autoreset modes (``NEXT_STEP`` by default). The
trajectories are those of the same envs stepped one by one, bit for bit (each call's
arithmetic does not depend on the thread that makes it).

The envs may be wrapped by wrappers that call the inner ``step`` once with the action
they are given, or transform it (gymnasium's ``ActionWrapper``, its ``action()`` called
once per step as without batching); anything else (a wrapper that steps the env several
times per step, say) is refused at construction.
Envs whose simulator the compiled control step does not cover step in Python, as they
would alone.

Requires stable-baselines3 (the ``train`` extra).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from contextlib import contextmanager
from copy import deepcopy
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv
from gymnasium.vector.utils import iterate
from stable_baselines3.common.vec_env import DummyVecEnv
from stable_baselines3.common.vec_env.base_vec_env import VecEnvStepReturn

from .job_stepping import JobStepping

#: words per job row of control_run_batch (control_step.c's CT_JOBW)
JOB_WORDS = 14
#: the most threads control_run_batch starts (control_step.c's CT_MAXTHREADS)
MAX_THREADS = 64


def _pass_through_wrappers() -> tuple[type, ...]:
    """Library wrapper classes whose ``step`` calls the inner ``step`` once with its own
    action (or, for the action wrappers, with ``action(its action)``). A wrapper of this
    project says so itself, with a class attribute ``steps_inner_once = True`` in the
    class that defines its ``step``."""
    from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, RecordEpisodeStatistics, TimeLimit
    from stable_baselines3.common.monitor import Monitor

    return (gym.Wrapper, gym.ActionWrapper, TimeLimit, OrderEnforcing, PassiveEnvChecker, RecordEpisodeStatistics,
            Monitor, gym.ObservationWrapper, gym.RewardWrapper)


def _step_owner(cls: type) -> type:
    """The class of ``cls``'s MRO that defines the ``step`` it uses."""
    return next(c for c in cls.__mro__ if "step" in vars(c))


def _action_chain(env: gym.Env, allowed: tuple[type, ...], index: int) -> list[gym.ActionWrapper]:
    """The action wrappers between ``env`` and its unwrapped env, outermost first; a
    ValueError naming the first wrapper whose ``step`` is not known to step the inner
    env once per step."""
    chain = []
    e = env
    while isinstance(e, gym.Wrapper):
        owner = _step_owner(type(e))
        if owner not in allowed and not vars(owner).get("steps_inner_once", False):
            raise ValueError(
                f"env {index}: the wrapper {type(e).__name__} may step its env other than once per step with the "
                f"action it is given, which a batched vector env cannot batch; wrappers it takes: those whose step "
                f"is that of {', '.join(sorted(c.__name__ for c in allowed))}, or a wrapper whose class sets "
                f"steps_inner_once = True (or use DummyVecEnv)")
        if isinstance(e, gym.ActionWrapper):
            chain.append(e)
        e = e.env
    if not isinstance(e, JobStepping):
        raise ValueError(f"env {index}: {type(e).__name__} has no step_jobs() to batch; a batched vector env steps "
                         "AmputeeWalk-v1 and AmputeeWalkTrunk-v1 (or use DummyVecEnv)")
    return chain


def step_together(envs: list, actions: list, threads: int = 1, jobs: np.ndarray | None = None,
                  counts: list[int] | None = None) -> list[tuple]:
    """One ``step(action)`` of each unwrapped env (AmputeeWalk-v1 or AmputeeWalkTrunk-v1), their
    compiled control steps made together: every round, the ``control_run`` calls that
    the envs wait on go in one ``control_run_batch`` call per compiled model, on
    ``threads`` C threads. Returns each env's ``(obs, reward, terminated, truncated,
    info)``, as its own ``step`` would. ``jobs``: a scratch array of at least
    ``len(envs)`` rows of :data:`JOB_WORDS` int64 words; ``counts``: [batched calls,
    jobs, the most threads a call ran on], updated."""
    threads = _check_threads(threads)
    if len(actions) != len(envs):
        raise ValueError(f"actions: {len(actions)} for {len(envs)} envs; give one action per env")
    if jobs is None:
        jobs = np.zeros((len(envs), JOB_WORDS), dtype=np.int64)
    elif not (isinstance(jobs, np.ndarray) and jobs.dtype == np.int64 and jobs.flags.c_contiguous
              and jobs.ndim == 2 and jobs.shape[0] >= len(envs) and jobs.shape[1] == JOB_WORDS):
        raise ValueError(f"jobs: give a C-contiguous int64 array of at least {len(envs)} rows of {JOB_WORDS} "
                         f"words, or None; got {getattr(jobs, 'dtype', type(jobs).__name__)} of shape "
                         f"{getattr(jobs, 'shape', None)}")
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
                cs0 = group[0][1][0]
                if cs0.control_batch_layout != (JOB_WORDS, MAX_THREADS):
                    raise RuntimeError(f"the compiled control_run_batch takes rows of {cs0.control_batch_layout[0]} "
                                       f"words and {cs0.control_batch_layout[1]} threads; this module writes "
                                       f"{JOB_WORDS} and {MAX_THREADS}: rebuild the model's cache entry")
                rows = jobs[:len(group)]
                for k, (_i, (cs, args)) in enumerate(group):
                    rows[k, :12] = args
                    rows[k, 12] = cs.terrain_ptr
                ran = cs0.control_batch_fn(len(group), ptr, int(threads))
                if counts is not None:
                    counts[0] += 1
                    counts[1] += len(group)
                    counts[2] = max(counts[2], ran)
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


def _check_threads(threads: Any) -> int:
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or not 1 <= int(threads) <= MAX_THREADS:
        raise ValueError(f"threads={threads!r}: give a whole number of C threads from 1 to {MAX_THREADS}")
    return int(threads)


class _Batching:
    """What both batched vector envs share: the envs' unwrapped forms, the action
    wrappers between, and the batched physics of a step.

    An action wrapper's ``action()`` runs once per step, in :meth:`_batched_physics`;
    while the wrappers' own ``step`` calls follow (:meth:`_wrappers_step`), it answers
    with the action it gave then, so that a wrapper with state in ``action()``
    (gymnasium's StickyAction) advances once per step, as with DummyVecEnv."""

    def _setup_batching(self, envs: list[gym.Env], threads: int) -> None:
        # one buffer holds every env's observation and one array their actions: the spaces'
        # shapes must agree (a wrapper may widen an action's bounds, as ClipAction does)
        spaces = [(e.observation_space, e.action_space.shape) for e in envs]
        for i, (obs, act) in enumerate(spaces[1:], 1):
            if obs != spaces[0][0] or act != spaces[0][1]:
                raise ValueError(f"env {i} ({type(envs[i].unwrapped).__name__}) has observation space {obs} and actions "
                                 f"of shape {act}; env 0 ({type(envs[0].unwrapped).__name__}) has {spaces[0][0]} and "
                                 f"{spaces[0][1]}: the envs of one vector env must share their spaces")
        allowed = _pass_through_wrappers()
        self._actions_through = [_action_chain(e, allowed, i) for i, e in enumerate(envs)]
        self._raw: list[Any] = [e.unwrapped for e in envs]
        self._jobs = np.zeros((len(envs), JOB_WORDS), dtype=np.int64)
        self._counts = [0, 0, 0]
        self._given: list[tuple[gym.ActionWrapper, Any]] = []
        self.threads = threads

    def _batched_physics(self, indices: list[int], actions: list) -> None:
        """Run the steps of envs ``indices`` under ``actions`` up to their results, the
        compiled calls made together, and leave each result with its env."""
        raw, inner = [], []
        self._given = []
        for i, a in zip(indices, actions):
            for w in self._actions_through[i]:
                a = w.action(a)
                self._given.append((w, a))
            raw.append(self._raw[i])
            inner.append(a)
        for env, res in zip(raw, step_together(raw, inner, self.threads, self._jobs, self._counts)):
            env.take_ready_step(res)

    @contextmanager
    def _wrappers_step(self):
        """The wrappers' ``step`` calls after :meth:`_batched_physics`: each action wrapper
        answers with the action it gave; results no env took are dropped on the way out
        (an exception in one env's wrappers leaves none behind for the next step)."""
        for w, a in self._given:
            w.action = lambda _action, _a=a: _a
        try:
            yield
        finally:
            for w, _a in self._given:
                w.__dict__.pop("action", None)
            self._given = []
            for env in self._raw:
                env.drop_ready_step()

    def _check_taken(self, i: int) -> None:
        if self._raw[i].ready_step_waiting:
            raise RuntimeError(f"env {i}'s wrappers did not step it: a batched vector env needs each wrapper to call "
                               "the inner step() once per step")

    @property
    def batch_calls(self) -> int:
        """Batched compiled calls made so far."""
        return self._counts[0]

    @property
    def batched_jobs(self) -> int:
        """``control_run`` calls those batched calls carried."""
        return self._counts[1]

    @property
    def threads_ran(self) -> int:
        """The most threads one batched call has run on (fewer than ``threads`` where a
        call had fewer jobs, or a thread could not start)."""
        return self._counts[2]


class BatchedVecEnv(_Batching, DummyVecEnv):
    """``len(env_fns)`` envs in this process, their compiled control steps made in one
    GIL-free call per round on ``threads`` C threads (1: in this thread alone).

    ``env_fns`` as DummyVecEnv's: constructors of the envs, wrapped or not."""

    def __init__(self, env_fns: list[Callable[[], gym.Env]], threads: int = 1):
        threads = _check_threads(threads)
        if not env_fns:
            raise ValueError("env_fns is empty; give at least one environment constructor")
        DummyVecEnv.__init__(self, env_fns)
        try:
            self._setup_batching(self.envs, threads)
        except ValueError:
            self.close()
            raise

    def step_wait(self) -> VecEnvStepReturn:
        self._batched_physics(list(range(self.num_envs)), list(self.actions))
        with self._wrappers_step():
            for i in range(self.num_envs):
                obs, self.buf_rews[i], terminated, truncated, self.buf_infos[i] = self.envs[i].step(self.actions[i])
                self._check_taken(i)
                self.buf_dones[i] = terminated or truncated
                self.buf_infos[i]["TimeLimit.truncated"] = truncated and not terminated
                if self.buf_dones[i]:
                    self.buf_infos[i]["terminal_observation"] = obs
                    obs, self.reset_infos[i] = self.envs[i].reset()
                self._save_obs(i, obs)
        return self._obs_from_buf(), np.copy(self.buf_rews), np.copy(self.buf_dones), deepcopy(self.buf_infos)


class BatchedVectorEnv(_Batching, SyncVectorEnv):
    """Gymnasium's ``SyncVectorEnv`` with its envs' compiled control steps made in one
    GIL-free call per round on ``threads`` C threads. Every ``autoreset_mode`` of
    SyncVectorEnv works as there (its default, ``NEXT_STEP``: an env that ended is reset
    by the next ``step`` call, which then does not step it)."""

    def __init__(self, env_fns: Sequence[Callable[[], gym.Env]], threads: int = 1, **kwargs: Any):
        threads = _check_threads(threads)
        if not env_fns:
            raise ValueError("env_fns is empty; give at least one environment constructor")
        SyncVectorEnv.__init__(self, env_fns, **kwargs)
        try:
            self._setup_batching(list(self.envs), threads)
        except ValueError:
            self.close()
            raise

    def step(self, actions):
        acts = list(iterate(self.action_space, actions))
        skip = self._autoreset_envs if self.autoreset_mode == AutoresetMode.NEXT_STEP else None
        indices = [i for i in range(self.num_envs) if skip is None or not skip[i]]
        self._batched_physics(indices, [acts[i] for i in indices])
        with self._wrappers_step():
            out = SyncVectorEnv.step(self, actions)
            for i in indices:
                self._check_taken(i)
        return out
