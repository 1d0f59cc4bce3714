"""Write amputee_gym/models/amputee_walker_muscle.yaml: the trunk walker driven by Hill
muscles (element M, docs/physics.md §10) instead of PD torques (physics.md §11).

The body, the prosthesis, the contacts and the joint ranges are the trunk walker's
(amputee_walker_trunk.yaml, scripts/build_amputee_walker_trunk.py), read from that file.
What changes:

- The sound leg has Geyer & Herr's (2010) seven muscles: soleus SOL, tibialis anterior
  TA, gastrocnemius GAS (ankle and knee), vasti VAS, hamstrings HAM (hip and knee),
  glutei GLU and hip flexors HFL. The residual thigh keeps the hip muscles a transfemoral
  amputation leaves (Thatte & Geyer 2016): GLU, HFL and the cut hamstrings HAM as a hip
  extensor, their fibre and tendon lengths scaled by 34.87/46 = 0.758.
- The P elements that held and drove the joints stay as joint sensors of zero strength
  (``tau_max = tau_min = 0``: they can push nothing), so that the observation reads the
  joint angles as on the trunk walker. The world-frame balance element
  ``ankle_sound_balance`` is gone: the muscle walker balances on its muscles.

The numbers (:data:`UNITS`, :data:`PATHS`) are those of Thatte & Geyer's public model
(github.com/nitishthatte/Neuromuscular-Transfemoral-Prosthesis-Model, BodyMechParams.m:
the paths at lines 114–164, the units at 196–241, the cut hamstring at 225–229), which
holds Geyer & Herr's parameters; the signs of each path are that model's "… Link" blocks
in NeuroMuscularLibrary.slx. Their joint angles, in radians from neutral: the ankle's
plantarflexion from the foot at right angles to the shank, the knee's flexion, the hip's
extension (Geyer & Herr's 2010 angles less 90°, 180° less theirs, and theirs less 180°).

Scaling: Geyer & Herr's body is 80 kg with legs of 1.0 m (thigh and shank 0.5 m each,
BodyMechParams.m lines 39–72); the trunk walker is built on a 75 kg person (Winter's
segments; with the prosthesis its body is 70.1 kg) with legs of 0.859 m. Lengths (l_opt,
l_slack, moment arms r) scale by the leg lengths' ratio λ = 0.859, so that every strain and
fibre length per l_opt is Geyer's at the same joint angles; forces by the persons' masses'
ratio μ = 75/80, and by 1/ρ: the moment arm is −dl_MTU/dφ = ρ r cos(φ − φ_max)
(docs/physics.md §10.2), where Geyer & Herr apply r cos(φ − φ_max), so a unit of F_max/ρ
gives about its joint the torque Geyer & Herr's unit gives at the same activation, fibre
length and velocity (their joint strength), and its force per F_max, which their reflex
gains multiply, is theirs. So a unit's torque per the person's weight and leg length is
Geyer's (F ρ r ∝ μ λ ∝ m g L). Angles, ρ and v_max [l_opt/s] do not change. The fibres'
slow-twitch ratio is OpenSim's probe default of 0.5 (muscle/metabolics.py) for every muscle: BodyMechParams.m's ratios
(lines 243–258) cite a web forum, which is not a source.

Departures from Geyer & Herr: each fibre has a damping of 0.01 F_max per v_max (the
element needs one, physics.md §10.1); the moment arm is −dl_MTU/dφ (ρ r cos(φ − φ_max)),
not r cos(φ − φ_max) (physics.md §10.2).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

MODELS = Path(__file__).resolve().parent.parent / "amputee_gym" / "models"
TRUNK = MODELS / "amputee_walker_trunk.yaml"
OUT = MODELS / "amputee_walker_muscle.yaml"

#: Geyer & Herr's body (BodyMechParams.m lines 39–72): 80 kg, legs of 0.5 + 0.5 m
GEYER_MASS_KG, GEYER_LEG_M = 80.0, 1.0
#: the residual hamstring's lengths against the intact one's (BodyMechParams.m line 227)
HAM_CUT = 34.87 / 46.0
#: each unit: F_max [N], l_opt [m], v_max [l_opt/s], l_slack [m] (BodyMechParams.m 196–241)
UNITS = {"SOL": (4000, 0.04, 6, 0.26), "TA": (800, 0.06, 12, 0.24), "GAS": (1500, 0.05, 12, 0.40),
         "VAS": (6000, 0.08, 12, 0.23), "HAM": (3000, 0.10, 12, 0.31), "GLU": (1500, 0.11, 12, 0.13),
         "HFL": (2000, 0.11, 12, 0.10), "HAMCut": (3000, HAM_CUT * 0.10, 12, HAM_CUT * 0.31)}
#: each unit's path, joint by joint: (joint, r [m], φ_max [deg], φ_ref [deg], ρ, sign, arm)
#: in Thatte & Geyer's angles; arm 1: r cos(φ − φ_max), 0: constant (BodyMechParams.m 114–164);
#: sign +1 where the unit lengthens as the angle grows (the Link blocks' sums)
PATHS = {
    "SOL": [("ankle", 0.05, 20, -10, 0.5, -1, 1)],
    "TA": [("ankle", 0.04, -10, 20, 0.7, +1, 1)],
    "GAS": [("ankle", 0.05, 20, -10, 0.7, -1, 1), ("knee", 0.05, 40, 15, 0.7, -1, 1)],
    "VAS": [("knee", 0.06, 15, 55, 0.7, +1, 1)],
    "HAM": [("hip", 0.08, 0, -25, 0.7, -1, 0), ("knee", 0.05, 0, 0, 0.7, -1, 1)],
    "GLU": [("hip", 0.10, 0, -30, 0.5, -1, 0)],
    "HFL": [("hip", 0.10, 0, 0, 0.5, +1, 0)],
    "HAMCut": [("hip", 0.08, 0, -25, 0.7, -1, 0)],
}
#: the muscles of each side: (element name, unit)
SOUND = [("sol_sound", "SOL"), ("ta_sound", "TA"), ("gas_sound", "GAS"), ("vas_sound", "VAS"),
         ("ham_sound", "HAM"), ("glu_sound", "GLU"), ("hfl_sound", "HFL")]
RESIDUAL = [("glu_residual", "GLU"), ("hfl_residual", "HFL"), ("ham_residual", "HAMCut")]
#: Geyer & Herr's activation time constant [s] (BodyMechParams.m line 176)
TAU_S = 0.01
#: the fibres' damping [F_max per v_max] (the element's default)
FIBER_DAMPING = 0.01


#: another node of the same rigid body (the same θ), for a biarticular unit's second
#: joint: an element's nodes are distinct
SAME_BODY = {"ss": "sk2", "st": "sk1"}


def joint_nodes(side: str, joint: str, foot_theta: float) -> tuple[tuple[str, str], float]:
    """The node pair (a, b) and the offset [rad] with θ_a − θ_b = (Thatte & Geyer's angle of
    ``joint``) + offset: the ankle's plantarflexion is θ_shank − θ_foot + foot_theta (the
    foot's angle standing flat under a vertical shank), so its offset is −foot_theta; the
    knee's flexion is θ_thigh − θ_shank and the hip's extension θ_HAT − θ_thigh."""
    thigh = "st" if side == "sound" else "pt"
    return {"ankle": (("ss", "fc"), -foot_theta), "knee": (("st", "ss"), 0.0), "hip": (("hc", thigh), 0.0)}[joint]


def strength_factor(unit: str) -> float:
    """1/ρ of ``unit``'s path (one ρ for all its joints): the factor on F_max that makes its
    joint torques Geyer & Herr's (module docstring)."""
    rhos = {rho for _j, _r, _pm, _pr, rho, _s, _a in PATHS[unit]}
    if len(rhos) != 1:
        raise ValueError(f"unit {unit}: its joints have ρ {sorted(rhos)}; the strength rule needs one")
    return 1.0 / rhos.pop()


