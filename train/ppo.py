"""Train a PPO policy on AmputeeWalk-v0 from a config file.

    python train/ppo.py --config CONFIG [--total-timesteps N] [--out DIR] [--overwrite]
    python train/ppo.py --resume DIR [--config CONFIG] [--total-timesteps N]

Writes to ``runs/NAME/`` (or ``--out``): ``model.zip`` and ``vecnormalize.pkl``, the
monitor logs (``monitor/``), the evaluation history (``eval/evaluations.npz``), the best
model by those evaluations (``best/``: ``best_model.zip``, its ``vecnormalize.pkl`` and
``best.json``), checkpoints (``checkpoints/``), ``learning_curve.png``,
``final_eval.json``, ``best_rollout.rrd`` (a Rerun recording of the best policy's
rollout) and ``config.yaml`` (the config as resolved, with the total timesteps in effect).

A run folder that exists and is not empty is refused unless ``--resume`` continues it or
``--overwrite`` clears it first. ``--resume DIR`` continues from DIR's last checkpoint
with DIR's ``config.yaml``; a ``--config`` given with it must match that config in every
field but ``total_timesteps`` (which, like ``--total-timesteps``, sets how far to go).
Resuming appends to the history: evaluations and monitor episodes after the checkpoint
it continues from (training that the resumed process does again) move to
``eval/superseded.npz`` and ``monitor/env_K.superseded.csv``; the best model is replaced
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
import csv
import io
import json
import math
import os
import re
import shutil
import sys
import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gymnasium as gym  # noqa: E402
import numpy as np  # noqa: E402
import yaml  # noqa: E402

CONFIG_KEYS = {"name", "env", "max_episode_steps", "n_envs", "seed", "total_timesteps", "normalize", "ppo", "eval",
               "checkpoint", "eval_env", "envs_per_worker", "pin_workers", "decision", "controller"}
#: the mappings a config merges key by key over its ``base:``
MERGED_SECTIONS = ("env", "ppo", "normalize", "eval", "checkpoint", "eval_env")
DEFAULT_EVAL = {"freq_steps": 25_000, "episodes": 5}
DEFAULT_CHECKPOINT = {"freq_steps": 50_000}
#: the monitor logs' columns beyond SB3's r, l, t: the env's distance walked and its step
#: count over the whole run (across resumed processes) at the episode's end
MONITOR_KEYS = ("distance_m", "run_steps")
#: a name for this run's temporary files, which start with it
TMP_PREFIX = ".tmp_"


# --------------------------------------------------------------------------- configs

class ConfigError(ValueError):
    """A mistake in a training config: the field at fault and what would be valid."""


Check = Callable[[str, Any], None]


def _text_number(v: Any, integer: bool = False) -> str:
    """A hint for a number that YAML read as text (PyYAML reads ``3e-4`` and ``1e5`` as
    strings: it wants a decimal point in a float)."""
    if not isinstance(v, str):
        return ""
    try:
        x = float(v)
    except ValueError:
        return ""
    if integer and x.is_integer():
        return f" (YAML reads {v} as text; write {int(x)})"
    return f" (YAML reads {v} as text; write it with a decimal point, e.g. {x!r})"


def _is_int(v: Any) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def integer(lo: int, hi: int | None = None) -> Check:
    """A check for an integer field in ``[lo, hi]``."""
    def check(field: str, v: Any) -> None:
        if _is_int(v) and v >= lo and (hi is None or v <= hi):
            return
        span = f">= {lo}" if hi is None else f"in [{lo}, {hi}]"
        raise ConfigError(f"{field} = {v!r} must be an integer {span}{_text_number(v, integer=True)}")

    return check


def number(lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> Check:
    """A check for a finite number field, at least ``lo`` (above it with ``lo_open``)
    and at most ``hi``."""
    if lo is None and hi is None:
        span = "a finite number"
    elif hi is None:
        span = f"a number {'>' if lo_open else '>='} {lo:g}"
    else:
        span = f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"

    def check(field: str, v: Any) -> None:
        ok = _is_number(v) and (lo is None or (v > lo if lo_open else v >= lo)) and (hi is None or v <= hi)
        if not ok:
            raise ConfigError(f"{field} = {v!r} must be {span}{_text_number(v)}")

    return check


def boolean() -> Check:
    """A check for a true/false field."""
    def check(field: str, v: Any) -> None:
        if not isinstance(v, bool):
            raise ConfigError(f"{field} = {v!r} must be true or false")

    return check


def optional(inner: Check) -> Check:
    """``inner``, or null."""
    def check(field: str, v: Any) -> None:
        if v is not None:
            try:
                inner(field, v)
            except ConfigError as e:
                raise ConfigError(f"{e}, or null") from None

    return check


def _layer_sizes(field: str, v: Any) -> None:
    if not (isinstance(v, list) and all(_is_int(n) and n >= 1 for n in v)):
        raise ConfigError(f"{field} = {v!r} must be a list of layer sizes (integers >= 1), e.g. [64, 64]")


def _net_arch(field: str, v: Any) -> None:
    if isinstance(v, dict):
        bad = sorted(map(str, set(v) - {"pi", "vf"}))
        if bad:
            raise ConfigError(f"{field}: unknown key(s) {bad}; valid: pi, vf (each a list of layer sizes)")
        for k, sizes in v.items():
            _layer_sizes(f"{field}.{k}", sizes)
        return
    _layer_sizes(field, v)


def section(fields: dict[str, Check], what: str) -> Check:
    """A check for a mapping of ``fields``, each checked by its own check."""
    def check(field: str, v: Any) -> None:
        if not isinstance(v, dict):
            raise ConfigError(f"{field} = {v!r} must be a mapping of {what}: {', '.join(fields)}")
        unknown = sorted(map(str, set(v) - set(fields)))
        if unknown:
            raise ConfigError(f"{field}: unknown field(s) {unknown}; valid: {', '.join(fields)}")
        for k, chk in fields.items():
            if k in v:
                chk(f"{field}.{k}", v[k])

    return check


POLICY_KWARGS = {"net_arch": _net_arch, "log_std_init": number(), "ortho_init": boolean(), "full_std": boolean(),
                 "use_expln": boolean(), "squash_output": boolean(), "share_features_extractor": boolean()}
PPO_FIELDS: dict[str, Check] = {
    "learning_rate": number(0, lo_open=True), "n_steps": integer(1), "batch_size": integer(2),
    "n_epochs": integer(1), "gamma": number(0, 1, lo_open=True), "gae_lambda": number(0, 1),
    "clip_range": number(0, lo_open=True), "clip_range_vf": optional(number(0, lo_open=True)),
    "normalize_advantage": boolean(), "ent_coef": number(0), "vf_coef": number(0),
    "max_grad_norm": number(0, lo_open=True), "use_sde": boolean(), "sde_sample_freq": integer(-1),
    "target_kl": optional(number(0, lo_open=True)), "stats_window_size": integer(1),
    "policy_kwargs": section(POLICY_KWARGS, "policy arguments"),
}
NORMALIZE_FIELDS: dict[str, Check] = {
    "norm_obs": boolean(), "norm_reward": boolean(), "clip_obs": number(0, lo_open=True),
    "clip_reward": number(0, lo_open=True), "gamma": number(0, 1, lo_open=True), "epsilon": number(0, lo_open=True),
}
EVAL_FIELDS: dict[str, Check] = {"freq_steps": integer(1), "episodes": integer(1)}
CHECKPOINT_FIELDS: dict[str, Check] = {"freq_steps": integer(1)}


def _name(field: str, v: Any) -> None:
    if not (isinstance(v, str) and v.strip() and "/" not in v and "\\" not in v and v not in (".", "..")):
        raise ConfigError(f"{field} = {v!r} must be a non-empty folder name without path separators (the run "
                          "goes to runs/NAME)")


def _env_mapping(field: str, v: Any) -> None:
    if not isinstance(v, dict):
        raise ConfigError(f"{field} = {v!r} must be a mapping of AmputeeWalkEnv arguments (model, action_mode, "
                          "slope_deg, ...)")


TOP_FIELDS: dict[str, Check] = {
    "name": _name, "env": _env_mapping, "max_episode_steps": integer(1), "n_envs": integer(1),
    "seed": integer(0, 2**31 - 1), "total_timesteps": integer(1), "envs_per_worker": integer(1),
    "pin_workers": boolean(), "normalize": section(NORMALIZE_FIELDS, "VecNormalize arguments"),
    "ppo": section(PPO_FIELDS, "PPO arguments"), "eval": section(EVAL_FIELDS, "evaluation settings"),
    "checkpoint": section(CHECKPOINT_FIELDS, "checkpoint settings"),
}


def _yaml_problem(e: yaml.YAMLError) -> str:
    """One line for a YAML error: what and where."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None)
    if problem and mark is not None:
        return f"{problem} at line {mark.line + 1}, column {mark.column + 1}"
    return " ".join(str(e).split())


