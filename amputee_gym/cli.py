"""The ``amputee-gym`` command line: models, passive gait, limit cycles."""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

from .model import load_model, shipped_models
from .model.model import ModelError

DEFAULT_MODEL = "amputee_walker"


def _write_json(data: Any, dest: str) -> None:
    text = json.dumps(data, indent=2)
    if dest == "-":
        print(text)
    else:
        Path(dest).write_text(text + "\n")
        print(f"wrote {dest}", file=sys.stderr)


def cmd_models(args: argparse.Namespace) -> int:
    """List the shipped models with one line each."""
    for name, path in shipped_models().items():
        try:
            desc = load_model(path).description.splitlines()[0]
        except ModelError as exc:
            desc = f"(invalid: {exc})"
        print(f"{name:18s} {desc}")
    return 0


def _model_and_slope(args: argparse.Namespace):
    model = load_model(args.model)
    slope = math.radians(args.slope) if args.slope is not None else model.slope
    if args.slope is not None:
        model.slope = slope
        model.validate()
    return model, slope


def cmd_passive(args: argparse.Namespace) -> int:
    """Release the walker on its slope with no actuation and walk."""
    from .solver import Settings, Simulator
    from .walkers.gait import gait_summary, walk

    model, slope = _model_and_slope(args)
    if not model.feet:
        raise ModelError(f"{model.source}: model {model.name!r} has no feet; passive walking needs a walker model")
    if args.steps is not None and args.steps < 1:
        raise ModelError(f"--steps {args.steps}: give a positive number of steps")
    if args.duration is not None and not args.duration > 0:
        raise ModelError(f"--duration {args.duration}: give a positive duration in seconds")
    sim = Simulator(model, Settings(dt=args.dt))
    sim.reset(slope=slope)
    logger = None
    if args.rerun:
        from .recording import RerunLogger

        logger = RerunLogger(sim, path=args.rerun)
        logger.log_state()
    quiet = args.json == "-"
    out = sys.stderr if quiet else sys.stdout
    print(f"{'step':>4} {'stance':>12} {'time [s]':>9} {'length [m]':>10} {'knee stops':>10} {'impact loss [J]':>15}",
          file=out)

    def on_step(rec) -> None:
        on_step.k += 1
        print(f"{on_step.k:>4} {rec.stance:>12} {rec.step_time_s:>9.4f} {rec.step_length_m:>10.4f} "
              f"{rec.knee_stop_events:>10d} {rec.impact_energy_loss_J:>15.4f}", file=out, flush=True)

    on_step.k = 0
    every = max(1, int(round(0.01 / args.dt)))  # log at 100 Hz

    def on_sample(s) -> None:
        if logger is not None and s.state.steps % every == 0:
            logger.log_state()

    t0 = time.perf_counter()
    n_steps = args.steps if (args.steps is not None or args.duration is None) else None
    res = walk(sim, n_steps=n_steps, duration=args.duration, on_step=on_step, on_sample=on_sample,
               record=bool(args.plots))
    wall = time.perf_counter() - t0
    if logger is not None:
        logger.log_state()
        logger.close()
    summary = gait_summary(sim, res, slope)
    print(f"{model.name}: {summary['n_steps']} steps in {summary['duration_s']:.3f} s simulated "
          f"({wall:.2f} s wall), {'FELL (' + res.reason + ')' if res.fell else 'no fall'}; "
          f"speed {summary['speed_m_s']:.3f} m/s, cost of transport {summary['cost_of_transport']:.4f}, "
          f"energy balance error {summary['energy_balance_error_J']:.2e} J, scuffs {res.scuffs}", file=out)
    if args.rerun:
        print(f"wrote {args.rerun}; open it with: rerun {args.rerun}", file=out)
    if args.plots:
        from .recording.pictures import write_walk_pictures

        for path in write_walk_pictures(sim, res, args.plots):
            print(f"wrote {path}", file=out)
    if args.json:
        _write_json(summary, args.json)
    return 0


def _parse_sweep(text: str) -> tuple[float, float, int]:
    try:
        a, b, n = text.split(":")
        start, stop, count = float(a), float(b), int(n)
    except ValueError:
        raise ModelError(f"--sweep {text!r}: expected START:STOP:N, slopes in degrees and N >= 2") from None
    if count < 2:
        raise ModelError(f"--sweep {text!r}: N must be >= 2")
    return start, stop, count


