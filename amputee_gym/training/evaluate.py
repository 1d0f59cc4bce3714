"""Evaluate a trained run or a baseline on fixed seeds, with one table for all.

    python train/evaluate.py POLICY_RUN_OR_BASELINE [--episodes N] [--rerun FILE] [--config CFG]
                             [--action-noise SIGMA] [--seconds S] [--slope DEG] [--plots DIR]
    python train/evaluate.py SWEEP_DIR [--episodes N] [--model best|last] [--reps R]
    python train/evaluate.py POLICY_RUN_OR_BASELINE --battery NAME [--condition C] [--battery-seed S]

``amputee-gym evaluate`` is the same command. A target is a shipped policy's name
(``amputee_gym/policies/NAME``, :mod:`amputee_gym.policies`), a run folder of
``train/ppo.py``, a sweep folder of ``train/sweep.py``, or a baseline.

Baselines: ``scripted`` (the scripted person of ``amputee_gym/control/simbicon.py`` walking
``AmputeeWalkTrunk-v1`` in ``body_pd`` mode at ``--speed`` m/s, default 1.1, with its
committed gains; ``--push J`` adds the env's push of J N·s, ``--push-direction``
forward, backward or random; ``--slope`` walks it on a slope rising from x = 0.3 m),
``reflex`` (the reflex person of ``amputee_gym/control/reflex.py`` walking the muscle
walker from its walking start at ``--speed``, with the gains and the hydraulic setting of
``--gains FILE``, default ``configs/reflex/amputee_1.1_robust.json``; ``--slope`` rises after 6 m
of level ground, ``--push`` as for ``scripted``), ``passive`` (zero torque, nominal damping), ``best_fixed_damping`` (the
best constant damping of a grid, chosen on the same seeds), ``pd_hip`` (a scripted PD
hip swing), ``powered_gait`` (the periodic hip-torque gait of
``amputee_gym/gaits/amputee_walker_powered.json``, or ``--gait FILE``, played open loop;
each episode starts from the gait's own section state with the env's reset noise, or
with ``--gait-start env`` from the env's start, as every other controller does). A baseline runs in the env of ``--config`` (default: hip_level's env with
the action mode it needs). Seeds are 1000, 1001, … for every controller.
``--action-noise SIGMA`` adds N(0, SIGMA²) to every action (normalised units), a
robustness probe: how much disturbance a gait takes before it falls. ``--seconds S``
sets each episode's horizon (default 20 s: 1000 control steps of 0.02 s). ``--slope
DEG`` walks every controller on that slope instead of its config's.

Besides the table, each controller gets the gait lab's table (the means over the
episodes of ``info["gait"]``: docs/gait_measures.md), also in the JSON; on the trunk
walker it ends with the human-likeness section, each measure against its published
reference, and the joints' curves against the able-bodied band. ``--plots DIR``
writes the first episode's gait-cycle picture, ``DIR/gait_cycle.png`` (thigh and knee
angles over the gait cycle, intact and prosthetic side by side, mean ± SD over its
strides, over the speed-matched able-bodied band), and its curves,
``DIR/gait_cycle.json``; on the trunk walker also its clinical sheet,
``DIR/gait_sheet.png`` (angles, moments and powers of hip, knee and ankle, and the
forces); ``--rerun FILE`` has the same curves in its "gait lab" tab.

``--battery NAME`` judges a controller of ``AmputeeWalkTrunk-v1`` on a committed battery of
conditions (``configs/battery/NAME.yaml``, :mod:`amputee_gym.battery`): falls with Wilson
intervals, speed, step-time symmetry, toe clearance and positive work per metre, per
condition. Targets: ``scripted`` (the person at the prosthesis's nominal damping),
``fixed_damping`` with ``--damping CF,CE`` [N·s/m], ``best_fixed_damping`` (the
fewest falls over the battery on a ``--grid N`` × N grid up to the device's cap), a
run folder of ``AmputeeWalkTrunk-v1`` (its policy with what it observes: the battery sets
the terrain, pushes and randomisation), and a sweep folder (every finished trial, then
per grid point rliable's IQM and 95 % interval over its seeds of the fall rate, over the
whole battery and per condition; ``SWEEP/battery-NAME.json``). Each condition has its own seeds (the battery's),
``--episodes`` fewer of them for a quick look. ``--battery-seed S`` runs the same
conditions on other seeds (condition k's from S + 1000 k), under the name ``NAME-seedS``:
for a controller that was chosen on the battery's own seeds, judged on draws it was not
chosen on.

``--model`` picks a run's model: ``best`` (the best checkpoint of its training-time
evaluations), ``last`` (model.zip), or ``selected`` (the checkpoint that
``train/select_model.py`` chose on held-out seeds).

A sweep folder of ``train/sweep.py`` evaluates every finished trial on the same seeds
and reports, per grid point, rliable's IQM and 95 % stratified-bootstrap interval of
the fall rate, speed and cost of transport over its seeds, with rliable's performance
profiles and learning curves (``train/aggregate.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")

import numpy as np

from amputee_gym.env import AmputeeWalkEnv, is_trunk
from amputee_gym.evaluation import json_safe
from amputee_gym.evaluation import (
    evaluate,
    fixed_damping_policy,
    format_gait_table,
    format_table,
    passive_policy,
    pd_hip_policy,
    powered_gait_policy,
    scripted_policy,
)
from amputee_gym.finite import is_number
from amputee_gym.walkers.powered import load_gait
from amputee_gym.training.runs import (  # noqa: F401  (the run-folder API, named here too)
    CHECKOUT,
    SEED0,
    _read_config,
    _record,
    evaluate_run,
    evaluation_env_kwargs,
    gait_plots,
    horizon_steps,
    check_model_file,
    load_normalization,
    make_env,
    reference_config,
    run_model_path,
    run_policy,
    sb3_policy,
    statistics_path,
)

_finite = json_safe
BASELINES = ("passive", "best_fixed_damping", "pd_hip", "powered_gait", "scripted", "reflex")
#: the reflex baseline's gains file by default: the amputee's set at 1.1 m/s after the robustness stage
REFLEX_GAINS = Path(__file__).resolve().parents[2] / "configs" / "reflex" / "amputee_1.1_robust.json"
#: the periodic powered gait the ``powered_gait`` baseline plays (scripts/powered_gait.py)
POWERED_GAIT = Path(__file__).resolve().parents[1] / "gaits" / "amputee_walker_powered.json"


def scripted_env_kwargs(speed_m_s: float, slope_deg: float | None = None, push_Ns: float | None = None,
                        push_direction: str = "random") -> dict:
    """The ``AmputeeWalkTrunk-v1`` arguments the ``scripted`` baseline walks in: ``body_pd``
    mode, the commanded speed [m/s], a slope [deg] rising from x = 0.3 m, a push [N·s]."""
    from amputee_gym.model.terrain import Terrain

    kw: dict = {"action_mode": "body_pd", "target_speed_m_s": float(speed_m_s)}
    if slope_deg:
        kw["terrain"] = Terrain.slope(np.radians(slope_deg), flat_until_m=0.3)
    if push_Ns is not None:
        kw["push"] = {"impulse_Ns": float(push_Ns), "direction": push_direction}
    return kw


def reflex_gains_file(path: str | Path) -> dict:
    """An amputee's gains file of ``experiments/tune_reflex.py`` (a ``configs/reflex/*.json``
    or a ``best.json``): its ``gains``, checked, and its hydraulic's ``damping_action``."""
    from amputee_gym.control.reflex import ReflexGains

    try:
        entry = json.loads(Path(path).read_text())
        ReflexGains.check_mapping(entry["gains"])
        act = [float(v) for v in entry["damping_action"]]
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
        raise SystemExit(f"--gains {path}: not an amputee's gains file with gains and damping_action "
                         f"(configs/reflex/amputee_*.json) ({exc})") from None
    if entry.get("body", "amputee") != "amputee" or len(act) != 2 or not all(-1.0 <= v <= 1.0 for v in act):
        raise SystemExit(f"--gains {path}: the reflex baseline walks the amputee; give an amputee's gains file, "
                         "whose damping_action is two numbers in [-1, 1]")
    speed = entry.get("speed_m_s")
    if speed is not None and not (is_number(speed) and 0.8 <= float(speed) <= 1.3):
        raise SystemExit(f"--gains {path}: its speed_m_s {speed!r} is not a walking start's speed (0.8-1.3 m/s)")
    return {"gains": dict(entry["gains"]), "damping_action": act, "speed_m_s": speed}


