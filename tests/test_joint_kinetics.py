"""The gait lab's net joint moments against inverse dynamics.

The moments (``amputee_gym.gait_lab.joint_kinetics``) are the generalised force that
the internal elements apply along each joint's virtual rotation. The truth they are
held to is Newton–Euler on the distal segments, from the motion alone: the absolute
accelerations (Φ z̈ + Φ̇ ż, from the kinematics), the segments' masses and inertias,
gravity and the ground's reaction at each contact point, and the loop closures'
multipliers for the four-bar knee. The integrator satisfies its equations with
HHT-α's weighting, M a + g at the step's end less w (M a + g) at its start, w = α/(1+α),
so the two sides are compared with that weighting, solver step by solver step.
"""

import math

import numpy as np
import pytest

from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv
from amputee_gym.gait_lab.joint_kinetics import JointKinetics
from amputee_gym.model.placing import place


@pytest.fixture(scope="module")
def walking():
    """The trunk walker 1.6 s into the scripted person's walk, and its joints."""
    env = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=1.1)
    env.reset(seed=1)
    for _ in range(80):
        env.step(env.nominal_action())
    return env, JointKinetics(env.model, env.cs, place(env.model))


def _external(cs, model, aux, p):
    """Gravity on every mass and the ground's reaction at each contact node [N]."""
    F = np.zeros(cs.nq)
    F[0::3] = cs.masses[0::3] * p[cs.param("gravity.x")]
    F[1::3] = cs.masses[1::3] * p[cs.param("gravity.y")]
    for c in (e for e in model.elements if e.TYPE == "G"):
        n = c.nodes[0]
        F[cs.index(n, "x")] += cs.output(aux, f"{c.name}.grf_x")
        F[cs.index(n, "y")] += cs.output(aux, f"{c.name}.grf_y")
    return F


def _newton_euler(cs, model, s, a, dz, eps=1e-6):
    """δzᵀ [Φᵀ (m A − F_ext) + Bᵀ λ] at state ``s`` with the step's accelerations ``a``:
    the moment the motion needs about the joint."""
    Phi = cs.phi_jacobian(s.z, s.p)
    dPhi = (cs.phi_jacobian(s.z + eps * s.zd, s.p) - cs.phi_jacobian(s.z - eps * s.zd, s.p)) / (2 * eps)
    A = Phi @ a + dPhi @ s.zd
    cs.evaluate(s.z, s.zd, np.zeros(cs.n), np.zeros(cs.m), s.p)
    return float((Phi @ dz) @ (cs.masses * A - _external(cs, model, cs.aux(s.z, s.zd, s.p), s.p))
                 + dz @ (cs.B.T @ s.lam))


def test_the_net_joint_moments_equal_inverse_dynamics_step_by_step(walking):
    env, jk = walking
    sim, cs, m = env.sim, env.cs, env.model
    alpha = sim.settings.alpha
    w = alpha / (1.0 + alpha)
    worst, unweighted = 0.0, 0.0
    for _ in range(25):
        s0 = sim.get_state()
        s1 = sim.step()
        assert s1.t - s0.t == pytest.approx(sim.settings.dt) and np.array_equal(s0.p, s1.p)
        for j in jk.joints:
            dz = jk.rotation(j, s1.z, s1.p)
            ne1, ne0 = (_newton_euler(cs, m, s, s1.zdd, dz) for s in (s1, s0))
            el1, el0 = (jk.virtual_work(s.z, s.zd, s.p, [dz])[0] for s in (s1, s0))
            scale = max(abs(el1), 1.0)
            worst = max(worst, abs((ne1 - w * ne0) - (el1 - w * el0)) / scale)
            unweighted = max(unweighted, abs(ne1 - el1) / scale)
    assert worst < 1e-6
    # the weighting is what makes them equal: at the step's end alone they differ
    assert unweighted > 100 * worst


def _bodies_of(model, names):
    """The nodes of the named segments and of the fixed links they carry."""
    nodes = set()
    for n in names:
        nodes |= set(model.element(n).nodes)
    for el in model.elements:
        if el.TYPE == "F" and len(el.nodes) == 2 and el.nodes[0] in nodes:
            nodes.add(el.nodes[1])
    return nodes


