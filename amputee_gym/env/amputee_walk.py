"""``AmputeeWalk-v1``: hip-torque and prosthesis-damping control of the amputee walker.

The env is assembled from parts, each in its own module: the action modes
(:mod:`.actions`), the named observation layout (:mod:`.observations`), the reward
terms' registry (:mod:`.rewards`) and the fall check (:mod:`.termination`). The
simulator's :class:`~amputee_gym.solver.state.State` holds everything a step of the
physics depends on; the env adds its episode's bookkeeping (:class:`Episode`).
"""

from __future__ import annotations

import copy
import math
from typing import Any

import numpy as np
from gymnasium import spaces

from ..equations.compiled import compile_model
from ..finite import is_number as _is_number
from ..gait_lab.walker import WalkerGaitTracker
from ..model.loader import load_model
from ..solver.hht import Settings
from ..solver.simulator import Simulator
from ..solver.state import State
from ..walkers.falls import FALL_HEIGHT, MAX_KNEE_FLEXION_RAD
from ..walkers.momentum import angular_momentum
from .actions import ACTION_MODES, Damping, HipTorque, build_action_mode, hydraulic_elements
from .checks import check_common, check_timing, short as _short
from .core import EpisodeState, WalkerEnvCore
from .config import RANDOMIZE_KEYS, AmputeeWalkConfig, check_slope as _check_slope, checked_arguments  # noqa: F401
from .observations import ObservationLayout
from .walker_episode import Episode, scale_parameters
from .rewards import RENAMED_KEYWORDS, Reward
from .termination import check_fall_limits, env_fall_check

#: the registered action modes' names
MODES = tuple(ACTION_MODES)


