"""A training run as a policy: its model, its normalisation, its evaluation env.

A run folder (``train/ppo.py --out RUN``) holds ``config.yaml``, ``model.zip`` (and
``best/``, ``selected/``) and ``vecnormalize.json``. :func:`run_policy` turns it into
``(env_kwargs, policy)``, the policy composed as in training (held from heel strike to
heel strike, through the swing controller, where the config says so);
:func:`evaluate_run` evaluates it on the fixed seeds. Files that are missing, cut short
or not what they should be end the program with one line naming them. Nothing in a
run or policy folder is unpickled (:mod:`.policy_files`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from amputee_gym.evaluation import evaluate, json_safe, run_episode
from amputee_gym.training.policy_files import STATISTICS_NAME, Statistics, load_policy, read_statistics

#: the first evaluation seed (held out: training draws its own)
SEED0 = 1000
#: the checkout this package was installed from (editable), where configs/ lies
CHECKOUT = Path(__file__).resolve().parents[2]


def reference_config(name: str) -> Path:
    """The reference training config ``configs/train/NAME.yaml`` of the checkout; an
    installed wheel has none, and then this says so in one line."""
    path = CHECKOUT / "configs" / "train" / f"{name}.yaml"
    if not path.is_file():
        raise SystemExit(f"{path}: the reference training configs are in the repository's configs/train/, not in "
                         "the installed package; run from a checkout, or give --config FILE")
    return path


def _read_config(path: str | Path) -> dict:
    """A training config's fields, its ``base:`` chain merged in as train/ppo.py does; a
    file that cannot be read ends the program with one line naming it."""
    from amputee_gym.training.run_config import read_config

    cfg = read_config(path)
    for key in ("env", "eval_env"):
        if not isinstance(cfg.get(key) or {}, dict):
            raise SystemExit(f"{path}: {key} = {cfg[key]!r} must be a mapping of env arguments")
    return cfg


def evaluation_env_kwargs(config: str | Path | None, action_mode: str | None = None) -> dict:
    """The env arguments a run or baseline is evaluated with: the config's env with its
    eval_env replacements (default config: hip_level's), and ``action_mode`` if given."""
    from amputee_gym.env.config import check_env_arguments

    path = config or reference_config("hip_level")
    cfg = _read_config(path)
    kw = {**(cfg.get("env") or {}), **(cfg.get("eval_env") or {})}  # evaluation replacements, as train/ppo.py
    if "damping_bounds" in kw:
        kw["damping_bounds"] = tuple(kw["damping_bounds"])
    if action_mode:
        kw["action_mode"] = action_mode
    try:  # a run's config edited by hand, or another version's: one line naming the argument
        check_env_arguments(kw, where=f"{path}: env")
    except ValueError as e:
        raise SystemExit(str(e)) from None
    return kw


def make_env(env_kwargs: dict, trunk: bool = False):
    """``AmputeeWalkTrunk-v1`` (``trunk``, or ``id`` in ``env_kwargs``) or ``AmputeeWalk-v1``."""
    from amputee_gym.env import env_from_kwargs

    return env_from_kwargs({**env_kwargs, "id": "AmputeeWalkTrunk-v1"} if trunk else env_kwargs)


def _record(env_kwargs: dict, policy, seed: int, path: str, max_steps: int = 1000,
            reset_options: dict | None = None, trunk: bool = False) -> None:
    from amputee_gym.recording import RerunEpisodeRecorder

    out = Path(path)
    rec = RerunEpisodeRecorder(make_env(env_kwargs, trunk), out.parent, prefix=out.stem + "_tmp")
    obs, _ = rec.reset(seed=seed, options=reset_options)
    for _ in range(max_steps):
        obs, r, term, trunc, _ = rec.step(policy(obs, rec.unwrapped))
        if term or trunc:
            break
    rec.close()
    rec.paths[0].replace(out)


def gait_plots(env_kwargs: dict, policy, seed: int, directory: str | Path, max_steps: int = 1000,
               reset_options: dict | None = None, name: str = "", trunk: bool = False) -> list[Path]:
    """The gait-cycle picture and curves of the episode of ``seed``:
    ``directory/gait_cycle.png`` and ``directory/gait_cycle.json`` (``trunk``: in
    ``AmputeeWalkTrunk-v1``), and for the trunk walker its clinical sheet,
    ``directory/gait_sheet.png`` (:mod:`amputee_gym.gait_lab.sheet`). Returns the files."""
    from amputee_gym.gait_lab.plots import gait_cycle, gait_cycle_png

    env = make_env({**env_kwargs, "gait_samples": True}, trunk)
    run_episode(env, policy, seed, max_steps, 0.0, reset_options)
    report = env.gait_report()
    cycle = gait_cycle(env.gait, report["speed_m_s"])
    d = Path(directory)
    png = gait_cycle_png(cycle, d / "gait_cycle.png", title=f"{name}, seed {seed}" if name else f"seed {seed}")
    curves = {side: {angle: {"strides": len(cv.strides), "mean_deg": cv.mean.tolist(), "sd_deg": cv.sd.tolist(),
                             "toe_off_pct": cv.toe_off_pct} for angle, cv in per.items()}
              for side, per in cycle.curves.items()}
    bands = {k: {"speed_class": b.speed_class, "dimensionless_speed_range": list(b.dimensionless_speed),
                 "foot_off_pct": b.foot_off_pct, "pct": b.pct.tolist(), "mean_deg": b.mean.tolist(),
                 "sd_deg": b.sd.tolist(), "source": b.source} for k, b in cycle.bands.items()}
    joints = None
    if "human_likeness" in report:  # the trunk walker: its clinical sheet and its joints' curves
        from amputee_gym.gait_lab.sheet import joint_cycles, sheet_png

        jc = joint_cycles(env.gait, report, env.body_mass_kg)
        sheet = sheet_png(jc, d / "gait_sheet.png", title=f"{name}, seed {seed}" if name else f"seed {seed}")
        joints = {side: {k: {"strides": len(cv.strides), "mean": cv.mean.tolist(), "sd": cv.sd.tolist()}
                         for k, cv in per.items()} for side, per in jc.curves.items()}
    out = d / "gait_cycle.json"
    out.write_text(json.dumps(_finite({"controller": name, "seed": seed, "speed_m_s": cycle.speed_m_s,
                                       "dimensionless_speed": cycle.v_hat, "pct": cycle.curves and
                                       next(iter(next(iter(cycle.curves.values())).values())).pct.tolist(),
                                       "curves": curves, "normative": bands, "report": report,
                                       **({"joints": joints} if joints else {})}), indent=1))
    return [png, out] + ([sheet] if "human_likeness" in report else [])


_finite = json_safe


def check_model_file(path: Path) -> Path:
    """``path`` if it is a complete zip archive; a file that is missing or incomplete (an
    archive cut short) ends the program with one line naming it."""
    import zipfile

    path = Path(path)
    if not path.is_file():
        raise SystemExit(f"{path}: no such model file")
    try:
        with zipfile.ZipFile(path) as z:
            damaged = z.testzip()
    except zipfile.BadZipFile:
        raise SystemExit(f"{path}: incomplete model file (not a complete zip archive; a save cut short?); train "
                         "again, or resume the run from a checkpoint") from None
    if damaged is not None:
        raise SystemExit(f"{path}: incomplete model file (its member {damaged} is damaged); train again, or resume "
                         "the run from a checkpoint")
    return path


def load_normalization(path: Path) -> Statistics:
    """The VecNormalize statistics in ``path`` (JSON, :mod:`.policy_files`); a file cut
    short or not such statistics ends the program with one line naming it."""
    return read_statistics(path)


def statistics_path(run_dir: Path, model_path: Path) -> Path:
    """The VecNormalize statistics a run's model goes with: those saved beside it
    (best/ or selected/vecnormalize.json, the statistics it was evaluated with), else the
    run's last ones."""
    beside = Path(model_path).parent / STATISTICS_NAME
    return beside if beside.is_file() or beside.with_suffix(".pkl").is_file() else Path(run_dir) / STATISTICS_NAME


def sb3_policy(run_dir: Path, model_path: Path | None = None, norm_path: Path | None = None):
    """A policy function from a run directory's model and VecNormalize statistics
    (``norm_path``, else :func:`statistics_path`'s), its network rebuilt from the run's
    config and its weights read without unpickling anything (:mod:`.policy_files`)."""
    model_path = check_model_file(Path(model_path or run_dir / "model.zip"))
    stats = load_normalization(Path(norm_path) if norm_path is not None else statistics_path(run_dir, model_path))
    cfg = _read_config(Path(run_dir) / "config.yaml")
    net = load_policy(model_path, cfg.get("ppo") or {}, stats.obs_mean.shape[0])
    mean, var, clip, eps, norm_obs = stats.obs_mean, stats.obs_var, stats.clip_obs, stats.epsilon, stats.norm_obs

    def policy(obs, env):
        if np.shape(obs) != np.shape(mean):
            raise SystemExit(f"{model_path}: the policy observes {np.shape(mean)[0]} values, this env gives "
                             f"{np.shape(obs)[0]}; evaluate it in the env it was trained in (its observation, "
                             "target speed and sensing)")
        o = np.clip((obs - mean) / np.sqrt(var + eps), -clip, clip) if norm_obs else obs
        a, _ = net.predict(o.astype(np.float32), deterministic=True)
        return np.asarray(a, dtype=np.float32)

    return policy


def _through_swing_controller(policy):
    """A control-rate policy that turns ``policy``'s swing-controller parameters into the
    env's action, as HipSwingActions does in training."""
    from amputee_gym.env.step_decisions import SWING_PARAMS, swing_action
    from amputee_gym.env.swing import HipSwing

    seen: dict = {"env": None, "swing": None}

    def controlled(obs, env):
        if seen["env"] is not env:
            seen["env"], seen["swing"] = env, HipSwing(env)
        n_action = len(SWING_PARAMS) + env.action_space.shape[0] - 1
        return swing_action(policy(obs, env), obs, seen["swing"], n_action)

    controlled.__name__ = getattr(policy, "__name__", "policy")
    return controlled


def horizon_steps(env_kwargs: dict, seconds: float) -> int:
    """Control steps in ``seconds`` [s] at the env's ``control_dt`` (default 0.02 s)."""
    dt = float(env_kwargs.get("control_dt", 0.02))
    if not (np.isfinite(seconds) and seconds >= dt):
        raise ValueError(f"seconds={seconds!r}: give a horizon of at least one control step ({dt} s)")
    return int(round(seconds / dt))


def run_policy(run_dir: Path, model_path: Path | None = None, norm_path: Path | None = None):
    """``(env_kwargs, policy)`` of a run: its evaluation env and its policy composed as in
    training (held from heel strike to heel strike, through the swing controller)."""
    run_dir = Path(run_dir)
    env_kwargs = evaluation_env_kwargs(run_dir / "config.yaml")
    policy = sb3_policy(run_dir, model_path, norm_path)
    cfg = _read_config(run_dir / "config.yaml")
    if str(cfg.get("decision", "control")).startswith("heel_strike"):
        from amputee_gym.env.step_decisions import hold_until_heel_strike

        policy = hold_until_heel_strike(policy)  # as HeelStrikeDecisions held it in training
    if cfg.get("controller") == "hip_swing":
        policy = _through_swing_controller(policy)
    return env_kwargs, policy


def evaluate_run(run_dir: Path, episodes: int = 20, rerun: str | None = None, model_path: Path | None = None,
                 action_noise: float = 0.0, seconds: float = 20.0, slope_deg: float | None = None,
                 plots: str | None = None, name: str = "", kinetics: bool = False,
                 start_noise: float | None = None) -> dict:
    """A run's policy (as it was composed in training) on seeds 1000, 1001, …, for
    ``seconds`` [s] per episode, on its config's slope or ``slope_deg`` [deg], with its
    config's start noise or ``start_noise`` (the env's ``reset_noise_scale``);
    ``plots``: a folder for the first episode's gait-cycle picture (and the trunk
    walker's clinical sheet); ``kinetics``: the trunk walker's gait reports measure the
    joints' curves too."""
    env_kwargs, policy = run_policy(run_dir, model_path)
    if slope_deg is not None:
        if env_kwargs.get("id") == "AmputeeWalkTrunk-v1":
            raise SystemExit(f"--slope: {run_dir} walks AmputeeWalkTrunk-v1, whose ground is its terrain argument")
        env_kwargs["slope_deg"] = slope_deg
    if start_noise is not None:
        env_kwargs["reset_noise_scale"] = start_noise
    env = make_env(env_kwargs)
    n = horizon_steps(env_kwargs, seconds)
    res = evaluate(env, policy, list(range(SEED0, SEED0 + episodes)), max_steps=n, action_noise=action_noise,
                   kinetics=kinetics)
    if rerun:
        _record(env_kwargs, policy, SEED0, rerun, n)
    if plots:
        gait_plots(env_kwargs, policy, SEED0, plots, n, name=name)
    return res


def run_model_path(run: Path, model: str, targets: tuple[str, ...]) -> Path:
    """The model file of run folder ``run`` that ``--model`` names (``best``: the best
    checkpoint where the run kept one); a folder that is not a finished run ends the
    program naming what it lacks (``targets``: the named targets valid instead)."""
    run = Path(run)
    other = f" and not one of {targets}" if targets else ""
    if not run.is_dir():
        raise SystemExit(f"{run}: not a run directory{other}")
    if not (run / "model.zip").exists():
        if (run / "checkpoints").is_dir():
            raise SystemExit(f"{run}: no model.zip (training stopped before its end); finish it with "
                             f"python train/ppo.py --resume {run}")
        raise SystemExit(f"{run}: not a run directory (no model.zip){other}")
    if not (run / "config.yaml").is_file():
        raise SystemExit(f"{run}: no config.yaml; the run's env is unknown")
    if model == "selected":
        chosen = run / "selected" / "model.zip"
        if not chosen.is_file():
            raise SystemExit(f"{run}: no selected model; choose one on held-out seeds with "
                             f"python train/select_model.py {run}")
        return chosen
    best = run / "best" / "best_model.zip"
    return best if model == "best" and best.exists() else run / "model.zip"
