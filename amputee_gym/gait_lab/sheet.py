"""The clinical gait sheet: each joint's angle, moment and power over the gait cycle
and the ground reaction forces, both sides against the speed-matched able-bodied band,
with the curve measures of the human-likeness section.

:func:`joint_cycles` cuts an episode's joint kinetics (:mod:`.joint_kinetics`) and the
feet's forces into strides (:func:`~.cycle.normalise_strides`) and matches the
normative curves (Schwartz et al. 2008, children, by dimensionless speed).
:func:`curve_likeness` measures each mean curve against its band: the share of the
cycle inside the mean ± 2 SD, the RMS distance from the mean (the Gait Variable Score
of Baker et al. 2009 for an angle), and the Gait Profile Score of each side over its
sagittal angles. :func:`sheet_png` draws the sheet.

The model has no pelvis, so its hip angle is the thigh against the trunk (the HAT);
it is measured against the reference's hip flexion, the thigh against the pelvis: the
HAT stands in for the pelvis, which the normative pelvis tilts about 10° forward of
the laboratory vertical. The Gait Profile Score here is over the three sagittal angles
the model has (hip, knee, ankle) of the score's nine, and is named so
(``gait_profile_score_sagittal_deg``): it is not comparable with a published
nine-variable score.
"""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .cycle import CycleCurves, normalise_strides
from .normative import dimensionless_speed, load_table, speed_class

JOINTS = ("hip", "knee", "ankle")
#: the curves drawn and measured: (key in the kinetics, title, unit, the normative keys)
VARIABLES = (("angle_deg", "angle", "deg", {"hip": "hip_flexion_deg", "knee": "knee_flexion_deg",
                                           "ankle": "ankle_dorsiflexion_deg"}),
             ("moment_Nm_kg", "moment", "N·m/kg", {"hip": "hip_extensor_moment_Nm_kg",
                                                   "knee": "knee_extensor_moment_Nm_kg",
                                                   "ankle": "ankle_plantarflexor_moment_Nm_kg"}),
             ("power_W_kg", "power", "W/kg", {"hip": "hip_power_W_kg", "knee": "knee_power_W_kg",
                                              "ankle": "ankle_power_W_kg"}))
LABELS = {("hip", "angle_deg"): "flexion +", ("knee", "angle_deg"): "flexion +",
          ("ankle", "angle_deg"): "dorsiflexion +", ("hip", "moment_Nm_kg"): "extensor +",
          ("knee", "moment_Nm_kg"): "extensor +", ("ankle", "moment_Nm_kg"): "plantarflexor +",
          ("hip", "power_W_kg"): "generation +", ("knee", "power_W_kg"): "generation +",
          ("ankle", "power_W_kg"): "generation +"}
FORCES = (("vertical", "grf_vertical_BW", "vertical force"), ("fore_aft", "grf_fore_aft_BW", "fore-aft force"))
SIDE_COLOURS = {"intact": "tab:blue", "prosthetic": "tab:red"}
#: a band's half-width for the curve measures, in SD
BAND_SD = 2.0
#: the push-off window: from this share of the band's foot off to this many per cent
#: of the cycle after it
CYCLE_PUSH_OFF_PCT = (0.5, 10.0)


@dataclass
class Band:
    """A normative curve every 2 % of the cycle (``pct``): ``mean`` and ``sd``, in the
    curve's unit (deg, N·m/kg, W/kg or BW)."""

    pct: np.ndarray
    mean: np.ndarray
    sd: np.ndarray


@dataclass
class JointCycles:
    """Per side, per curve (``hip.angle_deg``, ..., ``force.vertical``, and without a
    band ``force.heel_vertical``, ``force.ball_vertical``, ``stop.knee_moment_Nm_kg``),
    the strides' :class:`~.cycle.CycleCurves`; the matched :class:`Band` of each banded
    curve; the speed class, the gait's speed [m/s] and dimensionless speed, the band's
    foot off [% of the cycle] and the body's path over a stride."""

    curves: dict[str, dict[str, CycleCurves]]
    bands: dict[str, Band]
    speed_class: str
    speed_m_s: float
    v_hat: float
    foot_off_pct: float
    #: the centre of mass's vertical excursion [m] and the trunk's pitch range [deg] per stride
    body_path: dict[str, float] | None = None


