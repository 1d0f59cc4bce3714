"""The muscles' own states (activation, fibre length) and their step (docs/physics.md §10.3).

A muscle element (M, ``model/muscle.py``) keeps its excitation u, activation a and fibre
length l_M as runtime parameters. Within a solver step they are held, so that the tendon acts
on the skeleton as a spring of q inside the implicit step. After the step, with the
muscle–tendon length and speed the step ended at:

- a advances exactly over the step at the held excitation (τ ȧ = u − a);
- l_M takes one backward-Euler step of the fibre's balance
  (:meth:`amputee_gym.muscle.MuscleTendonUnit.step`), stable however stiff the fibre on its
  own; the coupling with the skeleton is first order and dissipates tendon energy;
- the metabolic rate (Umberger et al. 2003/2010, ``muscle/metabolics.py``) at the new state,
  times the step, is booked in ``EnergyLedger.metabolic`` [J].

Where every unit has Geyer & Herr's curves, a first-order activation, a compliant tendon and
fibre damping (the shipped muscle walkers' units), the step runs compiled
(``muscle/muscle_step.c``, one call for all the muscles): the same operations as the Python
step, whose fibre lengths it matches to the root solver's tolerance (its Brent iterates are
its own, SciPy's brentq the Python step's). ``Muscles.compiled`` says which runs; the Python
step stays as the reference (``Muscles(cs, elements, compiled=False)``).

The fibre lags the skeleton by one step; docs/results.md §18 measures what that costs against
a 0.1 ms step (a passive drop's ledger: 11 % at 2 ms, 0.6 % at 0.1 ms). For energy studies,
take a step of 0.1 ms. The metabolic energy leaves out the whole body's basal rate
(``Umberger2010.basal_rate``), which OpenSim's probe adds by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .hht import SolverError

if TYPE_CHECKING:
    from ..equations.compiled import CompiledSystem
    from ..model.muscle import MuscleTendon
    from ..muscle import MetabolicMuscle, MuscleTendonUnit
    from .state import State


class MuscleStepError(SolverError):
    """A muscle's fibre found no length that balances its tendon after a solver step (a
    :class:`~.hht.SolverError`, so that what handles a failed step handles it too)."""

    def __init__(self, t: float, h: float, detail: str):
        self.t, self.h, self.residual = t, h, float("nan")
        RuntimeError.__init__(self, f"the muscles' step failed at t = {t:.6g} s (step {h:.3g} s): {detail}")


@dataclass(frozen=True)
class MuscleIndex:
    """One muscle element's unit and its places in the parameter and aux vectors."""

    name: str
    unit: "MuscleTendonUnit"
    fibres: "MetabolicMuscle"
    i_u: int
    i_a: int
    i_l: int
    a_length: int
    a_speed: int


def compiled_form(unit: "MuscleTendonUnit") -> bool:
    """Whether the compiled step (``muscle/muscle_step.c``) takes ``unit``: Geyer & Herr's
    curves, a first-order activation, a compliant tendon and fibre damping."""
    from ..muscle.activation import FirstOrderActivation
    from ..muscle.curves import GeyerHerr2010

    return (isinstance(unit.curves, GeyerHerr2010) and isinstance(unit.activation, FirstOrderActivation)
            and not unit.rigid_tendon and unit.fiber_damping > 0.0)


