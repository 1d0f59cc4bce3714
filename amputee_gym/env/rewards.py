"""The reward of ``AmputeeWalk-v1`` as a registry of named terms.

Per control step of length Δ the reward is ``Σ w_name · term_name(step)`` over the
terms whose weight is non-zero; the weights come from the env's
``reward_weights={name: weight}`` over :func:`default_weights`. Each weighted term is
reported in ``info["reward_terms"]``.

| name | term | unit | default weight |
|---|---|---|---|
| ``forward`` | ``v``: hip displacement along the slope over Δ, divided by Δ | m/s | 1.0 |
| ``energy`` | ``−(P_act⁺ + P_hyd) / (m g)``: positive actuator power and hydraulic dissipation, averaged over Δ, per body weight (so their ratio to ``v`` is a mechanical cost of transport) | m/s | 1.0 |
| ``metabolic`` | ``−E_met / (m g Δ)``: the muscles' metabolic energy over Δ (Umberger et al. 2003/2010, without the basal rate; ``EnergyLedger.metabolic``), per body weight and Δ, so that its ratio to ``v`` is a metabolic cost of transport (a walker with muscles; the env refuses a weight without them) | m/s | 0 |
| ``alive`` | 1 on every step that does not end in a fall | 1 | 0.1 |
| ``step_length`` | ``L²`` at each heel strike, ``L`` the new foot's distance ahead of the old stance foot clipped to [0, leg length]; summed over a walk it is ``L̄ ·`` distance, so at one speed it favours fewer, longer steps | m² | 0 |
| ``impact`` | ``−ΔT_impact / (m g Δ)``: the kinetic energy the step's heel strikes took, per body weight and Δ | m/s | 0 |
| ``lead`` | ``−M_g / (m g)`` in single stance: gravity's moment about the stance foot at the step's end, per body weight; on level ground the centre of mass's lead over the stance foot | m | 0 |
| ``upright`` | ``−θ_HAT²``: the trunk's squared angle from the vertical (envs with a trunk) | rad² | 0 |
| ``speed_tracking`` | ``−|v − v_cmd|``: the hip speed's distance from the commanded speed (``target_speed_m_s`` of the trunk env; the env refuses a weight without it) | m/s | 0 |
| ``step_symmetry`` | ``−Σ 2|t₂ − t₁|/(t₁ + t₂)`` over the control step's heel strikes: each new step time t₂ against the step before, t₁ (the trunk env) | 1 | 0 |
| ``toe_clearance`` | ``−Σ min(1, max(0, 1 − h / 15 mm))`` over the swings that ended in the control step, h the foot's mid-swing clearance [m] (the trunk env's ``swing_clearances_m``; swings of under four control steps not counted) | 1 | 0 |

A new term is one function of a :class:`StepOutcome` and one :func:`register` call
(``docs/extending.md``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable

from ..finite import is_number

if TYPE_CHECKING:
    from ..solver.simulator import Simulator


@dataclass
class StepOutcome:
    """What one control step did, as the reward terms read it: its numbers, the
    simulator at the step's end (``sim``: its state, ``aux()``, ``energies()``; to be
    read, not changed), and ``measured``, the env's measures that the weighted terms
    declared they read (``register(..., reads=...)``), by name."""

    sim: "Simulator"
    dt_s: float
    velocity_m_s: float
    positive_work_J: float
    hydraulic_work_J: float
    weight_N: float
    leg_length_m: float
    step_lengths_m: list[float] = field(default_factory=list)
    impact_loss_J: float = 0.0
    #: False when the step ends in a fall (not on a solver failure)
    healthy: bool = True
    #: the episode's commanded speed [m/s], None where the env commands none
    target_speed_m_s: float | None = None
    #: measure name -> value, for the measures the weighted terms read
    measured: dict[str, Any] = field(default_factory=dict)
    #: the muscles' metabolic energy over the step [J] (0 without muscles)
    metabolic_J: float = 0.0


@dataclass(frozen=True)
class RewardTerm:
    """A named reward term: ``fn(outcome) -> value``, in ``unit``; ``reads`` names the
    env's measures it reads from ``outcome.measured``, each an env method of that name
    (an env without one refuses a non-zero weight)."""

    name: str
    fn: Callable[[StepOutcome], float]
    unit: str
    default_weight: float
    doc: str
    reads: tuple[str, ...] = ()


#: term name -> RewardTerm, in the order the reward sums them
REWARD_TERMS: dict[str, RewardTerm] = {}


def register(name: str, unit: str, default_weight: float = 0.0, reads: tuple[str, ...] = ()):
    """Decorator: register ``fn(outcome) -> float`` as the reward term ``name``
    (``reads``: the env measures it reads from ``outcome.measured``)."""
    if isinstance(reads, str) or not all(isinstance(r, str) and r.isidentifier() for r in reads):
        raise ValueError(f"register({name!r}): reads={_short(reads)} must be a tuple of measure names (env methods)")

    def deco(fn: Callable[[StepOutcome], float]) -> Callable[[StepOutcome], float]:
        if name in REWARD_TERMS:
            raise ValueError(f"a reward term named {name!r} is registered already")
        REWARD_TERMS[name] = RewardTerm(name, fn, unit, float(default_weight), (fn.__doc__ or "").strip(),
                                        tuple(reads))
        return fn

    return deco


def unregister(name: str) -> None:
    """Remove the reward term ``name`` from the registry."""
    REWARD_TERMS.pop(name)


@register("forward", "m/s", 1.0)
def forward(o: StepOutcome) -> float:
    """Hip speed along the slope over the step [m/s]."""
    return o.velocity_m_s


@register("energy", "m/s", 1.0)
def energy(o: StepOutcome) -> float:
    """Positive actuator power plus hydraulic dissipation per body weight, negated [m/s]."""
    return -(o.positive_work_J / o.dt_s + o.hydraulic_work_J / o.dt_s) / o.weight_N


@register("metabolic", "m/s")
def metabolic(o: StepOutcome) -> float:
    """The muscles' metabolic power per body weight, negated [m/s] (a muscle walker's)."""
    return -o.metabolic_J / (o.dt_s * o.weight_N)


@register("alive", "1", 0.1)
def alive(o: StepOutcome) -> float:
    """1 unless the step ends in a fall."""
    return 1.0 if o.healthy else 0.0


@register("step_length", "m^2")
def step_length(o: StepOutcome) -> float:
    """Σ L² over the step's heel strikes, L clipped to [0, leg length] [m²]."""
    return float(sum(min(max(L, 0.0), o.leg_length_m) ** 2 for L in o.step_lengths_m))


