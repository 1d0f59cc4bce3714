"""Tune the reflex person's gains (amputee_gym/control/reflex.py) by CMA-ES.

    python experiments/tune_reflex.py OUT_DIR [--body amputee|able] [--start GAINS.json]
                                      [--minutes M] [--workers W] [--seconds S] [--speed V] [--popsize N]
                                      [--battery NAME [--per-condition K]] [--sigma0 S]

The search runs over every gain of :class:`~amputee_gym.control.reflex.ReflexGains`, each
as the logarithm of its ratio to the published value (Thatte & Geyer's ControlParams.m;
``knee_lock`` this model's own), from 0 with σ0 = :data:`SIGMA0`, and over the hydraulic's
fixed setting (the damping action's two entries, as tanh of two more coordinates: a
prosthetist's choice, held through the episode; ``--body amputee``, the default). With
``--body able`` it tunes the able-bodied twin (``able_walker_muscle``, run by
:class:`~amputee_gym.control.reflex_walk.ReflexWalk`), over the gains alone, from a
mid-stance start at ``--speed`` (:func:`~amputee_gym.control.reflex_walk.pendulum_start`,
its speed × (1 + 0.03 N(0, 1)) per seed).
A reflex model starts
walking from a walking state, as Thatte & Geyer's model code starts at 1.3 m/s
(``ControlParams.m``, ``vx0``): each episode begins
from the scripted SIMBICON person's state on the trunk walker (the same skeleton) at its
sound leg's first heel strike after :data:`LEAD_IN_S` of walking at ``--speed``, the
muscles' fibres at their balance with the tendons. A candidate's cost over ``--seconds`` (default 10 s) of each of its episodes is,
the metabolic cost of transport, the speed's error and the falls,

    100 (1 − min(d, v T) / (v T)) + 10 fell + 10 |v̄ − v| + COT_met

with d the hip's distance over the episode of T, v̄ its mean speed (1 m/s error for a
fall before 1 s), and COT_met the metabolic energy per kg and metre [J/(kg·m)] (10 for a
fall or under 0.5 m). The distance term leads: with a cost on time walked alone,
standing still is the optimum a search finds (docs/results.md §19).
The human-likeness measures stay out of the cost. Episodes are seeded, so a candidate's cost
is a function of its gains.

The robustness stage (``--battery NAME``, the amputee only, e.g. ``reflex_damping``) takes
its episodes from a battery's conditions instead (slopes, rough ground, pushes: each
condition's env as the battery makes it, with its walking start), ``--per-condition K`` of
each, on the seeds ``1000 k + j`` of condition k (the batteries' own seeds start at 60000,
so a battery judges the result on starts the search never saw; so does ``--battery-seed S``
for S of 5000 or more, whose seeds miss these too), with the same cost.
``--sigma0`` sets the first step size, smaller for a stage that refines a tuned set.

OUT_DIR gets ``cma.pkl`` (the optimiser's state after every generation, so that a run
stopped at any point resumes where it stopped when started again with the same OUT_DIR;
it is unpickled, so it is refused unless this user owns it and no one else can write it),
``log.jsonl`` (one line per generation) and ``best.json`` (the best gains so far).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
import os
import pickle
import stat
import sys
import time
from pathlib import Path

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")

import cma
import numpy as np

from amputee_gym.control.reflex import ReflexGains
from amputee_gym.env.trunk_walk import WALKING_LEAD_IN_S as LEAD_IN_S  # the scripted lead-in [s] before a reflex episode

#: CMA-ES's first step size, in log-ratio units (a factor of e^0.3 = 1.35 per gain)
SIGMA0 = 0.3
#: the episodes' seeds (the scripted person's lead-in and the env's start noise)
SEEDS = (0, 1)
NAMES = ReflexGains.names()
DEFAULTS = np.array([getattr(ReflexGains(), n) for n in NAMES])

_WORKER: dict = {}


def to_gains(x: np.ndarray) -> dict[str, float]:
    return {n: float(v) for n, v in zip(NAMES, DEFAULTS * np.exp(np.clip(x[:len(NAMES)], -3.0, 3.0)))}


def to_action(x: np.ndarray) -> np.ndarray:
    """The damping action's (c_flex, c_ext) entries in [-1, 1]."""
    return np.tanh(np.asarray(x[len(NAMES):len(NAMES) + 2], dtype=float)).astype(np.float32)


