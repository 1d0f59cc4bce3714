"""Initial placing (source §4.4, ``ref`` and ``position``): absolute coordinates q0.

The reference node gets its coordinates; each chain entry places one element from a
node that is already placed, with the element's axis at the given angle from Y
(:meth:`Element.place`). Each element then places what it determines
(:meth:`Element.propagate`: hinges, two-node F links, welded F bodies). The
result satisfies each element's own constraints by construction; loop closures and
blocks are met afterwards by the corrector (:mod:`amputee_gym.solver.start`).
"""

from __future__ import annotations

import numpy as np

from .elements import COORD_INDEX, Placement
from .model import Model, ModelError


def place(model: Model) -> np.ndarray:
    """q0 [m, rad] in the layout ``[x_1, y_1, θ_1, …]`` from the placing chain."""
    at = Placement(xy={}, th={})
    pl = model.placing
    at.xy[pl.ref_node] = np.array(pl.ref_xy, dtype=float)
    at.th[pl.ref_node] = pl.ref_theta
    # nodes whose x and y are both fixed are placed where they are fixed
    fixed: dict[str, dict[str, float]] = {}
    for fx in model.fixes:
        fixed.setdefault(fx.node, {})[fx.coord] = fx.value
    for node, vals in fixed.items():
        if "x" in vals and "y" in vals and node not in at.xy:
            at.xy[node] = np.array([vals["x"], vals["y"]])

    def propagate() -> None:
        # each element places what it determines, until a sweep places no new position
        changed = True
        while changed:
            changed = False
            for el in model.elements:
                changed |= el.propagate(at)

    propagate()
    for i, st in enumerate(pl.chain):
        el = model.element(st.element)
        if st.from_node not in at.xy:
            # reach the node back through an element whose other nodes are placed
            # (a two-node F link whose tip is placed)
            for other in model.elements:
                r = other.reach_back(at, st.from_node, st.angle)
                if r is not None:
                    at.xy[st.from_node] = r
                    break
        if st.from_node not in at.xy:
            raise ModelError(
                f"{model.source}: placing.chain[{i}] places {el.name!r} from node {st.from_node!r}, "
                f"which is not placed yet; place an element that reaches it earlier in the chain"
            )
        if not el.CHAIN_PLACED:
            raise ModelError(
                f"{model.source}: placing.chain[{i}]: element {el.name!r} of type {el.TYPE} is placed "
                "automatically (hinges, point masses and two-node F links); remove it from the chain"
            )
        el.place(at, st.from_node, st.angle, st.to_node)
        propagate()
    missing = [n for n in model.nodes if n not in at.xy]
    if missing:
        raise ModelError(
            f"{model.source}: nodes {missing} are not reached by the placing chain from {pl.ref_node!r}; "
            "add chain entries for the elements that hold them"
        )
    q = np.zeros(3 * len(model.nodes))
    for i, n in enumerate(model.nodes):
        q[3 * i: 3 * i + 2] = at.xy[n]
        q[3 * i + 2] = at.th.get(n, 0.0)
    for fx in model.fixes:
        q[3 * model.nodes.index(fx.node) + COORD_INDEX[fx.coord]] = fx.value
    return q


def initial_velocity_guess(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """(q̇ guess [m/s, rad/s], mask of the coordinates whose rates the file prescribes)."""
    n = len(model.nodes)
    qd = np.zeros(3 * n)
    mask = np.zeros(3 * n, dtype=bool)
    for el_name, rate in model.placing.rates.items():
        el = model.element(el_name)
        for node in el.nodes:
            k = 3 * model.nodes.index(node) + 2
            qd[k] = rate
            mask[k] = True
    for node, (vx, vy) in model.placing.velocities.items():
        if node not in model.nodes:
            raise ModelError(f"{model.source}: placing.velocities: unknown node {node!r}; nodes are {model.nodes}")
        k = 3 * model.nodes.index(node)
        qd[k: k + 2] = (vx, vy)
        mask[k: k + 2] = True
    return qd, mask