@register("impact", "m/s")
def impact(o: StepOutcome) -> float:
    """Kinetic energy taken by the step's heel strikes per body weight and step, negated [m/s]."""
    return -(o.impact_loss_J / (o.weight_N * o.dt_s))


@register("lead", "m", reads=("gravity_lead_m",))
def lead(o: StepOutcome) -> float:
    """−M_g/(m g) about the single stance foot at the step's end [m] (0 otherwise)."""
    return o.measured["gravity_lead_m"]


@register("upright", "rad^2", reads=("trunk_angle_rad",))
def upright(o: StepOutcome) -> float:
    """−θ_HAT² at the step's end: the trunk's squared angle from the vertical, negated [rad²]."""
    return -o.measured["trunk_angle_rad"] ** 2


@register("speed_tracking", "m/s", reads=("commanded_speed_m_s",))
def speed_tracking(o: StepOutcome) -> float:
    """−|v − v_cmd|: the hip speed's distance from the commanded speed, negated [m/s] (0 without a command)."""
    return 0.0 if o.target_speed_m_s is None else -abs(o.velocity_m_s - o.target_speed_m_s)


@register("step_symmetry", "1", reads=("step_time_pairs_s",))
def step_symmetry(o: StepOutcome) -> float:
    """−Σ 2|t₂ − t₁|/(t₁ + t₂) over the control step's heel strikes, t₂ the step [s] a
    strike ends and t₁ the one before: each pair's step-time symmetry index as a
    fraction, negated [1]."""
    return -sum(2.0 * abs(b - a) / (a + b) for a, b in o.measured["step_time_pairs_s"])


#: the mid-swing clearance [m] below which the ``toe_clearance`` term charges a swing
CLEARANCE_TARGET_M = 0.015


