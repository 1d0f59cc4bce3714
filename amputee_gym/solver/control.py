"""Whole solver steps, their events included, in one compiled call.

``equations/control_step.c::control_run`` runs :meth:`Simulator.step`'s sub-step loop
and :class:`~.events.EventHandling`'s event logic in C, for the events it covers:
penalty stops, heel strikes, lift-off, scuffs and stick-slip contacts. A solver step
that needs anything else (a Newton failure that the step cuts do not mend, event
chattering, a singular impact) is handed back before it starts, and
:meth:`Simulator.step` takes it; such hand-overs are counted in
:attr:`CompiledControl.fallbacks`.

:func:`unsupported` says which simulators must keep the Python event logic
(``Settings.control = "python"`` forces it): multiplier unilateral constraints,
located releases or contact onsets, the Python reference step, and systems too large
for the C state kept on the stack.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from .events import Event
from .state import ContactBookkeeping, EnergyLedger, State

if TYPE_CHECKING:
    from .simulator import Simulator

# the sizes of control_step.c
CT_MAXU, CT_MAXF, CT_MAXC, CT_MAXT, CT_MAXPIN = 8, 4, 8, 8, 3
CT_HEAD, CT_EVW = 16, 5
CT_UW = 5 + 2 * CT_MAXT
CT_FW = 3 + 2 * CT_MAXPIN + 1 + CT_MAXPIN + 1
CT_CW = 11
#: the largest system (coordinates) whose C state the compiled control step keeps
MAX_COORDINATES = 40
CT_DONE, CT_HEEL, CT_FALLBACK, CT_FULL = 0, 1, 2, 3
_KINDS = {1: "contact_on", 2: "slip", 3: "contact_off", 4: "stick", 5: "knee_stop_on", 6: "knee_stop_off",
          7: "heel_strike", 8: "knee_release", 9: "lift_off", 10: "scuff", 11: "step_cut"}
#: hht_core's failure codes, as Simulator._trial names them
_NEWTON_FAILURES = {1: "no convergence in {max_iter} iterations", 2: "singular Newton matrix",
                    3: "non-finite residual"}
_MAX_EVENTS = 256
_MAX_SAMPLES = 2048


def unsupported(sim: "Simulator") -> str | None:
    """Why ``sim``'s events need the Python event logic, or None when the compiled
    control step covers them."""
    st, cs, model = sim.settings, sim.cs, sim.model
    if st.control != "compiled":
        return "Settings.control is 'python'"
    if not sim.compiled_step:
        return "the Python reference step (compiled_step=False)"
    if sim.muscles:
        return "muscle elements (their activation and fibres step in Python after each solver step)"
    if st.locate_release:
        return "Settings.locate_release"
    if st.locate_contact_onset:
        return "Settings.locate_contact_onset"
    if cs.n > MAX_COORDINATES:
        return f"{cs.n} coordinates (the compiled control step takes at most {MAX_COORDINATES})"
    uni = list(model.unilateral)
    if any(u.method != "penalty" for u in uni):
        return "multiplier unilateral constraints"
    if len(uni) > CT_MAXU or len(sim.foot_pins) > CT_MAXF or len(sim.stick_slip) > CT_MAXC:
        return "more stops, feet or contacts than the compiled control step holds"
    if any(len(u.terms) > CT_MAXT for u in uni):
        return "a unilateral constraint of more terms than the compiled control step holds"
    if any(len(f.coords) > CT_MAXPIN or len(cs.pin_rows.get(f.name, ())) > CT_MAXPIN for f in sim.foot_pins):
        return "a foot pin of more coordinates than the compiled control step holds"
    return None


class CompiledControl:
    """The buffers and the translation between :class:`State` and ``control_run``'s
    flat arrays, for one simulator."""

    def __init__(self, sim: "Simulator"):
        cs = sim.cs
        self.cs = cs
        n, m, na, npar = cs.n, cs.m, cs.aux_layout.size, len(cs.param_names)
        self.nwork = len(cs.work_names)
        o = CT_HEAD
        self.o_z, self.o_zd, self.o_zdd = o, o + n, o + 2 * n
        self.o_lam = o + 3 * n
        self.o_g = self.o_lam + m
        self.o_M = self.o_g + n
        self.o_aux = self.o_M + n * n
        self.o_p = self.o_aux + na
        self.o_led = self.o_p + npar
        self.o_flags = self.o_led + 5 + self.nwork
        self.st = np.zeros(self.o_flags + CT_MAXF + CT_MAXU + CT_MAXF)
        self.ev = np.zeros(_MAX_EVENTS * CT_EVW)
        self.info = np.zeros(8)
        self.settings = np.zeros(9)
        self.smp = np.zeros(0)
        # addresses taken once: numpy's .ctypes costs microseconds a call
        self._ptr = (self.settings.ctypes.data, self.st.ctypes.data, self.ev.ctypes.data, self.info.ctypes.data)
        self._smp_ptr = None
        self._settings_key: tuple | None = None
        self.feet = [f.name for f in sim.foot_pins]
        self.uni = [u.name for u in sim.model.unilateral]
        self.contacts = [c.name for c in sim.stick_slip]
        self._foot_set = set(self.feet)
        self._desc: dict[frozenset, tuple[np.ndarray, int]] = {}
        self._active: dict[tuple, frozenset] = {}
        #: solver steps handed to :meth:`Simulator.step` (Python's event logic)
        self.fallbacks = 0
        self._sim = sim

    # ---- the model's description ----------------------------------------------------------
    def _description(self, fixed: frozenset[str]) -> tuple[np.ndarray, int]:
        """``control_run``'s description of the model's events; ``fixed``: the active
        pins that are not feet (their rows are held throughout, as the permanent ones);
        with its address."""
        d = self._desc.get(fixed)
        if d is not None:
            return d
        sim, cs, st = self._sim, self.cs, self._sim.settings
        perm = sorted(list(cs.perm_rows) + [r for nm in fixed for r in cs.pin_rows.get(nm, ())])
        head = [len(self.uni), len(self.feet), len(self.contacts), len(perm), sim.model.arm_height,
                sim.model.min_step_length, st.event_tol, st.event_iter, st.dt, st.max_cuts]
        out = head + [0.0] * (CT_HEAD - len(head)) + [float(r) for r in perm]
        feet_index = {nm: k for k, nm in enumerate(self.feet)}
        for u in sim.model.unilateral:
            row = [cs.param(f"{u.name}.active"), feet_index.get(u.release_with, -1) if u.release_with else -1,
                   u.sign, u.K, len(u.terms)]
            terms = []
            for node, coord, coef in u.terms:
                terms += [cs.index(node, coord), coef]
            out += row + terms + [0.0] * (2 * CT_MAXT - len(terms))
        for f in sim.foot_pins:
            ix, iy = sim.foot_xy[f.name]
            pins = []
            for c in f.coords:
                pins += [cs.param(f"{f.name}.{c}"), cs.index(f.node, c)]
            rows = list(cs.pin_rows.get(f.name, ()))
            ry = rows[f.coords.index("y")] if "y" in f.coords else -1
            out += [ix, iy, len(f.coords)] + pins + [0.0] * (2 * CT_MAXPIN - len(pins)) \
                + [len(rows)] + rows + [0.0] * (CT_MAXPIN - len(rows)) + [ry]
        for c in sim.stick_slip:
            out += [c.i_stick, c.i_dir, c.i_ax, c.i_ay, c.i_x, c.i_y, c.a_delta, c.a_delta_rate, c.a_slip,
                    c.a_margin, c.a_ft]
        arr = np.array(out, dtype=float)
        d = self._desc[fixed] = (arr, arr.ctypes.data)
        return d

    # ---- state in and out --------------------------------------------------------------
    def _pack(self, s: State, sub_target: float) -> frozenset[str]:
        b, cs = self.st, self.cs
        n, m = cs.n, cs.m
        e = s.energy
        b[0:9] = (s.t, s.steps, sub_target, s.contact.last_stance_x, s.contact.scuffs, e.impact_loss,
                  e.penalty_release, s.forces is not None, s.aux is not None and "raw" in s.aux)
        b[self.o_z:self.o_z + n] = s.z
        b[self.o_zd:self.o_zd + n] = s.zd
        b[self.o_zdd:self.o_zdd + n] = s.zdd
        b[self.o_lam:self.o_lam + m] = s.lam
        if s.forces is not None:
            b[self.o_g:self.o_g + n] = s.forces[0]
            b[self.o_M:self.o_M + n * n] = s.forces[1].ravel()
        if b[8]:
            b[self.o_aux:self.o_p] = s.aux["raw"]
        b[self.o_p:self.o_led] = s.p
        pw = e.positive_work or (0.0,) * self.nwork
        b[self.o_led:self.o_flags] = (e.dissipated, e.actuator_work, e.hydraulic, e.positive_actuator_work,
                                      e.friction, *pw)
        fl = self.o_flags
        act, armed = s.active, s.contact.armed
        b[fl:fl + CT_MAXF + CT_MAXU + CT_MAXF] = 0.0
        for k, nm in enumerate(self.feet):
            b[fl + k] = nm in act
            b[fl + CT_MAXF + CT_MAXU + k] = nm in armed
        for k, nm in enumerate(self.uni):
            b[fl + CT_MAXF + k] = nm in act
        return frozenset(a for a in act if a not in self._foot_set and a not in self.uni)

    def _unpack(self, s0: State, fixed: frozenset[str]) -> State:
        b, cs = self.st, self.cs
        n, m = cs.n, cs.m
        fl = self.o_flags
        flags = tuple(b[fl:fl + CT_MAXF + CT_MAXU + CT_MAXF].astype(bool).tolist())
        key = (flags, fixed)
        got = self._active.get(key)
        if got is None:
            act = frozenset([nm for k, nm in enumerate(self.feet) if flags[k]]
                            + [nm for k, nm in enumerate(self.uni) if flags[CT_MAXF + k]]) | fixed
            armed = frozenset(nm for k, nm in enumerate(self.feet) if flags[CT_MAXF + CT_MAXU + k])
            got = self._active[key] = (act, armed)
        act, armed = got
        t, steps, _sub, lsx, scuffs, il, pr = b[0:7].tolist()
        c0 = s0.contact
        contact = c0 if (armed, lsx, int(scuffs)) == (c0.armed, c0.last_stance_x, c0.scuffs) else \
            ContactBookkeeping(armed, lsx, int(scuffs))
        led = b[self.o_led:self.o_flags].tolist()
        e0 = s0.energy
        energy = EnergyLedger(e0.E0, led[0], led[1], il, pr, led[2], led[3], led[4], tuple(led[5:]), e0.metabolic)
        s = State(t, b[self.o_z:self.o_z + n].copy(), b[self.o_zd:self.o_zd + n].copy(),
                  b[self.o_zdd:self.o_zdd + n].copy(), b[self.o_lam:self.o_lam + m].copy(),
                  b[self.o_p:self.o_led].copy(), act, energy, int(steps), contact, s0.neural)
        if b[7]:
            s.forces = (b[self.o_g:self.o_g + n].copy(), b[self.o_M:self.o_M + n * n].reshape(n, n).copy())
        if b[8]:
            s.aux = cs.aux_dict(b[self.o_aux:self.o_p].copy())
        return s

    def _events(self, k: int, heel_state: State | None) -> None:
        """Append the call's ``k`` events to the simulator's log."""
        ev = self.ev[:k * CT_EVW].reshape(k, CT_EVW).tolist()
        new: list[Event] = []
        for t, kind, idx, v1, v2 in ev:
            kind = _KINDS[int(kind)]
            i = int(idx)
            if kind in ("contact_on", "slip", "contact_off", "stick"):
                data = {"x": v1} if kind in ("contact_on", "stick") else {"tangential_force_N": v1}
                if kind == "contact_on" and not v2:
                    data["located"] = False
                new.append(Event(t, kind, self.contacts[i], data))
            elif kind in ("knee_stop_on", "knee_stop_off", "knee_release"):
                new.append(Event(t, kind, self.uni[i], {"released_energy_J": v1} if kind == "knee_stop_off" else {}))
            elif kind == "heel_strike":
                new.append(Event(t, kind, self.feet[i], {"x": v1, "impact_energy_loss_J": v2},
                                 state=heel_state.copy() if heel_state is not None else None))
            elif kind == "step_cut":
                detail = _NEWTON_FAILURES[i].format(max_iter=self._sim.settings.max_iter)
                new.append(Event(t, kind, "newton", {"h": v1, "detail": detail}))
            elif kind == "lift_off":
                new.append(Event(t, kind, self.feet[i], {"normal_force_N": v1}))
            else:
                new.append(Event(t, kind, self.feet[i], {"x": v1}))
        # the stops a heel strike releases come in index order; events.py logs them by name
        j = 0
        while j < len(new):
            r = j
            while r < len(new) and new[r].kind == "knee_release":
                r += 1
            if r > j:
                new[j:r] = sorted(new[j:r], key=lambda e: e.name)
            j = r + 1
        self._sim.events.extend(new)

    # ---- running ------------------------------------------------------------------------
    def advance(self, n_steps: int) -> State:
        """``n_steps`` solver steps of ``settings.dt`` from the simulator's state."""
        return run_jobs(self.advance_jobs(n_steps))

    def advance_jobs(self, n_steps: int):
        """:meth:`advance` as a generator: it yields each ``control_run`` call it needs as a
        job (:data:`Job`), is sent the call's return value, and returns the state.
        :func:`run_jobs` makes the calls one by one; a batched vector env makes the calls
        of many simulators in one ``control_run_batch``."""
        sim, cs = self._sim, self.cs
        st = sim.settings
        smp = sim.samples
        nrec = len(smp.rec) if smp is not None else 0
        if nrec and self.smp.size < _MAX_SAMPLES * (nrec + 1):
            self.smp = np.zeros(_MAX_SAMPLES * (nrec + 1))
            self._smp_ptr = self.smp.ctypes.data
        rec_ptr = smp.rec.ctypes.data if nrec else 0
        p_set, p_st, p_ev, p_info = self._ptr
        key = (st.dt, st.alpha, st.tol_q, st.tol_h, st.tol_r, st.max_iter, st.newton)
        if key != self._settings_key:
            self.settings[:] = sim.kernel_settings(st.dt).as_array()
            self._settings_key = key
        left = int(n_steps)
        sub = float("nan")
        while left > 0:
            s0 = sim.state
            fixed = self._pack(s0, sub)
            _desc, desc_ptr = self._description(fixed)
            reason = yield (cs, (left, desc_ptr, p_set, p_st, p_ev, _MAX_EVENTS, rec_ptr, nrec,
                                 self._smp_ptr if nrec else 0, _MAX_SAMPLES if nrec else 0, p_info, cs.work_ptr))
            done, iters, solves, _r, worst, nev, nsmp, cuts = self.info[:8].tolist()
            s = self._unpack(s0, fixed)
            sim.state = s
            if nev:
                self._events(int(nev), s if reason == CT_HEEL else None)
            if nsmp:
                rows = self.smp[:int(nsmp) * (nrec + 1)].reshape(int(nsmp), nrec + 1)
                smp.take(rows[:, 0], rows[:, 1:])
            stats = sim.stats
            stats.iterations += int(iters)
            stats.solves += int(solves)
            if solves:
                stats.history.extend([iters / solves] * max(int(done), 1))
            stats.worst_residual = max(stats.worst_residual, worst)
            stats.cuts += int(cuts)
            left -= int(done)
            sub = float(self.st[2])
            if reason == CT_FALLBACK:
                self.fallbacks += 1
                if np.isfinite(sub):  # the rest of a sub-step that began in C
                    sim.step(sub - s.t)
                else:
                    sim.step()
                sub = float("nan")
                left -= 1
        return sim.state


#: A ``control_run`` call that :meth:`CompiledControl.advance_jobs` yields: the
#: simulator's CompiledSystem (its kernels, workspace and terrain) and the call's twelve
#: arguments (integers and buffer addresses, in ``control_run``'s order).
Job = tuple


def run_jobs(gen):
    """Drive a generator of :data:`Job` s (:meth:`CompiledControl.advance_jobs`, or an
    env's step built on it), making each ``control_run`` call here, one after another;
    the generator's return value."""
    try:
        job = next(gen)
        while True:
            cs, args = job
            cs.bind()
            job = gen.send(cs.control_fn(*args))
    except StopIteration as stop:
        return stop.value
