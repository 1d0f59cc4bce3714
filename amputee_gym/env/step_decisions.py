"""One decision per walking step: the action is held from one heel strike to the next.

A microprocessor knee sets its damping once per gait phase, not 50 times a second,
and a gait that a parameter keeps near an unstable cycle is controlled step to step
(Ott, Grebogi & Yorke 1990, Phys. Rev. Lett. 64:1196, "Controlling chaos"). For an
agent, a decision per step turns a 1000-step episode into ~40 decisions, and its
exploration noise into one consistent perturbation per step rather than white noise
at 50 Hz that the gait must also survive.

:class:`HeelStrikeDecisions` is the training side (a gymnasium wrapper);
:func:`hold_until_heel_strike` is the evaluation side: a control-rate policy function
that asks the wrapped policy only on the first control step and after each heel
strike, so that evaluation runs at the control rate with the same held actions.
"""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np

#: ``decision`` values of a training config
DECISIONS = ("control", "heel_strike")


def _heel_struck(info: dict[str, Any]) -> bool:
    return any(kind == "heel_strike" for _t, kind, _name in info.get("events", ()))


class HeelStrikeDecisions(gym.Wrapper):
    """Hold each action until the control step on which a heel strike happens (or the
    episode ends, or ``max_hold`` control steps pass without one).

    The reward is the sum of the held control steps' rewards; the info is the last
    control step's, with ``control_steps`` (how many were held) and ``events`` (those of
    all the held steps). Put it outside ``TimeLimit``, so the time limit still counts
    control steps.
    """

    def __init__(self, env: gym.Env, max_hold: int = 100):
        super().__init__(env)
        if not (isinstance(max_hold, int) and max_hold >= 1):
            raise ValueError(f"max_hold={max_hold!r}: give a whole number of control steps >= 1")
        self.max_hold = max_hold

    def step(self, action):
        total, events = 0.0, []
        for n in range(1, self.max_hold + 1):
            obs, r, term, trunc, info = self.env.step(action)
            total += float(r)
            events.extend(info.get("events", ()))
            if term or trunc or _heel_struck(info):
                break
        info = dict(info)
        info["control_steps"] = n
        if events:
            info["events"] = events
        return obs, total, term, trunc, info


def hold_until_heel_strike(policy: Callable[[np.ndarray, Any], np.ndarray], max_hold: int = 100):
    """A control-rate policy function that calls ``policy`` on an episode's first step
    and on the step after each heel strike (time since the last heel strike, the
    observation's ``t_heel`` entry, went down), and otherwise repeats its last action,
    as :class:`HeelStrikeDecisions` holds it. ``max_hold`` as there."""
    state: dict[str, Any] = {"t": None, "a": None, "held": 0, "env": None}

    def held(obs: np.ndarray, env: Any) -> np.ndarray:
        t_heel = float(obs[env.t_heel_index])
        new_episode = state["env"] is not env or state["t"] is None or env.sim.state.steps == 0
        if new_episode or t_heel < state["t"] or state["held"] >= max_hold:
            state["a"], state["held"] = np.asarray(policy(obs, env)), 0
        state["t"], state["env"] = t_heel, env
        state["held"] += 1
        return state["a"]

    held.__name__ = f"{getattr(policy, '__name__', 'policy')} (held per step)"
    return held
