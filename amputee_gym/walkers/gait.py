"""Passive gait: walking step by step, gait measures, limit cycles and Floquet multipliers.

A *step* runs from one heel strike to the next. The Poincaré section is the state just
after heel strike, with the new stance foot moved to x = 0.

The limit-cycle search is Newton shooting on the Poincaré map with a
finite-difference Jacobian. The map is written in a local chart of the section
manifold ``{h_A(z) = 0, B_A ż = 0}`` (A the active set after heel strike):
``z = z* + N u_q`` corrected back onto h = 0, ``ż = ż* + N u_v`` projected onto
B ż = 0, with N an orthonormal basis of the null space of ``B_A(z*)``. The
coordinates ``u = (u_q, u_v)`` are independent, so the Floquet multipliers are the
eigenvalues of the map's Jacobian in u. For a symmetric walker one step is the
period, with the legs swapped; for an asymmetric one a stride of two steps.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from ..solver.hht import SolverError, active_rows
from ..solver.simulator import Simulator
from ..solver.start import correct_positions, project_velocities
from ..solver.state import State
from .falls import WALK_FALL_LIMITS, FallCheck
# the env imports these from this module
from .falls import FALL_HEIGHT, MAX_KNEE_FLEXION_RAD, FallIndices, fall_indices  # noqa: F401


class GaitError(RuntimeError):
    """The walker fell, or no periodic gait was found."""


@dataclass
class StepRecord:
    """One step: stance leg, duration [s], length [m], knee stop activations,
    impact energy loss [J] and the post-impact state."""

    stance: str
    step_time_s: float
    step_length_m: float
    knee_stop_events: int
    impact_energy_loss_J: float
    t_end: float = 0.0
    state: State | None = None

    def as_json(self) -> dict[str, Any]:
        return {"stance": self.stance, "step_time_s": self.step_time_s, "step_length_m": self.step_length_m,
                "knee_stop_events": self.knee_stop_events, "impact_energy_loss_J": self.impact_energy_loss_J}


@dataclass
class WalkResult:
    steps: list[StepRecord]
    fell: bool
    reason: str
    duration_s: float
    distance_m: float
    energy_balance_error_J: float
    impact_loss_J: float
    dissipated_J: float
    actuator_work_J: float
    penalty_release_J: float
    scuffs: int
    mass_kg: float
    trajectory: dict[str, np.ndarray] = field(default_factory=dict)


def with_slope(sim: Simulator, state: State, slope: float) -> State:
    """``state`` with gravity tilted for ``slope`` [rad]."""
    p = state.p.copy()
    gx, gy = sim.model.gravity_vector(slope)
    p[sim.cs.param("gravity.x")], p[sim.cs.param("gravity.y")] = gx, gy
    return sim.make_state(state.z, state.zd, p, state.active, state.t)


def leg_label(sim: Simulator, foot: str) -> str:
    """The label of ``foot``'s leg (the foot's name where the walker lists no leg for it)."""
    w = sim.model.walker
    return w.leg(foot).label if w is not None and foot in w.feet else foot


def walk(sim: Simulator, n_steps: int | None = 10, duration: float | None = None, record: bool = False,
         max_step_time: float = 5.0, on_step: Callable[[StepRecord], None] | None = None,
         on_sample: Callable[[Simulator], None] | None = None) -> WalkResult:
    """Walk from ``sim.state`` until ``n_steps`` heel strikes, ``duration`` [s] or a fall
    (:data:`~.falls.WALK_FALL_LIMITS`: the highest node below half a leg length)."""
    s0 = sim.state
    assert s0 is not None, "reset the simulator first"
    fall = FallCheck(sim.model, sim.cs, WALK_FALL_LIMITS)
    steps: list[StepRecord] = []
    t_last = s0.t
    stance = next((f.name for f in sim.model.feet if f.name in s0.active), None)
    q0 = sim.cs.positions(s0.z, s0.p)
    x_last = float(q0[sim.cs.index(sim.model.pin(stance).node, "x")]) if stance else 0.0
    x_start = x_last
    ev_seen = len(sim.events)
    knee_events = 0
    fell, reason = False, "steps"
    traj: dict[str, list] = {"t": [], "q": [], "qd": [], "E": [], "losses": [], "work": [], "balance": []}
    while True:
        if n_steps is not None and len(steps) >= n_steps:
            break
        if duration is not None and sim.state.t - s0.t >= duration - 1e-12:
            reason = "duration"
            break
        try:
            sim.step()
        except SolverError as exc:
            fell, reason = True, f"solver: {exc}"
            break
        if record:
            st = sim.state
            E = sim.total_energy(st)
            traj["t"].append(st.t)
            traj["q"].append(sim.cs.positions(st.z, st.p))
            traj["qd"].append(sim.cs.phi_jacobian(st.z, st.p) @ st.zd)
            traj["E"].append(E)
            traj["losses"].append(st.energy.losses)
            traj["work"].append(st.energy.actuator_work)
            traj["balance"].append(E - st.energy.E0 + st.energy.losses - st.energy.actuator_work)
        if on_sample is not None:
            on_sample(sim)
        for ev in sim.events[ev_seen:]:
            if ev.kind in ("knee_stop_on", "constraint_on"):
                knee_events += 1
            if ev.kind == "heel_strike":
                rec = StepRecord(
                    stance=leg_label(sim, stance) if stance else "?", step_time_s=ev.t - t_last,
                    step_length_m=ev.data["x"] - x_last, knee_stop_events=knee_events,
                    impact_energy_loss_J=ev.data["impact_energy_loss_J"], t_end=ev.t, state=ev.state)
                steps.append(rec)
                if on_step is not None:
                    on_step(rec)
                t_last, x_last, stance, knee_events = ev.t, ev.data["x"], ev.name, 0
        ev_seen = len(sim.events)
        why = fall.reason(sim.cs.positions(sim.state.z, sim.state.p))
        if why is not None:
            fell, reason = True, why
            break
        if sim.state.t - t_last > max_step_time:
            fell, reason = True, f"no heel strike within {max_step_time} s"
            break
    s = sim.state
    e = s.energy
    mass = sim.model.total_mass
    return WalkResult(
        steps=steps, fell=fell, reason=reason, duration_s=s.t - s0.t,
        distance_m=(x_last - x_start), energy_balance_error_J=sim.energy_balance_error(s),
        impact_loss_J=e.impact_loss - s0.energy.impact_loss, dissipated_J=e.dissipated - s0.energy.dissipated,
        actuator_work_J=e.actuator_work - s0.energy.actuator_work,
        penalty_release_J=e.penalty_release - s0.energy.penalty_release, scuffs=sim.scuffs, mass_kg=mass,
        trajectory={k: np.array(v) for k, v in traj.items()},
    )


def symmetry_index(a: float, b: float) -> float:
    """Robinson's symmetry index [%]: 100·(a − b)/(½(a + b))."""
    m = 0.5 * (a + b)
    return 100.0 * (a - b) / m if m else 0.0


