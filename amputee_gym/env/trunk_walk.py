"""``AmputeeWalkTrunk-v1``: the amputee walker with a trunk, feet and muscles.

The body is ``amputee_gym/models/amputee_walker_trunk.yaml`` (physics.md §7): Winter's
75 kg, 1.75 m person with a HAT, a sound leg with knee, ankle and foot, and a
transfemoral prosthesis (four-bar knee with the Otto Bock hydraulic O and the EBS
spring, an elastic foot), standing on Hunt–Crossley heel and ball contacts with
stick-slip friction, on level ground or a terrain given at run time. The person's
muscles are PD torque actuators (element P) at both hips, the sound knee and the
sound ankle, limited per direction by isometric strength; the prosthesis has no motor,
only its hydraulic damping, which a microprocessor knee sets.

The env follows Gymnasium's Walker2d-v5 in its parts: :meth:`_get_obs`,
:meth:`is_healthy`, the reward from the registry of :mod:`.rewards`, and
``terminate_when_unhealthy``.
"""

from __future__ import annotations

import copy
import math
from types import MappingProxyType
from typing import Any

import numpy as np
from gymnasium import spaces

from ..equations.compiled import compile_model
from ..gait_lab.contact_walker import ContactGaitTracker
from ..model.loader import load_model
from ..model.terrain import Terrain
from ..solver.hht import Settings
from ..solver.simulator import Simulator
from ..solver.state import State
from ..walkers.falls import FallCheck, FallLimits
from .actions import Damping, hydraulic_elements
from .conditions import PushPoint, TrunkDraws, push_plan_dict
from .config import AmputeeWalkTrunkConfig, checked_arguments
from .checks import check_common, check_timing, short as _short
from .core import EpisodeState, WalkerEnvCore
from .excitations import (EXCITATION_MODES, EXCITATION_RESIDUAL_FRACTION, EXCITATION_RESIDUAL_MODES, ExcitationResidual,
                          MuscleReadout, muscle_elements)
from .muscles import PERSON_MODES, RESIDUAL_FRACTION, TRUNK_ACTION_MODES, check_residual_fraction, standing_angles
from .person import PersonDrive, neural_person
from .randomization import Randomization
from .rewards import Reward, resolve_weights
from .sensing import Sensing
from .terrain_draw import TerrainDraw
from .trunk_body import TrunkBody, TrunkLayout, check_contact_walker, standing_start
from .trunk_episode import TrunkEpisode

#: the HAT's angle from the vertical [rad] outside which the walker has fallen
#: (Walker2d-v5's healthy_angle_range is (−1, 1) rad for its torso)
HEALTHY_HAT_ANGLE_RAD = (-1.0, 1.0)
#: the hip's height above the ground [leg lengths] below which it has fallen
HEALTHY_HIP_HEIGHT = 0.6
#: the largest solver step [s]: the contacts' stiffness needs small steps
MAX_SIM_DT_S = 5e-3


#: the walking start's lead-in [s], and its speed [m/s] without a commanded speed
WALKING_LEAD_IN_S = 4.0
WALKING_START_SPEED_M_S = 1.1
#: the leg (the walker map's label) at whose heel strike after the lead-in the walking
#: start hands over, and the longest it waits for it [s]
WALKING_HANDOVER_LEG = "sound"
WALKING_HANDOVER_WAIT_S = 2.0


