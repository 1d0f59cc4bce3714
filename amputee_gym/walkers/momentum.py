"""Angular momentum about a point, and gravity's moment about it.

For a walker with point feet, the ground's force on the stance foot passes through the
contact point C, and every other force that acts on it (hip torque, knee stops,
hinge friction, the hydraulic and the EBS spring) is internal. So in single stance

    dH_C/dt = M_g,C = Σ_i (r_i − r_C) × m_i g⃗          (z components)

with H_C = Σ_i [m_i (r_i − r_C) × ṙ_i + J_i θ̇_i]. A hip torque changes H_C only
through the configuration (where it moves the legs' mass, and so the centre of mass
relative to the foot); it cannot add angular momentum of its own. At a heel strike the
impulse passes through the new contact point, so H about that point is kept through the
impact. These are the budget of a walking step (experiments/momentum_budget.py), and an
independent check of the simulator (tests/test_momentum.py).

Sign: z out of the page, counter-clockwise positive. The walkers walk in +x, so a
walker rotating forward about its stance foot has H_C < 0.
"""

from __future__ import annotations

import numpy as np

from ..solver.simulator import Simulator
from ..solver.state import State


def _bodies(sim: Simulator, state: State) -> list[tuple[str, float, float]]:
    """(centre node, mass [kg], rotational inertia [kg m^2]) of every massive element, with
    runtime mass parameters (``<name>.m``) read from the state."""
    cs = sim.cs
    out = []
    for el in sim.model.elements:
        c = el.centre
        m = float(getattr(el, "m", 0.0) or 0.0)
        J = float(getattr(el, "J", 0.0) or 0.0)
        if c is None or (m == 0.0 and J == 0.0):
            continue
        key = f"{el.name}.m"
        if key in cs.param_index:
            m = float(state.p[cs.param(key)])
        out.append((c, m, J))
    return out


def angular_momentum(sim: Simulator, state: State, point: tuple[float, float] | str,
                     q: np.ndarray | None = None, qd: np.ndarray | None = None) -> tuple[float, float]:
    """``(H, M_g)``: the walker's angular momentum [kg m^2/s] about ``point`` and gravity's
    moment [N m] about it, z components. ``point`` is ``(x, y)`` [m] in the slope frame
    or a node name (its position at ``state``; the point is fixed in space, so for a
    moving node H is about where the node is, not a moving reference). ``q``, ``qd``:
    the state's absolute coordinates and rates, where the caller has them already."""
    cs = sim.cs
    if q is None or qd is None:
        aux = cs.aux(state.z, state.zd, state.p)
        q, qd = aux["q"], aux["qd"]
    if isinstance(point, str):
        xc, yc = float(q[cs.index(point, "x")]), float(q[cs.index(point, "y")])
    else:
        xc, yc = float(point[0]), float(point[1])
    gx, gy = float(state.p[cs.param("gravity.x")]), float(state.p[cs.param("gravity.y")])
    H = Mg = 0.0
    for c, m, J in _bodies(sim, state):
        ix, iy, it = cs.index(c, "x"), cs.index(c, "y"), cs.index(c, "theta")
        x, y = q[ix] - xc, q[iy] - yc
        H += m * (x * qd[iy] - y * qd[ix]) + J * qd[it]
        Mg += m * (x * gy - y * gx)
    return float(H), float(Mg)


def centre_of_mass(sim: Simulator, state: State) -> np.ndarray:
    """The walker's centre of mass ``(x, y)`` [m] in the slope frame, weighted by the
    state's masses (runtime mass parameters included, so with the file's masses the
    weights sum to ``Model.total_mass``)."""
    cs = sim.cs
    q = cs.positions(state.z, state.p)
    tot, r = 0.0, np.zeros(2)
    for c, m, _J in _bodies(sim, state):
        tot += m
        r += m * np.array([q[cs.index(c, "x")], q[cs.index(c, "y")]])
    return r / tot
