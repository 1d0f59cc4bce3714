"""The muscle walker's figures of docs/results.md §18: quiet standing on its muscles under
the standing feedback (amputee_gym/control/muscle_standing.py), seed by seed, with the
sound ankle's muscles' state at the end; and the shank targets around the one it holds.

    python -m experiments.muscle_walker_checks          # about 2 minutes

The limits that hold these figures are tests/test_muscle_walker.py's.
"""

from __future__ import annotations

import numpy as np

import amputee_gym.control.muscle_standing as standing
from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

CONTACTS = ("heel_sound", "ball_sound", "heel_prosthetic", "ball_prosthetic")


def stand(env: AmputeeWalkTrunkEnv, seed: int, seconds: float = 10.0) -> dict:
    """10 s of the feedback from ``seed``'s start: the feet's drift [m], the last second's
    vertical ground reaction per weight, and the state at the end."""
    policy = standing.StandingFeedback(env)
    cs = env.cs
    feet = [cs.index(cs.model.element(c).nodes[0], "x") for c in CONTACTS]
    obs, _ = env.reset(seed=seed)
    x0 = env.sim.aux()["q"][feet].copy()
    n, last = int(round(seconds / env.control_dt)), int(round(1.0 / env.control_dt))
    fy, met = [], []
    for i in range(n):
        obs, _, terminated, _, info = env.step(policy(obs, env))
        if terminated:
            return {"fell_at_s": (i + 1) * env.control_dt}
        if i >= n - last:
            fy.append(sum(f[1] for f in env.ground_reaction().values()))
            met.append(info["metabolic_power_W"])
    o = dict(zip(env.observation_names, obs))
    aux = env.sim.aux()
    ankle = {m: cs.output(aux, f"{m}.tendon_force") for m in ("sol_sound", "gas_sound", "ta_sound")}
    return {"drift_m": float(np.abs(env.sim.aux()["q"][feet] - x0).max()),
            "grf_per_weight": float(np.mean(fy)) / env.weight_N,
            "metabolic_W_kg": float(np.mean(met)) / env.body_mass_kg,
            "sol_fiber": o["muscle.sol_sound.fiber_length"], "sol_activation": o["muscle.sol_sound.activation"],
            "forces_N": ankle}


def main() -> None:
    env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="excitations", gait_samples=False)
    print("| seed | feet's drift [mm] | vertical GRF / weight − 1 | muscles' metabolic rate [W/kg] | "
          "SOL activation | SOL fibre / l_opt | SOL, GAS, TA force [N] |")
    print("|---|---|---|---|---|---|---|")
    for seed in range(10):
        r = stand(env, seed)
        if "fell_at_s" in r:
            print(f"| {seed} | fell at {r['fell_at_s']:.2f} s | | | | | |")
            continue
        f = r["forces_N"]
        print(f"| {seed} | {1e3 * r['drift_m']:.3f} | {r['grf_per_weight'] - 1:+.1e} | {r['metabolic_W_kg']:.3f} | "
              f"{r['sol_activation']:.2f} | {r['sol_fiber']:.3f} | {f['sol_sound']:.0f}, {f['gas_sound']:.0f}, "
              f"{f['ta_sound']:.0f} |")
    print()
    print("| shank target [deg from vertical, + back] | seeds 0–2 |")
    print("|---|---|")
    held = standing.SHANK_LEAN_RAD
    try:
        for lean in (-0.085, -0.080, -0.075, -0.070, -0.065, -0.061, -0.055, -0.050):
            standing.SHANK_LEAN_RAD = lean
            cells = []
            for seed in range(3):
                r = stand(env, seed)
                cells.append(f"fell at {r['fell_at_s']:.2f} s" if "fell_at_s" in r else "stands")
            print(f"| {np.degrees(lean):.2f} | {', '.join(cells)} |")
    finally:
        standing.SHANK_LEAN_RAD = held


if __name__ == "__main__":
    main()
