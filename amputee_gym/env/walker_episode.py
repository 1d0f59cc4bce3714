"""``AmputeeWalk``'s episode bookkeeping beside the simulator's state, and its
per-episode parameter scaling (``randomize``).

:class:`Episode` holds what the episode accumulated, booked from the simulator's
located events (heel strikes with their impact losses, knee-stop engagements);
:func:`scale_parameters` scales the trunk's and feet's masses and the hydraulic's
damping by U(1 ± value) per episode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class Episode:
    """The env's bookkeeping of one episode, beside the simulator's state: the slope
    [rad], the time of the last heel strike [s], the hip's distance along the slope
    [m], the positive actuator and hydraulic work and the muscles' metabolic energy [J], the counts of heel strikes and
    knee-stop engagements, and where the stance foot was last pinned [m]."""

    slope: float = 0.0
    t_heel: float = 0.0
    distance: float = 0.0
    positive_work: float = 0.0
    hydraulic_work: float = 0.0
    metabolic_energy: float = 0.0
    heel_strikes: int = 0
    knee_events: int = 0
    stance_x: float = float("nan")

    @property
    def energy_spent(self) -> float:
        """Positive actuator work plus hydraulic dissipation [J]."""
        return self.positive_work + self.hydraulic_work

    def book_events(self, events: list) -> tuple[list[float], float]:
        """Book a control step's located events: each heel strike (its step length [m]
        from the last stance foot, its impact loss [J]) and knee-stop engagement.
        Returns the step lengths and the impact loss of the step."""
        step_lengths, impact_J = [], 0.0
        for ev in events:
            if ev.kind == "heel_strike":
                self.heel_strikes += 1
                impact_J += float(ev.data.get("impact_energy_loss_J", 0.0))
                self.t_heel = ev.t
                x_new = float(ev.data["x"])
                if math.isfinite(self.stance_x):
                    step_lengths.append(x_new - self.stance_x)
                self.stance_x = x_new
            elif ev.kind in ("knee_stop_on", "constraint_on"):
                self.knee_events += 1
        return step_lengths, impact_J


def scale_parameters(randomize: dict[str, float], model, cs, hydraulics: list, p: np.ndarray,
                     rng: np.random.Generator) -> None:
    """Scale the randomised parameters in ``p`` by U(1 ± value) (``randomize``: the
    trunk's mass through the body map's ``trunk``, each leg's foot segment's mass, the
    hydraulics' nominal c_flex and c_ext), drawing from ``rng`` in ``randomize``'s order."""
    for key, scale in randomize.items():
        w = model.walker
        if key == "hat_mass" and w.has_part("trunk") and f"{w.part('trunk')}.m" in cs.param_index:
            i = cs.param(f"{w.part('trunk')}.m")
            p[i] = cs.param_defaults[i] * rng.uniform(1 - scale, 1 + scale)
        elif key == "foot_mass":
            for foot in (leg.foot_segment for leg in w.legs):
                if foot is not None and f"{foot}.m" in cs.param_index:
                    i = cs.param(f"{foot}.m")
                    p[i] = cs.param_defaults[i] * rng.uniform(1 - scale, 1 + scale)
        elif key == "damping":
            for o in hydraulics:
                for c in ("c_flex", "c_ext"):
                    i = cs.param(f"{o.name}.{c}")
                    p[i] = cs.param_defaults[i] * rng.uniform(1 - scale, 1 + scale)
