"""The gait lab on a walker whose feet touch the ground through contact elements (G).

A foot's heel strike and toe-off are where the summed normal force of its contacts
rises to and falls below 20 N (:data:`~.measures.TOE_OFF_FORCE_N`), located by linear
interpolation between the simulator's solver steps (``docs/gait_measures.md``); where
it landed is its heel contact's x at the strike. A stumble is a touch of the swing
foot that stays below the threshold, or stays above it for less than
:data:`~.measures.MIN_STANCE_S` (a scuff, which begins no stance). The simulator copies, after every solver step,
each contact's normal force, fore-aft force and penetration, and each leg's thigh and
shank angles (:class:`~amputee_gym.solver.samples.StepSamples`); the positive work per
actuator comes from the energy ledger (``EnergyLedger.positive_work``, step by step).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from ..solver.samples import StepSamples, aux_channel
from ..solver.state import State
from .human_likeness import able_bodied_likeness, human_likeness
from .measures import (TOE_OFF_FORCE_N, Energetics, GaitSamples, LegEvents, LegSamples, contact_from_force, gait_report,
                       short_touches)
from .walker import walker_sides


class ContactGaitTracker:
    """Per-leg samples of one walk of a contact-foot walker, and their gait report."""

    def __init__(self, sim: Any):
        self.sim = sim
        model, cs = sim.model, sim.cs
        self.sides = walker_sides(model)
        self._legs = {lg.foot: lg for lg in model.walker.legs}
        L = cs.aux_layout
        channels: dict[str, int] = {}
        #: per side, the sign that turns its knee stop's torque into its moment on the shank
        self.knee_stop_sign: dict[str, float] = {}
        for foot, side in self.sides.items():
            leg = self._legs[foot]
            for k, c in enumerate(leg.contacts):
                channels[f"{side}.fn{k}"] = L.index(f"{c}.normal_force")
                channels[f"{side}.fx{k}"] = L.index(f"{c}.grf_x")
                channels[f"{side}.delta{k}"] = L.index(f"{c}.delta")
            channels[f"{side}.heel_x"] = aux_channel(cs, "q", model.element(leg.contacts[0]).nodes[0], "x")
            thigh, shank = (set(model.element(seg).nodes) for seg in leg.segments[:2])
            for el in model.elements:  # the knee's stop: a joint limit between the thigh and the shank
                pair = set(el.nodes)
                if el.TYPE == "L" and len(pair & thigh) == 1 and len(pair & shank) == 1:
                    channels[f"{side}.knee_stop"] = L.index(f"{el.name}.torque")
                    # +τ on the first node: on the shank +τ when the shank is the first
                    self.knee_stop_sign[side] = 1.0 if el.nodes[0] in shank else -1.0
            channels[f"{side}.thigh"] = aux_channel(cs, "q", model.element(leg.segments[0]).nodes[1], "theta")
            channels[f"{side}.shank"] = aux_channel(cs, "q", model.element(leg.segments[1]).nodes[1], "theta")
        # the coordinates z and their rates, for the joint kinetics
        self._z_names = list(cs.z_names)
        for name in self._z_names:
            node, coord = name.rsplit(".", 1)
            channels[f"z.{name}"] = aux_channel(cs, "q", node, coord)
            channels[f"zd.{name}"] = aux_channel(cs, "qd", node, coord)
        self.channels = channels
        #: it samples every solver step (the walker tracker's flag; a contact walker's tracker always does)
        self.sampling = True
        #: the muscles' runtime parameters (excitation, activation, fibre length), which
        #: change at every solver step: kept with each sample, for the joint kinetics
        self._muscle_params = np.array([cs.param(f"{el.name}.{k}") for el in model.elements if el.MUSCLE
                                        for k in ("excitation", "activation", "fiber_length")], dtype=np.intp)
        sim.samples = StepSamples(cs, channels, self._muscle_params)
        self._work0: tuple[float, ...] = ()
        self._metabolic0 = 0.0
        #: whether the walker has muscles, whose metabolic energy the report books
        self.has_muscles = any(el.MUSCLE for el in sim.model.elements)
        #: (first sample index, the parameters the samples from there on ran with)
        self._p_marks: list[tuple[int, np.ndarray]] = []
        self._kinetics = None
        #: the last joint curves, under the record's length and end and their arguments
        self._curves: tuple | None = None

    def reset_streams(self, state: State) -> None:
        """Start a new record at ``state`` (sampled)."""
        self.sim.samples.clear()
        self.sim.samples.take_state(state)
        self._work0 = tuple(state.energy.positive_work)
        self._metabolic0 = state.energy.metabolic
        self._p_marks = [(0, np.array(state.p, dtype=float))]
        self._curves = None

    def before_advance(self, p: np.ndarray) -> None:
        """Note the parameters ``p`` (the controls included) that the coming solver
        steps run with."""
        self._p_marks.append((len(self.sim.samples), np.array(p, dtype=float)))
        self._curves = None

    @property
    def kinetics(self):
        """The walker's joints (:class:`~.joint_kinetics.JointKinetics`), built on first use."""
        if self._kinetics is None:
            from ..model.placing import place
            from .joint_kinetics import JointKinetics

            self._kinetics = JointKinetics(self.sim.model, self.sim.cs, place(self.sim.model))
        return self._kinetics

    def joint_curves(self, mass_kg: float, every: int = 2) -> tuple[np.ndarray, dict[str, dict[str, np.ndarray]]]:
        """(times [s], each joint's angle [deg], moment and power per body mass
        ``mass_kg`` [N·m/kg, W/kg]) at every ``every``-th solver step of the record
        (:mod:`.joint_kinetics`; about 0.2 ms a sample)."""
        t, ch = self.sim.samples.arrays()
        key = (len(t), float(t[-1]) if len(t) else 0.0, float(mass_kg), max(int(every), 1))
        if self._curves is not None and self._curves[0] == key:  # the report's sheet and targets read them both
            return self._curves[1]
        keep = np.arange(0, len(t), key[3])
        z = np.stack([ch[f"z.{n}"][keep] for n in self._z_names], axis=1)
        zd = np.stack([ch[f"zd.{n}"][keep] for n in self._z_names], axis=1)
        out = t[keep], self.kinetics.curves(z, zd, self.sample_params(keep), mass_kg)
        self._curves = (key, out)
        return out

    def sample_params(self, keep: np.ndarray) -> np.ndarray:
        """The runtime parameters at the samples ``keep`` (indices), one row each: a sample
        is the end of a solver step, and those from a mark on (:meth:`before_advance`) ran
        with its parameters; the muscles' states are each sample's own."""
        which = np.searchsorted(np.array([k for k, _ in self._p_marks]), keep, side="right") - 1
        p = np.stack([self._p_marks[i][1] for i in which])
        if len(self._muscle_params):
            p[:, self._muscle_params] = self.sim.samples.param_values()[keep]
        return p

    @property
    def events(self) -> dict[str, LegEvents]:
        """Each side's heel strikes, toe-offs and stumbles so far (as
        :class:`~.walker.WalkerGaitTracker` gives them, for the gait-cycle picture)."""
        t, ch = self.sim.samples.arrays()
        return self.legs(t, ch)

    def legs(self, t: np.ndarray, ch: dict[str, np.ndarray]) -> dict[str, LegEvents]:
        """Each side's heel strikes, toe-offs and stumbles from the sampled forces."""
        out = {}
        for foot, side in self.sides.items():
            n = len(self._legs[foot].contacts)
            fn = sum(ch[f"{side}.fn{k}"] for k in range(n))
            strikes, offs = contact_from_force(t, fn, TOE_OFF_FORCE_N)
            # a walk that starts standing: the foot is loaded from the first sample
            if len(fn) and fn[0] >= TOE_OFF_FORCE_N:
                strikes = [s for s in strikes if s > t[0]]
            hx = ch[f"{side}.heel_x"]
            ev = LegEvents(heel_strikes=[(s, float(np.interp(s, t, hx))) for s in strikes], toe_offs=list(offs))
            touching = fn > 0.0
            starts = np.flatnonzero(touching[1:] & ~touching[:-1]) + 1
            for i in starts:  # touches that end before the force reaches the threshold
                j = i
                while j < len(fn) and touching[j] and fn[j] < TOE_OFF_FORCE_N:
                    j += 1
                if j < len(fn) and not touching[j]:
                    ev.stumbles.append(float(t[i]))
            ev.stumbles = sorted(ev.stumbles + [s for s in short_touches(t, fn) if s > t[0]])
            out[side] = ev
        return out

    def gait_samples(self, t: np.ndarray | None = None, ch: dict[str, np.ndarray] | None = None) -> GaitSamples:
        """The samples as the measures read them (of the record so far by default)."""
        if t is None or ch is None:
            t, ch = self.sim.samples.arrays()
        legs = {}
        for foot, side in self.sides.items():
            n = len(self._legs[foot].contacts)
            height = -np.max(np.stack([ch[f"{side}.delta{k}"] for k in range(n)]), axis=0)
            thigh = ch[f"{side}.thigh"]
            legs[side] = LegSamples(
                foot_height_m=height, knee_flexion_rad=thigh - ch[f"{side}.shank"], thigh_angle_rad=thigh,
                normal_force_N=sum(ch[f"{side}.fn{k}"] for k in range(n)),
                fore_aft_force_N=sum(ch[f"{side}.fx{k}"] for k in range(n)))
        return GaitSamples(t, legs)

    def report(self, hydraulic_J: float, distance_m: float, total_mass_kg: float | None = None,
               kinetics: bool = False, metabolic_J: float | None = None) -> dict:
        """The gait report of the record so far (:func:`~.measures.gait_report`), with the
        leg length [m], the body weight [N] and, for an amputee walker, its
        ``human_likeness`` (:mod:`.human_likeness`); ``total_mass_kg``: the body's mass
        [kg] for the cost of transport and the forces per body weight (default: the
        model's); ``kinetics``: with the joints' angles, moments and powers over the gait
        cycle measured against their normative curves (``human_likeness["curves"]``,
        ``["gait_profile_score_sagittal_deg"]``: :func:`~.sheet.curve_likeness`; about 0.2 ms a
        sample of every second solver step) and the reflex person's targets stride by stride
        (``targets``: :func:`~.targets.gait_targets`); ``metabolic_J``: a walker with muscles' metabolic
        energy [J] over the episode (default: the ledger's since the record began)."""
        t, ch = self.sim.samples.arrays()
        cs, m = self.sim.cs, self.sim.model
        now = self.sim.state.energy.positive_work
        base = self._work0 or (0.0,) * len(now)
        work = {name: float(a - b) for name, a, b in zip(cs.work_names, now, base)}
        mass = m.total_mass if total_mass_kg is None else float(total_mass_kg)
        if metabolic_J is None and self.has_muscles:
            metabolic_J = self.sim.state.energy.metabolic - self._metabolic0
        metabolic = float(metabolic_J) if self.has_muscles else None
        en = Energetics(work, float(hydraulic_J), mass, m.gravity, float(distance_m), metabolic) \
            if math.isfinite(distance_m) else None
        rep = gait_report(self.legs(t, ch), self.gait_samples(t, ch), en)
        rep["samples"] = len(self.sim.samples)
        rep["leg_length_m"] = float(m.walker.leg_length_m)
        rep["body_weight_N"] = mass * m.gravity
        if set(rep["sides"]) == {"intact", "prosthetic"}:
            rep["human_likeness"] = human_likeness(rep, rep["leg_length_m"], rep["body_weight_N"], m.gravity)
            if kinetics:
                from .sheet import curve_likeness, joint_cycles

                cycles = joint_cycles(self, rep, mass)
                rep["human_likeness"].update(curve_likeness(cycles))
        elif len(rep["sides"]) == 2:  # two legs, neither a prosthesis (walker_sides): the able-bodied twin
            rep["human_likeness"] = able_bodied_likeness(rep, rep["leg_length_m"], rep["body_weight_N"], m.gravity)
            if kinetics:
                from .sheet import able_bodied_curve_likeness, joint_cycles

                cycles = joint_cycles(self, rep, mass)
                rep["human_likeness"].update(able_bodied_curve_likeness(cycles))
        if kinetics and "human_likeness" in rep:
            from .targets import gait_targets

            rep["targets"] = gait_targets(self, mass, cycles.body_path)
        return rep
