"""Net joint moments and powers of a walker with a trunk and three-segment legs.

A joint is the pair (proximal, distal) of segments: hip (trunk, thigh), knee (thigh,
shank) and ankle (shank, foot) of each leg in ``walker.legs``. Its **net moment** is
the generalised force, on the coordinates z, of every internal element (actuators P,
springs K, stops L, hinge friction H, the variable-length bodies O, S and D, muscles M and
MD) along the
joint's virtual rotation δz: the distal segment and what hangs on it turn by one
radian against the proximal one, everything else held. For a tree joint δz is fixed
(the absolute angle of each distal segment + 1); for a joint bridged by a linkage (the
prosthesis's four-bar knee) the linkage's bodies follow from the loop closures
(B δz = 0), so that the moment is the generalised force conjugate to the
socket–pylon angle, which the four-bar's single-axis-free motion needs. The elements'
generalised force is what the simulator applied: for the coefficients that are
runtime parameters (the actuators', springs', stops' and the hydraulic's damping) the
compiled kernel's f with them and with them set to zero; for those compiled into the
equations (hinge friction, the S spring's stiffness), their virtual work from the
positions and rates; for a muscle (M, MD), its tendon's force times its path's change along
δz (its generalised force is −F_T ∂l̇_MTU/∂ż), read with the muscles' states of each
sample. Internal elements that do no virtual work along δz (the
ankle's, for the hip) drop out.

Conventions (those of the normative table, ``data/schwartz2008_sagittal.json``):

- angles [deg]: hip flexion is the thigh against the **trunk** (the model has no
  pelvis: the reference's hip flexion is against the pelvis), knee flexion the thigh
  against the shank, ankle dorsiflexion the foot against the shank from the neutral
  foot (perpendicular to a vertical shank: the foot's angle standing flat on level
  ground in the model's placed start);
- moments [N·m/kg]: the internal net moment on the distal segment per body mass,
  hip and knee extensor-positive, ankle plantarflexor-positive;
- powers [W/kg]: moment × the joint's angular rate, generation positive.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

#: the internal elements whose force coefficients are zeroed to isolate them, by type
FORCE_PARAMS = {"P": ("u", "kp", "kd"), "K": ("k_pos", "k_neg", "c"), "L": ("k",), "H": ("friction",),
                "O": ("c_flex", "c_ext", "k"), "S": ("k",), "D": ("c",)}
#: the joints of a leg: (name, proximal segment's index in the leg (-1: the trunk),
#: distal segment's index, the clinical sign of the angle (distal − proximal), of the
#: moment on the distal segment)
LEG_JOINTS = (("hip", -1, 0, +1, -1), ("knee", 0, 1, -1, +1), ("ankle", 1, 2, +1, -1))


@dataclass(frozen=True)
class Joint:
    """One joint: its name (``hip_intact``, ...), its segments' elements, the z indices
    of the bodies that turn with the distal segment and of the linkage's bodies (empty
    for a tree joint), the clinical signs and the angle's offset [rad]."""

    name: str
    proximal: str
    distal: str
    turning: tuple[int, ...]
    linkage: tuple[int, ...]
    angle_sign: int
    moment_sign: int
    offset_rad: float


def _bodies(model) -> tuple[dict[str, str], dict[str, set[str]]]:
    """Each node's body (the segment element it is rigid with) and each body's
    neighbours through hinges."""
    body: dict[str, str] = {}
    for el in model.elements:
        if el.TYPE in ("R", "O", "S", "D") and len(el.nodes) == 3:
            for n in el.nodes:
                body[n] = el.name
    changed = True
    while changed:  # fixed links carry their second node with the first's body
        changed = False
        for el in model.elements:
            if el.TYPE == "F" and len(el.nodes) == 2 and el.nodes[0] in body and el.nodes[1] not in body:
                body[el.nodes[1]] = body[el.nodes[0]]
                changed = True
    near: dict[str, set[str]] = {b: set() for b in set(body.values())}
    for el in model.elements:
        if el.TYPE == "H" and all(n in body for n in el.nodes):
            a, b = (body[n] for n in el.nodes)
            if a != b:
                near[a].add(b)
                near[b].add(a)
    return body, near


def _reach(near: dict[str, set[str]], start: str, avoid: set[str]) -> set[str]:
    seen, todo = {start}, deque([start])
    while todo:
        for b in near[todo.popleft()]:
            if b not in seen and b not in avoid:
                seen.add(b)
                todo.append(b)
    return seen