def trunk_cs():
    """The trunk walker's compiled system (of the walking states)."""
    from amputee_gym.equations.compiled import compile_model
    from amputee_gym.model.loader import load_model

    if "trunk_cs" not in _WORKER:
        _WORKER["trunk_cs"] = compile_model(load_model("amputee_walker_trunk"))
    return _WORKER["trunk_cs"]


def walking_state(speed: float, seed: int):
    """The scripted person's simulator state at its sound leg's first heel strike after
    :data:`LEAD_IN_S` of walking at ``speed`` (``env.trunk_walk.scripted_walking_state``, the
    env's ``start="walking"``)."""
    from amputee_gym.env.trunk_walk import scripted_walking_state

    return scripted_walking_state(speed, seed)


def battery_episodes(name: str, per_condition: int) -> list[tuple[str, int]]:
    """The robustness stage's episodes: (condition, seed) for ``per_condition`` seeds of each
    of battery ``name``'s conditions, condition k's on ``1000 k``, ``1000 k + 1``, ...
    (none of them the battery's own)."""
    from amputee_gym.battery import load_battery

    b = load_battery(name)
    episodes = [(c, 1000 * k + j) for k, c in enumerate(b.conditions) for j in range(per_condition)]
    own = {s for k in range(len(b.conditions)) for s in b.seeds(k)}
    if own & {seed for _, seed in episodes}:
        raise SystemExit(f"--battery {name}: its own seeds (from {b.seed}) overlap the tuning's; the battery would "
                         "not judge the result on starts the search never saw")
    return episodes


def _init(speed: float, seconds: float, body: str = "amputee", battery: str | None = None,
          per_condition: int = 1) -> None:
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    _WORKER["speed"], _WORKER["seconds"], _WORKER["body"] = speed, seconds, body
    _WORKER["battery"] = battery
    if battery is not None:
        from amputee_gym.battery import load_battery

        b = load_battery(battery)
        _WORKER["episodes"] = battery_episodes(battery, per_condition)
        _WORKER["envs"] = {c: AmputeeWalkTrunkEnv(**{**b.condition_kwargs(c, "damping"), "target_speed_m_s": speed,
                                                     "gait_samples": False})
                           for c in b.conditions}
        _WORKER["mass_kg"] = float(next(iter(_WORKER["envs"].values())).model.walker.body_mass_kg)
        return
    if body == "able":
        from amputee_gym.control.reflex_walk import ReflexWalk, pendulum_start

        _WORKER["walk"] = walk = ReflexWalk("able_walker_muscle")
        _WORKER["starts"] = [pendulum_start(walk, speed, s) for s in SEEDS]
        _WORKER["mass_kg"] = walk.mass_kg
        return
    _WORKER["env"] = env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False)
    _WORKER["starts"] = [walking_state(speed, s) for s in SEEDS]
    _WORKER["mass_kg"] = float(env.model.walker.body_mass_kg)


