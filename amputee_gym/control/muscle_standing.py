"""Quiet standing on muscles: a feedback law on the muscle walker's excitations
(``AmputeeWalkTrunk-v1``, ``model="amputee_walker_muscle"``, ``action_mode="excitations"``).

Each joint has a PD law on an angle, as the trunk walker's standing PD has (its
``HOLD_GAINS`` and ``BALANCE_GAINS``, env/muscles.py), and the torque it asks for is
handed to the joint's agonists as excitation:

- the sound ankle balances the body on the shank's angle against the vertical (as the
  trunk walker's ``ankle_sound_balance`` did, here through SOL and TA);
- the sound knee holds its standing flexion (VAS extends; no one-joint flexor);
- the hips hold the trunk upright (GLU and HAM extend, HFL flexes; HAM also flexes the
  sound knee), half the torque at each hip, and each hip's own angle at standing;
- the prosthetic knee has no muscle: it stands locked at its extension stop.

The agonists asked for a torque |τ| each get the excitation u = u₀ + |τ| / Σ F_max ρ r, the
sum over the agonists of their nominal strengths as torques about the joint (the largest
moment arm ρ r, F_max at the optimal length); a muscle not asked gets u₀ =
:data:`BASE_EXCITATION`, a co-contraction that stiffens every joint. The law reads the
simulator's state (the true one: an env's ``sensing`` noise and latency do not reach it),
with no delay of its own; the control step's hold (20 ms) and the activation's 10 ms are
its lag. This is Geyer & Herr's (2010) kind of
feedback in that it maps an error to a muscle's stimulation, not their reflexes: those
are the reflex person's (control/reflex.py).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..env.trunk_walk import AmputeeWalkTrunkEnv

#: the angles the ankle's and the trunk's laws hold [rad from the vertical, + leaning
#: back]: the shank at the model's standing lean of 3.5° forward, so that the centre of
#: mass stays ahead of the ankle (TA, 26 N·m at full excitation, cannot pull a body back
#: that has passed over it), and the trunk upright
SHANK_LEAN_RAD = -0.061
TRUNK_LEAN_RAD = 0.0
#: every muscle's excitation when no torque is asked of it (at 0.05 the co-contraction's
#: net plantarflexion, SOL's 148 N·m against TA's 26 at full excitation, tips the body
#: back past what TA can recover within 10 s on some starts)
BASE_EXCITATION = 0.03
#: PD gains (kp [N·m/rad], kd [N·m·s/rad]) of each law
ANKLE_GAINS = (1500.0, 400.0)
KNEE_GAINS = (600.0, 30.0)
TRUNK_GAINS = (600.0, 60.0)
HIP_GAINS = (200.0, 20.0)
#: each joint's agonists by the direction of the torque asked: (positive, negative);
#: the ankle's positive torque plantarflexes, the knee's extends, the hip's extends
AGONISTS = {"ankle_sound": (("sol_sound",), ("ta_sound",)), "knee_sound": (("vas_sound",), ()),
            "hip_sound": (("glu_sound", "ham_sound"), ("hfl_sound",)),
            "hip_prosthetic": (("glu_residual", "ham_residual"), ("hfl_residual",))}


class StandingFeedback:
    """The feedback law of the module's docstring, as a policy ``(obs, env) -> action``
    of the excitations modes; it has no state of its own."""

    def __init__(self, env: "AmputeeWalkTrunkEnv"):
        from ..env.excitations import Excitations, muscle_elements

        env = env.unwrapped
        found = env.actions.part(Excitations)
        if found is None or found[1] != 0:
            raise ValueError("StandingFeedback drives the excitations modes of a muscle walker; this env's action "
                             f"mode is {env.action_mode!r}")
        part = found[0]
        self.size = env.actions.size
        self.index = {n: i for i, n in enumerate(part.muscles)}
        missing = sorted({m for pair in AGONISTS.values() for side in pair for m in side} - set(self.index))
        if missing:
            raise ValueError(f"StandingFeedback: the model lacks the muscles {missing}")
        strength = {}
        for el in muscle_elements(env.model):
            strength[el.name] = el.max_isometric_force * el.rho1 * el.r1
        self.strength = strength
        cs, w = env.cs, env.model.walker
        self.i_shank = cs.index("ss", "theta")
        self.i_trunk = env.trunk_angle_index
        #: each held joint's aux indices of its sensor's angle and rate, and its standing angle
        self.joints = {role: (cs.aux_layout.index(f"{w.joint_actuator(role)}.angle"),
                              cs.aux_layout.index(f"{w.joint_actuator(role)}.rate"), env.standing[role])
                       for role in ("knee_sound", "hip_sound", "hip_prosthetic")}
        self.env = env

    def _joint(self, raw: np.ndarray, role: str) -> tuple[float, float]:
        """A joint's angle from standing [rad] (+ flexion) and its rate [rad/s]."""
        i, j, standing = self.joints[role]
        return float(raw[i]) - standing, float(raw[j])

    def torques(self, obs: np.ndarray | None = None) -> dict[str, float]:
        """The torque [N·m] each joint's law asks for at the env's state (+: the ankle's
        plantarflexion, the knee's and the hips' extension); ``obs`` is not read."""
        env = self.env
        aux = env.sim.aux()
        q, qd = aux["q"], aux["qd"]
        shank, shank_rate = float(q[self.i_shank]), float(qd[self.i_shank])
        trunk, trunk_rate = float(q[self.i_trunk]), float(qd[self.i_trunk])
        shank0, trunk0 = SHANK_LEAN_RAD, TRUNK_LEAN_RAD
        # the shank leaning further forward (θ smaller) asks for plantarflexion
        kp, kd = ANKLE_GAINS
        ankle = kp * (shank0 - shank) - kd * shank_rate
        raw = aux["raw"]
        kp, kd = KNEE_GAINS
        knee_angle, knee_rate = self._joint(raw, "knee_sound")
        knee = kp * knee_angle + kd * knee_rate
        kp, kd = TRUNK_GAINS
        trunk_torque = kp * (trunk0 - trunk) - kd * trunk_rate  # extension pulls a forward-leaning trunk back
        kh, dh = HIP_GAINS
        hips = {}
        for side in ("sound", "prosthetic"):
            angle, rate = self._joint(raw, f"hip_{side}")
            hips[side] = 0.5 * trunk_torque + kh * angle + dh * rate
        return {"ankle_sound": ankle, "knee_sound": knee, "hip_sound": hips["sound"],
                "hip_prosthetic": hips["prosthetic"]}

    def excitations(self, obs: np.ndarray | None = None) -> np.ndarray:
        """Each muscle's excitation u ∈ [0, 1], in the action's order."""
        u = np.full(len(self.index), BASE_EXCITATION)
        for joint, tau in self.torques().items():
            agonists = AGONISTS[joint][0 if tau >= 0 else 1]
            share = abs(tau) / sum(self.strength[m] for m in agonists) if agonists else 0.0
            for m in agonists:
                u[self.index[m]] += share
        return np.clip(u, 0.0, 1.0)

    def __call__(self, obs: np.ndarray | None = None, env=None) -> np.ndarray:
        """The action: the excitations as entries in [-1, 1], then 0 for any other part
        (``excitations+damping``: the damping's middle). The policy signature of
        :func:`amputee_gym.evaluation.run_episode`; it reads the env it was built on."""
        a = np.zeros(self.size, dtype=np.float32)
        a[:len(self.index)] = 2.0 * self.excitations(obs) - 1.0
        return a
