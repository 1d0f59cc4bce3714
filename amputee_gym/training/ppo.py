"""Train a PPO policy on AmputeeWalk-v1 or AmputeeWalkTrunk-v1 (the config's ``env: id``) from a config file.

    python train/ppo.py --config CONFIG [--total-timesteps N] [--out DIR] [--overwrite]
    python train/ppo.py --resume DIR [--config CONFIG] [--total-timesteps N]

Writes to ``runs/NAME/`` (or ``--out``): ``model.zip`` and ``vecnormalize.json``, the
monitor logs (``monitor/``), the evaluation history (``eval/evaluations.npz``), the best
model by those evaluations (``best/``: ``best_model.zip``, its ``vecnormalize.json`` and
``best.json``), checkpoints (``checkpoints/``), ``learning_curve.png``,
``final_eval.json``, ``tensorboard/`` (TensorBoard's log: ``tensorboard --logdir DIR``; ``--no-tensorboard`` leaves
it out), ``best_rollout.rrd`` (a Rerun recording of the best policy's
rollout) and ``config.yaml`` (the config as resolved, with the total timesteps in effect).

A run folder that exists and is not empty is refused unless ``--resume`` continues it or
``--overwrite`` clears what a run wrote there first (its own files; other files are kept).
``--resume DIR`` continues from DIR's last checkpoint with DIR's ``config.yaml``; a
``--config`` given with it must match that config in every
field but ``total_timesteps`` (which, like ``--total-timesteps``, sets how far to go).
Resuming appends to the history: evaluations and monitor episodes after the checkpoint
it continues from (training that the resumed process does again) move to
``eval/superseded.npz`` and ``monitor/env_K.superseded.csv``; a checkpoint on the
evaluation grid whose evaluation was cut off is evaluated first; the best model is replaced
only by one with a higher mean evaluation return than every evaluation so far.

Ctrl-C (SIGINT) saves a final checkpoint and exits with 130; SIGTERM stops at once,
keeping the last checkpoint, and exits with 143; during the final evaluation either
stops it (``python train/evaluate.py DIR`` runs it later). Every file is written to a
temporary name in its folder and then renamed, so a kill leaves the previous version.

A config may name a ``base:`` config (a path relative to its own folder) whose fields it
overrides; the mappings env, ppo, normalize, eval, checkpoint and eval_env merge key by
key. A config's ``decision: heel_strike`` trains one decision per walking step
(``amputee_gym/env/step_decisions.py``); its timesteps then count decisions.
``controller: hip_swing`` makes the action the parameters of a PD hip swing controller.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")

import gymnasium as gym
import numpy as np
import yaml

from amputee_gym.env.core import INFO_KEYS
from amputee_gym.outputs import folder_problem
from amputee_gym.training.policy_files import (
    STATISTICS_NAME,
    load_parameters,
    read_statistics,
    save_statistics,
    vecnormalize,
)
from amputee_gym.training.run_config import (
    config_differences,
    eval_env_kwargs,
    load_config,
    plain_config,
)
from amputee_gym.training.run_folder import (
    MONITOR_KEYS,
    atomic_file,
    atomic_save,
    best_so_far,
    clear_run_dir,
    last_checkpoint,
    load_history,
    lock_run,
    looks_like_run,
    remove_stale_tmp,
    rewind_history,
    run_dir_entries,
    save_history,
    write_text_atomic,
    zip_problem,
)


# --------------------------------------------------------------------------- envs

class RunSteps(gym.Wrapper):
    """Counts the env's steps over the whole run, from ``start`` (its steps at the
    checkpoint a resumed process continues from), into ``info["run_steps"]``."""

    #: its step calls the inner step once with the same action (BatchedVecEnv batches it)
    steps_inner_once = True

    def __init__(self, env: gym.Env, start: int = 0):
        super().__init__(env)
        self.run_steps = int(start)

    def step(self, action):
        """One step of the env, counted."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.run_steps += 1
        info["run_steps"] = self.run_steps
        return obs, reward, terminated, truncated, info


#: the per-step info keys a training env builds (``info_keys``): the monitor's
#: (:data:`~amputee_gym.training.run_folder.MONITOR_KEYS`) that the env gives; SB3 reads
#: only the keys its wrappers add, and the event keys come on their steps either way
TRAINING_INFO_KEYS = tuple(k for k in MONITOR_KEYS if k in INFO_KEYS)


