"""Geyer & Herr's muscle units and paths as Thatte & Geyer's public model gives them
(nitishthatte/Neuromuscular-Transfemoral-Prosthesis-Model, BodyMechParams.m): the truth the
muscle walkers' model files are tested against (tests/test_muscle_walker.py,
tests/test_able_twin.py), written from that file, not from the model builders."""

import math

#: each unit: F_max [N], l_opt [m], l_slack [m] (BodyMechParams.m lines 196–241)
UNITS = {"sol": (4000, 0.04, 0.26), "ta": (800, 0.06, 0.24), "gas": (1500, 0.05, 0.40), "vas": (6000, 0.08, 0.23),
         "ham": (3000, 0.10, 0.31), "glu": (1500, 0.11, 0.13), "hfl": (2000, 0.11, 0.10)}
#: the residual hamstring's lengths against the intact one's (line 227)
HAM_CUT = 34.87 / 46
#: each unit's path in Thatte & Geyer's angles (ankle plantarflexion, knee flexion, hip
#: extension, radians from neutral), joint by joint: (joint, r [m], φ_max [deg] or None for a
#: constant arm (the hip), φ_ref [deg], ρ, the sign of dl/dφ) (lines 114–164; the signs from
#: NeuroMuscularLibrary.slx's Link blocks)
PATHS = {
    "sol": [("ankle", 0.05, 20, -10, 0.5, -1)],
    "ta": [("ankle", 0.04, -10, 20, 0.7, +1)],
    "gas": [("ankle", 0.05, 20, -10, 0.7, -1), ("knee", 0.05, 40, 15, 0.7, -1)],
    "vas": [("knee", 0.06, 15, 55, 0.7, +1)],
    "ham": [("hip", 0.08, None, -25, 0.7, -1), ("knee", 0.05, 0, 0, 0.7, -1)],
    "glu": [("hip", 0.10, None, -30, 0.5, -1)],
    "hfl": [("hip", 0.10, None, 0, 0.5, +1)],
}


def path_length(l_opt: float, l_slack: float, path: list, angles: dict) -> float:
    """l_MTU [m] of a unit of ``l_opt`` and ``l_slack`` on ``path`` (as :data:`PATHS` gives
    it) at Thatte & Geyer's joint ``angles`` [rad]: l_opt + l_slack + Σ s ρ r [sin(φ − φ_max)
    − sin(φ_ref − φ_max)], or s ρ r (φ − φ_ref) for a constant arm (their Link blocks)."""
    length = l_opt + l_slack
    for joint, r, phi_max, phi_ref, rho, sign in path:
        if phi_max is None:
            length += sign * rho * r * (angles[joint] - math.radians(phi_ref))
        else:
            pm = math.radians(phi_max)
            length += sign * rho * r * (math.sin(angles[joint] - pm) - math.sin(math.radians(phi_ref) - pm))
    return length