def gait_summary(sim: Simulator, res: WalkResult, slope: float) -> dict[str, Any]:
    """The ``passive --json`` summary of a walk."""
    g = sim.model.gravity
    steps = res.steps
    t_walk = sum(st.step_time_s for st in steps)
    dist = sum(st.step_length_m for st in steps)
    speed = dist / t_walk if t_walk > 0 else 0.0
    # mechanical cost of transport: energy spent per weight and distance. Passive
    # walking spends potential energy: the loss at impacts plus dissipation, which
    # on a limit cycle equals m g d sin(γ).
    spent = res.impact_loss_J + res.dissipated_J + res.penalty_release_J + max(res.actuator_work_J, 0.0)
    cot = spent / (res.mass_kg * g * dist) if dist > 0 else float("nan")
    legs = sorted({st.stance for st in steps})
    asym = {"step_length": 0.0, "step_time": 0.0}
    if len(legs) == 2:
        by = {leg: [st for st in steps if st.stance == leg] for leg in legs}
        sound = "sound" if "sound" in by else legs[0]
        other = [leg for leg in legs if leg != sound][0]
        mean = lambda xs: float(np.mean(xs)) if xs else 0.0  # noqa: E731
        asym = {
            "step_length": symmetry_index(mean([s.step_length_m for s in by[sound]]),
                                          mean([s.step_length_m for s in by[other]])),
            "step_time": symmetry_index(mean([s.step_time_s for s in by[sound]]),
                                        mean([s.step_time_s for s in by[other]])),
        }
    return {
        "model": sim.model.name, "slope_rad": slope, "n_steps": len(steps), "fell": res.fell,
        "duration_s": res.duration_s, "distance_m": dist, "speed_m_s": speed, "cost_of_transport": cot,
        "energy_balance_error_J": res.energy_balance_error_J, "asymmetry": asym,
        "steps": [st.as_json() for st in steps],
    }