#: each joint's distal side as the model file draws it (amputee_walker_trunk.yaml)
DISTAL = {"hip_intact": ("thigh_sound", "shank_sound", "foot_sound"), "knee_intact": ("shank_sound", "foot_sound"),
          "ankle_intact": ("foot_sound",), "ankle_prosthetic": ("foot_prosthetic",),
          "hip_prosthetic": ("socket", "link_anterior", "link_posterior", "pylon", "hydraulic", "ebs",
                             "foot_prosthetic")}
#: each tree joint's hinge node on its distal side
HINGE = {"hip_intact": "sh", "knee_intact": "sk2", "ankle_intact": "fa", "ankle_prosthetic": "pfa",
         "hip_prosthetic": "ph"}


def test_each_joints_virtual_rotation_turns_its_distal_side_about_the_joint(walking):
    """The moment is Newton-Euler about the joint centre only if δz turns the distal
    segments rigidly about the hinge and holds the rest: checked node by node against
    the model file's segments."""
    env, jk = walking
    cs, m, s = env.cs, env.model, env.sim.state
    q = cs.positions(s.z, s.p)
    Phi = cs.phi_jacobian(s.z, s.p)
    xyz = lambda a, n: np.array([a[cs.index(n, c)] for c in ("x", "y", "theta")])  # noqa: E731
    joints = {j.name: j for j in jk.joints}
    for name, segments in DISTAL.items():
        v = Phi @ jk.rotation(joints[name], s.z, s.p)
        distal = _bodies_of(m, segments)
        hinge = xyz(q, HINGE[name])
        for n in m.nodes:
            r = xyz(q, n)
            want = np.array([-(r[1] - hinge[1]), r[0] - hinge[0], 1.0]) if n in distal else np.zeros(3)
            assert np.allclose(xyz(v, n), want, atol=1e-9), (name, n)
    # the four-bar knee: the socket's side stays, the pylon and foot turn as one body by
    # one radian against the socket, and the linkage stays closed
    dz = jk.rotation(joints["knee_prosthetic"], s.z, s.p)
    v = Phi @ dz
    for n in _bodies_of(m, ("hat", "socket", "thigh_sound", "shank_sound", "foot_sound")):
        assert np.allclose(xyz(v, n), 0.0, atol=1e-12), n
    rigid = sorted(_bodies_of(m, ("pylon", "foot_prosthetic")))
    for a in rigid:
        assert xyz(v, a)[2] == pytest.approx(1.0), a
    for a, b in zip(rigid, rigid[1:]):
        d, dv = xyz(q, a)[:2] - xyz(q, b)[:2], xyz(v, a)[:2] - xyz(v, b)[:2]
        assert d @ dv == pytest.approx(0.0, abs=1e-9), (a, b)  # no stretch: a rigid motion
    cs.evaluate(s.z, s.zd, np.zeros(cs.n), np.zeros(cs.m), s.p)
    assert np.allclose(cs.B @ dz, 0.0, atol=1e-12)


def test_the_tree_joints_moments_are_their_elements_torques(walking):
    """Read off the model file: each joint's actuators, stops, springs and hinge
    friction, with +τ on an element's first node."""
    env, jk = walking
    cs, s = env.cs, env.sim.state
    aux = cs.aux(s.z, s.zd, s.p)
    o = lambda name: cs.output(aux, name)  # noqa: E731
    rate = lambda node: aux["qd"][cs.index(node, "theta")]  # noqa: E731
    got = jk.moments(s.z, s.zd, s.p)
    expect = {
        "hip_intact": o("hip_sound_muscle.torque"),
        "knee_intact": (-o("knee_sound_muscle.torque") - o("knee_limit_sound.torque")
                        + 0.05 * (rate("sk1") - rate("sk2"))),
        "ankle_intact": (o("ankle_sound_muscle.torque") - o("ankle_sound_balance.torque")
                         + o("ankle_limit_sound.torque") + 0.05 * (rate("sa") - rate("fa"))),
        "hip_prosthetic": o("hip_residual_muscle.torque"),
        "ankle_prosthetic": o("foot_spring.torque") - s.p[cs.param("foot_spring.c")] * (rate("pfc") - rate("pc2")),
    }
    for name, v in expect.items():
        assert got[name] == pytest.approx(v, rel=1e-12, abs=1e-12), name
    # the four-bar knee carries more than its stop: the hydraulic, the EBS spring, the pivots
    assert abs(got["knee_prosthetic"] + o("knee_limit_prosthetic.torque")) > 1e-3


