"""HHT-α with Newton-Raphson for the index-3 constrained equations (physics.md §4).

Newmark updates::

    q_{n+1} = q_n + h q̇_n + h² [(½ − β) q̈_n + β q̈_{n+1}]
    q̇_{n+1} = q̇_n + h [(1 − γ) q̈_n + γ q̈_{n+1}]

Residuals in the unknowns q̈_{n+1}, λ_{n+1} (Negrut et al. 2007)::

    r1 = M q̈_{n+1}/(1+α) + (f + Bᵀλ)_{n+1} − α/(1+α) (f + Bᵀλ)_n
    r2 = h(q_{n+1}) / (β h²)

Newton matrix ``[M/(1+α) + γ h Ct + β h² Kt, Bᵀ; B, 0]``.

**Departure for q-dependent M (reduced formulation).** With ``M(q)`` the residual
above makes the scheme only first order for α ≠ 0 (measured: the energy error of the
reduced four-bar halves when h halves), because ``q̈_{n+1}`` then approximates the
acceleration at ``t_{n+1+α}`` while M is taken at ``t_{n+1}``. The inertia is therefore
weighted like the forces: ``M q̈`` becomes ``[M_{n+1} − α/(1+α) M_n] q̈_{n+1}``, which
equals ``M q̈/(1+α)`` exactly when M is constant (the full formulation, and physics.md §4),
and the Newton block becomes ``M_{n+1} − α/(1+α) M_n + γ h Ct + β h² (Kt + ∂(M q̈)/∂q)``.
"""

from __future__ import annotations

import numbers
import reprlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..finite import is_number
from ..equations.compiled import CompiledSystem
from .state import State


class SolverError(RuntimeError):
    """Newton-Raphson failed below the smallest allowed step. Names the time [s], the
    step [s] and the worst residual; the simulator's state is left as it was."""

    def __init__(self, t: float, h: float, residual: float, detail: str = ""):
        self.t, self.h, self.residual = t, h, residual
        super().__init__(
            f"HHT-Newton did not converge at t = {t:.6g} s with step h = {h:.3g} s after the allowed step cuts "
            f"(worst residual {residual:.3g}){': ' + detail if detail else ''}"
        )


class SingularSystemError(SolverError):
    """The equations of motion cannot be solved: their matrix is singular, because
    coordinates have no inertia and no constraint holds them (a massless body that no
    pin holds). Names the coordinates and the elements that carry them."""

    def __init__(self, what: str, coordinates: list[str], elements: list[str], active: list[str]):
        self.t, self.h, self.residual = float("nan"), 0.0, float("inf")
        self.coordinates, self.elements = coordinates, elements
        RuntimeError.__init__(
            self, f"{what}: the equations of motion are singular: the coordinates {coordinates} have no inertia and "
                  f"nothing holds them with {active or 'no pin or constraint'} active; give the elements that carry "
                  f"them ({', '.join(elements) or 'none'}) a mass or an inertia (m > 0 or J > 0)")


SIMPLIFIED_NEWTON_MIN = 40  # unknowns; measured in docs/performance.md
#: the most Newton iterations per step, and the most halvings of a step, a caller may
#: ask for: beyond them a failing step costs minutes before it is reported
MAX_NEWTON_ITER = 100
MAX_STEP_CUTS = 30
#: the loosest Newton tolerance [m, rad, or relative] a caller may ask for
MAX_TOLERANCE = 1e-4
_NEWTON_MODES = ("auto", "full", "simplified")
_CONTROL_MODES = ("compiled", "python")
_REPR = reprlib.Repr()
_REPR.maxstring = _REPR.maxother = 40