def scripted_walking_state(speed_m_s: float, seed: int, env: "AmputeeWalkTrunkEnv | None" = None,
                           action: "np.ndarray | None" = None):
    """The simulator state of the scripted person at its sound leg's first heel strike
    after :data:`WALKING_LEAD_IN_S` of walking the torque walker (``AmputeeWalkTrunk-v1``,
    damping mode, its nominal setting) at ``speed_m_s`` [m/s] from a reset seeded ``seed``:
    the reflex person's walking start. A heel strike is the end of the first control step
    at which the leg's contacts carry more than the gait lab's
    :data:`~amputee_gym.gait_lab.measures.TOE_OFF_FORCE_N` after at least
    :data:`~amputee_gym.gait_lab.measures.MIN_SWING_S` without (a scuff is not a swing's
    end), so that every start begins at one phase of the gait, where at 4 s the phase
    varies with the seed and the speed. The hydraulic stays at its nominal setting (the
    model file's), where the scripted person walks 8 s at 0.8, 1.1 and 1.3 m/s; at the
    damping action's middle (1500 N·s/m each way) it falls after 5-8 s (docs/results.md
    §19). ``env``: such an env, made with that commanded speed, to walk it in (else one is
    made); ``action``: the damping action the lead-in holds instead of the nominal setting
    (an experiment's)."""
    from ..gait_lab.measures import MIN_SWING_S, TOE_OFF_FORCE_N

    if env is None:
        env = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=speed_m_s, gait_samples=False,
                                  info_keys=[])
    env.reset(seed=seed)
    a = np.asarray(env.actions.nominal() if action is None else action, dtype=np.float32)
    forces = [env.cs.aux_layout.index(f"{c}.normal_force") for c in env.body.contacts[WALKING_HANDOVER_LEG]]
    lead, wait = int(round(WALKING_LEAD_IN_S / env.control_dt)), int(round(WALKING_HANDOVER_WAIT_S / env.control_dt))
    swing = math.ceil(MIN_SWING_S / env.control_dt - 1e-9)  # the least swing, in control steps
    airborne = 0
    for k in range(lead + wait):
        if env.step(a)[2]:
            raise RuntimeError(f"the scripted person fell in its walking lead-in at {speed_m_s:g} m/s (seed {seed}); "
                               "give a speed in 0.8-1.3 m/s, where it walks")
        raw = env.sim.aux()["raw"]
        loaded = sum(float(raw[i]) for i in forces) > TOE_OFF_FORCE_N
        if loaded and airborne >= swing and k + 1 >= lead:
            return env.sim.get_state()
        airborne = 0 if loaded else airborne + 1
    raise RuntimeError(f"the scripted person's {WALKING_HANDOVER_LEG} leg struck no heel within "
                       f"{WALKING_HANDOVER_WAIT_S:g} s after its {WALKING_LEAD_IN_S:g} s lead-in at {speed_m_s:g} m/s "
                       f"(seed {seed}); give a speed in 0.8-1.3 m/s, where it walks")


