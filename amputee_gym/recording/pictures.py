"""Static pictures of a walk (matplotlib PNG): a stick-figure strip of one stride,
phase portraits of the leg angles, the energy balance, and per-leg step measures."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .rerun_log import COLOURS, segments

FIGSIZE = (8.0, 4.0)
DPI = 100


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _rgb(c: tuple[int, int, int]) -> tuple[float, float, float]:
    return tuple(v / 255 for v in c)


def stick_strip(model: Any, cs: Any, traj: dict[str, np.ndarray], steps: list, path: Path) -> Path:
    """Stick figures through the last complete stride (two steps), side by side."""
    plt = _plt()
    t, q = traj["t"], traj["q"]
    ends = [st.t_end for st in steps]
    t0, t1 = (ends[-3], ends[-1]) if len(ends) >= 3 else (t[0], t[-1])
    sel = np.where((t >= t0) & (t <= t1))[0]
    frames = sel[np.linspace(0, len(sel) - 1, 10).astype(int)] if len(sel) else []
    fig, ax = plt.subplots(figsize=FIGSIZE, dpi=DPI)
    for k, i in enumerate(frames):
        strips, cols, _ = segments(model, cs, q[i])
        alpha = 0.35 + 0.65 * k / max(len(frames) - 1, 1)
        for st, col in zip(strips, cols):
            ax.plot(st[:, 0], st[:, 1], color=_rgb(col), lw=2, alpha=alpha)
    xs = q[sel][:, 0::3] if len(sel) else q[:, 0::3]
    ax.axhline(0.0, color=_rgb(COLOURS["ground"]), lw=2)
    ax.set_xlim(xs.min() - 0.2, xs.max() + 0.2)
    ax.set_aspect("equal")
    ax.set_xlabel("x along the slope [m]")
    ax.set_ylabel("y normal to the slope [m]")
    ax.set_title(f"{model.name}: one stride ({t1 - t0:.2f} s); R black, F red, O green, S blue")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def phase_portraits(model: Any, cs: Any, traj: dict[str, np.ndarray], path: Path) -> Path:
    """Angle against rate of each leg segment."""
    plt = _plt()
    legs = model.walker.legs if model.walker is not None else ()
    fig, ax = plt.subplots(figsize=FIGSIZE, dpi=DPI)
    for leg in legs:
        for e in leg.axis_segments:
            k = cs.index(model.element(e).nodes[1], "theta")
            ax.plot(traj["q"][:, k], traj["qd"][:, k], lw=0.8, label=f"{leg.label}: {e}")
    ax.set_xlabel("angle from the slope normal [rad]")
    ax.set_ylabel("rate [rad/s]")
    ax.set_title(f"{model.name}: phase portraits of the leg segments")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def energy_plot(traj: dict[str, np.ndarray], path: Path) -> Path:
    """Mechanical energy, cumulative losses and the balance error over time."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(2, 1, figsize=FIGSIZE, dpi=DPI, sharex=True)
    t = traj["t"]
    a1.plot(t, traj["E"] - traj["E"][0], label="E − E(0)")
    a1.plot(t, -traj["losses"], label="− losses (impacts, dampers, penalty)")
    a1.plot(t, traj["work"], label="actuator work")
    a1.set_ylabel("energy [J]")
    a1.legend(fontsize=7)
    a2.plot(t, traj["balance"], color="k", lw=0.8)
    a2.set_ylabel("balance error [J]")
    a2.set_xlabel("time [s]")
    a1.set_title("energy bookkeeping: E − E0 + losses − work = integrator error")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def step_asymmetry(steps: list, path: Path) -> Path:
    """Step length and step time of each step, per stance leg."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=FIGSIZE, dpi=DPI)
    for leg in sorted({s.stance for s in steps}):
        idx = [i for i, s in enumerate(steps) if s.stance == leg]
        a1.plot(idx, [steps[i].step_length_m for i in idx], "o-", ms=3, label=leg)
        a2.plot(idx, [steps[i].step_time_s for i in idx], "o-", ms=3, label=leg)
    a1.set_xlabel("step")
    a1.set_ylabel("step length [m]")
    a2.set_xlabel("step")
    a2.set_ylabel("step time [s]")
    a1.legend(title="stance leg", fontsize=7)
    fig.suptitle("per-leg step length and time (asymmetry)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_walk_pictures(sim: Any, result: Any, directory: str | Path) -> list[Path]:
    """All four pictures of a walk recorded with ``walk(..., record=True)``."""
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    traj = result.trajectory
    return [
        stick_strip(sim.model, sim.cs, traj, result.steps, d / "stride_strip.png"),
        phase_portraits(sim.model, sim.cs, traj, d / "phase_portraits.png"),
        energy_plot(traj, d / "energy_balance.png"),
        step_asymmetry(result.steps, d / "step_asymmetry.png"),
    ]
