"""The simulator: HHT steps, step cuts, unilateral constraints, foot contact, energy.

One :class:`Simulator` wraps one compiled model (the equations and the settings, which
a step never changes). Its :class:`State` holds everything a step depends on and is
the only thing a step changes: the contact bookkeeping and the cached kernel outputs
included, so that it can be copied, pickled, saved and restored with no special cases.
The simulator keeps only outputs beside it: the event log and the Newton statistics.
The event logic is :class:`~.events.EventHandling`'s (``solver/events.py``).
"""

from __future__ import annotations

from dataclasses import replace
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
from .start import consistent_accelerations, correct_positions, project_velocities
from .events import Event, EventHandling
from .samples import StepSamples
from .state import ContactBookkeeping, EnergyLedger, State
from .stick_slip import StickSlip
from .muscles import Muscles, MuscleStepError
from .control import CompiledControl, unsupported


class Simulator(EventHandling):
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
        #: the model's foot pins, and each one's (x, y) coordinate indices (read-only)
        self.foot_pins = [pin for pin in self.model.feet]
        self.foot_xy = {pin.name: (cs.index(pin.node, "x"), cs.index(pin.node, "y")) for pin in self.foot_pins}
        self._run_flags: dict = {}  # (active set, armed feet) -> hht_run's event-check arrays
        #: the stick-slip bookkeeping of each ground contact element (read-only)
        self.stick_slip = [StickSlip.of(cs, el) for el in self.model.elements if el.STICK_SLIP]
        #: the muscle elements' states and their step after each solver step (solver/muscles.py)
        self.muscles = Muscles(cs, [el for el in self.model.elements if el.MUSCLE])
        #: a controller that runs after each solver step (``advance(state, aux)``, writing
        #: its excitations into the state's parameters and its own state into
        #: ``State.neural``): the reflex person (control/reflex.py); None without one
        self.neural = None
        #: the terrain the contact elements touch (level ground at y = 0 until set_terrain)
        self.terrain = None
        self._fric_aux = cs.aux_layout.index("P_fric") if "P_fric" in cs.aux_layout.extra else None
        self._work_aux = [cs.aux_layout.index(f"work:{nm}") for nm in cs.work_names]
        #: channels read after every committed solver step (None: nothing is read);
        #: cleared with the event log by :meth:`reset` and :meth:`set_state`
        self.samples: StepSamples | None = None
        #: the compiled control step (solver/control.py), False where it does not cover
        #: the model's events; None until the first advance
        self._control: CompiledControl | bool | None = None
        self._control_key: tuple | None = None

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
        if self.stick_slip:
            a = cs.aux(z, zd, p)
            for c in self.stick_slip:
                c.start(p, a)
        if self.muscles:
            self.muscles.equilibrate(p, cs.aux(z, zd, p))
        zdd, lam = consistent_accelerations(cs, z, zd, p, rows)
        s = State(t, z, zd, zdd, lam, p, frozenset(active))
        s.energy = EnergyLedger(E0=self.total_energy(s), positive_work=(0.0,) * len(self._work_aux))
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
        xs = [q[self.foot_xy[f.name][0]] for f in self.foot_pins if f.name in s.active]
        s.contact = ContactBookkeeping(frozenset(), max(xs) if xs else -np.inf, 0)
        self.state = s
        self.events = []
        self.stats = StepStats()
        if self.samples is not None:
            self.samples.clear()
        return self.state

    def set_state(self, state: State) -> State:
        """Continue from ``state`` (copied) exactly as it is, contact bookkeeping
        included (a state from :meth:`get_state`, say). The event log (and the samples)
        are cleared."""
        self.state = state.copy()
        self.events = []
        if self.samples is not None:
            self.samples.clear()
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
        changed = p != s.p
        if changed.any():
            lo, hi = self.cs.param_bounds
            pc = p[changed]
            if not (np.isfinite(pc) & (pc >= lo[changed]) & (pc <= hi[changed])).all():
                bad = ~(np.isfinite(p) & (p >= lo) & (p <= hi))
                i = int(np.flatnonzero(bad)[0])
                rng = f"in [{lo[i]:g}, {hi[i]:g}]" if np.isfinite(lo[i]) or np.isfinite(hi[i]) else "finite"
                raise ValueError(f"runtime parameter {self.cs.param_names[i]} = {float(p[i])!r} must be {rng} "
                                 "(Element.runtime_bounds)")
            s.p = p
            s.clear_cache()

    def set_terrain(self, terrain: "Terrain") -> None:
        """Walk on ``terrain`` (:class:`~amputee_gym.model.terrain.Terrain`) from now on:
        run-time data, no rebuild. Only a model with ground contact elements (G) reads
        the terrain; such a model uses vertical gravity (its slope is the terrain's)."""
        from ..model.terrain import Terrain

        if not isinstance(terrain, Terrain):
            raise TypeError(f"terrain must be an amputee_gym.model.terrain.Terrain, not {type(terrain).__name__}")
        if not self.cs.uses_terrain:
            raise ValueError(f"model {self.model.name!r} has no ground contact elements (type G): it does not "
                             "read a terrain")
        self.terrain = terrain
        self.cs.set_terrain(terrain.buffer())
        if self.state is not None:
            self.state.clear_cache()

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
            return self.foot_xy[foot]
        except KeyError:
            raise KeyError(f"no foot named {foot!r}; feet are {sorted(self.foot_xy)}") from None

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
                                  self.kernel_settings(h), s.zdd, lam0)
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
        if self._fric_aux is not None:
            i = self._fric_aux
            e.friction += 0.5 * h * (a0["raw"][i] + a1["raw"][i])
        if self._work_aux:
            pw = list(e.positive_work) or [0.0] * len(self._work_aux)
            for j, i in enumerate(self._work_aux):
                w = 0.5 * h * (a0["raw"][i] + a1["raw"][i])
                if w > 0:
                    pw[j] += w
            e.positive_work = tuple(pw)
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
            t_before = s.t
            s = self._handle_events(s, s1, h)
            if self.muscles:
                self._advance_muscles(s, s.t - t_before)
            if self.neural is not None:
                self.neural.advance(s, s.aux if s.aux is not None else self.cs.aux(s.z, s.zd, s.p))
            self.stats.substeps += 1
            if self.samples is not None:
                self.samples.take_state(s)
        s.steps = self.state.steps + 1
        self.state = s
        return s

    def _advance_muscles(self, s: State, h: float) -> None:
        """The muscles' activation and fibres over the solved substep of ``h`` [s] that
        ended at ``s`` (solver/muscles.py), in place; then the accelerations the new tendon
        forces give, so that the next step starts from a consistent state."""
        aux = s.aux if s.aux is not None else self.cs.aux(s.z, s.zd, s.p)
        energy = s.energy.copy()
        try:
            energy.metabolic += self.muscles.advance(s, h, aux)
        except ValueError as exc:
            raise MuscleStepError(s.t, h, str(exc)) from None
        s.energy = energy
        s.zdd, s.lam = consistent_accelerations(self.cs, s.z, s.zd, s.p, active_rows(self.cs, s.active))

    def kernel_settings(self, h: float, evaluate_start: bool = False) -> KernelSettings:
        """The compiled step's settings for a step of ``h`` [s]."""
        st = self.settings
        return KernelSettings(h, st.alpha, st.tol_q, st.tol_h, st.tol_r, st.max_iter, self.model.arm_height,
                              st.simplified_for(self.cs.n + self.cs.m), evaluate_start)

    @staticmethod
    def _state_after(s: State, r: StepResult, h: float) -> State:
        """The state at the end of the compiled step ``r`` of length ``h`` [s] from ``s``
        (its energy ledger still that of ``s``)."""
        e = r.end
        s1 = State(s.t + h, e.z, e.zd, e.zdd, e.lam, s.p, s.active, s.energy, s.steps + 1, s.contact, s.neural)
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
        for f in self.foot_pins:
            ry = cs.pin_rows[f.name][f.coords.index("y")] if "y" in f.coords else -1
            feet += [1 if f.name in active else 0, self.foot_xy[f.name][1], ry, 1 if f.name in armed else 0]
        return np.array(uni, dtype=float), np.array(feet, dtype=float)

    def advance(self, n_steps: int) -> State:
        """``n_steps`` steps of ``settings.dt``. Event-free stretches run in one
        compiled call (``hht_run``); a step where an event check fires, or Newton
        fails, is redone by :meth:`step` with the full event logic."""
        if not self.compiled_step or self.muscles or self.neural is not None:
            for _ in range(n_steps):
                self.step()
            return self.state
        control = self._compiled_control()
        if control:
            return control.advance(n_steps)
        return self._advance_runs(n_steps)

    def advance_jobs(self, n_steps: int):
        """:meth:`advance` as a generator of ``control_run`` calls
        (:meth:`.control.CompiledControl.advance_jobs`), for a batched vector env to make
        together with other simulators' calls; where the compiled control step does not
        cover this simulator, it advances here without yielding. Returns the state."""
        control = self._compiled_control() if self.compiled_step else False
        if control:
            return (yield from control.advance_jobs(n_steps))
        return self.advance(n_steps)

    def _compiled_control(self) -> "CompiledControl | bool":
        """The compiled control step for the current settings, or False where
        :func:`.control.unsupported` says the Python event logic must run."""
        st = self.settings
        key = (st.control, st.locate_release, st.locate_contact_onset, st.dt, st.event_tol, st.event_iter, st.max_cuts)
        if self._control is None or self._control_key != key:
            self._control = CompiledControl(self) if unsupported(self) is None else False
            self._control_key = key
        return self._control

    def _advance_runs(self, n_steps: int) -> State:
        """:meth:`advance` without the compiled control step: ``hht_run``'s event-free
        stretches, and :meth:`step` for the steps where an event check fires."""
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
            ledger = (e.dissipated, e.actuator_work, e.hydraulic, e.positive_actuator_work, e.friction,
                      *(e.positive_work or (0.0,) * len(self._work_aux)))
            modes = tuple((s.p[c.i_stick], s.p[c.i_dir]) for c in self.stick_slip)
            key = (s.active, s.contact.armed, modes, st.locate_contact_onset)
            flags = self._run_flags.get(key)
            if flags is None:
                flags = self._run_flags[key] = self._event_flags(s.active, s.contact.armed) + (
                    np.array([v for c in self.stick_slip for v in c.flags(s.p, st.locate_contact_onset)], dtype=float),)
            smp = self.samples
            record = (smp.rec, smp.scratch(left)) if smp is not None else None
            run = cs.hht_run(left, active_rows(cs, s.active), self.kernel_settings(st.dt, evaluate_start), s.p,
                             start, ledger, flags[0], flags[1], flags[2], record)
            if run.start is not None:  # no step done: the event logic below starts from s
                s.forces = (run.start.g, run.start.M)
                s.aux = cs.aux_dict(run.start.aux)
            # feet that hht_run armed on their way up
            now_armed = s.contact.armed | {f.name for f, on in zip(self.foot_pins, run.armed) if on}
            contact = s.contact if now_armed == s.contact.armed else replace(s.contact, armed=now_armed)
            s.contact = contact
            if run.done:
                end = run.end
                en = e.copy()
                led = [float(x) for x in run.ledger]
                en.dissipated, en.actuator_work, en.hydraulic, en.positive_actuator_work, en.friction = led[:5]
                en.positive_work = tuple(led[5:])
                t = s.t
                ts = []
                for _ in range(run.done):  # summed step by step, as step() does
                    t += st.dt
                    ts.append(t)
                if smp is not None:
                    smp.take(ts, record[1][:run.done])
                s1 = State(t, end.z, end.zd, end.zdd, end.lam, s.p, s.active, en, s.steps + run.done, contact, s.neural)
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