def cmd_limit_cycle(args: argparse.Namespace) -> int:
    """Find the periodic gait by Newton shooting; optionally continue it over slopes."""
    from .solver import Settings, Simulator
    from .walkers.gait import find_limit_cycle, limit_cycle_summary

    model, slope = _model_and_slope(args)
    sim = Simulator(model, Settings(dt=args.dt))
    say = (lambda m: print(f"[limit-cycle] {m}", file=sys.stderr, flush=True))
    if args.sweep:
        from .walkers.sweep import slope_sweep

        start, stop, n = _parse_sweep(args.sweep)
        png = args.png or f"{model.name}_sweep.png"
        data = slope_sweep(sim, start, stop, n, png=png, progress=say)
        _write_json(data, args.json or f"{model.name}_sweep.json")
        return 0
    sim.reset(slope=slope)
    lc = find_limit_cycle(sim, start=None, progress=say)
    summary = limit_cycle_summary(sim, lc, slope)
    if args.json:
        _write_json(summary, args.json)
    if args.json != "-":
        mods = ", ".join(f"{abs(complex(*m)):.4f}" for m in summary["floquet_multipliers"])
        print(f"{model.name}: period {lc.period_steps} step(s), {'stable' if lc.stable else 'UNSTABLE'}, "
              f"speed {summary['speed_m_s']:.4f} m/s, |multipliers| = [{mods}]")
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    """Measure environment throughput (and Walker2d-v5's, when MuJoCo is installed)."""
    from .bench import run_bench

    if not args.seconds > 0:
        raise ModelError(f"--seconds {args.seconds}: give a positive number of seconds per case")
    data = run_bench(args.seconds, quick=args.quick, progress=lambda m: print(f"[bench] {m}", file=sys.stderr))
    if args.json:
        _write_json(data, args.json)
    if args.json != "-":
        def f(v, fmt):
            return format(v, fmt) if v is not None else "-"

        for r in data["results"]:
            print(f"{r['name']:42s} {r['env_steps_per_s']:9.0f} steps/s {r['sim_s_per_wall_s']:8.1f} sim s/s "
                  f"(dt {r['control_dt_s']:.3f} s) iters {f(r['newton_iters_per_step'], '.2f')} "
                  f"rss {f(r['rss_mb'], '.0f')} MB")
        if data["walker2d_ratio"] is not None:
            print(f"walker2d_ratio = {data['walker2d_ratio']:.3f}")
        for key in ("vector_speedup_2_workers", "vector_speedup_2_workers_sb3", "vector_speedup_2_workers_grouped",
                    "vector_speedup_2_workers_grouped_pinned"):
            if key in data:
                print(f"{key} = {data[key]:.3f}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="amputee-gym", description=__doc__)
    ap.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("models", help="list the models shipped in configs/models/")
    p.set_defaults(func=cmd_models)

    p = sub.add_parser("passive", help="the scripted passive gait (ballistic walk) of a walker")
    p.add_argument("model", nargs="?", default=DEFAULT_MODEL, help=f"model name or file (default {DEFAULT_MODEL})")
    p.add_argument("--slope", type=float, default=None, help="slope in degrees (default: the model's)")
    p.add_argument("--steps", type=int, default=None, help="stop after N heel strikes (default 20)")
    p.add_argument("--duration", type=float, default=None, help="stop after S seconds of simulated time")
    p.add_argument("--dt", type=float, default=1e-3, help="time step in seconds (default 0.001)")
    p.add_argument("--json", default=None, metavar="FILE|-", help="write the summary as JSON")
    p.add_argument("--rerun", default=None, metavar="FILE.rrd", help="write a Rerun recording")
    p.add_argument("--plots", default=None, metavar="DIR", help="write PNG pictures of the walk")
    p.set_defaults(func=cmd_passive)

    p = sub.add_parser("limit-cycle", help="periodic gait by Newton shooting, with Floquet multipliers")
    p.add_argument("model", help="model name or file")
    p.add_argument("--slope", type=float, default=None, help="slope in degrees (default: the model's)")
    p.add_argument("--dt", type=float, default=1e-3, help="time step in seconds (default 0.001)")
    p.add_argument("--json", default=None, metavar="FILE|-", help="write the result as JSON")
    p.add_argument("--sweep", default=None, metavar="START:STOP:N", help="continue the cycle over slopes (degrees)")
    p.add_argument("--png", default=None, help="bifurcation diagram file for --sweep")
    p.set_defaults(func=cmd_limit_cycle)

    p = sub.add_parser("bench", help="environment throughput against MuJoCo's Walker2d-v5")
    p.add_argument("--seconds", type=float, default=5.0, help="wall seconds per case (default 5)")
    p.add_argument("--quick", action="store_true", help="only the default env (and Walker2d-v5)")
    p.add_argument("--json", default=None, metavar="FILE|-", help="write the results as JSON")
    p.set_defaults(func=cmd_bench)
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    if getattr(args, "command", None) == "passive" and args.steps is None and args.duration is None:
        args.steps = 20
    try:
        return args.func(args)
    except ModelError as exc:
        if args.debug:
            raise
        print(f"amputee-gym: error: {exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # solver and gait failures: say what failed, not a traceback
        from .equations.compiled import CacheError
        from .solver import SolverError
        from .walkers.gait import GaitError

        if isinstance(exc, (SolverError, GaitError, CacheError)) and not args.debug:
            print(f"amputee-gym: error: {exc}", file=sys.stderr)
            return 1
        raise


if __name__ == "__main__":
    sys.exit(main())
