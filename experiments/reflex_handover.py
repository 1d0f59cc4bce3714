"""Where the walking start hands the body to the reflex person, and what it changes.

    python experiments/reflex_handover.py [GAINS.json] [--seeds N] [--seconds S] [--workers W]
                                          [--lead-in-hydraulic nominal|middle]
    python experiments/reflex_handover.py --lead-in-falls [--seeds N]

For the seeds 0 .. N-1, the scripted person walks the torque walker at the gains file's speed
(1.1 m/s by default) and the tuned amputee (``configs/reflex/amputee_1.1.json`` by default,
with its hydraulic setting) takes over from one of two states, carried onto the muscle
walker as the env's ``start="walking"`` carries them:
- ``at 4 s``: the lead-in's state after exactly 4 s (the sound leg in swing, at a phase
  that varies with the seed);
- ``at heel strike``: the state at the sound leg's first heel strike after 4 s
  (:func:`~amputee_gym.env.trunk_walk.scripted_walking_state`, the env's start).

The lead-in holds the hydraulic at its nominal setting (the model file's, as the env's
start does), or with ``--lead-in-hydraulic middle`` at the damping action's middle
(1500 N·s/m each way), where the scripted person falls after 5-8 s.

It prints, per start, the falls within S seconds (default 10), when they came, and at 4 s
the sound foot's lead over the prosthetic one [m] (how far into its swing it is).

``--lead-in-falls`` walks the scripted person alone for 8 s from N seeds (default 6) at
0.8, 0.9, 1.1, 1.2 and 1.3 m/s, with the hydraulic at each of the two settings, and prints
when it fell.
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

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "experiments"))

_W: dict = {}


def _init(gains_path: str, seconds: float, hydraulic: str = "nominal") -> None:
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    entry = json.loads(Path(gains_path).read_text())
    _W.update(entry=entry, seconds=seconds, speed=float(entry.get("speed_m_s", 1.1)),
              env=AmputeeWalkTrunkEnv(model="amputee_walker_muscle", action_mode="damping", gait_samples=False),
              lead=None)
    _W["lead"] = lead = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=_W["speed"], gait_samples=False)
    _W["action"] = np.asarray(lead.actions.nominal() if hydraulic == "nominal" else np.zeros(2), dtype=np.float32)


def _at_4s(seed: int):
    """The lead-in's state after exactly WALKING_LEAD_IN_S, and the sound foot's lead [m]."""
    from amputee_gym.env.trunk_walk import WALKING_LEAD_IN_S

    lead = _W["lead"]
    lead.reset(seed=seed)
    a = _W["action"]
    for _ in range(int(round(WALKING_LEAD_IN_S / lead.control_dt))):
        if lead.step(a)[2]:
            raise RuntimeError(f"seed {seed}: the scripted person fell in its lead-in")
    q = lead.sim.aux()["q"]
    x = {leg: float(np.mean([q[lead.cs.index(lead.model.element(c).nodes[0], "x")] for c in names]))
         for leg, names in lead.body.contacts.items()}
    return lead.sim.get_state(), x["sound"] - x["prosthetic"]


def run(seed: int) -> dict:
    import tune_reflex as T

    from amputee_gym.env.trunk_walk import scripted_walking_state

    e, act = _W["entry"], np.asarray(_W["entry"]["damping_action"], dtype=np.float32)
    s4, lead_m = _at_4s(seed)
    strike = scripted_walking_state(_W["speed"], seed, _W["lead"], _W["action"])
    out = {"seed": seed, "sound_lead_at_4s_m": lead_m, "strike_after_4s_s": strike.t - s4.t}
    for name, start in (("at 4 s", s4), ("at heel strike", strike)):
        r = T.episode(_W["env"], start, e["gains"], _W["seconds"], seed, act, start_cs=_W["lead"].cs)
        out[name] = {"fell": r["fell"], "time_s": float(r["time_s"])}
    return out


def lead_in_falls(seeds: int) -> None:
    """The scripted person's falls within 8 s, per speed and hydraulic setting."""
    from amputee_gym.env.trunk_walk import AmputeeWalkTrunkEnv

    for v in (0.8, 0.9, 1.1, 1.2, 1.3):
        env = AmputeeWalkTrunkEnv(action_mode="damping", target_speed_m_s=v, gait_samples=False, info_keys=[])
        for name, a in (("nominal", env.actions.nominal()), ("middle", np.zeros(2))):
            a = np.asarray(a, dtype=np.float32)
            fell = []
            for seed in range(seeds):
                env.reset(seed=seed)
                for _ in range(400):
                    if env.step(a)[2]:
                        fell.append(env.sim.state.t)
                        break
            print(f"{v:g} m/s, hydraulic at its {name} setting: fell in {len(fell)} of {seeds} within 8 s"
                  + (f", at {min(fell):.2f}-{max(fell):.2f} s" if fell else ""))
        env.close()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("gains", nargs="?", default=str(ROOT / "configs" / "reflex" / "amputee_1.1.json"),
                    help="an amputee's gains file with its damping_action")
    ap.add_argument("--seeds", type=int, default=40)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--lead-in-hydraulic", choices=("nominal", "middle"), default="nominal",
                    help="the hydraulic in the lead-in: the model file's setting, or the damping action's middle")
    ap.add_argument("--lead-in-falls", action="store_true", help="the scripted person's falls alone (see above)")
    a = ap.parse_args(argv)
    if not (1 <= a.seeds <= 1000 and 1.0 <= a.seconds <= 60.0 and 1 <= a.workers <= 64):
        ap.error("--seeds in [1, 1000], --seconds in [1, 60], --workers in [1, 64]")
    if a.lead_in_falls:
        lead_in_falls(6 if a.seeds == 40 else a.seeds)
        return 0
    try:
        entry = json.loads(Path(a.gains).read_text())
        entry["gains"], entry["damping_action"]  # noqa: B018
    except (OSError, ValueError, KeyError, TypeError) as exc:
        ap.error(f"{a.gains}: not an amputee's gains file with gains and damping_action ({exc})")
    with mp.get_context("forkserver").Pool(a.workers, initializer=_init,
                                              initargs=(a.gains, a.seconds, a.lead_in_hydraulic)) as pool:
        rows = pool.map(run, range(a.seeds))
    for name in ("at 4 s", "at heel strike"):
        fell = [r for r in rows if r[name]["fell"]]
        print(f"{name}: fell in {len(fell)} of {len(rows)} starts within {a.seconds:g} s"
              + (f", after {min(r[name]['time_s'] for r in fell):.2f}-{max(r[name]['time_s'] for r in fell):.2f} s"
                 if fell else ""))
        if fell:
            leads = [r["sound_lead_at_4s_m"] for r in fell]
            print(f"  the sound foot's lead at 4 s of those: {min(leads):+.3f} to {max(leads):+.3f} m")
    ok = [r["sound_lead_at_4s_m"] for r in rows if not r["at 4 s"]["fell"]]
    if ok:
        print(f"  (of the starts that walked at 4 s: {min(ok):+.3f} to {max(ok):+.3f} m)")
    waits = [r["strike_after_4s_s"] for r in rows]
    print(f"the heel strike came {min(waits):.2f}-{max(waits):.2f} s after 4 s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