def setting_problem(name: str, value: Any) -> str | None:
    """What is wrong with the value of the HHT setting ``name`` (None: nothing), as the
    end of a sentence: "must be a whole number in [1, 100]", say."""
    def number(v: Any) -> bool:
        return is_number(v)

    def whole(v: Any) -> bool:
        return isinstance(v, numbers.Integral) and not isinstance(v, bool)

    if name == "alpha":
        ok = number(value) and -1.0 / 3.0 - 1e-12 <= value <= 0.0
        return None if ok else "must be a number in [-1/3, 0]"
    if name in ("tol_q", "tol_h", "tol_r", "event_tol"):
        return None if number(value) and 0 < value <= MAX_TOLERANCE else f"must be a number in (0, {MAX_TOLERANCE:g}]"
    if name == "max_iter":
        return None if whole(value) and 1 <= value <= MAX_NEWTON_ITER else \
            f"must be a whole number in [1, {MAX_NEWTON_ITER}]"
    if name == "max_cuts":
        return None if whole(value) and 0 <= value <= MAX_STEP_CUTS else \
            f"must be a whole number in [0, {MAX_STEP_CUTS}]"
    if name == "event_iter":
        return None if whole(value) and 1 <= value <= MAX_NEWTON_ITER else \
            f"must be a whole number in [1, {MAX_NEWTON_ITER}]"
    if name == "newton":
        return None if isinstance(value, str) and value in _NEWTON_MODES else \
            "; valid: " + ", ".join(repr(m) for m in _NEWTON_MODES)
    if name == "control":
        return None if isinstance(value, str) and value in _CONTROL_MODES else \
            "; valid: " + ", ".join(repr(m) for m in _CONTROL_MODES)
    if name == "dt":
        return None if number(value) and value > 0 else "s must be a positive number"
    return None


@dataclass
class Settings:
    """Integrator settings. ``dt`` [s] is the output step; ``alpha`` ∈ [−1/3, 0]."""

    dt: float = 1e-3
    alpha: float = -0.05  # mild numerical damping; α = 0 leaves index-3 algebraic variables undamped
    tol_q: float = 1e-10  # position correction β h² |Δq̈| [m, rad], weighted by (1 + |q|)
    tol_h: float = 1e-10  # constraint residual |h| [m, rad]
    tol_r: float = 1e-9  # dynamic residual, relative to the force scale
    max_iter: int = 15
    max_cuts: int = 8
    event_tol: float = 1e-10  # |H| at a located event [m, rad]
    event_iter: int = 12
    # penalty release (4.17): False, the source's scheme, re-solves the whole step in
    # which the stop opens with the constraint off, so the release falls on the step
    # grid (its time is quantised to dt, and the Poincaré map jumps where it moves by a
    # step); True locates the crossing H = 0 inside the step as activations are located,
    # and releases there (with no spring energy left to book)
    locate_release: bool = False
    # a contact element's onset (its penetration turning positive): False solves the
    # step in which it touches again with the contact sliding the way it moves; True
    # locates the touch-down first. Hunt–Crossley's force grows as δ^{3/2}, from zero
    locate_contact_onset: bool = False
    formulation: str = "reduced"
    # "full": the Newton matrix factorised at every iteration; "simplified": the factors
    # kept across the solver steps of a compiled run (an env step) until an event, and
    # refactorised when a correction is not 20x smaller than the one before (4x for the
    # full formulation's large sparse matrix), the iterations that keep them evaluating
    # the residual alone (hht_step.c); "auto": simplified for systems of more than
    # SIMPLIFIED_NEWTON_MIN unknowns (coordinates + constraint rows), where the
    # factorisation dominates a step. Convergence is tested on the same true residuals.
    newton: str = "auto"
    # "compiled": Simulator.advance runs whole solver steps, their events included, in
    # one C call (solver/control.py) where the model's events are covered there;
    # "python": the event logic of solver/events.py after each compiled stretch (the
    # reference the compiled one is tested against)
    control: str = "compiled"

    def __post_init__(self) -> None:
        for k in ("control", "newton", "alpha", "dt", "tol_q", "tol_h", "tol_r", "event_tol", "max_iter", "max_cuts",
                  "event_iter"):
            v = getattr(self, k)
            problem = setting_problem(k, v)
            if problem is None:
                continue
            if k in ("newton", "control"):
                raise ValueError(f"{k} = {_REPR.repr(v)}{problem}")
            if k == "alpha":
                raise ValueError(f"HHT alpha = {_REPR.repr(v)} must lie in [-1/3, 0]")
            if k == "dt":
                raise ValueError(f"time step dt = {_REPR.repr(v)} {problem}")
            raise ValueError(f"{k} = {_REPR.repr(v)} {problem}")

    def simplified_for(self, n_unknowns: int) -> bool:
        """Whether the compiled step runs simplified Newton on a system of this size."""
        return self.newton == "simplified" or (self.newton == "auto" and n_unknowns > SIMPLIFIED_NEWTON_MIN)

    @property
    def beta(self) -> float:
        return (1.0 - self.alpha) ** 2 / 4.0

    @property
    def gamma(self) -> float:
        return (1.0 - 2.0 * self.alpha) / 2.0


