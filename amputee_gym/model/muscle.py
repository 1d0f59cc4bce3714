"""M, a Hill muscle–tendon element across one or two joints (docs/physics.md §10).

The element pulls along its path with its tendon's force, F = F_max f_T(l_T / l_slack), with
l_T = l_MTU(q) − l_M cos α. The skeleton sees that force as the generalized force
−F ∂l̇_MTU/∂q̇, so that the moment arm about each joint is −∂l_MTU/∂φ and the muscle's power on
the skeleton is −F l̇_MTU, booked as actuator power (its positive work apart, under the
element's name). Inside the implicit step the tendon is a spring in q at the fibre length of
the step's start; after the step the fibre and the activation advance
(:class:`amputee_gym.solver.muscles.Muscles`, with :meth:`amputee_gym.muscle.MuscleTendonUnit.step`).

Path (Geyer & Herr 2010's joint geometry): with φ_j = θ_a − θ_b for the node pair of joint j,

    l_MTU = l_opt + l_slack + Σ_j s_j ρ_j r_j g_j(φ_j)

- ``arm_j`` = 0, a constant moment arm (the hip): g = φ − φ_ref;
- ``arm_j`` = 1, r(φ) = r_j cos(φ − φ_max) (the knee and the ankle):
  g = sin(φ − φ_max) − sin(φ_ref − φ_max);

``sign_j`` s = +1 where the muscle lengthens as φ_j grows, −1 where it shortens; ρ_j scales
the fibre's share of the length change (pennation and compliance, Geyer & Herr's ρ). So
l_MTU = l_opt + l_slack at every joint's φ_ref. The moment arm is −∂l_MTU/∂φ = −s ρ r(φ), ρ
included, so that the muscle's work on the skeleton is its tendon's force times its length
change; Geyer & Herr's model applies r(φ) F instead, which departs from that by 1/ρ.

Runtime parameters (``<name>.<key>``): ``excitation`` u ∈ [0, 1], the input; ``activation``
a ∈ [0, 1] and ``fiber_length`` l_M [m], the muscle's states, which live in the state's
parameter vector so that a saved state replays exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar

import sympy as sp

from .elements import Coordinates, Element, ElementError, GeneralizedForce, Stroke, register_element, time_derivative
from .functions import Clip, Pos

if TYPE_CHECKING:
    from ..muscle import MuscleTendonUnit, MetabolicMuscle

#: the runtime parameters that are the muscle's input and states
MUSCLE_STATE_KEYS = ("excitation", "activation", "fiber_length")
#: ranges of the path's numbers (a path of metres and radians)
_ARM_MAX_M = 0.5


@dataclass
class MuscleTendon(Element):
    """M, a muscle–tendon unit with Geyer & Herr's (2010) curves and first-order activation
    (``tau`` [s]); see the module's docstring. Nodes [a, b] for one joint, [a, b, c, d] for
    two (a biarticular muscle: joint 1 across (a, b), joint 2 across (c, d)).

    Parameters: ``max_isometric_force`` [N], ``optimal_fiber_length``,
    ``tendon_slack_length`` [m], ``max_contraction_velocity`` [l_opt/s],
    ``pennation_angle`` [rad] at l_opt, ``fiber_damping`` [F_max per v_max], ``tau`` [s];
    the path per joint j ∈ {1, 2}: ``r1`` [m], ``rho1`` [-], ``phi_ref1``, ``phi_max1``
    [rad], ``arm1`` (0 constant, 1 cosine), ``sign1`` (±1); the metabolic model's
    ``slow_twitch_ratio`` [-], ``specific_tension`` [Pa], ``density`` [kg/m³]; the
    start's ``activation`` [-]; and ``rigid_tendon`` (1: the tendon keeps its slack length,
    so that the fibre follows the path and its force, a f_L f_V + f_PE f_V − f_BE + β ṽ of
    Geyer & Herr's curves, is a force of q and q̇ inside the implicit step; 0: compliant)."""

    max_isometric_force: float = 1000.0
    optimal_fiber_length: float = 0.1
    tendon_slack_length: float = 0.2
    max_contraction_velocity: float = 12.0
    pennation_angle: float = 0.0
    fiber_damping: float = 0.01
    tau: float = 0.01
    r1: float = 0.05
    rho1: float = 1.0
    phi_ref1: float = 0.0
    phi_max1: float = 0.0
    arm1: float = 0.0
    sign1: float = 1.0
    r2: float = 0.0
    rho2: float = 1.0
    phi_ref2: float = 0.0
    phi_max2: float = 0.0
    arm2: float = 0.0
    sign2: float = 1.0
    slow_twitch_ratio: float = 0.5
    specific_tension: float = 0.25e6
    density: float = 1059.7
    activation: float = 0.01
    rigid_tendon: float = 0.0
    TYPE: ClassVar[str] = "M"
    N_NODES: ClassVar[tuple[int, ...]] = (2, 4)
    PARAMS: ClassVar[dict[str, str]] = {
        "max_isometric_force": "N", "optimal_fiber_length": "m", "tendon_slack_length": "m",
        "max_contraction_velocity": "optimal fibre lengths/s", "pennation_angle": "rad", "fiber_damping": "-",
        "tau": "s", "r1": "m", "rho1": "-", "phi_ref1": "rad", "phi_max1": "rad", "arm1": "0 or 1", "sign1": "+1 or -1",
        "r2": "m", "rho2": "-", "phi_ref2": "rad", "phi_max2": "rad", "arm2": "0 or 1", "sign2": "+1 or -1",
        "slow_twitch_ratio": "-", "specific_tension": "Pa", "density": "kg/m^3", "activation": "-",
        "rigid_tendon": "0 or 1",
    }
    SIGNED_PARAMS: ClassVar[frozenset[str]] = frozenset({"phi_ref1", "phi_max1", "sign1", "phi_ref2", "phi_max2",
                                                          "sign2"})
    DESCRIPTION: ClassVar[str] = "Hill muscle-tendon unit across one or two joints (Geyer & Herr 2010)"
    #: the curve set's name (amputee_gym.muscle.CURVE_SETS)
    CURVES: ClassVar[str] = "geyer_herr_2010"
    MUSCLE: ClassVar[bool] = True

    # ---- checks -----------------------------------------------------------------------
    def validate(self, where: str) -> None:
        """The unit's numbers as :class:`~amputee_gym.muscle.MuscleTendonUnit` checks them,
        and a path of moment arms in [0, 0.5] m with ``arm`` 0 or 1 and ``sign`` ±1."""
        super().validate(where)
        if not self.tau > 0:
            raise ElementError(f"{where}: tau = {self.tau} must be > 0 (s)")
        if not self.fiber_damping > 0:
            raise ElementError(f"{where}: fiber_damping = {self.fiber_damping} must be > 0 (a fibre without damping "
                               "has no velocity at zero activation)")
        try:
            self.unit()
            self.metabolic_muscle()
        except ValueError as exc:
            raise ElementError(f"{where}: {exc}") from None
        for j in self.joints:
            for key, ok, valid in ((f"arm{j}", getattr(self, f"arm{j}") in (0.0, 1.0), "0 (constant) or 1 (cosine)"),
                                   (f"sign{j}", getattr(self, f"sign{j}") in (-1.0, 1.0), "+1 or -1"),
                                   (f"r{j}", 0.0 <= getattr(self, f"r{j}") <= _ARM_MAX_M, f"[0, {_ARM_MAX_M}] m"),
                                   (f"rho{j}", 0.0 <= getattr(self, f"rho{j}") <= 1.0, "[0, 1]")):
                if not ok:
                    raise ElementError(f"{where}: {key} = {getattr(self, key)!r} must be {valid}")
        if not 0.0 <= self.activation <= 1.0:
            raise ElementError(f"{where}: activation = {self.activation} must lie in [0, 1]")
        if self.rigid_tendon not in (0.0, 1.0):
            raise ElementError(f"{where}: rigid_tendon = {self.rigid_tendon!r} must be 0 (compliant) or 1 (rigid)")
        if self.rigid_tendon and self.CURVES != "geyer_herr_2010":
            raise ElementError(f"{where}: rigid_tendon = 1 is the M element's (Geyer & Herr's curves); an MD "
                               "element's tendon is compliant")

    def runtime_bounds(self) -> dict[str, tuple[float, float]]:
        """The file's numbers stay as they are at run time; the input and the states have
        their ranges (fibre length in (0, 10 l_opt])."""
        b = super().runtime_bounds()
        width = self.optimal_fiber_length * math.sin(self.pennation_angle)
        b.update(excitation=(0.0, 1.0), activation=(0.0, 1.0),
                 fiber_length=(width + 1e-6 * self.optimal_fiber_length, 10.0 * self.optimal_fiber_length))
        return b

    @property
    def joints(self) -> tuple[int, ...]:
        return (1,) if len(self.nodes) == 2 else (1, 2)

    # ---- the numeric unit -------------------------------------------------------------
    def unit(self) -> "MuscleTendonUnit":
        """The unit's dynamics (amputee_gym.muscle) with this element's numbers."""
        from ..muscle import CURVE_SETS, FirstOrderActivation, MuscleTendonUnit

        return MuscleTendonUnit(self.max_isometric_force, self.optimal_fiber_length, self.tendon_slack_length,
                                max_contraction_velocity=self.max_contraction_velocity,
                                pennation_angle_at_optimal=self.pennation_angle, fiber_damping=self.fiber_damping,
                                rigid_tendon=bool(self.rigid_tendon), curves=CURVE_SETS[self.CURVES](),
                                activation=FirstOrderActivation(self.tau))

    def metabolic_muscle(self) -> "MetabolicMuscle":
        from ..muscle import MetabolicMuscle

        return MetabolicMuscle(self.slow_twitch_ratio, self.specific_tension, self.density)

    # ---- symbolic ---------------------------------------------------------------------
    def _path_length(self, C: Coordinates) -> sp.Expr:
        nodes = self.nodes
        length = sp.Float(self.optimal_fiber_length + self.tendon_slack_length)
        for j in self.joints:
            a, b = nodes[2 * (j - 1)], nodes[2 * (j - 1) + 1]
            phi = C.th(a) - C.th(b)
            r, rho, ref, pmax = (getattr(self, f"{k}{j}") for k in ("r", "rho", "phi_ref", "phi_max"))
            s = getattr(self, f"sign{j}")
            g = (sp.sin(phi - pmax) - math.sin(ref - pmax)) if getattr(self, f"arm{j}") == 1.0 else (phi - ref)
            length = length + s * rho * r * g
        return length

    def _tendon_force(self, C: Coordinates, l_mtu: sp.Expr) -> sp.Expr:
        if self.rigid_tendon:
            return self._rigid_tendon_force(C, l_mtu)
        l_m = C.param(f"{self.name}.fiber_length", self.optimal_fiber_length)
        h = self.optimal_fiber_length * math.sin(self.pennation_angle)
        along = sp.sqrt(l_m ** 2 - h * h) if h > 0 else l_m
        strain = (l_mtu - along) / self.tendon_slack_length - 1
        return self.max_isometric_force * self.tendon_curve(strain)

    def _rigid_tendon_force(self, C: Coordinates, l_mtu: sp.Expr) -> sp.Expr:
        """The fibre's pull along a rigid tendon [N], ≥ 0: l_M = √((l_MTU − l_slack)² + h²),
        v_M = l̇_MTU cos α, and Geyer & Herr's fibre force (the forms of
        :class:`~amputee_gym.muscle.GeyerHerr2010`, at the activation held over the step)."""
        from ..muscle import GeyerHerr2010
        from ..muscle.curves import FAST_LENGTHENING_SLOPE

        g = GeyerHerr2010()
        l_opt, h = self.optimal_fiber_length, self.optimal_fiber_length * math.sin(self.pennation_angle)
        along = l_mtu - self.tendon_slack_length
        l_m = sp.sqrt(along ** 2 + h * h) if h > 0 else along
        cos_a = along / l_m if h > 0 else sp.Integer(1)
        v = time_derivative(C, l_mtu) * cos_a / (self.max_contraction_velocity * l_opt)
        lm = l_m / l_opt
        x = (lm - 1) / g.w
        f_l = sp.exp(g.c * (Pos(x) ** 3 + Pos(-x) ** 3))
        f_pe = (Pos(lm - 1) / g.w) ** 2
        f_be = (Pos(1 - g.w - lm) / (0.5 * g.w)) ** 2
        v_neg, v_mid = -Pos(-v), Clip(v, 0, 1)
        f_v = ((1 + v_neg) / (1 - g.K * v_neg) + (g.N - 1) * (v_mid - 1) / (7.56 * g.K * v_mid + 1) + g.N - 1
               + Pos(v - 1) / FAST_LENGTHENING_SLOPE)
        a = C.param(f"{self.name}.activation", self.activation)
        fiber = a * f_l * f_v + f_pe * f_v - f_be + self.fiber_damping * v
        return self.max_isometric_force * Pos(fiber * cos_a)

    @staticmethod
    def tendon_curve(strain: sp.Expr) -> sp.Expr:
        """f_T of a tendon strain, symbolically: Geyer & Herr's (ε/ε_ref)², 0 when slack
        (ε_ref of :class:`~amputee_gym.muscle.GeyerHerr2010`)."""
        from ..muscle import GeyerHerr2010

        return (Pos(strain) / GeyerHerr2010().tendon_reference_strain) ** 2

    def forces(self, C: Coordinates) -> list[GeneralizedForce]:
        l_mtu = self._path_length(C)
        return [GeneralizedForce(-self._tendon_force(C, l_mtu), time_derivative(C, l_mtu), "actuator", work=self.name)]

    def outputs(self, C: Coordinates) -> dict[str, sp.Expr]:
        """``length`` l_MTU [m], ``lengthening_speed`` [m/s], ``tendon_force`` [N] (its pull),
        ``power`` [W] on the skeleton; and the runtime input and states (``excitation``,
        ``activation``, ``fiber_length`` [m]), so that aux carries them."""
        l_mtu = self._path_length(C)
        rate = time_derivative(C, l_mtu)
        force = self._tendon_force(C, l_mtu)
        out = {"length": l_mtu, "lengthening_speed": rate, "tendon_force": force, "power": -force * rate}
        for k in ("excitation", "activation"):
            out[k] = C.param(f"{self.name}.{k}", self.activation if k == "activation" else 0.0)
        out["fiber_length"] = C.param(f"{self.name}.fiber_length", self.optimal_fiber_length)
        return out

    def strokes(self) -> list[Stroke]:
        return []

    def spec(self) -> dict:
        return super().spec() | {"curves": self.CURVES}


register_element(MuscleTendon)


@dataclass
class MuscleTendonDeGroote(MuscleTendon):
    """MD, the same unit with De Groote et al.'s (2016) curves, as OpenSim's
    ``DeGrooteFregly2016Muscle`` (tendon strain 0.049 at F_max) and first-order activation."""

    TYPE: ClassVar[str] = "MD"
    DESCRIPTION: ClassVar[str] = "Hill muscle-tendon unit across one or two joints (De Groote et al. 2016 curves)"
    CURVES: ClassVar[str] = "degroote_fregly_2016"

    @staticmethod
    def tendon_curve(strain: sp.Expr) -> sp.Expr:
        """c1 exp(k_T ε) − c3 with c1 = c3 = 0.2 (f_T(1) = 0), and 0 when slack; k_T of
        :class:`~amputee_gym.muscle.DeGrooteFregly2016` (ln 6 / 0.049)."""
        from ..muscle import DeGrooteFregly2016

        return 0.2 * Pos(sp.exp(DeGrooteFregly2016().tendon_stiffness * strain) - 1)


register_element(MuscleTendonDeGroote)

__all__ = ["MuscleTendon", "MuscleTendonDeGroote", "MUSCLE_STATE_KEYS"]