def merge_configs(base: dict, over: dict) -> dict:
    """``over``'s fields over ``base``'s; the mappings of MERGED_SECTIONS merge key by key."""
    out = dict(base)
    for k, v in over.items():
        if k in MERGED_SECTIONS and isinstance(out.get(k), dict) and isinstance(v, dict):
            out[k] = {**out[k], **v}
        else:
            out[k] = v
    return out


def read_config(path: str | Path, _chain: tuple[Path, ...] = ()) -> dict:
    """The mapping in a config file with its ``base:`` chain merged in, not yet checked."""
    path = Path(path)
    where = f"{path} (base of {_chain[-1]})" if _chain else str(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise SystemExit(f"{where}: no such config file") from None
    except IsADirectoryError:
        raise SystemExit(f"{where}: a folder, not a config file") from None
    except UnicodeDecodeError:
        raise SystemExit(f"{where}: not a text file; a training config is YAML") from None
    except OSError as e:
        raise SystemExit(f"{where}: cannot be read ({e.strerror})") from None
    try:
        cfg = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise SystemExit(f"{where}: not valid YAML: {_yaml_problem(e)}") from None
    if not isinstance(cfg, dict):
        raise SystemExit(f"{where}: a training config is a mapping of fields (name: ..., env: ..., ppo: ...); "
                         f"this file holds {type(cfg).__name__ if cfg is not None else 'nothing'}")
    if "base" not in cfg:
        return cfg
    base = cfg.pop("base")
    if not (isinstance(base, str) and base.strip()):
        raise SystemExit(f"{where}: base = {base!r} must be the path of another config file, relative to "
                         f"{path.parent}")
    base_path = path.parent / base
    chain = (*_chain, path)
    if base_path.resolve() in {p.resolve() for p in chain}:
        cycle = " -> ".join(str(p) for p in (*chain, base_path))
        raise SystemExit(f"{where}: base = {base!r} makes a cycle ({cycle}); a config cannot be its own base")
    if not base_path.is_file():
        raise SystemExit(f"{where}: base = {base!r}: no such config file ({base_path})")
    return merge_configs(read_config(base_path, chain), cfg)


def check_config(cfg: dict) -> dict:
    """Check a config's fields and fill in the defaults, in place; ConfigError names the
    first field at fault."""
    unknown = sorted(map(str, set(cfg) - CONFIG_KEYS))
    if unknown:
        raise ConfigError(f"unknown field(s) {unknown}; valid: {sorted(CONFIG_KEYS)}")
    for key in ("name", "env", "ppo"):
        if key not in cfg:
            raise ConfigError(f"needs a {key!r} field")
    cfg.setdefault("n_envs", 2)
    cfg.setdefault("envs_per_worker", 1)
    cfg.setdefault("pin_workers", False)
    cfg.setdefault("seed", 0)
    cfg.setdefault("max_episode_steps", 1000)
    cfg.setdefault("total_timesteps", 100_000)
    cfg.setdefault("normalize", {})
    for key, defaults in (("eval", DEFAULT_EVAL), ("checkpoint", DEFAULT_CHECKPOINT)):
        cfg.setdefault(key, {})
        TOP_FIELDS[key](key, cfg[key])
        cfg[key] = {**defaults, **cfg[key]}
    for key, chk in TOP_FIELDS.items():
        chk(key, cfg[key])
    if cfg["ppo"].get("n_steps", 2048) * cfg["n_envs"] < 2:
        raise ConfigError(f"ppo.n_steps = {cfg['ppo'].get('n_steps')} with n_envs = {cfg['n_envs']} makes rollouts "
                          "of one step; n_steps * n_envs must be >= 2")
    cfg.setdefault("decision", "control")
    from amputee_gym.env.step_decisions import DECISIONS

    if cfg["decision"] not in DECISIONS:
        raise ConfigError(f"decision = {cfg['decision']!r}; valid: {', '.join(DECISIONS)} (one action per control "
                          "step, or one held from heel strike to heel strike, its rewards summed or averaged)")
    cfg.setdefault("controller", None)
    if cfg["controller"] not in (None, "hip_swing"):
        raise ConfigError(f"controller = {cfg['controller']!r}; valid: hip_swing (the action sets a PD hip swing "
                          "controller, amputee_gym/env/step_decisions.py), or leave it out")
    cfg.setdefault("eval_env", {})
    if not isinstance(cfg["eval_env"], dict):
        raise ConfigError(f"eval_env is a mapping of env arguments that replace env's for evaluation; got "
                          f"{cfg['eval_env']!r}")
    for kw in (cfg["env"], cfg["eval_env"]):
        if isinstance(kw.get("damping_bounds"), list):
            kw["damping_bounds"] = tuple(kw["damping_bounds"])
    return cfg


def load_config(path: str | Path) -> dict:
    """Read and check a training config (its ``base:`` chain merged in, defaults filled);
    a mistake ends the program with one line naming the file and the field."""
    cfg = read_config(path)
    try:
        return check_config(cfg)
    except ConfigError as e:
        raise SystemExit(f"{path}: {e}") from None


def eval_env_kwargs(cfg: dict) -> dict:
    """The env arguments of evaluation: ``env`` with ``eval_env``'s replacements (for
    example training on a range of slopes and evaluating on level ground)."""
    return {**cfg["env"], **cfg.get("eval_env", {})}


def _plain(x: Any) -> Any:
    """``x`` with tuples as lists, for comparing a config with one read back from YAML."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return x


def config_differences(run: dict, given: dict, ignore: tuple[str, ...] = ("total_timesteps",)) -> list[str]:
    """The fields (dotted) in which two resolved configs differ, with both values."""
    def flat(d: dict, prefix: str = "") -> dict[str, Any]:
        out: dict[str, Any] = {}
        for k, v in d.items():
            key = f"{prefix}{k}"
            if isinstance(v, dict) and v:
                out.update(flat(v, key + "."))
            else:
                out[key] = v
        return out

    a, b = flat(_plain(run)), flat(_plain(given))

    def shown(d: dict[str, Any], k: str) -> str:
        return repr(d[k]) if k in d else "unset"

    return [f"{k} (run: {shown(a, k)}, --config: {shown(b, k)})" for k in sorted(set(a) | set(b))
            if k not in ignore and (k in a, a.get(k)) != (k in b, b.get(k))]


# --------------------------------------------------------------------------- envs

class RunSteps(gym.Wrapper):
    """Counts the env's steps over the whole run, from ``start`` (its steps at the
    checkpoint a resumed process continues from), into ``info["run_steps"]``."""

    def __init__(self, env: gym.Env, start: int = 0):
        super().__init__(env)
        self.run_steps = int(start)

    def step(self, action):
        """One step of the env, counted."""
        obs, reward, terminated, truncated, info = self.env.step(action)
        self.run_steps += 1
        info["run_steps"] = self.run_steps
        return obs, reward, terminated, truncated, info


def make_env(env_kwargs: dict, max_episode_steps: int, decision: str = "control",
             controller: str | None = None) -> gym.Env:
    """The env that training steps, without its monitor: AmputeeWalkEnv, the swing
    controller, the time limit, and the heel-strike decisions."""
    import amputee_gym  # noqa: F401
    from amputee_gym.env import AmputeeWalkEnv

    env: gym.Env = AmputeeWalkEnv(**env_kwargs)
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
    GroupedSubprocVecEnv with ``envs_per_worker`` > 1 or ``pin_workers``."""
    from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

    n = n_envs or int(cfg["n_envs"])
    mon = None
    if out is not None:
        mon = out / "monitor"
        mon.mkdir(parents=True, exist_ok=True)
    fns = [make_env_fn(cfg["env"] if env_kwargs is None else env_kwargs, cfg["max_episode_steps"], i,
                       int(cfg["seed"]) + seed_offset, mon, cfg.get("decision", "control"), cfg.get("controller"),
                       start_steps=start_steps, worker=n > 1) for i in range(n)]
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
        except (TypeError, ValueError, KeyError, OSError) as e:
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