def _bands(v_hat: float) -> tuple[dict[str, Band], str, float]:
    tab = load_table()
    name = speed_class(v_hat, tab)
    c = tab["speed_classes"][name]
    pct = np.asarray(tab["pct"], dtype=float)
    out = {}
    for var, _t, _u, keys in VARIABLES:
        for j in JOINTS:
            out[f"{j}.{var}"] = Band(pct, np.asarray(c[keys[j]]["mean"], dtype=float),
                                     np.asarray(c[keys[j]]["sd"], dtype=float))
    for key, col, _t in FORCES:
        out[f"force.{key}"] = Band(pct, np.asarray(c[col]["mean"], dtype=float), np.asarray(c[col]["sd"], dtype=float))
    return out, name, float(c["cycle_events_pct"]["foot_off_pct"]["mean"])


def joint_cycles(tracker, report: dict, mass_kg: float, every: int = 2) -> JointCycles:
    """The episode of a :class:`~.contact_walker.ContactGaitTracker` over the gait
    cycle: joint angles, moments and powers (per body mass ``mass_kg`` [kg]) and each
    foot's forces per body weight, cut at the side's heel strikes."""
    t_k, kin = tracker.joint_curves(mass_kg, every)
    gs = tracker.gait_samples()
    t_all, ch = tracker.sim.samples.arrays()
    weight = mass_kg * tracker.sim.model.gravity
    v = float(report.get("speed_m_s", float("nan")))
    model = tracker.sim.model
    v_hat = dimensionless_speed(v, model.walker.leg_length_m, model.gravity) if np.isfinite(v) else float("nan")
    bands, name, foot_off = _bands(v_hat)
    curves: dict[str, dict[str, CycleCurves]] = {}
    for side, ev in tracker.events.items():
        hs = [t for t, _ in ev.heel_strikes]
        per: dict[str, CycleCurves] = {}
        for j in JOINTS:
            for var, *_ in VARIABLES:
                per[f"{j}.{var}"] = normalise_strides(t_k, kin[f"{j}_{side}"][var], hs, ev.toe_offs)
        ls = gs.legs[side]
        per["force.vertical"] = normalise_strides(gs.t_s, np.asarray(ls.normal_force_N) / weight, hs, ev.toe_offs)
        per["force.fore_aft"] = normalise_strides(gs.t_s, np.asarray(ls.fore_aft_force_N) / weight, hs, ev.toe_offs)
        # the sources apart: the heel's and the ball's vertical force, the knee stop's moment
        for k, part in enumerate(("heel", "ball")):
            if f"{side}.fn{k}" in ch:
                per[f"force.{part}_vertical"] = normalise_strides(t_all, ch[f"{side}.fn{k}"] / weight, hs, ev.toe_offs)
        if f"{side}.knee_stop" in ch:  # its torque on the shank is the knee's extensor moment
            sign = tracker.knee_stop_sign[side]
            per["stop.knee_moment_Nm_kg"] = normalise_strides(t_all, sign * ch[f"{side}.knee_stop"] / mass_kg, hs,
                                                              ev.toe_offs)
        curves[side] = per
    return JointCycles(curves, bands, name, v, v_hat, foot_off, _body_path(tracker, t_k, every))


def _body_path(tracker, t_k: np.ndarray, every: int) -> dict[str, float]:
    """The centre of mass's vertical excursion [m] and the trunk's pitch range [deg],
    each the mean over the strides of the intact side of its range within the stride."""
    kin = tracker.kinetics
    t, ch = tracker.sim.samples.arrays()
    keep = np.arange(0, len(t), max(int(every), 1))
    names = tracker.sim.cs.z_names
    z = np.stack([ch[f"z.{n}"][keep] for n in names], axis=1)
    p = tracker.sim.state.p
    com_y = np.array([kin.centre_of_mass(zk, p)[1] for zk in z])
    trunk = z[:, names.index(f"{tracker.sim.model.element(tracker.sim.model.walker.part('trunk')).centre}.theta")]
    ev = tracker.events.get("intact") or next(iter(tracker.events.values()), None)
    hs = [t0 for t0, _ in ev.heel_strikes] if ev is not None else []
    exc, pitch = [], []
    for t0, t1 in zip(hs, hs[1:]):
        w = (t_k >= t0) & (t_k <= t1)
        if w.sum() > 2:
            exc.append(float(np.ptp(com_y[w])))
            pitch.append(float(np.degrees(np.ptp(trunk[w]))))
    mean = lambda xs: float(np.mean(xs)) if xs else float("nan")  # noqa: E731
    return {"com_vertical_excursion_m": mean(exc), "trunk_pitch_range_deg": mean(pitch)}


