"""The simulator: HHT steps, step cuts, unilateral constraints, foot contact, energy.

One :class:`Simulator` wraps one compiled model (the equations and the settings, which
a step never changes). Its :class:`State` holds everything a step depends on and is
the only thing a step changes: the contact bookkeeping and the cached kernel outputs
included, so that it can be copied, pickled, saved and restored with no special cases.
The simulator keeps only outputs beside it: the event log and the Newton statistics.

Events within a step (all located in time, then the step is redone up to them):

- penalty unilateral constraint activation, located to ``event_tol``: the source's
  (4.16) ``Δt_mod = Δt·H(t)/(H(t) − H(t+Δt))`` is the linear estimate; each estimate
  here is the root of the cubic Hermite interpolant of H and Ḣ on the bracket;
- penalty deactivation (4.17): when ``H(t+Δt)·H(t) < 0`` in an active step, the step is
  re-solved with p = 0, and kept inactive unless H is still violated;
- multiplier unilateral constraints (the source's scheme 4.1): activation at the
  crossing with a plastic impact, deactivation when λ changes sign between steps;
- heel strike: the swing foot reaches y = 0 moving down and ahead of the stance foot;
  plastic impact over the new active set, the old stance foot is released;
- lift-off: a stance foot whose normal force turns tensile is released;
- scuffing: a swing foot below ground that is not a heel strike is counted only.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..equations.compiled import (
    RUN_DONE,
    RUN_EVENT,
    CompiledSystem,
    KernelSettings,
    KernelState,
    StepResult,
    compile_model,
)
from ..model.model import Model
from ..model.placing import initial_velocity_guess, place
from .hht import (
    Settings,
    SolverError,
    StepStats,
    _NoConvergence,
    active_rows,
    generalized_force,
    generalized_force_current,
    hht_step,
)
from .start import consistent_accelerations, correct_positions, plastic_impact, project_velocities
from .state import ContactBookkeeping, EnergyLedger, State


@dataclass
class Event:
    """Something that happened at time ``t`` [s]: kind is one of ``heel_strike``,
    ``knee_stop_on``, ``knee_stop_off``, ``constraint_on``, ``constraint_off``,
    ``lift_off``, ``scuff``, ``step_cut``."""

    t: float
    kind: str
    name: str
    data: dict[str, Any] = field(default_factory=dict)
    state: State | None = None  # the state just after the event (heel strikes)


def _hermite_root(lo: float, hi: float, flo: float, dlo: float, fhi: float, dhi: float) -> float:
    """A root in [lo, hi] of the cubic Hermite interpolant of values ``flo < 0 <= fhi``
    and slopes ``dlo``, ``dhi``: safeguarded Newton, bisection where Newton leaves the
    bracket (the cubic changes sign on it, so a root is always found)."""
    L = hi - lo
    if L <= 0:
        return hi
    a, b = flo, fhi  # in u = (t − lo)/L: p(u) = c0 + c1 u + c2 u² + c3 u³
    ma, mb = dlo * L, dhi * L
    c0, c1 = a, ma
    c2 = 3 * (b - a) - 2 * ma - mb
    c3 = 2 * (a - b) + ma + mb
    ul, uh = 0.0, 1.0
    u = a / (a - b) if a != b else 0.5  # the linear estimate (4.16) to start from
    for _ in range(60):
        pu = c0 + u * (c1 + u * (c2 + u * c3))
        if pu < 0:
            ul = u
        else:
            uh = u
        dp = c1 + u * (2 * c2 + 3 * u * c3)
        un = u - pu / dp if dp != 0 else -1.0
        if not (ul < un < uh):
            un = 0.5 * (ul + uh)
        if abs(un - u) < 1e-14 or uh - ul < 1e-14:
            u = un
            break
        u = un
    return lo + u * L


class Simulator:
    """HHT-α simulation of a compiled model.

    >>> sim = Simulator(load_model("pendulum"))      # doctest: +SKIP
    >>> sim.reset(); out = sim.run(1.0)              # doctest: +SKIP
    """

    def __init__(self, model: Model | CompiledSystem, settings: Settings | None = None,
                 formulation: str | None = None, compiled_step: bool = True):
        self.settings = settings or Settings()
        #: use the compiled HHT step (hht_step.c); False runs the Python reference
        self.compiled_step = compiled_step
        if isinstance(model, CompiledSystem):
            self.cs = model
        else:
            self.cs = compile_model(model, formulation or self.settings.formulation)
        self.model = self.cs.model
        self.events: list[Event] = []
        self.stats = StepStats()
        self.state: State | None = None
        cs = self.cs
        self._uni = list(self.model.unilateral)
        self._feet = [pin for pin in self.model.feet]
        self._foot_xy = {pin.name: (cs.index(pin.node, "x"), cs.index(pin.node, "y")) for pin in self._feet}
        self._run_flags: dict = {}  # (active set, armed feet) -> hht_run's event-check arrays

    # ------------------------------------------------------------------------------
    # set-up
    # ------------------------------------------------------------------------------
    def initial_state(self, slope: float | None = None, active: list[str] | None = None,
                      q: np.ndarray | None = None, qd: np.ndarray | None = None) -> State:
        """The placed, corrected start state (or one from absolute ``q``, ``q̇``)."""
        cs = self.cs
        p = cs.default_params(slope)
        act = frozenset(self.model.initial_pins if active is None else active)
        q0 = place(self.model) if q is None else np.asarray(q, float)
        rows = active_rows(cs, act)
        for name in act:
            if name in cs.pin_rows:
                pin = self.model.pin(name)
                for c in pin.coords:
                    target = q0[cs.index(pin.node, c)]
                    if pin.is_foot and c == "y":
                        target = 0.0  # a stance foot stands on the ground
                    p[cs.param(f"{name}.{c}")] = target
        z, _res = correct_positions(cs, cs.z_from_q(q0), p, rows)
        if qd is None:
            qd_g, mask = initial_velocity_guess(self.model)
        else:
            qd_g, mask = np.asarray(qd, float), np.ones(cs.nq, dtype=bool)
        zd = project_velocities(cs, z, qd_g, mask, p, rows)
        return self.make_state(z, zd, p, act)

    def make_state(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray, active: frozenset[str], t: float = 0.0) -> State:
        """A state with consistent q̈₀ and λ₀, penalty flags set from ``active``."""
        cs = self.cs
        p = p.copy()
        for u in self._uni:
            if u.method == "penalty":
                p[cs.param(f"{u.name}.active")] = 1.0 if u.name in active else 0.0
        rows = active_rows(cs, active)
        z = np.ascontiguousarray(z, dtype=float)
        zd = np.ascontiguousarray(zd, dtype=float)
        zdd, lam = consistent_accelerations(cs, z, zd, p, rows)
        s = State(t, z, zd, zdd, lam, p, frozenset(active))
        s.energy = EnergyLedger(E0=self.total_energy(s))
        return s

    def project(self, z: np.ndarray, zd: np.ndarray, p: np.ndarray,
                active: frozenset[str]) -> tuple[np.ndarray, np.ndarray]:
        """Coordinates ``z`` corrected onto h = 0 and rates ``zd`` projected onto
        B ż = 0 for the constraints in force with ``active`` (a perturbed state made
        consistent)."""
        cs = self.cs
        rows = active_rows(cs, frozenset(active))
        z, _ = correct_positions(cs, z, p, rows)
        zd = project_velocities(cs, z, cs.phi_jacobian(z, p) @ zd, np.ones(cs.nq, dtype=bool), p, rows)
        return z, zd

    def reset(self, state: State | None = None, **kw: Any) -> State:
        """Start a run from ``state`` (copied) or from the model's placed start state
        (``kw`` as :meth:`initial_state`). The contact bookkeeping starts afresh: no foot
        armed, no scuffs, the pinned foot as the last stance. The event log and the
        statistics are cleared."""
        s = state.copy() if state is not None else self.initial_state(**kw)
        q = self.cs.positions(s.z, s.p)
        xs = [q[self._foot_xy[f.name][0]] for f in self._feet if f.name in s.active]
        s.contact = ContactBookkeeping(frozenset(), max(xs) if xs else -np.inf, 0)
        self.state = s
        self.events = []
        self.stats = StepStats()
        return self.state

    def set_state(self, state: State) -> State:
        """Continue from ``state`` (copied) exactly as it is, contact bookkeeping
        included (a state from :meth:`get_state`, say). The event log is cleared."""
        self.state = state.copy()
        self.events = []
        return self.state

    def get_state(self) -> State:
        """A copy of the current state."""
        if self.state is None:
            raise RuntimeError("call reset() before get_state()")
        return self.state.copy()

    def set_params(self, p: np.ndarray) -> None:
        """Set the current state's runtime parameters [SI units, as ``cs.param_names``];
        the cached kernel outputs are dropped when anything changed."""
        s = self.state
        if s is None:
            raise RuntimeError("call reset() before set_params()")
        p = np.asarray(p, dtype=float)
        if p.shape != s.p.shape:
            raise ValueError(f"parameter vector has shape {p.shape}; the model {self.model.name!r} has "
                             f"{s.p.shape[0]} parameters ({', '.join(self.cs.param_names)})")
        if not np.array_equal(p, s.p):
            s.p = p
            s.clear_cache()

    def aux(self, s: State | None = None) -> dict[str, Any]:
        """The kernel outputs at ``s`` (default: the current state): absolute q [m, rad],
        q̇, V [J], powers [W], unilateral H and Ḣ; from the state's cache when it has
        them, else evaluated and cached."""
        s = self.state if s is None else s
        if s.aux is None:
            s.aux = self.cs.aux(s.z, s.zd, s.p)
        return s.aux

    @property
    def scuffs(self) -> int:
        """Swing-foot scuffs since the last :meth:`reset` (see :class:`ContactBookkeeping`)."""
        return self.state.contact.scuffs if self.state is not None else 0

    def foot_indices(self, foot: str) -> tuple[int, int]:
        """Indices of foot pin ``foot``'s node x and y in the absolute coordinates q."""
        try:
            return self._foot_xy[foot]
        except KeyError:
            raise KeyError(f"no foot named {foot!r}; feet are {sorted(self._foot_xy)}") from None

    # ------------------------------------------------------------------------------
    # energies
    # ------------------------------------------------------------------------------
    def energies(self, s: State) -> dict[str, float]:
        """T, V (incl. springs and active penalty springs), E = T + V [J], powers [W]."""
        cs = self.cs
        cs.evaluate(s.z, s.zd, s.zdd, s.lam, s.p)
        T = cs.kinetic_energy(s.zd)
        aux = cs.aux(s.z, s.zd, s.p)
        return {"T": T, "V": aux["V"], "E": T + aux["V"], "P_diss": aux["P_diss"], "P_act": aux["P_act"]}

    def total_energy(self, s: State) -> float:
        return self.energies(s)["E"]

    def energy_balance_error(self, s: State | None = None) -> float:
        """E(t) − E(0) + dissipated + impact losses − actuator work [J]."""
        s = s or self.state
        e = s.energy
        return self.total_energy(s) - e.E0 + e.losses - e.actuator_work

    # ------------------------------------------------------------------------------
    # stepping
    # ------------------------------------------------------------------------------
    def _trial(self, s: State, h: float) -> tuple[State, int]:
        """One HHT step with the active set of ``s``, plus the energy ledger update."""
        rows = active_rows(self.cs, s.active)
        g_n = s.forces
        if g_n is None:
            g_n = generalized_force(self.cs, s)
        if self.compiled_step:
            st = self.settings
            lam0 = np.zeros(self.cs.m)
            lam0[rows] = s.lam[rows]
            r = self.cs.hht_solve(KernelState(s.z, s.zd, s.zdd, s.lam, g_n[0], g_n[1]), s.p, rows,
                                  self._kernel_settings(h), s.zdd, lam0)
            iters, res = r.iterations, r.residual
            if r.code != 0:
                raise _NoConvergence(res, {1: f"no convergence in {st.max_iter} iterations",
                                           2: "singular Newton matrix", 3: "non-finite residual"}[r.code])
            s1 = self._state_after(s, r, h)
            a1 = r.aux
        else:
            s1, iters, res = hht_step(self.cs, self.settings, s, h, rows, g_n)
            s1.forces = generalized_force_current(self.cs, s1)
            a1 = self.cs.aux(s1.z, s1.zd, s1.p)
        return self._finish_trial(s, s1, h, a1, res), iters

    def _finish_trial(self, s: State, s1: State, h: float, a1: dict, res: float) -> State:
        """A solved step's energy ledger (trapezoidal work of the dissipation and
        actuator powers from ``s`` to ``s1``) and cached aux."""
        self.stats.worst_residual = max(self.stats.worst_residual, res)
        a0 = s.aux if s.aux is not None else self.cs.aux(s.z, s.zd, s.p)
        e = s.energy.copy()
        e.dissipated += 0.5 * h * (a0["P_diss"] + a1["P_diss"])
        wa = 0.5 * h * (a0["P_act"] + a1["P_act"])
        e.actuator_work += wa
        e.hydraulic += 0.5 * h * (a0["P_hyd"] + a1["P_hyd"])
        if wa > 0:
            e.positive_actuator_work += wa
        s1.energy = e
        s1.p = s.p.copy()
        s1.aux = a1
        s.aux = a0
        return s1

    def _solve_cut(self, s: State, h: float) -> tuple[State, float]:
        """A converged step from ``s`` of length ``h`` or less (cut in halves on failure)."""
        cuts = 0
        worst = 0.0
        detail = ""
        while True:
            try:
                s1, iters = self._trial(s, h)
                self.stats.iterations += iters
                self.stats.solves += 1
                self.stats.history.append(iters)
                return s1, h
            except _NoConvergence as exc:
                worst, detail = max(worst, exc.residual), exc.detail
                if cuts >= self.settings.max_cuts:
                    raise SolverError(s.t, h, worst, detail) from None
                cuts += 1
                self.stats.cuts += 1
                self.events.append(Event(s.t, "step_cut", "newton", {"h": h / 2, "detail": detail}))
                h /= 2

    def step(self, dt: float | None = None, _first: State | None = None) -> State:
        """Advance the state by ``dt`` [s] (default ``settings.dt``), handling events.
        (``_first``: the already solved first trial of length dt, from hht_run.)"""
        if self.state is None:
            raise RuntimeError("call reset() before step()")
        dt = self.settings.dt if dt is None else float(dt)
        if not (dt > 0 and np.isfinite(dt)):
            raise ValueError(f"step dt = {dt} s must be a positive number")
        s = self.state
        target = s.t + dt
        self.stats.substeps = 0
        guard = 0
        while target - s.t > 1e-12 * max(1.0, abs(target)):
            guard += 1
            if guard > 10000:
                raise SolverError(s.t, target - s.t, float("nan"), "too many sub-steps (event chattering)")
            # the first try is exactly dt (as the compiled fast path takes it)
            if guard == 1 and _first is not None:
                s1, h = _first, dt
            else:
                s1, h = self._solve_cut(s, dt if guard == 1 else target - s.t)
            s = self._handle_events(s, s1, h)
            self.stats.substeps += 1
        s.steps = self.state.steps + 1
        self.state = s
        return s

    def _kernel_settings(self, h: float, evaluate_start: bool = False) -> KernelSettings:
        """The compiled step's settings for a step of ``h`` [s]."""
        st = self.settings
        return KernelSettings(h, st.alpha, st.tol_q, st.tol_h, st.tol_r, st.max_iter, self.model.arm_height,
                              st.simplified_for(self.cs.n + self.cs.m), evaluate_start)

    @staticmethod
    def _state_after(s: State, r: StepResult, h: float) -> State:
        """The state at the end of the compiled step ``r`` of length ``h`` [s] from ``s``
        (its energy ledger still that of ``s``)."""
        e = r.end
        s1 = State(s.t + h, e.z, e.zd, e.zdd, e.lam, s.p, s.active, s.energy, s.steps + 1, s.contact)
        s1.forces = (e.g, e.M)
        return s1

    def _event_flags(self, active: frozenset[str], armed: frozenset[str]) -> tuple[np.ndarray, np.ndarray]:
        """The event checks of hht_run for an active set and the armed feet:
        per unilateral [mode, sign, row], per foot [mode, y index, y row, armed]."""
        cs = self.cs
        uni = []
        for u in self._uni:
            if u.name not in active:
                mode = 0
            elif u.method == "penalty":
                mode = 1
            elif u.release_with is not None and u.release_with in active:
                mode = 2
            else:
                mode = 3
            uni += [mode, u.sign, cs.multiplier_rows.get(u.name, -1)]
        feet = []
        for f in self._feet:
            ry = cs.pin_rows[f.name][f.coords.index("y")] if "y" in f.coords else -1
            feet += [1 if f.name in active else 0, self._foot_xy[f.name][1], ry, 1 if f.name in armed else 0]
        return np.array(uni, dtype=float), np.array(feet, dtype=float)

    def advance(self, n_steps: int) -> State:
        """``n_steps`` steps of ``settings.dt``. Event-free stretches run in one
        compiled call (``hht_run``); a step where an event check fires, or Newton
        fails, is redone by :meth:`step` with the full event logic."""
        if not self.compiled_step:
            for _ in range(n_steps):
                self.step()
            return self.state
        cs, st = self.cs, self.settings
        left = int(n_steps)
        while left > 0:
            s = self.state
            # after new parameters (an action) hht_run evaluates the start state itself
            evaluate_start = s.forces is None or s.aux is None or "raw" not in s.aux
            start = KernelState(s.z, s.zd, s.zdd, s.lam)
            if not evaluate_start:
                start.g, start.M, start.aux = s.forces[0], s.forces[1], s.aux["raw"]
            e = s.energy
            ledger = (e.dissipated, e.actuator_work, e.hydraulic, e.positive_actuator_work)
            key = (s.active, s.contact.armed)
            flags = self._run_flags.get(key)
            if flags is None:
                flags = self._run_flags[key] = self._event_flags(s.active, s.contact.armed)
            run = cs.hht_run(left, active_rows(cs, s.active), self._kernel_settings(st.dt, evaluate_start), s.p,
                             start, ledger, flags[0], flags[1])
            if run.start is not None:  # no step done: the event logic below starts from s
                s.forces = (run.start.g, run.start.M)
                s.aux = cs.aux_dict(run.start.aux)
            # feet that hht_run armed on their way up
            now_armed = s.contact.armed | {f.name for f, on in zip(self._feet, run.armed) if on}
            contact = s.contact if now_armed == s.contact.armed else replace(s.contact, armed=now_armed)
            s.contact = contact
            if run.done:
                end = run.end
                en = e.copy()
                en.dissipated, en.actuator_work, en.hydraulic, en.positive_actuator_work = \
                    (float(x) for x in run.ledger)
                t = s.t
                for _ in range(run.done):  # summed step by step, as step() does
                    t += st.dt
                s1 = State(t, end.z, end.zd, end.zdd, end.lam, s.p, s.active, en, s.steps + run.done, contact)
                s1.forces = (end.g, end.M)
                s1.aux = cs.aux_dict(end.aux)
                self.state = s1
                self.stats.iterations += run.iterations
                self.stats.solves += run.done
                self.stats.history.extend([run.iterations / run.done] * run.done)
                left -= run.done
            if left > 0 and run.reason != RUN_DONE:
                first = None
                if run.reason == RUN_EVENT:  # the step that fired, as _trial would have solved it
                    s = self.state
                    tr = run.trial
                    first = self._finish_trial(s, self._state_after(s, tr, st.dt), st.dt, tr.aux, tr.residual)
                    self.stats.iterations += tr.iterations
                    self.stats.solves += 1
                    self.stats.history.append(tr.iterations)
                self.step(_first=first)
                left -= 1
        return self.state

    # ------------------------------------------------------------------------------
    # events
    # ------------------------------------------------------------------------------
    def _violation(self, aux: dict, k: int) -> float:
        """Signed distance into the violated side of unilateral k (> 0 violated)."""
        return -self._uni[k].sign * float(aux["H"][k])

    def _locate(self, s: State, h: float, fn, f0: tuple[float, float],
                f1: tuple[float, float]) -> tuple[State, float]:
        """Redo the step from ``s`` to the zero of ``fn`` (``fn(aux) -> (f, ḟ)``, f < 0
        before the event; ``f0``, ``f1`` its values at the step's two ends).

        The source's first estimate (4.16) is the linear one; the event functions here
        (a knee closing on its stop while it accelerates, a falling foot) are curved
        enough that it took 4-8 re-solves to reach ``event_tol``. Each estimate is
        instead the root of the cubic Hermite interpolant of f and ḟ on the current
        bracket (the rates come with every state), which the bracket then shrinks to."""
        lo, hi = 0.0, h
        (flo, dlo), (fhi, dhi) = f0, f1
        best = None
        for _ in range(self.settings.event_iter):
            tm = _hermite_root(lo, hi, flo, dlo, fhi, dhi)
            # kept off the bracket's ends (a margin small against the estimates' error)
            tm = min(max(tm, lo + 1e-6 * (hi - lo)), hi - 1e-6 * (hi - lo)) if hi - lo > 1e-14 else hi
            s_m, tm = self._solve_cut(s, tm)
            fm, dm = fn(s_m.aux)
            best = (s_m, tm)
            if abs(fm) <= self.settings.event_tol:
                break
            if fm < 0:
                lo, flo, dlo = tm, fm, dm
            else:
                hi, fhi, dhi = tm, fm, dm
            if hi - lo < 1e-13:
                break
        return best

    def _handle_events(self, s: State, s1: State, h: float) -> State:
        """The state that follows ``s`` over the trial step ``s1`` of length ``h`` [s]:
        ``s1`` itself, or the state at the earliest located event after its handling.
        Feet that rose above the arm height in ``s1`` are armed, and scuffs counted,
        whichever state follows."""
        a0, a1 = s.aux, s1.aux
        armed, scuffs = s.contact.armed, s.contact.scuffs
        cands: list[tuple[float, str, int]] = []  # (fraction, kind, index)
        for k, u in enumerate(self._uni):
            if u.name in s.active:
                continue
            v0, v1 = self._violation(a0, k), self._violation(a1, k)
            if v0 <= 0 < v1:
                cands.append((v0 / (v0 - v1), "unilateral", k))
        stance = [f for f in self._feet if f.name in s.active]
        stance_x = max((a1["q"][self._foot_xy[f.name][0]] for f in stance), default=s.contact.last_stance_x)
        for k, foot in enumerate(self._feet):
            if foot.name in s.active:
                continue
            ix, iy = self._foot_xy[foot.name]
            y0, y1 = a0["q"][iy], a1["q"][iy]
            if y1 > self.model.arm_height and foot.name not in armed:
                armed = armed | {foot.name}
            if y0 >= 0 > y1:
                ahead = a1["q"][ix] - stance_x >= self.model.min_step_length
                if a1["qd"][iy] < 0 and ahead and foot.name in armed:
                    cands.append((y0 / (y0 - y1), "heel", k))
                else:
                    scuffs += 1
                    self.events.append(Event(s1.t, "scuff", foot.name, {"x": float(a1["q"][ix])}))
        contact = s.contact if (armed, scuffs) == (s.contact.armed, s.contact.scuffs) else \
            replace(s.contact, armed=armed, scuffs=scuffs)
        if cands:
            frac, kind, k = min(cands)
            if kind == "unilateral":
                u = self._uni[k]
                sg = -u.sign
                fn = lambda a: (sg * float(a["H"][k]), sg * float(a["Hd"][k]))  # noqa: E731
                s_e, _ = self._locate(s, h, fn, fn(a0), fn(a1))
                s_e.contact = contact
                return self._activate_unilateral(s_e, u)
            foot = self._feet[k]
            iy = self._foot_xy[foot.name][1]
            fn = lambda a: (-float(a["q"][iy]), -float(a["qd"][iy]))  # noqa: E731
            s_e, _ = self._locate(s, h, fn, fn(a0), fn(a1))
            s_e.contact = contact
            return self.heel_strike(s_e, foot.name)
        s1.contact = contact
        out = self._end_of_step_checks(s, s1, h)
        out.contact = contact
        return out

    def _end_of_step_checks(self, s: State, s1: State, h: float) -> State:
        """Releases at the end of a step with no activation: penalty stops that open,
        multiplier constraints whose λ changes sign, feet whose normal force turns
        tensile. Returns ``s1`` or the state after the release."""
        cs = self.cs
        a0, a1 = s.aux, s1.aux
        for k, u in enumerate(self._uni):
            if u.name not in s.active:
                continue
            if u.method == "penalty":
                H0, H1 = float(a0["H"][k]), float(a1["H"][k])
                if self.settings.locate_release and self._violation(a0, k) > 0 >= self._violation(a1, k):
                    return self._release_located(s, h, k, a0, a1)
                if H0 * H1 < 0 or self._violation(a1, k) <= 0:
                    # (4.17): re-solve the step with the constraint off
                    off = s.copy()
                    off.active = s.active - {u.name}
                    off.p[cs.param(f"{u.name}.active")] = 0.0
                    off.aux = cs.aux(off.z, off.zd, off.p)
                    s_off, _ = self._solve_cut(off, h)
                    if self._violation(s_off.aux, k) > 0:
                        continue  # still violated: keep the active result
                    released = 0.5 * u.K * H0 ** 2  # the penalty spring's energy at t
                    s_off.energy.penalty_release += released
                    self.events.append(Event(s_off.t, "knee_stop_off", u.name, {"released_energy_J": released}))
                    return s_off
            else:
                i = cs.multiplier_rows[u.name]
                if u.release_with is not None and u.release_with in s1.active:
                    continue  # a latch: held in both directions while its foot is in stance
                if s.lam[i] * s1.lam[i] < 0:
                    s2 = s1.copy()
                    s2.active = s1.active - {u.name}
                    s2.lam[i] = 0.0
                    s2.aux = a1
                    self.events.append(Event(s2.t, "constraint_off", u.name, {"lambda": float(s1.lam[i])}))
                    return self._reconsistent(s2)
        for foot in self._feet:
            if foot.name not in s1.active:
                continue
            i_y = cs.pin_rows[foot.name][foot.coords.index("y")] if "y" in foot.coords else None
            if i_y is not None and s1.lam[i_y] > 0 and s.lam[i_y] > 0:
                # the normal force on the foot is −λ_y: tensile, so the foot lifts off
                s2 = s1.copy()
                s2.active = s1.active - {foot.name}
                for i in cs.pin_rows[foot.name]:
                    s2.lam[i] = 0.0
                s2.aux = a1
                self.events.append(Event(s2.t, "lift_off", foot.name, {"normal_force_N": float(-s1.lam[i_y])}))
                return self._reconsistent(s2)
        return s1

    def _release_located(self, s: State, h: float, k: int, a0: dict, a1: dict) -> State:
        """Release penalty unilateral k where its violation reaches zero inside the step
        (``Settings.locate_release``); the step's rest is then taken with it off."""
        u = self._uni[k]
        sg = u.sign
        # f = −violation: negative while the stop is closed, zero where it opens
        fn = lambda a: (sg * float(a["H"][k]), sg * float(a["Hd"][k]))  # noqa: E731
        s_e, _ = self._locate(s, h, fn, fn(a0), fn(a1))
        H_e = float(s_e.aux["H"][k])
        off = s_e.copy()
        off.active = s_e.active - {u.name}
        off.p[self.cs.param(f"{u.name}.active")] = 0.0
        released = 0.5 * u.K * H_e ** 2  # ≈ 0: the spring is open where it is released
        off.energy.penalty_release += released
        self.events.append(Event(off.t, "knee_stop_off", u.name, {"released_energy_J": released}))
        return self._reconsistent(off)

    def _reconsistent(self, s: State) -> State:
        """Recompute q̈ and λ for a new active set (the velocities are kept)."""
        rows = active_rows(self.cs, s.active)
        s.zdd, s.lam = consistent_accelerations(self.cs, s.z, s.zd, s.p, rows)
        s.forces = None
        s.aux = self.cs.aux(s.z, s.zd, s.p)
        return s

    def _activate_unilateral(self, s: State, u) -> State:
        s = s.copy()
        s.active = s.active | {u.name}
        if u.method == "penalty":
            s.p[self.cs.param(f"{u.name}.active")] = 1.0
            self.events.append(Event(s.t, "knee_stop_on", u.name))
            return self._reconsistent(s)
        self.events.append(Event(s.t, "constraint_on", u.name))
        return self.impact(s, s.active)[0]

    def impact(self, s: State, new_active: frozenset[str]) -> tuple[State, float]:
        """The plastic impact onto the active set ``new_active``; returns the state after
        it and the kinetic energy it took [J]."""
        cs = self.cs
        rows = active_rows(cs, new_active)
        cs.evaluate(s.z, s.zd, s.zdd, s.lam, s.p)
        T_minus = cs.kinetic_energy(s.zd)
        zd_plus, _Lam = plastic_impact(cs, s.z, s.zd, s.p, rows, self._engaged_stop_rows(s))
        cs.evaluate(s.z, zd_plus, s.zdd, s.lam, s.p)
        T_plus = cs.kinetic_energy(zd_plus)
        s.zd = zd_plus
        s.active = frozenset(new_active)
        s.energy = s.energy.copy()
        s.energy.impact_loss += T_minus - T_plus
        return self._reconsistent(s), T_minus - T_plus

    def _engaged_stop_rows(self, s: State) -> np.ndarray:
        """Velocity rows Ḣ = c·Φ ż of the engaged penalty stops: a stiff stop that is
        already in contact does not compress within an impulse, so during a plastic
        impact it acts as a rigid constraint (as knees are locked at heel strike in
        the passive-walking literature); its penalty spring carries on afterwards."""
        cs = self.cs
        out = []
        Phi = None
        for u in self._uni:
            if u.method == "penalty" and u.name in s.active:
                if Phi is None:
                    Phi = cs.phi_jacobian(s.z, s.p)
                c = np.zeros(cs.nq)
                for node, coord, coef in u.terms:
                    c[cs.index(node, coord)] += coef
                out.append(c @ Phi)
        return np.array(out).reshape(-1, cs.n)

    def heel_strike(self, s: State, foot: str) -> State:
        """Pin ``foot`` where it is, release the other feet, and apply the plastic impact."""
        cs = self.cs
        s = s.copy()
        q = cs.positions(s.z, s.p)
        pin = self.model.pin(foot)
        for c in pin.coords:
            s.p[cs.param(f"{foot}.{c}")] = q[cs.index(pin.node, c)]
        others = {f.name for f in self._feet if f.name != foot}
        new_active = (s.active - others) | {foot}
        s.contact = replace(s.contact, armed=s.contact.armed - ({foot} | others),
                            last_stance_x=float(q[cs.index(pin.node, "x")]))
        # the impact acts on the walker as it is (knees locked); constraints released
        # with the trailing foot are let go afterwards, with no velocity jump
        s, impact_loss = self.impact(s, frozenset(new_active))
        released = {u.name for u in self._uni if u.release_with in others and u.name in s.active}
        if released:
            s.active = s.active - released
            for u in self._uni:
                if u.name in released and u.method == "penalty":
                    s.p[cs.param(f"{u.name}.active")] = 0.0
            s = self._reconsistent(s)
            for name in sorted(released):
                self.events.append(Event(s.t, "knee_release", name))
        self.events.append(Event(s.t, "heel_strike", foot, {
            "x": float(q[cs.index(pin.node, "x")]), "impact_energy_loss_J": float(impact_loss)},
            state=s.copy()))
        return s

    # ------------------------------------------------------------------------------
    # running
    # ------------------------------------------------------------------------------
    def run(self, duration: float, record: bool = True) -> dict[str, np.ndarray]:
        """Step for ``duration`` [s]; returns time series (t, z, zd, q, E, balance, h_res)."""
        if self.state is None:
            self.reset()
        n_steps = int(round(duration / self.settings.dt))
        out: dict[str, list] = {k: [] for k in ("t", "z", "zd", "q", "E", "balance", "h_res", "iters", "lam")}

        def rec(st: State) -> None:
            en = self.energies(st)
            rows = active_rows(self.cs, st.active)
            out["t"].append(st.t)
            out["z"].append(st.z.copy())
            out["zd"].append(st.zd.copy())
            out["q"].append(self.cs.positions(st.z, st.p))
            out["E"].append(en["E"])
            e = st.energy
            out["balance"].append(en["E"] - e.E0 + e.losses - e.actuator_work)
            self.cs.evaluate(st.z, st.zd, st.zdd, st.lam, st.p)
            out["h_res"].append(float(np.abs(self.cs.h[rows]).max(initial=0.0)))
            out["lam"].append(st.lam.copy())

        if record:
            rec(self.state)
            out["iters"].append(0)
        for _ in range(n_steps):
            it0 = self.stats.iterations
            self.step()
            if record:
                rec(self.state)
                out["iters"].append(self.stats.iterations - it0)
        return {k: np.array(v) for k, v in out.items()}
