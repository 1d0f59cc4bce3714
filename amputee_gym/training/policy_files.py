"""A run's or a policy folder's files, read without running code from them.

A policy folder is what users share, so nothing in it is unpickled:

- the VecNormalize statistics are a JSON file of their arrays and numbers
  (``vecnormalize.json``, checkpoints' ``ppo_vecnormalize_<N>_steps.json``; :func:`save_statistics`,
  :func:`read_statistics`), never a pickle;
- of a stable-baselines3 ``model.zip``, only the tensors are read (``policy.pth`` and the
  optimizer's, by ``torch.load(weights_only=True)``) and plain numbers of its ``data`` JSON;
  its cloudpickled entries (the spaces, the schedules, the policy class) are never loaded.
  The policy is rebuilt from the run's config (:func:`load_policy`, :func:`load_parameters`).

A run folder made before this format holds ``vecnormalize.pkl`` instead: readers refuse it,
naming :func:`convert_run` (``python -m amputee_gym.training.policy_files DIR``), which turns
the pickles of a folder that is the user's own into JSON.
"""

from __future__ import annotations

import io
import json
import math
import os
import sys
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

#: the statistics file's format tag
STATISTICS_FORMAT = "amputee_gym VecNormalize statistics 1"
#: the statistics file beside a model
STATISTICS_NAME = "vecnormalize.json"
#: the largest statistics file read [bytes] (an observation of 10^5 entries is ~5 MB)
MAX_STATISTICS_BYTES = 16 * 1024 * 1024


@dataclass(frozen=True)
class Statistics:
    """VecNormalize's state: the observation's and the return's running mean, variance and
    count, and its settings."""

    obs_mean: np.ndarray
    obs_var: np.ndarray
    obs_count: float
    ret_mean: float
    ret_var: float
    ret_count: float
    norm_obs: bool
    norm_reward: bool
    clip_obs: float
    clip_reward: float
    gamma: float
    epsilon: float


def statistics_of(venv) -> Statistics:
    """The statistics of a VecNormalize ``venv``."""
    o, r = venv.obs_rms, venv.ret_rms
    return Statistics(np.array(o.mean, dtype=float), np.array(o.var, dtype=float), float(o.count),
                      float(np.asarray(r.mean).reshape(-1)[0]), float(np.asarray(r.var).reshape(-1)[0]),
                      float(r.count), bool(venv.norm_obs), bool(venv.norm_reward), float(venv.clip_obs),
                      float(venv.clip_reward), float(venv.gamma), float(venv.epsilon))


def statistics_text(s: Statistics) -> str:
    return json.dumps({"format": STATISTICS_FORMAT, "obs_rms": {"mean": s.obs_mean.tolist(), "var": s.obs_var.tolist(),
                                                                "count": s.obs_count},
                       "ret_rms": {"mean": s.ret_mean, "var": s.ret_var, "count": s.ret_count},
                       "norm_obs": s.norm_obs, "norm_reward": s.norm_reward, "clip_obs": s.clip_obs,
                       "clip_reward": s.clip_reward, "gamma": s.gamma, "epsilon": s.epsilon}, indent=1) + "\n"


def save_statistics(venv, path: Path) -> None:
    """Write ``venv``'s statistics to ``path`` (JSON), as the file is given (the caller
    makes it atomic)."""
    Path(path).write_text(statistics_text(statistics_of(venv)))


def _bad(path: Path, why: str) -> SystemExit:
    return SystemExit(f"{path}: not VecNormalize statistics ({why})")


