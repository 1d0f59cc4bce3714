"""The worker loop of GroupedSubprocVecEnv, in a module that needs nothing from
stable-baselines3 (neither its private helpers nor torch). A worker's resident size
still follows what the parent's main module imports, which the forkserver preloads:
266 MB per worker under train/ppo.py, most of it torch's shared libraries."""

from __future__ import annotations

import os
import pickle
import traceback
from typing import Any, Sequence

import cloudpickle
import gymnasium as gym
import numpy as np
from gymnasium import spaces


class PickledFns:
    """Environment constructors sent to a worker with cloudpickle (lambdas included)."""

    def __init__(self, fns):
        self.var = list(fns)

    def __getstate__(self):
        return cloudpickle.dumps(self.var)

    def __setstate__(self, state):
        self.var = cloudpickle.loads(state)


def combine_obs(obs: Sequence[Any], space: spaces.Space, join=np.stack) -> Any:
    """Observations of several environments (or stacked groups of them, with
    ``join=np.concatenate``) combined along the first axis, per part of a Dict or Tuple
    space."""
    if isinstance(space, spaces.Dict):
        return {k: join([o[k] for o in obs]) for k in space.spaces}
    if isinstance(space, spaces.Tuple):
        return tuple(join([o[i] for o in obs]) for i in range(len(space.spaces)))
    return join(obs)


class Packed:
    """A numpy array sent as raw bytes: pickling an array through its ``__reduce__``
    costs 5-10 µs each way (measured: a group's reply of four arrays took 39 µs to
    pickle), a bytes object a memory copy. :meth:`array` gives a writable copy."""

    __slots__ = ("dtype", "shape", "data")

    def __init__(self, a: np.ndarray):
        a = np.ascontiguousarray(a)
        self.dtype, self.shape, self.data = a.dtype.str, a.shape, a.tobytes()

    def __getstate__(self):
        return self.dtype, self.shape, self.data

    def __setstate__(self, state):
        self.dtype, self.shape, self.data = state

    def array(self) -> np.ndarray:
        return np.frombuffer(self.data, dtype=self.dtype).reshape(self.shape).copy()


def pack(x: Any) -> Any:
    """``x`` with its arrays (also in a dict or tuple of observations) as :class:`Packed`."""
    if isinstance(x, np.ndarray):
        return Packed(x)
    if isinstance(x, dict):
        return {k: pack(v) for k, v in x.items()}
    if isinstance(x, tuple):
        return tuple(pack(v) for v in x)
    return x


def unpack(x: Any) -> Any:
    """The inverse of :func:`pack`."""
    if isinstance(x, Packed):
        return x.array()
    if isinstance(x, dict):
        return {k: unpack(v) for k, v in x.items()}
    if isinstance(x, tuple):
        return tuple(unpack(v) for v in x)
    return x


def split_info_arrays(infos: list[dict]) -> tuple[list[dict], dict[str, np.ndarray]]:
    """Info arrays that every env of the group has, with one shape and dtype, taken out
    of the infos and stacked: one array pickles in a fraction of the time of one per
    env (measured: 8 small arrays cost 48 µs to pickle, 32 µs to unpickle in the parent,
    which the other workers wait for). :func:`join_info_arrays` puts them back."""
    stacked: dict[str, np.ndarray] = {}
    if not infos:
        return infos, stacked
    for key, v in infos[0].items():
        if not isinstance(v, np.ndarray):
            continue
        vals = [i.get(key) for i in infos]
        if all(isinstance(x, np.ndarray) and x.shape == v.shape and x.dtype == v.dtype for x in vals):
            stacked[key] = np.stack(vals)
    for key in stacked:
        for i in infos:
            del i[key]
    return infos, stacked


def join_info_arrays(infos: list[dict], stacked: dict[str, np.ndarray]) -> list[dict]:
    """The inverse of :func:`split_info_arrays`: each info gets its row (a view)."""
    for key, arr in stacked.items():
        for k, i in enumerate(infos):
            i[key] = arr[k]
    return infos


