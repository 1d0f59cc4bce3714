"""``step()`` built on ``step_jobs()``: the envs' side of the batched vector env.

An env's ``step_jobs(action)`` is its step as a generator: it yields each call of the
compiled control step (``control_run``) it needs, is sent the call's return value, and
returns ``(obs, reward, terminated, truncated, info)``. :meth:`JobStepping.step` makes
those calls one by one. :class:`~amputee_gym.env.batched_vec_env.BatchedVecEnv` runs
many envs' generators side by side and makes their calls in one compiled call; it then
hands each env its finished step through :meth:`JobStepping.take_ready_step`, so that the
wrappers around the env (time limit, monitor) still see one ``step()`` call.
"""

from __future__ import annotations

from typing import Any

from ..solver.control import run_jobs


class JobStepping:
    """Mixin for an env with a ``step_jobs(action)`` generator."""

    _ready_step: tuple | None = None

    def step(self, action: Any):
        """One control step: a result :meth:`take_ready_step` left, or the generator's
        calls made here."""
        ready = self._ready_step
        if ready is not None:
            self._ready_step = None
            return ready
        return run_jobs(self.step_jobs(action))

    def take_ready_step(self, result: tuple) -> None:
        """Make ``result`` (a step computed by a batched vector env) the answer of the next
        :meth:`step` call, which then computes nothing."""
        if self._ready_step is not None:
            raise RuntimeError("a batched step's result is waiting already; step() must take it first")
        self._ready_step = result

    @property
    def ready_step_waiting(self) -> bool:
        """Whether a result from :meth:`take_ready_step` waits for the next :meth:`step`."""
        return self._ready_step is not None

    def drop_ready_step(self) -> None:
        """Discard a waiting result, if any (a batched step whose wrappers did not finish)."""
        self._ready_step = None
