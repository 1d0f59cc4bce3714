"""Evaluation of controllers on AmputeeWalk-v1: fixed seeds, one table for all.

Metrics per episode: control steps and distance [m] before a fall (or the time
limit), whether it fell, speed [m/s], mechanical cost of transport (positive actuator
work / (m g d); Collins et al. 2005 report 0.055 for the Cornell biped), the
hydraulic energy the prosthesis took [J], and step-length / step-time asymmetry
(Robinson's symmetry index, %, sound against prosthetic stance).

Each episode also carries the gait lab's report (``info["gait"]`` at its end;
``docs/gait_measures.md``): speed, cadence, per side step length and time, stance and
swing time, peak knee flexion in stance and swing, minimum toe clearance, stumbles,
their symmetry indices, each actuator's positive work and the hydraulic dissipation.
The summary's ``gait`` is their mean over the episodes; :func:`format_gait_table`
prints it.

``action_noise`` probes robustness: Gaussian noise of that standard deviation, in the
action's normalised units ([-1, 1]: 0.1 is 6 N·m of hip torque at the default 60 N·m
limit, 150 N·s/m of damping in [0, 3000]), is added to every action and the sum is
clipped to [-1, 1]. Each episode's noise is drawn from a generator seeded by the
episode's seed, so a table is reproducible.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .env.amputee_walk import AmputeeWalkEnv
from .env.trunk_walk import AmputeeWalkTrunkEnv
from .env.swing import HipSwing, SwingLaw
from .walkers.gait import symmetry_index

Policy = Callable[[np.ndarray, AmputeeWalkEnv], np.ndarray]

if TYPE_CHECKING:
    from .walkers.powered import HipProfile


def passive_policy(obs: np.ndarray, env: AmputeeWalkEnv) -> np.ndarray:
    """Zero hip torque, the model's own damping."""
    return env.nominal_action()


def fixed_damping_policy(c_flex: float, c_ext: float) -> Policy:
    """Constant damping [N·s/m] (and zero hip torque)."""

    def policy(obs: np.ndarray, env: AmputeeWalkEnv) -> np.ndarray:
        return env.damping_action(c_flex, c_ext)

    policy.__name__ = f"fixed_damping({c_flex:g}, {c_ext:g})"
    return policy


def pd_hip_policy(target: float = 0.45, kp: float = 120.0, kd: float = 12.0) -> Policy:
    """A scripted PD hip swing (:mod:`amputee_gym.env.swing`): drive the swing thigh to
    ``target`` [rad] ahead of the stance thigh (torque kp·error − kd·rate, N·m), damping
    nominal."""
    law = SwingLaw(target, kp, kd)
    seen: dict = {"env": None, "swing": None}

    def policy(obs: np.ndarray, env: AmputeeWalkEnv) -> np.ndarray:
        if seen["env"] is not env:
            seen["env"], seen["swing"] = env, HipSwing(env)
        sw = seen["swing"]
        a = env.nominal_action()
        a[sw.hip_entry] = sw.action_entry(obs, law)
        return a

    policy.__name__ = f"pd_hip(target={target}, kp={kp}, kd={kd})"
    return policy


def powered_gait_policy(profile: "HipProfile", name: str = "powered_gait") -> Policy:
    """A periodic powered gait's hip torque played open loop (no feedback): at each
    control step, ``profile``'s swing torque [N·m] at the control interval's midpoint,
    timed from the last heel strike, for the foot now in stance; damping nominal. The
    profiles come from :mod:`amputee_gym.walkers.powered` (``amputee_gym/gaits/``)."""
    from .walkers.powered import swing_plus

    seen: dict = {"env": None}

    def policy(obs: np.ndarray, env: AmputeeWalkEnv) -> np.ndarray:
        if seen["env"] is not env:
            if env.hip_entry is None:
                raise ValueError(f"a powered gait needs the hip torque; the env's action_mode is "
                                 f"{env.action_mode!r} (valid: 'hip', 'hip+damping')")
            seen["env"] = env
            seen["plus"] = swing_plus(env.sim)
            seen["other"] = {a: b for a in env.foot_names for b in env.foot_names if a != b}
            if set(profile.coeffs) != set(env.foot_names):
                raise ValueError(f"the gait's profile is for feet {sorted(profile.coeffs)}; the env's model "
                                 f"{env.model_name!r} has feet {env.foot_names}")
        active = env.sim.state.active
        stance = next((f for f in env.foot_names if f in active), None)
        a = env.nominal_action()
        if stance is None:
            return a
        tau = profile.swing_torque(stance, float(obs[env.t_heel_index]) + env.control_dt / 2)
        u = tau if seen["other"][stance] == seen["plus"] else -tau
        a[env.hip_entry] = float(np.clip(u / env.max_hip_torque, -1.0, 1.0))
        return a

    policy.__name__ = name
    return policy


