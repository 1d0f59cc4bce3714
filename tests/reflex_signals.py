"""Sensory signals made into a simulator's outputs, for the reflex person's tests.

:func:`outputs_sensing` writes a wanted signal vector ``x`` (in a ``ReflexController``'s
``signals`` order) into the kernel outputs and parameters the controller senses from: each
tendon force is ``x`` F_max, each fibre length ``x`` l_opt, a leg's load all on its first
contact's normal force, its feet's x on each of its contacts, the knee's flexion on the
thigh's angle, the lean on the trunk's angle. Both the compiled step and the Python one then
sense ``x`` (to a rounding), with nothing of theirs replaced."""

from __future__ import annotations

import numpy as np


def outputs_sensing(ctrl, x: np.ndarray, p: np.ndarray) -> dict:
    """An aux dictionary (``raw``) whose sensing is ``x``; writes the fibre lengths into ``p``."""
    cs = ctrl.cs
    nq = cs.aux_layout.q.stop
    raw = np.zeros(cs.aux_layout.size)
    q, qd = raw[:nq], raw[nq:2 * nq]
    S = ctrl.index
    q[ctrl.trunk_angle] = -x[S["lean"]]
    qd[ctrl.trunk_angle] = -x[S["lean_rate"]]
    for (leg, role), i in ctrl.a_force.items():
        if f"F_{role}_{leg}" in S:
            raw[i] = x[S[f"F_{role}_{leg}"]] * ctrl.f_max[(leg, role)]
    for (leg, role), i in ctrl.i_l.items():
        if f"l_{role}_{leg}" in S:
            p[i] = x[S[f"l_{role}_{leg}"]] * ctrl.l_opt[(leg, role)]
    for leg in ctrl.legs:
        raw[ctrl.normal_force[leg][0]] = x[S[f"load_{leg}"]] * ctrl.body_weight_N
        for k in ctrl.contact_x[leg]:
            q[k] = x[S[f"x_{leg}"]]
        if leg in ctrl.knee:
            i, _j = ctrl.knee[leg]
            q[i], qd[i] = x[S[f"knee_{leg}"]], x[S[f"knee_rate_{leg}"]]
    return {"raw": raw, "q": q, "qd": qd}
