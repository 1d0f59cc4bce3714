"""One case of the interleaved bench, in its own process, driven over pipes.

Run as ``python -P bench_worker.py SPEC`` by :mod:`amputee_gym.bench_interleave`: the
file is self-contained (standard library at import, numpy and gymnasium in the
factories), so the same file drives a case of another checkout of the code, whose
``amputee_gym`` comes first on ``PYTHONPATH``. ``SPEC`` is a JSON object
``{"factory": ..., "kwargs": {...}, "warmup_steps": N}``; the factory is a name
defined here (:data:`FACTORIES`) or ``module:attribute`` importable in the worker.

A factory returns a *case*: an object with ``slice(seconds) -> (env_steps,
sim_seconds, newton_iters, solver_steps)`` that steps whole env steps for at least
``seconds`` of wall time (a vector env counts one env step per env it steps), and
optionally ``meta() -> dict`` and ``close()``. ``newton_iters`` and ``solver_steps``
are 0 where the case has no Newton solver.

The protocol is one JSON object a line. After building the case and stepping
``warmup_steps`` env steps, the worker writes ``{"ready": true, "meta": {...}}``.
Then, for each request ``{"cmd": "slice", "seconds": S}`` it answers
``{"env_steps", "sim_s", "newton_iters", "solver_steps", "wall_s", "cpu_s"}`` (the
wall time and this process's CPU time [s] around the slice alone, timed here); ``{"cmd": "quit"}`` ends it. A failure is
answered ``{"error": "..."}`` and the worker exits. While the parent waits on one
worker, the others block on their pipes: only one computes at a time.
"""

from __future__ import annotations

import importlib
import json
import os
import sys
import time
import traceback
from typing import Any, Callable


class GymCase:
    """A single gymnasium env under uniform random actions in ±``action_scale`` of
    each action's unit (the ``amputee-gym bench`` workload), reset on termination or
    truncation (the reset counts in the slice's wall time)."""

    def __init__(self, env_id: str, env_kwargs: dict | None = None, seed: int = 0, action_scale: float = 0.2):
        import gymnasium as gym
        import numpy as np

        if env_id.startswith("Amputee"):
            import amputee_gym  # noqa: F401  (registers the envs of whichever tree is on the path)
        elif env_id.startswith("myo"):
            import myosuite  # noqa: F401  (registers MyoSuite's envs, in a Python that has it)
        self.env = gym.make(env_id, **(env_kwargs or {}))
        self.env_id = env_id
        self.env.reset(seed=seed)
        self.env.action_space.seed(seed)
        self.rng = np.random.default_rng(seed)
        self.shape = self.env.action_space.shape
        self.scale = float(action_scale)
        u = self.env.unwrapped
        self.control_dt_s = float(getattr(u, "control_dt", None) or u.dt)
        self._np = np

    def _stats(self) -> tuple[int, int]:
        """The simulator's Newton iterations and solver steps since its last reset (0, 0 without one)."""
        st = getattr(getattr(self.env.unwrapped, "sim", None), "stats", None)
        if st is None:
            return 0, 0
        return int(getattr(st, "iterations", 0)), int(getattr(st, "solves", 0))

    def slice(self, seconds: float) -> tuple[int, float, int, int]:
        """Step for at least ``seconds`` of wall time; (env steps, simulated s, Newton iterations, solver steps)."""
        env, rng, np = self.env, self.rng, self._np
        it0, so0 = self._stats()
        iters = solves = n = 0
        t_end = time.perf_counter() + seconds
        while True:
            a = rng.uniform(-self.scale, self.scale, self.shape).astype(np.float32)
            _, _, term, trunc, _ = env.step(a)
            n += 1
            if term or trunc:
                it, so = self._stats()  # a reset clears the simulator's statistics
                iters, solves = iters + it - it0, solves + so - so0
                env.reset()
                it0, so0 = self._stats()
            if time.perf_counter() >= t_end:
                break
        it, so = self._stats()
        iters, solves = iters + it - it0, solves + so - so0
        return n, n * self.control_dt_s, iters, solves

    def meta(self) -> dict:
        """What the case is: the env id, its control period [s] and the package it was imported from."""
        out: dict[str, Any] = {"env_id": self.env_id, "control_dt_s": self.control_dt_s}
        sim = getattr(self.env.unwrapped, "sim", None)
        dt = getattr(getattr(sim, "settings", None), "dt", None)
        if dt is not None:
            out["sim_dt_s"] = float(dt)
        mod = sys.modules.get("amputee_gym")
        if mod is not None and getattr(mod, "__file__", None):
            out["amputee_gym_dir"] = os.path.dirname(os.path.dirname(os.path.abspath(mod.__file__)))
        return out

    def close(self) -> None:
        """Close the env."""
        self.env.close()


