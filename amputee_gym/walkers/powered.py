"""Powered periodic gaits: hip-torque profiles under which a stride repeats itself.

PPO looks for a gait locally, from wherever its policy is. This module asks the
question of existence directly: is there a periodic gait at speed v, with the hip
torque within its limit? It is shooting on the stride map (the Poincaré map of
:mod:`.gait`) with the torque as an unknown too.

**Unknowns.** The section state just after a heel strike, in the chart ``u`` of
:class:`~.gait.PoincareMap` (2d numbers), and per step a hip torque profile: the
torque that swings the swing thigh forward (its reaction on the stance thigh) is

``τ_j(s) = Σ_k a_jk sin(kπ s / T_j)``  for 0 ≤ s ≤ T_j, zero after,

with s [s] the time since the step's heel strike, ``a_jk`` [N·m] and the window
``T_j`` [s] per stance leg j. The torque is set at every time step from the
profile at the step's midpoint. The sine basis starts at zero at each heel strike, so
the torque is continuous there when the window before has ended.

**Problem** (SLSQP, :meth:`PeriodicGaitProblem.solve_constrained`), with every
output's derivative by forward differences from one set of strides:

- equalities: the stride returns to its start, ``P(u) − u = 0``;
- inequalities: the torque stays within the actuator's limit (on a grid of each
  window); the swing knee reaches its stop at least ``knee_margin_s`` (20 ms) before
  each heel strike, so the stride keeps the passive gait's sequence of events (a foot
  that strikes on a flexed knee is a different, discontinuous branch of the map);
  the swing foot clears the ground by at least ``clearance_m`` (3 mm) from a quarter
  of the step until 20 ms before the strike: no scuffing, which the simulator counts
  but lets pass (physics.md §6), so the gait does not rely on a foot passing through the
  ground; the env's fall criteria (:class:`~amputee_gym.env.AmputeeWalkEnv` ends an
  episode on them), so that a gait found here is one the env lets walk: each knee
  flexed at most ``max_knee_flexion`` (100°), no node but a foot below the ground,
  the hip above ``fall_height`` (0.6) leg lengths (:data:`~.falls.ENV_FALL_LIMITS`,
  checked by :class:`~.falls.FallCheck`); optionally a least speed;
- objective: the speed (maximised), or the mechanical cost of transport (positive
  work / (m g L)).

A stride that falls or breaks the event sequence returns outputs far from feasible,
which the line search steps back from. :func:`continue_gaits` follows the solution
over a list of slopes, each solved from the one before: from the passive cycle down
to level ground. :meth:`PeriodicGaitProblem.polish` then converges the start state
by Newton with the profile held.

A trust-region least-squares version (weighted residuals, hinges for the
inequalities) was tried first and stalled where an inequality became active.

The map must be smooth for this: build the simulator with
``Settings(locate_release=True)``. With the source's scheme the knee stops open on
the step grid, and the map jumps by ~1e-3 where a release moves by a step, which
stalls the solver at that level (measured: a residual of 2e-3 at 1.75°).

The result is open-loop in phase: it says the gait exists, not that it is stable.
:meth:`PeriodicGaitProblem.multipliers` gives its Floquet multipliers.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..model.elements import Actuator
from ..solver.simulator import Simulator
from ..solver.state import State
from .falls import ENV_FALL_LIMITS, FALL_HEIGHT, MAX_KNEE_FLEXION_RAD, FallCheck, FallLimits
from .gait import GaitError, PoincareMap, leg_label, walk, with_slope

#: the optimisation's constraints (see the module docstring)
KNEE_MARGIN_S = 0.02
CLEARANCE_M = 0.003
_WINDOW_BOUNDS_S = (0.25, 1.2)
_TORQUE_GRID = np.linspace(0.0, 1.0, 21)[1:-1]


@dataclass
class HipProfile:
    """Swing-forward hip torque [N·m] per stance foot, as a function of the time since
    the step's heel strike [s]: ``Σ_k a_k sin(kπ s/T)`` on [0, T], zero after."""

    coeffs: dict[str, np.ndarray]
    window_s: dict[str, float]

    def swing_torque(self, stance: str, s: float) -> float:
        a, T = self.coeffs[stance], self.window_s[stance]
        if not (0.0 <= s <= T):
            return 0.0
        return float(a @ np.sin(np.arange(1, len(a) + 1) * math.pi * s / T))

    def peak_torque(self) -> float:
        """The largest |τ| [N·m] on a grid of each window."""
        peaks = []
        for a in self.coeffs.values():
            S = np.sin(math.pi * np.outer(_TORQUE_GRID, np.arange(1, len(a) + 1)))
            peaks.append(float(np.abs(S @ a).max()))
        return max(peaks)

    def as_json(self) -> dict[str, Any]:
        return {"coeffs_Nm": {k: [float(x) for x in v] for k, v in self.coeffs.items()},
                "window_s": {k: float(v) for k, v in self.window_s.items()}}

    @classmethod
    def from_json(cls, d: dict[str, Any]) -> "HipProfile":
        return cls({k: np.asarray(v, dtype=float) for k, v in d["coeffs_Nm"].items()},
                   {k: float(v) for k, v in d["window_s"].items()})