def make_env(env_kwargs: dict, max_episode_steps: int, decision: str = "control",
             controller: str | None = None) -> gym.Env:
    """The env that training steps, without its monitor: AmputeeWalkEnv, the swing
    controller, the time limit, and the heel-strike decisions. Its step builds the info
    that the monitor and SB3 read (:data:`TRAINING_INFO_KEYS`) unless ``env_kwargs`` names
    ``info_keys``."""
    import amputee_gym  # noqa: F401
    from amputee_gym.env import env_from_kwargs

    env: gym.Env = env_from_kwargs({"info_keys": list(TRAINING_INFO_KEYS), **env_kwargs})
    if controller == "hip_swing":
        from amputee_gym.env.step_decisions import HipSwingActions

        env = HipSwingActions(env)
    env = gym.wrappers.TimeLimit(env, max_episode_steps=max_episode_steps)
    if decision.startswith("heel_strike"):  # outside the time limit, which still counts control steps
        from amputee_gym.env.step_decisions import HeelStrikeDecisions

        env = HeelStrikeDecisions(env, mean=decision == "heel_strike_mean")
    return env


def _monitor_start(csv_path: Path) -> float | None:
    """The ``t_start`` in a monitor log's header, or None where there is no readable log."""
    try:
        with open(csv_path) as f:
            first = f.readline()
        return float(json.loads(first[1:])["t_start"]) if first.startswith("#") else None
    except (OSError, ValueError, KeyError, TypeError):
        return None


def open_monitor(env: gym.Env, stem: Path | None):
    """SB3's Monitor, appending to ``STEM.monitor.csv`` where a log is there already (its
    episode times then count from the log's own start)."""
    from stable_baselines3.common.monitor import Monitor

    if stem is None:
        return Monitor(env, None, info_keywords=MONITOR_KEYS)
    t_start = _monitor_start(stem.with_name(stem.name + ".monitor.csv"))
    mon = Monitor(env, str(stem), info_keywords=MONITOR_KEYS, override_existing=t_start is None)
    if t_start is not None:
        mon.t_start = t_start
    return mon


def make_env_fn(env_kwargs: dict, max_episode_steps: int, rank: int, seed: int, monitor_dir: Path | None,
                decision: str = "control", controller: str | None = None, start_steps: int = 0,
                worker: bool = False) -> Callable[[], gym.Env]:
    """A constructor of env ``rank``: seeded, counted from ``start_steps``, monitored in
    ``monitor_dir/env_RANK.monitor.csv``. ``worker``: it runs in a worker process."""
    def _init():
        if worker:
            import signal

            # SIGINT and SIGTERM are the trainer's to act on: it stops the workers itself, so
            # that a signal to the whole process group (Ctrl-C, timeout, a container stop)
            # does not end a worker while the trainer still talks to it
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        env = RunSteps(make_env(env_kwargs, max_episode_steps, decision, controller), start_steps)
        env = open_monitor(env, monitor_dir / f"env_{rank}" if monitor_dir is not None else None)
        env.reset(seed=seed + rank)
        return env

    return _init


def build_vec_env(cfg: dict, out: Path | None, seed_offset: int = 0, n_envs: int | None = None,
                  env_kwargs: dict | None = None, start_steps: int = 0):
    """The config's vector env: DummyVecEnv for one env, else SubprocVecEnv, or
    GroupedSubprocVecEnv with ``envs_per_worker`` > 1 or ``pin_workers``, or
    BatchedVecEnv with ``batch_threads``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = n_envs or int(cfg["n_envs"])
    mon = None
    if out is not None:
        mon = out / "monitor"
        mon.mkdir(parents=True, exist_ok=True)
    threads = int(cfg.get("batch_threads") or 0)
    fns = [make_env_fn(cfg["env"] if env_kwargs is None else env_kwargs, cfg["max_episode_steps"], i,
                       int(cfg["seed"]) + seed_offset, mon, cfg.get("decision", "control"), cfg.get("controller"),
                       start_steps=start_steps, worker=n > 1 and not threads) for i in range(n)]
    if threads:  # every env in this process, their compiled steps in one call on C threads
        from amputee_gym.env.batched_vec_env import BatchedVecEnv

        return BatchedVecEnv(fns, threads=threads)
    if n == 1:
        return DummyVecEnv(fns)
    k = int(cfg.get("envs_per_worker", 1))
    pin = bool(cfg.get("pin_workers", False))
    if k > 1 or pin:  # several envs per process: one message per worker and step (docs/performance.md)
        from amputee_gym.env.grouped_vec_env import GroupedSubprocVecEnv

        return GroupedSubprocVecEnv(fns, envs_per_worker=k, pin_workers=pin)
    return SubprocVecEnv(fns)


def check_envs(cfg: dict, path: str | Path) -> None:
    """Build and reset the training env and the evaluation env of a config here, so that
    an argument the env refuses ends the program with the env's own message."""
    kinds = [("env", cfg["env"])]
    if cfg["eval_env"]:
        kinds.append(("eval_env (env with its replacements)", eval_env_kwargs(cfg)))
    for field, kw in kinds:
        try:
            env = make_env(kw, int(cfg["max_episode_steps"]), cfg["decision"], cfg["controller"])
            env.reset(seed=int(cfg["seed"]))
            env.close()
        except (TypeError, ValueError, KeyError, OSError, OverflowError) as e:
            msg = " ".join(str(e.args[0] if isinstance(e, KeyError) and e.args else e).split())
            raise SystemExit(f"{path}: {field}: {msg}") from None