def scripted_policy(controller: Any = None) -> Policy:
    """The scripted person (``amputee_gym.control.simbicon``, its committed gains unless
    ``controller`` is given) as a policy of ``AmputeeWalkTrunk-v1`` in ``body_pd`` mode;
    it resets its phase machine at each episode's start."""
    from .control.simbicon import SimbiconController

    ctl = controller if controller is not None else SimbiconController.tuned()

    def policy(obs: np.ndarray, env: Any) -> np.ndarray:
        if env.sim.state.t < 0.5 * env.control_dt:
            ctl.reset(env)
        return ctl.act(env)

    policy.__name__ = "scripted"
    return policy


def noisy_policy(policy: Policy, sigma: float, rng: np.random.Generator) -> Policy:
    """``policy`` with N(0, ``sigma``²) added to each action entry, clipped to [-1, 1]."""
    sigma = _check_noise(sigma)

    def noisy(obs: np.ndarray, env: AmputeeWalkEnv) -> np.ndarray:
        a = np.asarray(policy(obs, env), dtype=np.float64)
        return np.clip(a + sigma * rng.standard_normal(a.shape), -1.0, 1.0).astype(np.float32)

    noisy.__name__ = f"{getattr(policy, '__name__', 'policy')} + noise {sigma:g}"
    return noisy


def _check_noise(sigma: float) -> float:
    try:
        value = float(sigma)
    except (TypeError, ValueError):
        value = float("nan")
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"action_noise={sigma!r}: give a finite standard deviation >= 0, in the action's "
                         "normalised units ([-1, 1])")
    return value


def run_episode(env: AmputeeWalkEnv, policy: Policy, seed: int, max_steps: int = 1000,
                action_noise: float = 0.0, reset_options: dict | None = None,
                kinetics: bool = False) -> dict[str, Any]:
    """One episode of at most ``max_steps`` control steps from ``seed``, with
    ``action_noise`` (see the module docstring) added to the policy's actions, and
    ``reset_options`` passed to the env's reset (``{"state": s}``: start from ``s``);
    ``kinetics``: the gait report measures the joints' curves too (the trunk walker)."""
    if _check_noise(action_noise) > 0:
        policy = noisy_policy(policy, action_noise, np.random.default_rng([seed, 0xA5]))
    obs, _ = env.reset(seed=seed, options=reset_options)
    steps, fell, info, ret = 0, False, {}, 0.0
    strikes: list[tuple[float, str]] = []
    for steps in range(1, max_steps + 1):
        obs, r, term, trunc, info = env.step(policy(obs, env))
        ret += float(r)
        for t, kind, name in info.get("events", ()):
            if kind == "heel_strike":
                strikes.append((t, name))
        if term:
            fell = True
            break
    # the episode's gait report: with the joints' curves where asked for and the env
    # measures them (the trunk walker), else the env's own at a termination, else at this
    # horizon; built once
    if kinetics and isinstance(env, AmputeeWalkTrunkEnv) and env.gait is not None:
        gait = env.gait_report(kinetics=True)
    else:
        gait = info.get("gait") or (env.gait_report() if getattr(env, "gait", None) is not None else {})
    t = info.get("time_s", 0.0)
    d = env.episode.distance
    weight = env.total_mass * env.model.gravity
    # steps between heel strikes: the stance leg of a step is the foot that struck at its start
    times = {"sound": [], "prosthetic": []}
    for (t0, name0), (t1, _) in zip(strikes, strikes[1:]):
        if name0 in times:
            times[name0].append(t1 - t0)
    mean = lambda xs: float(np.mean(xs)) if xs else float("nan")  # noqa: E731
    return {
        "seed": seed, "steps": steps, "fell": fell, "return": ret, "time_s": t, "distance_m": d,
        "speed_m_s": d / t if t > 0 else 0.0,
        "cot_mech": env.episode.positive_work / (weight * d) if d > 1e-6 else float("nan"),
        "hydraulic_J": env.episode.hydraulic_work, "positive_work_J": env.episode.positive_work,
        "metabolic_J": env.episode.metabolic_energy,
        "heel_strikes": len(strikes),
        # a swing foot below the ground that is not a heel strike: the simulator counts it
        # and lets it pass (physics.md §6), so a gait can rely on it; per walking step
        "scuffs": env.sim.scuffs, "scuffs_per_step": env.sim.scuffs / max(len(strikes), 1),
        "step_time_asymmetry_pct": symmetry_index(mean(times["sound"]), mean(times["prosthetic"]))
        if times["sound"] and times["prosthetic"] else float("nan"),
        "termination": info.get("termination"),
        "gait": gait,
    }


