"""Choose a run's model on held-out seeds: every checkpoint and the last model, each with
the VecNormalize statistics it was saved with, on the run's evaluation env.

    python train/select_model.py RUN_DIR [--episodes N] [--seed S] [--by distance|return]
    python train/select_model.py SWEEP_DIR [--episodes N] [--seed S] [--by ...]   # each finished trial

The ``best`` checkpoint that training keeps is chosen on its own 10 evaluation
episodes, so its score is biased upwards and it can be the lucky one: on the source
walker one fell in 45 % of episodes where the last model fell in none (docs/results.md
§8). This evaluates each candidate on ``--episodes`` episodes (default 20) of seeds
``--seed``, ``--seed`` + 1, … (default 20000: apart from train/evaluate.py's 1000–1019,
from the batteries' and from a fresh run's training-time evaluations), and keeps the one with the fewest
falls, then the longest mean distance [m] (or, with ``--by return``, the highest mean
return of the run's own reward: for a task that tracks a commanded speed, where the
farthest is not the best), in ``RUN_DIR/selected/``: ``model.zip``,
``vecnormalize.json`` and ``selection.json`` (every candidate's falls, distance and return, and the
tie-breaker used).
``train/evaluate.py RUN_DIR --model selected`` then judges it on seeds it was not chosen on.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import sys
import zipfile
from pathlib import Path

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")

from amputee_gym.training.aggregate import is_sweep, sweep_trials
from amputee_gym.training.runs import evaluation_env_kwargs, horizon_steps, make_env, run_model_path, run_policy
from amputee_gym.training.run_folder import write_text_atomic

from amputee_gym.evaluation import evaluate, json_safe

#: the first held-out seed
SEED = 20000


def candidates(run: Path) -> list[tuple[str, Path, Path]]:
    """(label, model, VecNormalize statistics) of every complete checkpoint, in training
    order, then the last model."""
    out = []
    for p in (run / "checkpoints").glob("ppo_*_steps.zip"):
        m = re.fullmatch(r"ppo_(\d+)_steps\.zip", p.name)
        vn = run / "checkpoints" / f"ppo_vecnormalize_{m.group(1)}_steps.json" if m else None
        if m and vn.is_file():
            out.append((int(m.group(1)), p, vn))
    out.sort()
    last = _weights(run / "model.zip")
    # the checkpoint saved at the run's end holds the last model's weights: judged once
    rows = [(f"checkpoint {steps}", p, vn) for steps, p, vn in out if _weights(p) != last]
    return rows + [("last", run / "model.zip", run / "vecnormalize.json")]


def _weights(model: Path) -> bytes:
    """The policy's weights as SB3 saved them in ``model`` (its policy.pth member); a
    file cut short or not a model ends the program with one line naming it."""
    try:
        with zipfile.ZipFile(model) as z:
            return z.read("policy.pth")
    except (zipfile.BadZipFile, KeyError, OSError) as e:
        raise SystemExit(f"{model}: not a complete model file ({type(e).__name__}); remove it, or resume the run "
                         "from the checkpoint before") from None


#: the tie-breakers after the falls: --by name -> (summary key, row key)
TIE_BREAKERS = {"distance": ("distance_m_mean", "distance_m"), "return": ("return_mean", "return")}


def select(run: Path, episodes: int, seed: int, by: str = "distance") -> dict:
    """Evaluate every candidate of ``run`` on ``episodes`` seeds from ``seed`` and keep the
    best in ``run/selected/`` (fewest falls, then the largest :data:`TIE_BREAKERS` ``by``);
    its row."""
    if by not in TIE_BREAKERS:
        raise ValueError(f"by={by!r}; valid: {tuple(TIE_BREAKERS)}")
    run_model_path(run, "last", ())  # a finished run: model.zip and config.yaml
    kw = evaluation_env_kwargs(run / "config.yaml")
    env = make_env(kw)
    n = horizon_steps(kw, 20.0)
    seeds = list(range(seed, seed + episodes))
    rows, best = [], None
    for label, model, norm in candidates(run):
        _, policy = run_policy(run, model, norm)
        s = evaluate(env, policy, seeds, max_steps=n)["summary"]
        row = {"candidate": label, "model": str(model.relative_to(run)), "falls": round(s["fall_rate"] * len(seeds)),
               "distance_m": s["distance_m_mean"], "speed_m_s": s["speed_m_s_mean"], "return": s["return_mean"]}
        rows.append(row)
        print(f"{label:>20}: {row['falls']:>3}/{len(seeds)} fell, mean distance {row['distance_m']:.2f} m, "
              f"mean return {row['return']:.2f}", flush=True)
        key = (row["falls"], -row[TIE_BREAKERS[by][1]])
        if best is None or key < best[0]:
            best = (key, row, model, norm)
    env.close()
    _, row, model, norm = best
    # the model, its statistics and the record are written into a folder of their own,
    # which then replaces selected/ whole: a kill leaves the old pair or the new, never a mix
    out = run / "selected"
    tmp = run / f".tmp_{os.getpid()}_selected"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    shutil.copyfile(norm, tmp / "vecnormalize.json")
    shutil.copyfile(model, tmp / "model.zip")
    write_text_atomic(tmp / "selection.json", json.dumps(json_safe(
        {"selected": row, "seeds": [seeds[0], seeds[-1]], "by": by, "horizon_s": 20.0, "candidates": rows}),
        indent=1))
    old = run / f".tmp_{os.getpid()}_old_selected"
    if out.exists():
        os.replace(out, old)
    os.replace(tmp, out)
    shutil.rmtree(old, ignore_errors=True)
    print(f"selected {row['candidate']} ({row['falls']}/{len(seeds)} fell on seeds {seeds[0]}-{seeds[-1]}): "
          f"{out / 'model.zip'}")
    return row


#: the most episodes per candidate (``--episodes``), as ``train/evaluate.py`` bounds them
MAX_EPISODES = 10_000


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", help="a run folder, or a sweep folder (each finished trial without a selection)")
    ap.add_argument("--episodes", type=int, default=20)
    ap.add_argument("--seed", type=int, default=SEED, help=f"the first held-out seed (default {SEED})")
    ap.add_argument("--by", choices=tuple(TIE_BREAKERS), default="distance",
                    help="the tie-breaker after the fewest falls: the longest mean distance (default) or the highest "
                         "mean return")
    args = ap.parse_args(argv)
    if not 1 <= args.episodes <= MAX_EPISODES:
        raise SystemExit(f"--episodes {args.episodes}: give a number of episodes in [1, {MAX_EPISODES}]")
    if not 0 <= args.seed < 2 ** 31 - args.episodes:
        raise SystemExit(f"--seed {args.seed}: give a seed in [0, 2^31 - episodes)")
    path = Path(args.run)
    if not is_sweep(path):
        select(path, args.episodes, args.seed, args.by)
        return 0
    for t in sweep_trials(path):
        run = path / t["name"]
        if not (run / "model.zip").is_file():
            print(f"{t['name']}: not finished, left out")
            continue
        kept = run / "selected" / "selection.json"
        if kept.is_file() and kept.stat().st_mtime_ns >= (run / "model.zip").stat().st_mtime_ns:
            try:
                rec = json.loads(kept.read_text())
                same = (rec.get("seeds") == [args.seed, args.seed + args.episodes - 1]
                        and rec.get("by", "distance") == args.by)
            except (OSError, ValueError):
                same = False
            if same:
                print(f"{t['name']}: selected already on these seeds and tie-breaker ({kept})")
                continue
        print(f"{t['name']}:")
        select(run, args.episodes, args.seed, args.by)
    return 0


if __name__ == "__main__":
    sys.exit(main())