def _is_wrapped(env: gym.Env, cls: type) -> bool:
    """Whether ``cls`` wraps ``env`` somewhere in its wrapper chain."""
    while isinstance(env, gym.Wrapper):
        if isinstance(env, cls):
            return True
        env = env.env
    return False


class WorkerFailure:
    """A worker's answer when its environments could not be built: the exception (None
    where it does not pickle) and its text with the worker's traceback."""

    def __init__(self, error: BaseException):
        self.text = "".join(traceback.format_exception(error)).rstrip()
        try:
            self.error: BaseException | None = pickle.loads(pickle.dumps(error))
        except Exception:  # an exception that does not survive pickling: its text is sent
            self.error = None

    def exception(self) -> BaseException:
        """The exception to raise in the parent, with the worker's traceback as a note."""
        err = self.error if self.error is not None else RuntimeError(self.text.splitlines()[-1])
        err.add_note(f"raised in a GroupedSubprocVecEnv worker:\n{self.text}")
        return err


def worker(remote, parent_remote, fns, cpu: int | None = None) -> None:
    """Serve one group of environments; ``fns.var`` holds their constructors. With
    ``cpu`` the process is pinned to that CPU (Linux ``sched_setaffinity``). Where a
    constructor raises, the first request is answered with a :class:`WorkerFailure`
    and the worker ends."""
    parent_remote.close()
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    try:
        envs = [fn() for fn in fns.var]
    except Exception as e:
        try:
            remote.recv()
            remote.send(WorkerFailure(e))
        except (EOFError, OSError):  # the parent is gone
            pass
        remote.close()
        return
    reset_infos: list[dict] = [{} for _ in envs]
    while True:
        try:
            cmd, data = remote.recv()
        except (EOFError, KeyboardInterrupt):
            break
        if cmd == "step":
            # the group's observations, rewards and dones go back stacked (one array
            # each, built here in parallel rather than in the parent, which waits)
            obs_l, rews, dones, infos = [], np.empty(len(envs)), np.empty(len(envs), dtype=bool), []
            for k, (env, action) in enumerate(zip(envs, data)):
                obs, reward, terminated, truncated, info = env.step(action)
                done = terminated or truncated
                info["TimeLimit.truncated"] = truncated and not terminated
                if done:
                    info["terminal_observation"] = obs
                    obs, reset_infos[k] = env.reset()
                obs_l.append(obs)
                rews[k], dones[k] = reward, done
                infos.append(info)
            infos, stacked = split_info_arrays(infos)
            remote.send((pack(combine_obs(obs_l, envs[0].observation_space)), Packed(rews), Packed(dones), infos,
                         pack(stacked), reset_infos))
        elif cmd == "reset":
            out = []
            for k, (env, (seed, options)) in enumerate(zip(envs, data)):
                obs, reset_infos[k] = env.reset(seed=seed, **({"options": options} if options else {}))
                out.append((obs, reset_infos[k]))
            remote.send(out)
        elif cmd == "get_spaces":
            remote.send((envs[0].observation_space, envs[0].action_space))
        elif cmd == "get_attr":
            local, name = data
            remote.send([envs[k].get_wrapper_attr(name) for k in local])
        elif cmd == "has_attr":
            ok = True
            for env in envs:
                try:
                    env.get_wrapper_attr(data)
                except AttributeError:
                    ok = False
            remote.send(ok)
        elif cmd == "set_attr":
            local, name, value = data
            for k in local:
                setattr(envs[k], name, value)
            remote.send(None)
        elif cmd == "env_method":
            local, name, args, kwargs = data
            remote.send([envs[k].get_wrapper_attr(name)(*args, **kwargs) for k in local])
        elif cmd == "is_wrapped":
            local, cls = data
            remote.send([_is_wrapped(envs[k], cls) for k in local])
        elif cmd == "render":
            remote.send([env.render() for env in envs])
        elif cmd == "close":
            for env in envs:
                env.close()
            remote.close()
            break
        else:
            remote.send(NotImplementedError(f"command {cmd!r} is not implemented by the worker"))
