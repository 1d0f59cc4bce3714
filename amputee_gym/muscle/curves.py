"""The Hill muscle's curve sets: De Groote–Fregly (2016) and Geyer & Herr (2010).

Every curve is dimensionless and works on numbers or numpy arrays:

- ``active_force_length(l̃)``: the contractile element's force per F_max at a normalised
  fibre length l̃ = l_M / l_opt, under full activation and no velocity;
- ``passive_force_length(l̃)``: the parallel elastic element's force per F_max (for Geyer &
  Herr, less the buffer elasticity that keeps a slack fibre from collapsing);
- ``force_velocity(ṽ)`` and its inverse: the force per isometric force at a normalised fibre
  velocity ṽ = v_M / (v_max l_opt), negative while shortening;
- ``tendon_force_length(l̃_T)`` and its inverse: the series elastic element's force per
  F_max at a normalised tendon length l̃_T = l_T / l_slack.

Each also gives its derivatives, which the implicit fibre step and the equilibrium solver
use. A curve set is frozen, so a muscle's parameters can share it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

ArrayLike = Any


class CurveSet:
    """The interface of a curve set (see the module's docstring for the variables)."""

    NAME: ClassVar[str] = ""
    #: whether the parallel elasticity's force is scaled by f_V as the active force is
    #: (Geyer's model: F = F_max ((a f_L + f_PE) f_V − f_BE)), or added to it
    PASSIVE_SCALED_BY_VELOCITY: ClassVar[bool] = False

    def active_force_length(self, lm: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def active_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def passive_force_length(self, lm: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def passive_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def passive_force_length_integral(self, lm: ArrayLike) -> ArrayLike:
        """∫ of the passive curve from the length where it starts to ``lm`` [per F_max·l_opt]."""
        raise NotImplementedError

    def buffer_force_length(self, lm: ArrayLike) -> ArrayLike:
        """A buffer elasticity's push per F_max that keeps a slack fibre from collapsing (0 here)."""
        return 0.0 * np.asarray(lm, dtype=float)

    def buffer_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        return 0.0 * np.asarray(lm, dtype=float)

    def force_velocity(self, v: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def force_velocity_derivative(self, v: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def force_velocity_inverse(self, f: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def tendon_force_length(self, lt: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def tendon_force_length_derivative(self, lt: ArrayLike) -> ArrayLike:
        raise NotImplementedError

    def tendon_force_length_integral(self, lt: ArrayLike) -> ArrayLike:
        """∫ of the tendon curve from where it starts to carry force to ``lt`` [per F_max·l_slack]."""
        raise NotImplementedError

    def tendon_length(self, f: ArrayLike) -> ArrayLike:
        """The normalised tendon length at a normalised tendon force ``f`` > 0."""
        raise NotImplementedError


# De Groote et al. (2016), Ann. Biomed. Eng. 44(10), supplementary material, with the
# constants as OpenSim 4.6's DeGrooteFregly2016Muscle sets them: b11, d1 and d4 refitted so
# that f_L(1) = 1 and f_V(0) = 1, and c2 = 1, c3 = 0.2 so that the tendon carries no force
# at its slack length (OpenSim/Actuators/DeGrooteFregly2016Muscle.h, tag 4.6).
_DGF_B = ((0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
          (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
          (0.1, 1.0, 0.353553390593274, 0.0))
_DGF_D = (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912)
_DGF_KPE = 4.0
_DGF_C = (0.2, 1.0, 0.2)
#: the shortest normalised fibre length of De Groote–Fregly's passive curve, where it is 0
DGF_MIN_FIBER_LENGTH = 0.2


@dataclass(frozen=True)
class DeGrooteFregly2016(CurveSet):
    """De Groote et al. (2016)'s smooth curves, as OpenSim's ``DeGrooteFregly2016Muscle``.

    - f_L: a sum of three Gaussian-like terms b1 exp(−½ (l̃ − b2)² / (b3 + b4 l̃)²);
    - f_PE = (exp(k_PE (l̃ − 1)/e0) − o) / (exp(k_PE) − o), o = exp(k_PE (0.2 − 1)/e0), so
      that it is 0 at l̃ = 0.2; k_PE = 4, e0 = ``passive_fiber_strain`` (0.6);
    - f_V = d1 ln(d2 ṽ + d3 + √((d2 ṽ + d3)² + 1)) + d4, inverted in closed form;
    - f_T = c1 exp(k_T (l̃_T − c2)) − c3, with k_T = ln((1 + c3)/c1) / (1 + ε0 − c2) so that
      f_T = 1 at the strain ε0 = ``tendon_strain`` (0.049).
    """

    tendon_strain: float = 0.049
    passive_fiber_strain: float = 0.6
    NAME: ClassVar[str] = "degroote_fregly_2016"

    def __post_init__(self) -> None:
        for name in ("tendon_strain", "passive_fiber_strain"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and 0.0 < v <= 1.0):
                raise ValueError(f"DeGrooteFregly2016.{name} = {v!r} must lie in (0, 1] (a strain)")

    @property
    def tendon_stiffness(self) -> float:
        """k_T, the tendon curve's exponent [-]."""
        c1, c2, c3 = _DGF_C
        return math.log((1.0 + c3) / c1) / (1.0 + self.tendon_strain - c2)

    def active_force_length(self, lm: ArrayLike) -> ArrayLike:
        return sum(b1 * np.exp(-0.5 * (lm - b2) ** 2 / (b3 + b4 * lm) ** 2) for b1, b2, b3, b4 in _DGF_B)

    def active_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        out = 0.0
        for b1, b2, b3, b4 in _DGF_B:
            s = b3 + b4 * lm
            g = b1 * np.exp(-0.5 * (lm - b2) ** 2 / s ** 2)
            # d/dl of −½ (l − b2)² s⁻² = −(l − b2)/s² + (l − b2)² b4 / s³
            out = out + g * (-(lm - b2) / s ** 2 + (lm - b2) ** 2 * b4 / s ** 3)
        return out

    def _pe(self) -> tuple[float, float]:
        k, e0 = _DGF_KPE, self.passive_fiber_strain
        offset = math.exp(k * (DGF_MIN_FIBER_LENGTH - 1.0) / e0)
        return offset, math.exp(k) - offset

    def passive_force_length(self, lm: ArrayLike) -> ArrayLike:
        offset, denom = self._pe()
        return (np.exp(_DGF_KPE * (lm - 1.0) / self.passive_fiber_strain) - offset) / denom

    def passive_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        _, denom = self._pe()
        e0 = self.passive_fiber_strain
        return _DGF_KPE / e0 * np.exp(_DGF_KPE * (lm - 1.0) / e0) / denom

    def passive_force_length_integral(self, lm: ArrayLike) -> ArrayLike:
        offset, denom = self._pe()
        e0, k = self.passive_fiber_strain, _DGF_KPE
        expo = lambda x: e0 / k * np.exp(k * (x - 1.0) / e0) - offset * x  # noqa: E731
        return (expo(lm) - expo(DGF_MIN_FIBER_LENGTH)) / denom

    def force_velocity(self, v: ArrayLike) -> ArrayLike:
        d1, d2, d3, d4 = _DGF_D
        return d1 * np.arcsinh(d2 * v + d3) + d4

    def force_velocity_derivative(self, v: ArrayLike) -> ArrayLike:
        d1, d2, d3, _ = _DGF_D
        x = d2 * v + d3
        return d1 * d2 / np.sqrt(x * x + 1.0)

    def force_velocity_inverse(self, f: ArrayLike) -> ArrayLike:
        d1, d2, d3, d4 = _DGF_D
        return (np.sinh((f - d4) / d1) - d3) / d2

    def tendon_force_length(self, lt: ArrayLike) -> ArrayLike:
        c1, c2, c3 = _DGF_C
        return c1 * np.exp(self.tendon_stiffness * (lt - c2)) - c3

    def tendon_force_length_derivative(self, lt: ArrayLike) -> ArrayLike:
        c1, c2, _ = _DGF_C
        k = self.tendon_stiffness
        return c1 * k * np.exp(k * (lt - c2))

    def tendon_force_length_integral(self, lt: ArrayLike) -> ArrayLike:
        c1, c2, c3 = _DGF_C
        k = self.tendon_stiffness
        prim = lambda x: c1 / k * np.exp(k * (x - c2)) - c3 * x  # noqa: E731
        return prim(lt) - prim(1.0)

    def tendon_length(self, f: ArrayLike) -> ArrayLike:
        c1, c2, c3 = _DGF_C
        return np.log((f + c3) / c1) / self.tendon_stiffness + c2


@dataclass(frozen=True)
class GeyerHerr2010(CurveSet):
    """Geyer & Herr (2010)'s curves (IEEE TNSRE 18(3), Appendix), for which their reflex
    gains were tuned.

    - f_L = exp(c |(l̃ − 1)/w|³), c = ln 0.05, so that f_L(1 ± w) = 0.05;
    - parallel elasticity f_PE = ((l̃ − 1)/w)² for l̃ > 1, and the buffer elasticity
      f_BE = ((1 − w − l̃)/(w/2))² below l̃ = 1 − w;
    - f_V = (1 + ṽ)/(1 − K ṽ) while shortening (ṽ < 0), N + (N − 1)(ṽ − 1)/(7.56 K ṽ + 1)
      while lengthening up to ṽ = 1, where it reaches N, and N + 100 (ṽ − 1) beyond;
    - f_SE = (ε/ε_ref)² for a tendon strain ε = l̃_T − 1 > 0, 0 below;
    - the fibre's force is F_max ((a f_L + f_PE) f_V − f_BE).

    The constants (w = 0.56, c = ln 0.05, K = 5, N = 1.5, ε_ref = 0.04) and the forms, the
    balance and the slope of 100 beyond ṽ = 1 included, are those of Geyer's model as
    Thatte & Geyer publish it (nitishthatte/Neuromuscular-Transfemoral-Prosthesis-Model,
    ``BodyMechParams.m`` lines 175–187 and ``NeuroMuscularLibrary.slx``'s "Hill Muscle" block);
    the 2010 paper itself could not be read here.
    """

    w: float = 0.56
    c: float = math.log(0.05)
    K: float = 5.0
    N: float = 1.5
    tendon_reference_strain: float = 0.04
    NAME: ClassVar[str] = "geyer_herr_2010"
    PASSIVE_SCALED_BY_VELOCITY: ClassVar[bool] = True

    def __post_init__(self) -> None:
        checks = {"w": 0.0 < self.w < 1.0, "c": self.c < 0.0, "K": self.K > 0.0, "N": self.N > 1.0,
                  "tendon_reference_strain": 0.0 < self.tendon_reference_strain <= 1.0}
        valid = {"w": "(0, 1)", "c": "< 0", "K": "> 0", "N": "> 1", "tendon_reference_strain": "(0, 1]"}
        for name, ok in checks.items():
            if not ok:
                raise ValueError(f"GeyerHerr2010.{name} = {getattr(self, name)!r} must be {valid[name]}")

    def active_force_length(self, lm: ArrayLike) -> ArrayLike:
        if isinstance(lm, float):  # the muscles' step calls these on scalars: math is ~10x numpy's speed
            return math.exp(self.c * abs((lm - 1.0) / self.w) ** 3)
        return np.exp(self.c * np.abs((lm - 1.0) / self.w) ** 3)

    def active_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        x = (lm - 1.0) / self.w
        return self.active_force_length(lm) * 3.0 * self.c * x * np.abs(x) / self.w

    def passive_force_length(self, lm: ArrayLike) -> ArrayLike:
        if isinstance(lm, float):
            return (max(lm - 1.0, 0.0) / self.w) ** 2
        return (np.maximum(lm - 1.0, 0.0) / self.w) ** 2

    def passive_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        return 2.0 * np.maximum(lm - 1.0, 0.0) / self.w ** 2

    def passive_force_length_integral(self, lm: ArrayLike) -> ArrayLike:
        return np.maximum(lm - 1.0, 0.0) ** 3 / (3.0 * self.w ** 2)

    def buffer_force_length(self, lm: ArrayLike) -> ArrayLike:
        if isinstance(lm, float):
            return (max(1.0 - self.w - lm, 0.0) / (0.5 * self.w)) ** 2
        return (np.maximum(1.0 - self.w - lm, 0.0) / (0.5 * self.w)) ** 2

    def buffer_force_length_derivative(self, lm: ArrayLike) -> ArrayLike:
        return -2.0 * np.maximum(1.0 - self.w - lm, 0.0) / (0.5 * self.w) ** 2

    def force_velocity(self, v: ArrayLike) -> ArrayLike:
        K, N = self.K, self.N
        if isinstance(v, float):
            if v < 0.0:
                return (1.0 + v) / (1.0 - K * v)
            vl = min(v, 1.0)
            return N + (N - 1.0) * (vl - 1.0) / (7.56 * K * vl + 1.0) + max(v - 1.0, 0.0) / FAST_LENGTHENING_SLOPE
        v = np.asarray(v, dtype=float)
        vs, vl, vf = np.minimum(v, 0.0), np.clip(v, 0.0, 1.0), np.maximum(v - 1.0, 0.0)
        return np.where(v < 0.0, (1.0 + vs) / (1.0 - K * vs),
                        N + (N - 1.0) * (vl - 1.0) / (7.56 * K * vl + 1.0) + vf / FAST_LENGTHENING_SLOPE)

    def force_velocity_derivative(self, v: ArrayLike) -> ArrayLike:
        K, N = self.K, self.N
        if isinstance(v, float):
            if v < 0.0:
                return (1.0 + K) / (1.0 - K * v) ** 2
            return (N - 1.0) * (1.0 + 7.56 * K) / (7.56 * K * v + 1.0) ** 2 if v <= 1.0 else 1.0 / FAST_LENGTHENING_SLOPE
        v = np.asarray(v, dtype=float)
        vs, vl = np.minimum(v, 0.0), np.clip(v, 0.0, 1.0)
        return np.where(v < 0.0, (1.0 + K) / (1.0 - K * vs) ** 2,
                        np.where(v <= 1.0, (N - 1.0) * (1.0 + 7.56 * K) / (7.56 * K * vl + 1.0) ** 2,
                                 1.0 / FAST_LENGTHENING_SLOPE))

    def force_velocity_inverse(self, f: ArrayLike) -> ArrayLike:
        """ṽ at f_V = f; a force below 0 reads as 0 (ṽ = −1, the fastest shortening)."""
        K, N = self.K, self.N
        f = np.maximum(np.asarray(f, dtype=float), 0.0)
        fs, fl = np.minimum(f, 1.0), np.clip(f, 1.0, N)
        return np.where(f < 1.0, (fs - 1.0) / (1.0 + K * fs),
                        np.where(f <= N, (1.0 - fl) / ((fl - N) * 7.56 * K - (N - 1.0)),
                                 1.0 + FAST_LENGTHENING_SLOPE * (f - N)))

    def tendon_force_length(self, lt: ArrayLike) -> ArrayLike:
        if isinstance(lt, float):
            return (max(lt - 1.0, 0.0) / self.tendon_reference_strain) ** 2
        return (np.maximum(lt - 1.0, 0.0) / self.tendon_reference_strain) ** 2

    def tendon_force_length_derivative(self, lt: ArrayLike) -> ArrayLike:
        return 2.0 * np.maximum(lt - 1.0, 0.0) / self.tendon_reference_strain ** 2

    def tendon_force_length_integral(self, lt: ArrayLike) -> ArrayLike:
        return np.maximum(lt - 1.0, 0.0) ** 3 / (3.0 * self.tendon_reference_strain ** 2)

    def tendon_length(self, f: ArrayLike) -> ArrayLike:
        return 1.0 + self.tendon_reference_strain * np.sqrt(np.maximum(f, 0.0))


#: dṽ/df_V of Geyer's lengthening branch beyond ṽ = 1 (the model's "Slope" gain, 0.01)
FAST_LENGTHENING_SLOPE = 0.01

#: the curve sets by name, as a model file names them
CURVE_SETS: dict[str, type[CurveSet]] = {DeGrooteFregly2016.NAME: DeGrooteFregly2016, GeyerHerr2010.NAME: GeyerHerr2010}