def episode(env, start, gains: dict[str, float], seconds: float, seed: int, action: np.ndarray | None = None,
            start_cs=None) -> dict:
    """One reflex episode from the walking state ``start`` (of ``start_cs``, another model's
    compiled system of the same skeleton, the trunk walker's by default): its positions,
    rates and contacts' stick-slip state carried over. Its time walked [s], whether it fell
    (and ``why``: the env's termination), its hip's mean speed [m/s] and its metabolic
    energy [J]."""
    from amputee_gym.control.reflex import ReflexGains
    from amputee_gym.solver.carry import carry_state

    env.reset(seed=seed)
    env.sim.neural.gains = ReflexGains.from_mapping(gains)
    carry_state(env.sim, start, start_cs or trunk_cs())
    if env.gait is not None:  # the gait lab's record starts at the walking start
        env.gait.reset_streams(env.sim.state)
    return _walk(env, seconds, np.zeros(env.action_space.shape, dtype=np.float32) if action is None else action)


def _walk(env, seconds: float, action: np.ndarray) -> dict:
    """Step ``env`` for ``seconds`` under ``action`` or to its first fall: :func:`episode`'s report."""
    hip = env.body.hip_xy[0]
    x0, e0, t0 = float(env.sim.aux()["q"][hip]), env.sim.state.energy.metabolic, env.sim.state.t
    fell, info = False, {}
    for _ in range(int(round(seconds / env.control_dt))):
        _o, _r, fell, _t, info = env.step(action)
        if fell:
            break
    t = env.sim.state.t - t0
    dx = float(env.sim.aux()["q"][hip]) - x0
    return {"time_s": t, "fell": bool(fell), "speed_m_s": dx / t if t > 0 else 0.0,
            "metabolic_J": env.sim.state.energy.metabolic - e0, "distance_m": dx,
            "why": info.get("termination") if fell else None}


def condition_episode(env, gains: dict[str, float], seconds: float, seed: int, action: np.ndarray) -> dict:
    """One reflex episode of a battery condition's ``env`` (its own walking start, terrain and
    push, seeded ``seed``), with ``gains``: as :func:`episode` reports it."""
    from amputee_gym.control.reflex import ReflexGains

    env.reset(seed=seed)
    env.sim.neural.gains = ReflexGains.from_mapping(gains)
    return _walk(env, seconds, action)


def start_point(path: Path | None, body: str) -> np.ndarray:
    """The search's first mean: 0 (the published gains, an open hydraulic's mid setting), or
    the log ratios of the gains in the JSON file ``path`` (its ``gains`` mapping; a gain it
    lacks stays published, and so does ``knee_lock`` from a twin's file), and on the amputee
    the file's ``damping_action``, where it has one."""
    x = np.zeros(dimension(body))
    if path is None:
        return x
    try:
        entry = json.loads(path.read_text())
        gains = ReflexGains.from_mapping(entry["gains"]).as_dict()
        if entry.get("body") == "able":  # the twin has no passive knee: its knee_lock was never felt
            gains["knee_lock"] = ReflexGains().knee_lock
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise SystemExit(f"--start {path}: not a gains file ({exc}); give a best.json or a configs/reflex/*.json")
    ratio = np.array([gains[n] for n in NAMES]) / DEFAULTS
    if np.any(ratio <= 0):
        raise SystemExit(f"--start {path}: a gain of another sign than the published one; the search is in log ratios")
    x[:len(NAMES)] = np.clip(np.log(ratio), -3.0, 3.0)
    action = entry.get("damping_action")
    if body == "amputee" and action is not None:  # the hydraulic's setting, as tanh of its coordinates
        x[len(NAMES):] = np.arctanh(np.clip(np.asarray(action, dtype=float), -0.999, 0.999))
    return x


def dimension(body: str) -> int:
    """The search's coordinates: the gains, and on the amputee the hydraulic's two."""
    return len(NAMES) + (2 if body == "amputee" else 0)


