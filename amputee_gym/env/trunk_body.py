"""The trunk walker's body as indices into its state, and its full observation.

:class:`TrunkBody` finds, through the model file's legs and body map
(``walker.parts``, ``walker.joint_actuators``), where each part lives in the compiled
system: the trunk's and the prosthetic knee's angles, each muscle's and the ankle
spring's angle and rate, each contact's force and penetration, the hydraulic's ends,
and the masses of the centre of mass.
It reads the full observation (``observation="full"``: the layout of
:class:`TrunkLayout`) from the simulator's aux outputs. :class:`Ground` is the
episode's terrain as the env reads it.

The full observation: A float64 vector with named entries (``observation_names``, ``obs_index(name)``):
``hat.angle`` (from the vertical, rad; + leans back) and ``hat.rate``; per joint
(``hip_sound``, ``hip_prosthetic``, ``knee_sound``, ``knee_prosthetic``,
``ankle_sound``, ``ankle_prosthetic``) ``angle.<joint>`` [rad] from standing (+:
flexion, dorsiflexion) and ``rate.<joint>``; ``hydraulic_length`` [m] and
``hydraulic_rate``; per contact (heel and ball of each foot) ``contact.<name>``
(0/1, loaded above 0 N); per foot ``grf_x.<foot>``, ``grf_y.<foot>``, its ground
reaction per body weight; ``com_velocity_x``, ``com_velocity_y`` [m/s];
``time_since_heel_strike.<foot>`` [s]; ``hip_height`` above the ground [m];
``ground_slope`` under the hip [rad]; with ``target_speed_m_s`` set, last,
``target_speed`` [m/s], the episode's commanded speed (absent otherwise, so that the
layout without it is unchanged).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .muscles import MUSCLES
from .observations import Layout, ObservationEntry
from .sensing import KneeSensors

if TYPE_CHECKING:
    from ..equations.compiled import CompiledSystem
    from ..model.model import Model
    from ..model.terrain import Terrain
    from ..solver.state import State

#: the joints of the observation's angles and rates, in order
JOINTS = ("hip_sound", "hip_prosthetic", "knee_sound", "knee_prosthetic", "ankle_sound", "ankle_prosthetic")


class Ground:
    """The episode's terrain: its height [m] and slope [rad] under a point (a constant
    and 0 on level ground, without evaluating the terrain)."""

    def __init__(self, terrain: "Terrain") -> None:
        self.terrain = terrain
        self.flat = len(terrain.y) < 2
        self.level_m = float(terrain.y[0]) if terrain.y else 0.0

    def height(self, x: np.ndarray | float) -> np.ndarray | float:
        """The ground's height [m] at x."""
        return self.level_m if self.flat else self.terrain.height(x)

    def height_and_slope(self, x: float) -> tuple[float, float]:
        """The ground's height [m] and slope angle [rad] at x."""
        if self.flat:
            return self.level_m, 0.0
        return float(self.terrain.height(x)), math.atan(float(self.terrain.slope_at(x)))


def check_contact_walker(model: "Model") -> None:
    """Refuse a model that is not a walker with contact feet on a sound and a prosthetic leg."""
    w = model.walker
    if w is None or not all(leg.contacts for leg in w.legs) or {leg.label for leg in w.legs} != {
            "sound", "prosthetic"}:
        raise ValueError(f"model {model.name!r} is not a walker with contact feet on a sound and a "
                         "prosthetic leg (walker.legs with contacts)")


