"""The shipped reference policies, each a callable with the env it was trained for.

    from amputee_gym import policies

    policies.available()                       # the shipped names
    knee = policies.load("trunk_damping_symmetric")
    env = knee.make_env()                      # its evaluation env (id and arguments)
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(knee(obs, env))

Each shipped policy is a folder of this package (``amputee_gym/policies/NAME/``): the
PPO model (``model.zip``), its VecNormalize statistics (``vecnormalize.json``), the
training config, its evaluation, its recorded regression outcomes and the commit and
command that trained it (``provenance.json``). ``load`` also takes a run folder of
``train/ppo.py``. Loading needs the ``train`` extra (stable-baselines3 and torch).

Loading runs nothing from a policy folder: the statistics are JSON, and of ``model.zip``
only the tensors are read (``torch.load(weights_only=True)``), the network rebuilt from
the folder's config (:mod:`amputee_gym.training.policy_files`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

#: the folder that holds the shipped policies
SHIPPED_DIR = Path(__file__).resolve().parent


def available() -> list[str]:
    """The names of the shipped policies."""
    return sorted(p.name for p in SHIPPED_DIR.iterdir() if (p / "model.zip").is_file()
                  and (p / "config.yaml").is_file())


def shipped_path(name: str) -> Path:
    """The folder of the shipped policy ``name``; a ValueError lists the valid names."""
    if not isinstance(name, str) or name not in available():
        raise ValueError(f"policy {name!r}: no such shipped policy; shipped: {available()}")
    return SHIPPED_DIR / name


@dataclass(frozen=True)
class Policy:
    """A loaded policy: ``policy(obs, env)`` is its deterministic action for ``obs``, the
    observation of ``env`` (an env made by :meth:`make_env`, or one with its arguments).
    The env is needed by policies that act through a controller or hold their action
    from heel strike to heel strike; the others ignore it."""

    name: str
    folder: Path
    #: the evaluation env's arguments, ``id`` included (the config's env with its eval_env)
    env_kwargs: dict[str, Any]
    #: the training config as the run saved it
    config: dict[str, Any]
    #: the commit, command, seed and model choice that made it (empty for a run folder)
    provenance: dict[str, Any]
    _act: Callable[[np.ndarray, Any], np.ndarray] = field(repr=False)

    @property
    def env_id(self) -> str:
        """The Gymnasium id of the env it was trained in."""
        return str(self.env_kwargs.get("id", "AmputeeWalk-v1"))

    def make_env(self, **overrides: Any):
        """A new env of the policy's evaluation arguments, ``overrides`` replacing some
        (the terrain, a push, ``render_mode``): what it observes must stay as trained."""
        from amputee_gym.env import env_from_kwargs

        return env_from_kwargs({**self.env_kwargs, **overrides})

    def __call__(self, obs: np.ndarray, env: Any = None) -> np.ndarray:
        return self._act(np.asarray(obs), getattr(env, "unwrapped", env))


def load(name: str | Path) -> Policy:
    """The policy of a run folder of ``train/ppo.py``, or else the shipped policy ``name``
    (:func:`available`) (its ``model.zip`` and statistics, composed as in training). A
    ValueError names what is missing or wrong."""
    from amputee_gym.training.runs import run_policy
    from amputee_gym.training.run_config import read_config

    if not isinstance(name, (str, Path)) or not str(name):
        raise ValueError(f"policy {name!r}: give a shipped policy's name ({available()}) or a run folder")
    folder = Path(name)
    if not folder.exists():  # a file or folder of that name here wins, as in train/evaluate.py
        if isinstance(name, Path) or str(name) not in available():
            raise ValueError(f"policy {str(name)!r}: no such folder, and no shipped policy of that name; "
                             f"shipped: {available()}")
        folder = shipped_path(str(name))
    if not (folder / "model.zip").is_file() or not (folder / "config.yaml").is_file():
        raise ValueError(f"{folder}: not a policy folder (it needs model.zip and config.yaml); shipped policies: "
                         f"{available()}")
    try:
        env_kwargs, act = run_policy(folder)
        config = read_config(folder / "config.yaml")
    except SystemExit as e:  # the command-line loaders end with one line; an API raises it
        raise ValueError(str(e)) from None
    prov = folder / "provenance.json"
    provenance = json.loads(prov.read_text()) if prov.is_file() else {}
    return Policy(name=folder.name, folder=folder, env_kwargs=dict(env_kwargs), config=config,
                  provenance=provenance, _act=act)


__all__ = ["Policy", "SHIPPED_DIR", "available", "load", "shipped_path"]