def muscle_line(name: str, unit: str, side: str, foot_theta: float, lam: float, mu: float) -> str:
    F, l_opt, v_max, l_slack = UNITS[unit]
    nodes: list[str] = []
    fields = [f"max_isometric_force: {mu * F * strength_factor(unit):.3f}", f"optimal_fiber_length: {lam * l_opt:.6f}",
              f"tendon_slack_length: {lam * l_slack:.6f}", f"max_contraction_velocity: {v_max}",
              f"fiber_damping: {FIBER_DAMPING}", f"tau: {TAU_S}"]
    for j, (joint, r, pmax, pref, rho, sign, arm) in enumerate(PATHS[unit], 1):
        pair, offset = joint_nodes(side, joint, foot_theta)
        nodes += [SAME_BODY[n] if n in nodes else n for n in pair]
        fields += [f"r{j}: {lam * r:.6f}", f"rho{j}: {rho}", f"phi_ref{j}: {math.radians(pref) + offset:.6f}",
                   f"phi_max{j}: {math.radians(pmax) + offset:.6f}", f"arm{j}: {arm}", f"sign{j}: {sign}"]
    return f"  - {{name: {name}, type: M, nodes: [{', '.join(nodes)}], {', '.join(fields)}}}"


def build_text() -> str:
    """The muscle walker's model file, from the trunk walker's."""
    text = TRUNK.read_text()
    foot_theta = float(re.search(r"name: ankle_limit_sound, .*?angle0: ([-0-9.]+)", text).group(1))
    leg = float(re.search(r"leg_length_m: ([0-9.]+)", text).group(1))
    mass = float(re.search(r"body_mass_kg: ([0-9.]+)", text).group(1))
    lam, mu = leg / GEYER_LEG_M, mass / GEYER_MASS_KG
    lines = text.splitlines()
    out: list[str] = ["# Generated by scripts/build_amputee_walker_muscle.py - edit that script, not this file."]
    skip_refs = False
    for line in lines[1:]:
        if line.startswith("name:"):
            out.append("name: amputee_walker_muscle")
        elif line.startswith("description:"):
            out.append("description: The trunk walker driven by Hill muscles - Geyer & Herr's seven on the sound leg "
                       "and the residual thigh's GLU, HFL and cut HAM (Thatte & Geyer 2016), scaled to its 75 kg "
                       "body; the trunk walker's prosthesis, contacts and joint ranges; no balance actuator.")
        elif line.startswith("references:"):
            skip_refs = True
            out += ["references: >",
                    "  Body, prosthesis and contacts: amputee_walker_trunk.yaml and its references. Muscles:",
                    "  Geyer & Herr 2010 (IEEE TNSRE 18(3)), with the parameters of Thatte & Geyer 2016,",
                    "  read in their public model's BodyMechParams.m (the papers were not read). All derived numbers are in",
                    "  scripts/build_amputee_walker_muscle.py."]
        elif skip_refs and line.startswith("  "):
            continue
        elif line.startswith("  # muscles: PD torque actuators"):
            skip_refs = False
            out.append("  # joint sensors: P elements of zero strength, whose outputs are the joint angles")
        elif "type: P" in line and "ankle_sound_balance" not in line:
            skip_refs = False
            line = re.sub(r"name: (\w+)_muscle", r"name: \1_joint", line)
            line = re.sub(r"tau_max: [0-9.]+, tau_min: [0-9.]+", "tau_max: 0.0, tau_min: 0.0", line)
            out.append(line)
        elif "ankle_sound_balance" in line and line.lstrip().startswith(("- ", "# the same")):
            continue
        elif line.startswith("  # the same ankle's balance"):
            continue
        elif line.startswith("  # a push from outside"):
            out.append("  # muscles (Geyer & Herr 2010; Thatte & Geyer 2016): the sound leg's seven")
            out += [muscle_line(n, u, "sound", foot_theta, lam, mu) for n, u in SOUND]
            out.append("  # the residual thigh's hip muscles, the hamstrings cut to a hip extensor")
            out += [muscle_line(n, u, "residual", foot_theta, lam, mu) for n, u in RESIDUAL]
            out.append(line)
        elif line.strip().startswith(("sound: {segments", "prosthetic: {segments")):
            side = "sound" if line.strip().startswith("sound") else "prosthetic"
            units = SOUND if side == "sound" else RESIDUAL
            roles = ", ".join(f"{u.lower().replace('cut', '')}: {n}" for n, u in units)
            out.append(line.rstrip()[:-1] + f", muscles: {{{roles}}}}}")
        elif line.strip().startswith("joint_actuators:"):
            out.append("  joint_actuators: {hip_sound: hip_sound_joint, hip_prosthetic: hip_residual_joint, "
                       "knee_sound: knee_sound_joint, ankle_sound: ankle_sound_joint}")
        else:
            skip_refs = False if not line.startswith("  ") else skip_refs
            out.append(line)
    return "\n".join(out) + "\n"


def main() -> None:
    OUT.write_text(build_text())
    print(f"wrote {OUT}: {len(SOUND) + len(RESIDUAL)} muscles")


if __name__ == "__main__":
    main()