# ------------------------------------------------------------------------------------
# section state and the Poincaré map
# ------------------------------------------------------------------------------------
def axis_elements(sim: Simulator) -> list[str]:
    """Elements that have a length (R with three nodes, F, S, D, O)."""
    return [el.name for el in sim.model.elements if el.has_axis]


def section_state(sim: Simulator, s: State) -> dict[str, dict[str, float]]:
    """Axis angle from the slope normal [rad] and angular rate [rad/s] of every element
    with a length."""
    cs = sim.cs
    q = cs.positions(s.z, s.p)
    qd = cs.phi_jacobian(s.z, s.p) @ s.zd
    out = {}
    for name in axis_elements(sim):
        el = sim.model.element(name)
        k = cs.index(el.nodes[0], "theta")
        off = el.axis_angle_offset
        out[name] = {"angle_rad": float(q[k] + off), "rate_rad_s": float(qd[k])}
    return out


class PoincareMap:
    """The step (or stride) map at the section just after heel strike."""

    def __init__(self, sim: Simulator, period_steps: int | None = None, max_step_time: float = 5.0):
        self.sim = sim
        self.cs = sim.cs
        w = sim.model.walker
        legs = {leg.foot: list(leg.segments) for leg in w.legs} if w is not None else {}
        self.symmetric = w.symmetric if w is not None else False
        self.period_steps = period_steps or (1 if self.symmetric else 2)
        self.max_step_time = max_step_time
        self._perm = self._leg_permutation(legs) if self.period_steps % 2 == 1 else None

    @property
    def swaps_legs(self) -> bool:
        """Whether the map is a one-step map that swaps the legs at each step."""
        return self._perm is not None

    def _leg_permutation(self, legs: dict[str, list[str]]) -> tuple[np.ndarray, dict[str, str]]:
        """z index permutation and foot renaming that swap the two legs."""
        m = self.sim.model
        if len(legs) != 2:
            raise GaitError(f"{m.name}: a one-step map needs walker.legs with two legs of matching elements")
        (la, ea), (lb, eb) = legs.items()
        node_map: dict[str, str] = {}
        for x, y in zip(ea, eb):
            for na, nb in zip(m.element(x).nodes, m.element(y).nodes):
                node_map[na], node_map[nb] = nb, na
        names_map = {la: lb, lb: la}
        na, nb = m.pin(la).node, m.pin(lb).node
        node_map.setdefault(na, nb)
        node_map.setdefault(nb, na)
        # unilateral constraints swap with the constraint whose terms map onto theirs
        terms = {u.name: sorted((n, c, k) for n, c, k in u.terms) for u in m.unilateral}
        for u in m.unilateral:
            mapped = sorted((node_map.get(n, n), c, k) for n, c, k in u.terms)
            for v, tv in terms.items():
                if tv == mapped:
                    names_map[u.name] = v
        names = self.cs.z_names
        perm = []
        for nm in names:
            node, c = nm.rsplit(".", 1)
            target = f"{node_map.get(node, node)}.{c}"
            if target not in names:
                raise GaitError(f"{m.name}: swapping legs maps {nm} to {target}, which is not an independent "
                                "coordinate; the leg swap needs a symmetric model")
            perm.append(names.index(target))
        return np.array(perm), names_map

    # -- charts ---------------------------------------------------------------------
    def normalize(self, s: State) -> State:
        """Shift x so the stance foot is at x = 0, and swap legs for a one-step map."""
        cs = self.cs
        s = s.copy()
        stance = self.stance_of(s)
        q = cs.positions(s.z, s.p)
        x0 = q[cs.index(self.sim.model.pin(stance).node, "x")]
        for i, nm in enumerate(cs.z_names):
            if nm.endswith(".x"):
                s.z[i] -= x0
        for pin in self.sim.model.pins:
            if pin.name in s.active and "x" in pin.coords:
                s.p[cs.param(f"{pin.name}.x")] -= x0
        return s

    def swap(self, s: State) -> State:
        perm, names_map = self._perm
        feet = {a: b for a, b in names_map.items() if a in {f.name for f in self.sim.model.feet}}
        s = s.copy()
        s.z, s.zd, s.zdd = s.z[perm], s.zd[perm], s.zdd[perm]
        p = s.p.copy()
        for a, b in feet.items():
            for c in ("x", "y"):
                ia, ib = self.cs.param_index.get(f"{a}.{c}"), self.cs.param_index.get(f"{b}.{c}")
                if ia is not None and ib is not None:
                    p[ia] = s.p[ib]
        s.p = p
        s.active = frozenset(names_map.get(a, a) for a in s.active)
        return self.sim.make_state(s.z, s.zd, s.p, s.active, s.t)

    def stance_of(self, s: State) -> str:
        st = [f.name for f in self.sim.model.feet if f.name in s.active]
        if len(st) != 1:
            raise GaitError(f"expected one stance foot on the section, found {st}")
        return st[0]

    def chart(self, ref: State) -> tuple[np.ndarray, int]:
        cs = self.cs
        rows = active_rows(cs, ref.active)
        cs.evaluate(ref.z, ref.zd, ref.zdd, ref.lam, ref.p)
        B = cs.B[rows].copy()
        if len(rows):
            _, sv, vt = np.linalg.svd(B)
            rank = int((sv > 1e-9 * max(sv.max(), 1.0)).sum())
            N = vt[rank:].T
        else:
            N = np.eye(cs.n)
        # translations along the ground are not part of the state
        return N, N.shape[1]

    def from_u(self, ref: State, N: np.ndarray, u: np.ndarray) -> State:
        cs = self.cs
        d = N.shape[1]
        rows = active_rows(cs, ref.active)
        z, _ = correct_positions(cs, ref.z + N @ u[:d], ref.p, rows)
        mask = np.ones(cs.nq, dtype=bool)
        Phi = cs.phi_jacobian(z, ref.p)
        qd_target = Phi @ (ref.zd + N @ u[d:])
        zd = project_velocities(cs, z, qd_target, mask, ref.p, rows)
        return self.sim.make_state(z, zd, ref.p, ref.active, 0.0)

    def to_u(self, ref: State, N: np.ndarray, s: State) -> np.ndarray:
        return np.concatenate([N.T @ (s.z - ref.z), N.T @ (s.zd - ref.zd)])

    # -- the map ------------------------------------------------------------------------
    def advance(self, s: State) -> tuple[State, list[StepRecord]]:
        """Walk ``period_steps`` steps from a section state; return the next section state."""
        sim = self.sim
        sim.reset(s)
        res = walk(sim, n_steps=self.period_steps, max_step_time=self.max_step_time)
        if res.fell or len(res.steps) < self.period_steps:
            raise GaitError(f"{sim.model.name}: the walker did not complete the step ({res.reason})")
        s1 = self.normalize(res.steps[-1].state)
        if self._perm is not None:
            s1 = self.swap(s1)
        return s1, res.steps