class TrunkBody:
    """The trunk walker's parts in the compiled system ``cs`` of ``model``, with the
    standing start ``base`` (its angles are the observation's zeros: ``standing``, each
    muscle's angle there), the hydraulic elements, and whether the observation ends in
    the commanded speed."""

    def __init__(self, model: "Model", cs: "CompiledSystem", base: "State", standing: dict[str, float],
                 hydraulics: list, target_speed: bool) -> None:
        m, L, w = model, cs.aux_layout, model.walker
        self.legs = {leg.label: leg for leg in w.legs}
        #: each foot's contact elements, heel first
        self.contacts = {label: list(leg.contacts) for label, leg in self.legs.items()}
        #: the q index of the trunk's angle from the vertical
        self.trunk_angle_index = cs.index(m.element(w.part("trunk")).nodes[1], "theta")
        #: the q indices of the hip's x and y
        self.hip_xy = (cs.index(w.hip_node, "x"), cs.index(w.hip_node, "y"))
        #: the q indices of the prosthetic knee's thigh and pylon angles
        self.knee = (cs.index(m.element(self.legs["prosthetic"].thigh).nodes[1], "theta"),
                     cs.index(m.element(w.part("pylon")).nodes[1], "theta"))
        ankle_spring = w.part("prosthetic_ankle_spring")
        #: each joint's aux index of its angle (the muscles' and the ankle spring's), and
        #: each muscle's of its rate
        self.joint_angle = {k: L.index(f"{w.joint_actuator(k)}.angle") for k in MUSCLES}
        self.joint_angle["ankle_prosthetic"] = L.index(f"{ankle_spring}.angle")
        self.joint_rate = {k: L.index(f"{w.joint_actuator(k)}.rate") for k in MUSCLES}
        #: the q indices of the ankle spring's two nodes' angles
        self.spring_nodes = tuple(cs.index(n, "theta") for n in m.element(ankle_spring).nodes)
        order = [c for cs_ in self.contacts.values() for c in cs_]
        #: each contact's aux index of its normal force, ground reaction x and y
        self.normal_force = {c: L.index(f"{c}.normal_force") for c in order}
        self.grf_x = {c: L.index(f"{c}.grf_x") for c in order}
        self.grf_y = {c: L.index(f"{c}.grf_y") for c in order}
        #: each foot's contacts' aux indices of their penetrations [m]: the foot's height
        #: above the ground is minus the largest
        self.penetration = {f: [L.index(f"{c}.delta") for c in cs_] for f, cs_ in self.contacts.items()}
        #: each contact's node's q index of x
        self.contact_x = {c: cs.index(m.element(c).nodes[0], "x") for c in order}
        self.hydraulic = None
        if hydraulics:
            o = hydraulics[0]
            self.hydraulic = (cs.index(o.nodes[0], "x"), cs.index(o.nodes[-1], "x"))
        aux0 = cs.aux(base.z, base.zd, base.p)
        q0 = aux0["q"]
        #: the prosthetic knee's flexion [rad] standing
        self.knee_standing_rad = float(q0[self.knee[0]] - q0[self.knee[1]])
        #: the prosthetic ankle spring's angle [rad] standing
        self.ankle_standing_rad = cs.output(aux0, f"{ankle_spring}.angle")
        #: each muscle's angle [rad] standing
        self.standing = dict(standing)
        self.has_hydraulic = bool(hydraulics)
        self.target_speed = target_speed

    def knee_sensors(self, model: "Model", cs: "CompiledSystem") -> KneeSensors:
        """The layout of what a microprocessor knee senses on this body (:mod:`.sensing`)."""
        pros = self.contacts["prosthetic"]
        return KneeSensors(model, cs, self.knee, self.knee_standing_rad, [self.grf_x[c] for c in pros],
                           [self.grf_y[c] for c in pros])

    # ---- reading an aux ----------------------------------------------------------------
    def foot_loads(self, raw: np.ndarray) -> dict[str, float]:
        """Each foot's summed normal force [N]."""
        return {f: float(raw[[self.normal_force[c] for c in cs_]].sum()) for f, cs_ in self.contacts.items()}

    def ground_reaction(self, raw: np.ndarray) -> dict[str, tuple[float, float]]:
        """Each foot's ground reaction (x, y) [N] in the world frame."""
        return {f: (float(sum(raw[self.grf_x[c]] for c in cs_)), float(sum(raw[self.grf_y[c]] for c in cs_)))
                for f, cs_ in self.contacts.items()}

    def gravity_lead_m(self, aux: dict, com_masses_kg: np.ndarray) -> float:
        """The centre of mass's lead [m] over the mean of the loaded contacts (0 if none)."""
        from .trunk_episode import LOAD_THRESHOLD_N

        raw, q = aux["raw"], aux["q"]
        xs = [q[self.contact_x[c]] for cs_ in self.contacts.values() for c in cs_
              if raw[self.normal_force[c]] > LOAD_THRESHOLD_N]
        if not xs:
            return 0.0
        com_x = float(com_masses_kg @ q[0::3]) / float(com_masses_kg.sum())
        return com_x - float(np.mean(xs))

    def contact_arrows(self, aux: dict) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Each contact's point (x, y) [m] and ground reaction (x, y) [N], for drawing."""
        q, raw = aux["q"], aux["raw"]
        return [((float(q[i]), float(q[i + 1])), (float(raw[self.grf_x[c]]), float(raw[self.grf_y[c]])))
                for c, i in self.contact_x.items()]