def evaluate(env: AmputeeWalkEnv, policy: Policy, seeds: list[int], max_steps: int = 1000,
             action_noise: float = 0.0, reset_options: dict | None = None, bar: Any = None,
             kinetics: bool = False) -> dict[str, Any]:
    """Episodes on ``seeds`` and their summary; ``bar`` (:func:`amputee_gym.progress.progress_bar`)
    advances by one per episode, else a bar of its own shows the time left; ``kinetics``:
    each trunk-walker episode's gait report measures its joints' curves too."""
    from .progress import progress_bar

    own = bar is None
    bar = progress_bar(len(seeds), f"evaluating {getattr(policy, '__name__', 'policy')}") if own else bar
    eps = []
    for s in seeds:
        eps.append(run_episode(env, policy, s, max_steps, action_noise, reset_options, kinetics))
        bar.update(1)
    if own:
        bar.close()
    finite = lambda k: [e[k] for e in eps if e[k] is not None and math.isfinite(e[k])]  # noqa: E731
    summ = {
        "episodes": len(eps), "action_noise": float(action_noise), "fall_rate": float(np.mean([e["fell"] for e in eps])),
        "steps_mean": float(np.mean([e["steps"] for e in eps])),
        "return_mean": float(np.mean([e["return"] for e in eps])),
        "distance_m_mean": float(np.mean([e["distance_m"] for e in eps])),
        "speed_m_s_mean": float(np.mean([e["speed_m_s"] for e in eps])),
        "cot_mech_mean": float(np.mean(finite("cot_mech"))) if finite("cot_mech") else float("nan"),
        "hydraulic_J_mean": float(np.mean([e["hydraulic_J"] for e in eps])),
        "scuffs_per_step_mean": float(np.mean([e["scuffs_per_step"] for e in eps])),
        "step_time_asymmetry_pct_mean": float(np.mean(finite("step_time_asymmetry_pct")))
        if finite("step_time_asymmetry_pct") else float("nan"),
        "gait": mean_reports([e["gait"] for e in eps]),
    }
    g = summ["gait"]
    if "human_likeness" in g:  # judged again on the means: each episode judged its own
        from .gait_lab.human_likeness import human_likeness

        rows = g["human_likeness"]
        for row in rows.values():  # the kinetics' rows: against the episodes' mean band
            if isinstance(row, dict) and "inside" in row:
                v, lo, hi = row["value"], row["low"], row["high"]
                judged = math.isfinite(v) and not (math.isnan(lo) or math.isnan(hi))
                row["inside"] = bool(lo <= v <= hi) if judged else None
        # the scalars: against the band of the mean speed's class
        rows.update(human_likeness(g, g["leg_length_m"], g["body_weight_N"]))
    return {"summary": summ, "episodes": eps}


def mean_reports(reports: list[dict]) -> dict:
    """The mean of each number over gait reports (NaNs and absent keys left out; NaN
    where all are); lists and strings from the first report that has them."""
    if not reports:
        return {}
    first: dict = {}
    for r in reports:  # the union of the reports' keys, in the order they first appear
        for k, v in r.items():
            first.setdefault(k, v)
    out: dict = {}
    for k, v in first.items():
        if isinstance(v, dict):
            out[k] = mean_reports([r[k] for r in reports if isinstance(r.get(k), dict)])
        elif isinstance(v, (int, float)) and not isinstance(v, bool):
            xs = [float(r[k]) for r in reports if isinstance(r.get(k), (int, float)) and not math.isnan(r[k])]
            out[k] = float(np.mean(xs)) if xs else float("nan")
        else:
            out[k] = v
    return out


#: the rows of :func:`format_gait_table`: (report key, label, scale to the shown unit)
GAIT_ROWS = (
    ("step_length_m", "step length [m]", 1.0),
    ("step_time_s", "step time [s]", 1.0),
    ("stance_time_s", "stance time [s]", 1.0),
    ("swing_time_s", "swing time [s]", 1.0),
    ("stance_pct_of_stride", "stance [% of stride]", 1.0),
    ("peak_knee_flexion_stance_deg", "peak knee flexion, stance [deg]", 1.0),
    ("peak_knee_flexion_loading_deg", "  of it, loading response [deg]", 1.0),
    ("peak_knee_flexion_swing_deg", "peak knee flexion, swing [deg]", 1.0),
    ("min_toe_clearance_m", "minimum toe clearance [mm]", 1000.0),
)