def reflex_env_kwargs(gains: dict, speed_m_s: float, slope_deg: float | None = None, push_Ns: float | None = None,
                      push_direction: str = "random") -> dict:
    """The ``AmputeeWalkTrunk-v1`` arguments the ``reflex`` baseline walks in: the muscle
    walker in ``damping`` mode, the reflex person with ``gains`` from its walking start at
    ``speed_m_s`` [m/s], a slope [deg] rising after the 6 m of level ground the walking start
    needs, a push [N·s]."""
    from amputee_gym.model.terrain import Terrain

    kw: dict = {"model": "amputee_walker_muscle", "action_mode": "damping", "person": "reflex", "start": "walking",
                "reflex_gains": gains, "target_speed_m_s": float(speed_m_s)}
    if slope_deg:
        kw["terrain"] = Terrain.slope(np.radians(slope_deg), flat_until_m=6.0)
    if push_Ns is not None:
        kw["push"] = {"impulse_Ns": float(push_Ns), "direction": push_direction}
    return kw


def constant_action_policy(action: list[float], name: str):
    """The same action every step (the reflex baseline's hydraulic setting)."""
    a = np.asarray(action, dtype=np.float32)

    def policy(obs: np.ndarray, env) -> np.ndarray:
        return a

    policy.__name__ = name
    return policy