def curve_likeness(cycles: JointCycles) -> dict:
    """Per side and curve: ``inside_band_pct`` (the share of the cycle where the mean
    curve lies within the band's mean ± 2 SD [%]), ``rms`` (its RMS distance from the
    band's mean, in the curve's unit) and, for the vertical force, ``correlation``
    (Pearson's r with the band's mean); per side the sagittal Gait Profile Score [deg]
    over the hip, knee and ankle angles (Baker et al. 2009: the RMS of their Gait
    Variable Scores; three of its nine variables); the intact ankle's push-off power
    against the band's peak, and the body's path (unjudged), rows as
    :func:`~.human_likeness.human_likeness` gives them. NaN where a side has no stride."""
    out: dict = {"speed_class": cycles.speed_class, "curves": {}, "gait_profile_score_sagittal_deg": {}}
    for side, per in cycles.curves.items():
        rows = {}
        gvs = []
        for key, cv in per.items():
            b = cycles.bands.get(key)
            if b is None:
                continue
            ours = np.interp(b.pct, cv.pct, cv.mean) if len(cv.strides) else np.full(len(b.pct), np.nan)
            inside = (np.abs(ours - b.mean) <= BAND_SD * b.sd)[b.pct < 100.0]  # 100 % is 0 % again
            row = {"inside_band_pct": float(100.0 * inside.mean()) if np.all(np.isfinite(ours)) else float("nan"),
                   "rms": float(np.sqrt(np.mean((ours - b.mean) ** 2))), "strides": int(len(cv.strides))}
            if key == "force.vertical":
                row["correlation"] = float(np.corrcoef(ours, b.mean)[0, 1]) if np.all(np.isfinite(ours)) \
                    else float("nan")
            if key.endswith(".angle_deg"):
                gvs.append(row["rms"])
            rows[key] = row
        out["curves"][side] = rows
        out["gait_profile_score_sagittal_deg"][side] = float(np.sqrt(np.mean(np.square(gvs))))
    # the intact ankle's push-off: its mean curve's peak power in the second half of stance
    # and the first tenth of swing, against the band's peak (which lies there)
    b = cycles.bands["ankle.power_W_kg"]
    k = int(np.argmax(b.mean))
    cv = cycles.curves.get("intact", {}).get("ankle.power_W_kg")
    window = (CYCLE_PUSH_OFF_PCT[0] * cycles.foot_off_pct, cycles.foot_off_pct + CYCLE_PUSH_OFF_PCT[1])
    value = float("nan")
    if cv is not None and len(cv.strides):
        value = float(np.nanmax(cv.mean[(cv.pct >= window[0]) & (cv.pct <= window[1])]))
    out["peak_ankle_power_intact_W_kg"] = {
        "value": value, "low": float(b.mean[k] - BAND_SD * b.sd[k]), "high": float(b.mean[k] + BAND_SD * b.sd[k]),
        "unit": "W/kg", "source": f"Schwartz et al. (2008), the '{cycles.speed_class}' class",
        "reference": (f"the ankle's push-off power, {b.mean[k]:.2f} +- {b.sd[k]:.2f} W/kg at {b.pct[k]:g} % of "
                      "the cycle"),
        "inside": None if not np.isfinite(value) else bool(abs(value - b.mean[k]) <= BAND_SD * b.sd[k])}
    for key, unit, what in (("com_vertical_excursion_m", "m", "the centre of mass's vertical excursion per stride"),
                            ("trunk_pitch_range_deg", "deg", "the trunk's pitch range per stride")):
        v = (cycles.body_path or {}).get(key, float("nan"))
        out[key] = {"value": float(v), "low": float("nan"), "high": float("nan"), "unit": unit,
                    "source": "no reference read in its source", "reference": what, "inside": None}
    return out


def able_bodied_curve_likeness(cycles: JointCycles) -> dict:
    """:func:`curve_likeness` of a walker of two intact legs (the able-bodied twin): its
    curves per side, and each side's ankle push-off as ``peak_ankle_power_<side>_W_kg``."""
    out = curve_likeness(cycles)
    out.pop("peak_ankle_power_intact_W_kg")
    for side in cycles.curves:
        one = curve_likeness(dataclasses.replace(cycles, curves={"intact": cycles.curves[side]}))
        out[f"peak_ankle_power_{side}_W_kg"] = one["peak_ankle_power_intact_W_kg"]
    return out


