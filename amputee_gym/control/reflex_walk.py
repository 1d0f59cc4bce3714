"""A reflex walk on any muscle walker, outside an env: the able-bodied twin's runner.

:class:`ReflexWalk` runs the reflex person (:mod:`.reflex`) on a muscle walker's simulator
(``able_walker_muscle``, which no env drives, or ``amputee_walker_muscle``) from a given
state, with the trunk walker's fall rules (the hip below 0.6 leg lengths, a node other than
a foot's on the ground, the trunk past 1 rad), and reports the walk.

:func:`pendulum_start` makes the twin's walking start: mid-stance on the right leg, the
body turning about the right ankle at a given speed (as Geyer & Herr's model starts from a
walking state; the scripted person's states belong to the amputee's body).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..equations.compiled import compile_model
from ..gait_lab.contact_walker import ContactGaitTracker
from ..model.loader import load_model
from ..model.placing import place
from ..model.terrain import Terrain
from ..solver.hht import Settings
from ..solver.simulator import Simulator, SolverError, active_rows
from ..solver.start import correct_positions, project_velocities
from ..walkers.falls import FallCheck, FallLimits
from .reflex import ReflexController, ReflexGains

#: the trunk walker's fall rules (``AmputeeWalkTrunk-v1``'s defaults)
FALL_LIMITS = FallLimits(hip_height_legs=0.6, non_foot_node_on_ground=True, trunk_angle_range_rad=(-1.0, 1.0))
#: the solver step [s] and the control step [s] the env uses
SIM_DT_S, CONTROL_DT_S = 2e-3, 0.02

#: the elements and nodes the twin's walking start places by name
TWIN_PARTS = {"hat", "thigh_right", "shank_right", "foot_right", "heel_link_right", "thigh_left", "shank_left",
              "foot_left"}
TWIN_NODES = {"sa", "hc"}
#: the swing leg's thigh's and shank's forward rates [rad/s] in the twin's walking start
SWING_THIGH_RATE_RAD_S, SWING_SHANK_RATE_RAD_S = 2.5, 4.0


@dataclass
class WalkResult:
    """A reflex walk: time walked [s], whether it fell (and why), the hip's distance [m]
    and mean speed [m/s], and the metabolic energy [J] the muscles spent."""

    time_s: float
    fell: bool
    distance_m: float
    speed_m_s: float
    metabolic_J: float
    why: str | None = None


class ReflexWalk:
    """The reflex person on the muscle walker ``model`` (a shipped name or a path)."""

    def __init__(self, model: str = "able_walker_muscle", gait: bool = False):
        self.model = load_model(model)
        self.cs = compile_model(self.model)
        self.sim = Simulator(self.cs, Settings(dt=SIM_DT_S, alpha=-0.05))
        self.sim.set_terrain(Terrain.flat())
        self.sim.neural = ReflexController(self.model, self.cs)
        self.falls = FallCheck(self.model, self.cs, FALL_LIMITS)
        self.hip_x = self.cs.index(self.model.walker.hip_node, "x")
        self.mass_kg = float(self.model.total_mass)
        #: the gait lab's record of the last walk (``gait``: sampled every solver step), or None
        self.gait = ContactGaitTracker(self.sim) if gait else None
        self._distance_m = 0.0

    def report(self, kinetics: bool = False) -> dict:
        """The gait lab's report of the last walk (``docs/gait_measures.md``), with each leg
        judged against the able-bodied references; ``kinetics``: the joints' curves too."""
        if self.gait is None:
            raise ValueError("report() needs the gait lab's samples: make the ReflexWalk with gait=True")
        return self.gait.report(0.0, self._distance_m, kinetics=kinetics)

    def run(self, start, seconds: float, gains: dict[str, float] | None = None) -> WalkResult:
        """Walk ``seconds`` [s] from the simulator state ``start`` (its controller state is
        started afresh) with ``gains`` over the published ones; it ends at a fall or a
        failed solver step."""
        self.sim.neural.gains = ReflexGains.from_mapping(dict(gains or {}))
        s = start.copy()
        s.neural = None
        self.sim.reset(s)
        if self.gait is not None:
            self.gait.reset_streams(self.sim.state)
        q0 = self.sim.aux()["q"]
        x0, e0, t0 = float(q0[self.hip_x]), self.sim.state.energy.metabolic, self.sim.state.t
        n = int(round(CONTROL_DT_S / SIM_DT_S))
        why = None
        for _ in range(int(round(seconds / CONTROL_DT_S))):
            if self.gait is not None:
                self.gait.before_advance(self.sim.state.p)
            try:
                self.sim.advance(n)
            except SolverError as exc:
                why = f"solver failure: {str(exc)[:120]}"
                break
            why = self.falls.reason(self.sim.aux()["q"], self.sim.terrain.height)
            if why:
                break
        t = self.sim.state.t - t0
        dx = self._distance_m = float(self.sim.aux()["q"][self.hip_x]) - x0
        return WalkResult(time_s=t, fell=why is not None, distance_m=dx, speed_m_s=dx / t if t > 0 else 0.0,
                          metabolic_J=self.sim.state.energy.metabolic - e0, why=why)