def best_fixed_damping(env_kwargs: dict, seeds: list[int], grid: int = 4, action_noise: float = 0.0,
                       max_steps: int = 1000):
    """The constant damping of a grid that walks longest (then cheapest) on ``seeds``,
    under the same ``action_noise`` and horizon (``max_steps`` control steps) as the
    evaluation."""
    env = AmputeeWalkEnv(**env_kwargs)
    lo, hi = env.damping_bounds
    values = np.geomspace(max(lo, 10.0), hi, grid)
    best = None
    for cf in values:
        for ce in values:
            r = evaluate(env, fixed_damping_policy(cf, ce), seeds, max_steps=max_steps, action_noise=action_noise)
            key = (r["summary"]["steps_mean"], -r["summary"]["hydraulic_J_mean"])
            if best is None or key > best[0]:
                best = (key, cf, ce, r)
    return best[1], best[2], best[3]


BATTERY_TARGETS = ("scripted", "fixed_damping", "best_fixed_damping")


def shipped_policies() -> list[str]:
    """The names of the shipped policies (:mod:`amputee_gym.policies`)."""
    from amputee_gym.policies import available

    return available()


def resolve_target(target: str) -> str:
    """The folder of a shipped policy named ``target`` where no file or folder of that
    name is here; any other target as given."""
    if target in BASELINES or target in BATTERY_TARGETS or Path(target).exists() or target not in shipped_policies():
        return target
    from amputee_gym.policies import shipped_path

    return str(shipped_path(target))


