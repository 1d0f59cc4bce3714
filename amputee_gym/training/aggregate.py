"""A sweep's trials (train/sweep.py) evaluated on the same seeds and aggregated as
rliable does (Agarwal et al. 2021, "Deep reinforcement learning at the edge of the
statistical precipice", NeurIPS).

Every finished trial is evaluated by ``train/evaluate.py``'s ``evaluate_run`` on seeds
1000, 1001, ... (its results are kept in ``SWEEP/evaluation/`` and reused while the
model file and the settings are the same). Per grid point (a search: per trial), over its
seeds, the table gives the interquartile mean (IQM: the mean of the middle 50 % of the
runs, ``rliable.metrics.aggregate_iqm``) and its 95 % stratified-bootstrap confidence
interval (``rliable.library.get_interval_estimates``, percentile method) of each run's
fall rate (the fraction of its episodes that fell), speed [m/s] and mechanical cost of
transport. One run is one seed, and the task is the one env, so the bootstrap resamples
the runs. ``performance_profile.png`` draws rliable's performance profiles (the fraction
of runs whose score exceeds τ, with 95 % bands) of each run's survival (1 − fall rate)
and speed; ``learning_curves.png`` the IQM of the runs' evaluation returns during
training with 95 % bands (``rliable.plot_utils.plot_sample_efficiency_curve``).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from amputee_gym.evaluation import json_safe


from amputee_gym.training.run_folder import load_history, write_text_atomic

#: the aggregated metrics: (key in an evaluation's summary, label in the table, decimals)
METRICS = (("fall_rate", "fall rate", 3), ("speed_m_s_mean", "speed [m/s]", 3), ("cot_mech_mean", "CoT mech", 4))
SWEEP_FILE = "sweep.json"


def is_sweep(path: Path) -> bool:
    """Whether ``path`` is a sweep folder of train/sweep.py."""
    return (Path(path) / SWEEP_FILE).is_file()


#: a trial's name: one path component of letters, digits, '_', '-' and '.', as the
#: sweep names them (``p0_seed3``, ``trial_<id>``)
TRIAL_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")


def check_trial_name(name: Any, where: str) -> str:
    """A trial's name, refused (one line naming ``where``) unless it is one folder name
    inside the sweep: no separators, no '..', no absolute path."""
    if not isinstance(name, str) or not TRIAL_NAME.fullmatch(name) or ".." in name:
        raise SystemExit(f"{where}: trial name {name!r:.60} is not a folder name of the sweep (letters, digits, "
                         "'_', '-', '.'; no '/' or '..')")
    return name


#: the largest sweep.json read [bytes]
MAX_SWEEP_FILE_BYTES = 16 * 2**20


def read_sweep_file(path: Path) -> dict[str, Any]:
    """A sweep.json's mapping; a file too large, nested too deep, not JSON or not a
    mapping ends the program with one line naming it."""
    try:
        if path.stat().st_size > MAX_SWEEP_FILE_BYTES:
            raise SystemExit(f"{path}: {path.stat().st_size} bytes, larger than any sweep's definition "
                             f"({MAX_SWEEP_FILE_BYTES} at most); give the folder train/sweep.py wrote")
        d = json.loads(path.read_text())
    except (OSError, ValueError, RecursionError) as e:
        why = "nested too deep" if isinstance(e, RecursionError) else str(e)[:120]
        raise SystemExit(f"{path}: unreadable ({why}); give the folder train/sweep.py wrote") from None
    if not isinstance(d, dict) or d.get("mode", "grid") not in ("grid", "optuna"):
        what = "not a mapping" if not isinstance(d, dict) else f"mode {d.get('mode')!r:.40}, not 'grid' or 'optuna'"
        raise SystemExit(f"{path}: not a sweep's definition ({what}); give the folder train/sweep.py wrote")
    return d


def sweep_trials(sweep: Path) -> list[dict[str, Any]]:
    """The sweep's trials, each with its name, seed and group (its grid point's label;
    a search's trial is a group of its own). A ``sweep.json`` that is not a sweep's, or
    names a trial that is not a folder of the sweep, ends the program with one line."""
    sweep = Path(sweep)
    where = str(sweep / SWEEP_FILE)
    d = read_sweep_file(sweep / SWEEP_FILE)
    try:
        if d.get("mode", "grid" if "trials" in d else "optuna") == "grid":
            name = d["base"]["name"]
            labels = {p["index"]: p["label"] if p["set"] else name for p in d["points"]}
            if not isinstance(d["trials"], list):
                raise TypeError("trials is not a list")
            out = [{"name": check_trial_name(t["name"], where), "seed": int(t["seed"]), "group": labels[t["point"]]}
                   for t in d["trials"]]
            names = [t["name"] for t in out]
            twice = sorted({n for n in names if names.count(n) > 1})
            if twice:
                raise ValueError(f"trial name(s) {twice[:3]} given twice")
            return out
        out = []
        for p in sorted((sweep / "trials").glob("*.json")):
            t = json.loads(p.read_text())
            label = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in t["set"].items())
            n = check_trial_name(t["name"], str(p))
            out.append({"name": n, "seed": int(t["seed"]), "group": f"{n}: {label}"})
        return out
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise SystemExit(f"{where}: not a sweep's definition ({type(e).__name__}: {str(e)[:80]}); give the folder "
                         "train/sweep.py wrote") from None


def _model_path(run: Path, model: str) -> Path:
    from amputee_gym.training.runs import run_model_path

    return run_model_path(run, model, ())


def evaluate_trial(sweep: Path, name: str, episodes: int, model: str, seconds: float,
                   action_noise: float, start_noise: float | None = None) -> dict[str, Any]:
    """One trial's evaluation (``evaluate_run`` on seeds 1000, ...), kept in
    ``SWEEP/evaluation/NAME.MODEL.json`` and reused while its model and settings stay."""
    from amputee_gym.training.runs import evaluate_run

    run = Path(sweep) / name
    path = _model_path(run, model)
    st = path.stat()
    key = {"episodes": episodes, "seconds": seconds, "action_noise": action_noise,
           "model": str(path.relative_to(run)), "model_size": st.st_size, "model_mtime_ns": st.st_mtime_ns}
    if start_noise is not None:
        key["start_noise"] = start_noise
    return _cached(Path(sweep) / "evaluation" / f"{name}.{model}.json", key,
                   lambda: evaluate_run(run, episodes=episodes, model_path=path, action_noise=action_noise,
                                        seconds=seconds, start_noise=start_noise))


def _cached(cache: Path, key: dict[str, Any], compute) -> Any:
    """The value kept in ``cache`` under ``key``, or ``compute()``'s, kept there."""
    if cache.is_file():
        try:
            kept = json.loads(cache.read_text())
            if kept.get("key") == key and "value" in kept:
                return kept["value"]
        except (OSError, ValueError):
            pass
    value = compute()
    write_text_atomic(cache, json.dumps({"key": key, "value": value}, indent=1))
    return value