# --------------------------------------------------------------------------- files

def atomic_file(path: Path, save: Callable[[Path], Any]) -> Path:
    """Write ``path`` through ``save(tmp)``: a temporary file in the same folder, synced,
    then renamed over ``path``; a kill at any point leaves the previous ``path``. The
    temporary name keeps ``path``'s suffix (SB3 and numpy add one where it is missing)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{TMP_PREFIX}{os.getpid()}_{path.name}")
    try:
        save(tmp)
        with open(tmp, "rb+") as f:
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return path


def write_text_atomic(path: Path, text: str) -> Path:
    """``path.write_text(text)``, atomically."""
    return atomic_file(path, lambda p: p.write_text(text))


def last_checkpoint(run_dir: Path) -> tuple[Path, Path | None, int] | None:
    """The run's latest checkpoint: (model, VecNormalize statistics or None, timesteps)."""
    ck = run_dir / "checkpoints"
    best = None
    for p in ck.glob("ppo_*_steps.zip"):
        m = re.search(r"^ppo_(\d+)_steps\.zip$", p.name)
        if m and (best is None or int(m.group(1)) > best[2]):
            vn = ck / p.name.replace("ppo_", "ppo_vecnormalize_").replace(".zip", ".pkl")
            best = (p, vn if vn.exists() else None, int(m.group(1)))
    return best