class JointKinetics:
    """The joints of ``model`` (a walker with a trunk part and legs of three segments)
    compiled as ``cs``, and their net moments at states (:meth:`moments`)."""

    def __init__(self, model, cs, standing_q: np.ndarray) -> None:
        from ..model.model import ModelError

        w = model.walker
        if w is None or not w.has_part("trunk") or any(len(leg.segments) != 3 for leg in w.legs):
            raise ModelError(f"{model.source}: joint kinetics need walker.parts.trunk and legs of three segments "
                             "(thigh, shank, foot)")
        self.model, self.cs = model, cs
        _body, near = _bodies(model)
        zi = {name: k for k, name in enumerate(cs.z_names)}
        theta = lambda seg: zi[f"{model.element(seg).centre}.theta"]  # noqa: E731
        base = cs.z_names[0].split(".")[0]
        from .walker import walker_sides

        by_foot = walker_sides(model)
        sides = {leg.label: by_foot[leg.foot] for leg in w.legs}
        self.joints: list[Joint] = []
        for leg in w.legs:
            chain = [w.part("trunk"), *leg.segments]
            for name, i, j, a_sign, m_sign in LEG_JOINTS:
                prox, dist = chain[i + 1], chain[j + 1]
                distal = _reach(near, dist, {prox})
                loop = {b for b in distal if b != dist and prox in _reach(near, b, {dist}) | near[b]}
                turning = _reach(near, dist, {prox} | loop)
                if any(model.element(b).centre == base for b in distal):
                    raise ModelError(f"{model.source}: the base of the coordinates is on the distal side of "
                                     f"{leg.label} {name}")
                off = 0.0
                if name == "ankle":  # the neutral foot: flat on the ground, the shank vertical
                    off = float(standing_q[cs.index(model.element(dist).centre, "theta")])
                self.joints.append(Joint(f"{name}_{sides[leg.label]}", prox, dist,
                                         tuple(sorted(theta(b) for b in turning)),
                                         tuple(sorted(theta(b) for b in loop)), a_sign, m_sign, off))
        self._zeroed = np.array(sorted(cs.param(f"{el.name}.{k}") for el in model.elements
                                       for k in FORCE_PARAMS.get(el.TYPE, ()) if f"{el.name}.{k}" in cs.param_index),
                                dtype=np.intp)
        #: hinges with friction: (q index of θ_1, of θ_2, c [N·m·s/rad])
        self._hinges = [(cs.index(el.nodes[0], "theta"), cs.index(el.nodes[1], "theta"), float(el.friction))
                        for el in model.elements if el.TYPE == "H" and float(el.friction) != 0.0
                        and f"{el.name}.friction" not in cs.param_index]
        #: variable-length bodies with a compiled spring or damper: (q x, y of a), (of b), k, L0, c
        self._strokes = []
        for el in model.elements:
            if el.TYPE in ("S", "O", "D"):
                k = float(getattr(el, "k", 0.0)) if f"{el.name}.k" not in cs.param_index else 0.0
                c = float(el.c) if el.TYPE == "D" and f"{el.name}.c" not in cs.param_index else 0.0
                if k or c:
                    a, b = el.nodes[0], el.nodes[2]
                    self._strokes.append(((cs.index(a, "x"), cs.index(a, "y")), (cs.index(b, "x"), cs.index(b, "y")),
                                          k, float(getattr(el, "L0", 0.0)), c))
        #: muscles (M, MD): their aux indices of the tendon's force and the path's lengthening speed
        L = cs.aux_layout
        self._muscles = [(L.index(f"{el.name}.tendon_force"), L.index(f"{el.name}.lengthening_speed"))
                         for el in model.elements if el.MUSCLE]
        #: each joint's z indices of its proximal and distal segments' angles
        self._z_theta = {j.name: (theta(j.proximal), theta(j.distal)) for j in self.joints}

    def rotation(self, joint: Joint, z: np.ndarray, p: np.ndarray) -> np.ndarray:
        """δz of the joint's virtual rotation at ``z``: the distal side +1 rad."""
        dz = np.zeros(self.cs.n)
        dz[list(joint.turning)] = 1.0
        if joint.linkage:
            cs = self.cs
            cs.evaluate(z, np.zeros(cs.n), np.zeros(cs.n), np.zeros(cs.m), p)
            B = cs.B
            u = list(joint.linkage)
            dz[u] = np.linalg.lstsq(B[:, u], -B @ dz, rcond=None)[0]
        return dz

    def internal_forces(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The generalised force on z [N, N·m] of the internal elements whose force
        coefficients are runtime parameters, at a state (f without them − f)."""
        cs = self.cs
        zero = np.zeros(cs.n)
        cs.evaluate(z, zd, zero, np.zeros(cs.m), p)
        f = cs.f.copy()
        p0 = p.copy()
        p0[self._zeroed] = 0.0
        cs.evaluate(z, zd, zero, np.zeros(cs.m), p0)
        return cs.f - f

    def _compiled_in(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray, dzs: list[np.ndarray]) -> list[float]:
        """The virtual work along each of ``dzs`` of the forces whose coefficients are
        compiled into the equations: hinge friction, D = ½ c (θ̇_1 − θ̇_2)², and the
        springs of S (and of O and D where they have one), V = ½ k (L − L0)²,
        D = ½ c L̇²."""
        cs = self.cs
        aux = cs.aux(z, zd, p)
        q, qd = aux["q"], aux["qd"]
        Phi = cs.phi_jacobian(z, p)
        out = []
        for dz in dzs:
            dq = Phi @ dz
            w = 0.0
            for th1, th2, c in self._hinges:
                w -= c * (qd[th1] - qd[th2]) * (dq[th1] - dq[th2])
            for (xa, ya), (xb, yb), k, L0, c in self._strokes:
                d = np.array([q[xa] - q[xb], q[ya] - q[yb]])
                L = float(np.hypot(*d))
                u = d / L
                dL = float(u @ [dq[xa] - dq[xb], dq[ya] - dq[yb]])
                Ld = float(u @ [qd[xa] - qd[xb], qd[ya] - qd[yb]])
                w -= (k * (L - L0) + c * Ld) * dL
            if self._muscles:  # a tendon's pull F_T, whose generalised force is −F_T ∂l̇_MTU/∂ż
                along = cs.aux(z, dz, p)["raw"]  # l̇_MTU at ż = δz: the path's change along δz
                raw = aux["raw"]
                w -= sum(float(raw[i_f]) * float(along[i_v]) for i_f, i_v in self._muscles)
            out.append(w)
        return out

    def virtual_work(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray, dzs: list[np.ndarray]) -> list[float]:
        """The internal elements' virtual work [J per unit of δz] along each of ``dzs`` at a state."""
        g = self.internal_forces(z, zd, p)
        return [float(dz @ g) + w for dz, w in zip(dzs, self._compiled_in(z, zd, p, dzs))]

    def moments(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray) -> dict[str, float]:
        """Each joint's generalised moment [N·m] on its distal side (+ turning it
        counter-clockwise against the proximal segment) at a state."""
        dzs = [self.rotation(j, z, p) for j in self.joints]
        return {j.name: w for j, w in zip(self.joints, self.virtual_work(z, zd, p, dzs))}

    def centre_of_mass(self, z: np.ndarray, p: np.ndarray) -> tuple[float, float]:
        """The centre of mass's (x, y) [m] at ``z`` (the masses in ``p``: a drawn payload)."""
        cs, w = self.cs, self.model.walker
        q = cs.positions(z, p)
        m = cs.masses[0::3].copy()
        if w.has_part("payload") and f"{w.part('payload')}.m" in cs.param_index:  # its runtime mass
            i = cs.param(f"{w.part('payload')}.m")
            m[self.model.nodes.index(self.model.element(w.part("payload")).nodes[0])] += p[i] - cs.param_defaults[i]
        return float(m @ q[0::3] / m.sum()), float(m @ q[1::3] / m.sum())

    def curves(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray, mass_kg: float) -> dict[str, dict[str, np.ndarray]]:
        """Per joint, from samples of the coordinates ``z``, their rates ``zd`` and the
        parameters in force at each (rows of ``p``): ``angle_deg``, ``moment_Nm_kg`` and
        ``power_W_kg`` (per body mass ``mass_kg``) in the clinical conventions (the
        module docstring)."""
        n = len(z)
        out = {j.name: {"angle_deg": np.empty(n), "moment_Nm_kg": np.empty(n), "power_W_kg": np.empty(n)}
               for j in self.joints}
        for k in range(n):
            taus = self.moments(z[k], zd[k], p[k])
            for j in self.joints:
                a, b = self._z_theta[j.name]
                o = out[j.name]
                o["angle_deg"][k] = np.degrees(j.angle_sign * (z[k, b] - z[k, a]) - j.offset_rad)
                o["moment_Nm_kg"][k] = j.moment_sign * taus[j.name] / mass_kg
                o["power_W_kg"][k] = taus[j.name] * (zd[k, b] - zd[k, a]) / mass_kg
        return out