def interval_estimates(scores: dict[str, np.ndarray], reps: int, seed: int = 0) -> dict[str, tuple]:
    """rliable's IQM and 95 % stratified-bootstrap interval per group, from each run's
    score (``scores[group]``: one value per run); NaN runs are left out."""
    from rliable import library, metrics

    out = {}
    for group, s in scores.items():
        s = np.asarray(s, dtype=float)
        s = s[np.isfinite(s)]
        if s.size == 0:
            out[group] = (math.nan, math.nan, math.nan, 0)
            continue
        np.random.seed(seed)  # rliable's resampling draws from numpy's global generator
        point, ci = library.get_interval_estimates({group: s.reshape(-1, 1)},
                                                   lambda x: np.array([metrics.aggregate_iqm(x)]), reps=reps)
        out[group] = (float(point[group][0]), float(ci[group][0, 0]), float(ci[group][1, 0]), int(s.size))
    return out


def _colors(groups: list[str]) -> dict[str, Any]:
    """A color per group, from seaborn's colorblind palette (rliable's default)."""
    import seaborn as sns

    return dict(zip(groups, sns.color_palette("colorblind", n_colors=len(groups))))


def _performance_profiles(per_run: dict[str, dict[str, list[float]]], png: Path, reps: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library, plot_utils

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    speeds = [v for runs in per_run.values() for v in runs["speed_m_s_mean"] if math.isfinite(v)]
    panels = (("survival", np.linspace(0.0, 1.0, 101), "survival (1 − fall rate) τ"),
              ("speed_m_s_mean", np.linspace(0.0, 1.05 * max(speeds, default=1.0), 101), "speed τ [m/s]"))
    for ax, (key, taus, xlabel) in zip(axes, panels):
        data = {g: np.asarray([1.0 - f for f in runs["fall_rate"]] if key == "survival" else runs[key],
                              dtype=float).reshape(-1, 1) for g, runs in per_run.items()}
        np.random.seed(0)
        profiles, cis = library.create_performance_profile(data, taus, reps=reps)
        plot_utils.plot_performance_profiles(profiles, taus, performance_profile_cis=cis, ax=ax, xlabel=xlabel,
                                             colors=_colors(list(per_run)),
                                             ylabel=r"fraction of runs with score > τ", labelsize="medium",
                                             ticklabelsize="medium")
    axes[0].legend(fontsize="small", loc="lower left")
    fig.tight_layout()
    fig.savefig(png, dpi=100)
    plt.close(fig)


def _learning_curves(sweep: Path, trials: list[dict], png: Path, reps: int) -> dict[str, Any]:
    """IQM of the evaluation returns during training per group, with 95 % bands; the
    frames are the timesteps at which every run of the group was evaluated."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from rliable import library, metrics, plot_utils

    curves: dict[str, Any] = {}
    for group in dict.fromkeys(t["group"] for t in trials):
        hist = [load_history(Path(sweep) / t["name"] / "eval" / "evaluations.npz")
                for t in trials if t["group"] == group]
        hist = [h for h in hist if h["timesteps"]]
        if not hist:
            continue
        frames = sorted(set.intersection(*(set(h["timesteps"]) for h in hist)))
        if not frames:
            continue
        scores = np.asarray([[[float(np.mean(h["results"][h["timesteps"].index(f)])) for f in frames]]
                             for h in hist])  # (runs, 1 task, frames)

        def iqm_per_frame(x: np.ndarray) -> np.ndarray:
            return np.array([metrics.aggregate_iqm(x[..., j]) for j in range(x.shape[-1])])

        np.random.seed(0)
        point, ci = library.get_interval_estimates({group: scores}, iqm_per_frame, reps=reps)
        curves[group] = {"timesteps": frames, "iqm": point[group].tolist(), "ci_low": ci[group][0].tolist(),
                         "ci_high": ci[group][1].tolist(), "runs": len(hist)}
    if curves:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        colors = _colors(list(dict.fromkeys(t["group"] for t in trials)))
        for g, c in curves.items():
            plot_utils.plot_sample_efficiency_curve(np.asarray(c["timesteps"]), {g: np.asarray(c["iqm"])},
                                                    {g: np.asarray([c["ci_low"], c["ci_high"]])}, algorithms=[g],
                                                    colors=colors, ax=ax,
                                                    xlabel="timesteps", ylabel="evaluation return (IQM of runs)",
                                                    labelsize="medium", ticklabelsize="medium")
        ax.legend(fontsize="small")
        fig.tight_layout()
        fig.savefig(png, dpi=100)
        plt.close(fig)
    return curves


def format_aggregate(table: dict[str, dict[str, Any]], heading: str = "grid point") -> str:
    """The aggregate table: per group, its runs and each metric's IQM [95 % CI]."""
    width = max([len(g) for g in table] + [len(heading)])
    head = f"{heading:{width}s} {'runs':>4} " + " ".join(f"{label + ' IQM [95% CI]':>28s}" for _, label, _ in METRICS)
    lines = [head, "-" * len(head)]
    for group, row in table.items():
        cells = []
        for key, _, n in METRICS:
            m = row[key]
            cells.append(f"{m['iqm']:9.{n}f} [{m['ci_low']:.{n}f}, {m['ci_high']:.{n}f}]"
                         + (f" n={m['runs']}" if m["runs"] != row["runs"] else ""))
        lines.append(f"{group:{width}s} {row['runs']:4d} " + " ".join(f"{c:>28s}" for c in cells))
    return "\n".join(lines)


def evaluate_sweep(sweep: Path, episodes: int = 20, model: str = "best", seconds: float = 20.0,
                   action_noise: float = 0.0, reps: int = 50_000, curve_reps: int = 2_000,
                   start_noise: float | None = None) -> dict[str, Any]:
    """Evaluate every finished trial of a sweep on the same seeds and aggregate them per
    grid point; writes ``aggregate.json``, ``performance_profile.png`` and
    ``learning_curves.png`` into the sweep folder."""
    from amputee_gym.evaluation import format_table

    sweep = Path(sweep)
    trials = sweep_trials(sweep)
    done = [t for t in trials if (sweep / t["name"] / "model.zip").is_file()]
    missing = [t["name"] for t in trials if t not in done]
    if not done:
        raise SystemExit(f"{sweep}: no trial has finished yet (no model.zip in any trial folder); run or continue the "
                         "sweep with train/sweep.py first")
    results = {}
    for t in done:
        results[t["name"]] = evaluate_trial(sweep, t["name"], episodes, model, seconds, action_noise, start_noise)
    print(format_table({f"{t['name']}{' (best)' if model == 'best' else ''}": results[t["name"]] for t in done}))
    per_run: dict[str, dict[str, list[float]]] = {}
    for t in done:
        s = results[t["name"]]["summary"]
        runs = per_run.setdefault(t["group"], {k: [] for k, _, _ in METRICS})
        for k, _, _ in METRICS:
            runs[k].append(float(s[k]))
    table: dict[str, dict[str, Any]] = {}
    for key, _, _ in METRICS:
        est = interval_estimates({g: runs[key] for g, runs in per_run.items()}, reps)
        for g, (iqm, lo, hi, n) in est.items():
            row = table.setdefault(g, {"runs": len(per_run[g]["fall_rate"]),
                                       "trials": [t["name"] for t in done if t["group"] == g]})
            row[key] = {"iqm": iqm, "ci_low": lo, "ci_high": hi, "runs": n}
    print()
    print(format_aggregate(table, "grid point" if "trials" in json.loads((sweep / SWEEP_FILE).read_text())
                           else "search trial"))
    print(f"IQM and 95 % stratified-bootstrap interval (rliable, {reps} resamples) over each grid point's runs; "
          f"seeds 1000-{1000 + episodes - 1}, {seconds:g} s per episode, {model} model of each trial"
          + (f"; unfinished and left out: {', '.join(missing)}" if missing else ""))
    _performance_profiles(per_run, sweep / "performance_profile.png", curve_reps)
    curves = _learning_curves(sweep, done, sweep / "learning_curves.png", curve_reps)
    agg = {"episodes": episodes, "seeds": [1000, 1000 + episodes - 1], "seconds": seconds, "model": model,
           "action_noise": action_noise, "start_noise": start_noise, "reps": reps, "groups": table, "learning_curves": curves,
           "trials": {n: r["summary"] for n, r in results.items()}, "unfinished": missing}
    write_text_atomic(sweep / "aggregate.json", json.dumps(json_safe(agg), indent=2, allow_nan=False))
    print(f"plots: {sweep / 'performance_profile.png'}, {sweep / 'learning_curves.png'}; table: "
          f"{sweep / 'aggregate.json'}")
    return agg


#: the layout of a battery row (amputee_gym/battery.summarize); rows cached in another layout
#: are computed again (2: each condition keeps its episodes by seed)
BATTERY_ROWS_FORMAT = 2


def battery_trial(sweep: Path, name: str, battery, model: str, episodes: int | None,
                  progress=None) -> dict[str, Any]:
    """One trial's rows on ``battery`` (:func:`amputee_gym.battery.run_battery`), kept in
    ``SWEEP/evaluation/NAME.battery-BATTERY.MODEL.json`` and reused while its model, the
    battery and the episode count stay."""
    import dataclasses
    import hashlib
    from importlib.metadata import version

    from amputee_gym.training.runs import run_policy, statistics_path

    from amputee_gym.battery import run_battery

    run = Path(sweep) / name
    path = _model_path(run, model)
    norm = statistics_path(run, path)
    spec = json.dumps(json_safe(dataclasses.asdict(battery)), sort_keys=True)
    digest = lambda f: hashlib.sha256(Path(f).read_bytes()).hexdigest()  # noqa: E731
    key = {"battery": hashlib.sha256(spec.encode()).hexdigest(), "episodes": episodes,
           "model": str(path.relative_to(run)), "model_sha256": digest(path), "statistics_sha256": digest(norm),
           "config_sha256": digest(run / "config.yaml"), "amputee_gym": version("amputee_gym"),
           "rows": BATTERY_ROWS_FORMAT}

    def rows() -> dict[str, Any]:
        run_kwargs, policy = run_policy(run, path, norm)
        return run_battery(battery, policy, run_kwargs.get("action_mode", "body"), episodes=episodes,
                           progress=progress, controller=run_kwargs)

    return _cached(Path(sweep) / "evaluation" / f"{name}.battery-{battery.name}.{model}.json", key, rows)


def battery_sweep(sweep: Path, battery, model: str = "selected", episodes: int | None = None,
                  reps: int = 50_000, progress=None) -> dict[str, Any]:
    """Every finished trial of a sweep on ``battery``; per grid point, rliable's IQM and
    95 % stratified-bootstrap interval over its seeds of each run's fall rate over the
    whole battery and on each condition. Writes ``SWEEP/battery-BATTERY.json``."""
    from amputee_gym.battery import pooled, wilson_interval

    sweep = Path(sweep)
    trials = sweep_trials(sweep)
    done = [t for t in trials if (sweep / t["name"] / "model.zip").is_file()]
    missing = [t["name"] for t in trials if t not in done]
    unchosen = []
    if model == "selected":  # a finished trial whose model is not chosen yet is left out, and named
        unchosen = [t for t in done if not (sweep / t["name"] / "selected" / "model.zip").is_file()]
        missing += [f"{t['name']} (no selected model: train/select_model.py {sweep})" for t in unchosen]
        done = [t for t in done if t not in unchosen]
    if not done and unchosen:
        raise SystemExit(f"{sweep}: no finished trial has a selected model; choose them with "
                         f"python train/select_model.py {sweep}")
    if not done:
        raise SystemExit(f"{sweep}: no trial has finished yet (no model.zip in any trial folder); run or continue the "
                         "sweep with train/sweep.py first")
    per_trial = {}
    for t in done:
        if progress:
            progress(f"{t['name']}:")
        rows = battery_trial(sweep, t["name"], battery, model, episodes, progress)
        per_trial[t["name"]] = {"seed": t["seed"], "group": t["group"], "all": pooled(rows), "conditions": rows}
    metrics = ["all"] + list(battery.conditions)
    table: dict[str, dict[str, Any]] = {}
    for m in metrics:
        scores: dict[str, list[float]] = {}
        for t in done:
            r = per_trial[t["name"]]
            scores.setdefault(t["group"], []).append(r["all"]["fall_rate"] if m == "all"
                                                      else r["conditions"][m]["fall_rate"])
        for g, (iqm, lo, hi, n) in interval_estimates(scores, reps).items():
            row = table.setdefault(g, {"runs": n, "trials": [t["name"] for t in done if t["group"] == g]})
            row[m] = {"iqm": iqm, "ci_low": lo, "ci_high": hi}
    lines = [f"{'trial':<12} {'seed':>4} {'falls, all':>11} {'[95% Wilson]':>14} "
             + " ".join(f"{c:>11}" for c in battery.conditions)]
    for name, r in per_trial.items():
        a = r["all"]
        lo, hi = wilson_interval(a["falls"], a["episodes"])
        lines.append(f"{name:<12} {r['seed']:>4} {a['falls']:>5}/{a['episodes']:<5} [{lo:.2f}, {hi:.2f}]  "
                     + " ".join(f"{r['conditions'][c]['falls']:>5}/{r['conditions'][c]['episodes']:<5}"
                                for c in battery.conditions))
    lines.append("")
    lines.append(f"{'grid point':<24} {'runs':>4} " + " ".join(f"{m + ' fall rate IQM [95% CI]':>30}" for m in metrics))
    for g, row in table.items():
        lines.append(f"{g:<24} {row['runs']:>4} " + " ".join(
            f"{row[m]['iqm']:>12.3f} [{row[m]['ci_low']:.3f}, {row[m]['ci_high']:.3f}]" for m in metrics))
    print("\n".join(lines))
    print(f"IQM and 95 % stratified-bootstrap interval (rliable, {reps} resamples) over each grid point's runs of "
          f"each run's fall rate; battery {battery.name}, {model} model of each trial"
          + (f"; unfinished and left out: {', '.join(missing)}" if missing else ""))
    out = {"battery": battery.name, "model": model, "episodes": episodes or battery.episodes, "reps": reps,
           "groups": table, "trials": per_trial, "unfinished": missing}
    write_text_atomic(sweep / f"battery-{battery.name}.json", json.dumps(json_safe(out), indent=2, allow_nan=False))
    return out
