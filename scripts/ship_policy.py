"""Ship a trained run as a reference policy in ``amputee_gym/policies/NAME/``.

    python scripts/ship_policy.py RUN_DIR NAME --model last --commit SHA --command "..."

Copies the run's policy (``model.zip``: the last model, ``best/best_model.zip``, or
``selected/model.zip`` from ``train/select_model.py``), the observation normalisation it
was saved with (``vecnormalize.json``: the one beside the model where there is one, else
the run's last) and its config, then writes:

- ``evaluation.json``: ``train/evaluate.py``'s evaluation of it (20 episodes of 20 s);
- ``regression.json``: its outcome on 3 fixed seeds of 10 s each (fall or no fall, and
  speed), which ``tests/test_policies.py`` reproduces: a physics change that breaks a
  shipped policy fails the suite;
- ``provenance.json``: the commit and command that trained it, its seeds, timesteps and
  wall time.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: the regression record's seeds and horizon [s]
REGRESSION_SEEDS = (2000, 2001, 2002)
REGRESSION_SECONDS = 10.0


def regression_record(policy: str | Path) -> dict:
    """The outcome of ``policy`` (a shipped name or a run folder, loaded through
    :func:`amputee_gym.policies.load`) on :data:`REGRESSION_SEEDS`, ``REGRESSION_SECONDS`` each."""
    from amputee_gym import policies
    from amputee_gym.evaluation import evaluate
    from amputee_gym.training.evaluate import horizon_steps

    loaded = policies.load(policy)
    res = evaluate(loaded.make_env(), loaded, list(REGRESSION_SEEDS),
                   max_steps=horizon_steps(loaded.env_kwargs, REGRESSION_SECONDS))
    return {"seeds": list(REGRESSION_SEEDS), "seconds": REGRESSION_SECONDS,
            "episodes": [{"seed": s, "fell": bool(e["fell"]), "speed_m_s": float(e["speed_m_s"])}
                         for s, e in zip(REGRESSION_SEEDS, res["episodes"])]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="the trained run's directory (train/ppo.py --out)")
    ap.add_argument("name", help="the policy's name: amputee_gym/policies/NAME/")
    ap.add_argument("--model", choices=("best", "last", "selected"), default="last")
    ap.add_argument("--commit", required=True, help="the commit the run was trained at")
    ap.add_argument("--command", required=True, help="the command that trained it")
    ap.add_argument("--wall-s", type=float, default=None, help="its training wall time [s]")
    args = ap.parse_args(argv)
    if not args.name.replace("_", "").isalnum():
        raise SystemExit(f"name {args.name!r}: letters, digits and underscores only")
    src = args.run / {"best": "best/best_model.zip", "last": "model.zip", "selected": "selected/model.zip"}[args.model]
    from amputee_gym.training.evaluate import statistics_path

    norm = statistics_path(args.run, src)
    needs = [src, norm, args.run / "config.yaml"] + ([src.parent / "selection.json"] if args.model == "selected" else [])
    for need in needs:
        if not need.is_file():
            raise SystemExit(f"{args.run}: {need.relative_to(args.run)} is missing; give a finished run of train/ppo.py"
                             + (" and choose its model with train/select_model.py" if args.model == "selected" else ""))
    out = ROOT / "amputee_gym" / "policies" / args.name
    out.mkdir(parents=True, exist_ok=True)
    shutil.copy(src, out / "model.zip")
    shutil.copy(norm, out / "vecnormalize.json")
    shutil.copy(args.run / "config.yaml", out / "config.yaml")

    from amputee_gym.training.evaluate import evaluate_run

    import yaml

    cfg = yaml.safe_load((out / "config.yaml").read_text())
    ev = evaluate_run(out, episodes=20)
    (out / "evaluation.json").write_text(json.dumps(ev["summary"], indent=2) + "\n")
    (out / "regression.json").write_text(json.dumps(regression_record(out), indent=2) + "\n")
    timesteps = None
    curve = args.run / "eval" / "evaluations.npz"
    if curve.exists():
        import numpy as np

        timesteps = int(np.load(curve)["timesteps"][-1])
    prov = {
        "commit": args.commit, "command": args.command, "model": args.model, "seed": cfg.get("seed"),
        "n_envs": cfg.get("n_envs"), "total_timesteps": cfg.get("total_timesteps"),
        "last_evaluation_timesteps": timesteps, "wall_s": args.wall_s,
        "evaluation_seeds": "1000-1019, 20 s each (train/evaluate.py)",
    }
    if args.model == "selected":  # which checkpoint, and the held-out seeds it was chosen on
        chosen = json.loads((src.parent / "selection.json").read_text())
        prov["selected"] = {"candidate": chosen["selected"]["candidate"], "seeds": chosen["seeds"]}
    (out / "provenance.json").write_text(json.dumps(prov, indent=2) + "\n")
    print(json.dumps(ev["summary"], indent=2))
    print(f"shipped {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