def gym_case(env_id: str, env_kwargs: dict | None = None, seed: int = 0, action_scale: float = 0.2) -> GymCase:
    """A :class:`GymCase` (the factory of the built-in cases)."""
    return GymCase(env_id, env_kwargs, seed, action_scale)


class FakeCase:
    """A case without an env: each env step is ``work`` iterations of a Python loop,
    ``control_dt_s`` simulated seconds and ``iters_per_step`` Newton iterations on one
    solver step (for testing the protocol)."""

    def __init__(self, work: int = 100, control_dt_s: float = 0.01, iters_per_step: int = 3, fail_after: int = -1):
        self.work, self.dt, self.k, self.fail_after, self.calls = work, control_dt_s, iters_per_step, fail_after, 0

    def slice(self, seconds: float) -> tuple[int, float, int, int]:
        """Step for at least ``seconds`` of wall time."""
        self.calls += 1
        if self.calls == self.fail_after:
            raise RuntimeError("fake case failed on purpose")
        n, t_end = 0, time.perf_counter() + seconds
        while True:
            s = 0
            for i in range(self.work):
                s += i
            n += 1
            if time.perf_counter() >= t_end:
                return n, n * self.dt, n * self.k, n

    def meta(self) -> dict:
        """The fake case's parameters."""
        return {"fake": True, "control_dt_s": self.dt}


class BatchedCase:
    """``n_envs`` envs of ``env_id`` in a :class:`~amputee_gym.env.batched_vec_env.BatchedVecEnv`
    on ``threads`` C threads, under uniform random actions in ±``action_scale``; each
    vector step counts ``n_envs`` env steps."""

    def __init__(self, env_id: str, env_kwargs: dict | None = None, n_envs: int = 8, threads: int = 1,
                 seed: int = 0, action_scale: float = 0.2):
        import gymnasium as gym
        import numpy as np

        import amputee_gym  # noqa: F401  (registers the envs)
        from amputee_gym.env.batched_vec_env import BatchedVecEnv

        kw = dict(env_kwargs or {})
        self.venv = BatchedVecEnv([lambda: gym.make(env_id, **kw) for _ in range(n_envs)], threads=threads)
        self.venv.seed(seed)
        self.venv.reset()
        self.n, self.scale, self._np = n_envs, action_scale, np
        self.rng = np.random.default_rng(seed)
        self.shape = (n_envs, *self.venv.action_space.shape)
        self.control_dt_s = float(self.venv.get_attr("control_dt")[0])
        self.env_id, self.threads = env_id, threads

    def _stats(self) -> tuple[int, int]:
        its = sos = 0
        for e in self.venv.envs:
            st = e.unwrapped.sim.stats
            its, sos = its + int(st.iterations), sos + int(st.solves)
        return its, sos

    def slice(self, seconds: float) -> tuple[int, float, int, int]:
        """Vector steps for at least ``seconds``; (env steps, simulated s, Newton
        iterations, solver steps; the last two 0 when an env was reset in the slice)."""
        np = self._np
        it0, so0 = self._stats()
        k, t_end, resets = 0, time.perf_counter() + seconds, False
        while True:
            _, _, dones, _ = self.venv.step(self.rng.uniform(-self.scale, self.scale, self.shape).astype(np.float32))
            resets = resets or bool(dones.any())
            k += 1
            if time.perf_counter() >= t_end:
                break
        it, so = self._stats()
        iters, solves = (0, 0) if resets else (it - it0, so - so0)
        return k * self.n, k * self.n * self.control_dt_s, iters, solves

    def meta(self) -> dict:
        """The env id, the number of envs and threads."""
        return {"env_id": self.env_id, "n_envs": self.n, "threads": self.threads, "control_dt_s": self.control_dt_s}

    def close(self) -> None:
        """Close the vector env."""
        self.venv.close()