def format_gait_table(name: str, gait: dict[str, Any]) -> str:
    """The gait lab's table of one controller (a summary's or an episode's ``gait``):
    one row per measure, the two sides and their symmetry index."""
    sides = list(gait.get("sides", ("intact", "prosthetic")))
    f = lambda x, w=10, p=3: f"{x:{w}.{p}f}" if isinstance(x, (int, float)) and math.isfinite(x) else f"{'-':>{w}}"  # noqa: E731
    work = gait.get("positive_work_J", {})
    lines = [f"gait lab: {name}",
             f"  speed {f(gait.get('speed_m_s', math.nan), 0)} m/s, cadence {f(gait.get('cadence_steps_min', math.nan), 0, 1)}"
             f" steps/min, CoT mech {f(gait.get('cost_of_transport_mech', math.nan), 0, 4)} (positive work: "
             + ", ".join(f"{k} {f(v, 0, 1)} J" for k, v in work.items())
             + f"), hydraulic dissipation {f(gait.get('hydraulic_dissipation_J', math.nan), 0, 2)} J",
             f"  {'measure':34s}" + "".join(f"{s:>11s}" for s in sides) + f"{'SI [%]':>9s}"]
    for key, label, scale in GAIT_ROWS:
        row = gait.get(key, {})
        lines.append(f"  {label:34s}" + "".join(" " + f(row.get(s, math.nan) * scale) for s in sides)
                     + f"{f(row.get('si_pct', math.nan), 9, 1)}")
    st = gait.get("stumbles", {})
    strides = gait.get("strides", {})
    lines.append(f"  {'stumbles (swing-foot contacts)':34s}" + "".join(" " + f(st.get(s, math.nan), 10, 1) for s in sides)
                 + "   (strides: " + ", ".join(f"{s} {f(strides.get(s, math.nan), 0, 1)}" for s in sides) + ")")
    grf = gait.get("grf")
    if grf:
        for key, label in (("peak_normal_force_N", "peak normal force [N]"),
                           ("braking_impulse_Ns", "braking impulse [N s]"),
                           ("propulsive_impulse_Ns", "propulsive impulse [N s]")):
            row = grf.get(key, {})
            lines.append(f"  {label:34s}" + "".join(" " + f(row.get(s, math.nan)) for s in sides)
                         + f"{f(row.get('si_pct', math.nan), 9, 1)}")
    hl = gait.get("human_likeness")
    if hl:
        lines.append(f"  {'human likeness':40s}{'value':>11s}{'low':>11s}{'high':>11s}  inside")
        for key, r in hl.items():
            if isinstance(r, dict) and "inside" in r:
                mark = {True: "yes", False: "NO", None: "-"}.get(r["inside"], "-")
                lines.append(f"  {key:40s} {f(r['value'])} {f(r['low'])} {f(r['high'])}  {mark}")
        gps = hl.get("gait_profile_score_sagittal_deg")
        if gps:
            lines.append(f"  {'sagittal Gait Profile Score [deg]':40s}"
                         + "".join(" " + f(gps.get(s, math.nan)) for s in sides))
            curves = hl.get("curves", {})
            keys = list(next(iter(curves.values()), {}))
            lines.append(f"  {'curve inside the ±2 SD band [% of cycle]':40s}" + "".join(f"{s:>11s}" for s in sides))
            for k in keys:
                lines.append(f"    {k:38s}" + "".join(" " + f(curves.get(s, {}).get(k, {}).get('inside_band_pct',
                                                                                           math.nan), 10, 0)
                                                       for s in sides))
    return "\n".join(lines)


def cell(x: Any, width: int, precision: int) -> str:
    """A table cell of a number, right-aligned; '-' where there is none (NaN, None)."""
    if isinstance(x, (int, float)) and math.isfinite(x):
        return f"{x:{width}.{precision}f}"
    return f"{'-':>{width}}"


def format_table(rows: dict[str, dict[str, Any]]) -> str:
    """The evaluation table, one row per controller ('-' where a measure has no value:
    a CoT without distance, an asymmetry without steps)."""
    head = f"{'controller':34s} {'fall %':>7} {'steps':>7} {'dist [m]':>9} {'speed':>7} {'CoT mech':>9} " \
           f"{'hydr [J]':>9} {'t-asym %':>9} {'scuff/st':>9}"
    lines = [head, "-" * len(head)]
    for name, r in rows.items():
        s = r["summary"]
        lines.append(f"{name[:34]:34s} {cell(100 * s['fall_rate'], 7, 1)} {cell(s['steps_mean'], 7, 1)} "
                     f"{cell(s['distance_m_mean'], 9, 2)} {cell(s['speed_m_s_mean'], 7, 3)} "
                     f"{cell(s['cot_mech_mean'], 9, 4)} {cell(s['hydraulic_J_mean'], 9, 2)} "
                     f"{cell(s['step_time_asymmetry_pct_mean'], 9, 2)} {cell(s.get('scuffs_per_step_mean'), 9, 2)}")
    return "\n".join(lines)


def json_safe(data: Any) -> Any:
    """``data`` with every non-finite float replaced by None: strict JSON, which has no NaN."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: json_safe(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [json_safe(v) for v in data]
    return data