def close_vec_env(venv) -> None:
    """Close a vec env whose workers may be gone already (killed or crashed); workers
    that do not stop are killed."""
    if venv is None:
        return
    base = venv.unwrapped
    try:
        venv.close()
    except (EOFError, OSError):
        pass
    for proc in getattr(base, "processes", []):
        proc.join(timeout=10)
        if proc.is_alive():
            proc.kill()
            proc.join()


# --------------------------------------------------------------------------- training

class Stop:
    """The signal that asked training to stop (``'SIGINT'``, ``'SIGTERM'``), or None."""

    def __init__(self) -> None:
        self.reason: str | None = None


class Interrupted(BaseException):
    """A signal during the final evaluation (a BaseException, which no ``except
    Exception`` in the evaluation swallows)."""

    def __init__(self, signame: str):
        super().__init__(signame)
        self.signame = signame


class _EvaluationStopped(Exception):
    """A stop signal during an evaluation in training: the evaluation is dropped."""


def make_run_callback(out: Path, cfg: dict, venv, eval_env, stop: Stop, best_mean: float):
    """The training callback: checkpoints and evaluations on the run's timestep grid
    (multiples of their ``freq_steps``, continued by a resumed process), each evaluation
    appended to ``eval/evaluations.npz``, a new best model saved only when its mean
    return beats ``best_mean`` and every evaluation since; training stops when
    ``stop.reason`` is set (an evaluation under way is dropped)."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.vec_env import sync_envs_normalization

    n_envs = int(cfg["n_envs"])
    ck_every = max(int(cfg["checkpoint"]["freq_steps"]) // n_envs, 1)
    ev_every = max(int(cfg["eval"]["freq_steps"]) // n_envs, 1)
    episodes = int(cfg["eval"]["episodes"])
    ev_path = out / "eval" / "evaluations.npz"

    def abort_if_stopping(_locals: dict, _globals: dict) -> None:
        if stop.reason is not None:
            raise _EvaluationStopped

    class RunCallback(BaseCallback):
        """Checkpoints, evaluations into the run's history, and the stop on a signal."""

        def __init__(self) -> None:
            super().__init__()
            self.best_mean = best_mean
            self.history = load_history(ev_path)

        def _on_training_start(self) -> None:
            # a checkpoint on the evaluation grid whose evaluation never reached the history
            # (the process was killed or stopped while evaluating): evaluate it before training on
            t = int(self.num_timesteps)
            if t > 0 and (t // n_envs) % ev_every == 0 and t not in self.history["timesteps"]:
                self._evaluate()

        def _on_step(self) -> bool:
            if stop.reason is not None:
                return False
            vec_step = self.num_timesteps // n_envs
            if vec_step % ck_every == 0:
                atomic_save(self.model, venv, out / "checkpoints", self.num_timesteps)
            if vec_step % ev_every == 0:
                self._evaluate()
            return stop.reason is None

        def _evaluate(self) -> None:
            sync_envs_normalization(self.training_env, eval_env)
            try:
                rewards, lengths = evaluate_policy(self.model, eval_env, n_eval_episodes=episodes, deterministic=True,
                                                   return_episode_rewards=True, callback=abort_if_stopping)
            except _EvaluationStopped:
                return
            mean = float(np.mean(rewards))
            t = int(self.num_timesteps)
            self.history["timesteps"].append(t)
            self.history["results"].append([float(r) for r in rewards])
            self.history["ep_lengths"].append([int(n) for n in lengths])
            better = mean > self.best_mean
            if better:
                best = out / "best"
                atomic_file(best / STATISTICS_NAME, lambda p: save_statistics(venv, p))
                atomic_file(best / "best_model.zip", lambda p: self.model.save(str(p)))
                write_text_atomic(best / "best.json", json.dumps(
                    {"timesteps": t, "mean_reward": mean, "std_reward": float(np.std(rewards)),
                     "episodes": len(rewards)}, indent=2))
                self.best_mean = mean
            save_history(ev_path, self.history)
            self.logger.record("eval/mean_reward", mean)
            self.logger.record("eval/mean_ep_length", float(np.mean(lengths)))
            print(f"evaluation at {t} timesteps: mean return {mean:.2f} +- {np.std(rewards):.2f} over {len(rewards)} "
                  f"episode(s), {np.mean(lengths):.0f} steps" + (" (new best)" if better else ""), flush=True)

    return RunCallback()


def learning_curve(run_dir: Path, png: Path, decision: str = "control") -> None:
    """Plot the training episodes (monitor logs) and the evaluation history."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.5))
    for f in sorted((run_dir / "monitor").glob("*.monitor.csv")):
        data = np.atleast_1d(np.genfromtxt(f, delimiter=",", names=True, skip_header=1))
        if data.size < 2:
            continue
        # the env's step count at each episode's end (per env); a log without it, its episodes' lengths summed
        t = data["run_steps"] if "run_steps" in data.dtype.names else np.cumsum(data["l"])
        a1.plot(t, data["r"], lw=0.5, alpha=0.7, label=f.stem)
    a1.set_xlabel("decisions (walking steps, per env)" if decision.startswith("heel_strike") else "control steps (per env)")
    a1.set_ylabel("episode return")
    a1.set_title("training episodes")
    ev = run_dir / "eval" / "evaluations.npz"
    if ev.exists():
        d = load_history(ev)
        if d["timesteps"]:
            res = np.asarray(d["results"])
            a2.errorbar(d["timesteps"], res.mean(1), yerr=res.std(1), fmt="o-", ms=3)
        a2.set_xlabel("timesteps (decisions)" if decision.startswith("heel_strike") else "timesteps")
        a2.set_ylabel("evaluation return")
        a2.set_title("evaluation (deterministic)")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def _prepare(args: argparse.Namespace) -> tuple[dict, Path, tuple[Path, Path | None, int] | None, int]:
    """Every check before the run folder is written: (config, run folder, checkpoint to
    resume or None, total timesteps)."""
    if args.total_timesteps is not None and args.total_timesteps < 1:
        raise SystemExit(f"--total-timesteps {args.total_timesteps}: give a number of timesteps >= 1")
    resumed = None
    if args.resume:
        out = Path(args.resume)
        for flag, value in (("--overwrite", args.overwrite), ("--init-from", args.init_from)):
            if value:
                raise SystemExit(f"--resume {out} and {flag} exclude each other: --resume continues the run in {out}")
        if args.out and Path(args.out).resolve() != out.resolve():
            raise SystemExit(f"--resume {out} --out {args.out}: a resumed run stays in its own folder; leave out --out")
        if not out.is_dir():
            raise SystemExit(f"--resume {out}: no such run folder")
        config_path = str(out / "config.yaml")
        if not (out / "config.yaml").is_file():
            raise SystemExit(f"--resume {out}: no config.yaml there; not a run folder of train/ppo.py")
        cfg = load_config(config_path)
        total = cfg["total_timesteps"]
        if args.config:
            given = load_config(args.config)
            diff = config_differences(cfg, given)
            if diff:
                raise SystemExit(f"--resume {out} --config {args.config}: the config differs from the run's "
                                 f"{config_path} in {'; '.join(diff)}; resume without --config to use the run's own, "
                                 "or train a new run with another --out")
            total = given["total_timesteps"]
        resumed = last_checkpoint(out)
        if resumed is None:
            raise SystemExit(f"--resume {out}: no checkpoint in {out / 'checkpoints'} to continue from; start the run "
                             f"again with --config {config_path} --out {out} --overwrite")
        problem = zip_problem(resumed[0])
        if problem:
            raise SystemExit(f"--resume {out}: the last checkpoint {resumed[0]} is incomplete ({problem}); remove "
                             "it to resume from the one before")
        if resumed[1] is None and (cfg["normalize"].get("norm_obs") or cfg["normalize"].get("norm_reward")):
            raise SystemExit(f"--resume {out}: the checkpoint {resumed[0].name} has no normalisation statistics "
                             f"beside it ({resumed[0].name.replace('ppo_', 'ppo_vecnormalize_').replace('.zip', '.json')}; a .pkl "
                             f"there is an older run's: python -m amputee_gym.training.policy_files {out} converts it"
                             "); new statistics would not be the policy's: remove the checkpoint to resume from "
                             "the one before")
        t_total = args.total_timesteps if args.total_timesteps is not None else total
        # a run trains whole rollouts, so it ends up to one rollout past its total: a resume at
        # that total has nothing left to train and goes on to the final evaluation
        rollout = int(cfg["ppo"].get("n_steps", 2048)) * int(cfg["n_envs"])
        if -(-int(t_total) // rollout) * rollout < resumed[2]:
            raise SystemExit(f"--resume {out}: --total-timesteps {t_total} is below the {resumed[2]} timesteps the run "
                             "has already trained; give at least that many")
    else:
        if not args.config:
            raise SystemExit("give --config CONFIG to train a run, or --resume RUN to continue one")
        config_path = args.config
        cfg = load_config(config_path)
        total = cfg["total_timesteps"]
        out = Path(args.out or Path("runs") / cfg["name"])
        if out.exists() and not out.is_dir():
            raise SystemExit(f"{out}: a file, not a run folder; give another --out")
        problem = folder_problem(out)
        if problem:
            raise SystemExit(f"--out {out}: {problem}; give a run folder under a folder you can write")
        if run_dir_entries(out):
            if not args.overwrite:
                raise SystemExit(f"{out}: the run folder exists and is not empty; continue that run with --resume "
                                 f"{out}, start it again with --overwrite (clears the folder), or give another --out")
            if not looks_like_run(out):
                raise SystemExit(f"--overwrite {out}: the folder holds no run (no config.yaml, checkpoints/ or "
                                 "monitor/); it is not cleared: remove it yourself or give another --out")
        if args.init_from:
            src = Path(args.init_from)
            if args.overwrite and (src.resolve() == out.resolve() or out.resolve() in src.resolve().parents):
                raise SystemExit(f"--init-from {src}: it is (or is inside) the folder --overwrite {out} would clear; "
                                 "give a run outside it")
            if not (src / "model.zip").is_file():
                raise SystemExit(f"--init-from {src}: no model.zip there; give a finished run's folder")
            problem = zip_problem(src / "model.zip")
            if problem:
                raise SystemExit(f"--init-from {src}: {src / 'model.zip'} is incomplete ({problem})")
            if (src / "config.yaml").is_file():  # a run's (or a shipped policy's) env must be this config's
                theirs = (load_config(src / "config.yaml").get("env") or {}).get("id", "AmputeeWalk-v1")
                ours = (cfg.get("env") or {}).get("id", "AmputeeWalk-v1")
                if theirs != ours:
                    raise SystemExit(f"--init-from {src}: its policy was trained on {theirs}, this config trains "
                                     f"{ours}; give a run of the same env")
            read_statistics(src / STATISTICS_NAME)  # missing or cut short: one line, before any folder is made
    if args.total_timesteps is not None:
        total = args.total_timesteps
    rollout = int(cfg["ppo"].get("n_steps", 2048)) * int(cfg["n_envs"])
    if int(total) % rollout:
        trained = -(-int(total) // rollout) * rollout
        print(f"total_timesteps {int(total)}: PPO trains whole rollouts of n_steps x n_envs = {rollout} timesteps, so "
              f"this run trains {trained}", flush=True)
    check_envs(cfg, config_path)
    return cfg, out, resumed, int(total)


def main(argv: list[str] | None = None) -> int:
    """Train (or resume) a run; the exit status is 0, 130 after SIGINT, 143 after SIGTERM."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default=None, help="training config (with --resume: must match the run's own)")
    ap.add_argument("--total-timesteps", type=int, default=None)
    ap.add_argument("--out", default=None, help="run directory (default runs/NAME)")
    ap.add_argument("--resume", default=None, help="continue the run in this directory from its last checkpoint")
    ap.add_argument("--overwrite", action="store_true", help="clear the run directory first if it holds a run")
    ap.add_argument("--init-from", default=None, help="start from another run's policy and statistics (fine-tuning)")
    ap.add_argument("--no-progress", action="store_true", help="no progress bar")
    ap.add_argument("--no-tensorboard", action="store_true",
                    help="no TensorBoard log (default: RUN/tensorboard/, open it with: tensorboard --logdir RUN)")
    args = ap.parse_args(argv)

    cfg, out, resumed, total = _prepare(args)
    if not args.no_tensorboard:
        try:
            import tensorboard  # noqa: F401  (SB3 writes its log through torch.utils.tensorboard)
        except ImportError:
            raise SystemExit("TensorBoard is not installed (the train extra has it: pip install 'amputee-gym[train]'); "
                             "or train with --no-tensorboard") from None

    # from here on the run folder is written
    import signal

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    out.mkdir(parents=True, exist_ok=True)
    lock = lock_run(out)  # noqa: F841 (held until the process ends)
    if args.overwrite:
        kept = clear_run_dir(out)
        if kept:
            print(f"--overwrite {out}: cleared the run's own files; kept {', '.join(kept[:10])}"
                  + (f" and {len(kept) - 10} more" if len(kept) > 10 else ""), flush=True)
    cfg["total_timesteps"] = total
    text = yaml.safe_dump(plain_config(cfg))
    if not (out / "config.yaml").is_file() or (out / "config.yaml").read_text() != text:
        write_text_atomic(out / "config.yaml", text)

    stop = Stop()

    def on_signal(signum: int, _frame) -> None:
        stop.reason = signal.Signals(signum).name

    signal.signal(signal.SIGINT, on_signal)
    signal.signal(signal.SIGTERM, on_signal)
    torch.set_num_threads(1)
    seed = int(cfg["seed"])
    n_envs = int(cfg["n_envs"])
    norm = dict(cfg["normalize"])
    start_steps = resumed[2] if resumed is not None else 0
    if resumed is not None:
        remove_stale_tmp(out)
        moved_ev, moved_ep = rewind_history(out, start_steps, n_envs)
        if moved_ev or moved_ep:
            print(f"{moved_ev} evaluation(s) and {moved_ep} monitor episode(s) after the checkpoint at {start_steps} "
                  "timesteps moved to eval/superseded.npz and monitor/*.superseded.csv", flush=True)
    venv = eval_env = None
    try:
        # a resumed process adds the checkpoint's timesteps to every seed: its envs and its
        # sampling draw new episodes, not again those the run began with
        set_random_seed(seed + start_steps)
        venv = build_vec_env(cfg, out, seed_offset=start_steps, start_steps=start_steps // n_envs)
        eval_env = build_vec_env(cfg, None, seed_offset=10_000 + start_steps, n_envs=1,
                                 env_kwargs=eval_env_kwargs(cfg))
        # the model is built from the config, and a checkpoint's or a source run's tensors
        # loaded into it: nothing of their files is unpickled (policy_files.py)
        if resumed is not None:
            zip_path, vn_path, steps = resumed
            venv = vecnormalize(venv, read_statistics(vn_path), training=True) if vn_path else VecNormalize(venv, **norm)
            model = PPO("MlpPolicy", venv, seed=seed + start_steps, device="cpu", verbose=0, **cfg["ppo"])
            model.num_timesteps = load_parameters(model, zip_path)
            print(f"resuming {zip_path} at {model.num_timesteps} timesteps", flush=True)
        elif args.init_from:
            src = Path(args.init_from)
            try:
                venv = vecnormalize(venv, read_statistics(src / STATISTICS_NAME), training=True)
            except SystemExit as e:
                raise SystemExit(f"--init-from {src}: its policy does not fit this config's env ({e})") from None
            venv.norm_reward = norm.get("norm_reward", True)
            model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **cfg["ppo"])
            try:
                load_parameters(model, src / "model.zip")
            except SystemExit as e:
                raise SystemExit(f"--init-from {src}: its policy does not fit this config's env ({e})") from None
            model.num_timesteps = 0
            print(f"initialised from {src}", flush=True)
        else:
            venv = VecNormalize(venv, **norm)
            model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **cfg["ppo"])
        model.tensorboard_log = None if args.no_tensorboard else str(out / "tensorboard")
        eval_env = VecNormalize(eval_env, training=False, norm_reward=False,
                                **{k: v for k, v in norm.items() if k not in ("norm_reward",)})
        eval_env.obs_rms = venv.obs_rms
        callback = make_run_callback(out, cfg, venv, eval_env, stop,
                                     best_so_far(out) if resumed is not None else -math.inf)
        t0 = time.perf_counter()
        remaining = max(total - model.num_timesteps, 0)
        if remaining == 0:
            print(f"the run has {model.num_timesteps} timesteps, its total of {total}; nothing to train (give "
                  "--total-timesteps to go further)", flush=True)
        elif stop.reason is None:
            model.learn(total_timesteps=remaining, callback=callback, reset_num_timesteps=resumed is None,
                        progress_bar=not args.no_progress)
        wall = time.perf_counter() - t0
        if stop.reason == "SIGINT":
            path = atomic_save(model, venv, out / "checkpoints", model.num_timesteps)
            print(f"SIGINT: saved a final checkpoint {path}", flush=True)
        elif stop.reason == "SIGTERM":
            print("SIGTERM: stopping; the last checkpoint is intact", flush=True)
        if stop.reason is not None:
            print(f"stopped by {stop.reason} at {model.num_timesteps} timesteps; resume with --resume {out}",
                  flush=True)
            return 130 if stop.reason == "SIGINT" else 143
        atomic_save(model, venv, out / "checkpoints", model.num_timesteps)
        atomic_file(out / STATISTICS_NAME, lambda p: save_statistics(venv, p))
        atomic_file(out / "model.zip", lambda p: model.save(str(p)))
    except (EOFError, ConnectionError) as e:
        if stop.reason is None:
            raise
        # a worker ended by the signal before the trainer stopped it
        print(f"stopped by {stop.reason}; a worker process was gone ({type(e).__name__}); the last checkpoint is "
              f"intact; resume with --resume {out}", flush=True)
        return 130 if stop.reason == "SIGINT" else 143
    finally:
        close_vec_env(venv)
        close_vec_env(eval_env)
    return final_evaluation(out, cfg, model, wall, remaining, stop)


def final_evaluation(out: Path, cfg: dict, model, wall: float, trained: int, stop: Stop) -> int:
    """The learning curve and the final evaluation (on fixed seeds, with a Rerun
    recording), written to ``final_eval.json``; a signal skips it (exit 130 or 143)."""
    import signal

    def raise_on_signal(signum: int, _frame) -> None:
        raise Interrupted(signal.Signals(signum).name)

    best = out / "best" / "best_model.zip"
    model_path = best if best.exists() else out / "model.zip"
    try:
        signal.signal(signal.SIGINT, raise_on_signal)
        signal.signal(signal.SIGTERM, raise_on_signal)
        if stop.reason is not None:  # a signal while the model was saved
            raise Interrupted(stop.reason)
        print(f"final evaluation of {model_path} ({int(cfg['eval']['episodes'])} episode(s)); Ctrl-C skips it",
              flush=True)
        learning_curve(out, out / "learning_curve.png", cfg.get("decision", "control"))
        from amputee_gym.training.runs import evaluate_run

        from amputee_gym.evaluation import json_safe

        result = evaluate_run(out, episodes=int(cfg["eval"]["episodes"]), rerun=str(out / "best_rollout.rrd"),
                              model_path=model_path)
        result["training"] = {"timesteps": int(model.num_timesteps), "wall_s": wall,
                              "steps_per_s": trained / wall if wall > 0 else float("nan")}
        result["model"] = {"path": str(model_path.relative_to(out))}
        if model_path == best and (out / "best" / "best.json").exists():
            result["model"].update(json.loads((out / "best" / "best.json").read_text()))
        # strict JSON (no NaN: a measure of a gait with no steps is null), as evaluate.py writes
        write_text_atomic(out / "final_eval.json", json.dumps(json_safe(result), indent=2, allow_nan=False))
    except Interrupted as e:
        print(f"{e.signame}: the final evaluation was skipped; the trained model is saved in {out / 'model.zip'}; "
              f"evaluate it with: python train/evaluate.py {out}", flush=True)
        return 130 if e.signame == "SIGINT" else 143
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    print(json.dumps(json_safe(result["summary"]), indent=2, allow_nan=False))
    print(f"{model.num_timesteps} timesteps in {wall:.0f} s ({result['training']['steps_per_s']:.0f} steps/s); "
          f"outputs in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