@register("toe_clearance", "1", reads=("swing_clearances_m",))
def toe_clearance(o: StepOutcome) -> float:
    """−Σ min(1, max(0, 1 − h / 15 mm)) over the swings that ended in the control step,
    h each swing's mid-swing clearance of the foot above the ground [m]: 0 for a foot
    that clears 15 mm (:data:`CLEARANCE_TARGET_M`), −1 for one that reaches the ground
    in mid-swing. A swing is the foot's time at or below the load threshold of a heel
    strike (20 N); one of under four control steps has no clearance and costs nothing [1]."""
    return -sum(min(1.0, max(0.0, 1.0 - h / CLEARANCE_TARGET_M))
                for _f, h in o.measured["swing_clearances_m"] if math.isfinite(h))


def default_weights() -> dict[str, float]:
    """Every registered term's default weight (terms registered later included)."""
    return {name: t.default_weight for name, t in REWARD_TERMS.items()}


#: the largest weight of a reward term: the terms are of order 1 per step, so a larger
#: weight only scales the reward towards overflow
MAX_REWARD_WEIGHT = 1e6


#: per-term keywords the env refuses -> their key in ``reward_weights``
RENAMED_KEYWORDS = {"forward_reward_weight": "forward", "energy_cost_weight": "energy", "alive_bonus": "alive",
                    "step_length_reward_weight": "step_length", "impact_loss_weight": "impact",
                    "lead_reward_weight": "lead"}


def resolve_weights(weights: dict[str, Any] | None) -> dict[str, float]:
    """The weights in force: the registry's defaults overridden by ``weights``; every
    weight a finite number >= 0, every name a registered term."""
    if weights is None:
        weights = {}
    if not isinstance(weights, dict):
        raise ValueError(f"reward_weights={_short(weights)} must be a mapping of term name to weight; terms: "
                         f"{list(REWARD_TERMS)}")
    out = {name: t.default_weight for name, t in REWARD_TERMS.items()}
    for name, w in weights.items():
        if not isinstance(name, str) or name not in REWARD_TERMS:
            raise ValueError(f"reward_weights: unknown term {_short(name)}; terms: {list(REWARD_TERMS)}")
        if not (is_number(w) and 0 <= w <= MAX_REWARD_WEIGHT):
            raise ValueError(f"reward_weights[{name!r}] = {_short(w)} must be a finite number in "
                             f"[0, {MAX_REWARD_WEIGHT:g}] (the term's sign is built in; its unit is "
                             f"{REWARD_TERMS[name].unit})")
        out[name] = float(w)
    return out


def _short(v: Any) -> str:
    """A bounded ``repr(v)`` for messages."""
    import reprlib

    r = reprlib.Repr()
    r.maxstring = r.maxother = 40
    return r.repr(v)


class Reward:
    """The weighted sum of the registered terms with non-zero weight."""

    def __init__(self, weights: dict[str, float]):
        self.weights = dict(weights)
        self._terms = [(REWARD_TERMS[n], w) for n, w in self.weights.items() if w != 0.0]
        #: the measures the weighted terms read, each once, in the terms' order
        self.reads = tuple(dict.fromkeys(r for t, _w in self._terms for r in t.reads))

    def weight(self, name: str) -> float:
        """The weight of term ``name`` (0 where it is not weighted)."""
        return next((w for t, w in self._terms if t.name == name), 0.0)

    def check_model(self, model: Any) -> None:
        """Refuse a non-zero ``metabolic`` weight on a model without muscle elements."""
        if self.weight("metabolic") and not any(el.MUSCLE for el in model.elements):
            raise ValueError(f"reward_weights['metabolic']: model {model.name!r} has no muscles (elements M or MD), "
                             "so no metabolic energy; weight it on a muscle walker such as 'amputee_walker_muscle'")

    def check_env(self, env: Any) -> None:
        """Refuse a non-zero weight on a term that reads a measure ``env`` lacks."""
        for t, _w in self._terms:
            missing = [r for r in t.reads if not callable(getattr(env, r, None))]
            if missing:
                usable = [n for n, rt in REWARD_TERMS.items() if all(callable(getattr(env, r, None))
                                                                      for r in rt.reads)]
                raise ValueError(f"reward_weights[{t.name!r}]: {type(env).__name__} has no {missing[0]}(); the terms "
                                 f"it can weight are {usable}")

    def __call__(self, o: StepOutcome) -> tuple[float, dict[str, float]]:
        """(reward, {name: weighted term})."""
        terms = {t.name: w * t.fn(o) for t, w in self._terms}
        return float(sum(terms.values())), terms