def hip_actuator(sim: Simulator) -> Actuator:
    """The hip torque actuator a powered gait drives: the walker's first torque actuator."""
    m = sim.model
    w = m.walker
    if w is None or not w.torque_actuators or len(w.legs) != 2:
        raise GaitError(f"model {m.name!r}: a powered gait needs a walker: section with a hip torque actuator "
                        f"and two legs (actuators {[a.name for a in m.actuators]}, "
                        f"legs {sorted(w.feet) if w is not None else []})")
    return m.hip_actuator


def swing_plus(sim: Simulator) -> str:
    """The foot whose thigh a positive hip actuator value swings forward (the thigh
    that carries the actuator's node)."""
    m = sim.model
    hip = hip_actuator(sim)
    return next(leg.foot for leg in m.walker.legs if hip.node in m.element(leg.thigh).nodes)


@dataclass
class StrideResult:
    """One powered stride from a section state: the next section state, its duration
    [s], length [m], positive and net actuator work [J], the mechanical energy it lost
    [J] (impacts, dissipation, penalty releases), per step the knee margin [s] (heel
    strike time minus the time the swing knee reached its stop) and the swing foot's
    clearance [m], and the scuffs the simulator counted; over the whole stride, each
    leg's largest knee flexion [rad] (thigh angle minus shank angle, as the env
    measures it), the lowest node that is not a foot [m], the lowest hip [m], and the
    first reason the stride's fall limits (the env's, by default) gave, None if none."""

    state: State
    time_s: float
    length_m: float
    positive_work_J: float
    actuator_work_J: float
    losses_J: float
    knee_margin_s: list[float]
    clearance_m: list[float]
    scuffs: int
    knee_flexion_rad: dict[str, float] = field(default_factory=dict)
    lowest_node_m: float = math.inf
    lowest_hip_m: float = math.inf
    steps: list = field(default_factory=list)
    fall_reason: str | None = None