def atomic_save(model, venv, directory: Path, steps: int) -> Path:
    """Save ``ppo_<steps>_steps.zip`` and its VecNormalize statistics atomically: a
    kill during the write leaves the previous checkpoints as they were."""
    atomic_file(directory / f"ppo_vecnormalize_{steps}_steps.pkl", lambda p: venv.save(str(p)))
    # the model last: its presence means the pair is complete
    return atomic_file(directory / f"ppo_{steps}_steps.zip", lambda p: model.save(str(p)))


def zip_problem(path: Path) -> str | None:
    """Why ``path`` is not a complete zip archive (a model file), or None where it is."""
    try:
        with zipfile.ZipFile(path) as z:
            bad = z.testzip()
        return None if bad is None else f"its member {bad} is damaged"
    except zipfile.BadZipFile as e:
        return f"not a complete zip archive ({e})"
    except OSError as e:
        return f"cannot be read ({e.strerror})"


def run_dir_entries(out: Path) -> list[Path]:
    """What a run folder holds, apart from its lock file."""
    return [p for p in out.iterdir() if p.name != ".lock"] if out.is_dir() else []


def looks_like_run(out: Path) -> bool:
    """Whether a folder holds a training run (a config.yaml, checkpoints or monitor logs)."""
    return (out / "config.yaml").is_file() or (out / "checkpoints").is_dir() or (out / "monitor").is_dir()