@dataclass
class StepStats:
    """Newton statistics of the last macro step."""

    iterations: int = 0
    solves: int = 0
    cuts: int = 0
    worst_residual: float = 0.0
    substeps: int = 0
    history: list[int] = field(default_factory=list)


class _NoConvergence(Exception):
    def __init__(self, residual: float, detail: str = ""):
        self.residual, self.detail = residual, detail


def active_rows(cs: CompiledSystem, active: frozenset[str]) -> np.ndarray:
    """Indices of the constraint rows in force: permanent ones plus the active blocks."""
    return cs.rows_for(frozenset(active))


def generalized_force(cs: CompiledSystem, s: State) -> tuple[np.ndarray, np.ndarray]:
    """((f + Bᵀλ) [N, N·m], M) at a state, from the compiled step's routine (the same
    bits as the compiled steps compute for their end states)."""
    g, M, _aux = cs.state_forces(s.z, s.zd, s.zdd, s.lam, s.p)
    return g, M


def generalized_force_current(cs: CompiledSystem, s: State) -> tuple[np.ndarray, np.ndarray]:
    """((f + Bᵀλ), M) from the kernel buffers, which hold the last evaluation (at ``s``)."""
    return (cs.f + cs.B.T @ s.lam if cs.m else cs.f.copy()), cs.M.copy()


def hht_step(cs: CompiledSystem, st: Settings, s: State, h: float, rows: np.ndarray,
             g_n: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[State, int, float]:
    """One HHT-α step of length ``h`` [s] from ``s`` with the constraint rows ``rows``.

    Returns (new state, Newton iterations, final residual). Raises
    :class:`_NoConvergence` when Newton does not converge in ``max_iter``.
    """
    al, be, ga = st.alpha, st.beta, st.gamma
    n = cs.n
    na = len(rows)
    if g_n is None:
        g_n = generalized_force(cs, s)
    g_n, M_n = g_n
    w = al / (1.0 + al)
    a = s.zdd.copy()
    lam = np.zeros(cs.m)
    lam[rows] = s.lam[rows]
    c_z = s.z + h * s.zd + h * h * (0.5 - be) * s.zdd
    c_zd = s.zd + h * (1.0 - ga) * s.zdd
    bh2 = be * h * h
    J = np.zeros((n + na, n + na))
    rhs = np.zeros(n + na)
    dz_w = np.inf
    res = np.inf
    for it in range(st.max_iter + 1):
        z1 = c_z + bh2 * a
        zd1 = c_zd + ga * h * a
        cs.evaluate(z1, zd1, a, lam, s.p)
        M, f = cs.M, cs.f
        Meff = M - w * M_n  # = M/(1+α) when M is constant
        Ma = Meff @ a
        r1 = Ma + f - w * g_n
        if cs.m:
            Ba = cs.B[rows]
            r1 += cs.B.T @ lam
            hres = cs.h[rows]
        else:
            Ba = np.zeros((0, n))
            hres = np.zeros(0)
        scale = 1.0 + max(np.abs(Ma).max(initial=0.0), np.abs(f).max(initial=0.0), np.abs(g_n).max(initial=0.0))
        rr = np.abs(r1).max(initial=0.0) / scale
        hr = np.abs(hres).max(initial=0.0)
        res = max(rr * 1e-1, hr)  # reported residual (dimensionless / m)
        if not (np.isfinite(rr) and np.isfinite(hr)):
            raise _NoConvergence(np.inf, "non-finite residual")
        if rr <= st.tol_r and hr <= st.tol_h and dz_w <= st.tol_q:
            return State(s.t + h, z1, zd1, a, lam, s.p, s.active, s.energy, s.steps + 1, s.contact, s.neural), it, res
        if it == st.max_iter:
            break
        J[:n, :n] = Meff + (ga * h) * cs.Ct + bh2 * (cs.Kf + cs.Km)
        if na:
            J[:n, n:] = Ba.T
            J[n:, :n] = Ba
        rhs[:n] = -r1
        rhs[n:] = -hres / bh2
        try:
            d = np.linalg.solve(J, rhs)
        except np.linalg.LinAlgError:
            raise _NoConvergence(res, "singular Newton matrix") from None
        a += d[:n]
        if na:
            lam[rows] += d[n:]
        dz_w = float(np.max(bh2 * np.abs(d[:n]) / (1.0 + np.abs(z1)), initial=0.0))
    raise _NoConvergence(res, f"no convergence in {st.max_iter} iterations")