def powered_stride(sim: Simulator, pm: PoincareMap, start: State, profile: HipProfile,
                   max_step_time: float = 2.0, n_steps: int | None = None,
                   fall_limits: FallLimits = ENV_FALL_LIMITS) -> StrideResult:
    """Walk ``n_steps`` steps (default ``pm.period_steps``, a stride) from ``start``
    under ``profile`` (the torque is set at each time step from the profile at the
    step's midpoint); raise :class:`GaitError` if the walker falls (by
    :func:`~.gait.walk`'s limits) or does not complete them. The result's extremes of
    the fall measures are those of ``fall_limits``'s checker."""
    cs = sim.cs
    n_steps = pm.period_steps if n_steps is None else int(n_steps)
    i_hip = cs.param(f"{hip_actuator(sim).name}.u")
    plus = swing_plus(sim)
    dt = sim.settings.dt
    sim.reset(start)
    track = {"t": start.t, "stance": pm.stance_of(start), "seen": 0, "k": 0}
    heights: list[list[tuple[float, float]]] = [[] for _ in range(n_steps)]
    other = {f.name: next(g.name for g in sim.model.feet if g.name != f.name) for f in sim.model.feet}
    watch = _FallWatch(FallCheck(sim.model, cs, fall_limits))

    def set_torque(sim: Simulator) -> None:
        for e in sim.events[track["seen"]:]:
            if e.kind == "heel_strike":
                track["t"], track["stance"] = e.t, e.name
                track["k"] += 1
        track["seen"] = len(sim.events)
        s = sim.state
        stance = track["stance"]
        swing = other[stance]
        q = cs.positions(s.z, s.p)
        watch.sample(q)
        if track["k"] < n_steps:
            heights[track["k"]].append((s.t - track["t"], float(q[sim.foot_indices(swing)[1]])))
        tau = profile.swing_torque(stance, s.t + dt / 2 - track["t"])
        u = tau if swing == plus else -tau
        if s.p[i_hip] != u:
            p = s.p.copy()
            p[i_hip] = u
            sim.set_params(p)

    set_torque(sim)
    e0 = sim.state.energy.copy()
    res = walk(sim, n_steps=n_steps, on_sample=set_torque, max_step_time=max_step_time)
    if res.fell or len(res.steps) < n_steps:
        raise GaitError(f"the powered stride did not complete ({res.reason})")
    end = res.steps[-1].state
    # the knee margin of each step, from the event log
    margins: list[float] = []
    locked: dict[str, float] = {}
    for e in sim.events:
        if e.kind == "knee_stop_on":
            locked[e.name] = e.t
        elif e.kind == "knee_stop_off":
            locked.pop(e.name, None)
        elif e.kind == "heel_strike" and len(margins) < n_steps:
            stop = _knee_stop_of(sim, e.name)
            margins.append(e.t - locked[stop] if stop in locked else -1.0)
    clearance = []
    for k, rec in enumerate(res.steps[:n_steps]):
        h = [y for t, y in heights[k] if 0.25 * rec.step_time_s <= t <= rec.step_time_s - 0.02]
        clearance.append(min(h) if h else 0.0)
    e1 = end.energy
    return StrideResult(
        state=pm.normalize(end), time_s=sum(r.step_time_s for r in res.steps),
        length_m=sum(r.step_length_m for r in res.steps),
        positive_work_J=e1.positive_actuator_work - e0.positive_actuator_work,
        actuator_work_J=e1.actuator_work - e0.actuator_work, losses_J=e1.losses - e0.losses,
        knee_margin_s=margins, clearance_m=clearance, scuffs=sim.scuffs, knee_flexion_rad=dict(watch.flexion),
        lowest_node_m=watch.lowest_node, lowest_hip_m=watch.lowest_hip, steps=res.steps, fall_reason=watch.reason)


class _FallWatch:
    """The extremes of a fall check's measures over a walk, sampled from absolute
    positions q: each knee's largest flexion [rad], the lowest non-foot node [m] and
    the lowest hip [m]; and the check's first fall reason."""

    def __init__(self, check: FallCheck):
        self.check = check
        self.ix = check.indices
        self.flexion = {leg: -math.inf for leg in self.ix.knees}
        self.lowest_node = self.lowest_hip = math.inf
        self.reason: str | None = None

    def sample(self, q: np.ndarray) -> None:
        if self.reason is None:
            self.reason = self.check.reason(q)
        for leg, (a, b) in self.ix.knees.items():
            self.flexion[leg] = max(self.flexion[leg], float(q[a] - q[b]))
        if self.ix.non_foot_y.size:
            self.lowest_node = min(self.lowest_node, float(q[self.ix.non_foot_y].min()))
        self.lowest_hip = min(self.lowest_hip, float(q[self.ix.hip_y]))


def _knee_stop_of(sim: Simulator, foot: str) -> str:
    """The penalty knee stop of ``foot``'s leg (by the model's naming, knee_stop_<leg>)."""
    leg = leg_label(sim, foot)
    for name in (f"knee_stop_{foot}", f"knee_stop_{leg}"):
        if any(u.name == name for u in sim.model.unilateral):
            return name
    raise GaitError(f"model {sim.model.name!r}: no knee stop named knee_stop_{foot}; the powered gait's "
                    "event sequence needs one per leg")