def battery_command(args) -> int:
    """``--battery NAME TARGET``: the target's rows on every condition of the battery."""
    from amputee_gym.battery import best_fixed_damping as battery_best
    from amputee_gym.battery import format_battery, load_battery, pooled, run_battery
    from amputee_gym.evaluation import fixed_damping_policy

    try:
        battery = load_battery(args.battery)
        if args.battery_seed is not None:
            battery = battery.with_seed(args.battery_seed)
    except ValueError as e:
        raise SystemExit(f"--battery-seed: {e}" if args.battery_seed is not None and "battery seed" in str(e)
                         else str(e)) from None
    for flag, value in (("--rerun", args.rerun), ("--config", args.config), ("--plots", args.plots),
                        ("--slope", args.slope), ("--push", args.push), ("--start-noise", args.start_noise),
                        ("--speed", args.speed), ("--gains", args.gains)):
        if value is not None:
            raise SystemExit(f"{flag}: not with --battery (the battery sets every condition)")
    for flag, value, default in (("--action-noise", args.action_noise, 0.0), ("--seconds", args.seconds, 20.0),
                                 ("--push-direction", args.push_direction, "random"),
                                 ("--gait-start", args.gait_start, "cycle")):
        if value != default:
            raise SystemExit(f"{flag}: not with --battery (the battery sets every condition and its horizon)")
    from amputee_gym.training.aggregate import battery_sweep, is_sweep

    run = None
    sweep = args.target not in BATTERY_TARGETS and is_sweep(Path(args.target))
    if sweep:
        if args.condition is not None:
            raise SystemExit("--condition: a sweep is judged on the whole battery")
    elif args.target not in BATTERY_TARGETS:
        if args.target in BASELINES or not Path(args.target).is_dir():
            raise SystemExit(f"--battery {args.battery}: the target must be a run folder of AmputeeWalkTrunk-v1 or "
                             f"one of {BATTERY_TARGETS} (the battery walks AmputeeWalkTrunk-v1; {args.target!r} "
                             "is not a controller of it)")
        run = Path(args.target)
        model_path = run_model_path(run, args.model, BATTERY_TARGETS)
        run_kwargs = evaluation_env_kwargs(run / "config.yaml")
        if not is_trunk(run_kwargs):
            raise SystemExit(f"--battery {args.battery}: {run} trained on {run_kwargs.get('id', 'AmputeeWalk-v1')}; "
                             "a battery walks AmputeeWalkTrunk-v1")
    episodes = args.episodes  # None: the battery's own count
    if episodes is not None and not 1 <= episodes <= battery.episodes:
        raise SystemExit(f"--episodes {episodes}: give 1 to {battery.episodes} (the battery's own count, its "
                         "default)")
    conditions = args.condition
    bad = [c for c in conditions or () if c not in battery.conditions]
    if bad:
        raise SystemExit(f"--condition {bad[0]}: not in battery {battery.name}; conditions: {list(battery.conditions)}")
    say = lambda msg: print(msg, flush=True)  # noqa: E731
    if sweep:
        if args.reps < 100:
            raise SystemExit(f"--reps {args.reps}: give at least 100 bootstrap resamples")
        agg = battery_sweep(Path(args.target), battery, args.model, episodes, args.reps, say)
        if args.json:
            Path(args.json).write_text(json.dumps(json_safe(agg), indent=2, allow_nan=False))
        return 0
    out: dict = {"battery": battery.name, "target": args.target}
    if run is not None:
        run_kwargs, policy = run_policy(run, model_path)
        rows = run_battery(battery, policy, run_kwargs.get("action_mode", "body"), conditions, episodes, say,
                           controller=run_kwargs)
        title = {"best": f"{run.name}, best checkpoint", "selected": f"{run.name}, selected checkpoint"}.get(
            model_path.parent.name, f"{run.name}, last model")
        out.update(run=str(run), model=str(model_path.relative_to(run)))
    elif args.target == "scripted":
        rows = run_battery(battery, scripted_policy(), "body_pd", conditions, episodes, say)
        title = "scripted person, nominal damping"
    elif args.target == "fixed_damping":
        try:
            cf, ce = (float(v) for v in (args.damping or "").split(","))
        except ValueError:
            raise SystemExit(f"--damping {args.damping!r}: give c_flex,c_ext in N s/m, e.g. --damping 200,800") from None
        lo, hi = tuple(battery.env.get("damping_bounds", (0.0, 3000.0)))
        if not (lo <= cf <= hi and lo <= ce <= hi):
            raise SystemExit(f"--damping {cf:g},{ce:g}: each must lie in the device's range [{lo:g}, {hi:g}] N s/m")
        rows = run_battery(battery, fixed_damping_policy(cf, ce), "damping", conditions, episodes, say)
        title = f"fixed_damping({cf:g}, {ce:g})"
        out.update(c_flex=cf, c_ext=ce)
    else:
        if conditions is not None:
            raise SystemExit("--condition: best_fixed_damping is chosen over the whole battery")
        try:
            best = battery_best(battery, args.grid, episodes, say)
        except ValueError as e:
            raise SystemExit(str(e)) from None
        rows = best.pop("conditions")
        title = (f"best fixed damping ({best['c_flex']:g}, {best['c_ext']:g}) N s/m of a {args.grid}x{args.grid} grid"
                 + (" - on the device's cap" if best["on_cap"] else ""))
        out.update(best)
    out["conditions"] = rows
    out["all"] = pooled(rows)
    print()
    print(format_battery(f"battery {battery.name}: {title}", rows))
    if args.json:
        Path(args.json).write_text(json.dumps(json_safe(out), indent=2, allow_nan=False))
    return 0


