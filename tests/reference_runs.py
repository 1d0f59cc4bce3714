"""Recorded reference runs: the env's trajectories and the CLI's passive and
limit-cycle JSON, written once by ``python tests/reference_runs.py`` into
``tests/data/`` and replayed by ``tests/test_reference_runs.py``.

A refactor that changes no physics must reproduce them, on the recording's machine bit
for bit and on another CPU to the rounding its kernels add, as the test module's
docstring bounds it.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

DATA = Path(__file__).parent / "data"

#: env cases: name -> (action_mode, reward weights beyond the defaults)
ENV_CASES = {
    "hip": ("hip", {}),
    "damping": ("damping", {}),
    "hip+damping": ("hip+damping", {}),
    "hip_all_terms": ("hip", {"step_length": 1.0, "impact": 1.0, "lead": 0.5}),
}
N_STEPS = 300
SEED = 20261215
#: per-step info entries recorded (floats)
INFO_KEYS = ("velocity_m_s", "distance_m", "positive_actuator_work_J", "hydraulic_work_J", "steps",
             "heel_strikes", "knee_stop_events", "time_s")
WALKERS = ("compass_gait", "simplest_walker", "kneed_walker", "amputee_walker")
PASSIVE_STEPS = 10


def make_env(mode: str, weights: dict[str, float], control: str = "python"):
    """The env of one case, through the public constructor; ``control``: the solver's
    event logic (``Settings.control``): the recordings were made with the Python one."""
    import gymnasium as gym

    import amputee_gym  # noqa: F401  (registers the envs)

    kw = {"reward_weights": dict(weights)} if weights else {}
    return gym.make("AmputeeWalk-v0", action_mode=mode, solver={"control": control}, **kw)


class Rollout:
    """One case's rollout, a step at a time: the fixed action sequence (the nominal
    action plus seeded uniform noise of 0.1), the record, and the reset with the next
    seed after each episode end."""

    def __init__(self, env):
        self.env = env
        self.rng = np.random.default_rng(SEED)
        self.episode = 0
        obs, _ = env.reset(seed=SEED)
        self.nominal = env.unwrapped.nominal_action()
        self.out = {"obs": [obs.copy()], "reward": [], "terminated": [], "truncated": [], "info": [], "terms": [],
                    "events": [], "termination": []}

    def action(self) -> np.ndarray:
        """The next action."""
        return np.clip(self.nominal + self.rng.uniform(-0.1, 0.1, self.nominal.shape), -1, 1).astype(np.float32)

    def record(self, step) -> None:
        """Record the env's answer ``step`` to the last action, and reset after an episode's end."""
        obs, r, term, trunc, info = step
        out = self.out
        out["reward"].append(float(r))
        out["terminated"].append(bool(term))
        out["truncated"].append(bool(trunc))
        out["info"].append([float(info[key]) for key in INFO_KEYS])
        out["terms"].append(dict(info["reward_terms"]))
        out["events"].append([[float(t), kind, name] for t, kind, name in info.get("events", ())])
        out["termination"].append(info.get("termination", ""))
        if term or trunc:
            self.episode += 1
            obs, _ = self.env.reset(seed=SEED + self.episode)
        out["obs"].append(obs.copy())


def env_rollout(mode: str, weights: dict[str, float], make=make_env) -> dict:
    """``N_STEPS`` steps of one case (:class:`Rollout`)."""
    env = make(mode, weights)
    run = Rollout(env)
    for _ in range(N_STEPS):
        run.record(env.step(run.action()))
    env.close()
    return run.out


def save_rollout(name: str, run: dict) -> None:
    names = sorted({k for t in run["terms"] for k in t})
    terms = np.array([[t.get(k, np.nan) for k in names] for t in run["terms"]])
    np.savez(DATA / f"env_{name}.npz", obs=np.array(run["obs"]), reward=np.array(run["reward"]),
             terminated=np.array(run["terminated"]), truncated=np.array(run["truncated"]),
             info=np.array(run["info"]), terms=terms, term_names=np.array(names, dtype=str))
    (DATA / f"env_{name}_events.json").write_text(json.dumps(
        {"events": run["events"], "termination": run["termination"]}, indent=None) + "\n")


def load_rollout(name: str) -> dict:
    with np.load(DATA / f"env_{name}.npz", allow_pickle=False) as d:
        out = {k: d[k].copy() for k in d.files}
    out.update(json.loads((DATA / f"env_{name}_events.json").read_text()))
    return out


def cli_json(*args: str) -> dict:
    """The JSON that ``amputee-gym ARGS --json -`` prints."""
    proc = subprocess.run([sys.executable, "-m", "amputee_gym.cli", *args, "--json", "-"], capture_output=True,
                          text=True, check=True)
    return json.loads(proc.stdout)


def record() -> None:
    DATA.mkdir(exist_ok=True)
    for name, (mode, weights) in ENV_CASES.items():
        save_rollout(name, env_rollout(mode, weights))
        print(f"recorded env {name}", file=sys.stderr)
    for w in WALKERS:
        (DATA / f"passive_{w}.json").write_text(json.dumps(cli_json("passive", w, "--steps", str(PASSIVE_STEPS)),
                                                           indent=1) + "\n")
        (DATA / f"limit_cycle_{w}.json").write_text(json.dumps(cli_json("limit-cycle", w), indent=1) + "\n")
        print(f"recorded walker {w}", file=sys.stderr)


if __name__ == "__main__":
    record()