class Muscles:
    """The muscle elements of a compiled model, and their step (compiled where
    :func:`compiled_form` takes every unit and ``compiled``; else in Python)."""

    def __init__(self, cs: "CompiledSystem", elements: list["MuscleTendon"], compiled: bool = True):
        from ..muscle import Umberger2010

        L = cs.aux_layout
        self.metabolics = Umberger2010()
        self.items = [MuscleIndex(el.name, el.unit(), el.metabolic_muscle(), cs.param(f"{el.name}.excitation"),
                                  cs.param(f"{el.name}.activation"), cs.param(f"{el.name}.fiber_length"),
                                  L.index(f"{el.name}.length"), L.index(f"{el.name}.lengthening_speed"))
                      for el in elements]
        self._fn = getattr(cs, "muscle_step_fn", None)
        #: whether the compiled step takes every unit
        self.compilable = bool(self.items and self._fn is not None and all(compiled_form(m.unit) for m in self.items))
        self._compiled = bool(compiled and self.compilable)
        if self.items:
            self._prm = np.ascontiguousarray([_compiled_row(m) for m in self.items] if self.compilable else [],
                                             dtype=float)
            self._i_u = np.array([m.i_u for m in self.items], dtype=np.intp)
            self._i_a = np.array([m.i_a for m in self.items], dtype=np.intp)
            self._i_l = np.array([m.i_l for m in self.items], dtype=np.intp)
            self._a_length = np.array([m.a_length for m in self.items], dtype=np.intp)
            self._a_speed = np.array([m.a_speed for m in self.items], dtype=np.intp)
            self._energy = np.zeros(1)
        #: (the metabolic model, its options as muscle_step.c reads them)
        self._opt: tuple | None = None

    def __bool__(self) -> bool:
        return bool(self.items)

    @property
    def compiled(self) -> bool:
        """Whether the step runs compiled; set it False for the Python reference (True is
        refused where :attr:`compilable` is not, naming why)."""
        return self._compiled

    @compiled.setter
    def compiled(self, value: bool) -> None:
        if value and not self.compilable:
            raise ValueError("Muscles.compiled = True: the compiled step takes units of Geyer & Herr's curves with a "
                             "first-order activation and a compliant damped tendon only (compiled_form); these "
                             "muscles step in Python")
        self._compiled = bool(value)

    def equilibrate(self, p: np.ndarray, aux: dict[str, Any]) -> None:
        """Set each fibre length in ``p`` to its balance with the tendon at the state whose
        kernel outputs are ``aux`` (the fibre takes the whole lengthening speed)."""
        raw = aux["raw"]
        for m in self.items:
            p[m.i_l] = m.unit.equilibrium_fiber_length(float(p[m.i_a]), float(raw[m.a_length]), float(raw[m.a_speed]))

    def rates(self, p: np.ndarray, aux: dict[str, Any],
              fiber_velocities: list[float] | None = None) -> dict[str, dict[str, float]]:
        """Each muscle's state at ``p`` and the kernel outputs ``aux``: the unit's outputs
        (``MuscleTendonUnit.outputs``) and its metabolic rates [W] under ``metabolic_*``;
        ``fiber_velocities`` [m/s], in the muscles' order, where known (a step's)."""
        raw = aux["raw"]
        out = {}
        for k, m in enumerate(self.items):
            u, a, l_m = float(p[m.i_u]), float(p[m.i_a]), float(p[m.i_l])
            v_m = None if fiber_velocities is None else fiber_velocities[k]
            o = m.unit.outputs(a, float(raw[m.a_length]), float(raw[m.a_speed]), l_m, v_m)
            r = self.metabolics.rates(m.unit, m.fibres, u, a, l_m, o["fiber_velocity"], o["active"],
                                      o["active_force_length"])
            o.update({f"metabolic_{k}": v for k, v in r.items()})
            out[m.name] = o
        return out

    def advance(self, s: "State", h: float, aux: dict[str, Any]) -> float:
        """Step each muscle's activation and fibre over the solver step of ``h`` [s] that
        ended at ``s`` (its kernel outputs ``aux``); write them into ``s.p``; return the
        metabolic energy [J] of the step. A step of no length (an event located at the
        substep's start) leaves them as they are and spends nothing."""
        if h == 0.0:
            return 0.0
        if self.compiled:
            return self._advance_compiled(s, h, aux)
        return self._advance_python(s, h, aux)

    def _advance_python(self, s: "State", h: float, aux: dict[str, Any]) -> float:
        """:meth:`advance` by the Python reference."""
        raw = aux["raw"]
        p = s.p.copy()
        velocities = []
        for m in self.items:
            l0 = float(p[m.i_l])
            try:
                a, l_m = m.unit.step(float(p[m.i_u]), float(p[m.i_a]), l0, float(raw[m.a_length]),
                                     float(raw[m.a_speed]), h)
            except ValueError as exc:
                raise ValueError(f"muscle {m.name!r}: {exc}") from None
            p[m.i_a], p[m.i_l] = a, l_m
            velocities.append((l_m - l0) / h)  # the step's velocity, which balances the tendon at l_m
        s.p = p
        s.clear_cache()
        return h * sum(o["metabolic_total"] for o in self.rates(p, aux, velocities).values())

    def _advance_compiled(self, s: "State", h: float, aux: dict[str, Any]) -> float:
        """:meth:`advance` by ``muscle_step.c``; where it cannot step a muscle, the Python
        reference steps them all (and names what is wrong where it cannot either)."""
        if not (h > 0.0 and np.isfinite(h)):
            raise ValueError(f"the muscles' step: h = {h!r} must be a positive number of seconds")
        raw = aux["raw"]
        p = np.array(s.p, dtype=float)  # the C step reads and writes doubles, whatever a restored state held
        u = np.ascontiguousarray(p[self._i_u])
        a = np.ascontiguousarray(p[self._i_a])
        l_m = np.ascontiguousarray(p[self._i_l])
        l_mtu = np.ascontiguousarray(raw[self._a_length], dtype=float)
        v_mtu = np.ascontiguousarray(raw[self._a_speed], dtype=float)
        mo = self.metabolics  # the options in force, as the Python step reads them (a frozen record)
        if self._opt is None or self._opt[0] is not mo:
            self._opt = (mo, np.array([mo.aerobic_factor, mo.use_bhargava_recruitment_model,
                                       mo.include_negative_mechanical_work, mo.forbid_negative_total_power,
                                       mo.enforce_minimum_heat_rate_per_muscle], dtype=float))
        opt = self._opt[1]
        rc = self._fn(len(self.items), self._prm.ctypes.data, opt.ctypes.data, u.ctypes.data, a.ctypes.data,
                      l_m.ctypes.data, l_mtu.ctypes.data, v_mtu.ctypes.data, float(h), self._energy.ctypes.data)
        if rc:  # the Python reference steps them all, or names the muscle it cannot step
            return self._advance_python(s, h, aux)
        p[self._i_a], p[self._i_l] = a, l_m
        s.p = p
        s.clear_cache()
        return float(self._energy[0])


def _compiled_row(m: MuscleIndex) -> list[float]:
    """A unit's row of ``muscle_step.c``'s parameters (its ``MS_*`` order)."""
    u, c = m.unit, m.unit.curves
    return [u.max_isometric_force, u.optimal_fiber_length, u.tendon_slack_length, u.max_contraction_velocity,
            u.fiber_width, u.fiber_damping, u.activation.tau, c.w, c.c, c.K, c.N, c.tendon_reference_strain,
            m.fibres.ratio_slow_twitch_fibers, m.fibres.mass(u), u.fiber_width ** 2]