#: the most episodes per controller and the longest episode [s] an evaluation runs
MAX_EPISODES, MAX_SECONDS = 10_000, 3600.0


def check_output_file(flag: str, path: str) -> None:
    """Refuse, before any episode runs, an output file that could not be written: its
    folder missing or not writable, the path a folder, or a path that exists and is not a
    regular file (``/dev/full`` takes the file and fails on the write, after the work)."""
    from amputee_gym.outputs import run_file_problem

    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise SystemExit(f"{flag} {path}: a folder; give a file name")
    if p.exists() and not p.is_file():
        raise SystemExit(f"{flag} {path}: not a regular file (a device, a pipe or a socket); give a file name")
    problem = run_file_problem(p)
    if problem:
        raise SystemExit(f"{flag} {path}: {problem}")
    if not folder.is_dir():
        raise SystemExit(f"{flag} {path}: the folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK):
        raise SystemExit(f"{flag} {path}: the folder {folder} is not writable")


def main(argv: list[str] | None = None, prog: str | None = None) -> int:
    ap = argparse.ArgumentParser(prog=prog, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("target", help=f"a shipped policy's name ({', '.join(shipped_policies())}), a run directory, a "
                    f"sweep directory, or a baseline: one of {BASELINES}, or with --battery one of {BATTERY_TARGETS}")
    ap.add_argument("--episodes", type=int, default=None,
                    help="episodes per controller (default 20), or per battery condition (default the battery's)")
    ap.add_argument("--rerun", default=None, help="write a Rerun recording of the first episode (without "
                    "--action-noise)")
    ap.add_argument("--config", default=None, help="training config whose env a baseline runs in")
    ap.add_argument("--json", default=None, help="write the results as JSON")
    ap.add_argument("--gait", default=str(POWERED_GAIT), help="the powered_gait baseline's gait (a JSON from "
                    "scripts/powered_gait.py)")
    ap.add_argument("--gait-start", choices=("cycle", "env"), default="cycle",
                    help="where the powered_gait baseline's episodes start: the gait's section state (with the "
                         "env's reset noise; default) or the env's own start")
    ap.add_argument("--model", choices=("best", "last", "selected"), default="best",
                    help="a run's best model by its evaluations during training (best/best_model.zip, the one "
                         "final_eval.json reports), its last (model.zip), or the one train/select_model.py chose "
                         "on held-out seeds (selected/model.zip); default best")
    ap.add_argument("--action-noise", type=float, default=0.0, metavar="SIGMA",
                    help="standard deviation of Gaussian noise added to every action, in the action's normalised "
                         "units [-1, 1] (0.1 = 6 N m of hip torque at a 60 N m limit); default 0")
    ap.add_argument("--start-noise", type=float, default=None, metavar="RAD",
                    help="the env's reset_noise_scale for every episode [rad, rad/s] instead of its config's: the "
                         "start's uniform noise on angles and rates, a robustness probe; in [0, 0.5]")
    ap.add_argument("--seconds", type=float, default=20.0, metavar="S",
                    help="horizon of each episode in seconds of simulated time; default 20")
    ap.add_argument("--slope", type=float, default=None, metavar="DEG",
                    help="walk on this slope [deg, within ±10] instead of the config's (e.g. 2.25 for the passive "
                         "gait's own slope)")
    ap.add_argument("--plots", default=None, metavar="DIR",
                    help="write the first episode's gait-cycle picture and curves (and the trunk walker's sheet): "
                         "DIR/gait_cycle.png, "
                         "DIR/gait_cycle.json (the folder is created)")
    ap.add_argument("--speed", type=float, default=None, metavar="V",
                    help="the scripted baseline's commanded speed, or the reflex baseline's walking start's [m/s] "
                         "(target_speed_m_s); default 1.1, or the reflex gains file's speed")
    ap.add_argument("--push", type=float, default=None, metavar="J",
                    help="the scripted or reflex baseline's push [N·s] (the trunk env's push argument)")
    ap.add_argument("--gains", default=None, metavar="FILE",
                    help="the reflex baseline's gains file (default configs/reflex/amputee_1.1_robust.json)")
    ap.add_argument("--push-direction", choices=("forward", "backward", "random"), default="random",
                    help="the push's direction; default random (drawn per episode)")
    ap.add_argument("--battery", default=None, metavar="NAME",
                    help="judge the target on the committed battery configs/battery/NAME.yaml (AmputeeWalkTrunk-v1)")
    ap.add_argument("--damping", default=None, metavar="CF,CE",
                    help="the fixed_damping target's c_flex and c_ext [N s/m] (with --battery)")
    ap.add_argument("--grid", type=int, default=4,
                    help="values per direction of best_fixed_damping's grid on a battery; default 4")
    ap.add_argument("--condition", action="append", default=None, metavar="NAME",
                    help="only this battery condition (repeatable)")
    ap.add_argument("--battery-seed", type=int, default=None, metavar="S",
                    help="the battery's conditions on other seeds (condition k's from S + 1000 k), for a "
                         "controller chosen on the battery's own; results named NAME-seedS")
    ap.add_argument("--reps", type=int, default=50_000,
                    help="a sweep's bootstrap resamples for each interval (rliable's default 50000)")
    args = ap.parse_args(argv)
    args.target = resolve_target(args.target)
    if args.json is not None:
        check_output_file("--json", args.json)
    if args.rerun is not None:
        check_output_file("--rerun", args.rerun)
    if args.battery is not None:
        return battery_command(args)
    if args.episodes is None:
        args.episodes = 20
    if args.damping is not None or args.condition is not None or args.battery_seed is not None:
        raise SystemExit("--damping, --condition and --battery-seed are for a battery: give --battery NAME")
    if args.gains is not None and args.target != "reflex":
        raise SystemExit(f"--gains: the reflex baseline's gains file; {args.target!r} takes none")
    if args.reps < 100:
        raise SystemExit(f"--reps {args.reps}: give at least 100 bootstrap resamples")
    if not 1 <= args.episodes <= MAX_EPISODES:
        raise SystemExit(f"--episodes {args.episodes}: give a number of episodes in [1, {MAX_EPISODES}]")
    if not (np.isfinite(args.action_noise) and args.action_noise >= 0):
        raise SystemExit(f"--action-noise {args.action_noise}: give a finite standard deviation >= 0")
    if not (np.isfinite(args.seconds) and 0.02 <= args.seconds <= MAX_SECONDS):
        raise SystemExit(f"--seconds {args.seconds:g}: give a horizon in [0.02, {MAX_SECONDS:g}] s (at least one "
                         "control step)")
    if args.slope is not None and not (np.isfinite(args.slope) and -10 <= args.slope <= 10):
        raise SystemExit(f"--slope {args.slope}: give a slope in degrees within [-10, 10]")
    if args.start_noise is not None and not (np.isfinite(args.start_noise) and 0.0 <= args.start_noise <= 0.5):
        raise SystemExit(f"--start-noise {args.start_noise}: give a noise scale in [0, 0.5] rad, rad/s")
    if args.plots is not None:
        from amputee_gym.outputs import check_output_dir
        from amputee_gym.model.model import ModelError

        try:
            check_output_dir(args.plots, "--plots")
        except ModelError as e:
            raise SystemExit(str(e)) from None
    seeds = list(range(SEED0, SEED0 + args.episodes))
    from amputee_gym.training.aggregate import evaluate_sweep, is_sweep

    if args.target not in BASELINES and is_sweep(Path(args.target)):
        for flag, value in (("--rerun", args.rerun), ("--config", args.config), ("--plots", args.plots),
                            ("--slope", args.slope)):
            if value is not None and value is not False:
                raise SystemExit(f"{flag}: not for a sweep ({args.target}); give one trial's folder instead")
        agg = evaluate_sweep(Path(args.target), episodes=args.episodes, model=args.model, seconds=args.seconds,
                             action_noise=args.action_noise, reps=args.reps, start_noise=args.start_noise)
        if args.json:
            Path(args.json).write_text(json.dumps(_finite(agg), indent=2, allow_nan=False))  # strict: NaN is null
        return 0
    if args.target == "scripted":
        if args.config is not None:
            raise SystemExit("--config: the scripted baseline walks AmputeeWalkTrunk-v1 (--speed, --slope, --push)")
        if args.speed is None:
            args.speed = 1.1
        if not (np.isfinite(args.speed) and 0 < args.speed <= 5):
            raise SystemExit(f"--speed {args.speed}: give a commanded speed in (0, 5] m/s")
        if args.push is not None and not (np.isfinite(args.push) and 0 <= args.push <= 500):
            raise SystemExit(f"--push {args.push}: give an impulse in [0, 500] N·s")
        kw = scripted_env_kwargs(args.speed, args.slope, args.push, args.push_direction)
        if args.start_noise is not None:
            kw["reset_noise_scale"] = args.start_noise
        n = horizon_steps(kw, args.seconds)
        env, policy = make_env(kw, trunk=True), scripted_policy()
        name = f"scripted {args.speed:g} m/s" + (f", push {args.push:g} N·s {args.push_direction}"
                                                 if args.push is not None else "")
        res = evaluate(env, policy, seeds, max_steps=n, action_noise=args.action_noise, kinetics=True)
        if args.rerun:
            _record(kw, policy, seeds[0], args.rerun, n, trunk=True)
        if args.plots:
            gait_plots(kw, policy, seeds[0], args.plots, n, None, name, trunk=True)
    elif args.target == "reflex":
        if args.config is not None:
            raise SystemExit("--config: the reflex baseline walks AmputeeWalkTrunk-v1's muscle walker (--gains, "
                             "--speed, --slope, --push)")
        entry = reflex_gains_file(args.gains or REFLEX_GAINS)
        speed = args.speed if args.speed is not None else float(entry["speed_m_s"] or 1.1)
        if not (np.isfinite(speed) and 0.8 <= speed <= 1.3):
            raise SystemExit(f"--speed {speed:g}: the reflex baseline starts from the scripted person's walking at "
                             "this speed; give 0.8-1.3 m/s")
        if args.push is not None and not (np.isfinite(args.push) and 0 <= args.push <= 500):
            raise SystemExit(f"--push {args.push}: give an impulse in [0, 500] N·s")
        kw = reflex_env_kwargs(entry["gains"], speed, args.slope, args.push, args.push_direction)
        if args.start_noise is not None:
            raise SystemExit("--start-noise: the reflex baseline starts from the scripted person's walking state, "
                             "which has none of its own")
        n = horizon_steps(kw, args.seconds)
        env = make_env(kw, trunk=True)
        name = f"reflex person ({Path(args.gains or REFLEX_GAINS).name}), walking start at {speed:g} m/s" + (
            f", push {args.push:g} N·s {args.push_direction}" if args.push is not None else "")
        policy = constant_action_policy(entry["damping_action"], name)
        res = evaluate(env, policy, seeds, max_steps=n, action_noise=args.action_noise, kinetics=True)
        if args.rerun:
            _record(kw, policy, seeds[0], args.rerun, n, trunk=True)
        if args.plots:
            gait_plots(kw, policy, seeds[0], args.plots, n, None, name, trunk=True)
    elif args.target in BASELINES:
        modes = {"passive": None, "pd_hip": "hip", "best_fixed_damping": "damping", "powered_gait": "hip"}
        kw = evaluation_env_kwargs(args.config, modes[args.target])
        if kw.pop("id", "AmputeeWalk-v1") != "AmputeeWalk-v1":
            raise SystemExit(f"--config {args.config}: its env is AmputeeWalkTrunk-v1, and the baseline "
                             f"{args.target!r} walks AmputeeWalk-v1; the trunk walker's baselines are 'scripted' "
                             "and the battery's (--battery NAME)")
        if args.slope is not None:
            kw["slope_deg"] = args.slope
        if args.start_noise is not None:
            kw["reset_noise_scale"] = args.start_noise
        try:
            n = horizon_steps(kw, args.seconds)
        except ValueError as e:
            raise SystemExit(f"--seconds: {e}") from None
        reset_options, env = None, AmputeeWalkEnv(**kw)
        if args.target == "passive":
            policy, name = passive_policy, "passive"
        elif args.target == "pd_hip":
            policy = pd_hip_policy()
            name = policy.__name__
        elif args.target == "powered_gait":
            try:
                start, profile, _ = load_gait(env.sim, args.gait)
            except (OSError, ValueError, KeyError) as e:
                raise SystemExit(f"--gait {args.gait}: not a gait from scripts/powered_gait.py ({e})") from None
            name = f"powered_gait ({args.gait_start} start)"
            policy = powered_gait_policy(profile, name)
            if args.gait_start == "cycle":
                reset_options = {"state": start}
        else:
            cf, ce, _ = best_fixed_damping(kw, seeds, action_noise=args.action_noise, max_steps=n)
            policy = fixed_damping_policy(cf, ce)
            name = policy.__name__
        res = evaluate(env, policy, seeds, max_steps=n, action_noise=args.action_noise, reset_options=reset_options,
                       kinetics=True)
        if args.rerun:
            _record(kw, policy, seeds[0], args.rerun, n, reset_options)
        if args.plots:
            gait_plots(kw, policy, seeds[0], args.plots, n, reset_options, name)
    else:
        run = Path(args.target)
        model_path = run_model_path(run, args.model, (*shipped_policies(), *BASELINES))
        try:
            horizon_steps(evaluation_env_kwargs(run / "config.yaml"), args.seconds)
        except ValueError as e:
            raise SystemExit(f"--seconds: {e}") from None
        name = {"best": f"{run.name} (best)", "selected": f"{run.name} (selected)"}.get(model_path.parent.name, run.name)
        res = evaluate_run(run, args.episodes, args.rerun, model_path=model_path, action_noise=args.action_noise,
                           seconds=args.seconds, slope_deg=args.slope, plots=args.plots, name=name, kinetics=True,
                           start_noise=args.start_noise)
    if args.action_noise > 0:
        name = f"{name}, noise {args.action_noise:g}"
    if args.start_noise is not None:
        name = f"{name}, start noise {args.start_noise:g}"
    print(format_table({name: res}))
    print(f"seeds {seeds[0]}-{seeds[-1]}, horizon {args.seconds:g} s per episode"
          + (f", gait {args.gait}" if args.target == "powered_gait" else "")
          + (f", slope {args.slope:g} deg" if args.slope is not None else ""))
    print()
    print(format_gait_table(f"{name} (means over {args.episodes} episodes)", res["summary"]["gait"]))
    if args.plots:
        written = sorted(p.name for p in Path(args.plots).glob("gait_*"))
        print(f"wrote {', '.join(written)} in {args.plots}")
    if args.json:
        Path(args.json).write_text(json.dumps(_finite(res), indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
