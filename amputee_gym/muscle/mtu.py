"""A Hill muscle–tendon unit: contractile element, parallel elasticity, series-elastic or rigid
tendon, activation dynamics and constant-thickness pennation (docs/physics.md §10).

Geometry (as OpenSim's muscles): the fibre of length l_M keeps its width h = l_opt sin α_opt,
so cos α = √(l_M² − h²)/l_M, and the muscle–tendon length is l_MTU = l_T + l_M cos α.

Forces, per F_max: the fibre carries a f_L(l̃_M) f_V(ṽ_M) + f_PE(l̃_M) + β ṽ_M, with β the
fibre damping (Geyer's curves: (a f_L + f_PE) f_V − f_BE + β ṽ_M,
curves.GeyerHerr2010); along the tendon that is multiplied by cos α, and the tendon carries
f_T(l_T / l_slack). The fibre velocity ṽ_M = v_M / (v_max l_opt) (negative while shortening)
follows from the balance of the two:

- **rigid tendon** (``rigid_tendon=True``): l_T = l_slack, so l_M follows from l_MTU and
  v_M = v_MTU cos α; the only state is the activation;
- **compliant tendon**: the state is (a, l_M), and v_M solves the balance: in closed form
  through f_V⁻¹ when β = 0 (OpenSim's explicit form, singular as a f_L → 0), by Newton's
  method on the monotone balance when β > 0.

Units: lengths [m], velocities [m/s], forces [N], ``max_contraction_velocity`` in optimal
fibre lengths per second.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .activation import ActivationLaw, DeGrooteActivation, FirstOrderActivation
from .curves import CurveSet, DeGrooteFregly2016, GeyerHerr2010

#: the largest normalised tendon force the equilibrium solver searches (OpenSim's bound)
MAX_NORM_TENDON_FORCE = 5.0


def _check_positive(name: str, v: Any, unit: str) -> None:
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0.0):
        raise ValueError(f"MuscleTendonUnit.{name} = {v!r} must be a positive number ({unit})")


@dataclass(frozen=True)
class MuscleTendonUnit:
    """One muscle–tendon unit's parameters and its dynamics (the module's docstring)."""

    max_isometric_force: float
    optimal_fiber_length: float
    tendon_slack_length: float
    max_contraction_velocity: float = 10.0
    pennation_angle_at_optimal: float = 0.0
    fiber_damping: float = 0.0
    rigid_tendon: bool = False
    curves: CurveSet = field(default_factory=DeGrooteFregly2016)
    activation: ActivationLaw = field(default_factory=DeGrooteActivation)

    def __post_init__(self) -> None:
        _check_positive("max_isometric_force", self.max_isometric_force, "N")
        _check_positive("optimal_fiber_length", self.optimal_fiber_length, "m")
        _check_positive("tendon_slack_length", self.tendon_slack_length, "m")
        _check_positive("max_contraction_velocity", self.max_contraction_velocity, "optimal fibre lengths per s")
        a = self.pennation_angle_at_optimal
        if not (isinstance(a, (int, float)) and math.isfinite(a) and 0.0 <= a < 1.4):
            raise ValueError(f"MuscleTendonUnit.pennation_angle_at_optimal = {a!r} must lie in [0, 1.4) rad")
        b = self.fiber_damping
        if not (isinstance(b, (int, float)) and math.isfinite(b) and 0.0 <= b <= 10.0):
            raise ValueError(f"MuscleTendonUnit.fiber_damping = {b!r} must lie in [0, 10] (per F_max per v_max)")
        if not isinstance(self.curves, (DeGrooteFregly2016, GeyerHerr2010)):
            raise ValueError(f"MuscleTendonUnit.curves = {self.curves!r} must be a DeGrooteFregly2016 or a "
                             "GeyerHerr2010 curve set")
        if not isinstance(self.activation, (DeGrooteActivation, FirstOrderActivation)):
            raise ValueError(f"MuscleTendonUnit.activation = {self.activation!r} must be a DeGrooteActivation or "
                             "a FirstOrderActivation")

    # ---- geometry ---------------------------------------------------------------------
    @property
    def fiber_width(self) -> float:
        """h = l_opt sin α_opt [m], the fibre's constant width."""
        return self.optimal_fiber_length * math.sin(self.pennation_angle_at_optimal)

    @property
    def max_fiber_velocity(self) -> float:
        """v_max l_opt [m/s]."""
        return self.max_contraction_velocity * self.optimal_fiber_length

    def cos_pennation(self, l_m: float) -> float:
        """cos α at a fibre length ``l_m`` [m] (> h)."""
        h = self.fiber_width
        return math.sqrt(max(l_m * l_m - h * h, 0.0)) / l_m

    def rigid_fiber_length(self, l_mtu: float) -> float:
        """l_M [m] with the tendon at its slack length: √((l_MTU − l_slack)² + h²), for
        l_MTU > l_slack."""
        along = l_mtu - self.tendon_slack_length
        if not along > 0.0:
            raise ValueError(f"MuscleTendonUnit: l_MTU = {l_mtu:.6g} m is not longer than the rigid tendon's "
                             f"{self.tendon_slack_length:.6g} m; the fibre would have no length")
        return math.sqrt(along * along + self.fiber_width ** 2)

    # ---- forces -----------------------------------------------------------------------
    def fiber_forces(self, a: float, l_m: float, v_m: float) -> dict[str, float]:
        """The fibre's forces [N] at activation ``a``, length ``l_m`` [m] and velocity ``v_m``
        [m/s]: ``active`` a f_L f_V F_max, ``passive`` (f_PE − f_BE) F_max, the elastic
        part, ``damping`` β ṽ F_max (and for Geyer's curves f_PE (f_V − 1) F_max),
        ``fiber`` their sum, ``along_tendon`` that times cos α; and the multipliers
        ``active_force_length``, ``force_velocity``, ``passive_force_length``."""
        c, F = self.curves, self.max_isometric_force
        lm, vm = l_m / self.optimal_fiber_length, v_m / self.max_fiber_velocity
        fl, fv, fpe = float(c.active_force_length(lm)), float(c.force_velocity(vm)), float(c.passive_force_length(lm))
        fbe = float(c.buffer_force_length(lm))
        active, passive = F * a * fl * fv, F * (fpe - fbe)
        # Geyer's parallel elasticity follows the force–velocity curve: its part beyond the
        # elastic force is a damping
        damping = F * (self.fiber_damping * vm + (fpe * (fv - 1.0) if c.PASSIVE_SCALED_BY_VELOCITY else 0.0))
        fiber = active + passive + damping
        return {"active": active, "passive": passive, "damping": damping, "fiber": fiber,
                "along_tendon": fiber * self.cos_pennation(l_m), "active_force_length": fl, "force_velocity": fv,
                "passive_force_length": fpe}

    def tendon_length(self, l_mtu: float, l_m: float) -> float:
        """l_T = l_MTU − l_M cos α [m]."""
        return l_mtu - l_m * self.cos_pennation(l_m)

    def tendon_force(self, l_mtu: float, l_m: float) -> float:
        """F_max max(f_T(l_T / l_slack), 0) [N] (compliant tendon). A slack tendon pushes
        nothing: De Groote–Fregly's curve, negative below the slack length, is cut at 0
        there (OpenSim lets it push)."""
        lt = self.tendon_length(l_mtu, l_m) / self.tendon_slack_length
        return self.max_isometric_force * max(float(self.curves.tendon_force_length(lt)), 0.0)

    def fiber_velocity(self, a: float, l_mtu: float, v_mtu: float, l_m: float) -> float:
        """v_M [m/s]: with a rigid tendon v_MTU cos α; with a compliant one, the velocity at
        which the fibre's force along the tendon equals the tendon's."""
        cos_a = self.cos_pennation(l_m)
        if self.rigid_tendon:
            return v_mtu * cos_a
        c = self.curves
        lm = l_m / self.optimal_fiber_length
        target = self.tendon_force(l_mtu, l_m) / (self.max_isometric_force * cos_a)
        fl, fpe, fbe = (float(c.active_force_length(lm)), float(c.passive_force_length(lm)),
                        float(c.buffer_force_length(lm)))
        # the balance g(ṽ) = afl f_V(ṽ) + fpe − fbe + β ṽ − target = 0, with the terms that
        # follow f_V in afl
        if c.PASSIVE_SCALED_BY_VELOCITY:
            afl, fpe = a * fl + fpe, 0.0
        else:
            afl = a * fl
        target = target + fbe
        beta = self.fiber_damping
        if beta == 0.0:
            if not afl > 0.0:
                raise ValueError(f"MuscleTendonUnit.fiber_velocity: a f_L = {afl:.3g} with no fibre damping leaves "
                                 "the fibre's velocity undetermined; give fiber_damping > 0 or an activation > 0")
            return float(c.force_velocity_inverse((target - fpe) / afl)) * self.max_fiber_velocity
        # Newton's method on g, increasing in ṽ, kept in a bracket
        lo, hi = -1.0, 1.0
        while afl * float(c.force_velocity(lo)) + fpe + beta * lo > target:
            lo *= 2.0
        while afl * float(c.force_velocity(hi)) + fpe + beta * hi < target:
            hi *= 2.0
        v = min(max((target - fpe - afl) / (beta + afl * float(c.force_velocity_derivative(0.0))), lo), hi)
        for _ in range(100):
            g = afl * float(c.force_velocity(v)) + fpe + beta * v - target
            if abs(g) <= 1e-14 * max(1.0, abs(target)) or hi - lo < 1e-15:
                break
            if g > 0.0:
                hi = v
            else:
                lo = v
            step = v - g / (afl * float(c.force_velocity_derivative(v)) + beta)
            v = step if lo < step < hi else 0.5 * (lo + hi)
        return v * self.max_fiber_velocity

    # ---- state ------------------------------------------------------------------------
    def equilibrium_fiber_length(self, a: float, l_mtu: float, v_mtu: float = 0.0) -> float:
        """The fibre length [m] at which fibre and tendon balance with the tendon's velocity
        zero, so that the fibre takes the whole v_MTU (OpenSim's initial equilibrium of
        ``DeGrooteFregly2016Muscle``): a bisection on the tendon force in [0, 5] F_max; where
        the MTU is so short that the fibre pushes even with the tendon just taut, the
        tendon is slack and the fibre balances itself (:meth:`_slack_fiber_length`)."""
        if self.rigid_tendon:
            return self.rigid_fiber_length(l_mtu)
        h2 = self.fiber_width ** 2
        if not l_mtu > self.tendon_slack_length:
            raise ValueError(f"MuscleTendonUnit.equilibrium_fiber_length: l_MTU = {l_mtu:.6g} m is not longer than "
                             f"the tendon's slack length {self.tendon_slack_length:.6g} m")

        def fiber_length(f: float) -> float:
            # a tendon force so high its tendon leaves the fibre no length: a fibre of its width
            along = max(l_mtu - self.tendon_slack_length * float(self.curves.tendon_length(f)), 0.0)
            return math.sqrt(along * along + h2) if h2 > 0 else max(along, 1e-9 * self.optimal_fiber_length)

        def residual(f: float) -> float:
            l_m = fiber_length(f)
            v_m = v_mtu * self.cos_pennation(l_m)
            return self.fiber_forces(a, l_m, v_m)["along_tendon"] / self.max_isometric_force - f

        lo, hi = 0.0, MAX_NORM_TENDON_FORCE
        r_lo, r_hi = residual(lo), residual(hi)
        if not (math.isfinite(r_lo) and math.isfinite(r_hi)):
            raise ValueError(f"MuscleTendonUnit.equilibrium_fiber_length: a = {a!r}, l_MTU = {l_mtu!r} m, v_MTU = "
                             f"{v_mtu!r} m/s give no finite fibre force; give finite values")
        if r_lo < 0.0 and r_hi < 0.0:
            return self._slack_fiber_length(a, l_mtu, v_mtu, fiber_length(0.0))
        if (r_lo > 0.0) == (r_hi > 0.0):
            raise ValueError(f"MuscleTendonUnit.equilibrium_fiber_length: no tendon force in [0, "
                             f"{MAX_NORM_TENDON_FORCE:g}] F_max balances the fibre at l_MTU = {l_mtu:.6g} m, "
                             f"a = {a:.4g}")
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            r = residual(mid)
            if (r > 0.0) == (r_lo > 0.0):
                lo, r_lo = mid, r
            else:
                hi = mid
            if hi - lo < 1e-14:
                break
        return fiber_length(0.5 * (lo + hi))

    def _slack_fiber_length(self, a: float, l_mtu: float, v_mtu: float, taut: float) -> float:
        """The balance with a slack tendon: where even the tendon just taut (the fibre at
        ``taut`` [m]) leaves the fibre pushing (its buffer, at a short l_MTU), the fibre
        lengthens and the tendon goes slack, so the balance is the fibre's own zero force, at
        a length in [``taut``, l_MTU − l_slack/2] (the step's ceiling, :meth:`step`); where it
        pushes even at the ceiling (no balance) the ceiling, the longest length a step takes.
        A bisection on the length."""
        ceiling = l_mtu - 0.5 * self.tendon_slack_length

        def force(l_m: float) -> float:
            return self.fiber_forces(a, l_m, v_mtu * self.cos_pennation(l_m))["along_tendon"]

        lo, hi = taut, ceiling
        if not hi > lo or not force(hi) > 0.0:  # no room, or it pushes even there: the ceiling
            return ceiling
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if force(mid) > 0.0:
                hi = mid
            else:
                lo = mid
            if hi - lo < 1e-15:
                break
        return 0.5 * (lo + hi)

    def derivatives(self, u: float, a: float, l_mtu: float, v_mtu: float, l_m: float) -> tuple[float, float]:
        """(ȧ [1/s], l̇_M [m/s]) at excitation ``u`` (l̇_M = v_M; for a rigid tendon too)."""
        return self.activation.derivative(u, a), self.fiber_velocity(a, l_mtu, v_mtu, l_m)

    def outputs(self, a: float, l_mtu: float, v_mtu: float, l_m: float | None = None,
                v_m: float | None = None) -> dict[str, float]:
        """Everything about the unit at a state: ``fiber_length`` [m], ``fiber_velocity``
        [m/s], ``tendon_length`` [m], ``tendon_force`` [N] (its pull on the skeleton), the
        fibre forces of :meth:`fiber_forces`, ``pennation_angle`` [rad], and the powers
        ``fiber_active_power`` −(active + damping) v_M, ``fiber_passive_power`` −passive v_M,
        ``tendon_power`` −F_T v_T [W] (OpenSim's signs: positive when the element does work).
        ``v_m``: the fibre's velocity [m/s] where the caller has it (a backward-Euler step's
        (l_M' − l_M)/h, which balances the tendon at l_M'), else solved here."""
        if self.rigid_tendon:
            l_m = self.rigid_fiber_length(l_mtu)
        elif l_m is None:
            raise ValueError("MuscleTendonUnit.outputs: a unit with a compliant tendon needs its fibre length l_m [m]")
        if v_m is None or self.rigid_tendon:
            v_m = self.fiber_velocity(a, l_mtu, v_mtu, l_m)
        cos_a = self.cos_pennation(l_m)
        out = self.fiber_forces(a, l_m, v_m)
        l_t = self.tendon_slack_length if self.rigid_tendon else self.tendon_length(l_mtu, l_m)
        # a rigid tendon passes the fibre's pull, and pushes nothing, as a compliant one
        f_t = max(out["along_tendon"], 0.0) if self.rigid_tendon else self.tendon_force(l_mtu, l_m)
        v_t = v_mtu - v_m / cos_a
        out.update(fiber_length=l_m, fiber_velocity=v_m, tendon_length=l_t, tendon_force=f_t,
                   pennation_angle=math.acos(min(cos_a, 1.0)), activation=a,
                   fiber_active_power=-(out["active"] + out["damping"]) * v_m,
                   fiber_passive_power=-out["passive"] * v_m, tendon_power=-f_t * v_t)
        return out

    # ---- time stepping ------------------------------------------------------------------
    def step(self, u: float, a: float, l_m: float, l_mtu: float, v_mtu: float, h: float) -> tuple[float, float]:
        """(a, l_M) after ``h`` seconds at excitation ``u`` ∈ [0, 1], given the unit's length
        and velocity at the step's end (the fixed-step scheme, docs/physics.md §10.3): the
        activation law's own ``advance``, then one backward-Euler step of the fibre,
        l_M' = l_M + h v_M(a', l_MTU', v_MTU', l_M'), solved by Brent's method in a bracket
        grown from l_M between the fibre's width and l_MTU − l_slack/2. Raises a ValueError
        naming the unit's state where no fibre length in that range balances."""
        if not (0.0 <= u <= 1.0):
            raise ValueError(f"MuscleTendonUnit.step: excitation u = {u!r} must lie in [0, 1]")
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"MuscleTendonUnit.step: h = {h!r} must be a positive number of seconds")
        a1 = self.activation.advance(u, a, h)
        if self.rigid_tendon:
            return a1, self.rigid_fiber_length(l_mtu)
        floor = self.fiber_width + 1e-6 * self.optimal_fiber_length
        ceiling = l_mtu - 0.5 * self.tendon_slack_length  # the tendon can only be so slack
        if not ceiling > floor:
            raise ValueError(f"MuscleTendonUnit.step: l_MTU = {l_mtu:.6g} m leaves the fibre no room "
                             f"(l_slack = {self.tendon_slack_length:.6g} m)")

        if self.fiber_damping > 0.0:
            return a1, self._backward_euler_fiber(a1, l_m, l_mtu, h, floor, ceiling)

        def g(x: float) -> float:
            return x - l_m - h * self.fiber_velocity(a1, l_mtu, v_mtu, x)

        start = min(max(l_m, floor), ceiling)
        g0 = g(start)
        if g0 == 0.0:
            return a1, start
        lo, hi, g_lo, g_hi = _grow_bracket(g, start, g0, max(abs(g0), 1e-6 * self.optimal_fiber_length), floor,
                                           ceiling)
        if g_lo * g_hi > 0.0:
            raise ValueError(f"MuscleTendonUnit.step: no fibre length in [{lo:.6g}, {hi:.6g}] m balances the "
                             f"tendon (l_MTU = {l_mtu:.6g} m, a = {a1:.4g})")
        return a1, brentq(g, lo, hi, xtol=1e-14 * self.optimal_fiber_length, rtol=1e-14)

    def _backward_euler_fiber(self, a: float, l_m: float, l_mtu: float, h: float, floor: float,
                              ceiling: float) -> float:
        """l_M' of the backward-Euler step, solved in the fibre's velocity: the ṽ at which the
        fibre at l_M' = l_M + h ṽ v_max l_opt, moving at ṽ, balances its tendon (the
        equation of :meth:`step`, without a solve for v_M inside each trial length; a fibre
        with damping has a residual increasing in ṽ). Brent's method in a bracket grown
        from ṽ = 0, with l_M' kept in [``floor``, ``ceiling``]."""
        c, F = self.curves, self.max_isometric_force
        l_opt, v_scale = self.optimal_fiber_length, h * self.max_fiber_velocity
        beta, scaled = self.fiber_damping, c.PASSIVE_SCALED_BY_VELOCITY
        slack, h2 = self.tendon_slack_length, self.fiber_width ** 2
        lo_v, hi_v = (floor - l_m) / v_scale, (ceiling - l_m) / v_scale

        def residual(v: float) -> float:
            x = l_m + v_scale * v
            lm = x / l_opt
            cos_a = math.sqrt(max(x * x - h2, 0.0)) / x if h2 > 0.0 else 1.0
            fl, fpe, fbe = (float(c.active_force_length(lm)), float(c.passive_force_length(lm)),
                            float(c.buffer_force_length(lm)))
            fv = float(c.force_velocity(v))
            fiber = a * fl * fv + fpe - fbe + beta * v + (fpe * (fv - 1.0) if scaled else 0.0)
            tendon = max(float(c.tendon_force_length((l_mtu - x * cos_a) / slack)), 0.0)
            return fiber * cos_a - tendon

        r0 = residual(min(max(0.0, lo_v), hi_v))
        if r0 == 0.0:
            return min(max(l_m, floor), ceiling)
        lo, hi, r_lo, r_hi = _grow_bracket(residual, min(max(0.0, lo_v), hi_v), r0, 0.05, lo_v, hi_v)
        if r_lo * r_hi > 0.0:
            raise ValueError(f"MuscleTendonUnit.step: no fibre length in [{l_m + v_scale * lo:.6g}, "
                             f"{l_m + v_scale * hi:.6g}] m balances the tendon (l_MTU = {l_mtu:.6g} m, a = {a:.4g})")
        v = brentq(residual, lo, hi, xtol=1e-14, rtol=1e-14)
        return l_m + v_scale * v