class TrunkLayout(Layout):
    """The trunk walker's full observation (``observation="full"``): its entries, and
    :meth:`read` from the simulator's aux outputs, through the indices of a
    :class:`TrunkBody`."""

    def __init__(self, body: TrunkBody, extra: tuple[ObservationEntry, ...] = ()) -> None:
        """``extra``: entries after the body's, whose values the env appends to :meth:`read`'s
        (a muscle walker's muscles, :class:`~.excitations.MuscleReadout`)."""
        self.body = b = body
        order = [c for cs_ in b.contacts.values() for c in cs_]
        e = ObservationEntry
        entries = [e("hat.angle", "rad", "the trunk's angle from the vertical (+ leaning back)"),
                   e("hat.rate", "rad/s", "its rate")]
        entries += [e(f"angle.{j}", "rad", f"the {j.replace('_', ' ')} angle from standing (+ flexion, "
                      "dorsiflexion)") for j in JOINTS]
        entries += [e(f"rate.{j}", "rad/s", "its rate") for j in JOINTS]
        if b.has_hydraulic:
            entries += [e("hydraulic_length", "m", "the hydraulic's length"),
                        e("hydraulic_rate", "m/s", "its rate")]
        # a contact's force is its penetration of the terrain; the body's mass and weight
        # follow a drawn payload
        ground, body = ("sim", "terrain"), ("sim", "randomized")
        entries += [e(f"contact.{c}", "0/1", f"whether contact {c} bears load", ground) for c in order]
        entries += [e(f"grf_{ax}.{f}", "1", f"the {f} foot's ground reaction {ax} per body weight",
                      ("sim", "terrain", "randomized")) for f in b.contacts for ax in ("x", "y")]
        entries += [e("com_velocity_x", "m/s", "the centre of mass's velocity, forward", body),
                    e("com_velocity_y", "m/s", "the centre of mass's velocity, up", body)]
        entries += [e(f"time_since_heel_strike.{f}", "s", f"the time since the {f} foot's heel strike",
                      ("sim", "episode")) for f in b.contacts]
        entries += [e("hip_height", "m", "the hip's height above the ground under it", ("sim", "terrain")),
                    e("ground_slope", "rad", "the ground's slope under the hip", ("sim", "terrain"))]
        if b.target_speed:
            entries += [e("target_speed", "m/s", "the episode's commanded speed", ("commanded_speed_m_s",))]
        #: the number of entries :meth:`read` fills (the body's)
        self.n_body = len(entries)
        self._set_entries(entries + list(extra))
        j = b.joint_angle
        self._joint_raw = np.array([j[k] for k in ("hip_sound", "hip_prosthetic", "knee_sound")]
                                   + [j["ankle_sound"], j["ankle_prosthetic"]], dtype=np.intp)
        st = b.standing
        self._joint0 = np.array([st["hip_sound"], st["hip_prosthetic"], st["knee_sound"], st["ankle_sound"],
                                 b.ankle_standing_rad])
        self._rate_raw = np.array([b.joint_rate[k] for k in ("hip_sound", "hip_prosthetic", "knee_sound",
                                                             "ankle_sound")], dtype=np.intp)
        self._fn_idx = np.array([b.normal_force[c] for c in order], dtype=np.intp)
        self._gx_idx = np.array([[b.grf_x[c] for c in cs_] for cs_ in b.contacts.values()], dtype=np.intp)
        self._gy_idx = np.array([[b.grf_y[c] for c in cs_] for cs_ in b.contacts.values()], dtype=np.intp)

    def read(self, aux: dict, t_s: float, t_heel_s: tuple[float, float], weight_N: float, com_masses_kg: np.ndarray,
             body_mass_kg: float, ground: Ground, target_speed_m_s: float | None) -> np.ndarray:
        """The body's entries of the observation at time ``t_s`` [s], each foot's last heel strike at
        ``t_heel_s`` [s], the ground reactions per body weight ``weight_N`` [N], the
        centre of mass's velocity from the episode's masses [kg]."""
        q, qd, raw = aux["q"], aux["qd"], aux["raw"]
        joints = raw[self._joint_raw] - self._joint0  # hip S, hip P, knee S, ankle S, ankle P
        b = self.body
        i, j = b.knee
        fi, fj = b.spring_nodes
        rates = raw[self._rate_raw]
        out = np.empty(self.n_body)
        out[0], out[1] = q[b.trunk_angle_index], qd[b.trunk_angle_index]
        out[2:5] = joints[:3]
        out[5] = q[i] - q[j] - b.knee_standing_rad
        out[6:8] = joints[3:]
        out[8:11] = rates[:3]
        out[11] = qd[i] - qd[j]
        out[12] = rates[3]
        out[13] = qd[fi] - qd[fj]
        k = 14
        if b.hydraulic is not None:
            ha, hb = b.hydraulic
            dx, dy = q[ha] - q[hb], q[ha + 1] - q[hb + 1]
            L = math.hypot(dx, dy)
            out[k], out[k + 1] = L, (dx * (qd[ha] - qd[hb]) + dy * (qd[ha + 1] - qd[hb + 1])) / L
            k += 2
        n = len(self._fn_idx)
        out[k:k + n] = raw[self._fn_idx] > 0.0
        k += n
        gx, gy = raw[self._gx_idx].sum(axis=1), raw[self._gy_idx].sum(axis=1)
        m = len(gx)
        out[k:k + 2 * m:2], out[k + 1:k + 2 * m:2] = gx / weight_N, gy / weight_N
        k += 2 * m
        M = body_mass_kg
        out[k], out[k + 1] = com_masses_kg @ qd[0::3] / M, com_masses_kg @ qd[1::3] / M
        out[k + 2], out[k + 3] = t_s - t_heel_s[0], t_s - t_heel_s[1]
        hx, hy = q[b.hip_xy[0]], q[b.hip_xy[1]]
        h, slope = ground.height_and_slope(hx)
        out[k + 4], out[k + 5] = hy - h, slope
        if target_speed_m_s is not None:
            out[k + 6] = target_speed_m_s
        return out


def standing_start(model: "Model", cs: "CompiledSystem", terrain: "Terrain") -> np.ndarray:
    """The model's placed standing start (absolute positions), lifted onto the terrain
    under the feet; a terrain that is not level under them (within 5 mm) is refused,
    naming it."""
    from ..model.placing import place

    q = place(model)
    xs = [q[cs.index(c.nodes[0], "x")] for c in model.elements if c.STICK_SLIP]
    ground = terrain.height(np.array(xs))
    if float(ground.max() - ground.min()) > 5e-3:
        raise ValueError(f"terrain: the ground under the standing feet (x = {min(xs):.3f}..{max(xs):.3f} m) varies "
                         f"by {float(ground.max() - ground.min()) * 1e3:.1f} mm; the walker starts standing on level "
                         "ground, so give a terrain level there (Terrain.slope(..., flat_until_m=...), "
                         "Terrain.rough(..., flat_until_m=...))")
    q[1::3] += float(ground.mean())
    return q