def cost(x: np.ndarray) -> tuple[float, list[dict]]:
    T, v, mass = _WORKER["seconds"], _WORKER["speed"], _WORKER["mass_kg"]
    total, rows = 0.0, []
    if _WORKER["battery"] is not None:
        plan = [(seed, None, cond) for cond, seed in _WORKER["episodes"]]
    else:
        plan = [(seed, start, None) for seed, start in zip(SEEDS, _WORKER["starts"])]
    for seed, start, cond in plan:
        try:
            if cond is not None:
                r = condition_episode(_WORKER["envs"][cond], to_gains(x), T, seed, to_action(x))
            elif _WORKER["body"] == "able":
                w = _WORKER["walk"].run(start, T, to_gains(x))
                r = {"time_s": w.time_s, "fell": w.fell, "speed_m_s": w.speed_m_s, "metabolic_J": w.metabolic_J,
                     "distance_m": w.distance_m, "why": w.why}
            else:
                r = episode(_WORKER["env"], start, to_gains(x), T, seed, to_action(x))
        except Exception as exc:  # a failed solver step ends the episode as a fall
            r = {"time_s": 0.0, "fell": True, "speed_m_s": 0.0, "metabolic_J": 0.0, "distance_m": 0.0,
                 "error": str(exc)[:200]}
        ev = abs(r["speed_m_s"] - v) if r["time_s"] >= 1.0 else 1.0
        cot = r["metabolic_J"] / (mass * r["distance_m"]) if r["distance_m"] > 0.5 and not r["fell"] else 10.0
        c = 100 * (1 - min(r["distance_m"], v * T) / (v * T)) + 10 * r["fell"] + 10 * ev + min(cot, 10.0)
        total += c
        rows.append({**r, "cost": c, "cot_metabolic_J_kg_m": cot, "seed": seed,
                     **({"condition": cond} if cond is not None else {})})
    return total / len(plan), rows


