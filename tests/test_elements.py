"""Each element type: constraint count, remaining DOF, a hand-placed configuration
that satisfies h, and hand-computed energies (physics.md §2)."""

import math

import numpy as np
import pytest
import sympy as sp

from amputee_gym.model.elements import (
    Coordinates,
    Damper,
    FixedLink,
    FreeRigidBody,
    Hinge,
    OttoBock,
    PointMass,
    Spring,
    WeldedRigidBody,
)


def _num(expr, C, q, qd=None, params=None):
    vals = dict(zip(C.q, q))
    if qd is not None:
        vals.update(zip(C.qd, qd))
    vals[C.gx] = 0.0
    vals[C.gy] = -9.81
    for name, (sym, default) in C.params.items():
        vals.setdefault(sym, (params or {}).get(name, default))
    return float(sp.sympify(expr).subs(vals))


def _state(nodes):
    """q from {node: (x, y, theta)}."""
    return [v for n in nodes for v in nodes[n]]


def test_free_rigid_body_constraints_dof_and_energy():
    th = 0.3
    la, lb = 0.4, 0.6
    rc = np.array([1.0, 2.0])
    e = np.array([-math.sin(th), math.cos(th)])
    ra, rb = rc + la * e, rc - lb * e
    nodes = {"a": (*ra, th), "c": (*rc, th), "b": (*rb, th)}
    C = Coordinates(list(nodes))
    R = FreeRigidBody("bar", ("a", "c", "b"), m=2.0, J=0.5, la=la, lb=lb)
    h = R.constraints(C)
    assert len(h) == 6 and 9 - len(h) == 3
    q = _state(nodes)
    assert max(abs(_num(x, C, q)) for x in h) < 1e-14
    B = sp.Matrix(h).jacobian(C.q)
    assert B.subs(dict(zip(C.q, q))).rank() == 6
    qd = [0.1, 0.2, 0.0, 0.3, -0.4, 0.5, 0.0, 0.0, 0.0]
    assert _num(R.kinetic(C), C, q, qd) == pytest.approx(0.5 * 2.0 * (0.3**2 + 0.4**2) + 0.5 * 0.5 * 0.5**2)
    assert _num(R.potential(C), C, q) == pytest.approx(2.0 * 9.81 * 2.0)


def test_point_mass_has_no_constraints():
    C = Coordinates(["p"])
    P = PointMass("hip", ("p",), m=3.0)
    assert P.constraints(C) == []
    assert _num(P.kinetic(C), C, [0, 1.5, 0], [1.0, 2.0, 0]) == pytest.approx(0.5 * 3 * 5)
    assert _num(P.potential(C), C, [0, 1.5, 0]) == pytest.approx(3 * 9.81 * 1.5)


def test_fixed_link_two_nodes():
    th, alpha, l = 0.2, 0.5, 0.3
    rp = np.array([0.1, 0.2])
    rt = rp + l * np.array([-math.sin(th + alpha), math.cos(th + alpha)])
    C = Coordinates(["p", "t"])
    F = FixedLink("off", ("p", "t"), l=l, alpha=alpha)
    h = F.constraints(C)
    assert len(h) == 3  # 6 coordinates - 3 constraints = 3 DOF (the carrier's)
    assert max(abs(_num(x, C, [*rp, th, *rt, th])) for x in h) < 1e-14
    assert F.kinetic(C) == 0


def test_welded_rigid_body_three_nodes():
    th, alpha = -0.4, 0.7
    la, lb = 0.2, 0.3
    rc = np.array([0.0, 1.0])
    e = np.array([-math.sin(th + alpha), math.cos(th + alpha)])
    nodes = {"a": (*(rc + la * e), th), "c": (*rc, th), "b": (*(rc - lb * e), th)}
    C = Coordinates(list(nodes))
    W = WeldedRigidBody("w", ("a", "c", "b"), m=1.0, J=0.1, la=la, lb=lb, alpha=alpha)
    h = W.constraints(C)
    assert len(h) == 6
    assert max(abs(_num(x, C, _state(nodes))) for x in h) < 1e-14


