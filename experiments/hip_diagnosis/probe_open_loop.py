"""Hip-learning diagnosis: what simple open-loop hip torques earn on hip_level's env.

For each "policy" (zero torque; constant torques, --consts, in normalised units of
max_hip_torque; open-loop Gaussian noise around zero at the untrained PPO policy's
sigma, exp(log_std_init) = 0.223 for hip_level, and at 0.5, clipped to [-1, 1]; the
pd_hip baseline of amputee_gym.evaluation), over reset seeds --first-seed.. (default
1000..), prints: control steps until the episode ends (min-max and median), which
termination rule fired, the undiscounted return (mean ± SD) and its terms (forward,
energy, alive), the discounted return at gamma 0.99 (what PPO maximises), the mean
distance [m] and heel strikes. Policy names: zero, const+0.100 (three decimals),
noise_sd0.223, noise_sd0.5, pd_hip(0.45,120,12).

    nice -n 10 taskset -c 1 .venv/bin/python -m experiments.hip_diagnosis.probe_open_loop [--seeds 10]
        [--config CFG.yaml] [--consts -0.1,0,0.1] [--only zero,noise_sd0.223] [--json OUT.json]

--config defaults to configs/train/hip_level.yaml; an experiment config of this folder
(alive2_s1.yaml, fall09_s1.yaml, slopes_s1.yaml) probes its training env instead.
"""
from __future__ import annotations

import argparse
import json
import math
from collections import Counter
from pathlib import Path

from experiments.hip_diagnosis.common import ROOT

import numpy as np

from amputee_gym.env import AmputeeWalkEnv
from amputee_gym.evaluation import pd_hip_policy
from amputee_gym.training.run_config import load_config


def episode(env, policy, seed, gamma=0.99, max_steps=1000, trace=False):
    obs, _ = env.reset(seed=seed)
    terms = Counter()
    ret = disc = 0.0
    reason = "time limit"
    tr = []
    x0 = None
    for t in range(max_steps):
        a = policy(obs, env, t)
        obs, r, term, trunc, info = env.step(a)
        ret += r
        disc += gamma ** t * r
        for k, v in info["reward_terms"].items():
            terms[k] += v
        if trace:
            tr.append({"t": t, "a": float(np.asarray(a).ravel()[0]),
                       "hip_h": float(obs[env.obs_index("hip_height")]),
                       "vx": float(obs[env.obs_index("hip_velocity_x")]),
                       "stance_s": float(obs[env.obs_index("stance.sound")]),
                       "stance_p": float(obs[env.obs_index("stance.prosthetic")]),
                       "r": float(r)})
        if term:
            reason = info.get("termination", "?")
            break
    return {"steps": t + 1, "reason": reason, "return": ret, "disc_return": disc, "terms": dict(terms),
            "distance": info["distance_m"], "heel_strikes": info["heel_strikes"], "trace": tr}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=str(ROOT / "configs/train/hip_level.yaml"))
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--first-seed", type=int, default=1000)
    ap.add_argument("--json", default=None)
    ap.add_argument("--only", default=None, help="comma-separated policy names")
    ap.add_argument("--consts", default="-1,-0.5,-0.25,-0.1,0.1,0.25,0.5,1",
                    help="comma-separated constant actions (normalised, x max_hip_torque N·m)")
    args = ap.parse_args()
    cfg = load_config(args.config)
    env = AmputeeWalkEnv(**cfg["env"])
    std = math.exp(cfg["ppo"]["policy_kwargs"].get("log_std_init", 0.0))
    pd = pd_hip_policy()

    def const(c):
        return lambda obs, env, t: np.array([c], dtype=np.float32)

    rngs = {}

    def noise(s):
        def pol(obs, env, t):
            if t == 0:
                rngs["g"] = np.random.default_rng(12345 + rngs.setdefault("n", 0))
                rngs["n"] += 1
            return np.clip(rngs["g"].normal(0.0, s, 1), -1, 1).astype(np.float32)
        return pol

    policies = {"zero": const(0.0)}
    for c in map(float, args.consts.split(",")):
        policies[f"const{c:+.3f}"] = const(c)
    policies[f"noise_sd{std:.3f}"] = noise(std)
    policies["noise_sd0.5"] = noise(0.5)
    policies["pd_hip(0.45,120,12)"] = lambda obs, env, t: pd(obs, env)
    if args.only:
        keep = args.only.split(",")
        policies = {k: v for k, v in policies.items() if k in keep}
    out = {}
    print(f"{'policy':22s} {'steps':>12s} {'reasons':40s} {'return':>14s} {'disc(0.99)':>10s} "
          f"{'fwd':>7s} {'energy':>7s} {'alive':>7s} {'dist':>6s} {'strikes':>7s}")
    for name, pol in policies.items():
        eps = [episode(env, pol, args.first_seed + k) for k in range(args.seeds)]
        steps = np.array([e["steps"] for e in eps])
        rets = np.array([e["return"] for e in eps])
        disc = np.array([e["disc_return"] for e in eps])
        terms = {k: float(np.mean([e["terms"].get(k, 0.0) for e in eps])) for k in ("forward", "energy", "alive")}
        reasons = Counter(e["reason"] for e in eps)
        dist = float(np.mean([e["distance"] for e in eps]))
        hs = float(np.mean([e["heel_strikes"] for e in eps]))
        print(f"{name:22s} {steps.min():4d}-{steps.max():4d}({np.median(steps):4.0f}) "
              f"{'; '.join(f'{k}:{v}' for k, v in reasons.items())[:40]:40s} "
              f"{rets.mean():7.1f}±{rets.std():5.1f} {disc.mean():10.2f} {terms['forward']:7.1f} "
              f"{terms['energy']:7.2f} {terms['alive']:7.1f} {dist:6.2f} {hs:7.1f}", flush=True)
        out[name] = {"steps": steps.tolist(), "returns": rets.tolist(), "disc": disc.tolist(), "terms": terms,
                     "reasons": dict(reasons), "distance": dist, "heel_strikes": hs}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