def lock_run(out: Path):
    """An exclusive lock on the run folder for this process's lifetime (the open lock
    file, to keep); another training process on the same folder is refused."""
    try:
        import fcntl
    except ImportError:  # not on this platform: no lock
        return None
    f = open(out / ".lock", "a")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise SystemExit(f"{out}: another training process is writing this run; let it finish or stop it "
                         "first") from None
    return f


def clear_run_dir(out: Path) -> None:
    """Remove everything in a run folder but its lock file."""
    for p in run_dir_entries(out):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


def remove_stale_tmp(out: Path) -> None:
    """Remove the temporary files that a killed process left in the run folder."""
    for folder in (out, out / "checkpoints", out / "best", out / "eval", out / "monitor"):
        if folder.is_dir():
            for p in folder.glob(f"{TMP_PREFIX}*"):
                p.unlink(missing_ok=True)


# --------------------------------------------------------------------------- history

def load_history(path: Path) -> dict[str, list]:
    """An evaluation history (``evaluations.npz``) as lists: timesteps, results (each
    evaluation's episode returns) and ep_lengths; empty where there is none."""
    if not Path(path).exists():
        return {"timesteps": [], "results": [], "ep_lengths": []}
    with np.load(path) as d:
        return {"timesteps": [int(t) for t in d["timesteps"]], "results": [list(map(float, r)) for r in d["results"]],
                "ep_lengths": [list(map(int, n)) for n in d["ep_lengths"]]}


