"""The reflex person's walks and gait-lab report on held-out starts.

    python -m experiments.reflex_report GAINS.json [GAINS.json ...] [--body able|amputee] [--seeds N]
                                        [--seconds S] [--speed V] [--workers W] [--json OUT]

Runs the gains of GAINS.json (a ``best.json`` of ``experiments/tune_reflex.py`` or a
``configs/reflex/*.json``; an amputee's file carries the hydraulic's setting too; several
files are speed nodes, and the gains at ``--speed`` are interpolated between them,
``control.reflex.gains_between``, the hydraulic's setting linearly) from N
starts seeded 1000, 1001, … (never a tuning seed), S seconds each (default 20),
and reports per episode whether it walked the whole time, its stride-averaged speed and
metabolic cost of transport, and over the episodes that walked the gait lab's human-likeness
rows (each row's mean value and how many episodes lie inside its range) and the reflex
person's targets, stride by stride (``gait_lab/targets.py``). The twin
(``--body able``) starts mid-stance (``control/reflex_walk.pendulum_start``), the amputee from
the scripted person's walking state (``tune_reflex.walking_state``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import sys
from pathlib import Path

os.environ.setdefault("AMPUTEE_GYM_QUIET", "1")

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

#: the held-out seeds start here (the tuning's are 0 and 1)
FIRST_SEED = 1000


def _rows(rep: dict) -> dict:
    out = {}
    for k, v in rep.get("human_likeness", {}).items():
        if isinstance(v, dict) and "value" in v:
            out[k] = (v["value"], v["inside"], v.get("low"), v.get("high"))
    for side, rows in rep.get("human_likeness", {}).get("curves", {}).items():
        for k, r in rows.items():
            out[f"curve {side} {k} inside band %"] = (r["inside_band_pct"], None, None, None)
    return out


def one(job: tuple) -> dict:
    entry, body, seed, seconds, speed = job
    if body == "able":
        from amputee_gym.control.reflex_walk import ReflexWalk, pendulum_start

        walk = ReflexWalk("able_walker_muscle", gait=True)
        r = walk.run(pendulum_start(walk, speed, seed), seconds, entry["gains"])
        rep = walk.report(kinetics=True) if r.time_s >= 2.0 else {}
        walked = {"time_s": r.time_s, "fell": r.fell, "why": r.why}
    else:
        import tune_reflex as T

        from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

        env = AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping")
        action = np.asarray(entry.get("damping_action") or [0.0, 0.0], dtype=np.float32)
        res = T.episode(env, T.walking_state(speed, seed), entry["gains"], seconds, seed, action)
        rep = env.gait_report(kinetics=True) if res["time_s"] >= 2.0 else {}
        walked = {"time_s": res["time_s"], "fell": res["fell"], "why": res["why"]}
    return {"seed": seed, **walked, "speed_m_s": rep.get("speed_m_s", float("nan")),
            "cot_metabolic_J_kg_m": rep.get("cost_of_transport_metabolic_J_kg_m", float("nan")),
            "rows": _rows(rep), "targets": rep.get("targets")}


def targets_over(walks: list[dict]) -> dict | None:
    """The reflex person's targets (``gait_lab.targets``) over the walks: per side and
    measure the mean of the walks' values, with ``met`` whether that mean meets the
    target and ``met_walks`` in how many walks it was met."""
    from amputee_gym.gait_lab.targets import meets

    have = [w["targets"] for w in walks if w.get("targets")]
    if not have:
        return None
    out: dict = {}
    for side, rows in have[0].items():
        out[side] = {}
        for key, r in rows.items():
            vals = [h[side][key]["value"] for h in have]
            mean = float(np.nanmean(vals)) if np.any(np.isfinite(vals)) else float("nan")
            met = [h[side][key]["met"] for h in have if h[side][key]["met"] is not None]
            out[side][key] = {**r, "value": mean, "met": meets(mean, r["low"], r["high"]),
                              "met_walks": f"{sum(met)}/{len(met)}"}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("gains", type=Path, nargs="+", help="a gains file, or several: speed nodes")
    ap.add_argument("--body", choices=("able", "amputee"), default=None,
                    help="which body (default: the file's own 'body', else the amputee)")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--speed", type=float, default=None, help="the start's speed [m/s] (default: the file's)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    if not (1 <= a.seeds <= 1000 and 2.0 <= a.seconds <= 120.0 and 1 <= a.workers <= 64):
        ap.error("--seeds in [1, 1000], --seconds in [2, 120], --workers in [1, 64]")
    from amputee_gym.control.reflex import ReflexGains, gains_between

    entries = []
    for path in a.gains:
        try:
            entry = json.loads(path.read_text())
            ReflexGains.check_mapping(entry["gains"])
            entries.append(entry)
        except (OSError, ValueError, KeyError, TypeError) as exc:
            ap.error(f"{path}: not a gains file ({exc})")
    bodies = {e.get("body", "amputee") for e in entries}
    if len(bodies) > 1:
        ap.error(f"the gains files are of several bodies {sorted(bodies)}; give one body's")
    entry = entries[0]
    body = a.body or entry.get("body", "amputee")
    if len(entries) > 1 and a.speed is None:
        ap.error("several gains files are speed nodes: give --speed, the speed to interpolate at")
    speed = a.speed if a.speed is not None else float(entry.get("speed_m_s", 1.1))
    if not 0.5 <= speed <= 2.0:
        ap.error(f"--speed {speed}: give 0.5 to 2 m/s")
    if len(entries) > 1:
        try:
            nodes = [(float(e["speed_m_s"]), e["gains"]) for e in entries]
            entry = {"body": body, "speed_m_s": speed, "gains": gains_between(nodes, speed)}
        except (KeyError, TypeError, ValueError) as exc:
            ap.error(f"the speed nodes: {exc}")
        actions = [(float(e["speed_m_s"]), e.get("damping_action")) for e in entries]
        if body == "amputee" and all(act is not None for _, act in actions):
            actions.sort()
            v = [x for x, _ in actions]
            entry["damping_action"] = [float(np.interp(speed, v, [act[i] for _, act in actions])) for i in range(2)]
    jobs = [(entry, body, FIRST_SEED + k, a.seconds, speed) for k in range(a.seeds)]
    with mp.get_context("forkserver").Pool(a.workers) as pool:
        eps = pool.map(one, jobs)
    walked = [e for e in eps if not e["fell"]]
    print(f"{body} at {speed} m/s, {a.seconds:g} s from seeds {FIRST_SEED}-{FIRST_SEED + a.seeds - 1}: "
          f"walked {len(walked)} of {len(eps)}")
    for e in eps:
        print(f"  seed {e['seed']}: {'walked' if not e['fell'] else 'fell at %.2f s (%s)' % (e['time_s'], e['why'])}, "
              f"{e['speed_m_s']:.3f} m/s, COT_met {e['cot_metabolic_J_kg_m']:.2f} J/(kg m)")
    table = {}
    if walked:
        keys = list(walked[0]["rows"])
        print("\n| measure | mean over the walks | range | inside |\n|---|---|---|---|")
        for k in keys:
            vals = [e["rows"][k][0] for e in walked if k in e["rows"]]
            ins = [e["rows"][k][1] for e in walked if k in e["rows"]]
            lo, hi = walked[0]["rows"][k][2], walked[0]["rows"][k][3]
            judged = [i for i in ins if i is not None]
            table[k] = {"mean": float(np.nanmean(vals)), "low": lo, "high": hi,
                        "inside": f"{sum(judged)}/{len(judged)}" if judged else "-"}
            rng = f"{lo:.3g}–{hi:.3g}" if lo is not None and np.isfinite(lo) else "-"
            print(f"| {k} | {table[k]['mean']:.3g} | {rng} | {table[k]['inside']} |")
    targets = targets_over(walked)
    if targets:
        from amputee_gym.gait_lab.targets import targets_table

        print("\nThe reflex person's targets, stride by stride, the mean over the walks "
              "(met: that mean meets the target):\n")
        print("\n".join(targets_table(targets)))
        print("\nwalks in which each target is met: " + "; ".join(
            f"{side} {k} {r['met_walks']}" for side, rows in targets.items() for k, r in rows.items()))
    if a.json:
        a.json.write_text(json.dumps({"body": body, "speed_m_s": speed, "seconds": a.seconds, "episodes": eps,
                                      "table": table, "targets": targets}, indent=1, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