@dataclass
class PoweredGait:
    """A periodic powered gait: its section state, the hip profile, the slope [rad],
    speed [m/s], mechanical cost of transport, stride time [s] and length [m], the
    largest periodicity residual |P(u) − u| (chart units: rad, m, rad/s, m/s), and the
    stride's knee margins [s], clearances [m], peak torque [N·m], each leg's largest
    knee flexion [rad] and the lowest node that is not a foot [m]."""

    state: State
    profile: HipProfile
    slope: float
    speed_m_s: float
    cot: float
    stride_time_s: float
    stride_length_m: float
    residual: float
    knee_margin_s: list[float]
    clearance_m: list[float]
    peak_torque_Nm: float
    knee_flexion_rad: dict[str, float] = field(default_factory=dict)
    lowest_node_m: float = math.nan
    multipliers: np.ndarray | None = None

    def summary(self) -> dict[str, Any]:
        out = {"slope_deg": math.degrees(self.slope), "speed_m_s": self.speed_m_s, "cot_mech": self.cot,
               "stride_time_s": self.stride_time_s, "stride_length_m": self.stride_length_m,
               "periodicity_residual": self.residual, "knee_margin_s": self.knee_margin_s,
               "clearance_m": self.clearance_m, "peak_torque_Nm": self.peak_torque_Nm,
               "max_knee_flexion_deg": {k: math.degrees(v) for k, v in self.knee_flexion_rad.items()},
               "lowest_non_foot_node_m": self.lowest_node_m}
        if self.multipliers is not None:
            out["floquet_multipliers"] = [[float(m.real), float(m.imag)] for m in self.multipliers]
            out["max_multiplier_modulus"] = float(np.abs(self.multipliers).max())
        return out

    def as_json(self) -> dict[str, Any]:
        s = self.state
        return {**self.summary(), "profile": self.profile.as_json(),
                "state": {"z": s.z.tolist(), "zd": s.zd.tolist(), "p": s.p.tolist(), "active": sorted(s.active)}}

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.as_json(), indent=1))


def load_gait(sim: Simulator, path: str | Path) -> tuple[State, HipProfile, dict[str, Any]]:
    """A saved gait's section state (on ``sim``'s model), profile and summary."""
    d = json.loads(Path(path).read_text())
    st = d["state"]
    z, zd, p = (np.asarray(st[k], dtype=float) for k in ("z", "zd", "p"))
    if z.shape != (sim.cs.n,) or p.shape != sim.cs.param_defaults.shape:
        raise ValueError(f"{path}: the gait's state has {z.size} coordinates and {p.size} parameters; "
                         f"model {sim.model.name!r} has {sim.cs.n} and {sim.cs.param_defaults.size}")
    return sim.make_state(z, zd, p, frozenset(st["active"])), HipProfile.from_json(d["profile"]), d