def save_history(path: Path, history: dict[str, list]) -> None:
    """Write an evaluation history atomically, in the layout of SB3's EvalCallback."""
    def save(p: Path) -> None:
        with open(p, "wb") as f:
            np.savez(f, timesteps=np.asarray(history["timesteps"], dtype=np.int64),
                     results=np.asarray(history["results"], dtype=np.float64),
                     ep_lengths=np.asarray(history["ep_lengths"], dtype=np.int64))

    atomic_file(Path(path), save)


def _read_monitor(path: Path) -> tuple[str, list[str], list[list[str]]]:
    """A monitor log's header line, columns and complete rows (a row cut short by a kill
    is left out)."""
    text = path.read_text()
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    elif lines:
        lines.pop()  # no newline at its end: cut short while it was written
    if len(lines) < 2 or not lines[0].startswith("#"):
        raise ValueError("no '#{...}' header line and column line")
    rows = list(csv.reader(lines[2:]))
    return lines[0], next(csv.reader([lines[1]])), rows


def _csv_text(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def _row_steps(v: str) -> float:
    """A monitor row's ``run_steps``; infinite where it is unreadable (the row then goes
    with the superseded ones)."""
    try:
        return float(v)
    except ValueError:
        return math.inf


def rewind_history(out: Path, steps: int, n_envs: int) -> tuple[int, int]:
    """Before resuming from the checkpoint at ``steps`` timesteps: move the evaluations
    after it to ``eval/superseded.npz`` and the monitor episodes that end after it to
    ``monitor/env_K.superseded.csv`` (the resumed process trains those steps again).
    Returns (evaluations moved, episodes moved)."""
    ev_path = out / "eval" / "evaluations.npz"
    moved_ev = 0
    if ev_path.exists():
        h = load_history(ev_path)
        later = [i for i, t in enumerate(h["timesteps"]) if t > steps]
        if later:
            sup_path = out / "eval" / "superseded.npz"
            sup = load_history(sup_path)
            for key in sup:
                sup[key] += [h[key][i] for i in later]
                h[key] = [v for i, v in enumerate(h[key]) if i not in later]
            save_history(sup_path, sup)
            save_history(ev_path, h)
            moved_ev = len(later)
    moved_ep = 0
    env_steps = steps // n_envs
    for log in sorted((out / "monitor").glob("env_*.monitor.csv")):
        try:
            header, columns, rows = _read_monitor(log)
        except (OSError, ValueError):
            header, columns, rows = "", [], []
        if "run_steps" not in columns:
            # a log without the run's step counts cannot be cut at the checkpoint: kept aside whole
            os.replace(log, log.with_name(log.name.replace(".monitor.csv", ".earlier.monitor.csv")))
            continue
        k = columns.index("run_steps")
        keep: list[list[str]] = []
        drop: list[list[str]] = []
        for r in rows:
            (keep if len(r) == len(columns) and _row_steps(r[k]) <= env_steps else drop).append(r)
        if drop:
            sup_path = log.with_name(log.name.replace(".monitor.csv", ".superseded.csv"))
            old = sup_path.read_text() if sup_path.exists() else f"{header}\n{_csv_text([columns])}"
            write_text_atomic(sup_path, old + _csv_text(drop))
            moved_ep += len(drop)
        write_text_atomic(log, f"{header}\n{_csv_text([columns] + keep)}")
    return moved_ev, moved_ep


def best_so_far(out: Path) -> float:
    """The mean evaluation return (the mean over an evaluation's episodes, as SB3's
    EvalCallback compares) that a new best model must beat: the highest of the history,
    its superseded evaluations and the best model's own record; -inf without a best
    model."""
    if not (out / "best" / "best_model.zip").exists():
        return -math.inf
    means = [-math.inf]
    for name in ("evaluations.npz", "superseded.npz"):
        means += [float(np.mean(r)) for r in load_history(out / "eval" / name)["results"]]
    try:
        means.append(float(json.loads((out / "best" / "best.json").read_text())["mean_reward"]))
    except (OSError, ValueError, KeyError, TypeError):
        pass
    return max(means)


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
                atomic_file(best / "vecnormalize.pkl", lambda p: venv.save(str(p)))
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
    else:
        if not args.config:
            raise SystemExit("give --config CONFIG to train a run, or --resume RUN to continue one")
        config_path = args.config
        cfg = load_config(config_path)
        total = cfg["total_timesteps"]
        out = Path(args.out or Path("runs") / cfg["name"])
        if out.exists() and not out.is_dir():
            raise SystemExit(f"{out}: a file, not a run folder; give another --out")
        if run_dir_entries(out):
            if not args.overwrite:
                raise SystemExit(f"{out}: the run folder exists and is not empty; continue that run with --resume "
                                 f"{out}, start it again with --overwrite (clears the folder), or give another --out")
            if not looks_like_run(out):
                raise SystemExit(f"--overwrite {out}: the folder holds no run (no config.yaml, checkpoints/ or "
                                 "monitor/); it is not cleared: remove it yourself or give another --out")
        if args.init_from:
            src = Path(args.init_from)
            missing = [n for n in ("model.zip", "vecnormalize.pkl") if not (src / n).is_file()]
            if missing:
                raise SystemExit(f"--init-from {src}: no {' or '.join(missing)} there; give a finished run's folder")
            problem = zip_problem(src / "model.zip")
            if problem:
                raise SystemExit(f"--init-from {src}: {src / 'model.zip'} is incomplete ({problem})")
    if args.total_timesteps is not None:
        total = args.total_timesteps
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
    args = ap.parse_args(argv)

    cfg, out, resumed, total = _prepare(args)

    # from here on the run folder is written
    import signal

    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed
    from stable_baselines3.common.vec_env import VecNormalize

    out.mkdir(parents=True, exist_ok=True)
    lock = lock_run(out)  # noqa: F841 (held until the process ends)
    if args.overwrite:
        clear_run_dir(out)
    cfg["total_timesteps"] = total
    text = yaml.safe_dump(_plain(cfg))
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
        if resumed is not None:
            zip_path, vn_path, steps = resumed
            venv = VecNormalize.load(str(vn_path), venv) if vn_path else VecNormalize(venv, **norm)
            model = PPO.load(str(zip_path), env=venv, device="cpu", seed=seed + start_steps)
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
            model = PPO("MlpPolicy", venv, seed=seed, device="cpu", verbose=0, **cfg["ppo"])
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
        atomic_file(out / "vecnormalize.pkl", lambda p: venv.save(str(p)))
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
        sys.path.insert(0, str(Path(__file__).resolve().parent))
        from evaluate import evaluate_run

        result = evaluate_run(out, episodes=int(cfg["eval"]["episodes"]), rerun=str(out / "best_rollout.rrd"),
                              model_path=model_path)
        result["training"] = {"timesteps": int(model.num_timesteps), "wall_s": wall,
                              "steps_per_s": trained / wall if wall > 0 else float("nan")}
        result["model"] = {"path": str(model_path.relative_to(out))}
        if model_path == best and (out / "best" / "best.json").exists():
            result["model"].update(json.loads((out / "best" / "best.json").read_text()))
        write_text_atomic(out / "final_eval.json", json.dumps(result, indent=2))
    except Interrupted as e:
        print(f"{e.signame}: the final evaluation was skipped; the trained model is saved in {out / 'model.zip'}; "
              f"evaluate it with: python train/evaluate.py {out}", flush=True)
        return 130 if e.signame == "SIGINT" else 143
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    print(json.dumps(result["summary"], indent=2))
    print(f"{model.num_timesteps} timesteps in {wall:.0f} s ({result['training']['steps_per_s']:.0f} steps/s); "
          f"outputs in {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