def test_the_clinical_curves_follow_the_conventions(walking):
    env, jk = walking
    cs, s = env.cs, env.sim.state
    c = jk.curves(s.z[None, :], s.zd[None, :], s.p[None, :], env.body_mass_kg)
    mom = jk.moments(s.z, s.zd, s.p)
    aux = cs.aux(s.z, s.zd, s.p)
    th = lambda n: aux["q"][cs.index(n, "theta")]  # noqa: E731
    rate = lambda n: aux["qd"][cs.index(n, "theta")]  # noqa: E731
    assert c["knee_intact"]["angle_deg"][0] == pytest.approx(math.degrees(th("st") - th("ss")))  # flexion +
    assert c["hip_intact"]["angle_deg"][0] == pytest.approx(math.degrees(th("st") - th("hc")))
    # the knee's extensor moment is the torque on the shank; the hip's and ankle's are minus theirs
    assert c["knee_intact"]["moment_Nm_kg"][0] == pytest.approx(mom["knee_intact"] / env.body_mass_kg)
    assert c["hip_intact"]["moment_Nm_kg"][0] == pytest.approx(-mom["hip_intact"] / env.body_mass_kg)
    assert c["ankle_intact"]["moment_Nm_kg"][0] == pytest.approx(-mom["ankle_intact"] / env.body_mass_kg)
    # power: the moment on the distal segment times its rate against the proximal
    r = rate("fc") - rate("ss")
    assert c["ankle_intact"]["power_W_kg"][0] == pytest.approx(mom["ankle_intact"] * r / env.body_mass_kg)
    # standing, the ankle is dorsiflexed by the shank's forward lean over the flat foot
    q0 = place(env.model)
    z0 = cs.z_from_q(q0)
    a0 = jk.curves(z0[None, :], np.zeros((1, cs.n)), s.p[None, :], 75.0)["ankle_intact"]["angle_deg"][0]
    assert a0 == pytest.approx(-math.degrees(q0[cs.index("ss", "theta")]), abs=1e-9)


def test_on_the_muscle_walker_the_moments_read_each_samples_own_muscle_states():
    """The muscles' fibres and activations change at every solver step (after it, and the
    accelerations are made consistent with the new tendon forces): the moments at a step's
    end equal inverse dynamics with that state's own parameters, and not with the
    parameters the step started from. The gait lab's record keeps each sample's."""
    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping")
    env.reset(seed=0)
    for _ in range(5):
        env.step(env.nominal_action())
    sim, cs, m = env.sim, env.cs, env.model
    jk = JointKinetics(m, cs, place(m))
    env.gait.reset_streams(sim.state)
    worst, stale, states = 0.0, 0.0, [sim.get_state()]
    for _ in range(20):
        s0 = sim.get_state()
        s1 = sim.step()
        states.append(sim.get_state())
        for j in jk.joints:
            dz = jk.rotation(j, s1.z, s1.p)
            ne = _newton_euler(cs, m, s1, s1.zdd, dz)
            own = jk.virtual_work(s1.z, s1.zd, s1.p, [dz])[0]
            old = jk.virtual_work(s1.z, s1.zd, s0.p, [dz])[0]
            scale = max(abs(own), 1.0)
            worst, stale = max(worst, abs(ne - own) / scale), max(stale, abs(ne - old) / scale)
    assert worst < 1e-6
    assert stale > 1e-3  # the step's start parameters miss
    p = env.gait.sample_params(np.arange(len(states)))
    muscle = env.gait._muscle_params
    assert np.array_equal(p[:, muscle], np.stack([s.p[muscle] for s in states]))