def _grow_bracket(f: Callable[[float], float], start: float, f0: float, step: float, floor: float,
                  ceiling: float) -> tuple[float, float, float, float]:
    """(lo, hi, f(lo), f(hi)) about a root of ``f``, increasing, from ``start`` where it is
    ``f0``: the step doubled, toward lower values if f0 > 0 else higher, within [floor,
    ceiling]; at most 60 doublings (a bracket without a sign change is the caller's to name)."""
    lo = hi = start
    f_lo = f_hi = f0
    for _ in range(60):
        if f0 > 0.0:
            lo = max(lo - step, floor)
            f_lo = f(lo)
            if f_lo <= 0.0 or lo == floor:
                break
        else:
            hi = min(hi + step, ceiling)
            f_hi = f(hi)
            if f_hi >= 0.0 or hi == ceiling:
                break
        step *= 2.0
    return lo, hi, f_lo, f_hi


def simulate(mtu: MuscleTendonUnit, excitation: Callable[[float], float], length: Callable[[float], float],
             speed: Callable[[float], float], t_end: float, report_dt: float, a0: float,
             rtol: float = 1e-10, atol: float = 1e-12) -> dict[str, np.ndarray]:
    """The unit under a prescribed length history ``length(t)`` [m] (its rate ``speed(t)``
    [m/s]) and ``excitation(t)``, from activation ``a0`` and the fibre's equilibrium
    (:meth:`MuscleTendonUnit.equilibrium_fiber_length`), integrated by SciPy's Radau to
    ``rtol``/``atol``: the arrays of :meth:`MuscleTendonUnit.outputs`, with ``time`` [s],
    ``length`` [m], ``excitation`` and ``activation``, sampled every ``report_dt`` s."""
    from scipy.integrate import solve_ivp

    times = np.arange(0.0, t_end + 0.5 * report_dt, report_dt)
    l0 = mtu.equilibrium_fiber_length(a0, length(0.0), speed(0.0))

    def rhs(t: float, y: np.ndarray) -> list[float]:
        da, dl = mtu.derivatives(excitation(t), y[0], length(t), speed(t), y[1])
        return [da, 0.0 if mtu.rigid_tendon else dl]

    sol = solve_ivp(rhs, (0.0, float(times[-1])), [a0, l0], method="Radau", t_eval=times, rtol=rtol, atol=atol,
                    max_step=report_dt)
    if not sol.success:
        raise RuntimeError(f"simulate: the integrator failed at t = {sol.t[-1]:.4g} s: {sol.message}")
    rows = [mtu.outputs(a, length(t), speed(t), None if mtu.rigid_tendon else l_m)
            for t, a, l_m in zip(sol.t, sol.y[0], sol.y[1])]
    out = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    out.update(time=sol.t, length=np.array([length(t) for t in sol.t]),
               excitation=np.array([excitation(t) for t in sol.t]))
    return out
