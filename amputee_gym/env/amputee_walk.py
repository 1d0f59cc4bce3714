"""``AmputeeWalk-v0``: hip-torque and prosthesis-damping control of the amputee walker."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from threadpoolctl import threadpool_limits
from gymnasium import spaces

from ..equations.compiled import compile_model
from ..model.elements import OttoBock
from ..model.loader import load_model
from ..solver.hht import Settings, SolverError, active_rows
from ..solver.simulator import Simulator
from ..solver.start import correct_positions, project_velocities
from ..solver.state import State
from ..walkers.gait import FALL_HEIGHT, MAX_KNEE_FLEXION_RAD, fall_indices
from ..walkers.momentum import angular_momentum

ACTION_MODES = ("hip", "damping", "hip+damping")


class AmputeeWalkEnv(gym.Env):
    r"""A passive-dynamic amputee walker on a slope, with hip torque and/or the
    prosthesis's hydraulic damping as actions.

    The walker (``configs/models/amputee_walker.yaml``) is a trunkless 75 kg, 1.75 m
    model: a sound leg with a knee stop, and a transfemoral prosthesis with a four-bar
    knee, the Otto Bock hydraulic element O and the EBS spring. With no action it
    walks passively down its slope on a stable stride cycle; the agent's job is to
    walk farther, faster, or more cheaply than that.

    ## Action space

    A ``Box(-1, 1)``, scaled internally:

    | mode | index | meaning | range | unit |
    |---|---|---|---|---|
    | ``hip`` | 0 | hip torque between the thighs (+ swings the prosthetic thigh forward) | ±``max_hip_torque`` | N·m |
    | ``damping`` | 0 | O element flexion (compression) damping c_flex | ``damping_bounds`` | N·s/m |
    | ``damping`` | 1 | O element extension (traction) damping c_ext | ``damping_bounds`` | N·s/m |
    | ``hip+damping`` | 0, 1, 2 | hip torque, c_flex, c_ext | as above | |

    Damping maps linearly: ``c = lo + (a + 1)/2 · (hi − lo)``;
    :meth:`nominal_action` gives the action of the model's own damping.

    ## Observation space

    A fixed-length float64 vector (for the default model, 18 entries):

    | index | observation | unit |
    |---|---|---|
    | 0–3 | angles of thigh_sound, shank_sound, socket, pylon from the slope normal | rad |
    | 4–7 | their angular rates | rad/s |
    | 8 | prosthetic knee flexion θ_socket − θ_pylon | rad |
    | 9, 10 | hydraulic length and its rate | m, m/s |
    | 11, 12 | stance indicator: sound foot pinned, prosthetic foot pinned | 0/1 |
    | 13 | time since the last heel strike | s |
    | 14, 15 | hip velocity along and normal to the slope | m/s |
    | 16 | hip height above the slope | m |
    | 17 | slope | rad |

    For other walker models the angle block lists the elements of ``meta.legs`` and
    the prosthesis block is present only if the model has an O element.

    ## Rewards

    Per control step of length Δ (``control_dt``):

    ``r = w_forward · v − w_energy · (P_act⁺ + P_hyd) / (m g) + w_alive``

    - ``v`` [m/s]: hip displacement along the slope over Δ, divided by Δ;
    - ``P_act⁺`` [W]: positive actuator power, averaged over Δ (negative work is not
      refunded);
    - ``P_hyd`` [W]: power dissipated by the prosthesis's hydraulic damping, averaged;
    - ``m g`` [N]: the walker's weight, so the energy term is in m/s like ``v``, and
      their ratio is a mechanical cost of transport;
    - optionally ``+ w_step · L²`` at each heel strike, ``L`` [m] being the new foot's
      distance along the slope ahead of the old stance foot, clipped to [0, leg length]
      (``step_length_reward_weight`` [1/m²], default 0: off). Summed over a walk it is
      ``w_step · L̄ ·`` distance, so at one speed it favours fewer, longer steps: shaping
      against the short shuffling steps (0.23 m) that PPO policies on level ground
      otherwise settle into. A term linear in ``L`` would only repeat ``w_forward · v``.
    - optionally ``− w_impact · ΔT_impact / (m g Δ)`` on a step with heel strikes,
      ``ΔT_impact`` [J] being the kinetic energy the strikes took
      (``impact_loss_weight``, default 0: off), in m/s like the energy term. What each
      strike loses, the walker must earn back (``scripts/momentum_budget.py``); this
      term asks for gentler strikes directly.
    - optionally ``+ w_lead · (−M_g / (m g))`` in single stance, ``M_g`` [N·m] being
      gravity's moment about the stance foot at the end of the control step
      (``lead_reward_weight`` [1/s], default 0: off). On level ground ``−M_g/(m g)`` is
      the centre of mass's lead over the stance foot [m]; in a steady gait its mean pays
      the strikes' angular-momentum loss, so it is the quantity a faster gait needs more
      of (``scripts/momentum_budget.py``).

    Weights are constructor arguments; every term is in ``info["reward_terms"]``.

    ## Info

    ``reward_terms`` (dict of the reward's terms), ``velocity_m_s``,
    ``actuator_power_W``, ``hydraulic_power_W``, ``distance_m``, ``cost_of_transport``,
    ``positive_actuator_work_J``, ``hydraulic_work_J``, ``steps`` (simulation steps),
    ``heel_strikes``, ``knee_stop_events``, ``time_s``, ``ground_reaction_N`` (array of
    shape (feet, 2): the ground's force on each foot along and normal to the slope, in
    the order of :attr:`foot_names`, zero in swing); on steps where something happened,
    ``events``: a list of (t [s], kind, name); on a fall ``termination``; on a solver
    failure ``sim_failure``. Kept to flat numbers and arrays: gymnasium's vector envs
    merge every key of every worker's info at every step (measured: the info costs
    17-19 % of one async worker's throughput; flattening it won back 2 %).

    ## Reset

    ``reset(seed=…)`` starts from the model's placed start (its stable passive cycle on
    its own slope) with ``reset_noise_scale`` noise; ``reset(options={"state": s})``
    starts from the simulator state ``s`` instead (a gait's section state, say, as the
    ``powered_gait`` baseline of ``train/evaluate.py`` does), with the same noise.

    ## Episode end

    - **terminated** on a fall: the hip below ``fall_height`` × leg length, a node that
      is not a foot below the ground, or a knee flexed past ``max_knee_flexion``; and
      on a solver failure (``info["sim_failure"]`` says why; ``step`` never raises it,
      and the observation stays finite);
    - **truncated** by the time limit (registered: 1000 steps of 0.02 s = 20 s).

    ## Arguments

    ``model`` (name or path), ``action_mode``, ``slope_deg`` (a number, or a
    ``(low, high)`` range sampled per episode), ``control_dt`` [s], ``sim_dt`` [s],
    ``forward_reward_weight``, ``energy_cost_weight``, ``alive_bonus``,
    ``step_length_reward_weight`` [1/m²], ``impact_loss_weight``, ``lead_reward_weight`` [1/s], ``max_hip_torque`` [N·m],
    ``damping_bounds`` [N·s/m], ``reset_noise_scale``
    (uniform noise on angles [rad] and rates [rad/s] of the start state; the passive
    cycle survives 0.003, half its episodes fall at 0.005),
    ``blas_threads`` (default 1: the process's BLAS thread pools are limited to one
    thread, which suits env worker processes; None leaves them alone),
    ``formulation`` (``"reduced"``, the default, or ``"full"`` absolute coordinates),
    ``solver`` (overrides of the HHT settings: alpha, tolerances, max_iter, max_cuts),
    ``randomize`` (``{"hat_mass": 0.1}`` scales the trunk mass by U(1 ± 0.1), likewise
    ``foot_mass``; ``{"damping": 0.2}`` the nominal damping), ``render_mode``.

    ## Version history

    - v0: first release.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 50}

    def __init__(self, model: str = "amputee_walker", action_mode: str = "hip",
                 slope_deg: float | tuple[float, float] | None = (2.0, 2.5), control_dt: float = 0.02,
                 sim_dt: float = 2e-3, forward_reward_weight: float = 1.0, energy_cost_weight: float = 1.0,
                 alive_bonus: float = 0.1, max_hip_torque: float | None = None,
                 damping_bounds: tuple[float, float] = (0.0, 3000.0), reset_noise_scale: float = 0.002,
                 randomize: dict[str, float] | None = None, fall_height: float = FALL_HEIGHT,
                 max_knee_flexion: float = MAX_KNEE_FLEXION_RAD, render_mode: str | None = None,
                 formulation: str = "reduced", solver: dict[str, Any] | None = None,
                 step_length_reward_weight: float = 0.0, blas_threads: int | None = 1,
                 impact_loss_weight: float = 0.0, lead_reward_weight: float = 0.0):
        self._kwargs = dict(model=model, action_mode=action_mode, slope_deg=slope_deg, control_dt=control_dt,
                            sim_dt=sim_dt, forward_reward_weight=forward_reward_weight,
                            energy_cost_weight=energy_cost_weight, alive_bonus=alive_bonus,
                            max_hip_torque=max_hip_torque, damping_bounds=damping_bounds,
                            reset_noise_scale=reset_noise_scale, randomize=randomize, fall_height=fall_height,
                            max_knee_flexion=max_knee_flexion, render_mode=render_mode, formulation=formulation,
                            solver=solver, step_length_reward_weight=step_length_reward_weight,
                            blas_threads=blas_threads, impact_loss_weight=impact_loss_weight,
                            lead_reward_weight=lead_reward_weight)
        if action_mode not in ACTION_MODES:
            raise ValueError(f"action_mode={action_mode!r}; valid: {ACTION_MODES}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode={render_mode!r}; valid: {self.metadata['render_modes']} or None")
        if not (control_dt > 0 and sim_dt > 0 and control_dt >= sim_dt):
            raise ValueError(f"control_dt={control_dt} s and sim_dt={sim_dt} s must be positive, control_dt >= sim_dt")
        n_sub = control_dt / sim_dt
        if abs(n_sub - round(n_sub)) > 1e-9:
            raise ValueError(f"control_dt={control_dt} s must be a whole number of sim_dt={sim_dt} s steps")
        lo, hi = damping_bounds
        if not (0 <= lo < hi):
            raise ValueError(f"damping_bounds={damping_bounds} must satisfy 0 <= low < high (N s/m)")
        if blas_threads is not None:
            if int(blas_threads) < 1:
                raise ValueError(f"blas_threads={blas_threads} must be >= 1, or None to leave BLAS alone")
            # the event solves are small dense systems; BLAS threads only contend with the
            # other env workers (measured: a 206-unknown solve 0.6 ms on one thread, 2-39 ms
            # on two under load). Process-wide, as every thread limit is.
            threadpool_limits(limits=int(blas_threads), user_api="blas")
        self.model = load_model(model)
        self.model_name = self.model.name
        self.cs = compile_model(self.model, formulation)
        extra = dict(solver or {})
        bad = set(extra) - {"alpha", "tol_q", "tol_h", "tol_r", "max_iter", "max_cuts", "newton"}
        if bad:
            raise ValueError(f"solver settings {sorted(bad)} unknown; valid: alpha, tol_q, tol_h, tol_r, max_iter, max_cuts, newton")
        self.sim = Simulator(self.cs, Settings(dt=sim_dt, **extra))
        self.action_mode = action_mode
        self.control_dt = float(control_dt)
        self.n_substeps = int(round(n_sub))
        self.w_forward, self.w_energy, self.w_alive = forward_reward_weight, energy_cost_weight, alive_bonus
        if not (math.isfinite(step_length_reward_weight) and step_length_reward_weight >= 0):
            raise ValueError(f"step_length_reward_weight={step_length_reward_weight} (1/m^2) must be finite and >= 0")
        self.w_step = float(step_length_reward_weight)
        if not (math.isfinite(impact_loss_weight) and impact_loss_weight >= 0):
            raise ValueError(f"impact_loss_weight={impact_loss_weight} must be finite and >= 0")
        self.w_impact = float(impact_loss_weight)
        if not (math.isfinite(lead_reward_weight) and lead_reward_weight >= 0):
            raise ValueError(f"lead_reward_weight={lead_reward_weight} (1/s) must be finite and >= 0")
        self.w_lead = float(lead_reward_weight)
        self.damping_bounds = (float(lo), float(hi))
        self.reset_noise_scale = float(reset_noise_scale)
        self.randomize = dict(randomize or {})
        for k in self.randomize:
            if k not in ("hat_mass", "foot_mass", "damping"):
                raise ValueError(f"randomize key {k!r}; valid: 'hat_mass', 'foot_mass', 'damping'")
        if isinstance(slope_deg, (tuple, list)):
            self.slope_range = (float(slope_deg[0]), float(slope_deg[1]))
        else:
            s = math.degrees(self.model.slope) if slope_deg is None else float(slope_deg)
            self.slope_range = (s, s)
        if not (-10 <= self.slope_range[0] <= self.slope_range[1] <= 10):
            raise ValueError(f"slope_deg={slope_deg}: slopes must lie in [-10, 10] degrees, low <= high")
        self._leg_length = float(self.model.meta.get("leg_length_m", 1.0))
        self.fall_height = fall_height * self._leg_length
        self.max_knee_flexion = float(max_knee_flexion)
        self.render_mode = render_mode

        m = self.model
        self.hip = next((a for a in m.actuators if a.kind == "torque"), None)
        self.hydraulics = [el for el in m.elements if isinstance(el, OttoBock)]
        if "hip" in action_mode and self.hip is None:
            raise ValueError(f"model {m.name!r} has no torque actuator; action_mode {action_mode!r} needs one")
        if "damping" in action_mode and not self.hydraulics:
            raise ValueError(f"model {m.name!r} has no O element; action_mode {action_mode!r} needs one")
        self.max_hip_torque = float(max_hip_torque if max_hip_torque is not None else (self.hip.limit if self.hip else 0.0))
        n_act = {"hip": 1, "damping": 2, "hip+damping": 3}[action_mode]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)

        legs = m.meta.get("legs") or {}
        self.leg_names = list(legs)
        self.segments = [e for elems in legs.values() for e in elems
                         if hasattr(m.element(e), "la")]  # bodies with an axis
        cs = self.cs
        self._seg_theta = [cs.index(m.element(e).nodes[1], "theta") for e in self.segments]
        self._feet = m.feet
        #: the feet, in the order of ``info["ground_reaction_N"]``'s rows
        self.foot_names = [f.name for f in self._feet]
        self._foot_nodes = {f.node for f in self._feet}
        fall = fall_indices(m, cs)  # what _fallen watches, shared with the powered-gait search
        self._hip_node = fall.hip_node
        pros = legs.get("prosthetic")
        self._pknee = (cs.index(m.element(pros[0]).nodes[1], "theta"), cs.index(m.element(pros[1]).nodes[1], "theta")) \
            if pros and len(pros) >= 2 else None
        self._knees = list(fall.knees.values())
        self._hip_x = fall.hip_x
        self._seg_theta = np.array(self._seg_theta, dtype=np.intp)
        # runtime parameter slots the actions write
        self._p_hip = cs.param(f"{self.hip.name}.u") if "hip" in action_mode else None
        self._p_damping = [(cs.param(f"{o.name}.c_flex"), cs.param(f"{o.name}.c_ext")) for o in self.hydraulics] \
            if "damping" in action_mode else []
        self._hyd_ends = (cs.index(self.hydraulics[0].nodes[0], "x"), cs.index(self.hydraulics[0].nodes[2], "x")) \
            if self.hydraulics else None
        self._non_foot_y = fall.non_foot_y
        n_obs = 2 * len(self.segments) + (3 if self.hydraulics and self._pknee else 0) + len(self._feet) + 1 + 3 + 1
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        #: index of the observation's time since the last heel strike [s]
        self.t_heel_index = n_obs - 5
        self.total_mass = float(cs.masses.reshape(-1, 3)[:, 0].sum())
        self._base_state: State | None = None
        self._viewer = None
        self._reset_bookkeeping()

    # ---------------------------------------------------------------------------------
    def _reset_bookkeeping(self) -> None:
        self.t_heel = 0.0
        self.distance = 0.0
        self.energy_spent = 0.0
        self.positive_work = 0.0
        self.hydraulic_work = 0.0
        self.heel_strikes = 0
        self.knee_events = 0
        self._events_seen = 0
        self.last_action = np.zeros(self.action_space.shape, dtype=np.float64)

    def nominal_action(self) -> np.ndarray:
        """The action with zero hip torque and the model's own damping."""
        lo, hi = self.damping_bounds
        a = []
        if "hip" in self.action_mode:
            a.append(0.0)
        if "damping" in self.action_mode:
            o = self.hydraulics[0]
            a += [2 * (o.c_flex - lo) / (hi - lo) - 1, 2 * (o.c_ext - lo) / (hi - lo) - 1]
        return np.array(a, dtype=np.float32)

    def _apply_action(self, action: np.ndarray, p: np.ndarray) -> None:
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action has shape {a.shape}; {self.action_mode!r} mode needs {self.action_space.shape}")
        vals = a.tolist()  # at most 3 numbers: Python arithmetic beats numpy's per-call cost
        for x in vals:
            if not math.isfinite(x):
                raise ValueError(f"action {vals} contains NaN or infinity; actions must be finite numbers in [-1, 1]")
        vals = [min(max(x, -1.0), 1.0) for x in vals]
        self.last_action = np.array(vals)
        k = 0
        if self._p_hip is not None:
            p[self._p_hip] = vals[0] * self.max_hip_torque
            k = 1
        if self._p_damping:
            lo, hi = self.damping_bounds
            for i_flex, i_ext in self._p_damping:
                p[i_flex] = lo + (vals[k] + 1) / 2 * (hi - lo)
                p[i_ext] = lo + (vals[k + 1] + 1) / 2 * (hi - lo)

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
        self.slope = slope
        if self._base_state is None:
            self._base_state = sim.initial_state()
        base = self._start_from(options)
        p = base.p.copy()
        gx, gy = self.model.gravity_vector(slope)
        p[cs.param("gravity.x")], p[cs.param("gravity.y")] = gx, gy
        for key, scale in self.randomize.items():
            if key == "hat_mass" and f"{self._hat_name()}.m" in cs.param_index:
                i = cs.param(f"{self._hat_name()}.m")
                p[i] = cs.param_defaults[i] * rng.uniform(1 - scale, 1 + scale)
            elif key == "foot_mass":
                for f in self.model.elements:
                    if f.name.startswith("foot") and f"{f.name}.m" in cs.param_index:
                        i = cs.param(f"{f.name}.m")
                        p[i] = cs.param_defaults[i] * rng.uniform(1 - scale, 1 + scale)
            elif key == "damping":
                for o in self.hydraulics:
                    for c in ("c_flex", "c_ext"):
                        i = cs.param(f"{o.name}.{c}")
                        p[i] = cs.param_defaults[i] * rng.uniform(1 - scale, 1 + scale)
        z, zd = base.z.copy(), base.zd.copy()
        if self.reset_noise_scale > 0:
            ang = np.array([nm.endswith(".theta") for nm in cs.z_names])
            z[ang] += rng.uniform(-self.reset_noise_scale, self.reset_noise_scale, ang.sum())
            zd[ang] += rng.uniform(-self.reset_noise_scale, self.reset_noise_scale, ang.sum())
            rows = active_rows(cs, base.active)
            z, _ = correct_positions(cs, z, p, rows)
            zd = project_velocities(cs, z, cs.phi_jacobian(z, p) @ zd, np.ones(cs.nq, dtype=bool), p, rows)
        self._apply_action(self.nominal_action(), p)
        sim.reset(sim.make_state(z, zd, p, base.active))
        self._reset_bookkeeping()
        self._nominal_p = p.copy()
        self._x_hip = self._hip_xy()[0]
        q, _ = self._q_qd()
        pinned = [f for f in self._feet if f.name in base.active]
        self._stance_x = float(q[cs.index(pinned[0].node, "x")]) if pinned else float("nan")
        self._first_obs_time = 0.0
        obs = self._obs()
        return obs, {"slope_rad": slope}

    def _start_from(self, options: dict | None) -> State:
        if not options:
            return self._base_state
        unknown = set(options) - {"state"}
        if unknown:
            raise ValueError(f"reset options {sorted(unknown)} unknown; valid: 'state' (a simulator State)")
        s = options["state"]
        if not isinstance(s, State):
            raise ValueError(f"reset option 'state' is a {type(s).__name__}; give a simulator State "
                             "(amputee_gym.solver.state.State) of this env's model")
        if s.z.shape != (self.cs.n,) or s.p.shape != self.cs.param_defaults.shape:
            raise ValueError(f"reset option 'state' has {s.z.size} coordinates and {s.p.size} parameters; the "
                             f"env's model {self.model_name!r} has {self.cs.n} and {self.cs.param_defaults.size}")
        pinned = [f.name for f in self._feet if f.name in s.active]
        if len(pinned) != 1:
            raise ValueError(f"reset option 'state' has feet {pinned} pinned; an episode starts in single stance")
        return s

    def _hat_name(self) -> str:
        return next((el.name for el in self.model.elements if el.name == "hat"), "hat")

    def _q_qd(self) -> tuple[np.ndarray, np.ndarray]:
        """Absolute q and q̇ of the current state (from the step's own aux when it has one)."""
        aux = self.sim.aux()
        return aux["q"], aux["qd"]

    def _lead(self) -> float:
        """−M_g/(m g) [m] about the single stance foot (0 in double support or flight)."""
        s = self.sim.state
        pinned = [f for f in self._feet if f.name in s.active]
        if len(pinned) != 1:
            return 0.0
        q, qd = self._q_qd()  # the step's own aux: no second evaluation
        i = self.cs.index(pinned[0].node, "x")
        _, Mg = angular_momentum(self.sim, s, (float(q[i]), float(q[i + 1])), q, qd)
        return -Mg / (self.total_mass * self.model.gravity)

    def _hip_xy(self) -> np.ndarray:
        q, _ = self._q_qd()
        i = self._hip_x
        return q[i:i + 2]

    def _hydraulic_length(self, q: np.ndarray, qd: np.ndarray) -> tuple[float, float]:
        """Length [m] of the first O element and its rate [m/s]."""
        ia, ib = self._hyd_ends
        dx, dy = q[ia] - q[ib], q[ia + 1] - q[ib + 1]
        L = math.hypot(dx, dy)
        return L, (dx * (qd[ia] - qd[ib]) + dy * (qd[ia + 1] - qd[ib + 1])) / L

    def _obs(self) -> np.ndarray:
        s = self.sim.state
        q, qd = self._q_qd()
        out = np.empty(self.observation_space.shape[0])
        ns = len(self._seg_theta)
        out[:ns] = q[self._seg_theta]
        out[ns:2 * ns] = qd[self._seg_theta]
        k = 2 * ns
        if self.hydraulics and self._pknee:
            L, Ld = self._hydraulic_length(q, qd)
            out[k:k + 3] = (q[self._pknee[0]] - q[self._pknee[1]], L, Ld)
            k += 3
        for f in self._feet:
            out[k] = 1.0 if f.name in s.active else 0.0
            k += 1
        i = self._hip_x
        out[k:k + 5] = (s.t - self.t_heel, qd[i], qd[i + 1], q[i + 1], self.slope)
        return out

    def _fallen(self) -> str | None:
        q, _ = self._q_qd()
        if q[self._hip_x + 1] < self.fall_height:
            return "hip below the fall height"
        y = q[self._non_foot_y]
        if y.min() < 0.0:
            low = np.flatnonzero(y < 0.0)
            return f"node {self.model.nodes[self._non_foot_y[low[0]] // 3]} touched the ground"
        for a, b in self._knees:
            if q[a] - q[b] > self.max_knee_flexion:
                return "knee flexed past the limit"
        return None

    def step(self, action):
        sim, cs = self.sim, self.cs
        s0 = sim.state
        # positions do not depend on the action's parameters: read before they change.
        # Python floats: the info pickles to vector envs' parents
        x0 = float(self._hip_xy()[0])
        p = s0.p.copy()
        self._apply_action(action, p)
        sim.set_params(p)
        e0 = s0.energy
        solver_error = None
        try:
            sim.advance(self.n_substeps)
        except SolverError as exc:
            solver_error = str(exc)
        e1 = sim.state.energy
        pos_work = e1.positive_actuator_work - e0.positive_actuator_work
        hyd = e1.hydraulic - e0.hydraulic
        ev_new = sim.events[self._events_seen:]
        self._events_seen = len(sim.events)
        step_lengths = []
        impact_J = 0.0
        for ev in ev_new:
            if ev.kind == "heel_strike":
                self.heel_strikes += 1
                impact_J += float(ev.data.get("impact_energy_loss_J", 0.0))
                self.t_heel = ev.t
                x_new = float(ev.data["x"])
                if math.isfinite(self._stance_x):
                    step_lengths.append(x_new - self._stance_x)
                self._stance_x = x_new
            elif ev.kind in ("knee_stop_on", "constraint_on"):
                self.knee_events += 1
        dt = self.control_dt
        x1 = float(self._hip_xy()[0])
        v = (x1 - x0) / dt
        P_act = pos_work / dt
        P_hyd = hyd / dt
        weight = self.total_mass * self.model.gravity
        terms = {"forward": self.w_forward * v, "energy": -self.w_energy * (P_act + P_hyd) / weight,
                 "alive": self.w_alive}
        if self.w_step:
            terms["step_length"] = self.w_step * float(sum(min(max(L, 0.0), self._leg_length) ** 2 for L in step_lengths))
        if self.w_impact:
            terms["impact"] = -self.w_impact * impact_J / (weight * dt)
        if self.w_lead:
            terms["lead"] = self.w_lead * self._lead()
        reward = float(sum(terms.values()))
        self.distance += x1 - x0
        self.energy_spent += (pos_work + hyd)
        self.positive_work += pos_work
        self.hydraulic_work += hyd
        reason = self._fallen() if solver_error is None else "solver failure"
        terminated = reason is not None
        if terminated and solver_error is None:
            terms["alive"] = 0.0
            reward = float(sum(terms.values()))
        s = sim.state
        grf = np.zeros((len(self._feet), 2))
        for k, f in enumerate(self._feet):
            if f.name in s.active:
                for r, c in zip(cs.pin_rows[f.name], f.coords):
                    grf[k, 0 if c == "x" else 1] = -s.lam[r]
        info = {
            "reward_terms": terms, "velocity_m_s": v, "actuator_power_W": P_act, "hydraulic_power_W": P_hyd,
            "distance_m": self.distance, "cost_of_transport": self.energy_spent / (weight * self.distance)
            if self.distance > 1e-9 else float("nan"),
            "positive_actuator_work_J": self.positive_work, "hydraulic_work_J": self.hydraulic_work,
            "steps": s.steps, "heel_strikes": self.heel_strikes, "knee_stop_events": self.knee_events,
            "ground_reaction_N": grf, "time_s": s.t,
        }
        if ev_new:  # only on steps with events: a key less to merge in vector envs on most steps
            info["events"] = [(e.t, e.kind, e.name) for e in ev_new]
        if terminated:
            info["termination"] = reason
        if solver_error is not None:
            info["sim_failure"] = solver_error
        obs = self._obs()
        if not np.all(np.isfinite(obs)):
            info["termination"] = "non-finite state"
            obs = np.nan_to_num(obs, nan=0.0, posinf=0.0, neginf=0.0)
            terminated = True
        if self.render_mode == "human":
            self.render()
        return obs, reward, terminated, False, info

    # ---------------------------------------------------------------------------------
    def get_state(self) -> dict[str, Any]:
        """Everything a step depends on: the simulation state and the episode counters."""
        return {"sim": self.sim.state.copy(), "t_heel": self.t_heel, "distance": self.distance,
                "energy_spent": self.energy_spent, "heel_strikes": self.heel_strikes,
                "positive_work": self.positive_work, "hydraulic_work": self.hydraulic_work,
                "knee_events": self.knee_events, "slope": self.slope}

    def set_state(self, state: dict[str, Any]) -> np.ndarray:
        """Restore a state from :meth:`get_state` (exactly); returns its observation."""
        self.sim.set_state(state["sim"])
        self._events_seen = 0
        self.t_heel, self.distance = state["t_heel"], state["distance"]
        self.energy_spent, self.heel_strikes = state["energy_spent"], state["heel_strikes"]
        self.knee_events, self.slope = state["knee_events"], state["slope"]
        self.positive_work, self.hydraulic_work = state["positive_work"], state["hydraulic_work"]
        return self._obs()

    def __getstate__(self) -> dict[str, Any]:
        st = {"kwargs": self._kwargs, "np_random": self.np_random if self._np_random is not None else None}
        if self.sim.state is not None:
            st["env_state"] = self.get_state()
        return st

    def __setstate__(self, st: dict[str, Any]) -> None:
        self.__init__(**st["kwargs"])
        if st.get("np_random") is not None:
            self._np_random = st["np_random"]
        if "env_state" in st:
            self.set_state(st["env_state"])

    # ---------------------------------------------------------------------------------
    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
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
