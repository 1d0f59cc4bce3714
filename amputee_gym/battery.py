"""Test batteries: committed sets of conditions on which any controller of the trunk
walker is judged alike (``train/evaluate.py --battery NAME TARGET``).

A battery is ``configs/battery/NAME.yaml``::

    name: NAME
    about: what it tests
    episodes: 50            # per condition (at least 50 for a reported result)
    seconds: 20             # each episode's horizon [s]
    seed: 5000              # condition k's episodes use seeds seed + 1000 k, ... (apart from training's)
    env: {target_speed_m_s: 1.1}        # AmputeeWalkTrunk-v1 arguments of every condition
    conditions:
      slopes: {terrain: {kind: slopes, angle_deg: [-6, 6], segment_m: [1, 3]}}
      push: {push: {impulse_Ns: 40}}

Each condition's arguments replace the battery's ``env`` key by key; the controller
sets the action mode. Per condition: the falls with their Wilson score interval
(95 %, Wilson 1927), the gait lab's speed and step-time symmetry index, each leg's
minimum toe clearance, and the positive work per metre walked. Conditions are
calibrated so that the best fixed damping falls in 20–80 % of their episodes, where a
difference between controllers can show.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

#: where the committed batteries are
BATTERY_DIR = Path(__file__).resolve().parents[1] / "configs" / "battery"
#: z of a two-sided 95 % interval
_NAME = re.compile(r"^[A-Za-z0-9_-]{1,64}$")
#: the env arguments a battery may set (the controller sets action_mode)
ENV_KEYS = ("target_speed_m_s", "terrain", "push", "randomize", "sensing", "damping_bounds", "reset_noise_scale")
#: the env arguments of who walks, which a battery may set for all its conditions (the
#: muscle walker and its reflex person, from their walking start)
BODY_KEYS = ("model", "person", "start", "reflex_gains")
#: the walker of a battery, and of a controller, that names none (AmputeeWalkTrunk-v1's default)
DEFAULT_MODEL = "amputee_walker_trunk"
#: the env arguments a trained controller brings from its own config: what it observes and
#: how its actions map to the device (these win over the battery's), and its sensing (the
#: battery's, where a condition sets one, wins: a condition may test noise); nothing else of
#: the controller's training env (its terrain, pushes, randomisation) reaches a condition
CONTROLLER_KEYS = ("model", "observation", "control_dt", "sim_dt", "damping_bounds", "residual_fraction", "formulation",
                   "solver")
SENSING_KEYS = ("sensing",)


def wilson_interval(falls: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """The Wilson score interval of a proportion ``falls``/``n`` (Wilson 1927), from
    :meth:`scipy.stats.binomtest`'s ``proportion_ci``."""
    from scipy.stats import binomtest

    if n <= 0 or not 0 <= falls <= n:
        raise ValueError(f"wilson_interval: need 0 <= falls <= n and n > 0, got {falls} of {n}")
    ci = binomtest(int(falls), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


@dataclass(frozen=True)
class Battery:
    name: str
    about: str
    episodes: int
    seconds: float
    seed: int
    env: dict[str, Any]
    conditions: dict[str, dict[str, Any]]

    def seeds(self, k: int) -> list[int]:
        """The seeds of the ``k``-th condition."""
        return list(range(self.seed + 1000 * k, self.seed + 1000 * k + self.episodes))

    def with_seed(self, seed: Any) -> Battery:
        """The same conditions on other seeds: condition k's episodes on ``seed`` + 1000 k,
        …, named ``NAME-seedS`` (so its results and cached rows sit beside the battery's own,
        not over them). For judging a controller that was chosen on the battery's own
        seeds, on draws it was not chosen on. The battery's own seed gives the battery."""
        top = 2 ** 31 - 1000 * len(self.conditions)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < top:
            raise ValueError(f"battery seed {seed!r}: give a whole number in [0, {top}) (condition k's seeds "
                             f"are seed + 1000 k, ..., for {len(self.conditions)} conditions)")
        if seed == self.seed:
            return self
        n, shift = len(self.conditions), seed - self.seed
        if any(abs(shift + 1000 * m) < self.episodes for m in range(-(n - 1), n)):
            raise ValueError(f"battery seed {seed}: its episodes would repeat some of the battery's own (condition "
                             f"k's {self.episodes} seeds from {self.seed} + 1000 k); give one whose seeds miss "
                             f"those, e.g. {self.seed + 1000 * n} or more, or {self.seed} for the battery itself")
        return replace(self, name=f"{self.name}-seed{seed}", seed=seed)

    def condition_kwargs(self, name: str, action_mode: str, controller: dict[str, Any] | None = None
                         ) -> dict[str, Any]:
        """The AmputeeWalkTrunk-v1 arguments of condition ``name`` for ``action_mode``, with
        the :data:`CONTROLLER_KEYS` and :data:`SENSING_KEYS` of ``controller`` (a trained
        policy's env)."""
        ctl = controller or {}
        mine, theirs = self.env.get("model", DEFAULT_MODEL), ctl.get("model", DEFAULT_MODEL)
        if controller is not None and mine != theirs:
            raise ValueError(f"battery {self.name}: its walker is model {mine!r}, and the controller's is {theirs!r}: "
                             "judge a controller on a battery of its own walker")
        own = {k: v for k, v in ctl.items() if k in CONTROLLER_KEYS}
        senses = {k: v for k, v in ctl.items() if k in SENSING_KEYS}
        kw = {**senses, **self.env, **self.conditions[name], **own, "action_mode": action_mode}
        if "damping_bounds" in kw:
            kw["damping_bounds"] = tuple(kw["damping_bounds"])
        return kw


def battery_path(name: str) -> Path:
    """The committed battery ``name``; a name is letters, digits, '_' and '-' only."""
    if not isinstance(name, str) or not _NAME.match(name):
        raise ValueError(f"--battery {name!r}: a battery name is 1-64 letters, digits, '_' or '-' (one of "
                         f"{available()})")
    path = BATTERY_DIR / f"{name}.yaml"
    if not path.is_file():
        raise ValueError(f"--battery {name}: no such battery; committed: {available()}")
    return path


def available() -> list[str]:
    return sorted(p.stem for p in BATTERY_DIR.glob("*.yaml"))


def load_battery(name: str) -> Battery:
    """Read and check ``configs/battery/NAME.yaml``; a ValueError names the field at fault."""
    from .model.loader import read_yaml_file
    from .model.model import ModelError

    path = battery_path(name)
    where = str(path.relative_to(BATTERY_DIR.parents[1])) if BATTERY_DIR.parents[1] in path.parents else str(path)
    try:  # the model files' limits: a regular file, its size, nesting, nodes, no repeated key
        data = read_yaml_file(path, "a battery")
    except ModelError as e:
        raise ValueError(str(e).replace(str(path), where, 1)) from None
    if not isinstance(data, dict):
        raise ValueError(f"{where}: a battery is a mapping (name, about, episodes, seconds, seed, env, conditions)")
    unknown = sorted(set(data) - {"name", "about", "episodes", "seconds", "seed", "env", "conditions"})
    if unknown:
        raise ValueError(f"{where}: unknown fields {unknown}")
    ep, sec, seed = data.get("episodes", 50), data.get("seconds", 20.0), data.get("seed", 5000)
    if isinstance(ep, bool) or not isinstance(ep, int) or not 1 <= ep <= 1000:
        raise ValueError(f"{where}: episodes must be a whole number in [1, 1000] (condition k's seeds are "
                         "seed + 1000 k, ...)")
    if isinstance(sec, bool) or not isinstance(sec, (int, float)) or not 0.02 <= sec <= 600:
        raise ValueError(f"{where}: seconds must be a number in [0.02, 600] (at least one control step)")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2 ** 31:
        raise ValueError(f"{where}: seed must be a whole number in [0, 2^31)")
    env = data.get("env", {})
    env = {} if env is None else env
    conds = data.get("conditions")
    if not isinstance(env, dict):
        raise ValueError(f"{where}: env must be a mapping of AmputeeWalkTrunk-v1 arguments")
    if not isinstance(conds, dict) or not conds:
        raise ValueError(f"{where}: conditions must be a mapping of condition names to env arguments")
    for cname, kw in [("env", env)] + list(conds.items()):
        if not isinstance(cname, str) or not _NAME.match(cname):
            raise ValueError(f"{where}: condition name {cname!r}: letters, digits, '_' or '-' only")
        if not isinstance(kw, dict):
            raise ValueError(f"{where}: {cname} must be a mapping of env arguments")
        valid = ENV_KEYS + (BODY_KEYS if cname == "env" else ())
        bad = sorted(set(kw) - set(valid))
        if bad:
            why = f" condition (who walks is the battery env's: {list(BODY_KEYS)})" if set(bad) & set(BODY_KEYS) else ""
            raise ValueError(f"{where}: {cname}: arguments {bad} are not for a battery{why}; valid: {list(valid)}")
    if data.get("name", name) != name:
        raise ValueError(f"{where}: name {data.get('name')!r} must be the file's own name, {name!r}")
    battery = Battery(name, str(data.get("about", "")), ep, float(sec), seed, env,
                      {str(k): dict(v) for k, v in conds.items()})
    from .env.config import check_env_arguments

    for cname in battery.conditions:  # every condition's env, as the env's own checks see it, before any episode
        kw = battery.condition_kwargs(cname, "damping")
        try:
            check_env_arguments({"id": "AmputeeWalkTrunk-v1", **kw}, where=f"{where}: {cname}")
        except ValueError as e:
            raise ValueError(str(e)) from None
        if float(sec) < float(kw.get("control_dt", 0.02)):
            raise ValueError(f"{where}: seconds = {sec:g} is shorter than {cname}'s control step "
                             f"({kw.get('control_dt', 0.02)} s)")
        if kw.get("push") is not None:
            from .env.conditions import check_push

            late = check_push(kw["push"])["start_range_s"][0]
            if late >= float(sec):
                raise ValueError(f"{where}: {cname}.push: start_range_s begins at {late:g} s, at or after the "
                                 f"episode's end ({sec:g} s): no episode would be pushed; start it before {sec:g} s")
    return battery


def summarize(result: dict[str, Any]) -> dict[str, Any]:
    """One condition's row from :func:`amputee_gym.evaluation.evaluate`'s result: its
    falls and their Wilson interval, the gait lab's means, ``episodes_by_seed``, each
    episode's seed, fall, distance [m], positive work per metre [J/m] and step-time SI [%]
    (so two controllers on the same seeds can be compared episode by episode), and the
    human-likeness judgements of its mean gait."""
    eps = result["episodes"]
    n, falls = len(eps), int(sum(e["fell"] for e in eps))
    lo, hi = wilson_interval(falls, n)

    def mean(key: Callable[[dict], float]) -> float:
        vals = [key(e) for e in eps]
        vals = [v for v in vals if v is not None and math.isfinite(v)]
        return float(np.mean(vals)) if vals else float("nan")

    def gait(*path: str) -> Callable[[dict], float]:
        def get(e: dict) -> float:
            v: Any = e["gait"]
            for p in path:
                v = v.get(p) if isinstance(v, dict) else None
            return float(v) if isinstance(v, (int, float)) else float("nan")

        return get

    return {
        "episodes": n, "falls": falls, "fall_rate": falls / n, "fall_rate_wilson95": [lo, hi],
        "speed_m_s": mean(gait("speed_m_s")),
        "step_time_si_pct": mean(gait("step_time_s", "si_pct")),
        "min_toe_clearance_mm": {side: 1e3 * mean(gait("min_toe_clearance_m", side)) for side in ("intact", "prosthetic")},
        "positive_work_J_per_m": mean(lambda e: e["positive_work_J"] / e["distance_m"] if e["distance_m"] > 0.5
                                      else float("nan")),
        "distance_m": mean(lambda e: e["distance_m"]),
        "episodes_by_seed": [{"seed": int(e["seed"]), "fell": bool(e["fell"]), "distance_m": float(e["distance_m"]),
                              "positive_work_J_per_m": (float(e["positive_work_J"] / e["distance_m"])
                                                        if e["distance_m"] > 0.5 else None),
                              "step_time_si_pct": _finite_or_none(gait("step_time_s", "si_pct")(e))}
                             for e in eps],
        # the gait lab's judgements on the condition's mean gait (docs/gait_measures.md)
        "human_likeness": {k: {f: r[f] for f in ("value", "low", "high", "unit", "inside")}
                           for k, r in result.get("summary", {}).get("gait", {}).get("human_likeness", {}).items()
                           if isinstance(r, dict) and "inside" in r},
    }


def _likeness(row: dict[str, Any]) -> str:
    """'inside/judged' of a row's human-likeness measures ('-' without them)."""
    judged = [r["inside"] for r in row.get("human_likeness", {}).values() if r["inside"] is not None]
    return f"{sum(judged)}/{len(judged)}" if judged else "-"


def _finite_or_none(v: float) -> float | None:
    return v if math.isfinite(v) else None


def run_battery(battery: Battery, policy, action_mode: str, conditions: list[str] | None = None,
                episodes: int | None = None, progress: Callable[[str], None] | None = None,
                controller: dict[str, Any] | None = None, bar: Any = None) -> dict[str, Any]:
    """Each condition's summary (:func:`summarize`) for ``policy`` in ``action_mode``;
    ``controller``: a trained policy's env arguments (see :meth:`Battery.condition_kwargs`);
    ``bar`` advances by one per episode, else a bar of its own shows the time left."""
    from .env.trunk_walk import AmputeeWalkTrunkEnv
    from .evaluation import evaluate
    from .progress import progress_bar

    names = list(battery.conditions) if conditions is None else conditions
    own = bar is None
    if own:
        bar = progress_bar(len(names) * (episodes or battery.episodes), f"battery {battery.name}")
    out = {}
    for k, name in enumerate(battery.conditions):
        if name not in names:
            continue
        env = AmputeeWalkTrunkEnv(**battery.condition_kwargs(name, action_mode, controller))
        seeds = battery.seeds(k)[: episodes or battery.episodes]
        bar.set_postfix_str(name)
        res = evaluate(env, policy, seeds, max_steps=int(round(battery.seconds / env.control_dt)), bar=bar)
        out[name] = summarize(res)
        env.close()
        if progress:
            r = out[name]
            progress(f"{name}: {r['falls']}/{r['episodes']} fell [{r['fall_rate_wilson95'][0]:.2f}, "
                     f"{r['fall_rate_wilson95'][1]:.2f}], {r['speed_m_s']:.3f} m/s")
    if own:
        bar.close()
    return out


def pooled(rows: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The falls of every condition together, with their Wilson interval: the battery's
    one number for a controller (its conditions weigh alike when they have as many
    episodes)."""
    n = sum(r["episodes"] for r in rows.values())
    falls = sum(r["falls"] for r in rows.values())
    return {"episodes": n, "falls": falls, "fall_rate": falls / n if n else float("nan"),
            "fall_rate_wilson95": list(wilson_interval(falls, n)) if n else [float("nan")] * 2}


def format_battery(title: str, rows: dict[str, dict[str, Any]]) -> str:
    """The battery's table, one row per condition and the pooled falls ('-' where a
    measure has no value)."""
    from .evaluation import cell

    head = (f"{'condition':<14} {'falls':>7} {'fall rate [95% Wilson]':>24} {'speed':>7} {'step-time SI %':>15} "
            f"{'MTC int/pros mm':>16} {'pos. work J/m':>14} {'human-like':>11}")
    lines = [title, head, "-" * len(head)]
    for name, r in rows.items():
        lo, hi = r["fall_rate_wilson95"]
        mtc = r["min_toe_clearance_mm"]
        lines.append(f"{name:<14} {r['falls']:>3}/{r['episodes']:<3} {r['fall_rate']:>8.2f} [{lo:.2f}, {hi:.2f}]"
                     f"{'':>3} {cell(r['speed_m_s'], 7, 3)} {cell(r['step_time_si_pct'], 15, 1)} "
                     f"{cell(mtc['intact'], 7, 1)}/{cell(mtc['prosthetic'], 1, 1):<8} "
                     f"{cell(r['positive_work_J_per_m'], 14, 1)} {_likeness(r):>11}")
    if len(rows) > 1:
        p = pooled(rows)
        lo, hi = p["fall_rate_wilson95"]
        lines.append(f"{'all':<14} {p['falls']:>3}/{p['episodes']:<3} {p['fall_rate']:>8.2f} [{lo:.2f}, {hi:.2f}]")
    return "\n".join(lines)


def damping_grid(bounds: tuple[float, float] = (0.0, 3000.0), n: int = 4) -> list[float]:
    """The constant dampings [N·s/m] a battery's fixed-damping grid tries per direction:
    ``n`` values spaced geometrically from max(low, 10) to the device's cap ``high``."""
    if isinstance(n, bool) or not isinstance(n, int) or not 2 <= n <= 12:
        raise ValueError(f"--grid {n}: give a whole number of values per direction in [2, 12]")
    return [float(v) for v in np.geomspace(max(bounds[0], 10.0), bounds[1], n)]


def best_fixed_damping(battery: Battery, grid: int = 4, episodes: int | None = None,
                       progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """The constant (c_flex, c_ext) of :func:`damping_grid` with the fewest falls over the
    whole battery (ties: the longer mean distance), the scripted person walking; every
    setting's rows, and whether the best lies on the grid's cap (the device's range)."""
    from .evaluation import fixed_damping_policy
    from .progress import progress_bar

    bounds = tuple(battery.env.get("damping_bounds", (0.0, 3000.0)))
    values = damping_grid(bounds, grid)
    tried, best = [], None
    bar = progress_bar(len(values) ** 2 * len(battery.conditions) * (episodes or battery.episodes),
                       f"fixed-damping grid {len(values)}x{len(values)} on {battery.name}")
    for cf in values:
        for ce in values:
            bar.set_postfix_str(f"({cf:g}, {ce:g}) N s/m")
            rows = run_battery(battery, fixed_damping_policy(cf, ce), "damping", episodes=episodes, bar=bar)
            falls = sum(r["falls"] for r in rows.values())
            dist = float(np.mean([r["distance_m"] for r in rows.values()]))
            tried.append({"c_flex": cf, "c_ext": ce, "falls": falls, "conditions": rows})
            if progress:
                progress(f"fixed_damping({cf:g}, {ce:g}): {falls} falls, mean distance {dist:.1f} m")
            if best is None or (falls, -dist) < best[0]:
                best = ((falls, -dist), cf, ce, rows)
    bar.close()
    _, cf, ce, rows = best
    cap = bounds[1]
    return {"c_flex": cf, "c_ext": ce, "on_cap": cf == cap or ce == cap, "grid": values, "conditions": rows,
            "tried": tried}