def sheet_png(cycles: JointCycles, path: str | Path, title: str = "") -> Path:
    """Draw the sheet to the PNG ``path``: rows angle, moment, power and the forces,
    columns hip, knee, ankle; both sides over the band (mean ± 2 SD)."""
    from .plots import pyplot, save_figure

    plt = pyplot()
    fig, axes = plt.subplots(4, 4, figsize=(13.0, 10.0), dpi=90, sharex=True)
    cells = [[(f"{j}.{var}", f"{j} {t} [{u}], {LABELS[(j, var)]}") for j in JOINTS] + [(None, "")]
             for var, t, u, _k in VARIABLES]
    cells.append([(f"force.{k}", f"{t} [BW]") for k, _c, t in FORCES]
                 + [("force.heel_vertical", "heel (solid) and ball (dashed) vertical force [BW]"),
                    ("stop.knee_moment_Nm_kg", "knee stop moment [N·m/kg], extensor +")])
    for r, row in enumerate(cells):
        for c, (key, name) in enumerate(row):
            ax = axes[r][c]
            if key is None:
                ax.axis("off")
                continue
            b = cycles.bands.get(key)
            if b is not None:
                ax.fill_between(b.pct, b.mean - BAND_SD * b.sd, b.mean + BAND_SD * b.sd, color="0.85", lw=0,
                                label="able-bodied ±2 SD")
                ax.plot(b.pct, b.mean, color="0.45", lw=1, ls="--")
            ax.axvline(cycles.foot_off_pct, color="0.6", lw=0.8, ls=":")
            for side, per in cycles.curves.items():
                colour = SIDE_COLOURS.get(side, "tab:green")
                ball = ("force.ball_vertical", "--") if key == "force.heel_vertical" else (None, "")
                for k2, ls in ((key, "-"), ball):
                    cv = per.get(k2) if k2 else None
                    if cv is not None and len(cv.strides):
                        ax.plot(cv.pct, cv.mean, color=colour, lw=1.6 if ls == "-" else 1.2, ls=ls,
                                label=f"{side} ({len(cv.strides)} strides)" if ls == "-" else None)
                cv = per.get(key)
                if cv is not None and len(cv.strides) and np.isfinite(cv.toe_off_pct):
                    ax.axvline(cv.toe_off_pct, color=colour, lw=0.8, ls=":")
            ax.set_title(name, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.set_xlim(0, 100)
            if r == 3:
                ax.set_xlabel("gait cycle from heel strike [%]", fontsize=8)
            if r == 0 and c == 0:
                handles, labels = ax.get_legend_handles_labels()
                axes[0][3].legend(handles, labels, fontsize=7, loc="upper left")
    like = curve_likeness(cycles)
    gps = ", ".join(f"{s} {v:.1f}°" for s, v in like["gait_profile_score_sagittal_deg"].items())
    lines = ["sagittal Gait Profile Score (hip, knee, ankle):", f"  {gps}", "",
             "share of the cycle inside the band [%], intact / prosthetic:"]
    banded = [k for k in next(iter(like["curves"].values()), {})]
    for k in banded:
        lines.append(f"  {k}: " + " / ".join(f"{like['curves'][s][k]['inside_band_pct']:.0f}"
                                             for s in like["curves"]))
    bp = cycles.body_path or {}
    exc_cm = 100 * bp.get("com_vertical_excursion_m", float("nan"))
    lines += ["", f"centre of mass, vertical excursion: {exc_cm:.1f} cm",
              f"trunk pitch range: {bp.get('trunk_pitch_range_deg', float('nan')):.1f}°"]
    axes[1][3].text(0.0, 1.0, "\n".join(lines), fontsize=7, va="top", transform=axes[1][3].transAxes)
    sub = (f"{cycles.speed_m_s:.3f} m/s, v/√(gl) = {cycles.v_hat:.3f}; band: Schwartz et al. 2008 (children), "
           f"'{cycles.speed_class}' walks; dotted: foot off; hip against the trunk (the model has no pelvis)")
    return save_figure(fig, path, title, sub)
