"""Continuation of a limit cycle over slopes, with a bifurcation diagram.

Each slope's period-one (or stride) cycle seeds the next. Newton shooting follows
the cycle past a loss of stability, so a multiplier leaving the unit circle is seen
where it leaves: through −1, a period doubling. The diagram's lower panel is the
attractor itself: the inter-leg angle at the last heel strikes of a long walk from
the cycle, which splits in two branches after a period doubling.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from ..solver.simulator import Simulator
from .gait import GaitError, PoincareMap, find_limit_cycle, limit_cycle_summary, walk, with_slope


def attractor_step_lengths(sim: Simulator, state, n_transient: int = 30, n_keep: int = 16) -> list[float]:
    """Step lengths [m] of the last ``n_keep`` of ``n_transient + n_keep`` passive steps."""
    sim.reset(state)
    res = walk(sim, n_steps=n_transient + n_keep)
    if res.fell:
        return []
    return [st.step_length_m for st in res.steps[-n_keep:]]


def slope_sweep(sim: Simulator, start_deg: float, stop_deg: float, n: int, png: str | None = None,
                progress: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Continue the cycle from ``start_deg`` to ``stop_deg`` in ``n`` slopes."""
    say = progress or (lambda _m: None)
    slopes = np.linspace(start_deg, stop_deg, n)
    pm = PoincareMap(sim)
    rows: list[dict[str, Any]] = []
    seed = None
    sim.reset(slope=math.radians(slopes[0]))
    for deg in slopes:
        slope = math.radians(deg)
        sim.model.slope = slope
        if seed is not None:
            seed = with_slope(sim, seed, slope)
        try:
            if seed is None:
                sim.reset(slope=slope)
            lc = find_limit_cycle(sim, start=seed)
        except GaitError as exc:
            say(f"{deg:.3f} deg: no cycle ({exc})")
            rows.append({"slope_deg": float(deg), "slope_rad": slope, "found": False, "reason": str(exc)})
            continue
        seed = lc.state
        summ = limit_cycle_summary(sim, lc, slope)
        attractor = attractor_step_lengths(sim, lc.state)
        mods = np.abs(lc.multipliers)
        say(f"{deg:.3f} deg: |multipliers| max {mods.max():.4f}, {'stable' if lc.stable else 'unstable'}")
        rows.append({"slope_deg": float(deg), "slope_rad": slope, "found": True, "stable": lc.stable,
                     "floquet_multipliers": summ["floquet_multipliers"], "speed_m_s": summ["speed_m_s"],
                     "step_length_m": summ["steps"][0]["step_length_m"], "attractor_step_lengths_m": attractor})
    # where a multiplier leaves the unit circle, and through which point
    events = []
    found = [r for r in rows if r["found"]]
    for a, b in zip(found, found[1:]):
        if a["stable"] and not b["stable"]:
            worst = max((complex(*m) for m in b["floquet_multipliers"]), key=abs)
            kind = "period_doubling" if worst.real < 0 and abs(worst.imag) < 1e-6 else (
                "fold" if worst.real > 0 and abs(worst.imag) < 1e-6 else "neimark_sacker")
            events.append({"kind": kind, "between_deg": [a["slope_deg"], b["slope_deg"]],
                           "multiplier": [worst.real, worst.imag]})
    out = {"model": sim.model.name, "period_steps": pm.period_steps, "sweep": rows, "bifurcations": events}
    if png:
        _plot(out, png)
        out["png"] = png
    return out


def _plot(data: dict[str, Any], png: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in data["sweep"] if r["found"]]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for r in rows:
        mods = [abs(complex(*m)) for m in r["floquet_multipliers"]]
        reals = [m[0] for m in r["floquet_multipliers"]]
        ax1.plot([r["slope_deg"]] * len(mods), mods, "o", ms=3, color="k" if r["stable"] else "r")
        ax1.plot([r["slope_deg"]] * len(reals), reals, "x", ms=3, color="tab:blue")
        ax2.plot([r["slope_deg"]] * len(r["attractor_step_lengths_m"]), r["attractor_step_lengths_m"], ".", ms=4,
                 color="k")
        ax2.plot(r["slope_deg"], r["step_length_m"], "_", ms=10, color="tab:orange")
    ax1.axhline(1.0, color="grey", lw=0.8)
    ax1.axhline(-1.0, color="grey", lw=0.8, ls="--")
    for ev in data["bifurcations"]:
        for ax in (ax1, ax2):
            ax.axvspan(*ev["between_deg"], color="tab:red", alpha=0.15)
        ax1.annotate(ev["kind"], (ev["between_deg"][1], 1.05), fontsize=8, color="tab:red")
    ax1.set_ylabel("|Floquet multiplier| (o), real part (x)")
    ax2.set_ylabel("step length [m]")
    ax2.set_xlabel("slope [deg]")
    ax1.set_title(f"{data['model']}: period-one cycle (orange) and attractor (black)")
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)