class AmputeeWalkEnv(WalkerEnvCore):
    r"""A passive-dynamic amputee walker on a slope, with hip torque and/or the
    prosthesis's hydraulic damping as actions.

    The walker (``amputee_gym/models/amputee_walker.yaml``) is a trunkless 1.75 m
    model from a 75 kg person's segment table (70.1 kg with the prosthesis): a sound leg with a knee stop, and a transfemoral prosthesis with a four-bar
    knee, the Otto Bock hydraulic element O and the EBS spring. With no action it
    walks passively down its slope on a stable stride cycle; the agent's job is to
    walk farther, faster, or more cheaply than that.

    ## Action space

    A ``Box(-1, 1)``, scaled internally (:mod:`amputee_gym.env.actions`):

    | mode | index | meaning | range | unit |
    |---|---|---|---|---|
    | ``hip`` | 0 | hip torque between the thighs (+ swings the prosthetic thigh forward) | ±``max_hip_torque`` | N·m |
    | ``damping`` | 0 | O element flexion (compression) damping c_flex | ``damping_bounds`` | N·s/m |
    | ``damping`` | 1 | O element extension (traction) damping c_ext | ``damping_bounds`` | N·s/m |
    | ``hip+damping`` | 0, 1, 2 | hip torque, c_flex, c_ext | as above | |

    Damping maps linearly: ``c = lo + (a + 1)/2 · (hi − lo)``;
    :meth:`nominal_action` gives the action of the model's own damping.

    ## Observation space

    A float64 vector with a named layout (:mod:`amputee_gym.env.observations`, whose
    table lists the entries): ``env.unwrapped.observation_names`` is the tuple of names
    in order, and ``env.unwrapped.obs_index(name)`` the index of one; 18 entries for the
    default model (leg segment angles and rates from the slope normal, the prosthetic
    knee's flexion, the hydraulic's length and rate, each foot's stance, the time since
    heel strike, the hip's velocity and height, the slope).

    ## Rewards

    ``reward_weights={name: weight}`` over the registered terms
    (:mod:`amputee_gym.env.rewards`); per control step of length Δ the reward is the
    sum of the weighted terms with non-zero weight, each reported in
    ``info["reward_terms"]``:

    | name | term | unit | default weight |
    |---|---|---|---|
    | ``forward`` | hip speed along the slope over Δ | m/s | 1.0 |
    | ``energy`` | −(positive actuator power + hydraulic dissipation) / (m g) | m/s | 1.0 |
    | ``alive`` | 1 unless the step ends in a fall | 1 | 0.1 |
    | ``step_length`` | Σ L² at heel strikes, L the step length clipped to [0, leg length] | m² | 0 |
    | ``impact`` | −(kinetic energy the heel strikes took) / (m g Δ) | m/s | 0 |
    | ``lead`` | −M_g/(m g) about the single stance foot: the centre of mass's lead | m | 0 |

    Weights are finite numbers >= 0 (each term's sign is built in). The per-term
    keywords ``forward_reward_weight``, ``energy_cost_weight``, ``alive_bonus``,
    ``step_length_reward_weight``, ``impact_loss_weight`` and ``lead_reward_weight`` are
    refused with an error naming their key in ``reward_weights``.

    ## Info

    The core's keys (:data:`amputee_gym.env.core.INFO_KEYS`, the same in both envs:
    speed, powers, work, distance, cost of transport, solver steps, heel strikes, the
    ground reaction, time), and ``knee_stop_events``. ``ground_reaction_N`` is (feet, 2):
    the ground's force on each foot along and normal to the slope, in the order of
    :attr:`foot_names`, zero in swing. On steps where something happened ``events``, a
    list of (t [s], kind, name); on a fall ``termination``; on a solver failure
    ``sim_failure``. At the episode's end (a termination, or the time limit's
    truncation through :class:`~amputee_gym.env.gait_info.GaitReportAtEnd`) ``gait``, the
    gait lab's report (:meth:`gait_report`, ``docs/gait_measures.md``).

    ## Reset

    ``reset(seed=…)`` starts from the model's placed start (its stable passive cycle on
    its own slope) with ``reset_noise_scale`` noise; ``reset(options={"state": s})``
    starts from the simulator state ``s`` instead (a gait's section state, say, as the
    ``powered_gait`` baseline of ``train/evaluate.py`` does), with the same noise. ``s``
    must be a state of this model: arrays of its sizes, finite numbers, known names in
    its active set, one foot pinned, its constraints met to :data:`STATE_CONSTRAINT_TOL`.

    ## Episode end

    - **terminated** on a fall (:mod:`amputee_gym.env.termination`): the hip below
      ``fall_height`` × leg length, a node that is not a foot below the ground, or a
      knee flexed past ``max_knee_flexion``; and on a solver failure
      (``info["sim_failure"]`` says why; ``step`` never raises it, and the observation
      stays finite);
    - **truncated** by the time limit (registered: 1000 steps of 0.02 s = 20 s).

    ## Arguments

    Declared, with their defaults, units and checks, in
    :class:`~amputee_gym.env.config.AmputeeWalkConfig` (the table of
    ``docs/environments.md``). Of note: the passive cycle survives a
    ``reset_noise_scale`` of 0.003, and half its episodes fall at 0.005;
    ``blas_threads=1`` (the default) limits the process's BLAS pools to one thread, which
    suits env worker processes; ``gait_samples=False`` leaves the gait report's sampled
    measures (knee angles, toe clearances, gait-cycle curves) NaN and the physics as it
    is. Each bad argument raises ValueError (TypeError for an unknown keyword) naming it
    and what would be valid.

    ## Version history

    - v1: the state API is one record (:class:`~amputee_gym.env.core.EpisodeState`), the
      info one schema with the trunk walker's (:data:`~amputee_gym.env.core.INFO_KEYS`;
      ``cost_of_transport`` absent until the hip has moved forward); the dynamics,
      observations and rewards are v0's, bit for bit (``tests/test_reference_runs.py``).
    - v0: first release. The reward's weights are one argument, ``reward_weights``, and
      ``info["reward_terms"]`` holds the terms with non-zero weight.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}
    ENV_ID = "AmputeeWalk-v1"
    INFO_EXTRAS = ("knee_stop_events",)
    EPISODE = Episode
    CONFIG = AmputeeWalkConfig

    def __init__(self, model: str = "amputee_walker", action_mode: str = "hip",
                 slope_deg: float | tuple[float, float] | None = (2.0, 2.5), control_dt: float = 0.02,
                 sim_dt: float = 2e-3, reward_weights: dict[str, float] | None = None,
                 max_hip_torque: float | None = None, damping_bounds: tuple[float, float] = (0.0, 3000.0),
                 reset_noise_scale: float = 0.002, randomize: dict[str, float] | None = None,
                 action_noise: float = 0.0,
                 fall_height: float = FALL_HEIGHT, max_knee_flexion: float = MAX_KNEE_FLEXION_RAD,
                 render_mode: str | None = None, formulation: str = "reduced", solver: dict[str, Any] | None = None,
                 blas_threads: int | None = 1, gait_samples: bool = True, info_keys: list[str] | None = None,
                 **renamed: Any):
        self._kwargs = {k: v for k, v in locals().items() if k not in ("self", "renamed", "__class__")}
        for key in renamed:
            if key in RENAMED_KEYWORDS:
                raise TypeError(f"{key!r} is not an argument of AmputeeWalk-v1: the reward weights are "
                                f"reward_weights={{{RENAMED_KEYWORDS[key]!r}: ...}}")
            raise TypeError(f"AmputeeWalkEnv got an unexpected keyword argument {_short(key)}")
        n_sub = check_timing(control_dt, sim_dt)
        args = checked_arguments(self.CONFIG, self._kwargs)
        check_common(render_mode, self.metadata["render_modes"], gait_samples, formulation, blas_threads)
        check_fall_limits(fall_height, max_knee_flexion)
        self._set_info_keys(info_keys)
        damping_bounds, extra = args["damping_bounds"], args["solver"]
        self.reward = Reward(args["reward_weights"])
        self.reward.check_env(self)
        self.reset_noise_scale, self.randomize = args["reset_noise_scale"], args["randomize"]
        self.action_noise = args["action_noise"]
        self.model = load_model(model)
        self.reward.check_model(self.model)
        self.model_name = self.model.name
        if self.model.walker is None:
            raise ValueError(f"model {self.model.name!r} has no walker: section (legs, feet, hip); AmputeeWalk "
                             "needs a walker model")
        self.cs = compile_model(self.model, formulation)
        self.sim = Simulator(self.cs, Settings(dt=sim_dt, **extra))
        self.control_dt = float(control_dt)
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.control_dt))}
        self.n_substeps = n_sub
        self.slope_range = _check_slope(slope_deg, self.model.slope)
        m, cs = self.model, self.cs
        self.actions = build_action_mode(action_mode, m, cs, {"max_hip_torque": max_hip_torque,
                                                               "damping_bounds": damping_bounds})
        self.action_mode = action_mode
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.actions.size,), dtype=np.float32)
        hip = self.actions.part(HipTorque)
        #: the action's hip torque entry, or None when the action mode sets none
        self.hip_entry = hip[1] if hip else None
        self.hip = m.hip_actuator
        if max_hip_torque is not None and not (_is_number(max_hip_torque) and max_hip_torque > 0):
            raise ValueError(f"max_hip_torque={max_hip_torque!r} (N m) must be a positive finite number")
        self.max_hip_torque = hip[0].max_torque_Nm if hip else (
            float(max_hip_torque) if max_hip_torque is not None else (self.hip.limit if self.hip else 0.0))
        self.damping_bounds = damping_bounds
        self.hydraulics = hydraulic_elements(m)
        self._leg_length = m.walker.leg_length_m
        #: the fall check (amputee_gym/env/termination.py)
        self.falls = env_fall_check(m, cs, fall_height, max_knee_flexion)
        self.fall_height = self.falls.hip_min_m
        self.max_knee_flexion = self.falls.max_knee_flexion_rad
        self.render_mode = render_mode
        self._hip_x = self.hip_x_index = self.falls.indices.hip_x
        self.obs_layout = ObservationLayout(m, cs, self._hip_x, self.hydraulics[0] if self.hydraulics else None)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(self.obs_layout),), dtype=np.float64)
        self.observation_names = self.obs_layout.names
        self.segments = self.obs_layout.segments
        self._feet = m.feet
        #: the feet, in the order of ``info["ground_reaction_N"]``'s rows
        self.foot_names = [f.name for f in self._feet]
        #: index of the observation's time since the last heel strike [s]
        self.t_heel_index = self.obs_layout.index("time_since_heel_strike")
        self.total_mass = m.total_mass
        self.weight_N = self.total_mass * m.gravity
        #: the gait lab's record of the episode (amputee_gym/gait_lab/walker.py)
        self.gait = WalkerGaitTracker(self.sim, samples=gait_samples)
        self._base_state: State | None = None
        self._viewer = None
        self.episode = Episode()
        self._events_seen = 0
        self.last_action = np.zeros(self.action_space.shape, dtype=np.float64)
        # the arguments a copy is rebuilt from: the env's own, so that a caller who later
        # changes a mapping it passed changes neither this env nor its copies
        self._kwargs = copy.deepcopy(self._kwargs)

    # ---------------------------------------------------------------------------------
    @property
    def slope(self) -> float:
        """The episode's slope [rad]."""
        return self.episode.slope

    def _apply_action(self, action: np.ndarray, p: np.ndarray) -> None:
        self.actions.apply(self._checked_action(action), p)

    # ---------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode. ``options={"state": s}`` starts it from the simulator state
        ``s`` of this model (a section state of a gait, say: one foot pinned at x = 0)
        instead of the model's placed start; the slope, the randomisation and the reset
        noise apply to it as to the default start."""
        super().reset(seed=seed)
        rng = self.np_random
        sim, cs = self.sim, self.cs
        slope = math.radians(rng.uniform(*self.slope_range)) if self.slope_range[1] > self.slope_range[0] else \
            math.radians(self.slope_range[0])
        if self._base_state is None:
            self._base_state = sim.initial_state()
        base = self._start_from(options)
        p = base.p.copy()
        gx, gy = self.model.gravity_vector(slope)
        p[cs.param("gravity.x")], p[cs.param("gravity.y")] = gx, gy
        scale_parameters(self.randomize, self.model, self.cs, self.hydraulics, p, rng)
        z, zd = base.z.copy(), base.zd.copy()
        z, zd = self._noisy_start(rng, z, zd, p, base.active)
        self._apply_action(self.nominal_action(), p)
        sim.reset(sim.make_state(z, zd, p, base.active))
        q = sim.aux()["q"]
        pinned = [f for f in self._feet if f.name in base.active]
        self.episode = Episode(slope=slope, stance_x=float(q[cs.index(pinned[0].node, "x")]) if pinned
                               else float("nan"))
        self._events_seen = 0
        self.gait.reset_streams(sim.state, slope)
        self.last_action = np.zeros(self.action_space.shape, dtype=np.float64)
        return self._get_obs(), {"slope_rad": slope}

    def _start_from(self, options: dict | None) -> State:
        s = self._state_option(options)
        if s is None:
            return self._base_state
        pinned = [f.name for f in self._feet if f.name in s.active]
        if len(pinned) != 1:
            raise ValueError(f"reset option 'state' has feet {pinned} pinned; an episode starts in single stance")
        return s

    def gravity_lead_m(self) -> float:
        """−M_g/(m g) [m] about the single stance foot (0 in double support or flight)."""
        s = self.sim.state
        if s is None:
            raise RuntimeError("call reset() before gravity_lead_m()")
        pinned = [f for f in self._feet if f.name in s.active]
        if len(pinned) != 1:
            return 0.0
        aux = self.sim.aux()  # the step's own aux: no second evaluation
        q, qd = aux["q"], aux["qd"]
        i = self.cs.index(pinned[0].node, "x")
        _, Mg = angular_momentum(self.sim, s, (float(q[i]), float(q[i + 1])), q, qd)
        return -Mg / (self.total_mass * self.model.gravity)

    def _get_obs(self) -> np.ndarray:
        s = self.sim.state
        aux = self.sim.aux()
        return self.obs_layout.fill(aux["q"], aux["qd"], s.active, s.t - self.episode.t_heel, self.episode.slope)

    # ---- the step's hooks (core.WalkerEnvCore.step_jobs) --------------------------------
    def _apply_controls(self, action: Any, p: np.ndarray) -> None:
        self._apply_action(action, p)

    def _book_step(self, aux: dict, events: list) -> tuple[list[float], float]:
        """The located events' heel strikes and knee-stop engagements (:meth:`Episode.book_events`)."""
        if events:
            self.gait.on_events(events)
        return self.episode.book_events(events)

    def _health(self, aux: dict, solver_error: str | None) -> tuple[bool, bool, dict[str, Any]]:
        """(terminated, healthy for the reward, info entries): a fall (the fall check's
        reason) or a solver failure ends the episode; the alive term pays on a solver
        failure, which is not the walker's fall."""
        reason = self.falls.reason(aux["q"]) if solver_error is None else "solver failure"
        terminated = reason is not None
        ends: dict[str, Any] = {}
        if terminated:
            ends["termination"] = reason
        if solver_error is not None:
            ends["sim_failure"] = solver_error
        return terminated, not (terminated and solver_error is None), ends

    def _ground_reaction_rows(self, aux: dict) -> np.ndarray:
        """Each foot's ground reaction (along, normal to the slope) [N]: minus its pin's
        multipliers while pinned, zero in swing."""
        s, cs = self.sim.state, self.cs
        grf = np.zeros((len(self._feet), 2))
        for k, f in enumerate(self._feet):
            if f.name in s.active:
                for r, c in zip(cs.pin_rows[f.name], f.coords):
                    grf[k, 0 if c == "x" else 1] = -s.lam[r]
        return grf

    def _info_extras(self) -> dict[str, Any]:
        return {"knee_stop_events": self.episode.knee_events}

    def _after_step(self) -> None:
        if self.render_mode == "human":
            self.render()

    def gait_report(self) -> dict[str, Any]:
        """The gait lab's report of the episode so far (``info["gait"]`` at its end;
        ``docs/gait_measures.md`` defines each entry)."""
        if self.sim.state is None:
            raise RuntimeError("call reset() before gait_report()")
        ep = self.episode
        return self.gait.report(positive_work_J=ep.positive_work, hydraulic_J=ep.hydraulic_work,
                                distance_m=ep.distance)

    # ---------------------------------------------------------------------------------
    def _restore(self, state: EpisodeState) -> np.ndarray:
        self.gait.reset_streams(self.sim.state, self.episode.slope)
        return self._get_obs()

    # ---------------------------------------------------------------------------------
    def render(self):
        if not self._ready_to_render():
            return None
        from .render import draw_walker

        img = draw_walker(self.model, self.cs, self.sim.state, self.slope)
        if self.render_mode == "rgb_array":
            return img
        from .render import HumanViewer

        if self._viewer is None:
            self._viewer = HumanViewer()
        self._viewer.show(img)
        return None

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
            self._viewer = None