class PeriodicGaitProblem:
    """The shooting problem at one slope, charted at ``ref`` (a section state).

    Its unknowns are ``w = (u, a_first/10, a_second/10, T_first, T_second)``: the chart
    coordinates, the two steps' coefficients in units of 10 N·m, and their windows [s].
    "first" is ``ref``'s stance foot."""

    def __init__(self, sim: Simulator, ref: State, slope: float, n_coeffs: int = 6,
                 max_torque: float | None = None, knee_margin_s: float = KNEE_MARGIN_S,
                 clearance_m: float = CLEARANCE_M, max_knee_flexion: float = MAX_KNEE_FLEXION_RAD,
                 fall_height: float = FALL_HEIGHT):
        if not sim.settings.locate_release:
            raise ValueError("PeriodicGaitProblem needs Settings(locate_release=True): with releases on the "
                             "step grid the stride map jumps, and shooting stalls (see the module docstring)")
        if not (knee_margin_s >= 0 and clearance_m >= 0):
            raise ValueError(f"knee_margin_s={knee_margin_s}, clearance_m={clearance_m}: both must be >= 0")
        self.knee_margin_s, self.clearance_m = float(knee_margin_s), float(clearance_m)
        if not (0 < max_knee_flexion <= math.pi and 0 <= fall_height < 1):
            raise ValueError(f"max_knee_flexion={max_knee_flexion} rad must lie in (0, pi] and fall_height="
                             f"{fall_height} (leg lengths) in [0, 1), as AmputeeWalkEnv's")
        #: the env's fall measures, with this problem's knee and hip limits
        self.fall_limits = FallLimits(hip_height_legs=float(fall_height), max_knee_flexion_rad=float(max_knee_flexion),
                                      non_foot_node_on_ground=True)
        self.fall = FallCheck(sim.model, sim.cs, self.fall_limits)
        self.max_knee_flexion = self.fall.max_knee_flexion_rad
        self.min_hip_m = self.fall.hip_min_m
        if n_coeffs < 1:
            raise ValueError(f"n_coeffs={n_coeffs}: give at least one sine coefficient per step")
        self.sim = sim
        self.pm = PoincareMap(sim)
        if self.pm.period_steps != 2:
            raise GaitError(f"model {sim.model.name!r}: the powered gait is a stride of two steps; "
                            f"this model's map has {self.pm.period_steps}")
        self.slope = float(slope)
        self.ref = with_slope(sim, ref, slope)
        self.N, self.d = self.pm.chart(self.ref)
        self.K = int(n_coeffs)
        first = self.pm.stance_of(self.ref)
        self.feet = (first, next(f.name for f in sim.model.feet if f.name != first))
        hip = hip_actuator(sim)
        self.max_torque = float(hip.limit if max_torque is None else max_torque)
        self.mass = sim.model.total_mass
        self._cache: dict[bytes, StrideResult | None] = {}
        self._n_knees = len(self.fall.indices.knees)

    @property
    def n(self) -> int:
        return 2 * self.d + 2 * self.K + 2

    def initial(self, window_s: float = 0.6) -> np.ndarray:
        """Zero torque at ``ref``."""
        w = np.zeros(self.n)
        w[-2:] = window_s
        return w

    def profile(self, w: np.ndarray) -> HipProfile:
        n, K = 2 * self.d, self.K
        a, b = self.feet
        return HipProfile({a: 10.0 * w[n:n + K], b: 10.0 * w[n + K:n + 2 * K]},
                          {a: float(w[n + 2 * K]), b: float(w[n + 2 * K + 1])})

    def unknowns(self, profile: HipProfile) -> np.ndarray:
        """``w`` for ``profile`` at ``ref`` itself (u = 0)."""
        a, b = self.feet
        return np.concatenate([np.zeros(2 * self.d), profile.coeffs[a] / 10.0, profile.coeffs[b] / 10.0,
                               [profile.window_s[a], profile.window_s[b]]])

    def start(self, w: np.ndarray) -> State:
        return self.pm.from_u(self.ref, self.N, w[:2 * self.d])

    def stride(self, w: np.ndarray) -> StrideResult | None:
        """The stride of ``w`` (None if it falls or breaks the event sequence)."""
        key = w.tobytes()
        if key not in self._cache:
            try:
                r = powered_stride(self.sim, self.pm, self.start(w), self.profile(w), fall_limits=self.fall_limits)
                if min(r.knee_margin_s) < 0:
                    raise GaitError("a swing knee was off its stop at the heel strike")
            except (GaitError, np.linalg.LinAlgError):
                r = None
            if len(self._cache) > 256:
                self._cache.clear()
            self._cache[key] = r
        return self._cache[key]

    def periodicity(self, w: np.ndarray, r: StrideResult) -> np.ndarray:
        """The stride's end minus its start, both in the chart. (Not the end minus
        ``u``: the start is ``u`` corrected onto the constraints, which moves it off
        ``u`` when ``u`` is not small.)"""
        return self.pm.to_u(self.ref, self.N, r.state) - self.pm.to_u(self.ref, self.N, self.start(w))

    def _outputs(self, w: np.ndarray, v_min: float | None) -> np.ndarray:
        """[cost of transport, −speed, periodicity (2d), inequalities ≥ 0 (knee margins,
        clearances, speed over v_min, torque under the limit on the grid)]."""
        n, K = 2 * self.d, self.K
        S = np.sin(math.pi * np.outer(_TORQUE_GRID, np.arange(1, K + 1)))
        room = np.concatenate([(self.max_torque - np.abs(S @ (10.0 * w[n + j * K:n + (j + 1) * K]))) / 10.0
                               for j in range(2)])
        r = self.stride(w)
        n_speed = 0 if v_min is None else 1
        if r is None:  # a fall: far from feasible, so the line search steps back
            return np.concatenate([[1.0, 0.0], np.full(n, 1.0), np.full(6 + self._n_knees + n_speed, -1.0), room])
        weight = self.mass * self.sim.model.gravity
        v = r.length_m / r.time_s
        ineq = [(m - self.knee_margin_s) * 10.0 for m in r.knee_margin_s] + \
            [(c - self.clearance_m) * 100.0 for c in r.clearance_m] + \
            [(self.max_knee_flexion - r.knee_flexion_rad[leg]) * 10.0 for leg in sorted(r.knee_flexion_rad)] + \
            [r.lowest_node_m * 100.0, (r.lowest_hip_m - self.min_hip_m) * 10.0]
        if v_min is not None:
            ineq.append(v - v_min)
        return np.concatenate([[max(r.positive_work_J, 0.0) / (weight * r.length_m), -v],
                               self.periodicity(w, r), ineq, room])

    def solve_constrained(self, w0: np.ndarray, objective: str = "cot", v_min: float | None = None,
                          max_iter: int = 40, h: float = 1e-6) -> np.ndarray:
        """SLSQP: minimise the cost of transport (``objective="cot"``) or maximise the
        speed (``"speed"``) subject to periodicity as equalities and the knee margins,
        clearances, torque limit and ``v_min`` [m/s] as inequalities (forward
        differences of step ``h`` for every output from one set of strides)."""
        from scipy.optimize import minimize

        if objective not in ("cot", "speed"):
            raise ValueError(f"objective={objective!r}; valid: 'cot', 'speed'")
        n = 2 * self.d
        k_obj = 0 if objective == "cot" else 1
        memo: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

        def both(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            key = w.tobytes()
            if key not in memo:
                f0 = self._outputs(w, v_min)
                J = np.zeros((f0.size, w.size))
                for j in range(w.size):
                    wj = w.copy()
                    wj[j] += h
                    J[:, j] = (self._outputs(wj, v_min) - f0) / h
                memo.clear()
                memo[key] = (f0, J)
            return memo[key]

        def value(w: np.ndarray) -> np.ndarray:
            key = w.tobytes()
            return memo[key][0] if key in memo else self._outputs(w, v_min)

        cons = [{"type": "eq", "fun": lambda w: value(w)[2:2 + n], "jac": lambda w: both(w)[1][2:2 + n]},
                {"type": "ineq", "fun": lambda w: value(w)[2 + n:], "jac": lambda w: both(w)[1][2 + n:]}]
        bounds = [(None, None)] * (self.n - 2) + [_WINDOW_BOUNDS_S] * 2
        sol = minimize(lambda w: value(w)[k_obj], np.asarray(w0, dtype=float), jac=lambda w: both(w)[1][k_obj],
                       constraints=cons, bounds=bounds, method="SLSQP",
                       options={"maxiter": max_iter, "ftol": 1e-7})
        return sol.x

    def gait(self, w: np.ndarray, multipliers: bool = False) -> PoweredGait:
        r = self.stride(w)
        if r is None:
            raise GaitError(f"no complete stride at this solution (slope {math.degrees(self.slope):.2f} deg)")
        prof = self.profile(w)
        weight = self.mass * self.sim.model.gravity
        return PoweredGait(
            state=self.start(w), profile=prof, slope=self.slope, speed_m_s=r.length_m / r.time_s,
            cot=r.positive_work_J / (weight * r.length_m), stride_time_s=r.time_s, stride_length_m=r.length_m,
            residual=float(np.abs(self.periodicity(w, r)).max()), knee_margin_s=list(r.knee_margin_s),
            clearance_m=list(r.clearance_m), peak_torque_Nm=prof.peak_torque(),
            knee_flexion_rad=dict(r.knee_flexion_rad), lowest_node_m=r.lowest_node_m,
            multipliers=self.multipliers(w) if multipliers else None)

    def polish(self, w: np.ndarray, tol: float = 1e-9, max_iter: int = 8, h: float = 1e-6) -> np.ndarray:
        """Newton on the start state alone, the profile held: the open-loop stride map's
        fixed point near ``w`` (as :func:`~.gait.find_limit_cycle` for the passive map)."""
        n = 2 * self.d
        w = np.asarray(w, dtype=float).copy()
        for _ in range(max_iter):
            r = self.stride(w)
            if r is None:
                raise GaitError("the stride fell while polishing the gait")
            res = self.periodicity(w, r)
            if np.abs(res).max() < tol:
                break
            J = np.zeros((n, n))
            for j in range(n):
                wj = w.copy()
                wj[j] += h
                rj = self.stride(wj)
                if rj is None:
                    raise GaitError("a perturbed stride fell while polishing the gait")
                J[:, j] = (self.periodicity(wj, rj) - res) / h
            w[:n] -= np.linalg.solve(J, res)
        return w

    def multipliers(self, w: np.ndarray, h: float = 1e-6) -> np.ndarray:
        """Floquet multipliers of the open-loop stride map at ``w`` (the torque profile
        held fixed), by central differences in the chart, largest modulus first."""
        n = 2 * self.d
        J = np.zeros((n, n))
        for j in range(n):
            cols = []
            for sgn in (1.0, -1.0):
                wj = w.copy()
                wj[j] += sgn * h
                r = self.stride(wj)
                if r is None:
                    raise GaitError("a perturbed stride fell while computing the multipliers")
                cols.append(self.pm.to_u(self.ref, self.N, r.state))
            J[:, j] = (cols[0] - cols[1]) / (2 * h)
        mult = np.linalg.eigvals(J)
        return mult[np.argsort(-np.abs(mult))]

    def rechart(self, w: np.ndarray, slope: float) -> tuple["PeriodicGaitProblem", np.ndarray]:
        """The problem at ``slope`` charted at ``w``'s start state, and ``w`` in it."""
        pr = PeriodicGaitProblem(self.sim, self.start(w), slope, self.K, self.max_torque, self.knee_margin_s,
                                 self.clearance_m, self.max_knee_flexion, self.fall_limits.hip_height_legs)
        w2 = w.copy()
        w2[:2 * self.d] = 0.0
        return pr, w2


def continue_gaits(problem: PeriodicGaitProblem, w: np.ndarray, slopes: list[float], objective: str = "speed",
                   max_iter: int = 40, tol: float = 1e-3, min_step: float = math.radians(0.02),
                   progress: Callable[[PoweredGait], None] | None = None) -> tuple[list[PoweredGait], np.ndarray,
                                                                                 PeriodicGaitProblem]:
    """Solve at each of ``slopes`` [rad] in turn (:meth:`PeriodicGaitProblem.solve_constrained`
    with ``objective``, then :meth:`~PeriodicGaitProblem.polish`), each from the solution
    before. Where a slope's solution falls
    or does not return to its start within ``tol``, the step is halved (down to
    ``min_step`` [rad], then the continuation stops). Returns the gaits found, in
    order, and the last solution's unknowns with their problem (to go on from)."""
    out: list[PoweredGait] = []
    targets = list(slopes)
    while targets:
        slope = targets[0]
        pr, w1 = problem.rechart(w, slope)
        w1 = pr.solve_constrained(w1, objective, max_iter=max_iter)
        try:  # the open-loop map's fixed point, if Newton finds one near the solution
            w1 = pr.polish(w1)
        except (GaitError, np.linalg.LinAlgError):
            pass
        try:
            g = pr.gait(w1)
        except GaitError:
            g = None
        if g is not None and progress is not None:
            progress(g)
        if g is None or g.residual > tol:
            step = slope - problem.slope
            if abs(step) / 2 < min_step:
                break
            targets.insert(0, problem.slope + step / 2)  # a half step first
            continue
        out.append(g)
        problem, w = pr, w1
        targets.pop(0)
    return out, w, problem