@pytest.mark.parametrize("cls", [Spring, Damper, OttoBock])
def test_variable_length_elements_keep_b_on_the_axis(cls):
    th = 0.9  # far from vertical: the source's dropped-constraint form would be wrong here
    la, L = 0.1, 0.45
    ra = np.array([0.3, 0.7])
    e = np.array([-math.sin(th), math.cos(th)])
    rc, rb = ra - la * e, ra - L * e
    nodes = {"a": (*ra, th), "c": (*rc, th), "b": (*rb, th)}
    C = Coordinates(list(nodes))
    el = cls("x", ("a", "c", "b"), m=0.5, J=0.01, la=la)
    h = el.constraints(C)
    assert len(h) == 5 and 9 - len(h) == 4  # rigid body + the length
    q = _state(nodes)
    assert max(abs(_num(x, C, q)) for x in h) < 1e-14
    # moving b off the axis violates the slider constraint
    q_off = list(q)
    q_off[6] += 0.01 * math.cos(th)
    q_off[7] += 0.01 * math.sin(th)
    assert abs(_num(h[2], C, q_off)) > 1e-3
    assert _num(el.length(C), C, q) == pytest.approx(L)


def test_spring_potential():
    C = Coordinates(["a", "c", "b"])
    S = Spring("s", ("a", "c", "b"), m=0.0, J=0.0, la=0.1, k=200.0, L0=0.3)
    q = [0, 0, 0, 0, -0.1, 0, 0, -0.35, 0]
    assert _num(S.potential(C), C, q) == pytest.approx(0.5 * 200 * 0.05**2)


def test_damper_dissipation_is_half_c_Ldot_squared():
    C = Coordinates(["a", "c", "b"])
    D = Damper("d", ("a", "c", "b"), m=0.0, J=0.0, la=0.1, c=40.0)
    q = [0, 0, 0, 0, -0.1, 0, 0, -0.4, 0]
    qd = [0, 0, 0, 0, 0, 0, 0.7, -0.3, 0]  # sideways part of v_b does not change L
    # L = |r_a - r_b|, L̇ = (r_a - r_b)·(v_a - v_b)/L = (0.4)·(0.3)/0.4 = 0.3
    assert _num(D.dissipation(C), C, q, qd) == pytest.approx(0.5 * 40 * 0.3**2)


def test_otto_bock_damping_depends_on_direction():
    C = Coordinates(["a", "c", "b"])
    O = OttoBock("ob", ("a", "c", "b"), m=0.0, J=0.0, la=0.1, c_flex=10.0, c_ext=30.0)
    q = [0, 0, 0, 0, -0.1, 0, 0, -0.4, 0]
    D = O.dissipation(C)
    ext = _num(D, C, q, [0, 0, 0, 0, 0, 0, 0, -0.2, 0])  # b moves away: L̇ = +0.2, traction
    flex = _num(D, C, q, [0, 0, 0, 0, 0, 0, 0, +0.2, 0])  # L̇ = −0.2, compression
    assert ext == pytest.approx(0.5 * 30 * 0.04)
    assert flex == pytest.approx(0.5 * 10 * 0.04)


def test_hinge_constraints_and_friction():
    C = Coordinates(["n1", "n2"])
    H = Hinge("k", ("n1", "n2"), friction=2.0)
    h = H.constraints(C)
    assert len(h) == 2  # relative rotation stays free
    q = [0.3, 0.4, 0.1, 0.3, 0.4, -1.0]
    assert max(abs(_num(x, C, q)) for x in h) == 0
    assert _num(H.dissipation(C), C, q, [0, 0, 1.0, 0, 0, -0.5]) == pytest.approx(0.5 * 2.0 * 1.5**2)