@dataclass
class LimitCycle:
    state: State
    multipliers: np.ndarray
    steps: list[StepRecord]
    period_steps: int
    residual: float
    iterations: int

    @property
    def stable(self) -> bool:
        return bool(np.all(np.abs(self.multipliers) < 1.0))


def find_limit_cycle(sim: Simulator, start: State | None = None, tol: float = 1e-8, max_iter: int = 20,
                     fd_step: float = 1e-6, period_steps: int | None = None,
                     progress: Callable[[str], None] | None = None) -> LimitCycle:
    """Newton shooting on the Poincaré map from ``start`` (default: walk one step from
    the model's start state and take the post-impact state)."""
    pm = PoincareMap(sim, period_steps)
    say = progress or (lambda _m: None)
    if start is None:
        sim.reset()
        # one period from the model's start: the section then has the start's stance leg
        res = walk(sim, n_steps=pm.period_steps)
        if res.fell or not res.steps:
            raise GaitError(f"{sim.model.name}: the start state does not reach a heel strike ({res.reason})")
        start = pm.normalize(res.steps[-1].state)
        if pm.swaps_legs and pm.stance_of(start) != sim.model.initial_pins[0]:
            start = pm.swap(start)
    ref = start
    res_norm = prev = np.inf
    steps: list[StepRecord] = []
    for it in range(max_iter):
        N, d = pm.chart(ref)
        x0 = pm.from_u(ref, N, np.zeros(2 * d))
        x1, steps = pm.advance(x0)
        r = pm.to_u(ref, N, x1)
        res_norm = float(np.abs(r).max())
        say(f"shooting iteration {it}: |P(x) - x| = {res_norm:.3e}")
        J = np.zeros((2 * d, 2 * d))
        for j in range(2 * d):
            du = np.zeros(2 * d)
            du[j] = fd_step
            xp, _ = pm.advance(pm.from_u(ref, N, du))
            xm, _ = pm.advance(pm.from_u(ref, N, -du))
            J[:, j] = (pm.to_u(ref, N, xp) - pm.to_u(ref, N, xm)) / (2 * fd_step)
        # converged, or stalled at the noise floor of event location (≈1e-9)
        stalled = it > 0 and res_norm > 0.5 * prev and res_norm < 100 * tol
        prev = res_norm
        if res_norm < tol or stalled:
            mult = np.linalg.eigvals(J)
            order = np.argsort(-np.abs(mult))
            return LimitCycle(x0, mult[order], steps, pm.period_steps, res_norm, it)
        du = np.linalg.solve(J - np.eye(2 * d), -r)
        # damped update: keep the step inside the region where the gait exists
        scale = min(1.0, 0.2 / max(float(np.abs(du).max()), 1e-300))
        ref = pm.from_u(ref, N, scale * du)
    raise GaitError(f"{sim.model.name}: shooting did not converge in {max_iter} iterations "
                    f"(|P(x) - x| = {res_norm:.3e})")


def multipliers_json(mult: np.ndarray) -> list[list[float]]:
    return [[float(m.real), float(m.imag)] for m in mult]


def limit_cycle_summary(sim: Simulator, lc: LimitCycle, slope: float) -> dict[str, Any]:
    t = sum(st.step_time_s for st in lc.steps)
    d = sum(st.step_length_m for st in lc.steps)
    return {
        "model": sim.model.name, "slope_rad": slope, "period_steps": lc.period_steps, "stable": lc.stable,
        "speed_m_s": d / t if t > 0 else 0.0, "floquet_multipliers": multipliers_json(lc.multipliers),
        "steps": [{"stance": st.stance, "step_time_s": st.step_time_s, "step_length_m": st.step_length_m}
                  for st in lc.steps],
        "section_state": section_state(sim, lc.state),
    }

