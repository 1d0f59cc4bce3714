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

from .swing import HipSwing, SwingLaw

#: ``decision`` values of a training config: one action per control step; one per
#: walking step with the held steps' rewards summed; or averaged (see HeelStrikeDecisions)
DECISIONS = ("control", "heel_strike", "heel_strike_mean")
#: the most control steps one decision may be held (20 s at the default 0.02 s)
MAX_HOLD = 1000


def _heel_struck(info: dict[str, Any]) -> bool:
    return any(kind == "heel_strike" for _t, kind, _name in info.get("events", ()))


class HeelStrikeDecisions(gym.Wrapper):
    """Hold each action until the control step on which a heel strike happens (or the
    episode ends, or ``max_hold`` control steps pass without one).

    The reward is the sum of the held control steps' rewards, or with ``mean=True``
    their mean. PPO discounts per decision, not per second, so with sums a decision
    that lasts longer is worth more: a policy can learn to hold one decision with no
    heel strike for ``max_hold`` steps and fall (seen with the hip swing controller).
    The mean makes every decision weigh the same, whatever its length. The info is the
    last control step's, with ``control_steps`` (how many were held) and ``events``
    (those of all the held steps). Put it outside ``TimeLimit``, so the time limit
    still counts control steps.
    """

    def __init__(self, env: gym.Env, max_hold: int = 100, mean: bool = False):
        super().__init__(env)
        if isinstance(max_hold, bool) or not isinstance(max_hold, int) or not 1 <= max_hold <= MAX_HOLD:
            raise ValueError(f"max_hold={max_hold!r}: give a whole number of control steps in [1, {MAX_HOLD}]")
        self.max_hold = max_hold
        self.mean = bool(mean)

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
        return obs, total / n if self.mean else total, term, trunc, info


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


# -------------------------------------------------------------------------------------
# the PD hip swing law (amputee_gym/env/swing.py), with its parameters as the decision
# -------------------------------------------------------------------------------------
#: the swing law's parameters and their ranges: target angle of the swing thigh ahead
#: of the stance thigh [rad], stiffness [N·m/rad], damping [N·m·s/rad], and a push
#: torque on the swing thigh for the first ``SWING_PUSH_S`` of the step [N·m]
SWING_PARAMS = (("target_rad", 0.1, 0.7), ("kp_Nm_per_rad", 0.0, 200.0), ("kd_Nms_per_rad", 0.0, 20.0),
                ("push_Nm", -30.0, 60.0))


class HipSwingActions(gym.ActionWrapper):
    """Actions that set the PD hip swing law (:class:`~amputee_gym.env.swing.SwingLaw`)
    instead of the hip torque.

    The action is ``len(SWING_PARAMS)`` numbers in [-1, 1] (mapped linearly onto the
    ranges of :data:`SWING_PARAMS`), followed by the env's damping entries, if its
    action mode has them. Each control step the law's torque, clipped to the env's hip
    torque limit, drives the hip. With :class:`HeelStrikeDecisions` outside it, the
    agent chooses the law once per walking step: the swing target sets where the foot
    lands.
    """

    #: its step calls the inner step once, with action(its action) (BatchedVecEnv batches it)
    steps_inner_once = True

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self.swing = HipSwing(env.unwrapped)
        self.n_action = len(SWING_PARAMS) + env.unwrapped.action_space.shape[0] - 1
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(self.n_action,), dtype=np.float32)
        self._obs = None

    def reset(self, **kw):
        obs, info = self.env.reset(**kw)
        self._obs = obs
        return obs, info

    def step(self, action):
        obs, r, term, trunc, info = super().step(action)
        self._obs = obs
        return obs, r, term, trunc, info

    def action(self, action):
        return swing_action(action, self._obs, self.swing, self.n_action)


def swing_law(action: np.ndarray) -> SwingLaw:
    """The swing law [SI units] of an action's first ``len(SWING_PARAMS)`` entries."""
    a = np.clip(np.asarray(action, dtype=np.float64)[:len(SWING_PARAMS)], -1.0, 1.0)
    return SwingLaw(**{name: lo + (x + 1) / 2 * (hi - lo) for (name, lo, hi), x in zip(SWING_PARAMS, a)})


def swing_action(action: np.ndarray, obs: np.ndarray, swing: HipSwing, n_action: int) -> np.ndarray:
    """The env action (normalised hip torque, then damping) of a swing-law action."""
    try:
        a = np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        a = None
    if a is None or a.shape != (n_action,) or not np.all(np.isfinite(a)):
        import reprlib

        raise ValueError(f"swing-law action {reprlib.repr(action)} must be {n_action} finite numbers in [-1, 1] "
                         f"(the swing law's {len(SWING_PARAMS)} parameters, then the damping entries)")
    hip = swing.action_entry(obs, swing_law(a))
    return np.concatenate([[hip], np.clip(a[len(SWING_PARAMS):], -1.0, 1.0)]).astype(np.float32)
