"""Hip-learning diagnosis: what a trained (or untrained) hip_level policy does, step by step.

Rolls the policy out deterministically (as the evaluation does) from held-out seeds,
with the run's VecNormalize statistics, and prints per episode: control steps, the
termination rule, heel strikes, distance, return and its terms, the discounted return at
the config's gamma (all of it, over the first 70 control steps: the span of a lunge, and over the steps
that end with the hip below 0.9 leg lengths, 0.773 m: the fall itself); with --trace, every
5th control step's hip torque [N·m], hip height [m], hip speed [m/s] and stance flags.

    python -m experiments.hip_diagnosis.inspect_policy RUN_DIR [--model best|last|PATH.zip] [--trace]
    python -m experiments.hip_diagnosis.inspect_policy --initial CONFIG.yaml   # the untrained policy
"""
from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path


import numpy as np

from amputee_gym.env import env_from_kwargs
from amputee_gym.training.run_config import eval_env_kwargs, load_config


def load(run: Path, which: str):
    from amputee_gym.training.policy_files import load_policy, read_statistics
    from amputee_gym.training.run_config import read_config

    if which == "best":
        zp, vp = run / "best/best_model.zip", run / "best/vecnormalize.json"
    elif which == "last":
        zp, vp = run / "model.zip", run / "vecnormalize.json"
    else:
        zp = Path(which)
        vp = zp.with_name(zp.name.replace("ppo_", "ppo_vecnormalize_").replace(".zip", ".json"))
    vn = read_statistics(vp)
    return load_policy(zp, read_config(run / "config.yaml")["ppo"], vn.obs_mean.shape[0]), vn


def norm(vn, obs):
    if vn is None or not vn.norm_obs:
        return obs
    return np.clip((obs - vn.obs_mean) / np.sqrt(vn.obs_var + vn.epsilon), -vn.clip_obs, vn.clip_obs)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run", nargs="?")
    ap.add_argument("--model", default="best")
    ap.add_argument("--initial", default=None, help="a config: inspect its untrained policy (seed from the config)")
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--trace", action="store_true")
    ap.add_argument("--stochastic", action="store_true")
    args = ap.parse_args()
    if args.initial:
        from stable_baselines3 import PPO
        from stable_baselines3.common.vec_env import DummyVecEnv

        cfg = load_config(args.initial)
        venv = DummyVecEnv([lambda: env_from_kwargs(cfg["env"])])
        model = PPO("MlpPolicy", venv, seed=int(cfg["seed"]), device="cpu", **cfg["ppo"])
        vn = None
    else:
        run = Path(args.run)
        cfg = load_config(run / "config.yaml")
        model, vn = load(run, args.model)
    env = env_from_kwargs(eval_env_kwargs(cfg))
    ih, ivx = env.obs_index("hip_height"), env.obs_index("hip_velocity_x")
    iss, isp = env.obs_index("stance.sound"), env.obs_index("stance.prosthetic")
    allacts = []
    rows = []
    for k in range(args.episodes):
        obs, _ = env.reset(seed=args.first_seed + k)
        terms = Counter()
        ret = disc = disc70 = disc_low = 0.0
        thr = 0.9 * env._leg_length
        gamma = float(cfg["ppo"].get("gamma", 0.99))
        reason = "time limit"
        acts = []
        hmin = float("inf")
        for t in range(int(cfg["max_episode_steps"])):
            a, _ = model.predict(norm(vn, obs)[None].astype(np.float32), deterministic=not args.stochastic)
            a = np.clip(a[0], -1, 1)
            if t < 70:
                acts.append(float(a[0]))
            if args.trace and k == 0 and t % 5 == 0:
                print(f"  t={t:3d} tau={a[0] * env.max_hip_torque:+6.1f} N·m  hip_h={obs[ih]:.3f} m  "
                      f"vx={obs[ivx]:+.3f} m/s  stance(s,p)=({obs[iss]:.0f},{obs[isp]:.0f})")
            obs, r, term, trunc, info = env.step(a)
            if t >= 25:
                hmin = min(hmin, float(obs[ih]))
            ret += r
            disc += gamma ** t * r
            if t < 70:
                disc70 += gamma ** t * r
            if obs[ih] < thr:
                disc_low += gamma ** t * r
            for n, v in info["reward_terms"].items():
                terms[n] += v
            if term:
                reason = info.get("termination", "?")
                break
        allacts.extend(acts)
        rows.append((t + 1, reason, info["heel_strikes"], info["distance_m"], ret, dict(terms)))
        print(f"seed {args.first_seed + k}: {t + 1:4d} steps, {reason:32s} strikes {info['heel_strikes']:3d} "
              f"dist {info['distance_m']:6.2f} m  min hip h (t>=25) {hmin:.3f} m  return {ret:7.1f} disc {disc:6.2f} "
              f"(first 70 steps {disc70:6.2f}, hip below 0.9 leg {disc_low:5.2f})  "
              + " ".join(f"{n} {v:6.1f}" for n, v in terms.items())
              + f"  | first-70-step torque mean {np.mean(acts) * env.max_hip_torque:+.1f} N·m, "
                f"sd {np.std(acts) * env.max_hip_torque:.1f}")
    a = np.array(allacts) * env.max_hip_torque
    fell = sum(r[1] != "time limit" for r in rows)
    speed = [r[3] / (r[0] * env.control_dt) for r in rows]
    print(f"falls {fell}/{len(rows)}, mean steps {np.mean([r[0] for r in rows]):.0f}, mean speed "
          f"{np.mean(speed):.3f} m/s; torque over the first 70 steps: mean {a.mean():+.2f} N·m, |mean| "
          f"{np.abs(a).mean():.2f}, min {a.min():+.1f}, max {a.max():+.1f}")


if __name__ == "__main__":
    main()