class EnvPoolCase:
    """EnvPool's ``task_id`` (the batched peer: the whole env in C++, a batch per call),
    ``n_envs`` envs on ``threads`` threads, synchronous, under uniform random actions in
    ±``action_scale``, its own auto-reset; each batch step counts ``n_envs`` env steps of
    its control period (frame_skip × the MuJoCo model's timestep). Runs in a Python that
    has ``envpool``: the case's interpreter (``amputee_gym.bench_interleave``)."""

    def __init__(self, task_id: str = "Walker2d-v4", n_envs: int = 8, threads: int = 1, seed: int = 0,
                 action_scale: float = 0.2, model_timestep_s: float = 0.002):
        import envpool
        import numpy as np

        self.env = envpool.make_gymnasium(task_id, num_envs=n_envs, batch_size=n_envs, num_threads=threads,
                                          seed=seed)
        self.env.reset()
        frame_skip = int(self.env.spec.config.frame_skip)
        self.control_dt_s = frame_skip * float(model_timestep_s)
        self.n, self.scale, self._np, self.threads, self.task_id = n_envs, action_scale, np, threads, task_id
        self.rng = np.random.default_rng(seed)
        self.shape = (n_envs, *self.env.action_space.shape)
        self.version = envpool.__version__

    def slice(self, seconds: float) -> tuple[int, float, int, int]:
        """Batch steps for at least ``seconds``; (env steps, simulated s, 0, 0)."""
        np = self._np
        k, t_end = 0, time.perf_counter() + seconds
        while True:
            self.env.step(self.rng.uniform(-self.scale, self.scale, self.shape).astype(np.float32))
            k += 1
            if time.perf_counter() >= t_end:
                return k * self.n, k * self.n * self.control_dt_s, 0, 0

    def meta(self) -> dict:
        """The task, the batch, the threads, the control period and EnvPool's version."""
        return {"env_id": self.task_id, "n_envs": self.n, "threads": self.threads, "control_dt_s": self.control_dt_s,
                "envpool": self.version}

    def close(self) -> None:
        """Close the pool."""
        self.env.close()


#: factories a SPEC may name without a module
FACTORIES: dict[str, Callable[..., Any]] = {"gym_case": gym_case, "fake_case": FakeCase, "batched_case": BatchedCase,
                                            "envpool_case": EnvPoolCase}


def resolve_factory(name: str) -> Callable[..., Any]:
    """The factory ``name``: one of :data:`FACTORIES`, or ``module:attribute`` importable here."""
    if name in FACTORIES:
        return FACTORIES[name]
    mod, sep, attr = name.partition(":")
    if not sep or not mod or not attr:
        raise ValueError(f"factory {name!r}: give one of {sorted(FACTORIES)} or module:attribute")
    obj: Any = importlib.import_module(mod)
    for part in attr.split("."):
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"factory {name!r} is not callable")
    return obj


def serve(case: Any, requests, replies) -> None:
    """Answer slice requests read from ``requests`` on ``replies`` until quit or end of input."""
    for line in requests:
        msg = json.loads(line)
        cmd = msg.get("cmd")
        if cmd == "quit":
            return
        if cmd != "slice":
            raise ValueError(f"unknown request {cmd!r}; valid: 'slice', 'quit'")
        t0, c0 = time.perf_counter(), time.process_time()
        steps, sim_s, iters, solves = case.slice(float(msg["seconds"]))
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        replies.write(json.dumps({"env_steps": int(steps), "sim_s": float(sim_s), "newton_iters": int(iters),
                                  "solver_steps": int(solves), "wall_s": wall, "cpu_s": cpu}) + "\n")
        replies.flush()


def main(argv: list[str]) -> int:
    """Build the case of SPEC (``argv[0]``), warm it up, say ready, then serve slices on stdin/stdout."""
    # the protocol keeps the real stdout; anything a library prints goes to stderr
    replies = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    case = None
    try:
        spec = json.loads(argv[0])
        case = resolve_factory(spec["factory"])(**spec.get("kwargs", {}))
        warm = int(spec.get("warmup_steps", 0))
        done = 0
        while done < warm:  # build/load the compiled model, fill caches, settle the allocator
            done += case.slice(0.0)[0]
        meta = case.meta() if hasattr(case, "meta") else {}
        meta["warmup_steps"] = done
        meta["pid"] = os.getpid()
        replies.write(json.dumps({"ready": True, "meta": meta}) + "\n")
        replies.flush()
        serve(case, sys.stdin, replies)
    except Exception as exc:  # the parent shows this, with the worker's stderr
        traceback.print_exc()
        try:
            replies.write(json.dumps({"error": f"{type(exc).__name__}: {exc}"}) + "\n")
            replies.flush()
        except OSError:
            pass
        return 1
    finally:
        if case is not None and hasattr(case, "close"):
            try:
                case.close()
            except Exception:
                pass
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
