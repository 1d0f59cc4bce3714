"""Hip-learning diagnosis: how much of an open-loop lunge's return is paid while the hip is already falling.

For constant hip torques on hip_level's env (seeds 1000-1004), sums the forward and alive
terms over the steps that end with the hip below 0.9 leg lengths (0.773 m: below every
height the shipped walker reaches after its first 25 steps, 0.845 m) and over the rest.

    python -m experiments.hip_diagnosis.fall_pay
"""

from experiments.hip_diagnosis.common import ROOT

import numpy as np

from amputee_gym.env import AmputeeWalkEnv
from amputee_gym.training.run_config import load_config

cfg = load_config(ROOT / "configs/train/hip_level.yaml")
env = AmputeeWalkEnv(**cfg["env"])
ih = env.obs_index("hip_height")
thr = 0.9 * env._leg_length
for c in (-0.25, -0.1, 0.0, 0.1):
    rows = []
    for seed in range(1000, 1005):
        obs, _ = env.reset(seed=seed)
        fall = {"forward": 0.0, "alive": 0.0, "n": 0}
        rest = {"forward": 0.0, "alive": 0.0, "n": 0}
        for t in range(1000):
            obs, r, term, trunc, info = env.step(np.array([c], dtype=np.float32))
            d = fall if obs[ih] < thr else rest
            d["n"] += 1
            for k in ("forward", "alive"):
                d[k] += info["reward_terms"][k]
            if term:
                break
        rows.append((fall["forward"], fall["alive"], fall["n"], rest["forward"], rest["alive"], rest["n"]))
    m = np.mean(rows, 0)
    print(f"torque {c * env.max_hip_torque:+5.1f} N·m: below 0.9 leg: {m[2]:4.1f} steps, forward {m[0]:5.1f}, "
          f"alive {m[1]:5.1f} | above: {m[5]:5.1f} steps, forward {m[3]:5.1f}, alive {m[4]:5.1f}")