class AmputeeWalkTrunkEnv(WalkerEnvCore):
    r"""The amputee walker with a trunk and feet, driven by its muscles. The reference
    of each part is ``docs/environments.md``.

    ## Action space

    A ``Box(-1, 1)`` per ``action_mode`` (:mod:`amputee_gym.env.muscles`): the muscles'
    torques (``hips``, ``body``), their PD targets (``*_targets``), their whole PD laws
    (``body_pd``), the hydraulic's damping (``damping``, the scripted person walking;
    ``+damping``), or a residual on the scripted person's torques (``body_residual``).

    ## Observation space

    A float64 vector with named entries (``observation_names``, ``obs_index(name)``;
    :mod:`amputee_gym.env.trunk_body`): the trunk's and each joint's angle and rate, the
    hydraulic, the contacts, the ground reactions, the centre of mass's velocity, the
    times since heel strike, the hip's height and the ground's slope;
    ``observation="knee_sensors"``: what a microprocessor knee senses (:mod:`.sensing`).

    ## Rewards

    The registry's terms with ``reward_weights`` (:mod:`amputee_gym.env.rewards`):
    ``forward``, ``energy`` (the muscles' positive work per actuator and the hydraulic's
    dissipation, per body weight), ``alive``; at weight 0 unless asked ``upright``,
    ``speed_tracking`` (needs ``target_speed_m_s``), ``step_symmetry``, ``toe_clearance``.

    ## Info

    The core's keys (:data:`amputee_gym.env.core.INFO_KEYS`, the same as
    ``AmputeeWalk``'s), ``events`` on steps with events, ``unhealthy`` (why) on a step
    outside the healthy range, and ``termination``, ``sim_failure`` and ``gait``.

    ## Episode end

    Unhealthy (Walker2d's style, :class:`~amputee_gym.walkers.falls.FallCheck`): the HAT
    outside ``healthy_hat_angle_range``, the hip lower than ``healthy_hip_height`` leg
    lengths above the ground, or a node not of a foot below the ground; ``terminated``
    then, if ``terminate_when_unhealthy``. A solver failure always terminates
    (``info["sim_failure"]``). Truncation is the registered time limit (1000 steps).

    ## Arguments

    :class:`~amputee_gym.env.config.AmputeeWalkTrunkConfig` declares them, with their
    defaults, units and checks. The commanded speed and the push are drawn after the
    start state's noise, then the randomisation and the terrain, so that the same seed
    starts the same with or without them. A bad argument raises ValueError naming it.

    ## Version history

    - v1: the state API is one record (:class:`~amputee_gym.env.core.EpisodeState`), the
      info one schema with ``AmputeeWalk``'s (``positive_actuator_work_J``, was
      ``positive_muscle_work_J``); the dynamics, observations and rewards are v0's, bit for
      bit (the trunk recordings of ``tests/test_reference_runs.py``).
    - v0: first release of the trunk walker.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 50}
    ENV_ID = "AmputeeWalkTrunk-v1"
    EPISODE = TrunkEpisode
    CONFIG = AmputeeWalkTrunkConfig

    def __init__(self, action_mode: str = "body", terrain: Terrain | None = None, control_dt: float = 0.02,
                 sim_dt: float = 2e-3, reward_weights: dict[str, float] | None = None,
                 damping_bounds: tuple[float, float] = (0.0, 3000.0), reset_noise_scale: float = 0.005,
                 terminate_when_unhealthy: bool = True,
                 healthy_hat_angle_range: tuple[float, float] = HEALTHY_HAT_ANGLE_RAD,
                 healthy_hip_height: float = HEALTHY_HIP_HEIGHT, render_mode: str | None = None,
                 formulation: str = "reduced", solver: dict[str, Any] | None = None, blas_threads: int | None = 1,
                 gait_samples: bool = True, model: str = "amputee_walker_trunk",
                 target_speed_m_s: float | tuple[float, float] | None = None, push: Any = None,
                 randomize: dict[str, Any] | None = None, observation: str | None = None,
                 sensing: dict[str, Any] | None = None, residual_fraction: Any = None, person: str | None = None,
                 reflex_gains: dict[str, float] | None = None, start: str = "standing",
                 info_keys: list[str] | None = None):
        self._kwargs = {k: v for k, v in locals().items() if k not in ("self", "__class__")}
        args = checked_arguments(self.CONFIG, self._kwargs)
        self._set_info_keys(info_keys)
        n_sub = check_timing(control_dt, sim_dt, MAX_SIM_DT_S, "the contacts' stiffness needs small steps")
        check_common(render_mode, self.metadata["render_modes"], gait_samples, formulation, blas_threads)
        terrain_draw = TerrainDraw.build(terrain) if isinstance(terrain, dict) else None  # level at the start
        terrain = None if terrain_draw is not None else terrain
        damping_bounds = args["damping_bounds"]
        self.target_speed_m_s, self.push = args["target_speed_m_s"], args["push"]
        self.reset_noise_scale = args["reset_noise_scale"]
        self.reward = Reward(resolve_weights(reward_weights))
        self.reward.check_env(self)
        self.observation = observation or ("knee_sensors" if action_mode == "damping" else "full")
        self.model = load_model(model)
        self.reward.check_model(self.model)
        check_contact_walker(self.model)
        muscled = bool(muscle_elements(self.model))
        #: who walks in the damping mode: the scripted SIMBICON person on the torque walker,
        #: the reflex person (control/reflex.py) on the muscle walker; None in other modes
        person_modes = PERSON_MODES + EXCITATION_RESIDUAL_MODES
        self.person = (person or ("reflex" if muscled else "simbicon")) if action_mode in person_modes else None
        if person is not None and action_mode not in person_modes:
            raise ValueError(f"person={person!r} walks in the modes {person_modes}, not action_mode={action_mode!r}; "
                             "leave it None")
        muscle_modes = EXCITATION_MODES + ("damping",) + EXCITATION_RESIDUAL_MODES
        if muscled and action_mode not in muscle_modes:
            raise ValueError(f"action_mode={action_mode!r}: model {self.model.name!r} is driven by its muscles; "
                             f"valid: {muscle_modes} (damping and the residual modes: the reflex person walks)")
        if self.person is not None and (self.person == "reflex") != muscled:
            raise ValueError(f"person={self.person!r} needs " + ("a muscle walker (model='amputee_walker_muscle')"
                             if self.person == "reflex" else f"the torque walker; model {self.model.name!r} has "
                             "muscles: give person='reflex'"))
        if reflex_gains is not None and self.person != "reflex":
            raise ValueError("reflex_gains applies to person='reflex' only; leave it None")
        if start == "walking" and self.person != "reflex":
            raise ValueError(f"start='walking' is the reflex person's start (a muscle walker in the damping or residual "
                             f"modes); model {self.model.name!r} in action_mode={action_mode!r} has "
                             f"{'no person' if self.person is None else 'the ' + self.person + ' person'}: give "
                             "start='standing'")
        #: where an episode starts: ``standing`` or ``walking`` (:meth:`_walking_start`)
        self.start = start
        #: the walking start's lead-in env and its speed [m/s], made at the first reset
        self._lead: tuple[float, "AmputeeWalkTrunkEnv"] | None = None
        self.cs = compile_model(self.model, formulation)
        self.sim = Simulator(self.cs, Settings(dt=sim_dt, alpha=-0.05, **args["solver"]))
        self.sim.set_terrain(terrain if terrain is not None else Terrain.flat())
        self.control_dt, self.n_substeps = float(control_dt), n_sub
        self.metadata = {**self.metadata, "render_fps": int(round(1.0 / self.control_dt))}
        self.terminate_when_unhealthy = terminate_when_unhealthy
        self.healthy_hat_angle_range = (float(healthy_hat_angle_range[0]), float(healthy_hat_angle_range[1]))
        self.healthy_hip_height = float(healthy_hip_height)
        self.falls = FallCheck(self.model, self.cs, FallLimits(
            hip_height_legs=self.healthy_hip_height, non_foot_node_on_ground=True,
            trunk_angle_range_rad=self.healthy_hat_angle_range))
        self.render_mode = render_mode
        self._base_state = self._start_on_terrain()
        b = self._base_state
        self.standing = standing_angles(self.model, self.cs, b.p, b.z, b.zd)
        self.action_mode = action_mode
        #: the ``body_residual`` mode's reach per muscle, {role: fraction of its limits}
        #: (read-only); the excitations_residual modes' reach, the excitation a residual entry
        #: of ±1 adds; None in other modes
        self.residual_fraction = (MappingProxyType(check_residual_fraction(
            RESIDUAL_FRACTION if residual_fraction is None else args["residual_fraction"]))
            if action_mode == "body_residual" else (EXCITATION_RESIDUAL_FRACTION if residual_fraction is None
                                                    else float(residual_fraction))
            if action_mode in EXCITATION_RESIDUAL_MODES else None)
        self.actions = TRUNK_ACTION_MODES[action_mode](self.model, self.cs, {
            "standing": self.standing, "damping_bounds": damping_bounds,
            "residual_fraction": self.residual_fraction})
        self._action_sets_damping = self.actions.part(Damping) is not None
        #: the excitations_residual modes' part, whose residual the reflex person adds; None in other modes
        residual = self.actions.part(ExcitationResidual)
        self._residual = residual[0] if residual is not None else None
        self.action_space = spaces.Box(-1.0, 1.0, shape=(self.actions.size,), dtype=np.float32)
        self.damping_bounds = damping_bounds
        self.hydraulics = hydraulic_elements(self.model)
        self.randomization = Randomization.build(randomize, self.model, self.cs)
        #: the episode's draws and the body they give (:class:`.conditions.TrunkDraws`)
        self.draws = TrunkDraws(self.model, self.cs, self._base_state.p, self.sim.terrain, self.control_dt,
                                self.target_speed_m_s, self.push, self.randomization, terrain_draw)
        self._layout()
        self.sensing = None if sensing is None else Sensing(sensing, self.observation_names)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(len(self.observation_names),), dtype=np.float64)
        self.episode = TrunkEpisode()
        self.last_action = np.zeros(self.action_space.shape, dtype=np.float64)
        self._events_seen = 0
        #: the gait lab's record of the episode (amputee_gym/gait_lab/contact_walker.py)
        self.gait = ContactGaitTracker(self.sim) if gait_samples else None
        self._step_count = 0
        #: the scripted person behind the ``damping`` and ``body_residual`` modes (:mod:`.person`)
        self._person = (PersonDrive(self.model, self.cs, self.standing, self.damping_bounds)
                        if self.person == "simbicon" else None)
        if self.person == "reflex":
            self.sim.neural = neural_person("reflex")[0](self.model, self.cs, reflex_gains)
            self.sim.neural.body_weight_N = self.draws.weight_N
        # a state is made under the person who walks, whether named or the model's, and
        # under the gains it walks with, whether given or its defaults
        self._kwargs["person"] = self.person
        if self.person == "reflex":
            self._kwargs["reflex_gains"] = self.sim.neural.gains.as_dict()
        self._push_point = None if self.push is None else PushPoint(self.model, self.cs)
        # a copy is rebuilt from these: the env's own, whatever the caller does to its mappings
        if isinstance(self.residual_fraction, MappingProxyType):
            self._kwargs["residual_fraction"] = dict(self.residual_fraction)
        self._kwargs = copy.deepcopy(self._kwargs)

    def _start_on_terrain(self) -> State:
        """The standing start, lifted onto the terrain under the feet (:func:`.trunk_body.standing_start`)."""
        return self.sim.initial_state(q=standing_start(self.model, self.cs, self.sim.terrain))

    # ---- layout -------------------------------------------------------------------------
    def _layout(self) -> None:
        cs, m = self.cs, self.model
        #: the body's parts as indices into the state (:mod:`.trunk_body`)
        self.body = body = TrunkBody(m, cs, self._base_state, self.standing, self.hydraulics,
                                     self.target_speed_m_s is not None)
        self.legs, self.contacts = body.legs, body.contacts
        self.hip_x_index = body.hip_xy[0]
        self.trunk_angle_index = body.trunk_angle_index
        #: the full observation's layout, and the one the policy sees
        #: a muscle walker's muscle entries of the observation (None without muscles)
        self.muscle_readout = MuscleReadout(m, cs) if muscle_elements(m) else None
        self.full_layout = TrunkLayout(body, tuple(self.muscle_readout.entries) if self.muscle_readout else ())
        self.full_observation_names = self.full_layout.names
        self._knee = body.knee_sensors(m, cs) if self.observation == "knee_sensors" else None
        self.obs_layout = self.full_layout if self._knee is None else self._knee
        self.observation_names = self.obs_layout.names

    # ---- reading the state ------------------------------------------------------------------
    def trunk_angle_rad(self) -> float:
        """The HAT's angle from the vertical [rad] (+ leaning back)."""
        return float(self.sim.aux()["q"][self.trunk_angle_index])

    def gravity_lead_m(self) -> float:
        """The centre of mass's lead [m] over the mean of the loaded contacts (0 if none)."""
        return self.body.gravity_lead_m(self.sim.aux(), self.com_masses_kg)

    def foot_loads(self, aux: dict | None = None) -> dict[str, float]:
        """Each foot's summed normal force [N]."""
        return self.body.foot_loads((aux or self.sim.aux())["raw"])

    def ground_reaction(self, aux: dict | None = None) -> dict[str, tuple[float, float]]:
        """Each foot's ground reaction (x, y) [N] in the world frame."""
        return self.body.ground_reaction((aux or self.sim.aux())["raw"])

    def _true_obs(self) -> np.ndarray:
        """The observation at this state, before sensing's noise and latency."""
        aux = self.sim.aux()
        return self._full_obs(aux) if self._knee is None else self._knee.read(self.sim.state, aux, self.weight_N)

    def _get_obs(self) -> np.ndarray:
        obs = self._true_obs()
        return obs if self.sensing is None else self.sensing.observe(obs)

    def _full_obs(self, aux: dict) -> np.ndarray:
        v_cmd = None
        if self.target_speed_m_s is not None:
            v_cmd = self.draws.commanded_speed_m_s
            v_cmd = v_cmd if v_cmd is not None else float(np.mean(self.target_speed_m_s))
        obs = self.full_layout.read(aux, self.sim.state.t, self.episode.t_heel, self.weight_N, self.com_masses_kg,
                                    self.body_mass_kg, self.ground, v_cmd)
        if self.muscle_readout is None:
            return obs
        return np.concatenate([obs, self.muscle_readout.read(self.sim.state.p, aux["raw"])])

    def is_healthy(self, aux: dict | None = None) -> tuple[bool, str | None]:
        """(healthy, why not): the fall check's (:class:`~amputee_gym.walkers.falls.FallCheck`)."""
        why = self.falls.reason((aux or self.sim.aux())["q"], self.ground.height)
        return why is None, why

    def nodes_on_ground(self, q: np.ndarray | None = None) -> list[str]:
        """The nodes, other than the feet's, below the ground (absolute ``q``)."""
        return self.falls.nodes_on_ground(self.sim.aux()["q"] if q is None else q, self.ground.height)

    # ---- episode ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset options {_short(options)} unknown; AmputeeWalkTrunk-v1 takes none")
        rng = self.np_random
        base = self._base_state
        p = base.p.copy()
        self.actions.apply(self._checked_action(self.nominal_action()), p)
        z, zd = base.z.copy(), base.zd.copy()
        z, zd = self._noisy_start(rng, z, zd, p, base.active)
        self.sim.reset(self.sim.make_state(z, zd, p, base.active))
        self.last_action = np.zeros(self.action_space.shape, dtype=np.float64)
        self.episode = TrunkEpisode()
        self._events_seen = 0
        self.draws.draw_conditions(rng)  # after the start state's noise: unset arguments change nothing
        if self._person is not None:
            self._person.reset(self)
        if self.draws.draw_body(rng, p):  # after every other draw
            if self.draws.terrain is not self.sim.terrain:
                self.sim.set_terrain(self.draws.terrain)
            self.sim.reset(self.sim.make_state(z, zd, p, base.active))
        if self.sim.neural is not None:
            self.sim.neural.body_weight_N = self.draws.weight_N
            self.sim.neural.residual = {}
        if self.start == "walking":
            self._walking_start(seed)
        if self.gait is not None:
            self.gait.reset_streams(self.sim.state)
        obs = self._true_obs()
        return (obs if self.sensing is None else self.sensing.reset(obs, seed)), {}

    def _walking_start(self, seed: int | None) -> None:
        """The reflex person's walking start (``start="walking"``), as Thatte & Geyer's model
        starts from a walking state: the scripted person walks the torque walker
        (``AmputeeWalkTrunk-v1``, damping mode, its nominal setting) for
        :data:`WALKING_LEAD_IN_S` at the commanded speed (:data:`WALKING_START_SPEED_M_S`
        without one) and on to its sound leg's next heel strike
        (:func:`scripted_walking_state`), from a reset seeded as this one (drawn from this env's generator
        where the reset has no seed), on level ground; its positions, rates and contacts'
        stick-slip state are carried onto this env's muscle walker
        (:func:`~amputee_gym.solver.carry.carry_state`), whose parameters (the episode's
        body and actions) stay its own."""
        from ..solver.carry import carry_state

        v = self.draws.commanded_speed_m_s
        v = WALKING_START_SPEED_M_S if v is None else float(v)
        if self._lead is None or self._lead[0] != v:  # one lead-in env, remade when the speed changes
            self._close_lead()
            self._lead = (v, AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=v, gait_samples=False,
                                                 info_keys=[]))
        lead = self._lead[1]
        end = scripted_walking_state(v, seed if seed is not None else int(self.np_random.integers(2 ** 31 - 1)),
                                     lead)
        q = lead.sim.aux(end)["q"]
        for name in (c for names in lead.body.contacts.values() for c in names):  # the lead-in walked level ground
            x = float(q[lead.cs.index(lead.model.element(name).nodes[0], "x")])
            if abs(float(self.sim.terrain.height(x))) > 1e-9:
                raise ValueError(f"start='walking': the walking start leaves {name} at x = {x:.2f} m, where this "
                                 f"episode's ground is not level ({float(self.sim.terrain.height(x)):+.3f} m); give a "
                                 "terrain level there (flat_until_m of 6 m or more)")
        carry_state(self.sim, end, lead.cs)

    def close(self) -> None:
        """Close the walking start's lead-in env, if one was made."""
        self._close_lead()
        super().close()

    def _close_lead(self) -> None:
        if getattr(self, "_lead", None) is not None:
            self._lead[1].close()
        self._lead = None

    def randomized(self) -> dict[str, float]:
        """The episode's ``randomize`` draws (key -> value, :mod:`~.randomization`); empty without it."""
        return dict(self.draws.values)

    def gait_report(self, kinetics: bool = False) -> dict[str, Any]:
        """The gait lab's report of the episode so far (``info["gait"]`` at its end;
        ``docs/gait_measures.md``), with the ground-reaction measures of the contact feet
        and its human likeness; ``kinetics``: with the joints' curves measured too."""
        if self.sim.state is None:
            raise RuntimeError("call reset() before gait_report()")
        if self.gait is None:
            raise ValueError("gait_report() needs the gait lab's samples: make the env with gait_samples=True")
        return self.gait.report(self.episode.hydraulic_work, self.episode.distance, total_mass_kg=self.body_mass_kg,
                                metabolic_J=self.episode.metabolic_energy,
                                kinetics=kinetics)

    # ---- the step's hooks (core.WalkerEnvCore.step_jobs) --------------------------------
    def _apply_controls(self, action: Any, p: np.ndarray) -> None:
        """The person's PD laws first (body_residual's part adds to their torques), the
        action, the randomised damping scale, the push."""
        a = self._checked_action(action)  # before the person's phase machine moves on
        if self._person is not None:
            self._person.apply(self, p)
        self.actions.apply(a, p)
        if self._residual is not None:  # held by the reflex person over the control step, from its first solver step
            self.sim.neural.residual = self._residual.residual
            self.sim.neural.excite(self.sim.state, p)
        if self.draws.values and self._action_sets_damping:
            self.randomization.scale_damping(self.draws.values, p)
        if self._push_point is not None:
            self._push_point.apply(self.draws.push_plan, p, self.sim.state.t, self.control_dt)

    def _step_work_J(self, e0, e1) -> float:
        """The muscles' positive work [J], per actuator, summed."""
        return float(sum(e1.positive_work) - sum(e0.positive_work))

    def _book_step(self, aux: dict, events: list) -> tuple[list[float], float]:
        """The feet's heel strikes, step times and swings from the contact forces."""
        return self.episode.track_feet(self.body, aux, self.foot_loads(aux), self.sim.state.t), 0.0

    def _health(self, aux: dict, solver_error: str | None) -> tuple[bool, bool, dict[str, Any]]:
        """(terminated, healthy for the reward, info entries): :meth:`is_healthy`, which
        ends the episode where ``terminate_when_unhealthy``; a solver failure always does."""
        healthy, why = self.is_healthy(aux)
        ends: dict[str, Any] = {}
        if not healthy:
            ends["unhealthy"] = why
            if self.terminate_when_unhealthy:
                ends["termination"] = why
        if solver_error is not None:
            ends["sim_failure"] = solver_error
            ends["termination"] = "solver failure"
        terminated = (not healthy and self.terminate_when_unhealthy) or solver_error is not None
        return terminated, healthy and solver_error is None, ends

    def _ground_reaction_rows(self, aux: dict) -> np.ndarray:
        grf = self.ground_reaction(aux)
        return np.array([grf[f] for f in self.contacts])

    # ---- the measures that reward terms and the scripted person read ---------------------------
    def step_time_pairs_s(self) -> tuple[tuple[float, float], ...]:
        """The (previous, new) step times [s], heel strike to the other foot's, of each
        heel strike in the last control step, from an episode's third heel strike on."""
        return self.episode.step_time_pairs

    def swing_clearances_m(self) -> tuple[tuple[str, float], ...]:
        """(foot, mid-swing clearance [m]) of each swing that ended in the last control
        step (:func:`.trunk_episode.mid_swing_clearance_m`; NaN under four control steps)."""
        return self.episode.swing_clearances

    def commanded_speed_m_s(self) -> float | None:
        """The episode's commanded speed [m/s] (``target_speed_m_s``), or None if none is set."""
        return self.draws.commanded_speed_m_s

    _commanded_speed = commanded_speed_m_s

    def push_plan(self) -> dict[str, float] | None:
        """The episode's push: its start time [s] (on the control grid), duration [s],
        horizontal force [N] (+ forward) and impulse [N·s]; None without ``push``."""
        return push_plan_dict(self.draws.push_plan, self.control_dt)

    # ---- state ----------------------------------------------------------------------------------
    def _episode_fields(self) -> dict[str, Any]:
        """The trunk episode's draws (:class:`.conditions.TrunkDraws`), the person's phase
        and the sensing buffer (:class:`~.core.EpisodeState`)."""
        return {**self.draws.fields(), "person": None if self._person is None else self._person.get_phase(),
                "sensing": None if self.sensing is None else self.sensing.get_state()}

    def _restore(self, state: EpisodeState) -> np.ndarray:
        for what, given, here in (*self.draws.presence(state),
                                  ("a sensing buffer", state.sensing is not None, self.sensing is not None),
                                  ("the scripted person's phase", state.person is not None, self._person is not None)):
            if given != here:
                raise ValueError(f"set_state: the state {'has' if given else 'lacks'} {what} and this env "
                                 f"{'has none' if given else 'has'}; give a state of an env built with the same "
                                 "arguments")
        if self.draws.restore(state, state.sim.p):
            self.sim.set_terrain(self.draws.terrain)
        if self.sim.neural is not None:
            self.sim.neural.body_weight_N = self.draws.weight_N
        if self._person is not None:
            self._person.set_phase(state.person)
        if self.gait is not None:
            self.gait.reset_streams(self.sim.state)
        if self.sensing is not None:
            return self.sensing.set_state(state.sensing)
        return self._get_obs()

    # ---- the episode's draws, as attributes (:class:`.conditions.TrunkDraws`) -----------
    terrain = property(lambda self: self.draws.terrain, doc="The episode's terrain.")
    ground = property(lambda self: self.draws.ground, doc="The episode's ground as the env reads it.")
    com_masses_kg = property(lambda self: self.draws.com_masses_kg, doc="The nodes' masses [kg] of the centre of mass.")
    body_mass_kg = property(lambda self: self.draws.body_mass_kg, doc="The body's mass [kg] this episode.")
    total_mass = property(lambda self: self.draws.total_mass_kg, doc="The body's mass [kg] this episode.")
    weight_N = property(lambda self: self.draws.weight_N, doc="The body's weight [N] this episode.")

    def render(self):
        if not self._ready_to_render():
            return None
        from .render import draw_walker

        arrows = self.body.contact_arrows(self.sim.aux())
        return draw_walker(self.model, self.cs, self.sim.state, 0.0, terrain=self.terrain, arrows=arrows)
