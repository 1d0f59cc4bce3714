"""The walker envs' shared core, as Gymnasium's ``MujocoEnv`` is its envs'.

:class:`WalkerEnvCore` holds what both walkers share: the argument checks, the action's
check, pickling by constructor arguments, :meth:`~WalkerEnvCore.get_state` and
:meth:`~WalkerEnvCore.set_state` through one record (:class:`EpisodeState`, as Drake's
``Context`` is for its systems), the reward terms' measures, the end of a step (the
non-finite guard, the gait report) and rendering's prologue. Each walker is a task class
on top (``amputee_walk.py``, ``trunk_walk.py``) that supplies its observation, its
health check, its action modes and its episode's bookkeeping.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, replace
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ..finite import is_number
from ..model.terrain import Terrain
from ..solver.hht import SolverError
from ..solver.state import EnergyLedger, State
from .checks import check_made_under, check_sim_state, short
from .job_stepping import JobStepping
from .rewards import StepOutcome

@dataclass(frozen=True, eq=False)
class EpisodeState:
    """Everything an env's next step depends on beyond its constructor's arguments: the
    simulator's state and all that the episode drew or accumulated. A flat record of
    copies; :meth:`WalkerEnvCore.get_state` returns one and
    :meth:`WalkerEnvCore.set_state` takes it.

    ``env_id``, the env it is a state of; ``sim``, the simulator's state (coordinates,
    rates, multipliers, parameters, time [s], the active constraints, the energy
    ledger); ``episode``, the task's bookkeeping (``Episode`` or ``TrunkEpisode``:
    distance [m], work [J], heel strikes, ...); ``last_action``, the clipped action of
    the step before (zeros after a reset); ``commanded_speed_m_s`` [m/s] or None;
    ``push``, (first control step, control steps, force [N]) or None; ``randomized``,
    the ``randomize`` draws, (key, value) pairs; ``terrain``, the episode's terrain where it
    is drawn per episode, else None; ``person``, the scripted person's phase where one
    walks, else None; ``sensing``, the sensing buffer (noise generator and delay line)
    where sensing is set, else None; ``made_under``, the arguments the state was made
    under, as given to the env's constructor (those of the task's ``STATE_ARGUMENTS``:
    the model, the timing, the observation, what is drawn). States compare by identity
    (their arrays have no single truth value); the gait lab's samples are not part of a
    state, so the gait report after :meth:`WalkerEnvCore.set_state` covers the steps
    from there on.

    A state belongs to an env built with the same arguments: :meth:`~WalkerEnvCore.set_state`
    refuses one made under other ``made_under`` arguments, naming them, and one whose
    draws the env has no place for (a push, ``randomize`` draws, a sensing buffer, the
    scripted person's phase, or their absence)."""

    env_id: str
    sim: State
    episode: Any
    last_action: tuple[float, ...]
    commanded_speed_m_s: float | None = None
    push: tuple[int, int, float] | None = None
    randomized: tuple[tuple[str, float], ...] = ()
    terrain: Terrain | None = None
    person: tuple | None = None
    sensing: Any = None
    made_under: tuple[tuple[str, Any], ...] = ()


#: the per-step info both walker envs give: key -> (unit, meaning). A task adds its
#: own extras (``knee_stop_events``, ``unhealthy``), and ``events``, ``termination``,
#: ``sim_failure`` and ``gait`` come on the steps they concern.
INFO_KEYS: dict[str, tuple[str, str]] = {
    "reward_terms": ("", "each weighted reward term of the step, by name"),
    "velocity_m_s": ("m/s", "the hip's speed over the step"),
    "actuator_power_W": ("W", "the actuators' positive power over the step (the hip torque, the muscles)"),
    "hydraulic_power_W": ("W", "the hydraulic's dissipated power over the step"),
    "distance_m": ("m", "the hip's distance walked in the episode"),
    "cost_of_transport": ("1", "(positive actuator work + hydraulic dissipation) / (m g distance); absent "
                               "until the hip has moved forward"),
    "positive_actuator_work_J": ("J", "the actuators' positive work in the episode (negative work not refunded)"),
    "hydraulic_work_J": ("J", "the hydraulic's dissipation in the episode"),
    "metabolic_power_W": ("W", "the muscles' metabolic power over the step (Umberger 2003/2010, no basal rate; 0 "
                               "without muscles)"),
    "metabolic_energy_J": ("J", "the muscles' metabolic energy in the episode"),
    "steps": ("1", "the solver's steps in the episode"),
    "heel_strikes": ("1", "the heel strikes in the episode"),
    "ground_reaction_N": ("N", "each foot's ground reaction (x, y), one row per foot"),
    "time_s": ("s", "the simulation time at the step's end"),
}
#: the info keys of a step's events and of an episode's end, which come on the steps they
#: concern whatever ``info_keys`` asks: what wrappers and callers read to know what
#: happened (the heel-strike decisions, the gait report at a time limit, the evaluation)
EVENT_INFO_KEYS = ("events", "termination", "sim_failure", "unhealthy", "gait")


def check_info_keys(keys: Any, valid: tuple[str, ...], where: str) -> frozenset[str] | None:
    """``info_keys`` as a set (None: every key), each of ``valid``; a bad one is refused
    naming it and the valid ones (``where``: the env's name)."""
    if keys is None:
        return None
    if isinstance(keys, (str, bytes)) or not isinstance(keys, (list, tuple, set, frozenset)):
        raise ValueError(f"{where}: info_keys={short(keys)}: give a list of some of {list(valid)}, [] for the "
                         "event keys alone, or None for every key")
    for k in keys:
        if not isinstance(k, str) or k not in valid:
            hint = " (it comes on the steps it concerns, whatever info_keys asks)" if k in EVENT_INFO_KEYS else ""
            raise ValueError(f"{where}: info_keys names {short(k)}, which is not one of its per-step keys "
                             f"{list(valid)}{hint}")
    return frozenset(keys)


# -------------------------------------------------------------------------------------
class WalkerEnvCore(JobStepping, gym.Env):
    """The plumbing of a walker env. A task class sets :attr:`ENV_ID` and
    :attr:`EPISODE`, keeps its constructor's arguments in ``self._kwargs``, and has
    ``sim``, ``cs``, ``model``, ``episode``, ``reward``, ``action_space``,
    ``render_mode``, ``obs_layout`` (an :class:`~.observations.Layout`), ``control_dt``,
    ``n_substeps``, ``hip_x_index`` (the q index of the hip's progress) and ``weight_N``.
    It supplies ``_get_obs()``, the step's hooks (``_apply_controls``, ``_book_step``,
    ``_health``, ``_ground_reaction_rows``, and where it differs, ``_before_advance``,
    ``_step_work_J``, ``_info_extras``, ``_after_step``, ``_commanded_speed``),
    ``_restore(state)`` (its part of :meth:`set_state`), and where it draws more per
    episode, ``_episode_fields()`` (the :class:`EpisodeState` fields beyond the
    simulator, the bookkeeping and the last action)."""

    #: the registered id whose behaviour this class is
    ENV_ID: ClassVar[str] = ""
    #: the task's episode bookkeeping type
    EPISODE: ClassVar[type] = object
    #: the task's argument record (:mod:`.config`): its checks, and its
    #: ``STATE_ARGUMENTS``, under which a state is made
    CONFIG: ClassVar[type] = object
    #: std of the Gaussian noise on each action entry, in its [-1, 1] units (an env
    #: argument where the task has one)
    action_noise: float = 0.0
    #: the task's per-step info keys beyond :data:`INFO_KEYS` (:meth:`_info_extras`')
    INFO_EXTRAS: ClassVar[tuple[str, ...]] = ()
    #: the per-step info keys the step builds (``info_keys``; None: all of them)
    _info_keys: frozenset[str] | None = None

    def _set_info_keys(self, keys: Any) -> None:
        """Build only these per-step info keys (the ``info_keys`` argument; None: all).
        :data:`EVENT_INFO_KEYS` come on the steps they concern either way."""
        self._info_keys = check_info_keys(keys, tuple(INFO_KEYS) + self.INFO_EXTRAS, self.ENV_ID)

    def obs_index(self, name: str) -> int:
        """The index of observation entry ``name`` (:attr:`observation_names`, the
        entries of ``obs_layout``, a :class:`~.observations.Layout`); a KeyError lists
        the valid names."""
        return self.obs_layout.index(name)

    def _commanded_speed(self) -> float | None:
        """The episode's commanded speed [m/s] for the reward terms; None where the task
        commands none."""
        return None

    # ---- actions ----------------------------------------------------------------------
    def nominal_action(self) -> np.ndarray:
        """The action mode's nominal action: zero torques, the standing targets, and the
        model's own damping."""
        return np.array(self.actions.nominal(), dtype=np.float32)

    def damping_action(self, c_flex: float, c_ext: float) -> np.ndarray:
        """The nominal action with the hydraulic's damping ``c_flex``, ``c_ext`` [N·s/m],
        each in ``damping_bounds``."""
        from .actions import Damping

        part = self.actions.part(Damping)
        if part is None:
            raise ValueError(f"action_mode {self.action_mode!r} sets no damping; valid: modes with 'damping'")
        lo, hi = self.damping_bounds
        for name, c in (("c_flex", c_flex), ("c_ext", c_ext)):
            if not (is_number(c) and lo <= c <= hi):
                raise ValueError(f"damping_action: {name} = {short(c)} N s/m must be a finite number in "
                                 f"[{lo:g}, {hi:g}] (damping_bounds)")
        a = self.nominal_action()
        a[part[1]:part[1] + 2] = part[0].action_of(c_flex, c_ext)
        return a

    def _noisy_start(self, rng: np.random.Generator, z: np.ndarray, zd: np.ndarray, p: np.ndarray,
                     active: frozenset[str]) -> tuple[np.ndarray, np.ndarray]:
        """``z``, ``zd`` with every angle and angular rate moved by a uniform draw in
        ±``reset_noise_scale`` [rad, rad/s], projected back onto the constraints."""
        if self.reset_noise_scale <= 0:
            return z, zd
        ang = np.array([nm.endswith(".theta") for nm in self.cs.z_names])
        z[ang] += rng.uniform(-self.reset_noise_scale, self.reset_noise_scale, ang.sum())
        zd[ang] += rng.uniform(-self.reset_noise_scale, self.reset_noise_scale, ang.sum())
        return self.sim.project(z, zd, p, active)

    def _checked_action(self, action: Any) -> list[float]:
        """The action as the mode's entries, with ``action_noise``'s Gaussian noise (drawn
        from the env's generator) added, clipped to [-1, 1] (kept as ``last_action``); a
        bad one raises ValueError naming it."""
        try:
            a = np.asarray(action) if not isinstance(action, np.ndarray) else action
        except (TypeError, ValueError):  # a ragged nesting of lists
            a = np.empty(0, dtype=object)
        if a.dtype.kind not in "fiu":  # strings, objects, None, booleans, complex numbers
            raise ValueError(f"action {short(action)} is not an array of numbers; {self.action_mode!r} mode needs "
                             f"{self.action_space.shape[0]} finite number(s) in [-1, 1]")
        a = a.astype(np.float64, copy=False).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}; {self.action_mode!r} mode needs {self.action_space.shape}")
        vals = a.tolist()  # a few numbers: Python arithmetic beats numpy's per-call cost
        for x in vals:
            if not math.isfinite(x):
                raise ValueError(f"action {short(vals)} contains NaN or infinity; actions must be finite numbers in "
                                 "[-1, 1]")
        if self.action_noise > 0:
            vals = (np.asarray(vals) + self.action_noise * self.np_random.standard_normal(len(vals))).tolist()
        vals = [min(max(x, -1.0), 1.0) for x in vals]
        self.last_action = np.array(vals)
        return vals

    # ---- the step -------------------------------------------------------------------------
    def step_jobs(self, action):
        """:meth:`step` as a generator of the compiled control step's calls: it yields
        each ``control_run`` call (:data:`amputee_gym.solver.control.Job`), is sent its
        return value, and returns step's ``(obs, reward, terminated, truncated, info)``.
        :class:`~amputee_gym.env.batched_vec_env.BatchedVecEnv` makes the calls of many
        envs in one compiled call.

        One skeleton for both walkers: the task sets the runtime parameters from the
        action (``_apply_controls``), the simulator advances ``n_substeps`` solver steps,
        the task books the step's gait events (``_book_step``: step lengths [m] and
        impact losses [J]) and judges its health (``_health``), the reward terms read
        the outcome, and the info is the core's schema with the task's extras."""
        if self.sim.state is None:
            raise RuntimeError("call reset() before step()")
        sim = self.sim
        s0 = sim.state
        # positions do not depend on the action's parameters: read before they change.
        # Python floats: the info pickles to vector envs' parents
        x0 = float(sim.aux()["q"][self.hip_x_index])
        p = s0.p.copy()
        self._apply_controls(action, p)
        sim.set_params(p)
        self._before_advance(p)
        e0 = s0.energy
        solver_error = None
        try:
            yield from sim.advance_jobs(self.n_substeps)
        except SolverError as exc:
            solver_error = str(exc)
        e1 = sim.state.energy
        pos_work = self._step_work_J(e0, e1)
        hyd = e1.hydraulic - e0.hydraulic
        met = e1.metabolic - e0.metabolic
        events = sim.events[self._events_seen:]
        self._events_seen = len(sim.events)
        aux = sim.aux()
        x1 = float(aux["q"][self.hip_x_index])
        v = (x1 - x0) / self.control_dt
        step_lengths, impact_J = self._book_step(aux, events)
        terminated, healthy, ends = self._health(aux, solver_error)
        reward, terms = self.reward(StepOutcome(
            sim=sim, measured=self._measured(), dt_s=self.control_dt, velocity_m_s=v,
            target_speed_m_s=self._commanded_speed(),
            positive_work_J=pos_work, hydraulic_work_J=hyd, weight_N=self.weight_N,
            leg_length_m=self.model.walker.leg_length_m, step_lengths_m=step_lengths, impact_loss_J=impact_J,
            healthy=healthy, metabolic_J=met))
        ep = self.episode
        ep.distance += x1 - x0
        ep.positive_work += pos_work
        ep.hydraulic_work += hyd
        ep.metabolic_energy += met
        info = self._step_info(terms, v, pos_work, hyd, aux, events, met)
        if self.INFO_EXTRAS and (self._info_keys is None or not self._info_keys.isdisjoint(self.INFO_EXTRAS)):
            info.update({k: v for k, v in self._info_extras().items() if self._info_keys is None or k in self._info_keys})
        info.update(ends)
        out = self._finish_step(self._get_obs(), reward, terminated, info)
        self._after_step()
        return out

    def _before_advance(self, p: np.ndarray) -> None:
        """Between setting the parameters ``p`` and advancing: the gait lab notes them."""
        if self.gait is not None:
            self.gait.before_advance(p)

    def _step_work_J(self, e0: EnergyLedger, e1: EnergyLedger) -> float:
        """The step's positive actuator work [J], from the energy ledgers before and after."""
        return e1.positive_actuator_work - e0.positive_actuator_work

    def _info_extras(self) -> dict[str, Any]:
        """The task's info beyond :data:`INFO_KEYS`."""
        return {}

    def _after_step(self) -> None:
        """The task's work once the step's result is made (none)."""

    # ---- the step's end ---------------------------------------------------------------
    def _measured(self) -> dict[str, Any]:
        """The measures the weighted reward terms read (:attr:`Reward.reads`), each from
        the env's public method of that name, at the step's end."""
        return {name: getattr(self, name)() for name in self.reward.reads}

    def _step_info(self, terms: dict[str, float], velocity_m_s: float, positive_work_J: float, hydraulic_J: float,
                   aux: dict, events: list, metabolic_J: float = 0.0) -> dict[str, Any]:
        """The step's :data:`INFO_KEYS` that ``info_keys`` asks (all by default), and
        ``events`` on a step with events (a key less to merge in vector envs on most
        steps), from the step's work, its kernel outputs ``aux`` and the episode's
        bookkeeping after it."""
        ep, s, dt, keys = self.episode, self.sim.state, self.control_dt, self._info_keys
        info = {
            "reward_terms": terms, "velocity_m_s": velocity_m_s, "actuator_power_W": positive_work_J / dt,
            "hydraulic_power_W": hydraulic_J / dt, "distance_m": ep.distance,
            "positive_actuator_work_J": ep.positive_work, "hydraulic_work_J": ep.hydraulic_work,
            "metabolic_power_W": metabolic_J / dt, "metabolic_energy_J": ep.metabolic_energy,
            "steps": s.steps, "heel_strikes": ep.heel_strikes,
        }
        if keys is None or "ground_reaction_N" in keys:
            info["ground_reaction_N"] = self._ground_reaction_rows(aux)
        info["time_s"] = s.t
        if keys is not None:
            info = {k: v for k, v in info.items() if k in keys}
        if ep.distance > 1e-9 and (keys is None or "cost_of_transport" in keys):  # once the hip has moved forward
            info["cost_of_transport"] = ep.energy_spent / (self.weight_N * ep.distance)
        if events:
            info["events"] = [(e.t, e.kind, e.name) for e in events]
        return info

    def _finish_step(self, obs: np.ndarray, reward: float, terminated: bool, info: dict[str, Any]):
        """Step's return: a non-finite observation or reward ends the episode (zeros in
        their place, ``info["termination"] = "non-finite state"``); an ended episode's
        info carries the gait lab's report."""
        if not (np.all(np.isfinite(obs)) and math.isfinite(reward)):
            info["termination"] = "non-finite state"
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            reward = 0.0
            if "reward_terms" in info:
                info["reward_terms"] = {k: (v if math.isfinite(v) else 0.0) for k, v in info["reward_terms"].items()}
            terminated = True
        if terminated and self.gait is not None:
            info["gait"] = self.gait_report()
        return obs, reward, terminated, False, info

    # ---- state --------------------------------------------------------------------------
    def get_state(self) -> EpisodeState:
        """The episode's state (:class:`EpisodeState`, copies): :meth:`set_state` of it
        on this env, or on a copy built from the same arguments, continues the episode
        exactly."""
        if self.sim.state is None:
            raise RuntimeError("call reset() before get_state()")
        return EpisodeState(self.ENV_ID, self.sim.get_state(), replace(self.episode),
                            tuple(self.last_action.tolist()), **self._episode_fields(),
                            made_under=tuple((k, copy.deepcopy(self._kwargs[k])) for k in self.CONFIG.STATE_ARGUMENTS))

    def _episode_fields(self) -> dict[str, Any]:
        return {}

    def set_state(self, state: EpisodeState) -> np.ndarray:
        """Continue from ``state`` (from :meth:`get_state`) exactly; returns its observation."""
        if not isinstance(state, EpisodeState):
            raise ValueError(f"set_state takes the EpisodeState that get_state returns "
                             f"(amputee_gym.env.core.EpisodeState), not a {type(state).__name__}")
        if state.env_id != self.ENV_ID:
            raise ValueError(f"set_state: the state is one of {state.env_id!r}; this env is {self.ENV_ID!r}")
        check_made_under(state.made_under, self.CONFIG.STATE_ARGUMENTS, self._kwargs)
        if not isinstance(state.episode, self.EPISODE):
            raise ValueError(f"set_state: episode is a {type(state.episode).__name__}; {self.ENV_ID} keeps its "
                             f"{self.EPISODE.__name__}")
        if not isinstance(state.sim, State):
            raise ValueError(f"set_state: sim is a {type(state.sim).__name__}; give the simulator State that "
                             "get_state returns")
        check_sim_state(self.cs, self.model, state.sim, "set_state: the state", consistent=False)
        neural = getattr(self.sim, "neural", None)
        if neural is not None:
            neural.check(state.sim.neural, "set_state: the state")
        elif state.sim.neural is not None:
            raise ValueError("set_state: the state holds an in-step person's state (neural) and this env has no such "
                             "person; give a state of an env built with the same arguments")
        last = np.array(state.last_action, dtype=np.float64) if _numbers(state.last_action) else None
        if last is None or last.shape != self.action_space.shape or not np.all(np.isfinite(last)):
            raise ValueError(f"set_state: last_action {short(state.last_action)} must be "
                             f"{self.action_space.shape[0]} finite number(s) (the action of the step before)")
        self.sim.set_state(state.sim)
        self._events_seen = 0
        self.episode = replace(state.episode)
        self.last_action = last
        return self._restore(state)

    def _restore(self, state: EpisodeState) -> np.ndarray:
        """The task's part of :meth:`set_state`, after the simulator, the bookkeeping and
        the last action: its observation."""
        return self._get_obs()

    def _state_option(self, options: Any) -> State | None:
        """The simulator state of ``reset(options={"state": s})``, checked to be one of
        this env's model with its constraints met; None without options."""
        if options is None:
            return None
        if not isinstance(options, dict):
            raise ValueError(f"reset options={short(options)} must be a mapping (e.g. {{'state': s}}) or None; "
                             "valid key: 'state'")
        if not options:
            return None
        unknown = set(options) - {"state"}
        if unknown:
            raise ValueError(f"reset options {short(sorted(unknown, key=repr))} unknown; valid: 'state' (a "
                             "simulator State)")
        s = options["state"]
        if not isinstance(s, State):
            raise ValueError(f"reset option 'state' is a {type(s).__name__}; give a simulator State "
                             "(amputee_gym.solver.state.State) of this env's model")
        check_sim_state(self.cs, self.model, s, "reset option 'state'", consistent=True)
        return s

    # ---- copies -------------------------------------------------------------------------
    def __getstate__(self) -> dict[str, Any]:
        """A copy is the constructor's arguments, the generator and the episode's state:
        it carries no compiled handle or open viewer."""
        st = {"kwargs": self._kwargs, "np_random": self.np_random}
        if self.sim.state is not None:
            st["env_state"] = self.get_state()
        return st

    def __setstate__(self, st: dict[str, Any]) -> None:
        self.__init__(**st["kwargs"])
        if st.get("np_random") is not None:
            self.np_random = st["np_random"]
        if "env_state" in st:
            self.set_state(st["env_state"])

    # ---- rendering ----------------------------------------------------------------------
    def _ready_to_render(self) -> bool:
        """Whether ``render()`` has a frame to draw: False, with Gymnasium's warning, when
        the env was made without a render mode; an error before the first reset."""
        if self.render_mode is None:
            modes = " or ".join(repr(m) for m in self.metadata["render_modes"])
            gym.logger.warn(f"render() called without a render_mode; pass render_mode={modes}")
            return False
        if self.sim.state is None:
            raise RuntimeError("call reset() before render()")
        return True


def _numbers(v: Any) -> bool:
    """Whether ``v`` is a flat sequence of real numbers."""
    return isinstance(v, (tuple, list, np.ndarray)) and all(is_number(x) for x in v)
