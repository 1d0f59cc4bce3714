"""Train a PPO policy on AmputeeWalk-v0 from a config file.

    python train/ppo.py --config configs/train/hip_level.yaml [--total-timesteps N] [--out DIR] [--resume DIR]

Writes to ``runs/NAME/`` (or ``--out``): ``model.zip`` and ``vecnormalize.pkl``, the
monitor logs (``monitor/``), the evaluation history (``eval/evaluations.npz``),
checkpoints (``checkpoints/``), ``learning_curve.png``, ``final_eval.json`` and
``best_rollout.rrd`` (a Rerun recording of the best policy's rollout).
``--resume DIR`` continues from the last checkpoint in DIR and keeps the timestep count.
A config's ``decision: heel_strike`` trains one decision per walking step
(``amputee_gym/env/step_decisions.py``); its timesteps then count decisions.
``controller: hip_swing`` makes the action the parameters of a PD hip swing controller.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
import time
from pathlib import Path

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import yaml  # noqa: E402

CONFIG_KEYS = {"name", "env", "max_episode_steps", "n_envs", "seed", "total_timesteps", "normalize", "ppo", "eval",
               "checkpoint", "eval_env", "envs_per_worker", "pin_workers", "decision", "controller"}


def load_config(path: str | Path) -> dict:
    """Read and check a training config."""
    cfg = yaml.safe_load(Path(path).read_text())
    if not isinstance(cfg, dict):
        raise SystemExit(f"{path}: a training config is a mapping of fields")
    unknown = set(cfg) - CONFIG_KEYS
    if unknown:
        raise SystemExit(f"{path}: unknown field(s) {sorted(unknown)}; valid: {sorted(CONFIG_KEYS)}")
    for key in ("name", "env", "ppo"):
        if key not in cfg:
            raise SystemExit(f"{path}: needs a {key!r} field")
    cfg.setdefault("n_envs", 2)
    cfg.setdefault("envs_per_worker", 1)
    if not (isinstance(cfg["envs_per_worker"], int) and cfg["envs_per_worker"] >= 1):
        raise SystemExit(f"{path}: envs_per_worker = {cfg['envs_per_worker']!r} must be an integer >= 1")
    cfg.setdefault("pin_workers", False)
    if not isinstance(cfg["pin_workers"], bool):
        raise SystemExit(f"{path}: pin_workers = {cfg['pin_workers']!r} must be true or false")
    cfg.setdefault("decision", "control")
    from amputee_gym.env.step_decisions import DECISIONS

    if cfg["decision"] not in DECISIONS:
        raise SystemExit(f"{path}: decision = {cfg['decision']!r}; valid: {', '.join(DECISIONS)} (one action per "
                         "control step, or one held from heel strike to heel strike, its rewards summed or "
                         "averaged)")
    cfg.setdefault("controller", None)
    if cfg["controller"] not in (None, "hip_swing"):
        raise SystemExit(f"{path}: controller = {cfg['controller']!r}; valid: hip_swing (the action sets a PD hip "
                         "swing controller, amputee_gym/env/step_decisions.py), or leave it out")
    cfg.setdefault("seed", 0)
    cfg.setdefault("max_episode_steps", 1000)
    cfg.setdefault("total_timesteps", 100_000)
    cfg.setdefault("normalize", {})
    cfg.setdefault("eval", {"freq_steps": 25_000, "episodes": 5})
    cfg.setdefault("checkpoint", {"freq_steps": 50_000})
    cfg.setdefault("eval_env", {})
    if not isinstance(cfg["eval_env"], dict):
        raise SystemExit(f"{path}: eval_env is a mapping of env arguments that replace env's for evaluation")
    for kw in (cfg["env"], cfg["eval_env"]):
        if "damping_bounds" in kw:
            kw["damping_bounds"] = tuple(kw["damping_bounds"])
    return cfg


def eval_env_kwargs(cfg: dict) -> dict:
    """The env arguments of evaluation: ``env`` with ``eval_env``'s replacements (for
    example training on a range of slopes and evaluating on level ground)."""
    return {**cfg["env"], **cfg.get("eval_env", {})}


def make_env_fn(env_kwargs: dict, max_episode_steps: int, rank: int, seed: int, monitor_dir: Path | None,
                decision: str = "control", controller: str | None = None):
    def _init():
        import signal

        import gymnasium as gym

        # workers leave SIGINT to the trainer, which saves a final checkpoint
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        from stable_baselines3.common.monitor import Monitor

        import amputee_gym  # noqa: F401
        from amputee_gym.env import AmputeeWalkEnv

        env = AmputeeWalkEnv(**env_kwargs)
        if controller == "hip_swing":
            from amputee_gym.env.step_decisions import HipSwingActions

            env = HipSwingActions(env)
        env = gym.wrappers.TimeLimit(env, max_episode_steps=max_episode_steps)
        if decision.startswith("heel_strike"):  # outside the time limit, which still counts control steps
            from amputee_gym.env.step_decisions import HeelStrikeDecisions

            env = HeelStrikeDecisions(env, mean=decision == "heel_strike_mean")
        env = Monitor(env, str(monitor_dir / f"env_{rank}") if monitor_dir is not None else None,
                      info_keywords=("distance_m",))
        env.reset(seed=seed + rank)
        return env

    return _init


def build_vec_env(cfg: dict, out: Path | None, seed_offset: int = 0, n_envs: int | None = None,
                  env_kwargs: dict | None = None):
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = n_envs or int(cfg["n_envs"])
    mon = None
    if out is not None:
        mon = out / "monitor"
        mon.mkdir(parents=True, exist_ok=True)
    fns = [make_env_fn(cfg["env"] if env_kwargs is None else env_kwargs, cfg["max_episode_steps"], i,
                       int(cfg["seed"]) + seed_offset, mon, cfg.get("decision", "control"),
                       cfg.get("controller")) for i in range(n)]
    if n == 1:
        return DummyVecEnv(fns)
    k = int(cfg.get("envs_per_worker", 1))
    pin = bool(cfg.get("pin_workers", False))
    if k > 1 or pin:  # several envs per process: one message per worker and step (docs/performance.md)
        from amputee_gym.env.grouped_vec_env import GroupedSubprocVecEnv

        return GroupedSubprocVecEnv(fns, envs_per_worker=k, pin_workers=pin)
    return SubprocVecEnv(fns)


def last_checkpoint(run_dir: Path) -> tuple[Path, Path | None, int] | None:
    ck = run_dir / "checkpoints"
    best = None
    for p in ck.glob("ppo_*_steps.zip"):
        m = re.search(r"_(\d+)_steps\.zip$", p.name)
        if m and (best is None or int(m.group(1)) > best[2]):
            vn = ck / p.name.replace("ppo_", "ppo_vecnormalize_").replace(".zip", ".pkl")
            best = (p, vn if vn.exists() else None, int(m.group(1)))
    return best


def atomic_save(model, venv, directory: Path, steps: int) -> Path:
    """Save ``ppo_<steps>_steps.zip`` and its VecNormalize statistics atomically: a
    kill during the write leaves the previous checkpoints as they were."""
    directory.mkdir(parents=True, exist_ok=True)
    final = directory / f"ppo_{steps}_steps.zip"
    tmp = directory / f".tmp_ppo_{steps}_{os.getpid()}.zip"
    model.save(str(tmp))
    vn_tmp = directory / f".tmp_vn_{steps}_{os.getpid()}.pkl"
    venv.save(str(vn_tmp))
    os.replace(vn_tmp, directory / f"ppo_vecnormalize_{steps}_steps.pkl")
    os.replace(tmp, final)  # the model last: its presence means the pair is complete
    return final


def make_callbacks(out: Path, venv, cfg: dict, eval_env, n_envs: int):
    """Atomic checkpoints, evaluation, and the stop-on-signal flag."""
    from stable_baselines3.common.callbacks import BaseCallback, CallbackList, EvalCallback

    class AtomicCheckpoint(BaseCallback):
        def __init__(self, every: int):
            super().__init__()
            self.every = every
            self.stop_reason: str | None = None

        def _on_step(self) -> bool:
            if self.n_calls % self.every == 0:
                atomic_save(self.model, venv, out / "checkpoints", self.model.num_timesteps)
            if self.stop_reason == "SIGINT":
                path = atomic_save(self.model, venv, out / "checkpoints", self.model.num_timesteps)
                print(f"SIGINT: saved a final checkpoint {path}", flush=True)
                return False
            if self.stop_reason == "SIGTERM":
                print("SIGTERM: stopping; the last checkpoint is intact", flush=True)
                return False
            return True

    ck = AtomicCheckpoint(max(int(cfg["checkpoint"]["freq_steps"]) // n_envs, 1))
    ev = EvalCallback(eval_env, n_eval_episodes=int(cfg["eval"]["episodes"]),
                      eval_freq=max(int(cfg["eval"]["freq_steps"]) // n_envs, 1), log_path=str(out / "eval"),
                      best_model_save_path=str(out / "best"), deterministic=True)
    return ck, CallbackList([ck, ev])


def learning_curve(run_dir: Path, png: Path, decision: str = "control") -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.5))
    for f in sorted((run_dir / "monitor").glob("*.monitor.csv")):
        data = np.genfromtxt(f, delimiter=",", names=True, skip_header=1)
        if data.size < 2:
            continue
        t = np.cumsum(data["l"]) * 1  # per-env control steps
        a1.plot(t, data["r"], lw=0.5, alpha=0.7, label=f.stem)
    a1.set_xlabel("decisions (walking steps, per env)" if decision.startswith("heel_strike") else "control steps (per env)")
    a1.set_ylabel("episode return")
    a1.set_title("training episodes")
    ev = run_dir / "eval" / "evaluations.npz"
    if ev.exists():
        d = np.load(ev)
        a2.errorbar(d["timesteps"], d["results"].mean(1), yerr=d["results"].std(1), fmt="o-", ms=3)
        a2.set_xlabel("timesteps (decisions)" if decision.startswith("heel_strike") else "timesteps")
        a2.set_ylabel("evaluation return")
        a2.set_title("evaluation (deterministic)")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", required=True)
    ap.add_argument("--total-timesteps", type=int, default=None)
    ap.add_argument("--out", default=None, help="run directory (default runs/NAME)")
    ap.add_argument("--resume", default=None, help="continue the run in this directory from its last checkpoint")
    ap.add_argument("--init-from", default=None, help="start from another run's policy and statistics (fine-tuning)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)

    import signal

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    torch.set_num_threads(1)
    cfg = load_config(args.config)
    out = Path(args.resume or args.out or Path("runs") / cfg["name"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(cfg))
    total = int(args.total_timesteps or cfg["total_timesteps"])
    seed = int(cfg["seed"])
    set_random_seed(seed)
    venv = build_vec_env(cfg, out)
    norm = dict(cfg["normalize"])
    eval_env = build_vec_env(cfg, None, seed_offset=10_000, n_envs=1, env_kwargs=eval_env_kwargs(cfg))
    resumed = last_checkpoint(out) if args.resume else None
    if args.resume and resumed is None:
        raise SystemExit(f"--resume {out}: no checkpoint found in {out / 'checkpoints'}")
    if resumed is not None:
        zip_path, vn_path, steps = resumed
        venv = VecNormalize.load(str(vn_path), venv) if vn_path else VecNormalize(venv, **norm)
        model = PPO.load(str(zip_path), env=venv, device="cpu")
        print(f"resuming {zip_path} at {model.num_timesteps} timesteps", flush=True)
    elif args.init_from:
        src = Path(args.init_from)
        venv = VecNormalize.load(str(src / "vecnormalize.pkl"), venv)
        venv.training, venv.norm_reward = True, norm.get("norm_reward", True)
        ppo = dict(cfg["ppo"])
        ppo.pop("policy_kwargs", None)
        model = PPO.load(str(src / "model.zip"), env=venv, device="cpu", seed=seed,
                         custom_objects={k: v for k, v in ppo.items() if k in ("learning_rate", "clip_range")})
        model.num_timesteps = 0
        print(f"initialised from {src}", flush=True)
    else:
        venv = VecNormalize(venv, **norm)
        ppo = dict(cfg["ppo"])
        model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **ppo)
    eval_env = VecNormalize(eval_env, training=False, norm_reward=False, **{k: v for k, v in norm.items()
                                                                             if k not in ("norm_reward",)})
    eval_env.obs_rms = venv.obs_rms
    n_envs = int(cfg["n_envs"])
    ck, callbacks = make_callbacks(out, venv, cfg, eval_env, n_envs)

    def on_signal(signum, _frame):
        ck.stop_reason = "SIGINT" if signum == signal.SIGINT else "SIGTERM"

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    t0 = time.perf_counter()
    remaining = max(total - model.num_timesteps, 0) if resumed is not None else total
    model.learn(total_timesteps=remaining, callback=callbacks, reset_num_timesteps=resumed is None,
                progress_bar=not args.no_progress)
    wall = time.perf_counter() - t0
    if ck.stop_reason is not None:
        venv.close()
        eval_env.close()
        print(f"stopped by {ck.stop_reason} at {model.num_timesteps} timesteps; resume with --resume {out}")
        return 130 if ck.stop_reason == "SIGINT" else 143
    model.save(str(out / "model.zip"))
    venv.save(str(out / "vecnormalize.pkl"))
    venv.close()
    eval_env.close()
    learning_curve(out, out / "learning_curve.png", cfg.get("decision", "control"))
    # final evaluation on fixed seeds, with a Rerun recording of the best policy's rollout
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from evaluate import evaluate_run

    best = out / "best" / "best_model.zip"
    result = evaluate_run(out, episodes=int(cfg["eval"]["episodes"]), rerun=str(out / "best_rollout.rrd"),
                          model_path=best if best.exists() else out / "model.zip")
    result["training"] = {"timesteps": int(model.num_timesteps), "wall_s": wall,
                          "steps_per_s": remaining / wall if wall > 0 else float("nan")}
    (out / "final_eval.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result["summary"], indent=2))
    print(f"{model.num_timesteps} timesteps in {wall:.0f} s ({result['training']['steps_per_s']:.0f} steps/s); "
          f"outputs in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