def read_statistics(path: Path) -> Statistics:
    """The statistics in ``path``; a file that is missing, too large, cut short or not such
    statistics ends the program with one line naming it. A ``vecnormalize.pkl`` in its
    place (an older run) is refused, naming :func:`convert_run`."""
    path = Path(path)
    if not path.is_file():
        pickled = path.with_suffix(".pkl")
        if pickled.is_file():
            raise SystemExit(f"{path}: missing; {pickled.name} beside it is a pickle, which runs code when loaded, "
                             "and is not read. If the folder is your own run, convert it: python -m "
                             f"amputee_gym.training.policy_files {path.parent}")
        raise SystemExit(f"{path}: no such file (the run's VecNormalize statistics)")
    if path.stat().st_size > MAX_STATISTICS_BYTES:
        raise _bad(path, f"larger than {MAX_STATISTICS_BYTES // 2**20} MiB")
    try:
        d = json.loads(path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise _bad(path, f"not JSON: {type(e).__name__}") from None
    if not isinstance(d, dict) or d.get("format") != STATISTICS_FORMAT:
        raise _bad(path, f"its format is not {STATISTICS_FORMAT!r}")
    try:
        o, r = d["obs_rms"], d["ret_rms"]
        mean, var = np.array(o["mean"], dtype=float), np.array(o["var"], dtype=float)
        nums = {k: float(v) for k, v in (("obs_count", o["count"]), ("ret_mean", r["mean"]), ("ret_var", r["var"]),
                                         ("ret_count", r["count"]), ("clip_obs", d["clip_obs"]),
                                         ("clip_reward", d["clip_reward"]), ("gamma", d["gamma"]),
                                         ("epsilon", d["epsilon"]))}
        flags = {k: d[k] for k in ("norm_obs", "norm_reward")}
    except (KeyError, TypeError, ValueError) as e:
        raise _bad(path, f"{type(e).__name__}: {e}") from None
    if mean.ndim != 1 or mean.shape != var.shape or mean.size == 0:
        raise _bad(path, f"the observation's mean and variance have shapes {mean.shape} and {var.shape}")
    if not (np.all(np.isfinite(mean)) and np.all(np.isfinite(var)) and np.all(var >= 0)):
        raise _bad(path, "a mean or variance that is not finite, or a negative variance")
    if not all(math.isfinite(v) for v in nums.values()) or not all(isinstance(v, bool) for v in flags.values()):
        raise _bad(path, "a number that is not finite, or a flag that is not true or false")
    return Statistics(mean, var, norm_obs=flags["norm_obs"], norm_reward=flags["norm_reward"], **nums)


def vecnormalize(venv, s: Statistics, training: bool):
    """A VecNormalize around ``venv`` with the statistics ``s`` (its settings theirs)."""
    from stable_baselines3.common.vec_env import VecNormalize

    vn = VecNormalize(venv, training=training, norm_obs=s.norm_obs, norm_reward=s.norm_reward, clip_obs=s.clip_obs,
                      clip_reward=s.clip_reward, gamma=s.gamma, epsilon=s.epsilon)
    if vn.obs_rms.mean.shape != s.obs_mean.shape:
        raise SystemExit(f"the statistics observe {s.obs_mean.shape[0]} values, this env gives "
                         f"{vn.obs_rms.mean.shape[0]}")
    vn.obs_rms.mean, vn.obs_rms.var, vn.obs_rms.count = s.obs_mean.copy(), s.obs_var.copy(), s.obs_count
    vn.ret_rms.mean, vn.ret_rms.var, vn.ret_rms.count = np.float64(s.ret_mean), np.float64(s.ret_var), s.ret_count
    return vn


# ---- model.zip ----------------------------------------------------------------------------
def model_numbers(path: Path) -> dict[str, Any]:
    """The plain entries of a model.zip's ``data`` JSON (numbers, strings, flags), without
    its serialized objects."""
    with zipfile.ZipFile(path) as z:
        data = json.loads(z.read("data"))
    return {k: v for k, v in data.items() if not isinstance(v, dict)}


def model_tensors(path: Path) -> dict[str, Any]:
    """The model.zip's tensors by object name (``policy``, ``policy.optimizer``, ...), each
    read by ``torch.load(weights_only=True)``, which loads tensors and plain containers only."""
    import torch

    out = {}
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            if name.endswith(".pth") and name != "pytorch_variables.pth":
                out[name[:-4]] = torch.load(io.BytesIO(z.read(name)), map_location="cpu", weights_only=True)
    return out


def load_policy(path: Path, ppo_cfg: dict[str, Any], obs_dim: int):
    """The PPO policy network of a model.zip, rebuilt from the run's ``ppo`` config and the
    observation's size, its weights loaded without unpickling anything. A file whose weights
    do not fit that network ends the program with one line naming it."""
    import gymnasium as gym
    from stable_baselines3.common.policies import ActorCriticPolicy

    try:
        state = model_tensors(path)["policy"]
    except Exception as e:  # noqa: BLE001 - a zip, a member or tensors that are not what they should be
        raise SystemExit(f"{path}: no policy weights this loader can read ({type(e).__name__}: "
                         f"{(str(e).splitlines() or [''])[0][:160]})") from None
    n_act = int(state["action_net.weight"].shape[0]) if "action_net.weight" in state else 0
    if n_act <= 0:
        raise SystemExit(f"{path}: its policy weights have no action layer (action_net)")
    obs_space = gym.spaces.Box(-np.inf, np.inf, shape=(obs_dim,), dtype=np.float32)
    act_space = gym.spaces.Box(-1.0, 1.0, shape=(n_act,), dtype=np.float32)
    policy = ActorCriticPolicy(obs_space, act_space, lambda _: 0.0, use_sde=bool(ppo_cfg.get("use_sde", False)),
                               **dict(ppo_cfg.get("policy_kwargs") or {}))
    try:
        policy.load_state_dict(state)
    except RuntimeError as e:
        raise SystemExit(f"{path}: its weights do not fit the policy its config describes "
                         f"({' '.join(str(e).split())[:200]})") from None
    policy.set_training_mode(False)
    return policy


def load_parameters(model, path: Path) -> int:
    """Load a model.zip's tensors into ``model`` (a PPO built from the run's config), the
    optimizer's state included, without unpickling; return its ``num_timesteps``."""
    try:
        model.set_parameters(str(path), exact_match=True, device="cpu")
    except Exception as e:  # noqa: BLE001 - weights of another shape, or a file that is not SB3's
        raise SystemExit(f"{path}: its weights do not fit this config's policy "
                         f"({' '.join(str(e).split())[:200]})") from None
    numbers = model_numbers(path)
    model._n_updates = int(numbers.get("_n_updates", 0))
    return int(numbers.get("num_timesteps", 0))


# ---- older run folders --------------------------------------------------------------------
def check_trusted(path: Path) -> None:
    """Refuse, before :func:`convert_run` unpickles it, a file that is not the user's own:
    one owned by another user, or that anyone may write (the file or its folder). The
    shipped policies, part of the installed package, are trusted as it is. Group-writable
    files pass (a umask of 002 makes every run so), where the equation cache, which makes
    its own folders, refuses them."""
    shipped = Path(__file__).resolve().parents[1] / "policies"  # amputee_gym/policies, the shipped ones
    path = Path(path)
    try:
        real = path.resolve()
        if shipped in real.parents:
            return
        for p, what in ((real, "file"), (real.parent, "folder")):
            st = p.stat()
            if st.st_uid != os.getuid():
                raise SystemExit(f"{path}: its {what} belongs to another user; a pickle runs code when "
                                 "loaded: convert only folders you made yourself")
            if st.st_mode & 0o002:
                raise SystemExit(f"{path}: its {what} is writable by others (mode {st.st_mode & 0o777:o}); a "
                                 "pickle runs code when loaded: make it yours alone (chmod o-w), or do not convert it")
    except FileNotFoundError:
        return  # the loader names a missing file itself


def convert_run(folder: Path) -> list[Path]:
    """Write a JSON statistics file beside each ``*vecnormalize*.pkl`` of a run folder that
    is the user's own (:func:`check_trusted`): the pickle is loaded once, here, as the
    user asks. Returns the files written."""
    import pickle

    folder = Path(folder)
    if not folder.is_dir():
        raise SystemExit(f"{folder}: not a folder")
    written = []
    for pkl in sorted([*folder.glob("vecnormalize.pkl"), *folder.glob("*/vecnormalize.pkl"),
                       *folder.glob("checkpoints/ppo_vecnormalize_*_steps.pkl")]):
        check_trusted(pkl)
        with open(pkl, "rb") as f:
            vn = pickle.load(f)
        out, tmp = pkl.with_suffix(".json"), pkl.with_suffix(f".json.tmp{os.getpid()}")
        tmp.write_text(statistics_text(statistics_of(vn)))
        os.replace(tmp, out)  # a kill leaves the old file or the new, never half of one
        written.append(out)
    if not written:
        raise SystemExit(f"{folder}: no vecnormalize.pkl to convert")
    return written


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1 or argv[0].startswith("-"):
        print("usage: python -m amputee_gym.training.policy_files RUN_FOLDER\n"
              "  writes vecnormalize.json beside each vecnormalize.pkl of a run folder of your own", file=sys.stderr)
        return 2
    for p in convert_run(Path(argv[0])):
        print(f"wrote {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