def _check_own(path: Path) -> None:
    st = os.lstat(path)
    if stat.S_ISLNK(st.st_mode) or st.st_uid != os.getuid() or st.st_mode & 0o022:
        raise SystemExit(f"{path}: a link, another user's, or writable by others; it is unpickled to resume, which "
                         "runs code, so it is not read: remove it to start the search again")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path, help="output folder (resumed if it holds cma.pkl)")
    ap.add_argument("--minutes", type=float, default=30.0, help="wall-time budget of this call [min]")
    ap.add_argument("--workers", type=int, default=2, help="episode processes")
    ap.add_argument("--seconds", type=float, default=10.0, help="episode length [s]")
    ap.add_argument("--speed", type=float, default=1.1, help="the speed node [m/s]")
    ap.add_argument("--body", choices=("amputee", "able"), default="amputee",
                    help="the amputee's muscle walker, or its able-bodied twin")
    ap.add_argument("--start", type=Path, default=None,
                    help="a gains file (a best.json or a configs/reflex/*.json) to start from, in place of the "
                         "published gains")
    ap.add_argument("--popsize", type=int, default=None, help="CMA-ES's population (default its own)")
    ap.add_argument("--battery", default=None,
                    help="the robustness stage: episodes of this battery's conditions (e.g. reflex_damping)")
    ap.add_argument("--per-condition", type=int, default=1, help="with --battery: episodes per condition")
    ap.add_argument("--sigma0", type=float, default=None,
                    help=f"a new search's first step size, in log ratios (default {SIGMA0})")
    a = ap.parse_args(argv)
    if not (0 < a.minutes <= 600 and 1 <= a.workers <= 64 and 2.0 <= a.seconds <= 60.0 and 0.5 <= a.speed <= 2.0
            and (a.popsize is None or 4 <= a.popsize <= 200) and 1 <= a.per_condition <= 20
            and (a.sigma0 is None or 0.01 <= a.sigma0 <= 1.0)):
        ap.error("--minutes in (0, 600], --workers in [1, 64], --seconds in [2, 60], --speed in [0.5, 2] m/s, "
                 "--popsize in [4, 200], --per-condition in [1, 20], --sigma0 in [0.01, 1]")
    if a.battery is not None:
        from amputee_gym.battery import available

        if a.body != "amputee":
            ap.error("--battery: the robustness stage tunes the amputee (the batteries walk the muscle walker)")
        if a.battery not in available():
            ap.error(f"--battery {a.battery!r}: give one of {available()}")
        from amputee_gym.battery import load_battery

        env = load_battery(a.battery).env
        if env.get("person") != "reflex" or env.get("model") != "amputee_walker_muscle":
            ap.error(f"--battery {a.battery}: its walker is not the reflex person's (its env needs "
                     "model: amputee_walker_muscle and person: reflex); give reflex_damping")
        battery_episodes(a.battery, a.per_condition)
    elif a.per_condition != 1:
        ap.error("--per-condition: with --battery only")
    a.out.mkdir(parents=True, exist_ok=True)
    state_file, log_file, best_file = a.out / "cma.pkl", a.out / "log.jsonl", a.out / "best.json"
    if state_file.exists():
        if a.start is not None or a.sigma0 is not None:
            raise SystemExit(f"{a.out}: a search to resume; --start and --sigma0 set a new search's first mean and "
                             "step: leave them out, or give another OUT_DIR")
        _check_own(state_file)
        with open(state_file, "rb") as f:
            st = pickle.load(f)
        if ((st["speed"], st["seconds"], st.get("body", "amputee"), st.get("battery"), st.get("per_condition", 1))
                != (a.speed, a.seconds, a.body, a.battery, a.per_condition)):
            raise SystemExit(f"{a.out}: a search of the {st.get('body', 'amputee')} body at {st['speed']} m/s and "
                             f"{st['seconds']} s episodes (battery {st.get('battery')}, "
                             f"{st.get('per_condition', 1)} per condition); give those, or another OUT_DIR")
        es, best, gen = st["es"], st["best"], st["generation"]
        print(f"resuming at generation {gen}", flush=True)
    else:
        opts = {"seed": 1, "verbose": -9, **({"popsize": a.popsize} if a.popsize else {})}
        sigma0 = SIGMA0 if a.sigma0 is None else a.sigma0
        es, best, gen = cma.CMAEvolutionStrategy(start_point(a.start, a.body), sigma0, opts), None, 0
    t_end = time.time() + 60 * a.minutes
    init = (a.speed, a.seconds, a.body, a.battery, a.per_condition)
    with mp.get_context("forkserver").Pool(a.workers, initializer=_init, initargs=init) as pool:
        while time.time() < t_end and not es.stop():
            t0 = time.time()
            gen += 1
            xs = es.ask()
            results = pool.map(cost, xs)
            costs = [c for c, _ in results]
            es.tell(xs, costs)
            i = int(np.argmin(costs))
            if best is None or costs[i] < best["cost"]:
                best = {"cost": costs[i], "body": a.body, "gains": to_gains(xs[i]),
                        "damping_action": to_action(xs[i]).tolist() if a.body == "amputee" else None,
                        "episodes": results[i][1], "generation": gen,
                        "speed_m_s": a.speed, "seconds": a.seconds, "battery": a.battery,
                        "per_condition": a.per_condition if a.battery else None}
                best_file.write_text(json.dumps(best, indent=1))
            line = {"generation": gen, "best_cost": costs[i], "median_cost": float(np.median(costs)),
                    "best_so_far": best["cost"], "sigma": float(es.sigma),
                    "time_walked_s": [r["time_s"] for r in results[i][1]], "wall_s": round(time.time() - t0, 1)}
            with open(log_file, "a") as f:
                f.write(json.dumps(line) + "\n")
            print(json.dumps(line), flush=True)
            tmp = state_file.with_suffix(".tmp")
            with open(tmp, "wb") as f:
                pickle.dump({"es": es, "best": best, "generation": gen, "speed": a.speed, "seconds": a.seconds,
                             "body": a.body, "battery": a.battery, "per_condition": a.per_condition}, f)
            os.chmod(tmp, 0o600)
            tmp.replace(state_file)
    return 0


if __name__ == "__main__":
    sys.exit(main())