def _has(cs, node: str, coord: str) -> bool:
    try:
        cs.index(node, coord)
        return True
    except (KeyError, ValueError):
        return False


def pendulum_start(walk: ReflexWalk, speed_m_s: float, seed: int = 0, noise: float = 0.03):
    """A walking start of the twin (``walk``'s model, ``able_walker_muscle``) as Geyer &
    Herr's model starts, mid-stance: the right leg straight and vertical on its flat foot,
    turning forward about its ankle so that the hip moves at ``speed_m_s`` [m/s] (×
    (1 + ``noise`` N(0, 1)) from ``seed``'s generator; 0 noise gives the speed itself); the
    trunk upright but for a 6° forward lean, not turning; the left leg in mid-swing (thigh
    10° ahead of the vertical, knee flexed 50°), its thigh swinging forward at
    :data:`SWING_THIGH_RATE_RAD_S` and its shank at :data:`SWING_SHANK_RATE_RAD_S` [rad/s]. The other
    rates follow from the joints."""
    cs, model = walk.cs, walk.model
    names = {el.name for el in model.elements}
    missing = sorted(TWIN_PARTS - names) + sorted(TWIN_NODES - set(model.nodes))
    if missing:
        raise ValueError(f"pendulum_start: model {model.name!r} lacks the twin's {missing}; it starts the able-bodied "
                         "twin (ReflexWalk('able_walker_muscle')), whose right leg stands and left leg swings")
    rng = np.random.default_rng(seed)
    v = float(speed_m_s) * (1.0 + noise * rng.standard_normal()) if noise else float(speed_m_s)
    foot0 = np.degrees(next(c.angle for c in model.placing.chain if c.element == "foot_right"))
    angles = {"hat": -6.0, "thigh_right": 0.0, "shank_right": 0.0, "foot_right": foot0,
              "thigh_left": 10.0, "shank_left": -40.0, "foot_left": foot0 - 40.0}
    placing = dataclasses.replace(model.placing, chain=[
        dataclasses.replace(c, angle=np.radians(angles[c.element])) for c in model.placing.chain])
    q = place(dataclasses.replace(model, placing=placing))
    q_stand = place(model)

    def lowest(qq):
        return min(qq[cs.index(model.element(c).nodes[0], "y")] for c in model.walker.leg("right").contacts)
    dy = lowest(q_stand) - lowest(q)
    for n in model.nodes:
        q[cs.index(n, "y")] += dy
    ankle = np.array([q[cs.index("sa", "x")], q[cs.index("sa", "y")]])
    hip = np.array([q[cs.index(model.walker.hip_node, "x")], q[cs.index(model.walker.hip_node, "y")]])
    omega = -v / float(hip[1] - ankle[1])  # clockwise: the hip moves forward
    qd = np.zeros_like(q)
    mask = np.zeros(len(q), dtype=bool)
    stance = [n for seg in ("thigh_right", "shank_right") for n in model.element(seg).nodes]
    still = set(model.element("foot_right").nodes) | set(model.element("heel_link_right").nodes)
    for n in stance:
        r = np.array([q[cs.index(n, "x")], q[cs.index(n, "y")]]) - ankle
        for c, val in (("x", -omega * r[1]), ("y", omega * r[0]), ("theta", omega)):
            if _has(cs, n, c):
                qd[cs.index(n, c)], mask[cs.index(n, c)] = val, True
    for n in still:
        for c in ("x", "y", "theta"):
            if _has(cs, n, c):
                mask[cs.index(n, c)] = True
    rates = {"hat": 0.0, "thigh_left": SWING_THIGH_RATE_RAD_S, "shank_left": SWING_SHANK_RATE_RAD_S,
             "foot_left": SWING_SHANK_RATE_RAD_S}
    for seg, rate in rates.items():
        k = cs.index(model.element(seg).nodes[1], "theta")
        qd[k], mask[k] = rate, True
    p = cs.default_params(None)
    rows = active_rows(cs, frozenset())
    z, _ = correct_positions(cs, cs.z_from_q(q), p, rows)
    zd = project_velocities(cs, z, qd, mask, p, rows)
    return walk.sim.make_state(z, zd, p, frozenset())
